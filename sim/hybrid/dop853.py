"""Compiled DOP853 with dense output and located terminal events, for one segment of the hybrid model.

The algorithm is the one of ``scipy.integrate.solve_ivp(method="DOP853", dense_output=True, events=…)``
line for line (Hairer–Nørsett–Wanner's 8(5,3) pair and 7th-order interpolant, the same initial step
selection, step-size control, event detection on step ends and Brent's root finding on the interpolant
to 4 machine epsilons), so the two agree to rounding; here it runs on preallocated arrays and calls
:func:`sim.hybrid.kernel.evaluate` directly.

A segment stores its steps: ``ts`` (n+1,) step times (the last one the event time if an event ended it),
``Y`` (n+1, 6) the states there, and per step the interpolant ``F`` (n, 7, 6), its length ``Hd`` (n,).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.integrate._ivp import dop853_coefficients as _dop

from .kernel import N_OUT, evaluate, event_value

__all__ = ["FAILED", "FINISHED", "FULL", "TERMINATED", "dense_state", "integrate", "sample"]

Array = NDArray[np.float64]

#: Segment status: reached t_bound / a terminal event ended it / the step buffers are full / failed.
FINISHED, TERMINATED, FULL, FAILED = 0, 1, 2, -1

_NS = _dop.N_STAGES  # 12
_A = np.ascontiguousarray(_dop.A, dtype=np.float64)  # (16, 16) incl. the 3 extra dense-output stages
_B = np.ascontiguousarray(_dop.B, dtype=np.float64)
_C = np.ascontiguousarray(_dop.C, dtype=np.float64)
_E3 = np.ascontiguousarray(_dop.E3, dtype=np.float64)
_E5 = np.ascontiguousarray(_dop.E5, dtype=np.float64)
_D = np.ascontiguousarray(_dop.D, dtype=np.float64)  # (4, 16)
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_EXPONENT = -1.0 / 8.0  # -1 / (error estimator order + 1)
_EPS4 = 4.0 * np.finfo(float).eps

_jit = numba.njit(cache=True, nogil=True)


@_jit
def _rhs(y: Array, par: Array, out: Array, f: Array, count: NDArray[np.int64]) -> None:
    """ẏ = [ẋ_b, ẍ_b] (eqs. 7, 9) into ``f``; ``out`` receives every output of ``evaluate``."""
    evaluate(y, par, out)
    count[0] += 1
    for k in range(3):
        f[k] = y[3 + k]
        f[3 + k] = out[k]


@_jit
def _rms(x: Array) -> float:
    acc = 0.0
    for v in x:
        acc += v * v
    return math.sqrt(acc) / math.sqrt(x.shape[0])


@_jit
def dense_state(t: float, t_old: float, h: float, y_old: Array, F: Array, y: Array) -> None:
    """The DOP853 interpolant of one step (``F`` (7, 6)) at time ``t`` into ``y``."""
    x = (t - t_old) / h
    for k in range(6):
        acc = 0.0
        for i in range(7):
            acc += F[6 - i, k]
            acc *= x if i % 2 == 0 else 1.0 - x
        y[k] = acc + y_old[k]


@_jit
def _event_at(t: float, t_old: float, h: float, y_old: Array, F: Array, q: int, leg: int, off: float,
              par: Array, out: Array, y: Array, count: NDArray[np.int64]) -> float:
    dense_state(t, t_old, h, y_old, F, y)
    if q >= 2 and q != 3:
        evaluate(y, par, out)
        count[0] += 1
    return event_value(q, leg, off, y, par, out)


@_jit
def _brentq(xa: float, xb: float, t_old: float, h: float, y_old: Array, F: Array, q: int, leg: int, off: float,
            par: Array, out: Array, y: Array, count: NDArray[np.int64]) -> float:
    """Root of one event on the interpolant in [xa, xb]: scipy's ``brentq`` (xtol = rtol = 4 eps)."""
    xpre, xcur = xa, xb
    xblk, fblk, spre, scur = 0.0, 0.0, 0.0, 0.0
    fpre = _event_at(xpre, t_old, h, y_old, F, q, leg, off, par, out, y, count)
    fcur = _event_at(xcur, t_old, h, y_old, F, q, leg, off, par, out, y, count)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    for _ in range(100):
        if fpre != 0.0 and fcur != 0.0 and (math.copysign(1.0, fpre) != math.copysign(1.0, fcur)):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (_EPS4 + _EPS4 * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)  # interpolate
            else:
                dpre = (fpre - fcur) / (xpre - xcur)  # extrapolate
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre, scur = scur, stry
            else:
                spre, scur = sbis, sbis
        else:
            spre, scur = sbis, sbis
        xpre, fpre = xcur, fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        fcur = _event_at(xcur, t_old, h, y_old, F, q, leg, off, par, out, y, count)
    return xcur


