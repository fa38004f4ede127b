"""proxsuite's builds for the torque QP: the portable one (the default, bit-reproducible) against the native one.

One process can hold one proxsuite build (``wbc_modes/control/qp/backend.py``), so each measurement is a child
process with ``WBC_MODES_PROXSUITE`` set, the two builds alternating ``--repeat`` times (the machine is shared:
each problem keeps its fastest time over the repeats).  Per build:

* the warm-started solve time of :class:`wbc_modes.control.qp.TorqueQP` (the controller's default settings)
  over the recorded stance QPs of bench/data/qp_recorded_{trot,pronk}.npz, in order;
* reproducibility: the first recorded QP solved by ``--fresh`` fresh solvers with the heap shifted between
  them (a new ProxQP object of random size and a numpy buffer kept alive each time): how many different
  solutions (bitwise) came out.

Merges the section ``"qp_build"`` into bench/results.json.

    .venv/bin/python bench/bench_qp_build.py [--repeat 3] [--fresh 300]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from results_io import update_results  # noqa: E402

DATA = ROOT / "bench" / "data"
BUILDS = ("portable", "native")


def child(fresh: int) -> dict[str, object]:
    """In the child: times per problem [s] and the number of distinct fresh solutions."""
    import time

    from wbc_modes.control.qp import TorqueQP, backend
    from wbc_modes.control.qp.record import load_problems

    times: list[float] = []
    for gait in ("trot", "pronk"):
        problems, _ = load_problems(DATA / f"qp_recorded_{gait}.npz")
        solver = TorqueQP()
        for p in problems:
            t0 = time.perf_counter()
            solver.solve(p)
            times.append(time.perf_counter() - t0)
    proxsuite = backend.load()
    p = problems[0]
    rng = np.random.default_rng(0)
    keep, seen = [], set()
    for _ in range(fresh):
        keep.append(proxsuite.proxqp.dense.QP(int(rng.integers(2, 40)), 1, 1))
        keep.append(np.empty(int(rng.integers(1, 3000))))
        sol = TorqueQP().solve(p)
        seen.add(sol.tau.tobytes())
    return {"build": backend.build(), "times": times, "distinct": len(seen)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="alternations of the two builds")
    ap.add_argument("--fresh", type=int, default=300, help="fresh solves of one QP for the reproducibility count")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--no-write", action="store_true", help="do not update bench/results.json")
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.fresh)))
        return 0
    best: dict[str, np.ndarray] = {}
    out: dict[str, dict[str, object]] = {}
    for _ in range(args.repeat):
        for b in BUILDS:
            env = {**os.environ, "WBC_MODES_PROXSUITE": b}
            res = subprocess.run([sys.executable, __file__, "--child", "--fresh", str(args.fresh)], env=env,
                                 capture_output=True, text=True, check=True, cwd=ROOT)
            r = json.loads(res.stdout.strip().splitlines()[-1])
            t = np.asarray(r["times"])
            best[b] = t if b not in best else np.minimum(best[b], t)
            d = out.setdefault(b, {"module": r["build"], "distinct_fresh_solutions": []})
            d["distinct_fresh_solutions"].append(int(r["distinct"]))  # type: ignore[union-attr]
    for b in BUILDS:
        out[b]["solve_median_us"] = float(np.median(best[b]) * 1e6)
        out[b]["solve_p99_us"] = float(np.percentile(best[b], 99) * 1e6)
    section = {**out, "n_problems": int(best[BUILDS[0]].size), "fresh_solves": args.fresh, "repeat": args.repeat,
               "portable_over_native": out["portable"]["solve_median_us"] / out["native"]["solve_median_us"]}
    print(json.dumps(section, indent=2))
    if not args.no_write:
        update_results("qp_build", section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
