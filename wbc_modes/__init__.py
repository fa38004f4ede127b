"""wbc_modes: whole-body control of elastic legged robots on their nonlinear modes."""
from .errors import *  # noqa: F401,F403
from .errors import __all__ as _errors_all
from .params import SagittalParams
from .reduced.model import ReducedModel, LinearModes

__all__ = [*_errors_all, "SagittalParams", "ReducedModel", "LinearModes"]
