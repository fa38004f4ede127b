"""Speed sweep benchmark: measured vs planned speed of trot and pronk, the default preset, E^d 9.5–20 J in 0.25 J.

Issue 11 item 1: a sweep of E^d over the whole range gives a speed curve that is monotonic and within 10 % of the
planner's.  Every energy is one short run from rest (the scenario's start-up ramp 10 J → E^d at 1 J per
touch-down).  The speed is measured from ``t₀ = max(2 s, t_reach)`` to the end, with ``t_reach`` the first tick
whose E^d equals the target (the ramp has finished; the summary's own window starts at 2 s, which can be
before the end of the ramp at high energies: at 70ee2db the trot's 20 J ramp ended at 2.24 s, at f2036e0 every
ramp ends by 1.65 s).  Per run: measured speed, planned speed (``summary["planned_speed"]``),
ratio, fell / fall time, max |φ| and energy RMS error over the same window, t_reach.

Per gait the report holds: ``monotonic`` (speed strictly increasing with E^d over the non-falling runs) and,
where not, the pairs of neighbouring energies where it drops; ``ratio_min`` / ``ratio_max``; ``within_10pct``;
``falls`` (energies that fell, with their times); ``non_falling_range``.

Writes its own JSON (``bench/data/speed_sweep.json``, not bench/results.json) and the figure
``docs/range/fig_speed_sweep.png`` (:func:`sim.figures.speed_sweep.plot_speed_sweep`).

    .venv/bin/python bench/bench_speed_sweep.py [--duration 6] [--quick] [--gaits trot pronk] [--preset default]
        [--controller '{"pronk": {"swing": {"fit_attack_length": 0.005}}}' --out X.json --figure X.png]

``--preset``: the scenario's ``preset`` option (default ``default``, the physics-derived swing settings since
commit f2036e0; ``anchored``: the schedules measured at 10 / 14 J; a non-default preset's sweep also needs
``--out`` / ``--figure``, else it is written to the quick files).
``--quick`` (or ``WBC_BENCH_QUICK=1``): a few energies only (9.5, 10, 12, 14, 16 J), written to
``bench/data/speed_sweep_quick.json`` and ``bench/data/fig_speed_sweep_quick.png`` (the full sweep's files stay).
One simulation at a time (≈ 3.4 s wall per 6 s run on the 2-core machine; the full sweep ≈ 5 min).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import subprocess
import sys
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from results_io import update_results

OUT = ROOT / "bench" / "data" / "speed_sweep.json"
FIGURE = ROOT / "docs" / "range" / "fig_speed_sweep.png"
OUT_QUICK = ROOT / "bench" / "data" / "speed_sweep_quick.json"
FIGURE_QUICK = ROOT / "bench" / "data" / "fig_speed_sweep_quick.png"

E_MIN, E_MAX, E_STEP = 9.5, 20.0, 0.25
QUICK_ENERGIES = (9.5, 10.0, 12.0, 14.0, 16.0)
#: The issue's speed tolerance (|v / v_planned − 1| ≤ 10 %).
TOLERANCE = 0.10


def energies(quick: bool = False) -> list[float]:
    """The swept E^d [J]: 9.5–20 J in 0.25 J steps (``quick``: :data:`QUICK_ENERGIES`)."""
    if quick:
        return list(QUICK_ENERGIES)
    n = round((E_MAX - E_MIN) / E_STEP)
    return [round(E_MIN + k * E_STEP, 4) for k in range(n + 1)]


def measure(gait: str, energy: float, duration: float, preset: str = "default",
            transient: float | None = None, controller: dict[str, Any] | None = None) -> dict[str, Any]:
    """One run from rest; speed (and max |φ|, energy RMS) over ``t ≥ max(transient, t_reach)`` (see the docstring).

    Args:
        gait: ``"trot"`` or ``"pronk"``.
        energy: E^d [J].
        duration: Simulated time [s].
        preset: Controller preset variant (scenario option ``preset``).
        transient: Start of the window at the earliest [s] (default: the summary's ``TRANSIENT``, 2 s).
        controller: Controller overrides (scenario option ``controller``, e.g. ``{"swing": {"kp": 5.0}}``).
    """
    from sim.metrics import speed_between
    from sim.scenarios import ScenarioConfig, make_scenario
    from sim.scenarios.robot_summary import TRANSIENT

    transient = TRANSIENT if transient is None else float(transient)
    t_wall = time.perf_counter()
    options: dict[str, Any] = {"preset": preset, "qp_save_dir": None}
    if controller:
        options["controller"] = controller
    sc = make_scenario(ScenarioConfig(gait, energy=energy, duration=duration, options=options))
    while sc.step():
        pass
    s = sc.summary()
    log = sc.log
    t, x, phi, E, Ed = log["t"], log["q"][:, 0], log["q"][:, 2], log["E"], log["E_d"]
    reached = np.nonzero(Ed >= energy - 1e-9)[0]
    t_reach = float(t[reached[0]]) if reached.size else None
    t0 = max(transient, t_reach) if t_reach is not None else None
    row: dict[str, Any] = {
        "gait": gait, "energy": energy, "preset": preset, "duration": duration, "controller": controller or None,
        "planned_speed": s["planned_speed"], "fell": bool(s["fell"]), "fall_reason": s.get("fall_reason"),
        "sim_time": s["sim_time"], "strides": s["strides"], "t_reach": t_reach, "window_from_s": t0,
        "summary_mean_speed": s.get("mean_speed"), "wall_s": time.perf_counter() - t_wall,
        "speed": None, "ratio": None, "window_s": None, "max_abs_pitch_deg": None, "energy_rms_error_rel": None,
    }
    if t0 is not None and not s["fell"]:
        sel = t >= t0
        v = speed_between(t, x, t0, float(t[-1]))
        if v is not None:
            row["speed"] = v
            row["ratio"] = v / s["planned_speed"]
            row["window_s"] = float(t[-1] - t0)
            row["max_abs_pitch_deg"] = float(np.degrees(np.max(np.abs(phi[sel]))))
            row["energy_rms_error_rel"] = float(np.sqrt(np.mean(((E[sel] - Ed[sel]) / Ed[sel]) ** 2)))
    return row


def analyse(rows: list[dict[str, Any]], tolerance: float = TOLERANCE) -> dict[str, Any]:
    """Per-gait report of one gait's rows (sorted by energy): monotonic, ratio range, falls (see the docstring)."""
    rows = sorted(rows, key=lambda r: r["energy"])
    ok = [r for r in rows if not r["fell"] and r["speed"] is not None]
    drops = [{"from": a["energy"], "to": b["energy"], "speed_from": a["speed"], "speed_to": b["speed"]}
             for a, b in itertools.pairwise(ok) if not b["speed"] > a["speed"]]
    ratios = [r["ratio"] for r in ok]
    outside = [{"energy": r["energy"], "ratio": r["ratio"]} for r in ok if abs(r["ratio"] - 1.0) > tolerance]
    falls = [{"energy": r["energy"], "t": r["sim_time"], "reason": r["fall_reason"]} for r in rows if r["fell"]]
    unmeasured = [r["energy"] for r in rows if not r["fell"] and r["speed"] is None]
    fell_e = [f["energy"] for f in falls]
    return {
        "n_runs": len(rows),
        "n_measured": len(ok),
        "non_falling_range": [ok[0]["energy"], ok[-1]["energy"]] if ok else None,
        "non_falling_contiguous": bool(ok) and not any(ok[0]["energy"] < e < ok[-1]["energy"] for e in fell_e),
        "monotonic": bool(ok) and not drops,
        "drops": drops,
        "ratio_min": min(ratios) if ratios else None,
        "ratio_max": max(ratios) if ratios else None,
        "ratio_min_at": ok[int(np.argmin(ratios))]["energy"] if ratios else None,
        "ratio_max_at": ok[int(np.argmax(ratios))]["energy"] if ratios else None,
        "within_10pct": bool(ok) and not outside,
        "outside_10pct": outside,
        "falls": falls,
        "unmeasured": unmeasured,
        "max_abs_pitch_deg_max": max((r["max_abs_pitch_deg"] for r in ok), default=None),
        "energy_rms_error_rel_max": max((r["energy_rms_error_rel"] for r in ok), default=None),
    }


def _git_head() -> str | None:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def _fmt(v: Any, f: str) -> str:
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, f)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=6.0, help="simulated time per run [s] (default 6)")
    ap.add_argument("--quick", action="store_true", default=os.environ.get("WBC_BENCH_QUICK", "") not in ("", "0"),
                    help=f"only E^d in {QUICK_ENERGIES} (also WBC_BENCH_QUICK=1)")
    ap.add_argument("--gaits", nargs="+", default=["trot", "pronk"], choices=["trot", "pronk"])
    ap.add_argument("--preset", default="default", help="scenario preset (default: default)")
    ap.add_argument("--energies", type=float, nargs="+", help="explicit E^d list [J] (overrides --quick)")
    ap.add_argument("--controller", type=json.loads, default={},
                    help='controller overrides per gait, JSON: {"trot": {"swing": {...}}, "pronk": {...}} '
                         "(a variant's measurement: then also give --out and --figure)")
    ap.add_argument("--out", type=Path, help="JSON to write (default bench/data/speed_sweep[_quick].json)")
    ap.add_argument("--figure", type=Path, help="PNG to write (default docs/range/fig_speed_sweep.png; quick: "
                                                "bench/data/fig_speed_sweep_quick.png)")
    args = ap.parse_args(argv)
    es = args.energies or energies(args.quick)
    partial = args.quick or bool(args.energies) or bool(args.controller) or args.preset != "default"
    out = args.out or (OUT_QUICK if partial else OUT)
    fig = args.figure or (FIGURE_QUICK if partial else FIGURE)
    t_start = time.perf_counter()
    rows: list[dict[str, Any]] = []
    for gait in args.gaits:
        for e in es:
            try:
                r = measure(gait, e, args.duration, args.preset, controller=args.controller.get(gait))
            except Exception as exc:  # noqa: BLE001 - a crashed run is recorded, the sweep goes on
                traceback.print_exc()
                r = {"gait": gait, "energy": e, "preset": args.preset, "duration": args.duration, "fell": True,
                     "fall_reason": f"crashed: {type(exc).__name__}: {exc}", "sim_time": 0.0, "speed": None,
                     "ratio": None, "planned_speed": None}
            rows.append(r)
            fell = f"FELL {r['sim_time']:.2f} s" if r["fell"] else ""
            print(f"{gait:5s} {e:6.2f} J  v {_fmt(r['speed'], '.3f')} / {_fmt(r['planned_speed'], '.3f')} m/s  "
                  f"ratio {_fmt(r['ratio'], '.3f')}  {fell}", flush=True)
    report = {g: analyse([r for r in rows if r["gait"] == g]) for g in args.gaits}
    data = {
        "description": "trot / pronk from rest, E^d sweep; speed over t >= max(2 s, t_reach) (bench_speed_sweep.py)",
        "preset": args.preset, "duration_s": args.duration, "energies": es, "quick": partial,
        "controller": args.controller or None, "tolerance": TOLERANCE, "git_head": _git_head(), "wall_time_s": time.perf_counter() - t_start,
        "report": report, "runs": rows,
    }
    update_results("speed_sweep", data, path=out)
    from sim.figures.speed_sweep import plot_speed_sweep

    plot_speed_sweep(data, fig)
    for g, rep in report.items():
        print(f"{g}: monotonic {'yes' if rep['monotonic'] else 'no ' + str([(d['from'], d['to']) for d in rep['drops']])}"
              f", ratio {_fmt(rep['ratio_min'], '.3f')}–{_fmt(rep['ratio_max'], '.3f')}"
              f", within 10 %: {'yes' if rep['within_10pct'] else 'no'}"
              f", falls: {[f['energy'] for f in rep['falls']] or 'none'}")
    print(f"wrote {out} and {fig}")
    return data


if __name__ == "__main__":
    main()
