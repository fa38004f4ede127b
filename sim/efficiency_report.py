"""The swing's energy bound and the measured costs, elastic against rigid: ``docs/efficiency.md``.

For each trot energy the planned swing's problem (:mod:`wbc_modes.control.swing.path`) is solved at several
weights of the motors' |work| beside their electrical energy: each solution is the least electrical energy of a
swing at that |work| within the path family and its constraints (clearance, torque limits, flight pitch), so the
table is the front of what any swing of the paper robot with its springs can cost, per swing of a pair, as a cost
of transport (over the plan's step).  Beside it the measured runs (their JSON summaries, elastic with the
rigid baseline of ``--option baseline=true``).  Every number names the commit, settings and machine that made it.

Run: ``python -m sim.efficiency_report [--energies 10 12] [--weights 1] [--clearances 0.005 0.015]
[--run-energies 10 12] [--figures] [--runs RUN.json ...] [--bound-json docs/efficiency.json]`` (``make efficiency``:
all of it, from the code as it is).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from sim.provenance import provenance
from wbc_modes.control.swing.path import PathSettings, build_problem
from wbc_modes.errors import WbcModesError
from wbc_modes.gaits import paper_library
from wbc_modes.robot.model import RobotModel

__all__ = ["bound_rows", "main", "provenance", "run_rows", "write_report"]


def bound_rows(energies: list[float], weights: list[float], pitch_max_deg: float = 0.5,
               max_iterations: int = 300, clearances: list[float] | None = None) -> list[dict[str, Any]]:
    """Solve the trot's swing problem at each energy, |work| weight and clearance (see the module docstring)."""
    robot = RobotModel("elastic_quadruped")
    gm = paper_library(0.8)["trot"]
    p = gm.model.params
    rows = []
    for e in energies:
        plan = gm.planner.touchdown(float(e))
        wd = robot.total_mass * 9.81 * plan.stride
        for w, cl in [(w, cl) for w in weights for cl in (clearances or [PathSettings().clearance])]:
            s = PathSettings(abs_work_weight=float(w), pitch_max=math.radians(pitch_max_deg),
                             max_iterations=max_iterations, clearance=cl)
            prob = build_problem(robot, gm.model, plan, "trot", (p.k_alpha, p.k_r, p.r0), 0.025, s)
            row: dict[str, Any] = {"energy": float(e), "abs_work_weight": float(w), "pitch_max_deg": pitch_max_deg,
                                   "clearance_m": prob.clearance, "duration_s": prob.T}
            try:
                path = prob.solve()
            except WbcModesError as exc:
                row["feasible"] = False
                row["reason"] = str(exc)[:300]
            else:
                c = path.costs
                row.update(feasible=True, start=path.start, cot_electrical=c.electrical / wd,
                           cot_abs_work=c.abs_work / wd, cot_positive_work=c.positive_work / wd,
                           cot_copper=c.copper / wd, cot_compensation=c.compensation / wd, max_torque_Nm=c.max_torque,
                           max_pitch_deg=math.degrees(c.max_pitch), min_clearance_m=c.min_clearance)
            rows.append(row)
            print(json.dumps(row), flush=True)
    return rows


_RUN_KEYS = (("cost_of_transport", "|work|"), ("cost_of_transport_positive_work_joints", "positive"),
             ("cost_of_transport_electrical", "electrical"), ("cost_of_transport_stance", "stance |work|"),
             ("cost_of_transport_swing", "swing |work|"), ("cost_of_transport_electrical_swing", "swing electrical"),
             ("mean_speed", "speed [m/s]"), ("max_abs_pitch_deg", "max |φ| [°]"), ("energy_rms_error_rel", "E rms"))


