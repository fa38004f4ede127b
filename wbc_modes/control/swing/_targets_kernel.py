"""Eq. (19)'s swing targets of the four legs compiled (numba, cached): :meth:`FlightController.targets`'s loop.

:func:`swing_targets` is the per-leg rule of :meth:`~wbc_modes.control.swing.eq19.FlightController.targets` (the
swing modes' angles and lengths, the ground-following lengths, the hold angle, the inverse kinematics of
:func:`~wbc_modes.robot.kinematics.leg_ik_scalar`) and its target-rate limit, in one call; the Python loop it replaced
is the oracle of ``tests/unit/test_flight.py``, which compares the two.  Modes are the indices of
:data:`MODE_CODES`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..._compiled import BA1, F1, I1, B, F, kernel

__all__ = ["MODE_CODES", "eq19_torques", "rate_limit", "swing_targets"]

Array = NDArray[np.float64]

#: The swing modes' codes in the kernel (index = code).
MODE_CODES = ("stance", "retract", "sweep", "attack")
_STANCE, _RETRACT, _SWEEP, _ATTACK = 0, 1, 2, 3

_jit = kernel()  # helpers and kernels outside the tick: compiled at their first call


@_jit
def _leg_ik(beta: float, r: float, knee_sign: float, l1: float, l2: float) -> tuple[float, float]:
    """:func:`~wbc_modes.robot.kinematics.leg_ik_scalar` (compiled from the same formulas)."""
    rr = min(max(r, abs(l1 - l2) + 1e-6), l1 + l2 - 1e-6)
    c2 = min(max((rr * rr - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0), 1.0)
    t2 = math.copysign(math.acos(c2), knee_sign) if knee_sign != 0.0 else 0.0
    return beta - math.atan2(l2 * math.sin(t2), l1 + l2 * math.cos(t2)), t2


@kernel(F1, F1, F, F, I1, F1, F1, B, F, F1, F1, BA1, B, F, BA1, F1, F1, F, F, F, F, F1)
def swing_targets(q: Array, pa: Array, phi: float, ret: float, modes: NDArray[np.int64], bl: Array, rl: Array,
                  use_clear: bool, clear: float, hips: Array, lift: Array, hold: NDArray[np.bool_],
                  use_hold_angle: bool, h_ang: float, front: NDArray[np.bool_], beta_fix: Array,
                  knee: Array, l1: float, l2: float, sweep_length: float, tuck_length: float, qd: Array) -> None:
    """The targets ``qd`` (8,) and each leg's (β, r) in ``bl``, ``rl`` (4,) (given the current ones: stance legs
    keep them) of :meth:`FlightController.targets` before its rate limit (see :func:`rate_limit`); ``ret`` is the
    leg retraction [rad] (the caller's ``min(rate · max(t_td, 0), max)``)."""
    r_lo = abs(l1 - l2) + 0.02
    for j in range(8):
        qd[j] = q[j]
    for i in range(4):
        mode = modes[i]
        if mode == _STANCE:
            continue
        a = pa[2] if front[i] else pa[0]
        r_a = pa[3] if front[i] else pa[1]
        if use_clear and mode != _ATTACK:  # as long as the ground allows
            up = lift[i]
            c_i = clear + up if up > 0.0 else clear
            r_c = (hips[i] - c_i) / max(math.cos(bl[i] + phi), 0.2)
            r_clear = min(max(r_c, r_lo), r_a)
            if up > 0.0 and hold[i]:
                rl[i] = r_clear
            elif use_hold_angle:
                bl[i], rl[i] = (h_ang if a >= 0.0 else -h_ang) - phi, r_clear
            elif mode == _RETRACT:
                bl[i], rl[i] = beta_fix[i], r_clear
            else:
                sgn = 1.0 if a > 0.0 else (-1.0 if a < 0.0 else 0.0)
                bl[i], rl[i] = (a + sgn * ret) - phi, r_clear
            qd[2 * i], qd[2 * i + 1] = _leg_ik(bl[i], rl[i], knee[i], l1, l2)
            continue
        if use_hold_angle and mode != _ATTACK:
            bl[i], rl[i] = (h_ang if a >= 0.0 else -h_ang) - phi, sweep_length
        elif mode == _RETRACT:
            bl[i], rl[i] = beta_fix[i], tuck_length
        else:
            sgn = 1.0 if a > 0.0 else (-1.0 if a < 0.0 else 0.0)
            bl[i] = (a + sgn * ret) - phi
            rl[i] = sweep_length if mode == _SWEEP else r_a
        qd[2 * i], qd[2 * i + 1] = _leg_ik(bl[i], rl[i], knee[i], l1, l2)


@kernel(F1, F1, I1, B, F, F, F1, F1)
def rate_limit(q: Array, qd: Array, modes: NDArray[np.int64], free_lift: bool, step: float, dt: float, cmd: Array,
               vd: Array) -> None:
    """The rate limit of :meth:`FlightController.targets`: ``cmd`` moves towards ``qd`` by at most ``step`` [rad]
    (stance legs follow q; with ``free_lift`` a knee bending further jumps), ``vd`` its rate; ``qd`` ← ``cmd``."""
    for j in range(8):
        if modes[j // 2] == _STANCE:
            cmd[j] = q[j]
            vd[j] = 0.0
        elif free_lift and j & 1 and abs(qd[j]) > abs(cmd[j]):
            cmd[j] = qd[j]
            vd[j] = 0.0
        else:
            dq = min(max(qd[j] - cmd[j], -step), step)
            cmd[j] += dq
            vd[j] = dq / dt if dt > 0.0 else 0.0
        qd[j] = cmd[j]


@kernel(F1, F1, F1, F1, F1, F1, F1, F1, F1)
def eq19_torques(kp: Array, kv: Array, q_des: Array, q: Array, qd: Array, tau_spring: Array, lim: Array,
                 mask: Array, out: Array) -> None:
    """Eq. (19) on every joint, clipped to the motors' limits and masked to the swing legs, in one pass:
    ``out = clip(K_p (q_d − q) − K_v q̇ + ∂U_k/∂q, −lim, lim) · mask`` with ∂U_k/∂q = −τ_spring (elementwise, the
    same operations in the same order as :meth:`~wbc_modes.control.swing.eq19.FlightController.torques` followed
    by the clip and the mask, so bit for bit the same)."""
    for j in range(q.shape[0]):
        t = kp[j] * (q_des[j] - q[j]) - kv[j] * qd[j] + (-tau_spring[j])
        if t > lim[j]:  # (a NaN passes through, as through np.minimum / np.maximum)
            t = lim[j]
        elif t < -lim[j]:
            t = -lim[j]
        out[j] = t * mask[j]
