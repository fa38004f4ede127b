"""Controllers: the double-support mode controller (eqs. 16–18) and the contact state machine (Fig. 5).

The flight / swing controller (eq. 19) lives in :mod:`wbc_modes.control.flight` and the torque QP in
:mod:`wbc_modes.control.torque_qp`; import them from their modules.
"""

from .mode_controller import PAPER_GAINS, ModeCommand, ModeController, weighted_distribution
from .state_machine import PHASES, ContactEvent, ContactStateMachine

__all__ = [
    "PAPER_GAINS",
    "PHASES",
    "ContactEvent",
    "ContactStateMachine",
    "ModeCommand",
    "ModeController",
    "weighted_distribution",
]
