"""Benchmark: time to compute the swing eigenmanifold (Table I, 8.8–20 J, >= 50 orbits).

Target (issue 2): <= 2 s on the 2-core machine.  Also reports the cache-load time and the ratio of
the two, measured in the same run.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from results_io import update_results  # noqa: E402

from wbc_modes import ReducedModel, compute_eigenmanifold  # noqa: E402

TARGET_S = 2.0


def main(repeats: int = 5) -> dict:
    model = ReducedModel()
    compute_eigenmanifold(model, "swing", (8.8, 20.0), cache=False)  # warm-up (imports, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        man = compute_eigenmanifold(model, "swing", (8.8, 20.0), cache=False)
        times.append(time.perf_counter() - t0)
    with tempfile.TemporaryDirectory() as d:
        compute_eigenmanifold(model, "swing", (8.8, 20.0), cache_dir=d)
        t0 = time.perf_counter()
        compute_eigenmanifold(model, "swing", (8.8, 20.0), cache_dir=d)
        t_load = time.perf_counter() - t0
    rep = man.report()
    data = {
        "swing_family_compute_s": {"min": min(times), "median": statistics.median(times), "all": times},
        "target_s": TARGET_S,
        "meets_target": min(times) <= TARGET_S,
        "cache_load_s": t_load,
        "compute_to_load_ratio": statistics.median(times) / t_load,
        "n_orbits": rep["n_orbits"],
        "max_residual": rep["max_residual"],
        "max_energy_drift": rep["max_energy_drift"],
        "max_abs_phi": rep["max_abs_phi"],
        "fit_error_z_m": rep["fit_error"]["z"],
        "fit_error_zdot_mps": rep["fit_error"]["zdot"],
        "continuation": rep["continuation"],
    }
    update_results("modes", data)
    print(f"swing eigenmanifold: min {min(times):.3f} s, median {statistics.median(times):.3f} s "
          f"(target {TARGET_S} s); cache load {t_load * 1e3:.1f} ms")
    return data


if __name__ == "__main__":
    main()
