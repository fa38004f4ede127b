"""Closed-loop benchmark: real-time factor with and without recording, against a bare PyBullet loop; start-up.

Merges the section ``"closed_loop"`` into bench/results.json:

* ``bare_pybullet``: the same world (robot, ground, 1 kHz) stepped with zero motor torques and no springs for
  the run's length — what PyBullet alone costs (``physics_step_median_us`` is its median step);
* ``rtf_no_record`` / ``rtf_record``: a 20 s trot at 14 J through :func:`sim.runner.run_scenario` (the CLI's
  path), without and with a Rerun recording (``recording_cost`` = 1 − rtf_record / rtf_no_record);
* ``wall_over_bare``: that run's wall time over the bare loop's;
* ``controller_over_physics``: median controller tick / median physics step of the closed loop;
* ``startup_s``: ``wbc-modes run trot --duration 0.01`` as a subprocess with a warm manifold cache and cached
  bytecode (interpreter, imports, robot, controller, first ticks), median of 3; ``startup_first_s``: the first
  of those calls;
  ``startup_cold_cache_s``: the same with an empty cache (a fresh machine's first run: manifold and plans computed).

Each of the bare loop, the run and the recorded run is measured ``--repeat`` times (default 3), alternated in
rounds, and the fastest of each kept (``rtf_rounds`` lists every round's): single runs on a shared machine
crossed (the recorded run faster than the plain one).

    .venv/bin/python bench/bench_closed_loop.py [--duration 20] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from results_io import update_results  # noqa: E402


def bare_pybullet(duration: float) -> dict[str, float]:
    """Step the robot's world with zero torques (no springs, no controller) for ``duration`` [s]."""
    from sim.world import PyBulletWorld
    from wbc_modes.robot import description as robots

    desc = robots.load("elastic_quadruped")
    with PyBulletWorld(desc, dt=1e-3, springs=None) as world:
        world.reset(world.default_q0())
        zeros = np.zeros(8)
        n = round(duration / world.dt)
        steps = np.zeros(n)
        t0 = time.perf_counter()
        for k in range(n):
            s = time.perf_counter()
            world.read()
            world.apply(zeros)
            steps[k] = time.perf_counter() - s
        wall = time.perf_counter() - t0
    return {"wall_time_s": wall, "rtf": duration / wall, "step_median_us": float(np.median(steps) * 1e6)}


def closed_loop(duration: float, record: bool) -> dict[str, float]:
    """A trot at 14 J through the runner (CLI path), optionally recorded."""
    from sim.runner import run_scenario
    from sim.scenarios import ScenarioConfig

    with tempfile.TemporaryDirectory() as d:
        cfg = ScenarioConfig("trot", energy=14.0, duration=duration, options={"qp_save_dir": None})
        t0 = time.perf_counter()
        res = run_scenario(cfg, record=str(Path(d) / "trot.rrd") if record else None, progress=False,
                           json_path=None, keep_log=False)  # as `wbc-modes run` without --plots
        wall = time.perf_counter() - t0
    s = res.summary
    loop = float(s["wall_time_s"])  # the loop alone (the scenario's clock; setup excluded)
    return {"wall_time_s": loop, "rtf": duration / loop, "wall_with_setup_s": wall, "fell": bool(s.get("fell")),
            "controller_tick_time_median_s": s.get("controller_tick_time_median_s"),
            "physics_step_time_median_s": s.get("physics_step_time_median_s")}


def startup(n: int = 3, cache_dir: str | None = None) -> list[float]:
    """Wall time of ``wbc-modes run trot --duration 0.01`` as a fresh process [s], ``n`` times (``cache_dir``:
    the manifold / plan cache to use, e.g. an empty one for a fresh machine's first run).

    Bytecode is cached as a normal install has it, also where the environment sets ``PYTHONDONTWRITEBYTECODE``
    (each start would otherwise compile the project's modules again)."""
    out = []
    exe = str(Path(sys.executable).with_name("wbc-modes"))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    if cache_dir:
        env["WBC_MODES_CACHE"] = cache_dir
    for _ in range(n):
        t0 = time.perf_counter()
        subprocess.run([exe, "run", "trot", "--energy", "14", "--duration", "0.01", "--no-record", "--no-progress",
                        "--outdir", tempfile.gettempdir()], check=True, capture_output=True, env=env)
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=3,
                    help="rounds of (bare loop, run, recorded run), alternated; the fastest of each is kept")
    args = ap.parse_args()
    rounds = [(bare_pybullet(args.duration), closed_loop(args.duration, record=False),
               closed_loop(args.duration, record=True)) for _ in range(max(1, args.repeat))]
    bare = min((r[0] for r in rounds), key=lambda b: b["wall_time_s"])
    plain = min((r[1] for r in rounds), key=lambda b: b["wall_time_s"])
    rec = min((r[2] for r in rounds), key=lambda b: b["wall_time_s"])
    st = startup()
    with tempfile.TemporaryDirectory() as empty:
        cold = startup(1, empty)[0]  # a fresh machine: the manifold and the plans are computed first
    tick = plain["controller_tick_time_median_s"]
    phys = plain["physics_step_time_median_s"]
    data = {
        "scenario": f"trot 14 J, {args.duration:g} s",
        "rounds": len(rounds),
        "rtf_rounds": [[r[1]["rtf"], r[2]["rtf"]] for r in rounds],
        "bare_pybullet": bare,
        "no_record": plain,
        "record": rec,
        "physics_step_median_us": bare["step_median_us"],
        "closed_loop_physics_step_median_us": None if phys is None else phys * 1e6,
        "controller_over_physics": None if tick is None or phys is None else tick / phys,
        "rtf_no_record": plain["rtf"],
        "rtf_record": rec["rtf"],
        "recording_cost": 1.0 - rec["rtf"] / plain["rtf"],
        "wall_over_bare": plain["wall_time_s"] / bare["wall_time_s"],
        "startup_s": float(np.median(st)),
        "startup_first_s": st[0],
        "startup_cold_cache_s": cold,
        "targets": {"rtf_no_record": ">= 6", "recording_cost": "<= 0.2", "wall_over_bare": "<= 3",
                    "startup_s": "<= 1"},
    }
    update_results("closed_loop", data)
    for k in ("physics_step_median_us", "controller_over_physics", "rtf_no_record", "rtf_record", "recording_cost",
              "wall_over_bare", "startup_s"):
        print(f"{k:28s} {data[k]}")


if __name__ == "__main__":
    main()
