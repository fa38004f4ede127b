"""Compiled per-tick maths of the spring and delay estimators (numba, cached on disk).

:func:`spring_residual` is eq. (2) of :mod:`wbc_modes.control.estimation.spring_adapt` plus its regression offset
(``y = e + Φ̃ x̂``), :func:`spring_fit` its eq. (3) (the weighted, forgetting least-squares update, the solve of
``(R + ρ I) x = z`` and the clip), :func:`delay_sums` eq. (2) of :mod:`wbc_modes.control.estimation.delay`.  They
replace a dozen numpy calls on 8-vectors each, whose cost was Python overhead, not arithmetic; the Python maths they
replaced stay beside them (``*_reference``) and ``tests/unit/test_estimation_kernels.py`` checks the two equal
within 1e-12 at random inputs.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..._compiled import F1, F2, I1, B, F, I, kernel

__all__ = ["delay_decision", "delay_decision_reference", "delay_sums", "delay_sums_reference", "ground_fit",
           "shift_in",
           "spring_fit", "spring_fit_reference", "spring_record", "spring_record_reference", "spring_residual",
           "spring_residual_reference", "spring_update"]

Array = NDArray[np.float64]

_jit = kernel()  # helpers and kernels outside the tick: compiled at their first call


@_jit
def spring_residual(m_rows: Array, v: Array, v0: Array, dt: float, rest: Array, jt: Array, has_jt: bool,
                    forces: Array, p: Array, x_sel: Array, y: Array) -> None:
    """``y = M_rows (v − v0) / Δt + rest − J_cᵀ f + Φ̃ x̂`` (eq. 2 and the fit's offset), into ``y`` (n,).

    ``forces`` is the (n_legs, 2) force array raveled; ``jt`` is read only when ``has_jt``.
    """
    n, nv = m_rows.shape
    k = p.shape[1]
    for i in range(n):
        s = 0.0
        for j in range(nv):
            s += m_rows[i, j] * ((v[j] - v0[j]) / dt)
        e = s + rest[i]
        if has_jt:
            sj = 0.0
            for j in range(jt.shape[1]):
                sj += jt[i, j] * forces[j]
            e -= sj
        sp = 0.0
        for c in range(k):
            sp += p[i, c] * x_sel[c]
        y[i] = e + sp


@_jit
def spring_fit(y: Array, p: Array, w: Array, every: bool, lam: float, R: Array, z: Array, rho: float,
               lo: float, hi: float, x_out: Array) -> bool:
    """Eq. (3): ``R ← λ R + Φ̃ᵀ W Φ̃``, ``z ← λ z + Φ̃ᵀ W y``, ``x = clip((R + ρ I)⁻¹ z, lo, hi)`` into ``x_out``.

    ``W`` = diag(w) (0 / 1 row weights), the identity when ``every``.  Returns False, and changes nothing, when
    the weighted residual is not finite.  The solve is a Cholesky factorisation (R + ρ I is symmetric positive
    definite: a sum of outer products plus ρ > 0).
    """
    n, k = p.shape
    tot = 0.0
    for i in range(n):
        tot += y[i] if every else y[i] * w[i]
    if not math.isfinite(tot):
        return False
    for a in range(k):
        for b in range(k):
            s = 0.0
            for i in range(n):
                s += p[i, a] * p[i, b] if every else (p[i, a] * w[i]) * (p[i, b] * w[i])
            R[a, b] = R[a, b] * lam + s
        s = 0.0
        for i in range(n):
            s += p[i, a] * y[i] if every else (p[i, a] * w[i]) * (y[i] * w[i])
        z[a] = z[a] * lam + s
    L = np.zeros((k, k))
    for a in range(k):
        for b in range(a + 1):
            s = R[a, b] + (rho if a == b else 0.0)
            for c in range(b):
                s -= L[a, c] * L[b, c]
            L[a, b] = math.sqrt(s) if a == b else s / L[b, b]
    t = np.zeros(k)
    for a in range(k):
        s = z[a]
        for c in range(a):
            s -= L[a, c] * t[c]
        t[a] = s / L[a, a]
    for a in range(k - 1, -1, -1):
        s = t[a]
        for c in range(a + 1, k):
            s -= L[c, a] * x_out[c]
        x_out[a] = s / L[a, a]
    for a in range(k):
        x_out[a] = min(max(x_out[a], lo), hi)
    return True


@kernel(F2, F1, F1, F, F1)
def delay_sums(cmd: Array, residual: Array, weights: Array, lam: float, S: Array) -> bool:
    """Eq. (2) of :mod:`wbc_modes.control.estimation.delay`: ``S_d ← λ S_d + Σ_rows w (e + τ_0 − τ_d)²`` for every d.

    Returns False, and changes nothing, when a sum is not finite.
    """
    nd, n = cmd.shape
    s = np.zeros(nd)
    tot = 0.0
    for d in range(nd):
        acc = 0.0
        for j in range(n):
            r = (cmd[0, j] - cmd[d, j]) + residual[j]
            acc += (r * r) * weights[j]
        s[d] = acc
        tot += acc
    if not math.isfinite(tot):
        return False
    for d in range(nd):
        S[d] = S[d] * lam + s[d]
    return True


@kernel(F2, F2, F, F, F, F, F1, I, I, F, F1, F2)
def ground_fit(prev: Array, feet: Array, rho: float, px: float, pz: float, ps: float, old_e2: Array, old_n: int,
               plane: int, min_base: float, out: Array, cur: Array) -> bool:
    """One stance tick of :class:`~wbc_modes.control.estimation.ground.GroundEstimate` (its ``update`` after the
    stance bookkeeping), in the order of the Python sums it replaced (so bit for bit the same floats).

    Args:
        prev: The earlier stances' ground points (m, 2) [m], oldest first (their feet's centres less ρ).
        feet: This tick's stance feet's centres (n, 2) [m].
        rho: The foot radius ρ [m].
        px, pz, ps: The estimate before this stance (x0, z0, slope): the footholds' prediction.
        old_e2: The earlier stances' sums of squared prediction errors [m²], oldest first; ``old_n``: their count.
        plane: 1: the least-squares line through ``prev`` and this stance's points (if they spread
            ``min_base`` along x), 0: this stance's mean height.
        out: ``[x0, z0, slope, this stance's squared-error sum, roughness]`` (5,).
        cur: This stance's ground points, written into its first n rows (at least (n, 2)).

    Returns:
        ``False`` (and ``out``, ``cur`` unchanged) if a foot is not finite.
    """
    n = feet.shape[0]
    for i in range(n):
        if not (math.isfinite(feet[i, 0]) and math.isfinite(feet[i, 1])):
            return False
    for i in range(n):
        cur[i, 0], cur[i, 1] = feet[i, 0], feet[i, 1] - rho
    e2 = 0.0
    for i in range(n):
        d = (feet[i, 1] - rho) - pz - ps * (feet[i, 0] - px)
        e2 += d * d
    tot = e2
    for j in range(old_e2.shape[0]):
        tot += old_e2[j]
    out[3] = e2
    out[4] = math.sqrt(tot / (n + old_n))
    if plane:
        m = prev.shape[0]
        sx = sz = 0.0
        lo = hi = prev[0, 0] if m > 0 else feet[0, 0]
        for i in range(m + n):
            x, z = (prev[i, 0], prev[i, 1]) if i < m else (feet[i - m, 0], feet[i - m, 1] - rho)
            sx += x
            sz += z
            lo = min(lo, x)
            hi = max(hi, x)
        xm, zm = sx / (m + n), sz / (m + n)
        sxx = sxz = 0.0
        for i in range(m + n):
            x, z = (prev[i, 0], prev[i, 1]) if i < m else (feet[i - m, 0], feet[i - m, 1] - rho)
            dx = x - xm
            sxx += dx * dx
            sxz += dx * (z - zm)
        if hi - lo >= min_base and sxx > 0.0:
            out[0], out[1], out[2] = xm, zm, sxz / sxx
            return True
    sx = sz = 0.0
    for i in range(n):
        sx += feet[i, 0]
        sz += feet[i, 1] - rho
    out[0], out[1], out[2] = sx / n, sz / n, 0.0
    return True


@kernel(F1, F)
def delay_decision(S: Array, contrast: float) -> int:
    """The delay estimate's decision (:mod:`wbc_modes.control.estimation.delay`): ``d`` = the first index of the
    least S_d, returned if the runner-up (the least of the others) is positive and at least ``contrast`` × S_d,
    else −1 (not confident).  The comparisons of Python's ``min`` (strict ``<``, first wins), so the same
    answer for every input, ties and NaN included (:func:`delay_decision_reference`)."""
    n = S.shape[0]
    d = 0
    for i in range(1, n):
        if S[i] < S[d]:
            d = i
    first = True
    runner = 0.0
    for i in range(n):
        if i == d:
            continue
        if first:
            runner, first = S[i], False
        elif S[i] < runner:
            runner = S[i]
    if first:  # a single d: no runner-up (Python's min of an empty list raises)
        return -1
    return d if (runner > 0.0 and runner >= contrast * S[d]) else -1


def delay_decision_reference(S: list[float], contrast: float) -> int:
    """:func:`delay_decision` in Python (the test's oracle)."""
    d = min(range(len(S)), key=S.__getitem__)
    runner_up = min(S[:d] + S[d + 1:])
    return d if runner_up > 0.0 and runner_up >= contrast * S[d] else -1


@kernel(F2, F1)
def shift_in(history: Array, row: Array) -> None:
    """``history`` (newest first) one row older: rows move down by one, ``row`` becomes row 0."""
    for i in range(history.shape[0] - 1, 0, -1):
        for j in range(history.shape[1]):
            history[i, j] = history[i - 1, j]
    for j in range(history.shape[1]):
        history[0, j] = row[j]


@kernel(F2, F1, F1, F, F1, F2, B, F1, I1, F, F2, I1, F1, F, F2, F1, F, F, F, F1, F1, F1, F1, F1, F1, F1)
def spring_update(m_rows: Array, v: Array, v0: Array, dt: float, rest: Array, jt: Array, has_jt: bool,
                  forces: Array, feet: NDArray[np.int64], loaded: float, p: Array, cols: NDArray[np.int64],
                  theta: Array, lam: float, R: Array, z: Array, rho: float, lo: float, hi: float, x: Array,
                  offset: Array, theta_est: Array, x_sel: Array, y: Array, w: Array, x_fit: Array) -> bool:
    """One tick of the spring estimator in one call: the rows' weights, eq. (2)'s residual (:func:`spring_residual`),
    eq. (3) (:func:`spring_fit`) and the estimate it gives.

    ``w[2 i] = w[2 i + 1]`` = 1 for a leg whose foot is in the air and unloaded (``f_z <= loaded``) or in stance
    (in ``feet``) and loaded, else 0; ``forces`` is the (n_legs, 2) force array raveled.  On a finite fit:
    ``x[cols] = x_fit``, ``x_sel = x[cols]``, ``offset = θ x``, ``theta_est = θ + offset``; returns whether it
    was.  ``y`` and ``w`` are left for the delay estimate (eq. 2 of :mod:`wbc_modes.control.estimation.delay`).
    """
    every = True
    for leg in range(w.shape[0] // 2):
        use = forces[2 * leg + 1] <= loaded  # in the air, unloaded
        for a in range(feet.shape[0]):
            if feet[a] == leg:  # in stance, loaded
                use = not use
        w[2 * leg] = 1.0 if use else 0.0
        w[2 * leg + 1] = w[2 * leg]
        every = every and use
    spring_residual(m_rows, v, v0, dt, rest, jt, has_jt, forces, p, x_sel, y)
    if not spring_fit(y, p, w, every, lam, R, z, rho, lo, hi, x_fit):
        return False
    for k in range(cols.shape[0]):
        x[cols[k]] = x_fit[k]
    for k in range(cols.shape[0]):
        x_sel[k] = x[cols[k]]
    for i in range(theta.shape[0]):
        offset[i] = theta[i] * x[i]
        theta_est[i] = theta[i] + offset[i]
    return True


# ---------------------------------------------------------------------- the numpy maths the kernels replaced
def spring_residual_reference(m_rows: Array, v: Array, v0: Array, dt: float, rest: Array, jt: Array | None,
                              forces: Array, p: Array, x_sel: Array) -> Array:
    """:func:`spring_residual` in numpy (the estimator's code before it was compiled)."""
    e = m_rows @ ((v - v0) / dt) + rest
    if jt is not None:
        e = e - jt @ forces.ravel()
    return e + p @ x_sel


def spring_fit_reference(y: Array, p: Array, w: Array, lam: float, R: Array, z: Array, rho: float, lo: float,
                         hi: float) -> tuple[Array, Array, Array]:
    """:func:`spring_fit` in numpy: ``(R, z, x)`` after the update (new arrays)."""
    y, p = y * w, p * w[:, None]
    R = lam * R + p.T @ p
    z = lam * z + p.T @ y
    x = np.linalg.solve(R + rho * np.eye(len(z)), z)
    return R, z, np.clip(x, lo, hi)


def delay_sums_reference(cmd: Array, residual: Array, weights: Array, lam: float, S: Array) -> Array:
    """:func:`delay_sums` in numpy: the new S (a new array)."""
    r = cmd[0] - cmd + residual
    return lam * S + (r * r) @ weights


@kernel(F1, F2, F1, F1, F2, I1, F2, F, F2, I1, F1, F1, F2, F1, F2, F2)
def spring_record(v: Array, M: Array, h: Array, tau_expected: Array, J: Array, feet: NDArray[np.int64],
                  J_wy: Array, rho: float, grad: Array, cols: NDArray[np.int64], scale: Array, v0: Array,
                  m_rows: Array, rest: Array, jt: Array, p: Array) -> None:
    """Eq. (2)'s terms of this tick into the estimator's buffers, for the next tick's :func:`spring_residual`.

    ``v0 = v``, ``m_rows`` = M's joint rows, ``rest = h_joints − τ_expected``, ``jt`` = J_cᵀ on the joints with
    a column per force entry of every leg (zero for legs not in ``feet``; the contact point's x column
    ``J_x − ρ J_ωy`` when ``J_wy`` has rows), ``p = Φ[:, cols] · scale``.  ``J`` has a row pair per entry of
    ``feet`` (none in flight).
    """
    n = tau_expected.shape[0]
    nv = v.shape[0]
    off = M.shape[0] - n
    for j in range(nv):
        v0[j] = v[j]
    for i in range(n):
        for j in range(M.shape[1]):
            m_rows[i, j] = M[off + i, j]
        rest[i] = h[off + i] - tau_expected[i]
        for c in range(jt.shape[1]):
            jt[i, c] = 0.0
        for k in range(cols.shape[0]):
            p[i, k] = grad[i, cols[k]] * scale[k]
    offj = J.shape[1] - n
    for a in range(feet.shape[0]):
        leg = feet[a]
        for i in range(n):
            x = J[2 * a, offj + i]
            if J_wy.shape[0] > 0 and rho > 0.0:
                x -= rho * J_wy[a, offj + i]
            jt[i, 2 * leg] = x
            jt[i, 2 * leg + 1] = J[2 * a + 1, offj + i]


def spring_record_reference(v: Array, M: Array, h: Array, tau_expected: Array, J: Array | None, feet: list[int],
                            J_wy: Array | None, rho: float, grad: Array, cols: list[int],
                            scale: Array) -> tuple[Array, Array, Array, Array | None, Array]:
    """:func:`spring_record` in numpy (the estimator's code before it was compiled): ``(v0, m_rows, rest, jt, p)``."""
    n = len(tau_expected)
    jt = None
    if J is not None and len(feet):
        jt = np.zeros((n, n))
        cc = [2 * i + k for i in feet for k in (0, 1)]
        jt[:, cc] = J[:, -n:].T
        if J_wy is not None and rho > 0.0:
            jt[:, cc[0::2]] -= rho * J_wy[:, -n:].T
    return v.copy(), M[-n:].copy(), h[-n:] - tau_expected, jt, grad[:, cols] * scale
