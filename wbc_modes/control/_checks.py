"""Field checks shared by the settings dataclasses, and the controller's checks of its robot and manifold (each
raises a :class:`~wbc_modes.errors.ParameterError` naming the class or robot, the field and the bad value)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from ..errors import ParameterError

#: The grounds the controller can measure its heights from (``ControllerSettings.ground``,
#: :mod:`wbc_modes.control.estimation.ground`).
GROUND_MODELS: tuple[str, ...] = ("flat", "height", "plane")

#: The spring parameters the on-line estimate can fit (``ControllerSettings.spring_adaptation_parameters``,
#: :mod:`wbc_modes.control.estimation.spring_adapt`).
SPRING_PARAMETERS: tuple[str, ...] = ("k_alpha", "k_r", "r0")


def _nonneg(obj: object, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= 0):
            raise ParameterError(f"{type(obj).__name__}.{name} must be finite and >= 0, got {v!r}")


def _positive(obj: object, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise ParameterError(f"{type(obj).__name__}.{name} must be finite and > 0, got {v!r}")


def _bools(obj: object, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if not isinstance(v, bool):
            raise ParameterError(f"{type(obj).__name__}.{name} must be True or False, got {v!r}")


def _optional_nonneg(obj: object, *names: str) -> None:
    for name in names:
        if getattr(obj, name) is not None:
            _nonneg(obj, name)


def check_passive_axes(manifold: Any, passive_axes: tuple[bool, bool, bool], tol: float = 1e-9) -> None:
    """Refuse ``QPSettings.passive_axes`` that leaves out an axis the mode moves along.

    On such an axis the torque QP makes the trunk's acceleration the wrench alone, which is right only where the
    mode's own acceleration is 0: an axis on which every orbit of ``manifold`` (its ``orbits``, each with
    ``states`` (n, 6) = [x_b, ẋ_b]) stays within ``tol`` of 0 (the swing modes' pitch).
    """
    names = ("x", "z", "phi")
    orbits, mode = manifold.orbits, manifold.mode
    for k, passive in enumerate(passive_axes):
        if passive:
            continue
        amp = max((float(abs(o.states[:, k]).max()) for o in orbits), default=0.0)
        if not amp <= tol:
            raise ParameterError(f"QPSettings.passive_axes leaves out {names[k]}, but the {mode} eigenmanifold "
                                 f"moves along it (max |{names[k]}| = {amp:.3g} over its orbits); only an axis "
                                 f"the mode does not move can be tracked without its passive motion")


def check_straight_legs(robot: Any, legs: Sequence[str]) -> tuple[float, float]:
    """Thigh and shank lengths [m] of ``robot``'s ``legs`` (a :class:`~wbc_modes.robot.model.RobotModel`); the
    controller's swing kinematics assume straight legs hanging along -z with equal links."""
    l1, l2 = robot.legs[legs[0]].lengths
    for name in legs:
        leg = robot.legs[name]
        if leg.sigma not in (1.0, -1.0) or leg.u1 != (0.0, -l1) or leg.u2 != (0.0, -l2):
            raise ParameterError(
                f"WholeBodyController needs straight legs hanging along -z with hip axes along ±y and equal "
                f"links ({l1} m, {l2} m); robot {robot.desc.name!r} leg {name} has sigma = {leg.sigma}, "
                f"u1 = {leg.u1}, u2 = {leg.u2}"
            )
    return float(l1), float(l2)
