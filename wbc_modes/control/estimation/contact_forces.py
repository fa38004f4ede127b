"""Where the sense stage gets the foot forces from (``ContactSettings.force_source``): the robot's sensors, or an
estimate from the joint torques of the previous tick.

The controller holds one of these objects and calls it the same way every tick.  :class:`JointTorqueForces` is
also an estimator (:mod:`~wbc_modes.control.estimation.estimators`): the torques it inverts are the ones the plant
received in the previous tick, which it keeps at the end of each tick (``end_tick``), like the other estimates
that are inputs of the next tick.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover
    from ..tick import RobotState
    from .estimators import TickRecord

__all__ = ["JointTorqueForces", "SensedForces", "contact_forces", "joint_torque_forces"]

Array = NDArray[np.float64]


def joint_torque_forces(robot: Any, legs: Sequence[str], q: Array, tau_prev: Array) -> Array:
    """Ground force on each foot (4, 2) [N] from the joint torques of the previous tick (massless-leg statics,
    ``ContactSettings.force_source = "joint_torque"``): ``f = -(R J)^{-T} τ`` per leg, 0 where J is singular.

    Args:
        robot: The :class:`~wbc_modes.robot.model.RobotModel` (its planar legs' ``fk``).
        legs: Leg names in the controller's order.
        q: Generalised positions (11,).
        tau_prev: Total joint torques of the previous tick (8,) [N m].
    """
    c, s = math.cos(q[2]), math.sin(q[2])
    R = np.array([[c, -s], [s, c]])
    out = np.zeros((4, 2))
    leg_models: Mapping[str, Any] = robot.legs
    for i, leg in enumerate(legs):
        _, J = leg_models[leg].fk(q[3 + 2 * i:5 + 2 * i])
        try:
            out[i] = -np.linalg.solve((R @ J).T, tau_prev[2 * i:2 * i + 2])
        except np.linalg.LinAlgError:
            out[i] = 0.0
    return out


class SensedForces:
    """The foot forces as the robot's sensors give them (``force_source = "sensor"``)."""

    def __call__(self, state: RobotState, q: Array) -> Array:
        """This tick's foot forces (4, 2) [N]."""
        return np.asarray(state.foot_forces, dtype=np.float64)


class JointTorqueForces:
    """The foot forces estimated from the previous tick's total joint torques (``force_source = "joint_torque"``,
    :func:`joint_torque_forces`); an estimator named ``"joint_torque_forces"`` that keeps those torques.

    Args:
        robot: The robot model (its legs' kinematics).
        legs: Leg names in the controller's order.
    """

    name = "joint_torque_forces"
    needs_dynamics = False

    def __init__(self, robot: Any, legs: Sequence[str]) -> None:
        self.robot, self.legs = robot, tuple(legs)
        self._tau = np.zeros(2 * len(self.legs))  # [N m] the plant's joint torques of the last tick

    def reset(self) -> None:
        """No torques yet (a new run): the first tick estimates zero forces."""
        self._tau[:] = 0.0

    def end_tick(self, record: TickRecord) -> None:
        """Keep the torques the plant receives this tick (motors + springs + friction): the next tick's input."""
        self._tau[:] = record.tau_total

    def __call__(self, state: RobotState, q: Array) -> Array:
        """This tick's foot forces (4, 2) [N] from the last tick's torques at this tick's configuration."""
        return joint_torque_forces(self.robot, self.legs, q, self._tau)


def contact_forces(source: str, robot: Any, legs: Sequence[str]) -> SensedForces | JointTorqueForces:
    """The force source ``source`` names (``ContactSettings.force_source``, validated there)."""
    return SensedForces() if source == "sensor" else JointTorqueForces(robot, legs)
