"""The whole-body-control stack (paper §V–VI) and its parts.

* :mod:`~wbc_modes.control.controller` — ``WholeBodyController``: the tick as a one-way pipeline;
* :mod:`~wbc_modes.control.settings`, :mod:`~wbc_modes.control.presets` — typed frozen settings, trot / pronk;
* :mod:`~wbc_modes.control.phase.estimator` — ``PhaseEstimator`` with take-off rules as objects (Fig. 5);
* :mod:`~wbc_modes.control.mode_controller` — ``ModeController``, eqs. (16)–(18);
* :mod:`~wbc_modes.control.stance` — the mode wrench realised by the torque QP;
* :mod:`~wbc_modes.control.swing` — the swing legs: eq. (19) and its schedule, the reflexes, the paths planned
  with the springs, the torques (:mod:`~wbc_modes.control.swing.stage`: one tick);
* :mod:`~wbc_modes.control.qp` — the torque QP (eq. 1, §VI-A) as tasks and constraints (``QPStack``); its main
  names are re-exported here.

Import the controller, settings, presets and phase estimator from their modules.
"""

from .mode_controller import PAPER_GAINS, ModeCommand, ModeController, weighted_distribution
from .phase.state_machine import PHASES, ContactEvent, ContactStateMachine
from .qp import QPInputs, QPSettings, QPStack, TorqueQP, TorqueQPProblem, TorqueQPSolution, default_stack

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
