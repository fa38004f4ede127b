"""A disturbance observer for the swing legs: the joint torque the controller's model does not explain.

Eq. (19) cancels the springs with the *model's* spring torque; when the plant's springs differ (k_α, k_r, r0),
or its joints have more friction, or its legs are heavier, the soft swing PD (ω_n = 2π/T) turns the torque
error into a position error of the order of the clearance (k_r × 1.1 drags a front foot along the ground).
The observer measures that error from the motion, with the whole robot's dynamics (Pinocchio)::

    d_k = [M(q_{k-1}) (v_k − v_{k-1}) / Δt + h(q_{k-1}, v_{k-1})]_joints − τ_{k-1}                     (1)

with τ_{k-1} the joint torque the controller expected at the previous tick (its motor torques plus the model's
spring and friction torques).  On a swing leg the contact forces of the stance feet do not enter its rows of
eq. (1) (a stance foot's Jacobian has no column of another leg's joints), so ``d`` is the unmodelled torque
on that leg: spring, friction, mass errors and the actuation's delay.  It is low-pass filtered,
``d̂ ← d̂ + (Δt / T_o)(d − d̂)``, only while the leg swings and its foot is unloaded (a foot on the ground adds
its contact force to eq. (1): the observer would push the foot into the ground), and is reset when the leg
lands.  The swing torque then subtracts it: ``τ_swing = eq. (19) − d̂``.

No back-flow: the observer reads the sensed state and the controller's own previous output.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...errors import ParameterError

__all__ = ["SwingDisturbanceObserver"]

Array = NDArray[np.float64]


class SwingDisturbanceObserver:
    """Eq. (1) of the module docstring, filtered per swing joint.

    Args:
        n_joints: Actuated joints (the last ``n_joints`` entries of q̇).
        time_constant: T_o of the first-order filter [s] (> 0).
        limit: Largest |d̂| per joint [N m] (the motors' torque limits: the estimate never asks for more).

    Raises:
        ParameterError: a non-positive time constant or a bad limit.
    """

    def __init__(self, n_joints: int, time_constant: float, limit: Array) -> None:
        if not (isinstance(time_constant, (int, float)) and math.isfinite(time_constant) and time_constant > 0):
            raise ParameterError(f"observer time constant must be finite and > 0 [s], got {time_constant!r}")
        lim = np.asarray(limit, dtype=np.float64)
        if lim.shape != (n_joints,) or not np.all(np.isfinite(lim)) or np.any(lim <= 0):
            raise ParameterError(f"observer limit must be {n_joints} positive torques [N m], got {limit!r}")
        self.n = int(n_joints)
        self.time_constant = float(time_constant)
        self.limit = lim
        #: The filtered estimate d̂ per joint [N m] (0 on joints that are not observed).
        self.estimate = np.zeros(self.n)
        self._prev: tuple[float, Array, Array, Array] | None = None  # (t, v, M rows, h rows - τ)

    def reset(self) -> None:
        """Forget the previous tick and the estimate (a new run)."""
        self.estimate[:] = 0.0
        self._prev = None

    def update(self, t: float, v: Array, observe: Array) -> Array:
        """Advance the filter with this tick's velocity.

        Args:
            t: Time [s].
            v: Generalised velocities (nv,).
            observe: Per joint (n,): observe it this tick (a swinging leg with an unloaded foot); the others'
                estimates are reset to 0.

        Returns:
            d̂ (n,) [N m] (a view: copy it to keep it).
        """
        est = self.estimate
        prev = self._prev
        if prev is None:
            est[:] = 0.0
            return est
        t0, v0, m_rows, rest = prev
        dt = float(t) - t0
        if not dt > 0.0:
            return est
        d = m_rows @ ((np.asarray(v) - v0) / dt) + rest  # eq. (1)
        a = min(dt / self.time_constant, 1.0)
        obs = np.asarray(observe, dtype=bool)
        if not np.all(np.isfinite(d)):
            obs = np.zeros(self.n, dtype=bool)
        est[obs] += a * (d[obs] - est[obs])
        est[~obs] = 0.0
        np.clip(est, -self.limit, self.limit, out=est)
        return est

    def record(self, t: float, v: Array, M: Array, h: Array, tau_expected: Array) -> None:
        """Keep this tick's terms for the next update: q̇, the joints' rows of M and h, and the joint torque
        the controller expects (motors + the model's springs and friction) [N m]."""
        n = self.n
        self._prev = (float(t), np.array(v, dtype=np.float64), np.array(M[-n:], dtype=np.float64),
                      np.asarray(h[-n:], dtype=np.float64) - np.asarray(tau_expected, dtype=np.float64))
