"""The swing legs: a path planned per energy with the springs (eq. 19 with the springs left to swing the leg).

* :mod:`~wbc_modes.control.swing.leg_dynamics` — a swing leg's rigid-body dynamics with its springs, identified
  from the robot's Pinocchio model;
* :mod:`~wbc_modes.control.swing.path` — the swing's boundary-value problem per energy (least electrical energy
  and |work|, clearance, torque limits, flight pitch) and its solution;
* :mod:`~wbc_modes.control.swing.follower` — the paths per energy (solved at nodes, cached, interpolated) and the
  legs that fly them.
"""

from .leg_dynamics import JointPath, LegDynamics, LegInverseDynamics
from .path_settings import PathSettings

__all__ = ["JointPath", "LegDynamics", "LegInverseDynamics", "PathSettings"]
