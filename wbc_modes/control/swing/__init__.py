"""The swing legs: everything a leg does between lift-off and touch-down, in one package.

* :mod:`~wbc_modes.control.swing.stage` — the swing stage of one tick (reflexes → eq. (19)'s targets → planned
  paths → torques), the whole-body controller's ``ctrl.swing``;
* :mod:`~wbc_modes.control.swing.eq19` — eq. (19): the target schedule (retract / sweep / attack, the
  ground-following lengths, leg retraction, the rate limit, the pronk's extension rule) and its PD;
* :mod:`~wbc_modes.control.swing.torques` — eq. (19)'s torques with the spring feed-forward, the disturbance
  observer and the limits;
* :mod:`~wbc_modes.control.swing.reflexes` — the reflexes (roughness margin, rough-ground lift, scuff, late
  touch-down search) as named objects with their own frozen settings;
* :mod:`~wbc_modes.control.swing.settings` / :mod:`~wbc_modes.control.swing.design` — eq. (19)'s settings and
  their physics design from each energy's plan; :mod:`~wbc_modes.control.swing.sensing` — the ballistic time to
  touch-down and the late ends; :mod:`~wbc_modes.control.swing.bounds` — the physics bounds of a swing's work;
* :mod:`~wbc_modes.control.swing.leg_dynamics` — a swing leg's rigid-body dynamics with its springs, identified
  from the robot's Pinocchio model;
* :mod:`~wbc_modes.control.swing.path` — the swing's boundary-value problem per energy (least electrical energy
  and |work|, clearance, torque limits, flight pitch) and its solution;
* :mod:`~wbc_modes.control.swing.follower` — the paths per energy (solved at nodes, cached, interpolated) and the
  legs that fly them;
* :mod:`~wbc_modes.control.swing.redesign` — the stage redesigned for the loop's actuation delay when its estimate
  changes (an event; a null object without a delay estimator).
"""

from .leg_dynamics import JointPath, LegDynamics, LegInverseDynamics
from .path_settings import PathSettings
from .reflexes import (
    DEFAULT_REFLEXES,
    LateSearch,
    LateSearchSettings,
    RoughLift,
    RoughLiftSettings,
    RoughnessMargin,
    RoughnessMarginSettings,
    ScuffReflex,
    ScuffSettings,
    SwingReflex,
    build_reflex,
)
from .settings import SwingSettings

__all__ = [
    "build_reflex",
    "DEFAULT_REFLEXES",
    "JointPath",
    "LateSearch",
    "LateSearchSettings",
    "LegDynamics",
    "LegInverseDynamics",
    "PathSettings",
    "RoughLift",
    "RoughLiftSettings",
    "RoughnessMargin",
    "RoughnessMarginSettings",
    "ScuffReflex",
    "ScuffSettings",
    "SwingReflex",
    "SwingSettings",
]
