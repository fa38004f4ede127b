"""Benchmark: time to compute the swing eigenmanifold (Table I, 8.8–20 J, >= 50 orbits).

Target (issue 2): <= 2 s on the 2-core machine.  Also reports the cache-load time and the ratio of
the two, measured in the same run; the compiled shooting integrator against the numpy loop it replaced on one
Newton sweep's batch (15 orbits with 3 sensitivity columns, 50 steps; same run, fastest of ``repeats``); and
one spring design search of the paper's robot from an empty manifold cache (``wbc-modes design --robot
elastic_quadruped --speeds 0.5 1.1``).
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from results_io import update_results  # noqa: E402

from wbc_modes import ReducedModel, compute_eigenmanifold  # noqa: E402

TARGET_S = 2.0


def integrator_ratio(model: ReducedModel, repeats: int) -> dict:
    """The kernel and the numpy loop on the same batch (fastest of ``repeats`` each) [s]."""
    from wbc_modes.modes import _shooting_kernel as kernel
    from wbc_modes.modes.shooting import _tableau

    A, bw, _ = _tableau()
    B = 15
    q0 = model.equilibrium() + np.linspace(0.005, 0.04, B)[:, None] * np.array([1.0, 0.1, 0.0])
    Y0 = np.concatenate([q0[:, :, None], np.broadcast_to(np.eye(3), (B, 3, 3))], axis=2)
    V0, t = np.zeros_like(Y0), np.full(B, 0.12)
    kernel.integrate_batch(model, Y0, V0, t, 50, A, bw, False)  # compile / load the kernel
    k_t, n_t = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        kernel.integrate_batch(model, Y0, V0, t, 50, A, bw, False)
        k_t.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        kernel.integrate_numpy(model, Y0, V0, t, 50, A, bw)
        n_t.append(time.perf_counter() - t0)
    return {"kernel_s": min(k_t), "numpy_s": min(n_t), "numpy_over_kernel": min(n_t) / min(k_t),
            "batch": [B, 3, 4], "steps": 50}


def design_search_s() -> float:
    """One design search of the paper's robot for 0.5–1.1 m/s at μ = 0.8 from an empty manifold cache [s]."""
    import os

    from wbc_modes.design import design_springs

    old = os.environ.get("WBC_MODES_CACHE")
    with tempfile.TemporaryDirectory() as d:
        os.environ["WBC_MODES_CACHE"] = d
        try:
            t0 = time.perf_counter()
            design_springs("elastic_quadruped", (0.5, 1.1), 0.8)
            return time.perf_counter() - t0
        finally:
            if old is None:
                os.environ.pop("WBC_MODES_CACHE", None)
            else:
                os.environ["WBC_MODES_CACHE"] = old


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
        "shooting_integrator": integrator_ratio(model, repeats),
        "design_search_cold_s": design_search_s(),
    }
    update_results("modes", data)
    print(f"swing eigenmanifold: min {min(times):.3f} s, median {statistics.median(times):.3f} s "
          f"(target {TARGET_S} s); cache load {t_load * 1e3:.1f} ms")
    si = data["shooting_integrator"]
    print(f"shooting integrator: kernel {si['kernel_s'] * 1e3:.1f} ms, numpy {si['numpy_s'] * 1e3:.1f} ms "
          f"(x{si['numpy_over_kernel']:.0f}); design search from an empty cache {data['design_search_cold_s']:.1f} s")
    return data


if __name__ == "__main__":
    main()
