"""Reduced-order sagittal model of an elastic quadruped on massless legs (paper §II–III).

Coordinates (paper §II-C):

* trunk ``x_b = [x, z, φ]`` — CoM position [m] and pitch [rad] (φ > 0: nose up);
* legs ``p = [α_h, r_h, α_f, r_f]`` — polar angle [rad] and length [m] of the hind and front leg,
  measured from the foot to the hip, relative to the ground (α > 0 when the foot is ahead of the hip).

The hind hip sits at ``(x - a cos φ, z - a sin φ)`` and the front hip at ``(x + a cos φ, z + a sin φ)``.
In double support the feet are fixed at ``feet = [[x_fh, z_fh], [x_ff, z_ff]]``; the paper's frame
(eq. 5) has them at ``(∓a, 0)``, which is the default.  Every function accepts one state ``(3,)`` or a
batch ``(..., 3)`` and broadcasts.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ParameterError
from ..params import SagittalParams

__all__ = ["LegGeometry", "LinearModes", "ReducedModel"]

Array = NDArray[np.float64]

#: Sign of each hip's offset along the trunk axis: hind = -1, front = +1.
_HIP_SIGN = np.array([-1.0, 1.0])


class LinearModes(NamedTuple):
    """Linearisation of the double-support dynamics at the upright equilibrium.

    Attributes:
        equilibrium: x_b at the equilibrium (3,) [m, m, rad].
        stiffness: Hessian of the total potential (gravity + springs) in x_b (3, 3).
        frequencies: Natural angular frequencies ω_i [rad/s], ascending (3,).
        eigenvectors: Columns are the mode shapes in x_b, scaled so the largest entry is 1 (3, 3).
        names: Mode names matching the columns: "swing", "vertical", "rotational".
    """

    equilibrium: Array
    stiffness: Array
    frequencies: Array
    eigenvectors: Array
    names: tuple[str, ...]


class LegGeometry(NamedTuple):
    """Per-leg quantities of eq. (5) and their derivatives, arrays of shape (..., 2) (hind, front).

    ``s`` is the vector from the foot to the hip; ``ds_dphi`` and ``d2s_dphi2`` are its derivatives
    with respect to pitch (its derivatives with respect to x and z are the identity).
    """

    sx: Array
    sz: Array
    alpha: Array
    r: Array
    dsx_dphi: Array
    dsz_dphi: Array
    d2sx_dphi2: Array
    d2sz_dphi2: Array


def _as_state(x_b: ArrayLike, name: str = "x_b") -> Array:
    arr = np.asarray(x_b, dtype=float)
    if arr.shape[-1:] != (3,):
        raise ParameterError(f"{name} must have shape (3,) or (..., 3) = [x, z, phi], got shape {arr.shape}")
    return arr


class ReducedModel:
    """The 3-DoF trunk on two massless elastic legs (eqs. 5–12, 18).

    Args:
        params: Model parameters (Table I by default: ``SagittalParams.paper()``).
    """

    def __init__(self, params: SagittalParams | None = None) -> None:
        self.params = params if params is not None else SagittalParams.paper()
        p = self.params
        self.M_b: Array = np.diag([p.m, p.m, p.I_b])  # trunk inertia [kg, kg, kg m^2]
        self.M_b_inv: Array = np.diag([1.0 / p.m, 1.0 / p.m, 1.0 / p.I_b])
        self.gravity_force: Array = np.array([0.0, p.m * p.g, 0.0])  # g(z) of eq. (7) [N]
        self.default_feet: Array = np.array([[-p.a, 0.0], [p.a, 0.0]])  # [m], eq. (5) frame
        #: Eq. (10)'s stiffness and rest value of each leg coordinate, in p's order (α_h, r_h, α_f, r_f): f_k =
        #: −p_stiffness (p − p_rest) [N m/rad, N/m], [rad, m] (read only).
        self.p_stiffness: Array = np.array([p.k_alpha, p.k_r, p.k_alpha, p.k_r])
        self.p_rest: Array = np.array([0.0, p.r0, 0.0, p.r0])

    def __repr__(self) -> str:
        return f"ReducedModel({self.params!r})"

    # ------------------------------------------------------------------ geometry
    def _feet(self, feet: ArrayLike | None) -> Array:
        if feet is None:
            return self.default_feet
        f = np.asarray(feet, dtype=float)
        if f.shape != (2, 2):
            raise ParameterError(f"feet must be [[x_hind, z_hind], [x_front, z_front]] (2, 2), got {f.shape}")
        return f

    def legs(self, x_b: ArrayLike, feet: ArrayLike | None = None) -> LegGeometry:
        """Foot-to-hip vectors and polar coordinates of both legs, eq. (5)."""
        q = _as_state(x_b)
        f = self._feet(feet)
        a = self.params.a
        x, z, phi = q[..., 0:1], q[..., 1:2], q[..., 2:3]
        c, s = np.cos(phi), np.sin(phi)
        ca = _HIP_SIGN * a
        sx = x + ca * c - f[:, 0]  # [m]
        sz = z + ca * s - f[:, 1]  # [m]
        return LegGeometry(
            sx=sx,
            sz=sz,
            alpha=-np.arctan2(sx, sz),  # [rad]
            r=np.hypot(sx, sz),  # [m]
            dsx_dphi=-ca * s,
            dsz_dphi=ca * c,
            d2sx_dphi2=-ca * c,
            d2sz_dphi2=-ca * s,
        )

    def h(self, x_b: ArrayLike, feet: ArrayLike | None = None) -> Array:
        """Leg polar coordinates p = h(x_b) = [α_h, r_h, α_f, r_f], eq. (5)."""
        g = self.legs(x_b, feet)
        return np.stack([g.alpha[..., 0], g.r[..., 0], g.alpha[..., 1], g.r[..., 1]], axis=-1)

    def leg_terms(self, x: float, z: float, phi: float, feet: tuple[float, float, float, float]
                  ) -> tuple[list[float], list[float]]:
        """``(p, H)`` = h(x_b) of eq. (5) and H(x_b) = ∂h/∂x_b of eq. (6) at one state, in floats.

        The same formulas as :meth:`h` and :meth:`H` (one trigonometry for both) for the 1 kHz controller,
        where numpy on 3- and 4-vectors costs a microsecond per operation; equal up to rounding (tested).

        Args:
            x: Trunk position [m].
            z: Trunk height [m].
            phi: Trunk pitch [rad].
            feet: ``(x_hind, z_hind, x_front, z_front)`` [m].

        Returns:
            ``p = [α_h, r_h, α_f, r_f]`` [rad, m, rad, m] and H (4, 3) row-major as 12 floats.

        Raises:
            ZeroDivisionError: A hip exactly at its foot (r = 0; :meth:`H` gives inf / nan there).
        """
        ca = self.params.a
        c, s = math.cos(phi), math.sin(phi)
        p: list[float] = []
        H: list[float] = []
        for sign, fx, fz in ((-1.0, feet[0], feet[1]), (1.0, feet[2], feet[3])):
            cs = sign * ca
            sx, sz = x + cs * c - fx, z + cs * s - fz  # foot-to-hip vector [m]
            dx, dz = -cs * s, cs * c  # its pitch derivative
            r = math.hypot(sx, sz)
            r2 = r * r
            da_x, da_z = -sz / r2, sx / r2  # ∂α/∂s
            dr_x, dr_z = sx / r, sz / r  # ∂r/∂s
            p += (-math.atan2(sx, sz), r)
            H += (da_x, da_z, da_x * dx + da_z * dz, dr_x, dr_z, dr_x * dx + dr_z * dz)
        return p, H

    @staticmethod
    def _leg_gradients(g: LegGeometry) -> tuple[Array, Array]:
        """∂α/∂x_b and ∂r/∂x_b for both legs, each (..., 2, 3)."""
        r2 = g.r**2
        da_dsx, da_dsz = -g.sz / r2, g.sx / r2
        dr_dsx, dr_dsz = g.sx / g.r, g.sz / g.r
        dalpha = np.stack([da_dsx, da_dsz, da_dsx * g.dsx_dphi + da_dsz * g.dsz_dphi], axis=-1)
        dr = np.stack([dr_dsx, dr_dsz, dr_dsx * g.dsx_dphi + dr_dsz * g.dsz_dphi], axis=-1)
        return dalpha, dr

    def H(self, x_b: ArrayLike, feet: ArrayLike | None = None) -> Array:
        """Jacobian H(x_b) = ∂h/∂x_b (4, 3) of eq. (6), analytic; ṗ = H ẋ_b."""
        g = self.legs(x_b, feet)
        dalpha, dr = self._leg_gradients(g)
        return np.stack([dalpha[..., 0, :], dr[..., 0, :], dalpha[..., 1, :], dr[..., 1, :]], axis=-2)

    @staticmethod
    def J_xp(p: ArrayLike) -> Array:
        """Jacobian J_xp(p) (4, 4) of eq. (8): ṡ = J_xp ṗ, s = [s_x,h, s_z,h, s_x,f, s_z,f].

        ``s`` is each hip's position relative to its foot, ``s = (-r sin α, r cos α)``; with the feet
        fixed, ṡ is the hips' velocity.  With this convention eq. (8), ``F = J_xp^{-T} (f_k + u_p)``,
        gives the ground reaction force acting on the robot (F_z > 0 pushes the robot up).
        """
        pp = np.asarray(p, dtype=float)
        if pp.shape[-1:] != (4,):
            raise ParameterError(f"p must have shape (4,) = [alpha_h, r_h, alpha_f, r_f], got {pp.shape}")
        J = np.zeros(pp.shape[:-1] + (4, 4))
        for k in (0, 2):  # one 2x2 block per leg: d(s_x, s_z)/d(alpha, r)
            al, r = pp[..., k], pp[..., k + 1]
            ca, sa = np.cos(al), np.sin(al)
            J[..., k, k], J[..., k, k + 1] = -r * ca, -sa
            J[..., k + 1, k], J[..., k + 1, k + 1] = -r * sa, ca
        return J

    # ------------------------------------------------------------------ springs
    def potential_p(self, p: ArrayLike) -> Array:
        """Elastic potential U_k(p) [J], eq. (10)."""
        pp = np.asarray(p, dtype=float)
        k = self.params
        return 0.5 * k.k_alpha * (pp[..., 0] ** 2 + pp[..., 2] ** 2) + 0.5 * k.k_r * (
            (pp[..., 1] - k.r0) ** 2 + (pp[..., 3] - k.r0) ** 2
        )

    def spring_forces_p(self, p: ArrayLike) -> Array:
        """Spring forces f_k = -∂U_k/∂p = (τ_k,h, f_k,h, τ_k,f, f_k,f) [N m, N, N m, N], eqs. (10)–(11)."""
        return -self.p_stiffness * (np.asarray(p, dtype=float) - self.p_rest)

    def potential(self, x_b: ArrayLike, feet: ArrayLike | None = None) -> Array:
        """Elastic potential U_k(h(x_b)) [J], eq. (10) composed with eq. (5)."""
        return self.potential_p(self.h(x_b, feet))

    def spring_gradient(self, x_b: ArrayLike, feet: ArrayLike | None = None) -> Array:
        """∂U_k(h(x_b))/∂x_b = -H^T f_k [N, N, N m], the spring term of eq. (7)."""
        g = self.legs(x_b, feet)
        dalpha, dr = self._leg_gradients(g)
        k = self.params
        w_a = (k.k_alpha * g.alpha)[..., None]
        w_r = (k.k_r * (g.r - k.r0))[..., None]
        return np.sum(w_a * dalpha + w_r * dr, axis=-2)

    def spring_force_xb(self, x_b: ArrayLike, feet: ArrayLike | None = None) -> Array:
        """Generalised spring force on the trunk, H^T f_k = -∂U_k/∂x_b [N, N, N m] (eqs. 7, 11)."""
        return -self.spring_gradient(x_b, feet)

    def spring_pitch_torque(self, x_b: ArrayLike, feet: ArrayLike | None = None) -> Array:
        """Net spring pitch torque τ_k,φ [N m], eq. (11), in the paper's closed form.

        ``τ_k,φ / a = sin(α_h-φ)/r_h τ_k,h - sin(α_f-φ)/r_f τ_k,f - cos(α_h-φ) f_k,h + cos(α_f-φ) f_k,f``
        with ``τ_k,j = -k_α α_j`` and ``f_k,j = -k_r (r_j - r0)``.  Evaluated as printed, this is the
        torque the springs apply *to* the trunk, ``-∂U_k/∂φ`` (the pitch row of :meth:`spring_force_xb`),
        so the pitch row of eq. (7) reads ``I_b φ̈ = τ_k,φ + ∂h/∂φ^T u_p`` (the paper's "+ τ_k,φ" on
        the left-hand side is a sign slip); a test checks both forms agree.  It vanishes for φ = 0 and
        symmetric feet, which is the pitch decoupling of §III-B.
        """
        q = _as_state(x_b)
        p = self.h(q, feet)
        f = self.spring_forces_p(p)
        phi = q[..., 2]
        ah, rh, af, rf = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
        return self.params.a * (
            np.sin(ah - phi) / rh * f[..., 0]
            - np.sin(af - phi) / rf * f[..., 2]
            - np.cos(ah - phi) * f[..., 1]
            + np.cos(af - phi) * f[..., 3]
        )

    def stiffness(self, x_b: ArrayLike, feet: ArrayLike | None = None) -> Array:
        """Hessian ∂²U_k(h(x_b))/∂x_b² (..., 3, 3), analytic (gravity is linear and adds nothing).

        Used by the variational equations of the shooting method and by :meth:`linearize`.
        """
        return self.spring_gradient_and_stiffness(x_b, feet)[1]

    def spring_gradient_and_stiffness(
        self, x_b: ArrayLike, feet: ArrayLike | None = None
    ) -> tuple[Array, Array]:
        """``(∂U_k/∂x_b, ∂²U_k/∂x_b²)`` from one evaluation of the leg geometry (shooting hot path)."""
        g = self.legs(x_b, feet)
        k = self.params
        sx, sz, r = g.sx, g.sz, g.r
        ir2 = 1.0 / (r * r)
        ir = r * ir2
        ux, uz = sx * ir, sz * ir  # ∂r/∂s
        ax, az = -sz * ir2, sx * ir2  # ∂α/∂s
        w_a = k.k_alpha * g.alpha  # -τ_k [N m]
        w_r = k.k_r * (r - k.r0)  # -f_k [N]
        # ∂²(U)/∂s² per leg: Gauss-Newton part k ∇∇^T plus curvature w ∂²(α, r)/∂s²
        c2 = 2.0 * ax * az  # ∂²α/∂s_z² = -∂²α/∂s_x² = -2 s_x s_z / r^4
        Axx = k.k_alpha * ax * ax + k.k_r * ux * ux - w_a * c2 + w_r * uz * uz * ir
        Azz = k.k_alpha * az * az + k.k_r * uz * uz + w_a * c2 + w_r * ux * ux * ir
        Axz = k.k_alpha * ax * az + k.k_r * ux * uz + w_a * (ax * ax - az * az) - w_r * ux * uz * ir
        gx = w_a * ax + w_r * ux  # ∂U/∂s_x per leg
        gz = w_a * az + w_r * uz
        dx, dz = g.dsx_dphi, g.dsz_dphi
        K = np.empty(sx.shape[:-1] + (3, 3))
        K[..., 0, 0] = Axx.sum(-1)
        K[..., 0, 1] = K[..., 1, 0] = Axz.sum(-1)
        K[..., 1, 1] = Azz.sum(-1)
        K[..., 0, 2] = K[..., 2, 0] = (Axx * dx + Axz * dz).sum(-1)
        K[..., 1, 2] = K[..., 2, 1] = (Axz * dx + Azz * dz).sum(-1)
        K[..., 2, 2] = (
            Axx * dx * dx + 2.0 * Axz * dx * dz + Azz * dz * dz + gx * g.d2sx_dphi2 + gz * g.d2sz_dphi2
        ).sum(-1)
        grad = np.stack([gx.sum(-1), gz.sum(-1), (gx * dx + gz * dz).sum(-1)], axis=-1)
        return grad, K

    # ------------------------------------------------------------------ forces, energy, dynamics
    def grf(self, x_b: ArrayLike, u_p: ArrayLike | None = None, feet: ArrayLike | None = None) -> Array:
        """Ground reaction forces on the robot F = J_xp^{-T}(f_k + u_p) = (F_x,h, F_z,h, F_x,f, F_z,f) [N], eq. (8)."""
        p = self.h(x_b, feet)
        gen = self.spring_forces_p(p)
        if u_p is not None:
            gen = gen + np.asarray(u_p, dtype=float)
        J = self.J_xp(p)
        return np.linalg.solve(np.swapaxes(J, -1, -2), gen[..., None])[..., 0]

    def energy(self, x_b: ArrayLike, xdot_b: ArrayLike, feet: ArrayLike | None = None) -> Array:
        """Stance mechanical energy E_st = ½ ẋ_b^T M_b ẋ_b + m g z + U_k [J], eq. (18)."""
        q = _as_state(x_b)
        v = _as_state(xdot_b, "xdot_b")
        p = self.params
        kin = 0.5 * (p.m * (v[..., 0] ** 2 + v[..., 1] ** 2) + p.I_b * v[..., 2] ** 2)
        return kin + p.m * p.g * q[..., 1] + self.potential(q, feet)

    def flight_energy(self, x_b: ArrayLike, xdot_b: ArrayLike) -> Array:
        """Mechanical energy in flight, ½ ẋ_b^T M_b ẋ_b + m g z [J] (massless legs store nothing)."""
        q = _as_state(x_b)
        v = _as_state(xdot_b, "xdot_b")
        p = self.params
        return 0.5 * (p.m * (v[..., 0] ** 2 + v[..., 1] ** 2) + p.I_b * v[..., 2] ** 2) + p.m * p.g * q[..., 1]

    def accel_double_support(
        self, x_b: ArrayLike, u_p: ArrayLike | None = None, feet: ArrayLike | None = None
    ) -> Array:
        """Double-support dynamics, eq. (7): ẍ_b = M_b^{-1}(H^T u_p - g(z) - ∂U_k/∂x_b) [m/s², m/s², rad/s²].

        The trunk coordinates are the CoM and M_b is constant, so ẍ_b does not depend on ẋ_b.
        """
        rhs = -self.gravity_force - self.spring_gradient(x_b, feet)
        if u_p is not None:
            H = self.H(x_b, feet)
            rhs = rhs + np.einsum("...ij,...i->...j", H, np.asarray(u_p, dtype=float))
        return rhs @ self.M_b_inv

    def accel_flight(self) -> Array:
        """Flight (ballistic) dynamics, eq. (9): M_b ẍ_b + g(z) = 0 (3,)."""
        return -self.gravity_force @ self.M_b_inv

    # ------------------------------------------------------------------ equilibrium and linear modes
    def equilibrium(self) -> Array:
        """Upright equilibrium x_b = [0, z_eq, 0], z_eq = r0 - m g / (2 k_r) (paper: 17.76 cm)."""
        return np.array([0.0, self.params.z_eq, 0.0])

    def linearize(self) -> LinearModes:
        """Linear modes of eq. (7) at the equilibrium: M_b δẍ + K δx = 0.

        The potential's symmetries make the Hessian diagonal at the equilibrium, so the modes are the
        coordinate directions: swing [1, 0, 0], vertical [0, 1, 0] and rotational [0, 0, 1].
        """
        q = self.equilibrium()
        K = self.stiffness(q)
        # generalised symmetric eigenproblem K v = ω² M v  via  M^{-1/2} K M^{-1/2}
        m_isqrt = np.sqrt(np.diag(self.M_b_inv))
        w2, V = np.linalg.eigh(m_isqrt[:, None] * K * m_isqrt[None, :])
        V = m_isqrt[:, None] * V
        order = np.argsort(w2)
        w2, V = w2[order], V[:, order]
        V = V / V[np.argmax(np.abs(V), axis=0), np.arange(3)]
        names = tuple(("swing", "vertical", "rotational")[int(np.argmax(np.abs(V[:, i])))] for i in range(3))
        return LinearModes(q, K, np.sqrt(np.maximum(w2, 0.0)), V, names)
