"""The contact phase (paper Fig. 5, §V-A): which legs are on the ground, and when a stance begins and ends.

* :mod:`~wbc_modes.control.phase.state_machine` — ``ContactStateMachine``: the phase, the stance-group schedule
  and the touch-downs;
* :mod:`~wbc_modes.control.phase.takeoff` — the take-off rules as objects (force, stretch, phase, feasibility,
  the flight rule), added and removed by name;
* :mod:`~wbc_modes.control.phase.estimator` — ``PhaseEstimator``: the machine and its rules on the full robot's
  sensed forces, single support included.

``PhaseEstimator`` is imported on first use: it reads the controller's settings, which the state machine and
the rules do not need (a simulator of the hybrid model imports the machine alone).
"""

from ..._lazy import lazy_attributes
from .state_machine import PHASES, ContactEvent, ContactStateMachine
from .takeoff import (
    FeasibilityTakeoff,
    ForceTakeoff,
    PhaseInputs,
    PhaseTakeoff,
    StretchTakeoff,
    TakeoffRule,
    flight_too_low,
    passive_margin,
)

__all__ = ["PHASES", "ContactEvent", "ContactStateMachine", "FeasibilityTakeoff", "ForceTakeoff", "PhaseEstimator",
           "PhaseInputs", "PhaseTakeoff", "StretchTakeoff", "TakeoffRule", "flight_too_low", "passive_margin"]

__getattr__, __dir__ = lazy_attributes(__name__, {"PhaseEstimator": ".estimator"}, globals())
