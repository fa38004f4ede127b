"""Polynomial approximation of a diagonal pair's spring potential (paper §VI-A).

"In general, the spring force at one joint depends nonlinearly on other joint angles - these relationships
can be well approximated with 5th to 7th degree polynomials."  (§VI-A)

The exact pair potential ``U_pair(q) = U_k(p(q))`` (eqs. (5), (10); :class:`~wbc_modes.robot.springs.PairSpring`)
is replaced by a multivariate polynomial ``P(x) = Σ_e c_e x^e`` of degree 7 in the pair's four joints,
``x = (q - center) / scale``, fitted by least squares so that ``-∇_q P`` matches the exact torques over the
pair's workspace: both legs' α in [-0.55, 0.55] rad relative to the feet line and r in [0.58, 0.94]
(l_thigh + l_shank), which holds the stance, attack and q_fix configurations.  Its torques, the analytic
gradient, are 6th-degree polynomials and stay conservative.  For the elastic quadruped the max torque
error on fresh workspace samples is about 0.27 N m (rms 0.012 N m, max torque 9.1 N m); degree 6 / 8
potentials give about 0.49 / 0.18 N m.
"""

from __future__ import annotations

from itertools import product
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ParameterError


class FittablePair(Protocol):
    """What :func:`fit_pair_polynomial` needs of a pair (:class:`~wbc_modes.robot.springs.PairSpring` has it)."""

    hind: Any

    def configuration(self, p: ArrayLike) -> Array: ...

    def geometry(self, q_pair: ArrayLike) -> Any: ...

    def torques_exact(self, q_pair: ArrayLike) -> Array: ...

    def sample_workspace(self, n: int, rng: np.random.Generator, alpha: tuple[float, float],
                         reach: tuple[float, float]) -> Array: ...

__all__ = [
    "FittablePair",
    "PolynomialCoefficients",
    "PolynomialFit",
    "exponents",
    "fit_pair_polynomial",
    "in_workspace",
    "monomials",
    "polynomial_potential",
    "polynomial_torques",
]

Array = NDArray[np.float64]


class PolynomialFit(NamedTuple):
    """Quality of the polynomial spring approximation, measured on fresh samples of the workspace.

    Attributes:
        degree: Degree of the potential polynomial (its torques have degree - 1).
        n_terms: Number of monomials.
        max_torque_error: Max |τ_poly - τ_exact| over the validation samples [N m].
        rms_torque_error: RMS of the same [N m].
        max_torque: Max |τ_exact| over the validation samples [N m] (for scale).
        n_fit: Number of fitting samples; n_check: number of validation samples.
        workspace: Ranges sampled for both legs: α relative to the feet line [rad] and r [m].
    """

    degree: int
    n_terms: int
    max_torque_error: float
    rms_torque_error: float
    max_torque: float
    n_fit: int
    n_check: int
    workspace: tuple[tuple[float, float], tuple[float, float]]


class PolynomialCoefficients(NamedTuple):
    """A fitted polynomial potential and its gradient in one monomial basis (including the constant).

    Attributes:
        center: Centre of the normalisation ``x = (q - center) / scale`` (4,) [rad].
        scale: Half-range of the normalisation (4,) [rad].
        exponents: Monomial exponents (n_terms + 1, 4), the first row the constant.
        gradient: ∂P/∂q_j coefficients (4, n_terms + 1) [N m] in the same basis.
        potential: Potential coefficients (n_terms + 1,) [J] (constant term 0).
    """

    center: Array
    scale: Array
    exponents: NDArray[np.int64]
    gradient: Array
    potential: Array


def exponents(n_vars: int, degree: int) -> NDArray[np.int64]:
    """Exponents of all non-constant monomials in ``n_vars`` variables up to ``degree``, by degree then lexically."""
    exps = [e for e in product(range(degree + 1), repeat=n_vars) if 0 < sum(e) <= degree]
    exps.sort(key=lambda e: (sum(e), e))
    return np.array(exps, dtype=np.int64)


def monomials(poly: PolynomialCoefficients, q: ArrayLike) -> Array:
    """All monomials of the basis at ``q`` (..., 4): (..., n_terms + 1)."""
    x = (np.asarray(q, dtype=float) - poly.center) / poly.scale
    full = poly.exponents
    deg = int(full.max())
    pw = np.stack([x**k for k in range(deg + 1)], axis=-1)  # (..., 4, deg+1)
    m = pw[..., 0, full[:, 0]]
    for v in range(1, 4):
        m = m * pw[..., v, full[:, v]]
    return m


def polynomial_torques(poly: PolynomialCoefficients, q: ArrayLike) -> Array:
    """τ = -∇_q P(q) [N m] (..., 4), without any workspace guard."""
    return -monomials(poly, q) @ poly.gradient.T


