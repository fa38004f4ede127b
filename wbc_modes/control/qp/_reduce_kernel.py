"""The reduced QP's structured elimination in one compiled call (numba, cached on disk; :mod:`.reduce`).

Its own module: the reduced QP is opt-in (``QPSettings.reduce``), so the kernel is loaded by a
:class:`~wbc_modes.control.qp.TorqueQP` that reduces (at its construction), not by every process that imports the
solver.  ``tests/unit/test_qp_reduce.py`` checks it against the same maths in numpy / scipy.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..._compiled import F1, F2, kernel

__all__ = ["eliminate_torques"]

Array = NDArray[np.float64]


@kernel(F2, F1, F2, F1, F2, F1, F1, F2, F2, F2, F2, F1, F1)
def eliminate_torques(A: Array, b: Array, H: Array, g: Array, C: Array, l: Array, u: Array, E: Array, HE: Array,
                      G: Array, CE: Array, l_y: Array, u_y: Array) -> None:
    """:class:`~wbc_modes.control.qp.reduce.EqualityElimination`'s ``"torques"`` reduction in one compiled call.

    ``A = [A_w, A_τ]`` (n_eq, n), ``A_w`` square: ``A_w [W | w0] = [A_τ | b]`` (LAPACK's LU, as ``dgesv``) fills
    the top n_eq rows of ``E = [T | x0]`` (its bottom rows, ``[-I | 0]``, are the caller's, set once); then
    ``HE = H E`` with ``g`` added to its last column, ``G = Eᵀ HE``, ``CE = C E`` and the reduced bounds
    ``l_y = l − C x0``, ``u_y = u − C x0``.  Raises ``np.linalg.LinAlgError`` for an exactly singular ``A_w``.
    """
    n_eq, n = A.shape
    k = E.shape[1]
    R = np.empty((n_eq, k))
    for i in range(n_eq):
        for j in range(k - 1):
            R[i, j] = A[i, n_eq + j]
        R[i, k - 1] = b[i]
    sol = np.linalg.solve(np.ascontiguousarray(A[:, :n_eq]), R)
    for i in range(n_eq):
        for j in range(k):
            E[i, j] = sol[i, j]
    np.dot(H, E, HE)
    for i in range(n):
        HE[i, k - 1] += g[i]
    np.dot(E.T, HE, G)
    np.dot(C, E, CE)
    for i in range(C.shape[0]):
        l_y[i] = l[i] - CE[i, k - 1]
        u_y[i] = u[i] - CE[i, k - 1]
