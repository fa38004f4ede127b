"""Energy figures (Agg backend, PNGs): motor power per leg over one stride, elastic vs rigid, the cost of transport
against E^d (elastic with each swing, rigid, and the swing's bound), and the range sweep (speed vs the planner's,
pitch, energy error, cost of transport elastic / rigid against E^d).

Usage::

    .venv/bin/python -m sim.figures.energy leg-power --gait trot --energy 14 --preset physics --out docs/
    .venv/bin/python -m sim.figures.energy range RUN.json ... --out docs/fig_range.png
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._save import save_figure

__all__ = ["cot_vs_energy_data", "last_stride", "leg_power_data", "plot_cot_vs_energy", "plot_leg_power", "plot_range",
           "plot_swing_costs", "run_leg_power", "swing_references"]


def last_stride(t: np.ndarray, stance: np.ndarray) -> tuple[int, int]:
    """Rows ``[a, b)`` of the last complete stride: from a touch-down of the first group to its next one.

    Args:
        t: Times [s].
        stance: 0 flight, 1 + group index in stance.

    Raises:
        ValueError: fewer than two touch-downs of the first group.
    """
    st = np.asarray(stance)
    td = np.flatnonzero((st[1:] == 1) & (st[:-1] != 1)) + 1
    if td.size < 2:
        raise ValueError("fewer than two touch-downs of the first stance group: no complete stride")
    return int(td[-2]), int(td[-1])


def leg_power_data(elastic: Any, rigid: Any) -> dict[str, dict[str, np.ndarray]]:
    """What :func:`plot_leg_power` draws: per robot (``"elastic"``, ``"rigid"``) over its last full stride the time
    ``t`` [s] from the stride's start, ``mech`` and ``elec`` per leg (rows, legs) [W]; for the elastic robot also
    ``stance`` (rows, legs) and ``flight`` (rows,), the shaded phases."""
    from sim.metrics.energy import leg_power

    out: dict[str, dict[str, np.ndarray]] = {}
    for name, sc in (("elastic", elastic), ("rigid", rigid)):
        log = sc.log
        a, b = last_stride(log["t"], log["stance"])
        mech, elec = leg_power(log["tau_motor"][a:b], log["joint_power"][a:b])
        out[name] = {"t": log["t"][a:b] - log["t"][a], "mech": mech, "elec": elec,
                     "stance": np.asarray(log["stance_feet"][a:b], dtype=bool),
                     "flight": ~np.asarray(log["stance_feet"][a:b], dtype=bool).any(axis=1)}
    return out


def plot_leg_power(elastic: Any, rigid: Any, path: str | Path, title: str = "") -> Path:
    """Mechanical and electrical motor power of each leg over the last full stride, elastic vs rigid.

    Args:
        elastic, rigid: Robot scenarios after a run (their ``log`` has ``tau_motor``, ``joint_power``, ``stance``).
        path: PNG to write.
        title: Figure title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    legs = list(elastic.desc.leg_names)
    data = leg_power_data(elastic, rigid)
    fig, axes = plt.subplots(2, len(legs), figsize=(3.2 * len(legs), 5.2), sharex=True, sharey="row")
    for (label, d), style in zip(data.items(), ("-", "--")):
        t = d["t"]
        for j, leg in enumerate(legs):
            axes[0, j].plot(t, d["mech"][:, j], style, lw=1.2, label=label)
            axes[1, j].plot(t, d["elec"][:, j], style, lw=1.2, label=label)
            axes[0, j].set_title(leg)
            if label == "elastic":  # the elastic robot's phases: the leg in stance grey, flight (no foot down) blue
                sw, fl = d["stance"][:, j], d["flight"]
                for ax in axes[:, j]:
                    ax.fill_between(t, 0, 1, where=sw, transform=ax.get_xaxis_transform(), color="0.9", lw=0)
                    ax.fill_between(t, 0, 1, where=fl, transform=ax.get_xaxis_transform(), color="#dceefa", lw=0)
    axes[0, 0].set_ylabel("τ q̇ per leg [W]")
    axes[1, 0].set_ylabel("electrical per leg [W]")
    for ax in axes[1]:
        ax.set_xlabel("time in stride [s]")
    axes[0, 0].legend(fontsize=8)
    return save_figure(fig, path, title or "motor power per leg over one stride (grey: the leg in stance, blue: flight)")


