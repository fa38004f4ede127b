"""The reduced QP's structured elimination in one compiled call (numba, cached on disk; :mod:`.reduce`).

Its own module: the kernel is loaded by a :class:`~wbc_modes.control.qp.TorqueQP` that reduces
(``QPSettings.reduce``, the default; at its construction), not by every process that imports the solver.
``tests/unit/test_qp_reduce.py`` checks it against the same maths in numpy / scipy.

Written as loops rather than LAPACK / BLAS calls: the matrices are small (n_eq ≤ ~20, a handful of right-hand
sides) and sparse (the QP's Hessian is nearly diagonal, each friction-cone or torque-limit row touches one or two
variables, ``E``'s bottom rows are ``[-I | 0]``), so the calls' fixed costs (copies into Fortran order, workspace
allocation, dispatch) were most of the elimination's time; the loops skip the zero entries and keep their inner
loops contiguous (vectorisable axpy's, no reductions).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..._compiled import F1, F2, kernel

__all__ = ["eliminate_torques", "reduce_from_basis", "torque_basis"]

Array = NDArray[np.float64]


@kernel()
def _sparse_product(A: Array, B: Array, out: Array) -> None:
    """``out = A B`` skipping A's zero entries, row by row as axpy's over B's contiguous rows."""
    k = B.shape[1]
    for i in range(A.shape[0]):
        for j in range(k):
            out[i, j] = 0.0
        for m in range(A.shape[1]):
            a = A[i, m]
            if a != 0.0:
                for j in range(k):
                    out[i, j] += a * B[m, j]


@kernel(F2, F1, F2, F2)
def torque_basis(A: Array, b: Array, LU: Array, out: Array) -> bool:
    """``A_w [W | w0] = [A_τ | b]`` for ``A = [A_w, A_τ]`` (n_eq, n) with ``A_w`` square: Gaussian elimination with
    partial pivoting (LAPACK ``dgesv``'s algorithm, unblocked) into ``out`` (n_eq, n − n_eq + 1).

    For the default stack's equalities (dynamics then no-slip) ``A_w`` is the KKT matrix ``[[M, −J_cᵀ], [J_c, 0]]``
    and ``w0`` the passive solution of eq. (1) with τ = 0; ``[W; −I]`` spans the torques' effect.

    Args:
        LU: Workspace (n_eq, n + 1): ``[A_w | A_τ b]``, overwritten by the elimination.

    Returns:
        ``False`` if ``A_w`` is exactly singular (a zero pivot, as ``dgesv``'s ``info > 0``): ``out`` is then left
        as it was.
    """
    n_eq, n = A.shape
    k = n - n_eq + 1
    w = n_eq + k
    for i in range(n_eq):  # [A_w | A_τ | b]
        for j in range(n):
            LU[i, j] = A[i, j]
        LU[i, w - 1] = b[i]
    for c in range(n_eq):  # forward elimination, the right-hand sides along
        p, best = c, abs(LU[c, c])
        for r in range(c + 1, n_eq):
            a = abs(LU[r, c])
            if a > best:
                p, best = r, a
        if best == 0.0:
            return False
        if p != c:
            for j in range(c, w):
                LU[c, j], LU[p, j] = LU[p, j], LU[c, j]
        piv = LU[c, c]
        for r in range(c + 1, n_eq):
            f = LU[r, c] / piv
            if f != 0.0:
                for j in range(c + 1, w):
                    LU[r, j] -= f * LU[c, j]
    for c in range(n_eq - 1, -1, -1):  # back substitution, row c of [W | w0] then its share out of the rows above
        piv = LU[c, c]
        for j in range(k):
            out[c, j] = LU[c, n_eq + j] / piv
        for r in range(c):
            f = LU[r, c]
            if f != 0.0:
                for j in range(k):
                    LU[r, n_eq + j] -= f * out[c, j]
    return True


@kernel()
def _reduced_products(H: Array, g: Array, C: Array, l: Array, u: Array, E: Array, HE: Array, G: Array, CE: Array,
                      l_y: Array, u_y: Array) -> None:
    """``HE = H E`` with ``g`` added to its last column, ``G = Eᵀ HE``, ``CE = C E`` and the reduced bounds
    ``l_y = l − C x0``, ``u_y = u − C x0`` (``E = [T | x0]``)."""
    n = E.shape[0]
    k = E.shape[1]
    _sparse_product(H, E, HE)  # HE = H E + [0 | g]
    for i in range(n):
        HE[i, k - 1] += g[i]
    for a in range(k):  # G = Eᵀ HE
        for j in range(k):
            G[a, j] = 0.0
    for i in range(n):
        for a in range(k):
            e = E[i, a]
            if e != 0.0:
                for j in range(k):
                    G[a, j] += e * HE[i, j]
    _sparse_product(C, E, CE)  # CE = C E, the reduced bounds
    for i in range(C.shape[0]):
        l_y[i] = l[i] - CE[i, k - 1]
        u_y[i] = u[i] - CE[i, k - 1]


@kernel(F2, F1, F2, F1, F2, F1, F1, F2, F2, F2, F2, F1, F1, F2)
def eliminate_torques(A: Array, b: Array, H: Array, g: Array, C: Array, l: Array, u: Array, E: Array, HE: Array,
                      G: Array, CE: Array, l_y: Array, u_y: Array, LU: Array) -> bool:
    """:class:`~wbc_modes.control.qp.reduce.EqualityElimination`'s ``"torques"`` reduction in one compiled call.

    ``A = [A_w, A_τ]`` (n_eq, n), ``A_w`` square: :func:`torque_basis` fills the top n_eq rows of ``E = [T | x0]``
    (its bottom rows, ``[-I | 0]``, are the caller's, set once); then ``HE = H E`` with ``g`` added to its last
    column, ``G = Eᵀ HE``, ``CE = C E`` and the reduced bounds ``l_y = l − C x0``, ``u_y = u − C x0``.

    Args:
        LU: Workspace (n_eq, n_eq + k), k = E's columns: ``[A_w | A_τ b]``, overwritten by the elimination.

    Returns:
        ``False`` if ``A_w`` is exactly singular (a zero pivot, as ``dgesv``'s ``info > 0``): ``E`` and the
        reduced QP are then left as they were.
    """
    if not torque_basis(A, b, LU, E[:A.shape[0]]):
        return False
    _reduced_products(H, g, C, l, u, E, HE, G, CE, l_y, u_y)
    return True


@kernel(F2, F2, F1, F2, F1, F1, F2, F2, F2, F2, F1, F1)
def reduce_from_basis(basis: Array, H: Array, g: Array, C: Array, l: Array, u: Array, E: Array, HE: Array,
                      G: Array, CE: Array, l_y: Array, u_y: Array) -> None:
    """:func:`eliminate_torques` with the elimination already made (``basis`` = ``[W | w0]``, n_eq rows, from
    :func:`torque_basis`, e.g. by the stack that built the problem): copied into E's top rows, then the products."""
    for i in range(basis.shape[0]):
        for j in range(basis.shape[1]):
            E[i, j] = basis[i, j]
    _reduced_products(H, g, C, l, u, E, HE, G, CE, l_y, u_y)
