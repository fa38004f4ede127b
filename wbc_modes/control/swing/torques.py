"""The swing legs' torques of one tick: eq. (19)'s PD with its spring feed-forward, less the disturbance
observer's estimate, within the torque limits, zero on the stance legs.

The targets come from :class:`~wbc_modes.control.swing.eq19.FlightController` (the swing schedule); this stage turns
them into torques and owns what is kept from tick to tick for that: the swing-joint masks of each stance group and
the swing legs' disturbance observer (:mod:`wbc_modes.control.estimation.observer`, built when
``SwingSettings.observer_time_constant`` is set).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..estimation.observer import SwingDisturbanceObserver
from ..tick import TickState
from ._targets_kernel import eq19_torques
from .eq19 import FlightController

if TYPE_CHECKING:  # pragma: no cover
    from ..estimation.estimators import TickRecord

__all__ = ["ObserverFeed", "SwingTorques"]

Array = NDArray[np.float64]


class SwingTorques:
    """Eq. (19) torques of the swing legs (8 joints, the controller's leg order).

    Args:
        flight: The swing-leg controller (its settings and PD).
        tau_limits: Motor torque limits (8,) [N m].
        leg_index: Leg name → index in the controller's leg order.

    Attributes:
        observer: The swing legs' disturbance observer, or ``None`` (``observer_time_constant`` = 0).
    """

    def __init__(self, flight: FlightController, tau_limits: Array, leg_index: Mapping[str, int]) -> None:
        self.flight = flight
        self.tau_limits = tau_limits
        self._leg_idx = dict(leg_index)
        self._masks: dict[tuple[str, ...], Array] = {}  # 1 on the swing legs' joints, per stance group
        self.observer: SwingDisturbanceObserver | None = None

    def reset(self) -> None:
        """Forget the observer's estimate (a new run)."""
        if self.observer is not None:
            self.observer.reset()

    def mask(self, stance: tuple[str, ...]) -> Array:
        """1 on the joints of the legs not in ``stance``, 0 on the stance legs' (8,) (cached per group)."""
        mask = self._masks.get(stance)
        if mask is None:
            mask = np.ones(8)
            for leg in stance:
                i = self._leg_idx[leg]
                mask[2 * i:2 * i + 2] = 0.0
            self._masks[stance] = mask
        return mask

    def __call__(self, tick: TickState, stance: tuple[str, ...], q_des: Array, force_threshold: float,
                 path: tuple[Array, Array, Array] | None = None) -> Array:
        """The swing torques of this tick [N m] (8,): zeros on the stance legs.

        Args:
            tick: This tick's sensed state.
            stance: The legs on the ground.
            q_des: The swing targets in the robot's joint angles (8,) [rad].
            force_threshold: δ_z [N] (the observer updates only on swing legs whose feet are below it).
            path: ``(joints, q̇*, u*)`` of the legs on a planned path (:mod:`wbc_modes.control.swing`): on those
                joints τ = u* + K_p (q* − q) + K_v (q̇* − q̇) (eq. 19'') instead of eq. (19).
        """
        fs = self.flight.settings
        mask = self.mask(stance)
        lim = self.tau_limits
        fl = self.flight
        T_o = fs.observer_time_constant
        if not T_o > 0.0:  # no observer (its estimate is forgotten)
            self.observer = None
            if path is None:  # eq. (19) alone: PD, spring, clip and mask in one compiled pass
                out = np.empty(8)
                eq19_torques(fl.kp, fl.kv, q_des, tick.qj, tick.vj, tick.tau_spring, lim, mask, out)
                return out
        f_k = -tick.tau_spring  # f_k = ∂U/∂q = -τ_spring at the measured q (eq. 19)
        tau_fly = fl.torques(tick.qj, tick.vj, q_des, f_k)
        if path is not None:  # eq. (19''): the path's motor torque, the PD on the error only
            on, qd_des, u_ff = path
            tau_fly = np.where(on, u_ff + fl.kp * (q_des - tick.qj) + fl.kv * (qd_des - tick.vj), tau_fly)
        if T_o > 0.0:  # minus the torque the model does not explain, on swing legs with unloaded feet
            obs = self.observer
            if obs is None or obs.time_constant != T_o:
                self.observer = obs = SwingDisturbanceObserver(8, T_o, self.tau_limits)
            free = np.repeat(tick.forces[:, 1] <= force_threshold, 2)
            tau_fly = tau_fly - obs.update(tick.t, tick.v, (mask > 0) & free)
        return np.minimum(np.maximum(tau_fly, -lim), lim) * mask  # np.clip's values, without its wrapper


class ObserverFeed:
    """The swing disturbance observer's place among the controller's estimators (``"swing_observer"``,
    :mod:`wbc_modes.control.estimation.estimators`): at the end of a tick it gives the observer of ``torques`` (when its
    swing settings make one) this tick's whole-robot terms, which its next update compares the motion with."""

    name = "swing_observer"

    def __init__(self, torques: SwingTorques) -> None:
        self.torques = torques

    @property
    def needs_dynamics(self) -> bool:
        """M and h are needed while an observer runs."""
        return self.torques.observer is not None

    def reset(self) -> None:
        self.torques.reset()

    def end_tick(self, record: TickRecord) -> None:
        obs = self.torques.observer
        if obs is not None:
            obs.record(record.t, record.v, record.M, record.h, record.tau_total)
