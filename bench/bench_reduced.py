"""Reduced hybrid simulator benchmark: real-time factor of the Fig. 8 run (E^d = 14 J, 10 s, 2 ms frames).

Merges the section ``"reduced"`` into bench/results.json (other sections are kept):

* ``reduced_rtf`` — simulated / wall time of the scenario's stepping (``ReducedScenario.step`` at 500 Hz:
  the simulator plus its history, what ``wbc-modes run reduced --no-record`` spends outside the frames);
* ``reduced_rtf_with_frames`` — the same with ``frame()`` built every tick (the runner's loop, no log);
* ``sim_rtf_new`` / ``sim_rtf_old`` and ``speedup`` — the bare simulator (``advance_to`` every 2 ms) now and
  as it was at the reference commit (the scipy ``solve_ivp`` version, loaded from git), in the same run.

The new simulator's timings are the best of ``--repeat`` runs (the machine is shared); the old one runs once.

    .venv/bin/python bench/bench_reduced.py [--duration 10] [--no-old]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT / "tests" / "fixtures"))

from results_io import update_results  # noqa: E402

FRAME_DT = 2e-3  # [s]


def _bare(sim_cls, energy: float, duration: float) -> tuple[float, int]:
    """Wall time [s] of ``advance_to`` every frame over ``duration``, and the strides."""
    import record_hybrid_reference as ref

    sim = ref.build(sim_cls, energy, 1, [])
    n = int(round(duration / FRAME_DT))
    t0 = time.perf_counter()
    for k in range(1, n + 1):
        sim.advance_to(k * FRAME_DT)
    return time.perf_counter() - t0, len(sim.touchdowns)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    ap.add_argument("--energy", type=float, default=14.0, help="E^d [J]")
    ap.add_argument("--no-old", action="store_true", help="skip the reference (scipy) simulator")
    ap.add_argument("--repeat", type=int, default=3, help="runs of the new simulator (the best is kept)")
    args = ap.parse_args(argv)
    from sim.hybrid import HybridSimulator
    from sim.scenarios import ScenarioConfig, make_scenario

    cfg = ScenarioConfig("reduced", energy=args.energy, duration=args.duration)
    t_setup = time.perf_counter()
    make_scenario(ScenarioConfig("reduced", energy=args.energy, duration=0.1))  # compiles / loads the kernels
    first_setup = time.perf_counter() - t_setup

    wall = wall_frames = new_wall = float("inf")
    for _ in range(args.repeat):  # best of n: the machine is shared
        t_setup = time.perf_counter()
        sc = make_scenario(cfg)
        setup = time.perf_counter() - t_setup
        t0 = time.perf_counter()
        while sc.step():
            pass
        wall = min(wall, time.perf_counter() - t0)
        sc2 = make_scenario(cfg)
        t0 = time.perf_counter()
        while sc2.step():
            sc2.frame()
        wall_frames = min(wall_frames, time.perf_counter() - t0)
        w, strides = _bare(HybridSimulator, args.energy, args.duration)
        new_wall = min(new_wall, w)
    summ = sc.summary()
    data = {
        "scenario": f"reduced {args.energy:g} J, {args.duration:g} s, frames every {FRAME_DT * 1e3:g} ms",
        "sim_time_s": float(sc.time),
        "wall_time_s": wall,
        "reduced_rtf": float(sc.time / wall),
        "wall_time_with_frames_s": wall_frames,
        "reduced_rtf_with_frames": float(sc2.time / wall_frames),
        "setup_time_s": setup,
        "first_setup_time_s": first_setup,
        "strides": summ["strides"],
        "fell": summ["fell"],
        "mean_speed": summ["mean_speed"],
        "planned_speed": summ["planned_speed"],
        "energy_error_rel": summ["energy_error_rel"],
        "rhs_evaluations": int(sc.sim.n_rhs),
        "repeats": args.repeat,
        "sim_wall_new_s": new_wall,
        "sim_rtf_new": args.duration / new_wall,
    }
    if not args.no_old:
        import record_hybrid_reference as ref

        old = ref.load_reference_module()
        old_wall, old_strides = _bare(old.HybridSimulator, args.energy, args.duration)
        data.update({
            "reference_commit": ref.REFERENCE_COMMIT,
            "sim_wall_old_s": old_wall,
            "sim_rtf_old": args.duration / old_wall,
            "speedup": old_wall / new_wall,
            "strides_old": old_strides,
        })
    path = update_results("reduced", data)
    for k in ("reduced_rtf", "reduced_rtf_with_frames", "sim_rtf_new", "sim_rtf_old", "speedup"):
        if k in data:
            print(f"{k}: {data[k]:.1f}")
    print(f"wrote {path}")
    return 0 if strides == summ["strides"] else 1


if __name__ == "__main__":
    sys.exit(main())