def run_leg_power(gait: str, energy: float, preset: str, outdir: str | Path, duration: float = 4.0,
                  controller: Mapping[str, Any] | None = None, tag: str = "", note: str = "") -> Path:
    """Run ``gait`` at ``energy`` with the rigid robot in lockstep (at the elastic one's speed) and plot
    :func:`plot_leg_power`; ``controller``: settings overrides of both robots (named by ``tag`` in the file name),
    ``note``: a line added to the title (e.g. the commit that made it)."""
    from sim.scenarios import ScenarioConfig, make_scenario

    opts: dict[str, Any] = {"qp_save_dir": None, "baseline": True, "preset": preset}
    if controller:
        opts["controller"] = dict(controller)
    sc = make_scenario(ScenarioConfig(gait, energy=energy, duration=duration, options=opts))
    while sc.step():
        pass
    name = f"fig_leg_power_{gait}_{energy:g}J_{preset}{'_' + tag if tag else ''}.png"
    title = f"{gait} {energy:g} J ({preset} preset{', ' + tag if tag else ''}): motor power per leg, elastic vs rigid"
    return plot_leg_power(sc, sc.baseline, Path(outdir) / name, title + (f"\n{note}" if note else ""))


def plot_range(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Speed vs the planner's, max |φ|, energy RMS error and CoT (elastic / rigid) against E^d, per gait.

    Args:
        rows: Run summaries (``gait``, ``energy_target``, ``planned_speed``, ``mean_speed``, ``fell``, ...).
        path: PNG to write.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(15, 3.6))
    for gait, color in (("trot", "C0"), ("pronk", "C1")):
        rs = sorted((r for r in rows if r.get("gait") == gait), key=lambda r: r["energy_target"])
        if not rs:
            continue
        E = np.array([r["energy_target"] for r in rs])
        ok = np.array([not r["fell"] for r in rs])

        def col(key: str, src: str | None = None) -> np.ndarray:
            return np.array([float((r.get(src) or {}).get(key) if src else r.get(key)) if
                             ((r.get(src) or {}).get(key) if src else r.get(key)) is not None else np.nan
                             for r in rs])

        axes[0].plot(E, col("planned_speed"), ":", color=color)
        axes[0].plot(E, col("mean_speed"), "o-", color=color, label=gait)
        axes[0].plot(E[~ok], col("mean_speed")[~ok], "x", color="r", ms=9)
        axes[1].plot(E, col("max_abs_pitch_deg"), "o-", color=color)
        axes[2].plot(E, 100 * col("energy_rms_error_rel"), "o-", color=color)
        axes[3].plot(E, col("cost_of_transport"), "o-", color=color, label=f"{gait} elastic")
        axes[3].plot(E, col("cost_of_transport", "baseline_no_springs"), "s--", color=color, label=f"{gait} rigid")
    axes[0].set_ylabel("mean speed [m/s] (dotted: planner)")
    axes[1].set_ylabel("max |φ| after 2 s [deg]")
    axes[2].set_ylabel("energy RMS error [%]")
    axes[3].set_ylabel("cost of transport (|work|)")
    for ax in axes:
        ax.set_xlabel("E^d [J]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[3].legend(fontsize=7)
    return save_figure(fig, path, "the range with the physics preset (x: fell)")


def swing_references(gait: str, energies: Sequence[float], robot: str = "elastic_quadruped",
                     clearance: float | None = None) -> dict[str, np.ndarray]:
    """The swing's spring costs per E^d (CoT equivalents, |work|): the radial bound and the quasi-static reference.

    ``radial``: :func:`~wbc_modes.control.swing.bounds.swing_spring_bound`'s ``cot_abs`` (the radial springs
    compressed to clear the lowest hip by c and released, the motors absorbing the return); ``quasi_static``:
    that plus :func:`~wbc_modes.control.swing.bounds.quasi_static_swing_work` (the angular springs held through
    the swing).  Per-leg springs are the trot model's (the pronk's doubles them for both pairs in parallel).
    """
    from wbc_modes.control.swing.bounds import quasi_static_swing_work, swing_spring_bound
    from wbc_modes.control.swing.design import DEFAULT_CLEARANCE
    from wbc_modes.gaits import library_for
    from wbc_modes.robot.model import RobotModel

    lib = library_for(robot)
    k = lib.params_for("trot")
    mass = float(RobotModel(robot).mass_matrix(np.concatenate([[0.0, 0.3, 0.0], np.zeros(8)]))[0, 0])
    pairs = 1 if gait == "trot" else 2
    c = DEFAULT_CLEARANCE if clearance is None else clearance
    radial, angular = [], []
    for e in energies:
        plan = lib[gait].planner.touchdown(float(e))
        radial.append(swing_spring_bound(lib[gait].model, plan, k.k_r, k.r0, mass, c, pairs).cot_abs)
        angular.append(quasi_static_swing_work(plan, k.k_alpha, mass, pairs)[1])
    r = np.array(radial)
    return {"E": np.asarray(energies, dtype=float), "radial": r, "quasi_static": r + np.array(angular)}


def plot_swing_costs(rows: Sequence[Mapping[str, Any]], path: str | Path, robot: str = "elastic_quadruped") -> Path:
    """Swing CoT against E^d per gait: elastic, rigid, the radial springs' bound and the quasi-static reference.

    Args:
        rows: Run summaries with ``cost_of_transport_swing`` (and ``baseline_no_springs``).
        path: PNG to write.
        robot: The robot the references are computed for.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    for ax, gait in zip(axes, ("trot", "pronk")):
        rs = sorted((r for r in rows if r.get("gait") == gait and not r.get("fell")), key=lambda r: r["energy_target"])
        if not rs:
            continue
        E = np.array([r["energy_target"] for r in rs])
        ref = swing_references(gait, E, robot)
        ax.plot(E, [r["cost_of_transport_swing"] for r in rs], "o-", color="C0", label="elastic (measured)")
        ax.plot(E, [(r.get("baseline_no_springs") or {}).get("cost_of_transport_swing", np.nan) for r in rs], "s--",
                color="C2", label="rigid (measured)")
        ax.plot(E, ref["radial"], ":", color="k", label="radial springs' bound (2 cm clearance)")
        ax.plot(E, ref["quasi_static"], "-.", color="C3", label="+ angular springs held (quasi-static)")
        ax.set_title(gait)
        ax.set_xlabel("E^d [J]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("swing cost of transport (|work|)")
    axes[0].legend(fontsize=7)
    return save_figure(fig, path, "the swing's motor work against what its springs demand")


def main(argv: Sequence[str] | None = None) -> None:
    """``leg-power`` or ``range`` (see the module docstring)."""
    p = argparse.ArgumentParser(prog="python -m sim.figures.energy")
    sub = p.add_subparsers(dest="cmd", required=True)
    lp = sub.add_parser("leg-power")
    lp.add_argument("--gait", default="trot")
    lp.add_argument("--energy", type=float, default=14.0)
    lp.add_argument("--preset", default="default")
    lp.add_argument("--duration", type=float, default=4.0)
    lp.add_argument("--out", type=Path, default=Path("logs"))
    lp.add_argument("--controller", type=json.loads, default=None, help="controller settings overrides (JSON)")
    lp.add_argument("--tag", default="", help="a name for the overrides in the file name and title")
    rg = sub.add_parser("range")
    rg.add_argument("runs", nargs="+", type=Path)
    rg.add_argument("--out", type=Path, default=Path("logs/fig_range.png"))
    a = p.parse_args(argv)
    if a.cmd == "leg-power":
        print(run_leg_power(a.gait, a.energy, a.preset, a.out, a.duration, a.controller, a.tag))
    else:
        print(plot_range([json.loads(f.read_text()) for f in a.runs], a.out))


if __name__ == "__main__":  # pragma: no cover
    main()


#: The cost-of-transport measures of :func:`plot_cot_vs_energy`: (run summary key, bound row key, label).
COT_MEASURES = (("cost_of_transport", "cot_abs_work", "|work|"),
                ("cost_of_transport_positive_work_joints", "cot_positive_work", "positive work per joint"),
                ("cost_of_transport_electrical", "cot_electrical", "electrical (R = 0.3 Ω, k_t = 0.225 N m/A)"))


def cot_vs_energy_data(runs: Sequence[Mapping[str, Any]], bound: Sequence[Mapping[str, Any]],
                       clearance: float) -> dict[str, dict[str, np.ndarray]]:
    """The series of :func:`plot_cot_vs_energy`, per measure (the summary key): ``E`` and the CoT of each series.

    Args:
        runs: Rows ``{"run": "trot<E>_<eq19|path>", "robot": "elastic"|"rigid", <CoT keys>}`` (the efficiency
            report's), the rigid rows being the baselines of those runs.
        bound: The swing-bound rows of the report (``energy``, ``clearance_m``, ``feasible``, ``cot_*``); the ones
            at ``clearance`` [m] are plotted.
        clearance: The bound's clearance [m].

    Returns:
        ``{measure: {"series name": (E (n,), CoT (n,)) stacked as (2, n)}}`` with the series ``elastic, eq. (19)``,
        ``elastic, planned swing``, ``rigid`` (the eq. (19) runs' baselines) and ``swing bound`` (NaN where no
        path is feasible), each sorted by energy.
    """
    def energy(stem: str) -> float:
        return float(stem.split("_")[0].removeprefix("trot").removeprefix("pronk"))

    out: dict[str, dict[str, np.ndarray]] = {}
    for key, bkey, _ in COT_MEASURES:
        series: dict[str, list[tuple[float, float]]] = {"elastic, eq. (19)": [], "elastic, planned swing": [],
                                                         "rigid": [], "swing bound": []}
        for r in runs:
            tag = str(r["run"]).rsplit("_", 1)[-1]
            v = r.get(key)
            if v is None:
                continue
            if r["robot"] == "elastic":
                name = {"eq19": "elastic, eq. (19)", "path": "elastic, planned swing"}.get(tag)
            else:
                name = "rigid" if tag == "eq19" else None
            if name is not None:
                series[name].append((energy(str(r["run"])), float(v)))
        for b in bound:
            if abs(float(b["clearance_m"]) - clearance) < 1e-9:
                v = b.get(bkey) if b.get("feasible") else None
                series["swing bound"].append((float(b["energy"]), float(v) if v is not None else np.nan))
        out[key] = {n: np.array(sorted(v)).T.reshape(2, -1) for n, v in series.items()}
    return out


def plot_cot_vs_energy(runs: Sequence[Mapping[str, Any]], bound: Sequence[Mapping[str, Any]], path: str | Path,
                       clearance: float = 0.015, note: str = "") -> Path:
    """Cost of transport against E^d (trot): elastic with eq. (19)'s swing and with the planned one, rigid, and the
    swing's bound at ``clearance`` (the swing alone: the least cost of a pair's swing within the path family,
    :mod:`wbc_modes.control.swing.path`), one panel per measure (:data:`COT_MEASURES`).

    Args:
        runs, bound: The efficiency report's rows (:func:`cot_vs_energy_data`).
        path: PNG to write.
        clearance: The bound's clearance [m].
        note: The commit and settings that made the numbers (printed under the title).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = cot_vs_energy_data(runs, bound, clearance)
    style = {"elastic, eq. (19)": ("o-", "C0"), "elastic, planned swing": ("^-", "C1"), "rigid": ("s--", "C2"),
             "swing bound": ("x:", "k")}
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for ax, (key, _, label) in zip(axes, COT_MEASURES):
        for name, (fmt, color) in style.items():
            E, c = data[key][name]
            if E.size:
                lab = f"{name} ({1000 * clearance:.0f} mm, swing only)" if name == "swing bound" else name
                ax.plot(E, c, fmt, color=color, label=lab)
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("E^d [J]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("cost of transport")
    axes[0].legend(fontsize=7)
    title = "trot: cost of transport against the energy, elastic and rigid"
    return save_figure(fig, path, title + (f"\n{note}" if note else ""))
