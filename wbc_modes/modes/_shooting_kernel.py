"""Compiled fixed-step DOP853 integration of the passive double-support dynamics and its sensitivities.

The shooting method's hot path (:func:`wbc_modes.modes.shooting.integrate`, numba): eq. (7), u_p = 0,
``M_b q̈ = -g(z) - ∂U_k/∂q``, and the variational equations ``δq̈ = -M_b⁻¹ K(q) δq`` (K the Hessian of
the potential) for a batch of orbits, on plain floats, one orbit at a time.  The spring gradient and Hessian
are the formulas of :meth:`~wbc_modes.reduced.model.ReducedModel.spring_gradient_and_stiffness` (eqs. 5,
10) written out per leg; ``tests/unit/test_shooting_kernel.py`` checks :func:`deriv` against that method at
random states and the integration against the vectorised numpy loop it replaced, scipy's adaptive DOP853 and
finite differences.

The planner re-integrates an orbit with the same fixed-step scheme (:meth:`~wbc_modes.planning.GaitPlanner.touchdown`,
eq. 15); :func:`double_support_rhs` is the same right-hand side for scipy's adaptive ``solve_ivp`` (the design
checks' stance arcs).  Both are compiled because the numpy loop's time is Python overhead on
(B, 3, m)-arrays, 12 stages per step, not arithmetic (the design search's times with each:
docs/guides/results.md, "Measurements behind the docstrings"); the results are the same to every digit.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from .._compiled import kernel
from ..reduced.model import _HIP_SIGN, ReducedModel

__all__ = ["compiled_for", "deriv", "double_support_rhs", "integrate_batch", "integrate_numpy", "pack",
           "rk4_double_support"]

Array = NDArray[np.float64]

# parameter layout: a, k_α, k_r, r0, M_b⁻¹ (3), g(z) (3), hip signs (2), feet [x_h, z_h, x_f, z_f]
_N_PARAMS = 16

_jit = kernel()  # compiled at the first call: the shooting is not in the control tick



def _deriv(model: ReducedModel, Y: Array) -> Array:
    """Second-order right-hand side for positions + sensitivities: returns d²Y/dt² (B, 3, m)."""
    q = Y[:, :, 0]
    grad, K = model.spring_gradient_and_stiffness(q)
    minv = np.diag(model.M_b_inv)
    out = np.empty_like(Y)
    out[:, :, 0] = -(model.gravity_force + grad) * minv
    if Y.shape[2] > 1:
        out[:, :, 1:] = -minv[None, :, None] * np.matmul(K, Y[:, :, 1:])
    return out


def compiled_for(model: ReducedModel) -> bool:
    """Whether the kernel's potential is the model's: eq. (10) of :class:`ReducedModel` itself.  A subclass
    that changes the springs (``spring_gradient_and_stiffness``, ``accel_double_support``) is integrated by
    the numpy path on its own methods (:func:`integrate_numpy`)."""
    cls = type(model)
    return (cls.spring_gradient_and_stiffness is ReducedModel.spring_gradient_and_stiffness
            and cls.accel_double_support is ReducedModel.accel_double_support)


def pack(model: ReducedModel) -> Array:
    """The model's parameters as the kernel's float array (the default feet, as the shooting method uses)."""
    p = model.params
    out = np.empty(_N_PARAMS)
    out[0:4] = (p.a, p.k_alpha, p.k_r, p.r0)
    out[4:7] = np.diag(model.M_b_inv)
    out[7:10] = model.gravity_force
    out[10:12] = _HIP_SIGN
    out[12:16] = np.asarray(model.default_feet, dtype=np.float64).reshape(4)
    return out


@_jit
def _accel(prm: Array, Y: Array, out: Array) -> None:  # pragma: no cover - compiled
    """d²Y/dt² of one orbit: ``Y`` (3, m) positions and sensitivity columns -> ``out`` (3, m)."""
    a, ka, kr, r0 = prm[0], prm[1], prm[2], prm[3]
    x, z, phi = Y[0, 0], Y[1, 0], Y[2, 0]
    c, s = math.cos(phi), math.sin(phi)
    g0 = g1 = g2 = 0.0
    k00 = k01 = k11 = k02 = k12 = k22 = 0.0
    for j in range(2):
        ca = prm[10 + j] * a
        sx = x + ca * c - prm[12 + 2 * j]
        sz = z + ca * s - prm[13 + 2 * j]
        alpha = -math.atan2(sx, sz)
        r = math.hypot(sx, sz)
        dx, dz = -ca * s, ca * c  # ∂s/∂φ
        d2x, d2z = -ca * c, -ca * s  # ∂²s/∂φ²
        ir2 = 1.0 / (r * r)
        ir = r * ir2
        ux, uz = sx * ir, sz * ir  # ∂r/∂s
        ax, az = -sz * ir2, sx * ir2  # ∂α/∂s
        w_a = ka * alpha
        w_r = kr * (r - r0)
        c2 = 2.0 * ax * az
        Axx = ka * ax * ax + kr * ux * ux - w_a * c2 + w_r * uz * uz * ir
        Azz = ka * az * az + kr * uz * uz + w_a * c2 + w_r * ux * ux * ir
        Axz = ka * ax * az + kr * ux * uz + w_a * (ax * ax - az * az) - w_r * ux * uz * ir
        gx = w_a * ax + w_r * ux
        gz = w_a * az + w_r * uz
        g0 += gx
        g1 += gz
        g2 += gx * dx + gz * dz
        k00 += Axx
        k01 += Axz
        k11 += Azz
        k02 += Axx * dx + Axz * dz
        k12 += Axz * dx + Azz * dz
        k22 += Axx * dx * dx + 2.0 * Axz * dx * dz + Azz * dz * dz + gx * d2x + gz * d2z
    m0, m1, m2 = prm[4], prm[5], prm[6]
    out[0, 0] = -(prm[7] + g0) * m0
    out[1, 0] = -(prm[8] + g1) * m1
    out[2, 0] = -(prm[9] + g2) * m2
    for k in range(1, Y.shape[1]):
        y0, y1, y2 = Y[0, k], Y[1, k], Y[2, k]
        out[0, k] = -m0 * (k00 * y0 + k01 * y1 + k02 * y2)
        out[1, k] = -m1 * (k01 * y0 + k11 * y1 + k12 * y2)
        out[2, k] = -m2 * (k02 * y0 + k12 * y1 + k22 * y2)


@_jit
def _deriv_batch(prm: Array, Y: Array) -> Array:  # pragma: no cover - compiled
    out = np.empty_like(Y)
    for b in range(Y.shape[0]):
        _accel(prm, Y[b], out[b])
    return out


def deriv(model: ReducedModel, Y: Array) -> Array:
    """d²Y/dt² (B, 3, m) of positions + sensitivities ``Y`` (B, 3, m): the right-hand side the kernel
    integrates."""
    return _deriv_batch(pack(model), np.ascontiguousarray(Y, dtype=np.float64))


@_jit
def _rhs(prm: Array, y: Array) -> Array:  # pragma: no cover - compiled
    Y = np.empty((3, 1))
    acc = np.empty((3, 1))
    for i in range(3):
        Y[i, 0] = y[i]
    _accel(prm, Y, acc)
    out = np.empty(6)
    for i in range(3):
        out[i] = y[3 + i]
        out[3 + i] = acc[i, 0]
    return out


@_jit
def _rk4_double_support(prm: Array, y0: Array, dt: float, n: int) -> tuple[Array, Array]:  # pragma: no cover
    """Classic RK4 of eq. (7) (u_p = 0) from ``y0`` (6,): states (n + 1, 6) and accelerations (n + 1, 3)."""
    xs = np.empty((n + 1, 6))
    acc = np.empty((n + 1, 3))
    y = y0.copy()
    for k in range(n + 1):
        xs[k] = y
        if k < n:
            k1 = _rhs(prm, y)
            k2 = _rhs(prm, y + 0.5 * dt * k1)
            k3 = _rhs(prm, y + 0.5 * dt * k2)
            k4 = _rhs(prm, y + dt * k3)
            y = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    for k in range(n + 1):
        acc[k] = _rhs(prm, xs[k])[3:]
    return xs, acc


def rk4_double_support(model: ReducedModel, y0: Array, dt: float, n: int) -> tuple[Array, Array]:
    """RK4 of the double support (eq. 7, u_p = 0, the model's default feet) from ``y0`` = [x_b, ẋ_b] with ``n``
    steps of ``dt`` [s]: states (n + 1, 6) and accelerations (n + 1, 3).  Compiled when the kernel's potential is
    the model's (:func:`compiled_for`; ≈ 14× the numpy right-hand side per call), else on the model's methods."""
    y = np.ascontiguousarray(y0, dtype=np.float64)
    if compiled_for(model):
        return _rk4_double_support(pack(model), y, float(dt), int(n))

    def f(s: Array) -> Array:
        return np.concatenate([s[3:], model.accel_double_support(s[:3])])

    xs = np.empty((n + 1, 6))
    for k in range(n + 1):
        xs[k] = y
        if k < n:
            k1 = f(y)
            k2 = f(y + 0.5 * dt * k1)
            k3 = f(y + 0.5 * dt * k2)
            k4 = f(y + dt * k3)
            y = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return xs, np.array([model.accel_double_support(x[:3]) for x in xs])


def double_support_rhs(model: ReducedModel) -> Callable[[float, Array], Array]:
    """``f(t, y) = [ẋ_b, ẍ_b]`` of eq. (7) with u_p = 0 at the model's default feet, compiled: the right-hand
    side of :meth:`~wbc_modes.reduced.model.ReducedModel.accel_double_support` for scipy's ``solve_ivp``
    (the design checks' stance arcs)."""
    if not compiled_for(model):
        return lambda _t, y: np.concatenate([y[3:], model.accel_double_support(y[:3])])
    prm = pack(model)

    def f(_t: float, y: Array) -> Array:
        return _rhs(prm, np.asarray(y, dtype=np.float64))

    return f


@_jit
def _integrate(prm: Array, Y0: Array, V0: Array, t_end: Array, n_steps: int, A: Array, bw: Array,
               record: bool, Ys: Array, Vs: Array) -> tuple[Array, Array]:  # pragma: no cover - compiled
    B, n, m = Y0.shape
    ns = bw.shape[0]
    Yout = np.empty_like(Y0)
    Vout = np.empty_like(V0)
    KY = np.empty((ns, n, m))
    KV = np.empty((ns, n, m))
    Yi = np.empty((n, m))
    Vi = np.empty((n, m))
    for b in range(B):
        Y = Y0[b].copy()
        V = V0[b].copy()
        h = t_end[b] / n_steps
        if record:
            for i in range(n):
                Ys[0, b, i] = Y[i, 0]
                Vs[0, b, i] = V[i, 0]
        for step in range(n_steps):
            for st in range(ns):
                for i in range(n):
                    for k in range(m):
                        ay = 0.0
                        av = 0.0
                        for q in range(st):
                            ay += A[st, q] * KY[q, i, k]
                            av += A[st, q] * KV[q, i, k]
                        Yi[i, k] = Y[i, k] + h * ay
                        Vi[i, k] = V[i, k] + h * av
                        KY[st, i, k] = Vi[i, k]
                _accel(prm, Yi, KV[st])
            for i in range(n):
                for k in range(m):
                    sy = 0.0
                    sv = 0.0
                    for q in range(ns):
                        sy += bw[q] * KY[q, i, k]
                        sv += bw[q] * KV[q, i, k]
                    Y[i, k] += h * sy
                    V[i, k] += h * sv
            if record:
                for i in range(n):
                    Ys[step + 1, b, i] = Y[i, 0]
                    Vs[step + 1, b, i] = V[i, 0]
        Yout[b] = Y
        Vout[b] = V
    return Yout, Vout


def integrate_batch(model: ReducedModel, Y0: Array, V0: Array, t_end: Array, n_steps: int, A: Array,
                    bw: Array, record: bool) -> tuple[Array, Array, Array | None, Array | None]:
    """The compiled integration behind :func:`wbc_modes.modes.shooting.integrate` (same arguments and results;
    ``A``, ``bw`` the DOP853 tableau)."""
    Y0 = np.ascontiguousarray(Y0, dtype=np.float64)
    V0 = np.ascontiguousarray(V0, dtype=np.float64)
    t = np.ascontiguousarray(np.broadcast_to(np.asarray(t_end, dtype=np.float64), Y0.shape[:1]))
    shape = (n_steps + 1, Y0.shape[0], Y0.shape[1]) if record else (0, 0, 0)
    Ys, Vs = np.empty(shape), np.empty(shape)
    Y, V = _integrate(pack(model), Y0, V0, t, int(n_steps), A, bw, bool(record), Ys, Vs)
    return Y, V, (Ys if record else None), (Vs if record else None)


def integrate_numpy(model: ReducedModel, Y0: Array, V0: Array, t_end: Array, n_steps: int, A: Array,
                    bw: Array, record: bool = False) -> tuple[Array, Array, Array | None, Array | None]:
    """The vectorised numpy loop the kernel replaced, on the model's own ``spring_gradient_and_stiffness``
    (same arguments and results as :func:`integrate_batch`): the reference of the tests and of
    ``bench/bench_modes.py``, and the path of a model the kernel is not compiled for
    (:func:`compiled_for`)."""

    Y, V = np.array(Y0, dtype=np.float64), np.array(V0, dtype=np.float64)
    h = (np.asarray(t_end, dtype=np.float64) / n_steps)[:, None, None]
    ns = bw.shape[0]
    KY, KV = np.empty((ns,) + Y.shape), np.empty((ns,) + Y.shape)
    Ys = Vs = None
    if record:
        Ys, Vs = np.empty((n_steps + 1,) + Y.shape[:2]), np.empty((n_steps + 1,) + Y.shape[:2])
        Ys[0], Vs[0] = Y[:, :, 0], V[:, :, 0]

    for step in range(n_steps):
        for i in range(ns):
            Yi = Y if i == 0 else Y + h * np.tensordot(A[i, :i], KY[:i], axes=1)
            Vi = V if i == 0 else V + h * np.tensordot(A[i, :i], KV[:i], axes=1)
            KY[i], KV[i] = Vi, _deriv(model, Yi)
        Y = Y + h * np.tensordot(bw, KY, axes=1)
        V = V + h * np.tensordot(bw, KV, axes=1)
        if Ys is not None and Vs is not None:
            Ys[step + 1], Vs[step + 1] = Y[:, :, 0], V[:, :, 0]
    return Y, V, Ys, Vs
