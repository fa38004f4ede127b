"""Commanded locomotion: a robot that stands, starts, changes speed and gait, reverses and stops on command.

* :class:`LocomotionController` — ``command(speed, gait, direction)``, ``stop()``, ``stand()`` and ``step(state)``;
  its :attr:`~LocomotionController.state` and :attr:`~LocomotionController.current_command`.
* :class:`Posture` — four feet on the ground: standing at the springs' static equilibrium, the hop that starts a
  gait, the catch that ends one (:mod:`wbc_modes.control.command.posture`).
"""

from .locomotion import STATES, Command, CommandSettings, LocomotionController
from .posture import Posture, PostureSettings, PostureWrench, static_equilibrium

__all__ = [
    "STATES",
    "Command",
    "CommandSettings",
    "LocomotionController",
    "Posture",
    "PostureSettings",
    "PostureWrench",
    "static_equilibrium",
]
