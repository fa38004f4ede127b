"""The mode controller's gains: the paper's values (§VI-C) and the validation every gain matrix passes.

Shared by the settings (:class:`~wbc_modes.control.settings.ModeGains`) and the controller that uses them
(:class:`~wbc_modes.control.mode_controller.ModeController`), so that neither imports the other.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ParameterError

__all__ = ["PAPER_GAINS", "gain_matrix"]

Array = NDArray[np.float64]

#: The paper's gains (§VI-C): K = 10 I, D = diag(13, 13, 30), γ = 10, A = diag(1, 1e-3, 1, 1e-3).
PAPER_GAINS = {
    "K": np.diag([10.0, 10.0, 10.0]),
    "D": np.diag([13.0, 13.0, 30.0]),
    "gamma": 10.0,
    "A": np.diag([1.0, 1e-3, 1.0, 1e-3]),
}


def gain_matrix(value: ArrayLike, name: str, n: int) -> Array:
    """Scalar, (n,) diagonal or (n, n) matrix -> symmetric positive definite (n, n), else ParameterError."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, a ({n},) diagonal or a ({n}, {n}) matrix, got {value!r}") from None
    if arr.ndim == 0:
        arr = float(arr) * np.eye(n)
    elif arr.shape == (n,):
        arr = np.diag(arr)
    elif arr.shape != (n, n):
        raise ParameterError(f"{name} must be a scalar, ({n},) or ({n}, {n}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got {arr.tolist()}")
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-12):
        raise ParameterError(f"{name} must be symmetric, got {arr.tolist()}")
    eig = np.linalg.eigvalsh(arr)
    if eig.min() <= 0.0:
        raise ParameterError(f"{name} must be positive definite, got {arr.tolist()} (smallest eigenvalue {eig.min():.4g})")
    return arr
