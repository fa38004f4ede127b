"""The pair springs' closed forms on plain floats (eqs. 5, 10, 11): the controller's per-tick kernels.

:func:`pair_spring_scalar` is the closed form of :meth:`~wbc_modes.robot.springs.PairSpring.torques_exact` /
``potential_exact`` fused into scalar ``math`` operations; :func:`pair_spring_regressors` the torques' derivatives
in (k_α, k_r, k_r r0), in which eq. (10) is linear.  Both share one evaluation of the closed chain
(:func:`_pair_geometry_scalar`) and its chain rule (:func:`_pair_torque_scalar`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .._compiled import F1, F2, I2, B, kernel

if TYPE_CHECKING:  # pragma: no cover
    from ..params import SagittalParams
    from .kinematics import PlanarLeg

__all__ = ["PairConstants", "pair_spring_regressors", "pair_spring_scalar", "springs_compiled",
           "regressors_compiled"]

Array = NDArray[np.float64]
_jit = kernel()  # helpers and kernels outside the tick: compiled at their first call


class PairConstants(NamedTuple):
    """Everything :func:`pair_spring_scalar` needs of one pair, as plain floats.

    Attributes:
        sg_h, sg_f: σ of the hind and front legs.
        u1h_x, u1h_z, u2h_x, u2h_z: Hind thigh and shank vectors at q = 0 [m].
        u1f_x, u1f_z, u2f_x, u2f_z: Front thigh and shank vectors at q = 0 [m].
        span_x, span_z: hip_F - hip_H in the trunk frame [m].
        k_alpha: Torsional stiffness [N m/rad]; k_r: radial stiffness [N/m]; r0: rest length [m] (eq. 10).
    """

    sg_h: float
    u1h_x: float
    u1h_z: float
    u2h_x: float
    u2h_z: float
    sg_f: float
    u1f_x: float
    u1f_z: float
    u2f_x: float
    u2f_z: float
    span_x: float
    span_z: float
    k_alpha: float
    k_r: float
    r0: float

    @classmethod
    def of(cls, hind: PlanarLeg, front: PlanarLeg, params: SagittalParams) -> PairConstants:
        """The constants of the pair (hind, front) with the stiffnesses of ``params``."""
        return cls(float(hind.sigma), *map(float, hind.u1 + hind.u2), float(front.sigma),
                   *map(float, front.u1 + front.u2), float(front.hip[0] - hind.hip[0]),
                   float(front.hip[1] - hind.hip[1]), float(params.k_alpha), float(params.k_r),
                   float(params.r0))



def _pair_geometry_scalar(q1: float, q2: float, q3: float, q4: float, c: PairConstants) -> tuple[float, ...]:
    """The closed chain of one pair at one configuration, in floats: ``(a_h, a_f, r_h, r_f)`` (eq. 5 relative to
    the feet line) followed by what :func:`_pair_torque_scalar` needs to apply ``(∂p/∂q)ᵀ``."""
    cos, sin, atan2, sqrt = math.cos, math.sin, math.atan2, math.sqrt
    sgh, u1hx, u1hz, u2hx, u2hz, sgf = c[0], c[1], c[2], c[3], c[4], c[5]  # by index: a tuple or an array row
    u1fx, u1fz, u2fx, u2fz, span_x, span_z = c[6], c[7], c[8], c[9], c[10], c[11]
    # per leg: A = a1 + a2 = foot - hip (= -s), B = a2; J columns σ perp(A), σ perp(B)
    t1, t12 = sgh * q1, sgh * (q1 + q2)
    c1, s1, c12, s12 = cos(t1), sin(t1), cos(t12), sin(t12)
    Bhx, Bhz = c12 * u2hx - s12 * u2hz, s12 * u2hx + c12 * u2hz
    Ahx, Ahz = c1 * u1hx - s1 * u1hz + Bhx, s1 * u1hx + c1 * u1hz + Bhz
    t1, t12 = sgf * q3, sgf * (q3 + q4)
    c1, s1, c12, s12 = cos(t1), sin(t1), cos(t12), sin(t12)
    Bfx, Bfz = c12 * u2fx - s12 * u2fz, s12 * u2fx + c12 * u2fz
    Afx, Afz = c1 * u1fx - s1 * u1fz + Bfx, s1 * u1fx + c1 * u1fz + Bfz
    shx, shz, sfx, sfz = -Ahx, -Ahz, -Afx, -Afz
    dx, dz = span_x + Afx - Ahx, span_z + Afz - Ahz  # foot_F - foot_H
    beta = atan2(dz, dx)  # the ground line through both feet, in the trunk frame
    rh2, rf2 = shx * shx + shz * shz, sfx * sfx + sfz * sfz
    rh, rf = sqrt(rh2), sqrt(rf2)
    a_h, a_f = -atan2(shx, shz) - beta, -atan2(sfx, sfz) - beta  # eq. (5) relative to the feet line
    d2 = max(dx * dx + dz * dz, 1e-12)
    return (a_h, a_f, rh, rf, -dz / d2, dx / d2, shx, shz, sfx, sfz, rh2, rf2, sgh, sgf,
            Ahx, Ahz, Bhx, Bhz, Afx, Afz, Bfx, Bfz)


def _pair_torque_scalar(g: tuple[float, ...], f_ah: float, f_af: float, f_rh: float,
                        f_rf: float) -> tuple[float, float, float, float]:
    """τ = (∂p/∂q)ᵀ f (eq. 11 by the chain rule) for the chain ``g`` of :func:`_pair_geometry_scalar`."""
    _, _, rh, rf, bx, bz, shx, shz, sfx, sfz, rh2, rf2, sgh, sgf, Ahx, Ahz, Bhx, Bhz, Afx, Afz, Bfx, Bfz = g
    # w = Σ f_i ∂p_i/∂foot per foot (bx, bz = ∂β/∂d), then τ = J^T w
    whx = f_ah * (shz / rh2 + bx) + f_af * bx - f_rh * shx / rh
    whz = f_ah * (-shx / rh2 + bz) + f_af * bz - f_rh * shz / rh
    wfx = -f_ah * bx + f_af * (sfz / rf2 - bx) - f_rf * sfx / rf
    wfz = -f_ah * bz + f_af * (-sfx / rf2 - bz) - f_rf * sfz / rf
    return (sgh * (-Ahz * whx + Ahx * whz), sgh * (-Bhz * whx + Bhx * whz),
            sgf * (-Afz * wfx + Afx * wfz), sgf * (-Bfz * wfx + Bfx * wfz))


def pair_spring_scalar(q1: float, q2: float, q3: float, q4: float, c: PairConstants,
                       want_torques: bool = True) -> tuple[float, float, float, float, float]:
    """One pair's ``(τ_H,hip, τ_H,knee, τ_F,hip, τ_F,knee, U)`` [N m, J] at one configuration, in floats.

    The same closed form as :meth:`PairSpring.torques_exact` / :meth:`PairSpring.potential_exact`,
    ``U = U_k(p(q))`` of eq. (10) with p(q) the polar coordinates relative to the feet line (eq. 5) and
    ``τ = (∂p/∂q)^T f_k(p)`` (eq. 11 by the chain rule), in scalar ``math`` operations.  With
    ``want_torques=False`` the torques are returned as 0 and only U is computed.

    Raises:
        ValueError, ZeroDivisionError: Non-finite angles, or a foot exactly at its hip (r = 0);
            :class:`JointSprings` then falls back to the numpy form (which yields nan / inf like before).
    """
    g = _pair_geometry_scalar(q1, q2, q3, q4, c)
    a_h, a_f, rh, rf = g[:4]
    ka, kr, r0 = c[12], c[13], c[14]
    e_h, e_f = rh - r0, rf - r0
    U = 0.5 * ka * (a_h * a_h + a_f * a_f) + 0.5 * kr * (e_h * e_h + e_f * e_f)  # eq. (10)
    if not want_torques:
        return 0.0, 0.0, 0.0, 0.0, U
    return (*_pair_torque_scalar(g, -ka * a_h, -ka * a_f, -kr * e_h, -kr * e_f), U)  # eq. (11)


def pair_spring_regressors(q1: float, q2: float, q3: float, q4: float,
                           c: PairConstants) -> tuple[tuple[float, float, float, float], ...]:
    """``∂τ/∂θ`` of one pair for θ = (k_α, k_r, k_r r0) (eq. 10 is linear in θ): the torques (4 joints) of
    f_k = (−α_h, −α_f, 0, 0), (0, 0, −r_h, −r_f) and (0, 0, 1, 1), one chain evaluation for the three.

    Raises:
        ValueError, ZeroDivisionError: as :func:`pair_spring_scalar`.
    """
    g = _pair_geometry_scalar(q1, q2, q3, q4, c)
    a_h, a_f, rh, rf = g[:4]
    c0, c1, c2, c3 = _pair_torque_scalar(g, 0.0, 0.0, 1.0, 1.0)
    # the radial forces act on their own leg's joints only: f_r = (−r_h, −r_f) scales each leg's half of (1, 1)
    return (_pair_torque_scalar(g, -a_h, -a_f, 0.0, 0.0), (-rh * c0, -rh * c1, -rf * c2, -rf * c3),
            (c0, c1, c2, c3))


# ---------------------------------------------------------------------- every pair in one compiled call
# The same closed forms as above, compiled from the same source (``math`` on floats, no fast-math: the
# results are the scalar functions' to every digit; tests/unit/test_springs.py checks it).  A foot at its hip
# or a non-finite angle gives NaN / inf here instead of raising: the callers test the result.
_geometry_c = _jit(_pair_geometry_scalar)
_torque_c = _jit(_pair_torque_scalar)


@kernel(F1, F2, I2, B, F1)
def springs_compiled(q: Array, consts: Array, idx: Array, want_torques: bool, tau: Array) -> float:
    """Every pair's :func:`pair_spring_scalar` at the joint angles ``q``: the torques into ``tau`` (zeroed
    first; each pair writes its own four joints) and the summed potential U [J] returned.

    Args:
        q: Joint angles (n_joints,) [rad].
        consts: One :class:`PairConstants` per row (n_pairs, 15).
        idx: Each pair's joints in ``q`` (n_pairs, 4).
        want_torques: False: only U (``tau`` stays 0).
        tau: Output torques (n_joints,) [N m].
    """
    for j in range(tau.shape[0]):
        tau[j] = 0.0
    U = 0.0
    for k in range(consts.shape[0]):
        c = consts[k]
        i0, i1, i2, i3 = idx[k, 0], idx[k, 1], idx[k, 2], idx[k, 3]
        g = _geometry_c(q[i0], q[i1], q[i2], q[i3], c)
        ka, kr, r0 = c[12], c[13], c[14]
        a_h, a_f, e_h, e_f = g[0], g[1], g[2] - r0, g[3] - r0
        U += 0.5 * ka * (a_h * a_h + a_f * a_f) + 0.5 * kr * (e_h * e_h + e_f * e_f)  # eq. (10)
        if want_torques:
            t = _torque_c(g, -ka * a_h, -ka * a_f, -kr * e_h, -kr * e_f)  # eq. (11)
            tau[i0], tau[i1], tau[i2], tau[i3] = t[0], t[1], t[2], t[3]
    return U


@kernel(F1, F2, I2, F2)
def regressors_compiled(q: Array, consts: Array, idx: Array, out: Array) -> bool:
    """Every pair's :func:`pair_spring_regressors` into ``out`` (n_joints, 3), row per joint: ∂τ/∂θ for
    θ = (k_α, k_r, k_r r0).  Returns False if an entry is not finite (a foot at its hip, a non-finite angle)."""
    for j in range(out.shape[0]):
        for c3 in range(3):
            out[j, c3] = 0.0
    ok = True
    for k in range(consts.shape[0]):
        c = consts[k]
        i0, i1, i2, i3 = idx[k, 0], idx[k, 1], idx[k, 2], idx[k, 3]
        g = _geometry_c(q[i0], q[i1], q[i2], q[i3], c)
        a_h, a_f, rh, rf = g[0], g[1], g[2], g[3]
        d = _torque_c(g, 0.0, 0.0, 1.0, 1.0)
        a = _torque_c(g, -a_h, -a_f, 0.0, 0.0)
        b = (-rh * d[0], -rh * d[1], -rf * d[2], -rf * d[3])
        for j, i in enumerate((i0, i1, i2, i3)):
            out[i, 0], out[i, 1], out[i, 2] = a[j], b[j], d[j]
            ok = ok and math.isfinite(a[j]) and math.isfinite(b[j]) and math.isfinite(d[j])
    return ok

