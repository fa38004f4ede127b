"""Compiled kernels of the torque QP: checks of a problem and its solution, and the rows and gradients the
default stack refills every tick (numba, cached on disk).

:func:`finite_problem` is :func:`wbc_modes.control.qp.solver._finite` (every entry of H, g, A, b, C finite, no
NaN in l, u) and :func:`solution_residuals` the two checks of a solution (:meth:`TorqueQPProblem.dynamics_residual`
and :meth:`TorqueQPProblem.inequality_violation`) in one pass each, without the dozen numpy temporaries per tick
the methods allocate; :func:`expand_checked` is a reduced solution mapped back (``x = x0 + T y``,
:meth:`~wbc_modes.control.qp.reduce.EqualityElimination.expand`) with both checks in the same call.
``tests/unit/test_torque_qp.py`` and ``tests/unit/test_qp_reduce.py`` check them against those methods.

The fills (:func:`fill_dynamics_rows`, :func:`fill_no_slip_rows`, :func:`add_trunk_wrench_gradient`,
:func:`add_diagonal_gradient`) are the per-tick parts of the default stack's constraints and tasks
(:mod:`~wbc_modes.control.qp.constraints`, :mod:`~wbc_modes.control.qp.tasks`), each one call instead of a
handful of numpy slicings and temporaries; ``tests/unit/test_qp_stack.py`` checks the rows against eq. (1)
written out, the gradients by finite differences of the tasks' costs, and whole problems against the stored
builder of the paper's QP (``tests/fixtures/qp_reference``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..._compiled import F1, F2, I1, I, kernel

__all__ = [
    "add_diagonal_gradient",
    "add_trunk_wrench_gradient",
    "expand_checked",
    "fill_dynamics_rows",
    "fill_no_slip_rows",
    "finite_problem",
    "passive_kkt_solve",
    "solution_residuals",
]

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


@_jit
def _dynamics_block(A: Array, b: Array, M: Array, J: Array, f_known: Array, h: Array) -> None:
    """``A[:, :n_v] = M``, ``A[:, n_v:n_v + 2 n_c] = -J_cᵀ``, ``b = f_known - h`` (eq. 1's rows with τ apart)."""
    n_v, m = M.shape[0], J.shape[0]
    for i in range(n_v):
        for j in range(n_v):
            A[i, j] = M[i, j]
        for c in range(m):
            A[i, n_v + c] = -J[c, i]
        b[i] = f_known[i] - h[i]


@_jit
def _no_slip_block(A: Array, b: Array, J: Array, Jdot_v: Array) -> None:
    """``A[:, :n_v] = J_c``, ``b = -J̇_c v`` (the no-slip rows)."""
    for c in range(J.shape[0]):
        for j in range(J.shape[1]):
            A[c, j] = J[c, j]
        b[c] = -Jdot_v[c]


@kernel(F2, F1, F2, F1, F1, F2, F1)
def passive_kkt_solve(M: Array, h: Array, J: Array, Jdot_v: Array, f_known: Array, kkt: Array,
                      rhs: Array) -> Array:
    """:func:`wbc_modes.control.qp.problem.solve_passive`'s system filled and solved in one compiled call
    (LAPACK's LU, as ``np.linalg.solve``); raises ``np.linalg.LinAlgError`` on a singular system."""
    n_v, m = M.shape[0], J.shape[0]
    _dynamics_block(kkt[:n_v], rhs[:n_v], M, J, f_known, h)
    _no_slip_block(kkt[n_v:], rhs[n_v:], J, Jdot_v)
    for c in range(m):
        for d in range(m):
            kkt[n_v + c, n_v + d] = 0.0
    return np.linalg.solve(kkt, rhs)


@kernel(F2, F1, F2, F2, F1, F1)
def fill_dynamics_rows(A: Array, b: Array, M: Array, J: Array, f_known: Array, h: Array) -> None:
    """Eq. (1)'s varying rows: ``A[:, :n_v] = M``, ``A[:, n_v:n_v + 2 n_c] = -J_cᵀ``, ``b = f_known - h`` (the
    torque columns, constant, are the caller's)."""
    _dynamics_block(A, b, M, J, f_known, h)


@kernel(F2, F1, F2, F1)
def fill_no_slip_rows(A: Array, b: Array, J: Array, Jdot_v: Array) -> None:
    """The no-slip rows' varying part: ``A[:, :n_v] = J_c``, ``b = -J̇_c v``."""
    _no_slip_block(A, b, J, Jdot_v)


@_jit
def _weighted_target(M_b: Array, P: Array, qdd_passive: Array, base: Array, W: Array, w: Array, i: int) -> float:
    """Row ``i`` of ``W ∘ (M_b (P ∘ v̇_b,p) + w)``."""
    s = (M_b[i, 0] * (P[0] * qdd_passive[base[0]]) + M_b[i, 1] * (P[1] * qdd_passive[base[1]])
         + M_b[i, 2] * (P[2] * qdd_passive[base[2]]))
    return W[i] * (s + w[i])


@kernel(F1, I1, F1, F2, F1, F1, F1)
def add_trunk_wrench_gradient(g: Array, base: Array, qdd_passive: Array, M_b: Array, P: Array, W: Array,
                              w: Array) -> None:
    """``g[base] += -M_bᵀ (W ∘ (M_b (P ∘ v̇_b,p) + w))``, the trunk-wrench task's gradient (its docstring)."""
    t0 = _weighted_target(M_b, P, qdd_passive, base, W, w, 0)
    t1 = _weighted_target(M_b, P, qdd_passive, base, W, w, 1)
    t2 = _weighted_target(M_b, P, qdd_passive, base, W, w, 2)
    for j in range(3):
        g[base[j]] += -(M_b[0, j] * t0 + M_b[1, j] * t1 + M_b[2, j] * t2)


@kernel(F1, I, F1, F1)
def add_diagonal_gradient(g: Array, offset: int, d: Array, x: Array) -> None:
    """``g[offset:offset + len(d)] += -d ∘ x``, a diagonal task's pull towards ``x``."""
    for k in range(d.shape[0]):
        g[offset + k] += -d[k] * x[k]
