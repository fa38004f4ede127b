"""wbc_modes: whole-body control of elastic legged robots on their nonlinear modes.

The reduced model, the modal analysis and the errors import eagerly; the full-robot names (which load
Pinocchio and ProxQP) and the controllers import on first use.
"""

from __future__ import annotations

from ._lazy import lazy_attributes
from .errors import *  # noqa: F401,F403
from .errors import __all__ as _errors_all
from .modes import Eigenmanifold, ManifoldSettings, Orbit, compute_eigenmanifold
from .params import SagittalParams
from .reduced.model import LinearModes, ReducedModel

#: name -> module, imported on first attribute access (PEP 562)
_LAZY = {
    # gait planning and control (paper §IV–V)
    "GaitPlanner": ".planning",
    "GaitPlan": ".planning",
    "TouchdownFit": ".planning",
    "ModeController": ".control.mode_controller",
    "ModeCommand": ".control.mode_controller",
    "ContactStateMachine": ".control.phase.state_machine",
    "ContactEvent": ".control.phase.state_machine",
    "FlightController": ".control.swing.eq19",
    "QPStack": ".control.qp",
    "QPInputs": ".control.qp",
    "QPLayout": ".control.qp",
    "QPSettings": ".control.qp",
    "default_stack": ".control.qp",
    "TorqueQP": ".control.qp",
    "TorqueQPProblem": ".control.qp",
    "TorqueQPSolution": ".control.qp",
    "TorqueQPWeights": ".control.qp",
    "build_torque_qp": ".control.qp",
    "solve_torque_qp": ".control.qp",
    "WholeBodyController": ".control.controller",
    "ControlOutput": ".control.tick",
    "RobotState": ".control.tick",
    "ControllerSettings": ".control.settings",
    "ContactSettings": ".control.settings",
    "SwingSettings": ".control.settings",
    "EnergySchedule": ".control.settings",
    "ModeGains": ".control.settings",
    "with_overrides": ".control.settings",
    "PhaseEstimator": ".control.phase",
    "GaitLibrary": ".gaits",
    "GaitModel": ".gaits",
    "paper_library": ".gaits",
    # the full robot (paper §VI)
    "RobotModel": ".robot.model",
    "RobotDynamics": ".robot.model",
    "LumpedInertia": ".robot.model",
    "TrunkPose": ".robot.model",
    "JointSprings": ".robot.springs",
    "PairSpring": ".robot.springs",
    "PairGeometry": ".robot.springs",
    "PlanarLeg": ".robot.kinematics",
    "LegsKinematics": ".robot.kinematics",
    "planar_legs": ".robot.kinematics",
    "PolynomialFit": ".robot.spring_fit",
    # the reduced model from a robot, and the spring design (paper §III)
    "LegWorkspace": ".params",
    "SagittalGeometry": ".params",
    "SpringDesigner": ".design",
    "SpringDesign": ".design",
    "DesignSettings": ".design",
    "DesignEvaluation": ".design",
    "ConstraintMargin": ".design",
    "SpeedMap": ".design",
    "design_springs": ".design",
    "evaluate_design": ".design",
}

__all__ = [
    *_errors_all,
    "SagittalParams",
    "ReducedModel",
    "LinearModes",
    "Eigenmanifold",
    "ManifoldSettings",
    "Orbit",
    "compute_eigenmanifold",
    *_LAZY,
]


__getattr__, __dir__ = lazy_attributes(__name__, _LAZY, globals())
