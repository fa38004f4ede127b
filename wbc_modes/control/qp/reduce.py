"""Exact elimination of the torque QP's equalities: ``x = x0 + T y`` spans ``{x : A x = b}`` (paper eq. 1, §VI-A).

The full problem (:class:`~wbc_modes.control.qp.TorqueQPProblem`) is ``min ½xᵀHx + gᵀx`` s.t. ``A x = b``,
``l <= C x <= u`` over ``x = [v̇ (n_v), λ (2 n_c), τ (n_a)]``.  With every feasible ``x = x0 + T y`` it becomes
the small inequality-only QP::

    min ½ yᵀ (TᵀHT) y + (Tᵀ(H x0 + g))ᵀ y   s.t.   l - C x0 <= (C T) y <= u - C x0

whose solution maps back exactly (``A (x0 + T y) = b`` up to rounding, whatever ``y`` is).  Two ways to get
``(x0, T)``, chosen per contact key from the problem's shape (:func:`elimination_kind`):

* ``"torques"`` (structured fast path): when there are as many equality rows as non-torque variables
  (``n_eq = n_v + 2 n_c``: the default stack's dynamics + no-slip rows), the equalities determine ``w = (v̇, λ)``
  from ``τ``.  With ``A = [A_w, A_τ]`` — for the default stack ``A_w`` is the KKT matrix
  ``[[M, -J_cᵀ], [J_c, 0]]`` of the passive solution (eq. 1 with τ = 0) and ``A_τ = [-S_aᵀ; 0]``::

      A_w [W | w0] = [A_τ | b]   (Gaussian elimination with partial pivoting, n_a + 1 right-hand sides; with the
                                 products below one compiled call, skipping the zero entries,
                                 :func:`~wbc_modes.control.qp._reduce_kernel.eliminate_torques`)
      x0 = [w0; 0] (the passive motion),   T = [W; -I],   y = -τ

  (the sign of ``y`` saves negating ``A_τ`` every tick).  The stack that builds the default QP makes this
  elimination already, as its passive solve (:attr:`~wbc_modes.control.qp.TorqueQPProblem.kkt_basis`): then only
  the products are left (:func:`~wbc_modes.control.qp._reduce_kernel.reduce_from_basis`), the KKT matrix is
  factorised once per tick.
* ``"nullspace"`` (generic: any other equality block, e.g. a user's extra equality constraint): the SVD of
  ``A``; ``T`` an orthonormal basis of its null space, ``x0`` the minimum-norm solution.

A reduction that cannot be made this tick (singular ``A_w``, rank-deficient ``A``) says so
(:meth:`EqualityElimination.reduce` returns ``False``) and the solver solves the full problem instead.

The workspace keeps ``E = [T | x0]`` (n, n_y + 1) in one buffer, so that the reduced cost and rows are three
products: ``G = Eᵀ(H E + g eᵀ)`` (e the last unit vector) holds ``TᵀHT`` and ``Tᵀ(H x0 + g)``, ``C E`` holds
``C T`` and ``C x0``.  Every buffer (and view of one) is allocated once per contact key.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...errors import ParameterError
from .problem import TorqueQPProblem

__all__ = ["EqualityElimination", "elimination_kind"]

Array = NDArray[np.float64]


def elimination_kind(problem: TorqueQPProblem) -> str:
    """How :class:`EqualityElimination` reduces problems shaped like ``problem``.

    Returns:
        ``"torques"`` (the equalities determine everything but τ), ``"nullspace"`` (generic) or ``""`` (no
        reduction: no equality row, or no freedom left).
    """
    n, n_eq, n_a = problem.n, problem.n_eq, problem.n_a
    if n_eq == 0 or n_eq >= n:
        return ""
    if n_a > 0 and n_eq == n - n_a:
        return "torques"
    return "nullspace"


class EqualityElimination:
    """Workspace of one contact key: reduces its problems to ``y`` and maps reduced solutions back.

    Args:
        problem: A problem of the key (its shape fixes the buffers).

    Attributes:
        kind: ``"torques"`` or ``"nullspace"`` (module docstring).
        dims: ``(n, n_eq, n_in)`` of the full problems this workspace reduces.
        n_y: Number of reduced variables: ``n_a`` (``"torques"``) or ``n - n_eq`` (``"nullspace"``).
        E: ``[T | x0]`` of the last :meth:`reduce` (n, n_y + 1).
        H, g, C, l, u: Views of the last reduced QP (n_y, n_y), (n_y,), (n_in, n_y), (n_in,), (n_in,).

    Raises:
        ParameterError: ``problem`` admits no reduction (:func:`elimination_kind` is ``""``).
    """

    def __init__(self, problem: TorqueQPProblem) -> None:
        kind = elimination_kind(problem)
        if not kind:
            raise ParameterError(f"a torque QP with n = {problem.n}, n_eq = {problem.n_eq} has no equality "
                                 "to eliminate (or no freedom left)")
        n, n_eq, n_in = problem.n, problem.n_eq, problem.n_in
        self.kind = kind
        self.dims = (n, n_eq, n_in)
        self.n_y = problem.n_a if kind == "torques" else n - n_eq
        n_y = self.n_y
        k = n_y + 1
        self.E = np.zeros((n, k))
        self._Et = self.E.T
        self._HE = np.zeros((n, k))
        self._HE_x0 = self._HE[:, n_y]
        self._G = np.zeros((k, k))
        self._CE = np.zeros((n_in, k))
        self._Cx0 = self._CE[:, n_y]
        self._ye = np.ones(k)  # [y; 1]
        self._ye_y = self._ye[:n_y]
        self.x = np.zeros(n)
        self.H, self.g = self._G[:n_y, :n_y], self._G[:n_y, n_y]
        self.C = self._CE[:, :n_y]
        self.l, self.u = np.zeros(n_in), np.zeros(n_in)
        if kind == "torques":
            # loaded once per process (a TorqueQP(reduce=True) does it at its construction)
            from ._reduce_kernel import eliminate_torques, reduce_from_basis

            self._eliminate = eliminate_torques
            self._from_basis = reduce_from_basis
            self.E[n_eq:, :n_y] = -np.eye(n_y)  # T = [W; -I], x0 = [w0; 0]: the bottom rows never change
            self._LU = np.zeros((n_eq, n_eq + k))  # the elimination's workspace [A_w | A_τ b]

    def reduce(self, problem: TorqueQPProblem) -> bool:
        """Compute ``[x0 | T]`` and the reduced QP of ``problem`` (same shape as the constructor's).

        Returns:
            ``False`` if the equalities cannot be eliminated this tick (singular ``A_w``, rank-deficient ``A``,
            non-finite data): solve the full problem instead.
        """
        if self.kind == "torques":  # one compiled call (the products below included)
            basis = problem.kkt_basis
            if basis is not None and basis.shape == (problem.n_eq, self.n_y + 1):  # eliminated by the stack
                self._from_basis(basis, problem.H, problem.g, problem.C, problem.l, problem.u, self.E, self._HE,
                                 self._G, self._CE, self.l, self.u)
                return True
            return bool(self._eliminate(problem.A, problem.b, problem.H, problem.g, problem.C, problem.l, problem.u,
                                        self.E, self._HE, self._G, self._CE, self.l, self.u, self._LU))
        if not self._nullspace(problem):
            return False
        E, HE = self.E, self._HE
        np.dot(problem.H, E, out=HE)
        self._HE_x0 += problem.g
        np.dot(self._Et, HE, out=self._G)  # [[TᵀHT, Tᵀ(Hx0 + g)], [·, x0ᵀ(Hx0 + g)]]
        np.dot(problem.C, E, out=self._CE)  # [C T | C x0]
        np.subtract(problem.l, self._Cx0, out=self.l)
        np.subtract(problem.u, self._Cx0, out=self.u)
        return True

    def _nullspace(self, problem: TorqueQPProblem) -> bool:
        """SVD of ``A``: ``T`` an orthonormal null-space basis, ``x0`` the minimum-norm solution."""
        A, n_eq = problem.A, problem.n_eq
        try:
            U, s, Vt = np.linalg.svd(A, full_matrices=True)
        except np.linalg.LinAlgError:  # non-finite entries
            return False
        if not s[-1] > s[0] * max(A.shape) * np.finfo(np.float64).eps:
            return False  # rank-deficient equalities: left to the full solver
        self.E[:, :-1] = Vt[n_eq:].T
        self.E[:, -1] = Vt[:n_eq].T @ ((U.T @ problem.b) / s)
        return True

    def expand(self, y: Array) -> Array:
        """``x = x0 + T y`` (a buffer of this workspace: copy it to keep it)."""
        self._ye_y[...] = y
        np.dot(self.E, self._ye, out=self.x)
        return self.x
