"""Controllers: the double-support mode controller (eqs. 16–18) and the contact state machine (Fig. 5).

The flight / swing controller (eq. 19) lives in :mod:`wbc_modes.control.flight`; import it from its module.
The torque QP (eq. 1, §VI-A) is the package :mod:`wbc_modes.control.qp` (tasks, constraints, ``QPStack``); its
main names are re-exported here.
"""

from .mode_controller import PAPER_GAINS, ModeCommand, ModeController, weighted_distribution
from .qp import QPInputs, QPSettings, QPStack, TorqueQP, TorqueQPProblem, TorqueQPSolution, default_stack
from .state_machine import PHASES, ContactEvent, ContactStateMachine

__all__ = [
    "PAPER_GAINS",
    "PHASES",
    "ContactEvent",
    "ContactStateMachine",
    "ModeCommand",
    "ModeController",
    "QPInputs",
    "QPSettings",
    "QPStack",
    "TorqueQP",
    "TorqueQPProblem",
    "TorqueQPSolution",
    "default_stack",
    "weighted_distribution",
]
