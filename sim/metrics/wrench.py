"""Trunk-wrench metrics of the stance ticks: the wrench the motors delivered against the mode controller's,
and how often the QP's contact-force bounds bind (paper eqs. 1, 16; §VI-A)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wbc_modes.errors import NumericalError, ParameterError

__all__ = ["bound_active", "bound_active_fraction", "delivered_wrench", "delivered_wrenches", "wrench_errors"]

Array = NDArray[np.float64]


def delivered_wrench(M: ArrayLike, J: ArrayLike, tau: ArrayLike, M_b: ArrayLike,
                     base: Sequence[int] = (0, 1, 2)) -> Array:
    """The trunk wrench ``M_b (v̇_b − v̇_b,p)`` that motor torques ``tau`` add to the passive motion (eqs. 1, 16).

    With the stance feet fixed (``J v̇ = −J̇ v`` for both motions) the difference of eq. (1) with and without the
    motor torques solves ``[[M, −Jᵀ], [J, 0]] [Δv̇; Δλ] = [τ; 0]``: everything else (h, springs, friction, the
    swing legs' motors, J̇ v) cancels.  For the torque QP's solution (which satisfies these rows) this is the
    wrench its trunk-wrench task achieved.

    Args:
        M: Joint-space inertia (n_v, n_v).
        J: Contact Jacobian of the stance feet (2 n_c, n_v).
        tau: Generalised motor forces (n_v,) [N, N m] (0 on the trunk rows).
        M_b: Lumped trunk inertia (3, 3) of the wrench task.
        base: Indices in v of the trunk coordinates (x, z, φ).

    Returns:
        (3,) [N, N, N m].

    Raises:
        NumericalError: The contact system is singular or the result is not finite.
    """
    M, J, tau = np.asarray(M, dtype=np.float64), np.asarray(J, dtype=np.float64), np.asarray(tau, dtype=np.float64)
    n_v, n_l = M.shape[0], J.shape[0]
    if M.shape != (n_v, n_v) or J.shape[1:] != (n_v,) or tau.shape != (n_v,):
        raise ParameterError(f"delivered_wrench: M {M.shape}, J {J.shape}, tau {tau.shape} do not fit")
    K = np.zeros((n_v + n_l, n_v + n_l))
    K[:n_v, :n_v] = M
    K[:n_v, n_v:] = -J.T
    K[n_v:, :n_v] = J
    rhs = np.zeros(n_v + n_l)
    rhs[:n_v] = tau
    try:
        dqdd = np.linalg.solve(K, rhs)[:n_v]
    except np.linalg.LinAlgError:
        raise NumericalError("delivered_wrench: singular contact system [[M, -J^T], [J, 0]]") from None
    w = np.asarray(M_b, dtype=np.float64) @ dqdd[list(base)]
    if not np.all(np.isfinite(w)):
        raise NumericalError("delivered_wrench: non-finite result")
    return w


def delivered_wrenches(M: ArrayLike, J: ArrayLike, tau: ArrayLike, M_b: ArrayLike,
                       base: Sequence[int] = (0, 1, 2)) -> Array:
    """:func:`delivered_wrench` of many rows of one contact set at once (one stacked solve).

    Args:
        M: Joint-space inertias (rows, n_v, n_v).
        J: Contact Jacobians of the same stance feet (rows, 2 n_c, n_v).
        tau: Generalised motor forces (rows, n_v) [N, N m].
        M_b: Lumped trunk inertia (3, 3) of the wrench task.
        base: Indices in v of the trunk coordinates (x, z, φ).

    Returns:
        (rows, 3) [N, N, N m]; NaN on a row whose contact system is singular or whose result is not finite.
    """
    M, J, tau = np.asarray(M, dtype=np.float64), np.asarray(J, dtype=np.float64), np.asarray(tau, dtype=np.float64)
    if M.ndim != 3 or J.ndim != 3 or tau.ndim != 2:
        raise ParameterError(f"delivered_wrenches: M {M.shape}, J {J.shape}, tau {tau.shape} are not stacks")
    rows, n_v, n_l = M.shape[0], M.shape[1], J.shape[1]
    if M.shape[1:] != (n_v, n_v) or J.shape != (rows, n_l, n_v) or tau.shape != (rows, n_v):
        raise ParameterError(f"delivered_wrenches: M {M.shape}, J {J.shape}, tau {tau.shape} do not fit")
    K = np.zeros((rows, n_v + n_l, n_v + n_l))
    K[:, :n_v, :n_v] = M
    K[:, :n_v, n_v:] = -J.transpose(0, 2, 1)
    K[:, n_v:, :n_v] = J
    rhs = np.zeros((rows, n_v + n_l, 1))
    rhs[:, :n_v, 0] = tau
    try:
        dqdd = np.linalg.solve(K, rhs)[:, :n_v, 0]
    except np.linalg.LinAlgError:  # some row is singular: row by row, NaN where it is
        out = np.full((rows, 3), np.nan)
        for i in range(rows):
            try:
                out[i] = delivered_wrench(M[i], J[i], tau[i], M_b, base)
            except NumericalError:
                pass
        return out
    w = dqdd[:, list(base)] @ np.asarray(M_b, dtype=np.float64).T
    w[~np.all(np.isfinite(w), axis=1)] = np.nan
    return w


def wrench_errors(delivered: ArrayLike, commanded: ArrayLike) -> dict[str, float]:
    """RMS of delivered − commanded trunk wrench over the rows given (each row one stance tick).

    Args:
        delivered, commanded: (rows, 3) [N, N, N m] on x_b = [x, z, φ] (≥ 1 row).

    Returns:
        ``wrench_error_rms_N``: RMS of the force error's norm √(Δw_x² + Δw_z²) [N];
        ``wrench_error_rms_Nm``: RMS of the pitch moment error [N m].
    """
    d = np.asarray(delivered, dtype=np.float64) - np.asarray(commanded, dtype=np.float64)
    if d.ndim != 2 or d.shape[1] != 3 or d.shape[0] == 0:
        raise ParameterError(f"wrench_errors needs (rows >= 1, 3) arrays, got {d.shape}")
    return {"wrench_error_rms_N": float(np.sqrt(np.mean(np.sum(d[:, :2] ** 2, axis=1)))),
            "wrench_error_rms_Nm": float(np.sqrt(np.mean(d[:, 2] ** 2)))}


def bound_active(grf: ArrayLike, feet: ArrayLike, mu: float, fz_min: float, tol: float = 1e-6) -> NDArray[np.bool_]:
    """Per row: the friction cone or the minimum normal force binds on some stance foot.

    A foot binds if ``|λ_x| ≥ μ λ_z − tol`` or ``λ_z ≤ f_z,min + tol``.

    Args:
        grf: Contact forces [λ_x, λ_z] per row and foot (rows, n_feet, 2) [N].
        feet: True on the stance feet (rows, n_feet); the others are not checked.
        mu: Friction coefficient of the cone.
        fz_min: Minimum normal force [N].
        tol: Tolerance [N].
    """
    f = np.asarray(grf, dtype=np.float64)
    lx, lz = f[..., 0], f[..., 1]
    binds = (np.abs(lx) >= mu * lz - tol) | (lz <= fz_min + tol)
    return np.any(binds & np.asarray(feet, dtype=bool), axis=-1)


def bound_active_fraction(grf: ArrayLike, feet: ArrayLike, mu: float, fz_min: float,
                          tol: float = 1e-6) -> dict[str, float]:
    """``wrench_bound_active_fraction``: fraction of the rows (stance ticks) where :func:`bound_active`.

    Empty if there is no row.
    """
    act = bound_active(grf, feet, mu, fz_min, tol)
    return {"wrench_bound_active_fraction": float(np.mean(act))} if act.size else {}