#: The method's equations (the report's "Method" section; the code: :mod:`wbc_modes.control.swing.path`,
#: :mod:`wbc_modes.control.swing.follower`, :mod:`wbc_modes.control.swing.replay`).
METHOD = (
    "Eq. (19) holds a swing leg against its springs: τ = K_p (q_d − q) − K_v q̇ + ∂U_k/∂q, so the motors give the "
    "springs' whole torque wherever the leg is held.  The planned swing instead solves, per energy E^d, a "
    "boundary-value problem on the leg's own dynamics (a planar 2R leg identified from Pinocchio, "
    "`control/swing/leg_dynamics.py`, with the pair's closed-chain springs):",
    "",
    "* **Timeline** (the plan of eq. 15): a trot pair swings over T = t_st + 2 t_fl (a flight, the other pair's "
    "stance, a flight); the hips ride the reduced model's trunk, ballistic in flight and on eq. (7) in stance; "
    "the legs feel the field a = g − ẍ_trunk.",
    "* **Path**: (β, r)(t) quintic B-splines shared by the pair's two legs; at lift-off the stance leg's state "
    "(h(x_TO), ∂h/∂x_b ẋ_TO) (eq. 5), at touch-down the attack configuration p_atk at rest (held over "
    "`hold_fraction` of the last flight; `free_arrival`: its angle's rate free).",
    "* **Motor torque** along the path: u = M(q) q̈ + C(q, q̇) q̇ + G(q, a) − τ_spring(q) + b q̇, G the field's "
    "generalised force on the leg's links (inverse dynamics with the springs, equal to Pinocchio's RNEA with the "
    "trunk accelerating: the motors add only what the springs do not).",
    "* **Cost** per swing of a pair, every joint: J = ∫ max(u θ̇ + R u²/k_t², 0) dt + w ∫ |u θ̇| dt + "
    "∫ R R_φ² / (2 k_t²) dt — the electrical energy (no regeneration), w times the |work|, and the stance hips' "
    "least copper loss for the legs' reaction moment R_φ in the other pair's stance (R = 0.3 Ω, k_t = 0.225 N m/A).",
    "* **Constraints**: foot clearance z_hip − r cos β ≥ c in the other pair's stance (in the first and last flight "
    "what the ballistic trunk gives a foot at rest, min(c, z_hip(t) − z_hip(t_TO))); |u| ≤ 0.8 τ_max; the reach; "
    "in each flight the trunk pitch of the legs' reaction, I_b φ̈ = −Σ (τ_hip + x_hip F_z), within 0.5°.",
    "* **Solution**: SLSQP from several starts (uniform, the pendulum in the first flight, the angular spring's "
    "own half periods, the neighbouring energy's path); the best feasible path is the bound of this table, the "
    "least cost within the spline family and the constraints.",
    "* **Flown** (`control/swing/follower.py`): each leg from its measured lift-off in the robot's last swing time, "
    "τ = u* + K_p (q* − q) + K_v (q̇* − q̇) (eq. 19''), u* the path's torque; an energy without a feasible path "
    "flies eq. (19).  The design tool checks the swing eq. (19) flies the same way, its targets replayed on the "
    "plan (`control/swing/replay.py`).",
)


def _fmt(v: Any) -> str:
    return f"{v:.3f}" if isinstance(v, float) else ("–" if v is None else str(v))


def measured_runs(energies: list[float], out_dir: Path, duration: float = 10.0) -> list[Path]:
    """Run the trot at each energy with the rigid baseline (at the elastic robot's speed), with eq. (19)'s swing
    and with the planned one, and write each summary to ``out_dir/trot{E}_{eq19|path}.json``."""
    from sim.scenarios import ScenarioConfig, make_scenario

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for e in energies:
        for tag, ctrl in (("eq19", {}), ("path", {"swing_path": True})):
            opts: dict[str, Any] = {"baseline": True, "qp_save_dir": None, "controller": ctrl}
            sc = make_scenario(ScenarioConfig("trot", energy=float(e), duration=duration, options=opts))
            while sc.step():
                pass
            p = out_dir / f"trot{e:g}_{tag}.json"
            p.write_text(json.dumps(sc.summary(), indent=1, default=float))
            paths.append(p)
            print(p, flush=True)
    return paths


def run_rows(runs: list[Path]) -> list[dict[str, Any]]:
    """One row per robot of each run summary: ``{"run": stem, "robot": "elastic"|"rigid", <_RUN_KEYS>}``."""
    out = []
    for p in runs:
        d = json.loads(p.read_text())
        b = d.get("baseline_no_springs") or {}
        for label, src in (("elastic", d), ("rigid", b)):
            if src:
                out.append({"run": p.stem, "robot": label, **{k: src.get(k) for k, _ in _RUN_KEYS}})
    return out


