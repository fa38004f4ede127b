"""Whole-body controller benchmark: controller tick time, torque-QP solve time, real-time factor.

Runs the 14 J trot on the full robot in PyBullet for a few simulated seconds and merges the section
``"controller"`` into bench/results.json (other sections are kept).

    .venv/bin/python bench/bench_controller.py [--duration 5]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from results_io import update_results


def stats(x: np.ndarray) -> dict[str, float]:
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return {}
    return {"mean_us": float(x.mean() * 1e6), "median_us": float(np.median(x) * 1e6),
            "p99_us": float(np.percentile(x, 99) * 1e6), "max_us": float(x.max() * 1e6), "n": int(x.size)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--duration", type=float, default=5.0, help="simulated time per run [s]")
    ap.add_argument("--energy", type=float, default=14.0)
    args = ap.parse_args(argv)
    from sim.scenarios import ScenarioConfig, make_scenario

    t_setup = time.perf_counter()
    sc = make_scenario(ScenarioConfig("trot", energy=args.energy, duration=args.duration))
    setup = time.perf_counter() - t_setup
    t0 = time.perf_counter()
    while sc.step():
        pass
    wall = time.perf_counter() - t0
    n = sc.ticks
    tick = sc.log_tick_time[:n]
    stance = sc.log_stance[:n] > 0
    qp = sc.log_qp_time[:n][stance]
    s = sc.summary()
    data = {
        "scenario": f"trot {args.energy:g} J",
        "sim_time_s": float(n * sc.dt),
        "wall_time_s": wall,
        "setup_time_s": setup,
        "real_time_factor": float(n * sc.dt / wall),
        "controller_tick": stats(tick),
        "controller_tick_stance": stats(tick[stance]),
        "controller_tick_flight": stats(tick[~stance]),
        "qp_solve": stats(qp),
        "qp_inits": int(sc.ctrl.qp.solver.n_inits),
        "qp_solves": int(sc.ctrl.qp.solver.n_solves),
        "qp_fallbacks": int(sc.ctrl.qp.solver.n_fallbacks),
        "fell": bool(s["fell"]),
        "note": "tick = controller.step only (phase, mode controller, QP build + solve); RTF includes PyBullet",
    }
    path = update_results("controller", data)
    print(f"controller tick mean {data['controller_tick']['mean_us']:.0f} us, QP mean {data['qp_solve']['mean_us']:.0f} us"
          f" (p99 {data['qp_solve']['p99_us']:.0f} us), real-time factor {data['real_time_factor']:.2f} -> {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