@_jit
def integrate(t0: float, t_bound: float, y0: Array, par: Array, ev_q: NDArray[np.int64], ev_leg: NDArray[np.int64],
              ev_off: Array, ev_dir: Array, rtol: float, atol: float, max_step: float,
              ts: Array, Y: Array, F: Array, Hd: Array, count: NDArray[np.int64]) -> tuple[int, int, int]:
    """Integrate from ``(t0, y0)`` towards ``t_bound`` until a terminal event or the end.

    Args:
        t0, t_bound: Segment start and end [s].
        y0: Initial state (6,).
        par: Parameters and mode (:func:`sim.hybrid.kernel.pack`).
        ev_q, ev_leg, ev_off, ev_dir: The events (:class:`~sim.hybrid.events.EventSpec` columns).
        rtol, atol, max_step: Tolerances and the largest step [s].
        ts, Y, F, Hd: Step buffers (module docstring), capacity ``len(Hd)`` steps.
        count: Right-hand-side evaluation counter (1,), incremented.

    Returns:
        ``(status, n_steps, event)``: a status constant, the steps stored, and the index of the event that
        ended the segment (-1 if none).  The end time and state are ``ts[n_steps]``, ``Y[n_steps]``.
    """
    n_ev = ev_q.shape[0]
    cap = Hd.shape[0]
    out = np.empty(N_OUT)
    out_new = np.empty(N_OUT)
    K = np.empty((16, 6))
    y = y0.copy()
    f = np.empty(6)
    _rhs(y, par, out, f, count)
    g = np.empty(n_ev)
    g_new = np.empty(n_ev)
    for e in range(n_ev):
        g[e] = event_value(ev_q[e], ev_leg[e], ev_off[e], y, par, out)
    ts[0] = t0
    Y[0, :] = y
    # initial step (scipy.integrate._ivp.common.select_initial_step, order 7)
    interval = abs(t_bound - t0)
    if interval == 0.0:
        return FINISHED, 0, -1
    scale = np.empty(6)
    tmp = np.empty(6)
    for k in range(6):
        scale[k] = atol + abs(y[k]) * rtol
        tmp[k] = y[k] / scale[k]
    d0 = _rms(tmp)
    for k in range(6):
        tmp[k] = f[k] / scale[k]
    d1 = _rms(tmp)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, interval)
    y1 = np.empty(6)
    f1 = np.empty(6)
    for k in range(6):
        y1[k] = y[k] + h0 * f[k]
    _rhs(y1, par, out_new, f1, count)
    for k in range(6):
        tmp[k] = (f1[k] - f[k]) / scale[k]
    d2 = _rms(tmp) / h0
    h1 = max(1e-6, h0 * 1e-3) if (d1 <= 1e-15 and d2 <= 1e-15) else (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    h_abs = min(100.0 * h0, h1, interval, max_step)

    t = t0
    y_new = np.empty(6)
    f_new = np.empty(6)
    ys = np.empty(6)
    n = 0
    while True:
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        if h_abs > max_step:
            h_abs = max_step
        elif h_abs < min_step:
            h_abs = min_step
        rejected = False
        while True:
            if h_abs < min_step:
                return FAILED, n, -1
            t_new = t + h_abs
            if t_new - t_bound > 0.0:
                t_new = t_bound
            h = t_new - t
            h_abs = abs(h)
            K[0, :] = f
            for s in range(1, _NS):
                for k in range(6):
                    acc = 0.0
                    for j in range(s):
                        acc += K[j, k] * _A[s, j]
                    ys[k] = y[k] + acc * h
                _rhs(ys, par, out_new, K[s], count)
            for k in range(6):
                acc = 0.0
                for j in range(_NS):
                    acc += K[j, k] * _B[j]
                y_new[k] = y[k] + h * acc
            _rhs(y_new, par, out_new, f_new, count)
            K[_NS, :] = f_new
            e5 = 0.0
            e3 = 0.0
            for k in range(6):
                sc = atol + max(abs(y[k]), abs(y_new[k])) * rtol
                a5 = 0.0
                a3 = 0.0
                for j in range(_NS + 1):
                    a5 += K[j, k] * _E5[j]
                    a3 += K[j, k] * _E3[j]
                e5 += (a5 / sc) ** 2
                e3 += (a3 / sc) ** 2
            if e5 == 0.0 and e3 == 0.0:
                err = 0.0
            else:
                err = abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * 6.0)
            if err < 1.0:
                factor = _MAX_FACTOR if err == 0.0 else min(_MAX_FACTOR, _SAFETY * err ** _EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            h_abs *= max(_MIN_FACTOR, _SAFETY * err ** _EXPONENT)
            rejected = True
        # accepted: dense output (3 extra stages) of the step [t, t_new]
        for s in range(_NS + 1, 16):
            for k in range(6):
                acc = 0.0
                for j in range(s):
                    acc += K[j, k] * _A[s, j]
                ys[k] = y[k] + acc * h
            _rhs(ys, par, out, K[s], count)
        Fn = F[n]
        for k in range(6):
            dy = y_new[k] - y[k]
            Fn[0, k] = dy
            Fn[1, k] = h * f[k] - dy
            Fn[2, k] = 2.0 * dy - h * (f_new[k] + f[k])
            for r in range(4):
                acc = 0.0
                for j in range(16):
                    acc += _D[r, j] * K[j, k]
                Fn[3 + r, k] = h * acc
        Hd[n] = h
        t_old = t
        t = t_new
        for k in range(6):
            f[k] = f_new[k]
            y[k] = y_new[k]
        n += 1
        ts[n] = t
        Y[n, :] = y
        # events: sign changes between the step ends, located on the interpolant; the earliest ends it
        best = -1
        t_ev = 0.0
        for e in range(n_ev):
            g_new[e] = event_value(ev_q[e], ev_leg[e], ev_off[e], y, par, out_new)
            up = g[e] <= 0.0 and g_new[e] >= 0.0
            down = g[e] >= 0.0 and g_new[e] <= 0.0
            d = ev_dir[e]
            if (up and d > 0.0) or (down and d < 0.0) or ((up or down) and d == 0.0):
                root = _brentq(t_old, t, t_old, h, Y[n - 1], Fn, ev_q[e], ev_leg[e], ev_off[e], par, out, ys, count)
                if best < 0 or root < t_ev:
                    best, t_ev = e, root
        if best >= 0:
            dense_state(t_ev, t_old, h, Y[n - 1], Fn, ys)
            if n > 1 and t_ev == ts[n - 1]:  # scipy drops a step whose event is at its start
                n -= 1
            ts[n] = t_ev
            Y[n, :] = ys
            return TERMINATED, n, best
        for e in range(n_ev):
            g[e] = g_new[e]
        if t - t_bound >= 0.0:
            return FINISHED, n, -1
        if n == cap:
            return FULL, n, -1


@_jit
def sample(t: float, ts: Array, Y: Array, F: Array, Hd: Array, n: int, y: Array) -> None:
    """The segment's solution at ``t`` into ``y`` (the interpolant of the step holding ``t``; at a step
    time the earlier step, as scipy's ``OdeSolution``)."""
    ind = np.searchsorted(ts[: n + 1], t, side="left")
    seg = min(max(ind - 1, 0), n - 1)
    dense_state(t, ts[seg], Hd[seg], Y[seg], F[seg], y)
