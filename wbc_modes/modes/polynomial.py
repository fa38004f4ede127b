"""The eigenmanifold's polynomial X(ξ, ξ̇), Ẋ(ξ, ξ̇) (eq. 13): design matrix of the fit and a one-point evaluator.

The fit (:mod:`wbc_modes.modes.manifold`) is a least-squares polynomial of total degree ``n`` in the normalised
master plane ``(u, w) = (ξ / ξ_max, ξ̇ / ξ̇_max)``, clamped onto the highest-energy orbit outside the computed
domain.  :func:`design` builds its design matrix for batches; :class:`PointEvaluator` evaluates it at one point
in plain floats for the 1 kHz controller: the clamp in ``math`` (``np.interp``'s formula on a bisected knot),
the powers by products and the sum as two small contractions
``Σ_j w^j (Σ_i u^i C_ij)`` over the coefficients rearranged into a (n+1, n+1, 6) table (zero where i + j > n).
It agrees with :meth:`~wbc_modes.modes.manifold.Eigenmanifold.state` up to rounding (a test checks 1e-12); the
sum is compiled (numba), its numpy form kept as :meth:`PointEvaluator.reference`.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._compiled import kernel

__all__ = ["PointEvaluator", "design", "monomials"]

Array = NDArray[np.float64]


def monomials(degree: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Exponents (i, j) of the monomials u^i w^j with i + j <= degree, as two index arrays."""
    pairs = [(i, d - i) for d in range(degree + 1) for i in range(d + 1)]
    return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


def design(u: ArrayLike, w: ArrayLike, powers: tuple[NDArray[np.intp], NDArray[np.intp]]) -> Array:
    """Design matrix (..., n_monomials): every power of u and w once, then one gather."""
    i, j = powers
    k = np.arange(int(max(i.max(), j.max())) + 1)
    return (np.asarray(u)[..., None] ** k)[..., i] * (np.asarray(w)[..., None] ** k)[..., j]


class PointEvaluator:
    """(X, Ẋ)(ξ, ξ̇) at one point as six floats, clamped outside the domain (eq. 13; see the module docstring).

    Args:
        coef: Fit coefficients (n_monomials, 6) in the order of ``powers``.
        powers: Exponents ``(i, j)`` of :func:`monomials`.
        xi_scale: ξ_max [m or rad] of the normalisation.
        rate_scale: ξ̇_max [m/s or rad/s].
        bound_th: Polar angles of the domain boundary in the normalised plane, increasing, covering (-π, π] [rad].
        bound_rho: Boundary radius at those angles (normalised).
        master: Index of ξ in x_b (its entries of the output are ξ and ξ̇ themselves).
    """

    def __init__(self, coef: Array, powers: tuple[NDArray[np.intp], NDArray[np.intp]], xi_scale: float,
                 rate_scale: float, bound_th: Array, bound_rho: Array, master: int) -> None:
        i, j = powers
        n = int(max(i.max(), j.max())) + 1
        table = np.zeros((n, n, coef.shape[1]))
        table[i, j] = coef
        self._table = np.ascontiguousarray(table.reshape(n, n * coef.shape[1]))  # row i: Σ over j later
        self._k = np.arange(n)
        self._n, self._m = n, int(coef.shape[1])
        self._xs, self._rs = float(xi_scale), float(rate_scale)
        self._th = [float(v) for v in bound_th]
        self._rho = [float(v) for v in bound_rho]
        self._master = int(master)
        self._inner = np.empty(n * self._m)  # the kernel's Σ_i u^i C_ij (preallocated)
        self._out = np.empty(self._m)

    def clamp(self, xi: float, xi_dot: float) -> tuple[float, float]:
        """Normalised ``(u, w)`` moved onto the boundary orbit when outside the domain (finite inputs)."""
        u, w = xi / self._xs, xi_dot / self._rs
        rho = math.hypot(u, w)
        th, xp, fp = math.atan2(w, u), self._th, self._rho
        j = bisect_right(xp, th) - 1  # np.interp: xp[j] <= th < xp[j + 1], end values outside
        if j < 0:
            rho_max = fp[0]
        elif j >= len(xp) - 1:
            rho_max = fp[-1]
        else:
            rho_max = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]) * (th - xp[j]) + fp[j]
        c = min(rho_max / max(rho, 1e-300), 1.0)
        return u * c, w * c

    def __call__(self, xi: float, xi_dot: float) -> list[float]:
        """``[X (3), Ẋ (3)]`` at (ξ, ξ̇) [m, m, rad, m/s, m/s, rad/s]; the master entries are ξ and ξ̇."""
        u, w = self.clamp(xi, xi_dot)
        out = self._out
        _evaluate(float(u), float(w), self._table, self._n, self._m, self._inner, out)
        res = out.tolist()
        res[self._master] = xi
        res[3 + self._master] = xi_dot
        return res

    def reference(self, xi: float, xi_dot: float) -> list[float]:
        """:meth:`__call__` in numpy (the evaluation before it was compiled; a test compares the two)."""
        u, w = self.clamp(xi, xi_dot)
        k = self._k
        inner = np.power(u, k) @ self._table  # (n * 6,): Σ_i u^i C_ij
        out = (np.power(w, k) @ inner.reshape(self._n, self._m)).tolist()
        out[self._master] = xi
        out[3 + self._master] = xi_dot
        return out


@kernel()
def _evaluate(u: float, w: float, table: Array, n: int, m: int, inner: Array, out: Array) -> None:
    """``out[o] = Σ_j w^j Σ_i u^i C[i, j, o]`` over the (n, n m) table of :class:`PointEvaluator` (compiled)."""
    nm = table.shape[1]
    for c in range(nm):
        inner[c] = 0.0
    ui = 1.0
    for i in range(n):
        for c in range(nm):
            inner[c] += ui * table[i, c]
        ui *= u
    for o in range(m):
        out[o] = 0.0
    wj = 1.0
    for j in range(n):
        for o in range(m):
            out[o] += wj * inner[j * m + o]
        wj *= w
