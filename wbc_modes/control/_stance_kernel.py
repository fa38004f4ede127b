"""The stance stage's small per-tick terms in one compiled call (numba, cached on disk; :mod:`.stance`).

:func:`stance_terms` is :meth:`~wbc_modes.control.stance.StanceController.__call__`'s arithmetic between the mode
controller and the QP (the legs' spring forces of eqs. (10)–(11), the spring matching's wrench H^T Δf_k, the QP's
known joint torques); the numpy lines it replaced are the oracle of ``tests/unit/test_stance_kernel.py``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .._compiled import F1, F2, B, F, kernel

__all__ = ["stance_terms"]

Array = NDArray[np.float64]


@kernel(F1, F1, F1, F2, B, F1, F, F, F, F1, F1, F1, F1, F1, F1, F1, F1, F1)
def stance_terms(p: Array, p_stiffness: Array, p_rest: Array, H: Array, match: bool, x: Array, k_alpha: float,
                 k_r: float, r0: float, u_base: Array, wrench: Array, tau_spring: Array, tau_friction: Array,
                 tau_swing: Array, f_k: Array, u_k: Array, w: Array, f_known: Array) -> None:
    """One tick's stance terms into ``f_k`` (4,), ``u_k`` (3,), ``w`` (3,) and ``f_known`` (3 + n_joints,).

    * f_k = −K (p − p_rest), eqs. (10)–(11) (``p_stiffness`` K, ``p_rest`` in p's order α_h, r_h, α_f, r_f);
    * u_k = ``u_base`` (the rigid baseline's emulated spring wrench, else 0), plus with ``match`` (the plant's
      springs over the model's, relative, x = Δθ/θ for θ = (k_α, k_r, k_r r0)) Hᵀ Δf_k with
      Δf_k = (Δk_α α_h, Δk_r r_h − Δ(k_r r0), Δk_α α_f, Δk_r r_f − Δ(k_r r0)) (eqs. 7, 11);
    * w = wrench + u_k;
    * f_known = [0, 0, 0, τ_spring + τ_friction + τ_swing].
    """
    for i in range(4):
        f_k[i] = -p_stiffness[i] * (p[i] - p_rest[i])
    for j in range(3):
        u_k[j] = u_base[j]
    if match:
        d_a, d_r = x[0] * k_alpha, x[1] * k_r
        d_r0 = x[2] * k_r * r0
        df0, df1, df2, df3 = d_a * p[0], d_r * p[1] - d_r0, d_a * p[2], d_r * p[3] - d_r0
        for j in range(3):
            u_k[j] = u_base[j] + (H[0, j] * df0 + H[1, j] * df1 + H[2, j] * df2 + H[3, j] * df3)
    for j in range(3):
        w[j] = wrench[j] + u_k[j]
        f_known[j] = 0.0
    for j in range(tau_spring.shape[0]):
        f_known[3 + j] = tau_spring[j] + tau_friction[j] + tau_swing[j]
