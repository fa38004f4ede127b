"""The mode controller's float path (eqs. 5–6, 13, 16–18 at one double-support state) compiled (numba, cached).

:func:`mode_command` is the general numpy path of :meth:`~wbc_modes.control.mode_controller.ModeController.__call__`
at one state on floats, for A⁻¹ block-diagonal per leg: the legs' terms of
:meth:`~wbc_modes.reduced.model.ReducedModel.leg_terms`, the manifold point of
:class:`~wbc_modes.modes.polynomial.PointEvaluator` (clamp and polynomial), the energy of eq. (18), the wrench of
eq. (17) and eq. (16)'s distribution with ``W⁻¹ = J_xpᵀ A⁻¹ J_xp`` in per-leg 2x2 blocks, ``S = Hᵀ W⁻¹ H`` (3x3)
by Cholesky and the per-leg 2x2 solves of ``J_xpᵀ F = u_p`` — in one call: on floats, a dozen Python functions
cost the tick far more in call overhead than in arithmetic.  ``tests/unit/test_mode_controller.py`` checks it
against the numpy path within 1e-12 on random states inside and outside the manifold's domain.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .._compiled import F1, F2, F, I, kernel
from ..modes.polynomial import _evaluate

__all__ = ["OUT_SIZE", "mode_command"]

Array = NDArray[np.float64]

#: Length of :func:`mode_command`'s output: u_p [0:4], w [4:7], u_st [7:10], u_in [10:13], X [13:16], Ẋ [16:19],
#: energy [19], grf_u [20:24], p [24:28], H row-major [28:40].
OUT_SIZE = 40

_jit = kernel()  # helpers and kernels outside the tick: compiled at their first call


@_jit
def _clamp(xi: float, xi_dot: float, xs: float, rs: float, th: Array, rho_b: Array) -> tuple[float, float]:
    """:meth:`PointEvaluator.clamp`: normalised (u, w) moved onto the boundary orbit outside the domain."""
    u, w = xi / xs, xi_dot / rs
    rho = math.hypot(u, w)
    t = math.atan2(w, u)
    j = np.searchsorted(th, t, side="right") - 1  # bisect_right - 1: th[j] <= t < th[j + 1]
    if j < 0:
        rho_max = rho_b[0]
    elif j >= th.shape[0] - 1:
        rho_max = rho_b[-1]
    else:
        rho_max = (rho_b[j + 1] - rho_b[j]) / (th[j + 1] - th[j]) * (t - th[j]) + rho_b[j]
    c = min(rho_max / max(rho, 1e-300), 1.0)
    return u * c, w * c


@kernel(F1, F1, F1, F1, F1, F1, F1, F1, F, F, F, F, F1, F1, F2, I, I, I, F1, F1, F1)
def mode_command(q: Array, v: Array, feet: Array, prm: Array, MK: Array, MD: Array, Mb: Array, A_blocks: Array,
                 gamma: float, e_d: float, xs: float, rs: float, th: Array, rho_b: Array, table: Array, n: int,
                 m: int, master: int, inner: Array, S: Array, out: Array) -> bool:
    """Eqs. (5)–(6), (13), (16)–(18) at one state into ``out`` (layout :data:`OUT_SIZE`).

    Args:
        q, v: x_b (3,) and ẋ_b (3,).
        feet: ``(x_h, z_h, x_f, z_f)`` (4,) [m].
        prm: ``(a, m, I_b, g, k_α, k_r, r0)`` of the reduced model.
        MK, MD: M_b K and M_b D row-major (9,); Mb: M_b's diagonal (3,).
        A_blocks: A⁻¹'s per-leg blocks ``(a, b, d)`` hind then front (6,).
        gamma: γ of eq. (17); e_d: E^d [J].
        xs, rs, th, rho_b, table, n, m, master: the manifold's :class:`PointEvaluator` (its scales, domain
            boundary, coefficient table and master coordinate).
        inner, S: work arrays of the evaluator (n m,) and (m,).

    Returns:
        True with ``out`` filled; False where the Python path returns None (a non-finite state, a leg of zero length,
        S of eq. 16 not positive definite, a singular leg): the caller then takes the general path, which reports it.
    """
    if not math.isfinite(q[0] + q[1] + q[2] + v[0] + v[1] + v[2] + feet[0] + feet[1] + feet[2] + feet[3]):
        return False  # a non-finite state: the general path reports it
    a, mass, I_b, g = prm[0], prm[1], prm[2], prm[3]
    ka, kr, r0 = prm[4], prm[5], prm[6]
    x, z, phi = q[0], q[1], q[2]
    c, s = math.cos(phi), math.sin(phi)
    p = out[24:28]
    H = out[28:40]
    for leg in range(2):  # ReducedModel.leg_terms
        sign = -1.0 if leg == 0 else 1.0
        fx, fz = feet[2 * leg], feet[2 * leg + 1]
        cs = sign * a
        sx, sz = x + cs * c - fx, z + cs * s - fz
        dx, dz = -cs * s, cs * c
        r = math.hypot(sx, sz)
        if r == 0.0:
            return False
        r2 = r * r
        da_x, da_z = -sz / r2, sx / r2
        dr_x, dr_z = sx / r, sz / r
        p[2 * leg], p[2 * leg + 1] = -math.atan2(sx, sz), r
        k = 6 * leg
        H[k], H[k + 1], H[k + 2] = da_x, da_z, da_x * dx + da_z * dz
        H[k + 3], H[k + 4], H[k + 5] = dr_x, dr_z, dr_x * dx + dr_z * dz
    mx, mz = 0.5 * (feet[0] + feet[2]), 0.5 * (feet[1] + feet[3])
    q0, q1, q2 = x - mx, z - mz, phi - 0.0
    qr = (q0, q1, q2)
    u, w = _clamp(qr[master], v[0], xs, rs, th, rho_b)  # eq. (13): the manifold point
    _evaluate(u, w, table, n, m, inner, S)
    S[master] = qr[master]
    S[3 + master] = v[0]
    energy = (0.5 * (mass * (v[0] * v[0] + v[1] * v[1]) + I_b * v[2] * v[2]) + mass * g * q1  # eq. (18)
              + (0.5 * ka * (p[0] * p[0] + p[2] * p[2])
                 + 0.5 * kr * ((p[1] - r0) * (p[1] - r0) + (p[3] - r0) * (p[3] - r0))))
    e0, e1, e2 = q0 - S[0], q1 - S[1], q2 - S[2]
    f0, f1, f2 = v[0] - S[3], v[1] - S[4], v[2] - S[5]
    de = e_d - energy
    wr = np.empty(3)
    for i in range(3):  # eq. (17)
        u_st = -((MK[3 * i] * e0 + MK[3 * i + 1] * e1 + MK[3 * i + 2] * e2)
                 + (MD[3 * i] * f0 + MD[3 * i + 1] * f1 + MD[3 * i + 2] * f2))
        u_in = gamma * (Mb[i] * S[3 + i]) * de
        out[7 + i], out[10 + i] = u_st, u_in
        wr[i] = u_st + u_in
        out[4 + i] = wr[i]
    # eq. (16): W⁻¹ per leg, S = Hᵀ W⁻¹ H by Cholesky, J_xpᵀ F = u_p per leg
    G = np.empty((4, 3))
    J = np.empty((2, 4))
    for leg in range(2):
        al, r = p[2 * leg], p[2 * leg + 1]
        ca, sa = math.cos(al), math.sin(al)
        j11, j12, j21, j22 = -r * ca, -sa, -r * sa, ca
        ba, bb, bd = A_blocks[3 * leg], A_blocks[3 * leg + 1], A_blocks[3 * leg + 2]
        p11, p12, p21, p22 = ba * j11 + bb * j21, ba * j12 + bb * j22, bb * j11 + bd * j21, bb * j12 + bd * j22
        w11, w12, w22 = j11 * p11 + j21 * p21, j11 * p12 + j21 * p22, j12 * p12 + j22 * p22
        k = 6 * leg
        for col in range(3):
            G[2 * leg, col] = w11 * H[k + col] + w12 * H[k + 3 + col]
            G[2 * leg + 1, col] = w12 * H[k + col] + w22 * H[k + 3 + col]
        J[leg, 0], J[leg, 1], J[leg, 2], J[leg, 3] = j11, j12, j21, j22
    s00 = H[0] * G[0, 0] + H[3] * G[1, 0] + H[6] * G[2, 0] + H[9] * G[3, 0]
    s10 = H[1] * G[0, 0] + H[4] * G[1, 0] + H[7] * G[2, 0] + H[10] * G[3, 0]
    s11 = H[1] * G[0, 1] + H[4] * G[1, 1] + H[7] * G[2, 1] + H[10] * G[3, 1]
    s20 = H[2] * G[0, 0] + H[5] * G[1, 0] + H[8] * G[2, 0] + H[11] * G[3, 0]
    s21 = H[2] * G[0, 1] + H[5] * G[1, 1] + H[8] * G[2, 1] + H[11] * G[3, 1]
    s22 = H[2] * G[0, 2] + H[5] * G[1, 2] + H[8] * G[2, 2] + H[11] * G[3, 2]
    if not s00 > 0.0:
        return False
    l00 = math.sqrt(s00)
    l10, l20 = s10 / l00, s20 / l00
    d1 = s11 - l10 * l10
    if not d1 > 1e-13 * s11:
        return False
    l11 = math.sqrt(d1)
    l21 = (s21 - l20 * l10) / l11
    d2 = s22 - l20 * l20 - l21 * l21
    if not d2 > 1e-13 * s22:
        return False
    l22 = math.sqrt(d2)
    y0 = wr[0] / l00
    y1 = (wr[1] - l10 * y0) / l11
    y2 = (wr[2] - l20 * y0 - l21 * y1) / l22
    m2 = y2 / l22
    m1 = (y1 - l21 * m2) / l11
    m0 = (y0 - l10 * m1 - l20 * m2) / l00
    for i in range(4):
        out[i] = G[i, 0] * m0 + G[i, 1] * m1 + G[i, 2] * m2
    for leg in range(2):  # J_k^T F_k = u_k
        j11, j12, j21, j22 = J[leg, 0], J[leg, 1], J[leg, 2], J[leg, 3]
        det = j11 * j22 - j12 * j21
        if det == 0.0:
            return False
        u1, u2 = out[2 * leg], out[2 * leg + 1]
        out[20 + 2 * leg], out[21 + 2 * leg] = (j22 * u1 - j21 * u2) / det, (j11 * u2 - j12 * u1) / det
    for i in range(6):
        out[13 + i] = S[i]
    out[19] = energy
    return True
