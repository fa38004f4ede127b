"""Compiled helpers of :class:`~wbc_modes.robot.model.RobotModel`'s per-tick terms (numba, cached on disk)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .._compiled import F2A, kernel

__all__ = ["symmetric_from_upper"]

Array = NDArray[np.float64]


@kernel(F2A)
def symmetric_from_upper(M: Array) -> Array:
    """A new C-ordered copy of ``M`` with its strictly lower triangle taken from the upper one: the joint-space
    inertia from Pinocchio's CRBA, which fills the upper triangle only (``data.M``, column-major)."""
    n = M.shape[0]
    out = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            v = M[i, j]
            out[i, j] = v
            out[j, i] = v
    return out