def polynomial_potential(poly: PolynomialCoefficients, q: ArrayLike) -> Array:
    """P(q) [J] (...), equal to U_k(p(q)) up to an additive constant inside the fitted workspace."""
    return monomials(poly, q) @ poly.potential


def fit_pair_polynomial(pair: FittablePair, degree: int = 7, n_fit: int = 4000, n_check: int = 4000,
                        alpha: tuple[float, float] = (-0.55, 0.55), reach: tuple[float, float] | None = None,
                        seed: int = 0) -> tuple[PolynomialCoefficients, PolynomialFit]:
    """Fit a degree-``degree`` polynomial potential to a pair's exact torques (least squares on ∇U).

    The potential (without constant) ``P(x) = Σ c_e x^e``, ``x = (q - center)/scale`` is fitted so that
    ``-∇_q P`` matches ``pair.torques_exact`` on ``n_fit`` random workspace samples; the error is then
    measured on ``n_check`` fresh samples.  Torques are polynomials of degree ``degree - 1``.

    Args:
        pair: The diagonal pair (its ``sample_workspace``, ``torques_exact`` and leg lengths are used).
        degree: Degree of the potential, in [2, 9] (paper: 5th-7th degree).
        n_fit: Fitting sample count.
        n_check: Validation sample count.
        alpha: Range of both legs' α relative to the feet line [rad].
        reach: Range of both legs' r [m] (default: [0.58, 0.94] (l_thigh + l_shank)).
        seed: Seed of the fitting samples (validation: ``seed + 1``).

    Returns:
        The coefficients and the fit report.
    """
    if not 2 <= degree <= 9:
        raise ParameterError(f"polynomial degree must be in [2, 9] (paper: 5th-7th degree), got {degree}")
    if reach is None:
        L = sum(pair.hind.lengths)
        reach = (0.58 * L, 0.94 * L)
    rng = np.random.default_rng(seed)
    qs = pair.sample_workspace(n_fit, rng, alpha, reach)
    center = 0.5 * (qs.max(0) + qs.min(0))
    scale = 0.5 * (qs.max(0) - qs.min(0))
    E = exponents(4, degree)
    x = (qs - center) / scale
    tau = pair.torques_exact(qs)
    # design matrix of ∂m_e/∂q_j for every sample and j
    pw = np.stack([x**k for k in range(degree + 1)], axis=-1)  # (n, 4, degree+1)
    rows = []
    for j in range(4):
        Ej = E.copy()
        coef = Ej[:, j].astype(float)
        Ej[:, j] = np.maximum(Ej[:, j] - 1, 0)
        m = np.ones((x.shape[0], E.shape[0]))
        for v in range(4):
            m *= pw[:, v, Ej[:, v]]
        rows.append(m * coef / scale[j])
    A = np.concatenate(rows, axis=0)
    import scipy.linalg  # slow to import: only when a polynomial is fitted

    c = scipy.linalg.lstsq(A, -tau.T.reshape(-1), lapack_driver="gelsy")[0]  # QR: faster than SVD
    # gradient coefficients in the same basis (plus constant) for fast evaluation
    full = np.vstack([np.zeros((1, 4), dtype=np.int64), E])
    index = {tuple(e): i for i, e in enumerate(full)}
    G = np.zeros((4, full.shape[0]))
    for ce, e in zip(c, E):
        for j in range(4):
            if e[j] > 0:
                e2 = e.copy()
                e2[j] -= 1
                G[j, index[tuple(e2)]] += ce * e[j]
    G /= scale[:, None]
    poly = PolynomialCoefficients(center, scale, full, G, np.concatenate([[0.0], c]))
    qc = pair.sample_workspace(n_check, np.random.default_rng(seed + 1), alpha, reach)
    exact = pair.torques_exact(qc)
    err = polynomial_torques(poly, qc) - exact
    fit = PolynomialFit(
        degree=degree, n_terms=int(E.shape[0]), max_torque_error=float(np.abs(err).max()),
        rms_torque_error=float(np.sqrt(np.mean(err**2))),
        max_torque=float(np.abs(exact).max()), n_fit=n_fit, n_check=n_check,
        workspace=(tuple(alpha), tuple(reach)),  # type: ignore[arg-type]
    )
    return poly, fit


def in_workspace(fit: PolynomialFit, p: ArrayLike) -> NDArray[np.bool_]:
    """True where the polar coordinates p (..., 4) lie inside the fitted box (α and r ranges of both legs)."""
    pp = np.asarray(p, dtype=float)
    (a_lo, a_hi), (r_lo, r_hi) = fit.workspace
    al, r = pp[..., 0::2], pp[..., 1::2]
    return np.all((al >= a_lo) & (al <= a_hi) & (r >= r_lo) & (r <= r_hi), axis=-1)
