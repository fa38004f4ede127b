"""Commanded-locomotion benchmark: the tick of each stage of a commanded run beside the physics step.

Runs the short timeline (docs/timelines/short.toml: stand, the hop, trot, a speed change, the switch to the pronk,
the stop) on the full robot in PyBullet and merges the section ``"commands"`` into bench/results.json: per stage
of :class:`~wbc_modes.control.command.LocomotionController` (``stand``, ``hop``, ``catch``, ``gait``) the tick time
``ControlOutput.tick_time`` (median, p99, max) and, as the same-run reference, the physics step's; the ticks
slower than 1 ms; the run's real-time factor.  No planning happens inside these ticks (a command plans the
energies it will visit when it is given): ``max_us`` says whether that holds.

    .venv/bin/python bench/bench_commands.py
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from results_io import timed_run, update_results

TIMELINE = ROOT / "docs" / "timelines" / "short.toml"


def stats(x: np.ndarray) -> dict[str, float]:
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return {}
    return {"median_us": float(np.median(x) * 1e6), "p99_us": float(np.percentile(x, 99) * 1e6),
            "max_us": float(x.max() * 1e6), "n": int(x.size)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--timeline", default=str(TIMELINE))
    ap.add_argument("--no-write", action="store_true", help="print only, do not update bench/results.json")
    args = ap.parse_args(argv)

    from sim.scenarios import make_scenario
    from sim.scenarios.commands import STAGES, commands_config

    sc, setup, wall = timed_run(lambda: make_scenario(commands_config(args.timeline, options={"qp_save_dir": None})))
    n = sc.ticks
    tick = sc.log["tick_time"][:n]
    phys = sc.log["physics_time"][:n]
    stage = sc.log["stage"][:n]
    s = sc.summary()
    data = {
        "timeline": str(Path(args.timeline).resolve().relative_to(ROOT)),
        "sim_time_s": float(n * sc.dt),
        "wall_time_s": wall,
        "setup_time_s": setup,
        "real_time_factor": float(n * sc.dt / wall),
        "tick": {name: stats(tick[stage == i]) for i, name in enumerate(STAGES)},
        "physics_step": stats(phys),
        "ticks_over_1ms": int(np.sum(tick > 1e-3)),
        "final_state": s["final_state"],
        "fell": bool(s["fell"]),
        "note": "tick = LocomotionController.step by stage (stand/hop/catch: the posture's QP; gait: the gait's "
                "WholeBodyController); physics_step = PyBullet's step in the same run",
    }
    for name, st in data["tick"].items():
        if st:
            print(f"{name:6s} tick median {st['median_us']:6.0f} us, p99 {st['p99_us']:6.0f}, max {st['max_us']:7.0f}"
                  f" ({st['n']} ticks)")
    print(f"physics step median {data['physics_step']['median_us']:.0f} us; ticks > 1 ms: {data['ticks_over_1ms']}; "
          f"real-time factor {data['real_time_factor']:.2f}; final {data['final_state']}")
    if not args.no_write:
        print("->", update_results("commands", data))
    return 0


if __name__ == "__main__":
    sys.exit(main())
