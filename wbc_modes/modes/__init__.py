"""Nonlinear modal analysis of the reduced model: brake-orbit shooting, continuation, eigenmanifolds."""

from .continuation import MODES, ContinuationResult, continue_mode
from .manifold import Eigenmanifold, ManifoldSettings, compute_eigenmanifold, default_cache_dir
from .shooting import STATE_NAMES, BrakeSolution, Orbit, full_period, integrate, solve_brake_orbits

__all__ = [
    "MODES",
    "STATE_NAMES",
    "BrakeSolution",
    "ContinuationResult",
    "Eigenmanifold",
    "ManifoldSettings",
    "Orbit",
    "compute_eigenmanifold",
    "continue_mode",
    "default_cache_dir",
    "full_period",
    "integrate",
    "solve_brake_orbits",
]
