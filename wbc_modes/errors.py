"""One exception hierarchy for the whole library, rooted at :class:`WbcModesError`.

Every error names the offending value and what was expected, so that a user reading only the
message knows what to change.  Subclasses also derive from the matching built-in exception
(``ValueError``, ``RuntimeError``) where that helps callers that already catch those.
"""

from __future__ import annotations

__all__ = [
    "CommandError",
    "ConvergenceError",
    "DesignInfeasibleError",
    "EnergyOutOfRangeError",
    "InfeasibleGaitError",
    "NumericalError",
    "ManifoldFileError",
    "ParameterError",
    "PlanningError",
    "QPError",
    "RobotDescriptionError",
    "SimulationError",
    "WbcModesError",
]


class WbcModesError(Exception):
    """Root of every error raised by ``wbc_modes`` (and by ``robots`` / ``sim``)."""


class ParameterError(WbcModesError, ValueError):
    """A parameter or input has a bad value (non-finite, wrong sign, wrong shape, unknown name)."""


class EnergyOutOfRangeError(ParameterError):
    """An energy lies outside the range an eigenmanifold or planner was computed for."""


class ConvergenceError(WbcModesError, RuntimeError):
    """A Newton iteration (shooting, continuation, root finding) did not converge."""


class ManifoldFileError(WbcModesError, ValueError):
    """A saved eigenmanifold cannot be loaded: bad file, or made for other parameters."""


class PlanningError(WbcModesError, ValueError):
    """A gait cannot be planned for the requested energy, direction or friction."""


class InfeasibleGaitError(PlanningError):
    """No part of the requested modal orbit satisfies the ground-reaction-force constraints."""


class NumericalError(WbcModesError, ArithmeticError):
    """A computation failed at a run-time state (e.g. a singular leg configuration), not because of user input.

    Controllers catch it inside the control loop and fall back (see ``WholeBodyController``).
    """


class RobotDescriptionError(WbcModesError, ValueError):
    """A robot description is unknown, incomplete or inconsistent with its URDF."""


class QPError(WbcModesError, RuntimeError):
    """The torque QP could not be built or solved."""


class SimulationError(WbcModesError, RuntimeError):
    """A simulation could not be set up or stepped."""


class DesignInfeasibleError(WbcModesError, ValueError):
    """No spring design (k_α, k_r, r0) meets a design request (:mod:`wbc_modes.design.search`, paper §III).

    Attributes:
        constraint: Name of the binding constraint at the best design found (e.g. ``"spring_torque"``).
        margin: Its margin in its own units (negative: violated by that much).
        units: The units of ``margin``.
        evaluation: The best design's full evaluation (a ``DesignEvaluation``), or None.
    """

    def __init__(self, message: str, constraint: str = "", margin: float = float("nan"), units: str = "",
                 evaluation: object | None = None) -> None:
        super().__init__(message)
        self.constraint = constraint
        self.margin = margin
        self.units = units
        self.evaluation = evaluation


class CommandError(ParameterError):
    """A locomotion command the robot cannot take: an unknown gait, a speed outside the gait's range, a NaN
    (:meth:`wbc_modes.control.command.LocomotionController.command`)."""
