"""wbc_modes: whole-body control of elastic legged robots on their nonlinear modes."""

from .errors import *  # noqa: F401,F403
from .errors import __all__ as _errors_all
from .modes import Eigenmanifold, ManifoldSettings, Orbit, compute_eigenmanifold
from .params import SagittalParams
from .reduced.model import LinearModes, ReducedModel

__all__ = [
    *_errors_all,
    "SagittalParams",
    "ReducedModel",
    "LinearModes",
    "Eigenmanifold",
    "ManifoldSettings",
    "Orbit",
    "compute_eigenmanifold",
]
