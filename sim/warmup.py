"""Compile the numba kernels once, when the project is installed (``make`` runs ``python -m sim.warmup`` after
``pip install``), instead of in the first runs that need them.

Every kernel is compiled with ``cache=True``: the machine code is written next to its module (``__pycache__``)
and later processes load it.  Without this step the first processes after an install compile them instead —
the first ``make demo``, or ``make test``, whose workers and commands each compile the kernels they reach until
one of them has written the cache (the times: docs/guides/performance.md).  It runs what reaches every kernel:
the shooting of a short stretch of the swing manifold (into a temporary directory), a short trot and pronk of the
paper's robot in the simulator (the tick's kernels, the plant's springs; their plans go into the user's cache, as a
first run's would), and the reduced model's hybrid simulator.

Usage: ``python -m sim.warmup``.
"""

from __future__ import annotations

import sys
import tempfile
import time


def main() -> int:
    """Run the warm-up (see the module docstring); prints the time it took."""
    t0 = time.perf_counter()
    from sim.scenarios import ScenarioConfig, make_scenario
    from wbc_modes import ReducedModel, SagittalParams, compute_eigenmanifold

    with tempfile.TemporaryDirectory(prefix="wbc_modes_warmup_") as folder:  # the shooting kernels
        compute_eigenmanifold(ReducedModel(SagittalParams.paper()), "swing", (9.0, 10.0), cache_dir=folder)
    for gait in ("trot", "pronk"):  # the tick's and the plant's kernels
        sc = make_scenario(ScenarioConfig(gait, duration=0.3, options={"qp_save_dir": None}))
        while sc.step():
            pass
        sc.summary()
    sc = make_scenario(ScenarioConfig("reduced", energy=12.0, duration=0.3))  # the hybrid simulator's
    while sc.step():
        pass
    sc.summary()
    print(f"kernels compiled and cached in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
