"""The swing's energy bound and the measured costs, elastic against rigid: ``docs/efficiency.md``.

For each trot energy the planned swing's problem (:mod:`wbc_modes.control.swing.path`) is solved at several
weights of the motors' |work| beside their electrical energy: each solution is the least electrical energy of a
swing at that |work| within the path family and its constraints (clearance, torque limits, flight pitch), so the
table is the front of what any swing of the paper robot with its springs can cost, per swing of a pair, as a cost
of transport (over the plan's step).  Beside it the measured runs (their JSON summaries, elastic with the
rigid baseline of ``--option baseline=true``).  Every number names the commit, settings and machine that made it.

Run: ``python -m sim.efficiency_report [--energies 10 12] [--weights 1] [--clearances 0.005 0.015]
[--run-energies 10 12] [--figures] [--runs RUN.json ...] [--bound-json docs/efficiency.json]
[--relaxations none torque ...] [--relaxation-weights 1 5 20]`` (``make efficiency``: all of it, from the code as it
is).  The "Which assumption binds" section (:func:`assumption_rows`) solves the problem again with each of its
assumptions dropped (:data:`RELAXATIONS`) and sets each swing beside the runs' stance legs and rigid baseline.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from sim.provenance import provenance
from wbc_modes.control.swing.path import PathSettings, build_problem
from wbc_modes.errors import WbcModesError
from wbc_modes.gaits import paper_library
from wbc_modes.robot.model import RobotModel

__all__ = ["RELAXATIONS", "assumption_rows", "assumption_section", "bound_rows", "copper_rows", "copper_section",
           "main", "provenance", "run_rows", "run_swings", "write_report"]


def _solve_row(robot: RobotModel, gm: Any, plan: Any, energy: float, settings: PathSettings,
               **head: Any) -> dict[str, Any]:
    """One row: the trot's swing problem of ``plan`` under ``settings`` solved, its costs as costs of transport."""
    p = gm.model.params
    wd = robot.total_mass * 9.81 * plan.stride
    prob = build_problem(robot, gm.model, plan, "trot", (p.k_alpha, p.k_r, p.r0), 0.025, settings)
    row: dict[str, Any] = {"energy": float(energy), **head, "abs_work_weight": float(settings.abs_work_weight),
                           "pitch_max_deg": math.degrees(settings.pitch_max),
                           "torque_fraction": settings.torque_fraction, "free_arrival": settings.free_arrival,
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
    print(json.dumps(row), flush=True)
    return row


def bound_rows(energies: list[float], weights: list[float], pitch_max_deg: float = 0.5,
               max_iterations: int = 300, clearances: list[float] | None = None) -> list[dict[str, Any]]:
    """Solve the trot's swing problem at each energy, |work| weight and clearance (see the module docstring)."""
    robot = RobotModel("elastic_quadruped")
    gm = paper_library(0.8)["trot"]
    rows = []
    for e in energies:
        plan = gm.planner.touchdown(float(e))
        for w, cl in [(w, cl) for w in weights for cl in (clearances or [PathSettings().clearance])]:
            s = PathSettings(abs_work_weight=float(w), pitch_max=math.radians(pitch_max_deg),
                             max_iterations=max_iterations, clearance=cl)
            rows.append(_solve_row(robot, gm, plan, e, s))
    return rows


#: The swing problem's assumptions that :func:`assumption_rows` drops, one at a time and all together:
#: name -> (what the row assumes instead, the :class:`PathSettings` fields that say so).
RELAXATIONS: dict[str, tuple[str, dict[str, Any]]] = {
    "none": ("as planned", {}),
    "torque": ("|u| ≤ τ_max (not 0.8 τ_max: no room left for the PD)", {"torque_fraction": 1.0}),
    "arrival": ("the leg's angle may still turn at touch-down (not at rest at p_atk)",
                {"free_arrival": True, "hold_fraction": 0.0}),
    "pitch": ("the legs' reaction may pitch the trunk by up to 30° in a flight (not 0.5°)",
              {"pitch_max": math.radians(30.0)}),
    "clearance": ("the foot may graze level ground (clearance 0)", {"clearance": 0.0}),
}
RELAXATIONS["all"] = ("all four dropped together",
                      {k: v for _, (_, kw) in RELAXATIONS.items() for k, v in kw.items()})


def assumption_rows(energies: list[float], weights: list[float], clearance: float = 0.005,
                    relaxations: list[str] | None = None, max_iterations: int = 300) -> list[dict[str, Any]]:
    """The swing problem at each energy and |work| weight with each of :data:`RELAXATIONS` (names; default all),
    at ``clearance`` [m] (the "clearance" relaxation sets it to 0): which of its assumptions binds."""
    names = list(RELAXATIONS) if relaxations is None else list(relaxations)
    unknown = [n for n in names if n not in RELAXATIONS]
    if unknown:
        raise WbcModesError(f"unknown relaxations {unknown}; expected some of {sorted(RELAXATIONS)}")
    robot = RobotModel("elastic_quadruped")
    gm = paper_library(0.8)["trot"]
    rows = []
    for e in energies:
        plan = gm.planner.touchdown(float(e))
        for name in names:
            for w in weights:
                kw: dict[str, Any] = {"clearance": clearance, "abs_work_weight": float(w),
                                      "max_iterations": max_iterations, **RELAXATIONS[name][1]}
                rows.append(_solve_row(robot, gm, plan, e, PathSettings(**kw), relaxation=name))
    return rows


#: The swing's segments and the pair's joints of :func:`copper_rows` (in the problem's order).
SEGMENTS = ("first flight", "other pair's stance", "last flight")
JOINTS = ("hind hip", "hind knee", "front hip", "front knee")


def copper_rows(energies: list[float], relaxations: list[str], clearance: float = 0.005,
                control_points: list[int] | None = None, max_iterations: int = 300) -> list[dict[str, Any]]:
    """Where the found swing's copper goes: per energy and relaxation (:data:`RELAXATIONS`), the least-cost path
    (|work| weight 1) solved with each number of spline control points (default: the settings'), its copper per
    segment of the swing and joint of the pair (as a cost of transport), and in the other pair's stance the
    radial spring force k_r (r0 − r) a swing leg holds against the stance legs' (the reduced model's stance,
    eq. 7, its legs' r from eq. 5)."""
    from wbc_modes.control.swing.path import stance_states

    robot = RobotModel("elastic_quadruped")
    gm = paper_library(0.8)["trot"]
    p = gm.model.params
    rows = []
    for e in energies:
        plan = gm.planner.touchdown(float(e))
        wd = robot.total_mass * 9.81 * plan.stride
        _, xs, _ = stance_states(gm.model, plan)
        r_st = np.array([np.asarray(gm.model.h(x[:3]), dtype=float)[[1, 3]] for x in xs])  # the stance legs' r
        f_stance = float(np.mean(p.k_r * (p.r0 - r_st)))
        for name in relaxations:
            for ncp in control_points or [PathSettings().control_points]:
                kw: dict[str, Any] = {"clearance": clearance, "abs_work_weight": 1.0, "control_points": int(ncp),
                                      "max_iterations": max_iterations, **RELAXATIONS[name][1]}
                prob = build_problem(robot, gm.model, plan, "trot", (p.k_alpha, p.k_r, p.r0), 0.025,
                                     PathSettings(**kw))
                row: dict[str, Any] = {"energy": float(e), "relaxation": name, "control_points": int(ncp),
                                       "clearance_m": prob.clearance, "r0_m": float(p.r0), "k_r": float(p.k_r),
                                       "stance_radial_force_N": f_stance,
                                       "lowest_stance_hip_m": float(prob.timeline.z_hip[~prob.timeline.flight].min()),
                                       "highest_hip_m": float(prob.timeline.z_hip.max()), "k_alpha": float(p.k_alpha)}
                try:
                    path = prob.solve()
                except WbcModesError as exc:
                    row.update(feasible=False, reason=str(exc)[:300])
                    rows.append(row)
                    print(json.dumps(row), flush=True)
                    continue
                ev = prob.evaluate(path.coefficients)
                tl, dt = prob.timeline, prob.dt
                U = np.concatenate([tq.motor for tq in ev["torques"]], axis=1)  # (N, 4) in JOINTS' order
                cop = prob.loss * U * U
                first = tl.t <= tl.flights[0][1] + 1e-12
                last = tl.t >= tl.flights[-1][0] - 1e-12
                segs = (first & ~last, ~tl.flight, last & ~first)
                table = [[float(np.sum(cop[m, j] * dt[m])) / wd for j in range(4)] for m in segs]
                other = ~tl.flight
                r_sw = np.asarray(ev["r"])[other]
                row.update(feasible=True, cot_electrical=path.costs.electrical / wd, cot_copper=path.costs.copper / wd,
                           cot_abs_work=path.costs.abs_work / wd, copper_cot=table,
                           swing_radial_force_N=float(np.mean(p.k_r * (p.r0 - r_sw))),
                           longest_swing_leg_m=float(r_sw.max()))
                rows.append(row)
                print(json.dumps({k: v for k, v in row.items() if k != "copper_cot"}), flush=True)
    return rows


def copper_section(rows: list[dict[str, Any]], stamp: dict[str, str] | None = None,
                   measured: list[dict[str, Any]] | None = None) -> list[str]:
    """The report's "Where the copper goes" section from :func:`copper_rows` (``measured``: the runs' rows,
    :func:`run_rows`, for the rigid robot's stance electrical cost beside the swing knees' copper)."""
    if not rows:
        return []
    r0 = rows[0]
    lines = [
        "## Where the copper goes",
        "",
        *([f"Computed at commit `{stamp['commit']}` on {stamp['machine']}, {stamp['date']}.", ""] if stamp else []),
        "The least-cost swing of the rows above (|work| weight 1, "
        f"{1000 * r0['clearance_m']:.0f} mm of clearance unless dropped) split by segment of the swing and joint of "
        "the pair, as a cost of transport (the copper loss ∫ R u²/k_t² dt over m g × stride); and, in the other "
        "pair's stance, the radial spring force k_r (r0 − r) a swing leg holds beside the stance legs' (their mean "
        "over that stance).",
        "",
        "| E [J] | dropped | control points | electrical | copper | " + " | ".join(
            f"{s}: {j}" for s in SEGMENTS for j in JOINTS) + " | swing leg's radial force [N] | stance legs' [N] "
        "| longest swing leg / r0 [m] | lowest hip [m] |",
        "|---|---|---|---|---|" + "---|" * (len(SEGMENTS) * len(JOINTS)) + "---|---|---|---|",
    ]
    for r in rows:
        head = f"| {r['energy']:g} | {r['relaxation']} | {r['control_points']} |"
        longest = f"{r['longest_swing_leg_m']:.3f}" if r.get("feasible") else "–"
        tail = f" {r['stance_radial_force_N']:.1f} | {longest} / {r['r0_m']:.3f} | {r['lowest_stance_hip_m']:.3f} |"
        if not r.get("feasible"):
            lines.append(f"{head} no | – |" + " – |" * (len(SEGMENTS) * len(JOINTS)) + " – |" + tail)
            continue
        cells = " | ".join(f"{v:.2f}" for seg in r["copper_cot"] for v in seg)
        lines.append(f"{head} {r['cot_electrical']:.2f} | {r['cot_copper']:.2f} | {cells} | "
                     f"{r['swing_radial_force_N']:.1f} |" + tail)
    feas = [r for r in rows if r.get("feasible")]
    for (e, name), group in sorted({(r["energy"], r["relaxation"]): [q for q in feas if q["energy"] == r["energy"]
                                    and q["relaxation"] == r["relaxation"]] for r in feas}.items()):
        if len({q["control_points"] for q in group}) > 1:
            el = [q["cot_electrical"] for q in group]
            lines += ["", f"* With {', '.join(str(q['control_points']) for q in group)} control points the "
                      f"{e:g} J swing ({name}) costs {', '.join(f'{v:.2f}' for v in el)} (electrical): within "
                      f"{100 * (max(el) - min(el)) / min(el):.0f} % of each other, so a richer path family finds no "
                      "cheaper swing there (each is still a local optimum from the same starts)."]
    if feas:
        share = [sum(r["copper_cot"][1][j] for j in (1, 3)) / r["cot_copper"] for r in feas]
        z_max = max(r["highest_hip_m"] for r in rows)
        c = min(r["clearance_m"] for r in rows)
        ang = math.acos(min((z_max - c) / r0["r0_m"], 1.0))
        lines += ["", f"* The knees in the other pair's stance carry {100 * min(share):.0f}–{100 * max(share):.0f} % "
                  "of the copper in every feasible row, holding the radial spring compressed: the swing legs' "
                  f"mean radial force there is {min(r['swing_radial_force_N'] for r in feas):.0f}–"
                  f"{max(r['swing_radial_force_N'] for r in feas):.0f} N, the stance legs' "
                  f"{min(r['stance_radial_force_N'] for r in rows):.0f}–"
                  f"{max(r['stance_radial_force_N'] for r in rows):.0f} N.  Whatever the path, a swing foot above "
                  "the ground the stance feet stand on is, at the stance legs' angle, shorter than the stance legs, "
                  "so its radial spring pushes at least as hard as theirs, which carry the trunk.  To be at rest "
                  f"length instead (r0 = {r0['r0_m']:.3f} m) with its foot {1000 * c:.0f} mm over the ground under "
                  f"a hip at most {z_max:.3f} m high, a leg must lean at least acos((z − c)/r0) = "
                  f"{math.degrees(ang):.0f}° from the vertical, where the angular spring alone asks "
                  f"k_α × {ang:.2f} rad = {r0['k_alpha'] * ang:.1f} N m of the hip.  This is the parallel springs' "
                  "own cost: the springs that carry the trunk in stance are the springs the swing legs hold, and a "
                  "swing path can only trade the knee's share against the hip's.", ""]
        beside = []
        for e in sorted({r["energy"] for r in feas}):
            rg = next((m for m in measured or [] if m["run"] == f"trot{e:g}_eq19" and m["robot"] == "rigid"), None)
            if rg is None or rg.get("cost_of_transport_electrical") is None:
                continue
            st = rg["cost_of_transport_electrical"] - (rg.get("cost_of_transport_electrical_swing") or 0.0)
            knees = [sum(r["copper_cot"][1][j] for j in (1, 3)) for r in feas if r["energy"] == e]
            lo, hi = f"{min(knees):.2f}", f"{max(knees):.2f}"
            beside.append(f"{e:g} J: {lo if lo == hi else lo + '–' + hi} against {st:.2f}")
        if beside:
            lines += ["* The same load, carried in the other phase: the swing knees' copper in the other pair's "
                      "stance beside the rigid robot's whole stance electrical cost (its eq. (19) run's baseline, "
                      "whose stance motors carry the trunk the springs carry here): " + "; ".join(beside) + ".", ""]
    return lines


_RUN_KEYS = (("cost_of_transport", "|work|"), ("cost_of_transport_positive_work_joints", "positive"),
             ("cost_of_transport_electrical", "electrical"), ("cost_of_transport_stance", "stance |work|"),
             ("cost_of_transport_swing", "swing |work|"), ("cost_of_transport_electrical_swing", "swing electrical"),
             ("mean_speed", "speed [m/s]"), ("max_abs_pitch_deg", "max |φ| [°]"), ("energy_rms_error_rel", "E rms"),
             ("fell", "fell"))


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


def run_swings(path_weights: list[float] | None = None) -> list[tuple[str, dict[str, Any]]]:
    """The runs' swings: ``(tag, controller overrides)``: eq. (19), then the planned swing at each |work| weight
    (default 1; ``path`` for w = 1, ``pathw<w>`` otherwise)."""
    out: list[tuple[str, dict[str, Any]]] = [("eq19", {})]
    for w in path_weights or [1.0]:
        out.append(("path", {"swing_path": True}) if w == 1.0 else
                   (f"pathw{w:g}", {"swing_path": {"abs_work_weight": float(w)}}))
    return out


def measured_runs(energies: list[float], out_dir: Path, duration: float = 10.0,
                  path_weights: list[float] | None = None) -> list[Path]:
    """Run the trot at each energy with the rigid baseline (at the elastic robot's speed), with eq. (19)'s swing
    and with the planned one at each |work| weight of ``path_weights`` (default: 1), and write each summary to
    ``out_dir/trot{E}_{eq19|path|pathw<w>}.json`` (``path``: w = 1, the planned swing's default)."""
    from sim.scenarios import ScenarioConfig, make_scenario

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for e in energies:
        for tag, ctrl in run_swings(path_weights):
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


#: Item 5's targets for the whole stride, elastic over rigid: |work| (≤ 0.7 at 10 J, ≤ 1.0 everywhere) and electrical.
TARGETS = {"abs_work_10J": 0.7, "abs_work": 1.0, "electrical": 1.5}


def _stride_ratios(row: dict[str, Any], measured: list[dict[str, Any]]) -> tuple[float, float] | None:
    """The whole stride's cost with this swing over the rigid robot's, ``(|work|, electrical)``: the row's swing
    (its electrical energy with its stance compensation) plus the stance legs' measured cost in the eq. (19)
    run of the row's energy, over that run's rigid baseline; ``None`` without that run or a feasible row."""
    if not row.get("feasible"):
        return None
    name = f"trot{row['energy']:g}_eq19"
    el = next((m for m in measured if m["run"] == name and m["robot"] == "elastic"), None)
    rg = next((m for m in measured if m["run"] == name and m["robot"] == "rigid"), None)
    keys = ("cost_of_transport", "cost_of_transport_electrical", "cost_of_transport_stance",
            "cost_of_transport_electrical_swing")
    if el is None or rg is None or any(el.get(k) is None for k in keys) or any(rg.get(k) is None for k in keys[:2]):
        return None
    stance_elec = el["cost_of_transport_electrical"] - el["cost_of_transport_electrical_swing"]
    work = (row["cot_abs_work"] + el["cost_of_transport_stance"]) / rg["cost_of_transport"]
    elec = (row["cot_electrical"] + row["cot_compensation"] + stance_elec) / rg["cost_of_transport_electrical"]
    return work, elec


def assumption_section(rows: list[dict[str, Any]], measured: list[dict[str, Any]],
                       stamp: dict[str, str] | None = None) -> list[str]:
    """The report's "Which assumption binds" section from :func:`assumption_rows` and the runs' rows (``stamp``:
    the provenance of the rows)."""
    if not rows:
        return []
    c_mm = 1000 * next((r["clearance_m"] for r in rows if r.get("relaxation") != "clearance"), 0.0)
    ws = sorted({float(r["abs_work_weight"]) for r in rows})
    lines = [
        "## Which assumption binds",
        "",
        *([f"Computed at commit `{stamp['commit']}` on {stamp['machine']}, {stamp['date']}.", ""] if stamp else []),
        "The swing problem above is solved again with each of its assumptions dropped, one at a time and all "
        f"together, at {c_mm:.0f} mm of clearance and at the |work| weights w = {', '.join(f'{w:g}' for w in ws)} "
        "(w = 1: a joule of |work| costs as much as one from the battery; the larger w, the closer to the least "
        "|work| the family allows).  The last two "
        "columns are the whole stride with that swing over the rigid robot: the row's swing (electrical with its "
        "stance compensation) plus the stance legs' measured cost in the eq. (19) run of the same energy, over "
        f"that run's rigid baseline.  Targets: |work| ≤ {TARGETS['abs_work_10J']:g} at 10 J and ≤ "
        f"{TARGETS['abs_work']:g} everywhere, electrical ≤ {TARGETS['electrical']:g}.",
        "",
        "| E [J] | dropped | |work| weight | feasible | electrical | |work| | max τ [N m] | stride |work| / rigid "
        "| stride electrical / rigid |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        head = f"| {r['energy']:g} | {r['relaxation']} | {r['abs_work_weight']:g} |"
        if r.get("feasible"):
            ratio = _stride_ratios(r, measured)
            rs = ("– | –" if ratio is None else f"{ratio[0]:.2f} | {ratio[1]:.2f}")
            lines.append(f"{head} yes | {r['cot_electrical']:.2f} | {r['cot_abs_work']:.2f} | "
                         f"{r['max_torque_Nm']:.2f} | {rs} |")
        else:
            why = r["reason"].split("least margin")[-1].split("'")[0].strip()[:40]
            lines.append(f"{head} no (least margin: {why}) | – | – | – | – | – |")
    lines += ["", "Dropped: " + "; ".join(f"**{k}**: {v[0]}" for k, v in RELAXATIONS.items() if k != "none")
              + ".", ""]
    for e in sorted({r["energy"] for r in rows}):
        mine = [r for r in rows if r["energy"] == e]
        planned = [r for r in mine if r["relaxation"] == "none" and r.get("feasible")]
        opens = sorted({r["relaxation"] for r in mine if r.get("feasible") and r["relaxation"] != "none"})
        ratios = [(r, _stride_ratios(r, measured)) for r in mine]
        ratios = [(r, x) for r, x in ratios if x is not None]
        work_t = TARGETS["abs_work_10J"] if e <= 10.0 else TARGETS["abs_work"]
        text = f"* **{e:g} J**: "
        text += ("feasible as planned" if planned else
                 "infeasible as planned" + (f"; feasible with {', '.join(opens)} dropped" if opens else
                                            " and with every assumption dropped"))
        if ratios:
            rw, (ww, _) = min(ratios, key=lambda x: x[1][0])
            re_, (_, ee) = min(ratios, key=lambda x: x[1][1])
            both = [r for r, (w_, el_) in ratios if w_ <= work_t and el_ <= TARGETS["electrical"]]
            text += (f"; least stride |work| / rigid {ww:.2f} ({rw['relaxation']}, w = {rw['abs_work_weight']:g}), "
                     f"least electrical / rigid {ee:.2f} ({re_['relaxation']}, w = {re_['abs_work_weight']:g}); "
                     f"one swing meeting both targets (|work| ≤ {work_t:g}, electrical ≤ {TARGETS['electrical']:g}): "
                     + (", ".join(f"{r['relaxation']} at w = {r['abs_work_weight']:g}" for r in both) if both
                        else "none"))
        lines.append(text + ".")
    return lines + ["", *OUTSIDE, ""]


#: What no row of the section varies (the report's text after its findings).
OUTSIDE = (
    "What these rows still assume, and so do not bound: each row is the least cost *found* in its family (SLSQP "
    "from several starts), a cost a swing can have, not a lower bound over every swing.  Outside every row: the "
    "trunk rides the reduced model's mode (the legs' mass does not change the trunk's motion, so the swing cannot "
    "trade energy with the trunk's oscillation); the motors do not regenerate (negative work is lost, the "
    "electrical measure's max(·, 0)); a pair's two legs share one polar path; the plan's timing (its flights and "
    "stance) is the mode's, not chosen for the swing.",
)


def write_report(rows: list[dict[str, Any]], runs: list[Path], out: Path, stamp: dict[str, str],
                 figures: list[Path] | None = None, bound_stamp: dict[str, str] | None = None,
                 assumptions: list[dict[str, Any]] | None = None,
                 assumptions_stamp: dict[str, str] | None = None, copper: list[dict[str, Any]] | None = None,
                 copper_stamp: dict[str, str] | None = None) -> None:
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
    lines += assumption_section(assumptions or [], measured, assumptions_stamp or stamp)
    lines += copper_section(copper or [], copper_stamp or stamp, measured)
    for f in figures or []:
        rel = f.relative_to(out.parent) if f.is_relative_to(out.parent) else f
        lines += [f"![{f.stem}]({rel.as_posix()})", ""]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    out.with_suffix(".json").write_text(json.dumps({"provenance": stamp, "bound_provenance": bs, "bound": rows,
                                                    "assumptions": assumptions or [],
                                                    "assumptions_provenance": assumptions_stamp or stamp,
                                                    "copper": copper or [],
                                                    "copper_provenance": copper_stamp or stamp,
                                                    "runs": measured}, indent=1))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sim.efficiency_report", description=__doc__.splitlines()[0])
    ap.add_argument("--energies", type=float, nargs="+", default=[10.0, 12.0, 14.0])
    ap.add_argument("--weights", type=float, nargs="+", default=[1.0])
    ap.add_argument("--clearances", type=float, nargs="+", default=[0.005, 0.01, 0.015, 0.02], help="[m]")
    ap.add_argument("--pitch-max", type=float, default=0.5, help="flight pitch bound [deg]")
    ap.add_argument("--max-iterations", type=int, default=300)
    ap.add_argument("--relaxations", nargs="*", default=list(RELAXATIONS), choices=list(RELAXATIONS),
                    help="the swing problem's assumptions to drop in the 'Which assumption binds' section")
    ap.add_argument("--relaxation-energies", type=float, nargs="*", default=[10.0, 12.0, 14.0])
    ap.add_argument("--relaxation-weights", type=float, nargs="+", default=[1.0, 5.0, 20.0])
    ap.add_argument("--relaxation-clearance", type=float, default=0.005, help="[m]")
    ap.add_argument("--copper-energies", type=float, nargs="*", default=[10.0, 12.0, 14.0],
                    help="the 'Where the copper goes' section's energies (its relaxations: none and all)")
    ap.add_argument("--copper-control-points", type=int, nargs="+", default=[26, 40, 60],
                    help="spline control points of that section's first energy, as planned (the others: 26)")
    ap.add_argument("--path-weights", type=float, nargs="+", default=[1.0],
                    help="the runs' planned swing at these |work| weights (1: the default swing path)")
    ap.add_argument("--runs", type=Path, nargs="*", default=[])
    ap.add_argument("--out", type=Path, default=Path("docs/efficiency.md"))
    ap.add_argument("--bound-json", type=Path, default=None,
                    help="reuse the bound rows (and their provenance) of an earlier report's JSON, and its "
                         "'Which assumption binds' rows if it has them")
    ap.add_argument("--run-energies", type=float, nargs="*", default=[],
                    help="run the trot at these energies (eq. 19 and the planned swing, with the rigid baseline)")
    ap.add_argument("--figures", action="store_true",
                    help="also the motor power per leg over a stride at the first energy, eq. (19) and planned swing, "
                         "and the cost of transport against the energy of the runs")
    a = ap.parse_args(argv)
    stamp = provenance()  # the code the numbers come from: as it is when they start
    bound_stamp = assumptions_stamp = copper_stamp = None
    copper = None
    if a.bound_json is not None:
        prev = json.loads(a.bound_json.read_text())
        copper = prev.get("copper") or None
        if copper is not None:
            copper_stamp = prev.get("copper_provenance", prev.get("provenance"))
        rows, bound_stamp = prev["bound"], prev.get("bound_provenance", prev.get("provenance"))
        assumptions = prev.get("assumptions") or None  # an older report's JSON without them: computed here
        if assumptions is not None:
            assumptions_stamp = prev.get("assumptions_provenance", prev.get("provenance"))
    else:
        rows = bound_rows(a.energies, a.weights, a.pitch_max, a.max_iterations, a.clearances)
        assumptions = None
    if assumptions is None:
        assumptions = (assumption_rows(a.relaxation_energies, a.relaxation_weights, a.relaxation_clearance,
                                       a.relaxations, a.max_iterations) if a.relaxations else [])
    if copper is None and a.copper_energies:
        e0, rest = a.copper_energies[0], a.copper_energies[1:]
        copper = (copper_rows([e0], ["none"], a.relaxation_clearance, a.copper_control_points, a.max_iterations)
                  + copper_rows([e0], ["all"], a.relaxation_clearance, None, a.max_iterations)
                  + copper_rows(rest, ["none", "all"], a.relaxation_clearance, None, a.max_iterations))
    runs = list(a.runs) + measured_runs(a.run_energies, a.out.with_suffix(""), path_weights=a.path_weights)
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
    write_report(rows, runs, a.out, stamp, figs, bound_stamp, assumptions, assumptions_stamp, copper, copper_stamp)
    return 0


if __name__ == "__main__":
    sys.exit(main())