def write_report(rows: list[dict[str, Any]], runs: list[Path], out: Path, stamp: dict[str, str],
                 figures: list[Path] | None = None, bound_stamp: dict[str, str] | None = None) -> None:
    """``out`` (markdown) and ``out.with_suffix('.json')`` from the bound rows, the run summaries and figures
    (``bound_stamp``: the provenance of rows computed by an earlier report, when they are reused)."""
    bs = bound_stamp or stamp
    lines = [
        "# Efficiency: the swing with the springs, elastic against rigid",
        "",
        f"Generated by `python -m sim.efficiency_report` at commit `{stamp['commit']}` on {stamp['machine']}, "
        f"Python {stamp['python']}, {stamp['date']}.  Method: `wbc_modes/control/swing/path.py` (its module "
        "docstring gives the equations).",
        "",
        "## Method",
        "",
        *METHOD,
        "",
        "## The swing's bound (trot, per swing of a pair, as a cost of transport over the plan's step)",
        "",
        f"Computed at commit `{bs['commit']}` on {bs['machine']}, {bs['date']}.",
        "",
        "| E [J] | clearance [mm] | |work| weight | feasible | electrical | |work| | positive | copper | stance "
        "compensation | max τ [N m] | max flight φ [°] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        head = f"| {r['energy']:g} | {1000 * r['clearance_m']:.0f} | {r['abs_work_weight']:g} |"
        if r.get("feasible"):
            lines.append(f"{head} yes | {r['cot_electrical']:.2f} | {r['cot_abs_work']:.2f} | "
                         f"{r['cot_positive_work']:.2f} | {r['cot_copper']:.2f} | {r['cot_compensation']:.3f} | "
                         f"{r['max_torque_Nm']:.2f} | {r['max_pitch_deg']:.2f} |")
        else:
            why = r["reason"].split("least margin")[-1].split("'")[0].strip()[:40]
            lines.append(f"{head} no (least margin: {why}) | – | – | – | – | – | – | – |")
    pm = rows[0]["pitch_max_deg"] if rows else 0.5
    lines += ["", f"Settings: the clearance of the row over level ground in the other pair's stance, |u| ≤ 0.8 τ_max, "
              f"flight pitch from the legs' reaction ≤ {pm:g}°, R = 0.3 Ω, k_t = 0.225 N m/A, joint friction "
              "0.025 N m s/rad; the stance compensation (the stance hips' copper for the swing legs' reaction moment) "
              "is counted in stance by the runs and is not in the electrical column.", ""]
    measured = run_rows(runs)
    if measured:
        lines += ["## Measured runs (elastic, and the rigid baseline of the same run)", "",
                  "| run | robot | " + " | ".join(k[1] for k in _RUN_KEYS) + " |",
                  "|---|---|" + "---|" * len(_RUN_KEYS)]
        for r in measured:
            lines.append(f"| {r['run']} | {r['robot']} | " + " | ".join(_fmt(r.get(k)) for k, _ in _RUN_KEYS) + " |")
        lines.append("")
    for f in figures or []:
        rel = f.relative_to(out.parent) if f.is_relative_to(out.parent) else f
        lines += [f"![{f.stem}]({rel.as_posix()})", ""]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    out.with_suffix(".json").write_text(json.dumps({"provenance": stamp, "bound_provenance": bs, "bound": rows,
                                                    "runs": measured}, indent=1))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sim.efficiency_report", description=__doc__.splitlines()[0])
    ap.add_argument("--energies", type=float, nargs="+", default=[10.0, 12.0, 14.0])
    ap.add_argument("--weights", type=float, nargs="+", default=[1.0])
    ap.add_argument("--clearances", type=float, nargs="+", default=[0.005, 0.01, 0.015, 0.02], help="[m]")
    ap.add_argument("--pitch-max", type=float, default=0.5, help="flight pitch bound [deg]")
    ap.add_argument("--max-iterations", type=int, default=300)
    ap.add_argument("--runs", type=Path, nargs="*", default=[])
    ap.add_argument("--out", type=Path, default=Path("docs/efficiency.md"))
    ap.add_argument("--bound-json", type=Path, default=None,
                    help="reuse the bound rows (and their provenance) of an earlier report's JSON")
    ap.add_argument("--run-energies", type=float, nargs="*", default=[],
                    help="run the trot at these energies (eq. 19 and the planned swing, with the rigid baseline)")
    ap.add_argument("--figures", action="store_true",
                    help="also the motor power per leg over a stride at the first energy, eq. (19) and planned swing, "
                         "and the cost of transport against the energy of the runs")
    a = ap.parse_args(argv)
    stamp = provenance()  # the code the numbers come from: as it is when they start
    bound_stamp = None
    if a.bound_json is not None:
        prev = json.loads(a.bound_json.read_text())
        rows, bound_stamp = prev["bound"], prev.get("bound_provenance", prev.get("provenance"))
    else:
        rows = bound_rows(a.energies, a.weights, a.pitch_max, a.max_iterations, a.clearances)
    runs = list(a.runs) + measured_runs(a.run_energies, a.out.with_suffix(""))
    figs = []
    if a.figures:
        from sim.figures.energy import run_leg_power

        fig_dir = a.out.with_suffix("")
        note = f"commit {stamp['commit']}, {stamp['date']}"
        figs.append(run_leg_power("trot", a.energies[0], "default", fig_dir, note=note))
        figs.append(run_leg_power("trot", a.energies[0], "default", fig_dir, controller={"swing_path": True},
                                  tag="planned_swing", note=note))
        if runs:  # the cost of transport against the energy, with the swing's bound at the path's clearance
            from sim.figures.energy import plot_cot_vs_energy

            c = PathSettings().clearance
            figs.append(plot_cot_vs_energy(run_rows(runs), rows, fig_dir / "fig_cot_vs_energy.png", c,
                                           note=f"{note}; runs {', '.join(p.stem for p in runs)}; bound: swing "
                                                f"problem at {1000 * c:.0f} mm"))
    write_report(rows, runs, a.out, stamp, figs, bound_stamp)
    return 0


if __name__ == "__main__":
    sys.exit(main())
