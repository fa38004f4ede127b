"""The stance stage's compiled terms (wbc_modes.control._stance_kernel) against the numpy lines they replaced."""

from __future__ import annotations

import numpy as np
import pytest

from wbc_modes.control._stance_kernel import stance_terms
from wbc_modes.params import SagittalParams
from wbc_modes.reduced.model import ReducedModel


@pytest.mark.parametrize("baseline", [False, True])
@pytest.mark.parametrize("match", [False, True])
def test_the_compiled_stance_terms_equal_the_numpy_maths(match, baseline):
    """f_k of eqs. (10)-(11), u_k = the baseline's emulated spring wrench + the matching's Hᵀ Δf_k (1e-12: a sum's
    order may differ from BLAS's), the wrench and the QP's known torques (exact), on random states of the paper's
    reduced model."""
    rm = ReducedModel(SagittalParams.paper())
    k = rm.params
    rng = np.random.default_rng(int(match))
    for _ in range(200):
        p = np.array([rng.normal(0, 0.3), rng.uniform(0.15, 0.2), rng.normal(0, 0.3), rng.uniform(0.15, 0.2)])
        H = rng.normal(size=(4, 3))
        x = rng.normal(0, 0.1, 3)
        wrench = rng.normal(0, 10, 3)
        ts, tf, tw = rng.normal(size=8), rng.normal(size=8), rng.normal(size=8)
        u0 = rng.normal(0, 5, 3) if baseline else np.zeros(3)
        f_k, u_k, w, f = np.empty(4), np.empty(3), np.empty(3), np.full(11, np.nan)
        stance_terms(p, rm.p_stiffness, rm.p_rest, H, match, x, k.k_alpha, k.k_r, k.r0, u0, wrench, ts, tf, tw,
                     f_k, u_k, w, f)
        assert np.array_equal(f_k, rm.spring_forces_p(p))
        ref = u0.copy()
        if match:
            d_a, d_r, d_r0 = x[0] * k.k_alpha, x[1] * k.k_r, x[2] * k.k_r * k.r0
            ref = ref + H.T @ np.array([d_a * p[0], d_r * p[1] - d_r0, d_a * p[2], d_r * p[3] - d_r0])
        assert np.max(np.abs(u_k - ref)) <= 1e-12 * max(1.0, np.max(np.abs(ref)))
        assert np.max(np.abs(w - (wrench + ref))) <= 1e-12 * max(1.0, np.max(np.abs(wrench + ref)))
        assert np.array_equal(f, np.concatenate([np.zeros(3), ts + tf + tw]))
        if not match:
            assert np.array_equal(u_k, u0) and np.array_equal(w, wrench + u0)
