"""Compiled checks of a torque QP and its solution (numba, cached on disk).

:func:`finite_problem` is :func:`wbc_modes.control.qp.solver._finite` (every entry of H, g, A, b, C finite, no
NaN in l, u) and :func:`solution_residuals` the two checks of a solution (:meth:`TorqueQPProblem.dynamics_residual`
and :meth:`TorqueQPProblem.inequality_violation`) in one pass each, without the dozen numpy temporaries per tick
the methods allocate; :func:`expand_checked` is a reduced solution mapped back (``x = x0 + T y``,
:meth:`~wbc_modes.control.qp.reduce.EqualityElimination.expand`) with both checks in the same call.
``tests/unit/test_torque_qp.py`` and ``tests/unit/test_qp_reduce.py`` check them against those methods.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..._compiled import F1, F2, kernel

__all__ = ["expand_checked", "finite_problem", "passive_kkt_solve", "solution_residuals"]

Array = NDArray[np.float64]

_jit = kernel()  # helpers and kernels outside the tick: compiled at their first call


@_jit
def _finite_2d(a: Array) -> bool:
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not math.isfinite(a[i, j]):
                return False
    return True


@_jit
def _finite_1d(a: Array) -> bool:
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return False
    return True


@kernel(F2, F1, F2, F1, F2, F1, F1)
def finite_problem(H: Array, g: Array, A: Array, b: Array, C: Array, l: Array, u: Array) -> bool:
    """No NaN or inf in H, g, A, b, C and no NaN in the bounds l, u (infinite bounds allowed)."""
    if not (_finite_2d(H) and _finite_1d(g) and _finite_2d(A) and _finite_1d(b) and _finite_2d(C)):
        return False
    for i in range(l.shape[0]):
        if math.isnan(l[i]):
            return False
    for i in range(u.shape[0]):
        if math.isnan(u[i]):
            return False
    return True


@_jit
def _residuals(A: Array, b: Array, C: Array, l: Array, u: Array, x: Array) -> tuple[float, float]:
    res = 0.0
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[i, j] * x[j]
        r = abs(s - b[i])
        if r > res or math.isnan(r):
            res = r
    viol = 0.0
    for i in range(C.shape[0]):
        s = 0.0
        for j in range(C.shape[1]):
            s += C[i, j] * x[j]
        lo, hi = l[i] - s, s - u[i]
        if lo > viol or math.isnan(lo):
            viol = lo
        if hi > viol or math.isnan(hi):
            viol = hi
    return res, viol


@kernel(F2, F1, F2, F1, F1, F1)
def solution_residuals(A: Array, b: Array, C: Array, l: Array, u: Array, x: Array) -> tuple[float, float]:
    """``(max |A x − b|, largest violation of l <= C x <= u)`` (each 0 for no rows; a NaN entry gives NaN)."""
    return _residuals(A, b, C, l, u, x)


@kernel(F2, F1, F2, F1, F2, F1, F1, F1)
def expand_checked(E: Array, y: Array, A: Array, b: Array, C: Array, l: Array, u: Array,
                   x: Array) -> tuple[bool, float, float]:
    """A reduced solution mapped back and checked in one call: ``x = T y + x0`` with ``E = [T | x0]`` written into
    ``x``, then ``(every entry of x finite, max |A x − b|, largest violation of l <= C x <= u)`` as
    :func:`solution_residuals` (the residuals are ``inf`` when x is not finite)."""
    n_y = E.shape[1] - 1
    finite = True
    for i in range(E.shape[0]):
        s = E[i, n_y]
        for j in range(n_y):
            s += E[i, j] * y[j]
        x[i] = s
        if not math.isfinite(s):
            finite = False
    if not finite:
        return False, math.inf, math.inf
    res, viol = _residuals(A, b, C, l, u, x)
    return True, res, viol


@kernel(F2, F1, F2, F1, F1, F2, F1)
def passive_kkt_solve(M: Array, h: Array, J: Array, Jdot_v: Array, f_known: Array, kkt: Array,
                      rhs: Array) -> Array:
    """:func:`wbc_modes.control.qp.problem.solve_passive`'s system filled and solved in one compiled call
    (LAPACK's LU, as ``np.linalg.solve``); raises ``np.linalg.LinAlgError`` on a singular system."""
    n_v, m = M.shape[0], J.shape[0]
    for i in range(n_v):
        for j in range(n_v):
            kkt[i, j] = M[i, j]
        for c in range(m):
            kkt[i, n_v + c] = -J[c, i]
        rhs[i] = f_known[i] - h[i]
    for c in range(m):
        for j in range(n_v):
            kkt[n_v + c, j] = J[c, j]
        for d in range(m):
            kkt[n_v + c, n_v + d] = 0.0
        rhs[n_v + c] = -Jdot_v[c]
    return np.linalg.solve(kkt, rhs)
