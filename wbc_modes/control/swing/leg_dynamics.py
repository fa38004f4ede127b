"""A swing leg's rigid-body dynamics with its springs, in the swing kinematics' convention (paper §VI-B).

A planar two-link leg on a hip that translates with the trunk (the trunk does not rotate on the mode,
φ ≡ 0) obeys, in the joint angles θ = [θ₁ hip, θ₂ knee] measured from the trunk's downward axis
(counter-clockwise positive, foot = R(θ₁)(0, −l₁) + R(θ₁+θ₂)(0, −l₂))::

    M(θ₂) θ̈ + c(θ₂, θ̇) + g(θ, a) = u − ∂U/∂θ − b θ̇                                           (19')

with the inertia of a planar 2R chain (linear in its base parameters p)::

    M₁₁ = p₁ + 2 (p₂ cos θ₂ − p₃ sin θ₂),   M₁₂ = p₄ + p₂ cos θ₂ − p₃ sin θ₂,   M₂₂ = p₅,
    c = [h (2 θ̇₁ θ̇₂ + θ̇₂²), −h θ̇₁²],      h = ∂M₁₂/∂θ₂ = −p₂ sin θ₂ − p₃ cos θ₂,

the field term of the links' first mass moments w₁, w₂ (Σ mᵢ comᵢ = R(θ₁) w₁ + R(θ₁+θ₂) w₂) in the
hip's frame, a = g⃗ − ẍ_hip (gravity less the hip's acceleration: zero in flight)::

    g₁ = −a · (R′(θ₁) w₁ + R′(θ₁+θ₂) w₂),   g₂ = −a · R′(θ₁+θ₂) w₂,

the springs of eq. (10) on the leg's polar coordinates (β, r) (the pair's feet line is parallel to the trunk
when both legs of a swinging pair share their polar path, so α = β): U = ½ k_α β² + ½ k_r (r − r₀)², and the
joints' viscous friction b.  ``u`` is the motor torque.  The base parameters are identified from the robot's
Pinocchio model (mass matrix and gravity at sampled configurations, least squares: exact for a planar chain,
the residual is returned and tested), so any two-link leg of a description is covered, offset centres of mass
and rotor inertia included.

The leg's polar coordinates are β = θ₁ + γ(θ₂), r = ρ(θ₂) with ρ² = l₁² + l₂² + 2 l₁ l₂ cos θ₂ and
γ = atan2(l₂ sin θ₂, l₁ + l₂ cos θ₂); a polar path (β, r)(t) with its first two derivatives maps to θ, θ̇, θ̈
in closed form (:meth:`LegDynamics.joints_from_polar`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    from ...robot.model import RobotModel

__all__ = ["JointPath", "LegDynamics", "LegInverseDynamics"]

Array = NDArray[np.float64]


class JointPath(NamedTuple):
    """Joint angles, rates and accelerations of one leg along a path (each (N, 2): hip, knee)."""

    q: Array  # [rad]
    qd: Array  # [rad/s]
    qdd: Array  # [rad/s²]


class LegInverseDynamics(NamedTuple):
    """The torques along a path (each (N, 2): hip, knee) [N m].

    Attributes:
        motor: u, the motor torque that makes the leg follow the path (eq. 19').
        spring: −∂U/∂θ, the springs' torque.
        friction: −b θ̇.
        net: M θ̈ + c + g = motor + spring + friction (what the joint passes on to the trunk, reversed).
    """

    motor: Array
    spring: Array
    friction: Array
    net: Array


def _rot(theta: Array, w: Array) -> Array:
    """R(θ) w for θ (N,) and w (2,) → (N, 2) (counter-clockwise in (x, z))."""
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([c * w[0] - s * w[1], s * w[0] + c * w[1]], axis=-1)


def _rot_d(theta: Array, w: Array) -> Array:
    """R′(θ) w = R(θ) S w, S the quarter turn."""
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([-s * w[0] - c * w[1], c * w[0] - s * w[1]], axis=-1)


@dataclass(frozen=True)
class LegDynamics:
    """One swing leg: geometry, base inertial parameters, springs and joint friction (see the module docstring).

    Attributes:
        l1, l2: Thigh and shank lengths [m].
        knee_sign: +1 knee bent backwards (θ₂ > 0, the front legs), −1 forwards (the hind legs).
        p: Inertia base parameters p₁…p₅ [kg m²] (M₁₁ = p₁ + 2(p₂ cos θ₂ − p₃ sin θ₂), ...).
        w1, w2: First mass moments of the chain in the thigh's and the shank's frames [kg m] (2,).
        mass: The leg's mass [kg].
        k_alpha, k_r, r0: The springs of eq. (10) [N m/rad], [N/m], [m].
        friction: Viscous joint friction b [N m s/rad].
    """

    l1: float  # [m]
    l2: float  # [m]
    knee_sign: float
    p: tuple[float, float, float, float, float]  # [kg m²]
    w1: tuple[float, float]  # [kg m]
    w2: tuple[float, float]  # [kg m]
    mass: float  # [kg]
    k_alpha: float  # [N m/rad]
    k_r: float  # [N/m]
    r0: float  # [m]
    friction: float = 0.0  # [N m s/rad]

    def __post_init__(self) -> None:
        for name in ("l1", "l2", "mass"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"LegDynamics.{name} must be finite and > 0, got {v!r}")
        if self.knee_sign not in (1.0, -1.0):
            raise ParameterError(f"LegDynamics.knee_sign must be +1 or -1, got {self.knee_sign!r}")
        for name in ("k_alpha", "k_r", "r0", "friction"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"LegDynamics.{name} must be finite and >= 0, got {v!r}")

    # ------------------------------------------------------------------ identification
    @classmethod
    def of(cls, robot: RobotModel, leg: str, k_alpha: float, k_r: float, r0: float, friction: float = 0.0,
           samples: int = 24, seed: int = 0) -> tuple[LegDynamics, float]:
        """Identify ``leg``'s base parameters from the Pinocchio model of ``robot`` (trunk level and at rest).

        The leg's 2 × 2 block of M(q) and its gravity torques at ``samples`` random configurations are fitted
        by least squares (the chain's dynamics are linear in p, w₁, w₂).

        Returns:
            ``(dynamics, residual)``: the leg and the largest absolute fit error of M [kg m²] and of the gravity
            torques [N m] (≈ 1e-15 for a planar two-link chain; larger means the leg is not one).
        """
        desc = robot.desc
        if leg not in robot.legs:
            raise ParameterError(f"unknown leg {leg!r}; legs are {list(robot.legs)}")
        pl = robot.legs[leg]
        l1, l2 = pl.lengths
        sigma = float(pl.sigma)
        i = list(desc.joint_names).index(desc.legs[leg].hip)
        rng = np.random.default_rng(seed)
        q = np.concatenate([[0.0, 1.0, 0.0], np.array(desc.q_fix_joints(), dtype=np.float64)])
        rows_m, rhs_m, rows_g, rhs_g = [], [], [], []
        gvec = np.array([0.0, -float(robot.gravity_acc)])
        for _ in range(samples):
            th = rng.uniform(-math.pi, math.pi, 2)
            q[3 + i:5 + i] = sigma * th
            M = robot.mass_matrix(q)[3 + i:5 + i, 3 + i:5 + i]  # σ² = 1: the same in both conventions
            G = sigma * robot.gravity(q)[3 + i:5 + i]
            c2, s2 = math.cos(th[1]), math.sin(th[1])
            rows_m += [[1, 2 * c2, -2 * s2, 0, 0], [0, c2, -s2, 1, 0], [0, 0, 0, 0, 1]]
            rhs_m += [M[0, 0], M[0, 1], M[1, 1]]
            # g = −a·(R′(θ₁)w₁ + R′(θ₁₂)w₂), a = gravity: linear in (w₁, w₂)
            e = np.eye(2)
            r1 = [-gvec @ _rot_d(np.array([th[0]]), e[k])[0] for k in range(2)]
            r12 = [-gvec @ _rot_d(np.array([th[0] + th[1]]), e[k])[0] for k in range(2)]
            rows_g += [r1 + r12, [0.0, 0.0] + r12]
            rhs_g += [G[0], G[1]]
        Am, bm = np.array(rows_m, dtype=np.float64), np.array(rhs_m)
        Ag, bg = np.array(rows_g, dtype=np.float64), np.array(rhs_g)
        p, *_ = np.linalg.lstsq(Am, bm, rcond=None)
        w, *_ = np.linalg.lstsq(Ag, bg, rcond=None)
        resid = max(float(np.max(np.abs(Am @ p - bm))), float(np.max(np.abs(Ag @ w - bg))))
        knee = -1.0 if pl.knee_forward else 1.0
        mass = float(sum(robot.model.inertias[j].mass for j in _leg_bodies(robot, leg)))
        dyn = cls(l1=float(l1), l2=float(l2), knee_sign=knee, p=tuple(float(x) for x in p),  # type: ignore[arg-type]
                  w1=(float(w[0]), float(w[1])), w2=(float(w[2]), float(w[3])), mass=mass,
                  k_alpha=float(k_alpha), k_r=float(k_r), r0=float(r0), friction=float(friction))
        return dyn, resid

    # ------------------------------------------------------------------ kinematics
    def polar(self, q: ArrayLike) -> tuple[Array, Array]:
        """(β, r) of joint angles q (..., 2)."""
        qa = np.asarray(q, dtype=np.float64)
        t2 = qa[..., 1]
        g = np.arctan2(self.l2 * np.sin(t2), self.l1 + self.l2 * np.cos(t2))
        return qa[..., 0] + g, np.sqrt(self.l1**2 + self.l2**2 + 2 * self.l1 * self.l2 * np.cos(t2))

    def joints_from_polar(self, beta: ArrayLike, r: ArrayLike, beta_d: ArrayLike, r_d: ArrayLike,
                          beta_dd: ArrayLike, r_dd: ArrayLike) -> JointPath:
        """θ, θ̇, θ̈ (N, 2) of a polar path (β, r) and its first two time derivatives (closed form).

        Raises:
            ParameterError: a length outside the leg's reach (|l₁ − l₂|, l₁ + l₂) (open: the knee is singular there).
        """
        b, r = np.asarray(beta, dtype=np.float64), np.asarray(r, dtype=np.float64)
        bd, rd = np.asarray(beta_d, dtype=np.float64), np.asarray(r_d, dtype=np.float64)
        bdd, rdd = np.asarray(beta_dd, dtype=np.float64), np.asarray(r_dd, dtype=np.float64)
        l1, l2 = self.l1, self.l2
        if np.any(r <= abs(l1 - l2)) or np.any(r >= l1 + l2):
            bad = r[(r <= abs(l1 - l2)) | (r >= l1 + l2)][0]
            raise ParameterError(f"leg length {bad:.4g} m outside the reach ({abs(l1 - l2):.4g}, {l1 + l2:.4g}) m")
        c2 = (r * r - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        t2 = self.knee_sign * np.arccos(np.clip(c2, -1.0, 1.0))
        s2, cc = np.sin(t2), np.cos(t2)
        rho_p = -l1 * l2 * s2 / r  # dρ/dθ₂
        rho_pp = -l1 * l2 * cc / r - rho_p**2 / r
        num = l2 * (l2 + l1 * cc)
        g_p = num / (r * r)  # dγ/dθ₂
        g_pp = (-l1 * l2 * s2 * r * r - num * 2 * r * rho_p) / r**4
        t2d = rd / rho_p
        t2dd = (rdd - rho_pp * t2d**2) / rho_p
        t1 = b - np.arctan2(l2 * s2, l1 + l2 * cc)
        t1d = bd - g_p * t2d
        t1dd = bdd - g_pp * t2d**2 - g_p * t2dd
        return JointPath(np.stack([t1, t2], -1), np.stack([t1d, t2d], -1), np.stack([t1dd, t2dd], -1))

    # ------------------------------------------------------------------ dynamics
    def mass_moments(self, q: Array) -> Array:
        """Σ mᵢ comᵢ of the leg in the hip's frame (N, 2) [kg m]."""
        w1, w2 = np.array(self.w1), np.array(self.w2)
        return _rot(q[:, 0], w1) + _rot(q[:, 0] + q[:, 1], w2)

    def inverse_dynamics(self, path: JointPath, field: ArrayLike, spring: Array | None = None) -> LegInverseDynamics:
        """Torques along ``path`` with the field a = g⃗ − ẍ_hip (N, 2) [m/s²] (see the module docstring).

        ``spring``: the springs' torque on the leg (N, 2) [N m] when it is not the leg's own eq. (10) (the robot's
        closed-chain pair potential couples the two legs of a pair through their feet line)."""
        q, qd, qdd = path
        a = np.broadcast_to(np.asarray(field, dtype=np.float64), q.shape)
        p1, p2, p3, p4, p5 = self.p
        c2, s2 = np.cos(q[:, 1]), np.sin(q[:, 1])
        m11 = p1 + 2 * (p2 * c2 - p3 * s2)
        m12 = p4 + p2 * c2 - p3 * s2
        h = -p2 * s2 - p3 * c2
        w1, w2 = np.array(self.w1), np.array(self.w2)
        d1 = _rot_d(q[:, 0], w1)
        d12 = _rot_d(q[:, 0] + q[:, 1], w2)
        g2 = -np.sum(a * d12, axis=1)
        g1 = -np.sum(a * d1, axis=1) + g2
        net = np.stack([m11 * qdd[:, 0] + m12 * qdd[:, 1] + h * (2 * qd[:, 0] * qd[:, 1] + qd[:, 1] ** 2) + g1,
                        m12 * qdd[:, 0] + p5 * qdd[:, 1] - h * qd[:, 0] ** 2 + g2], axis=-1)
        spring = -self.spring_gradient(q) if spring is None else np.asarray(spring, dtype=np.float64)
        friction = -self.friction * qd
        return LegInverseDynamics(net - spring - friction, spring, friction, net)

    def spring_gradient(self, q: Array) -> Array:
        """∂U/∂θ (N, 2) [N m] of U = ½ k_α β² + ½ k_r (r − r₀)² (eq. 10 on one leg)."""
        l1, l2 = self.l1, self.l2
        beta, r = self.polar(q)
        s2, c2 = np.sin(q[:, 1]), np.cos(q[:, 1])
        rho_p = -l1 * l2 * s2 / r
        g_p = l2 * (l2 + l1 * c2) / (r * r)
        f_b = self.k_alpha * beta
        f_r = self.k_r * (r - self.r0)
        return np.stack([f_b, f_b * g_p + f_r * rho_p], axis=-1)

    def hip_force(self, path: JointPath, field: ArrayLike) -> Array:
        """The force the hip applies on the leg (N, 2) [N]: m ẍ_com − m a (the leg's momentum balance)."""
        q, qd, qdd = path
        w1, w2 = np.array(self.w1), np.array(self.w2)
        t12, t12d, t12dd = q[:, 0] + q[:, 1], qd[:, 0] + qd[:, 1], qdd[:, 0] + qdd[:, 1]
        acc = (qdd[:, :1] * _rot_d(q[:, 0], w1) - qd[:, :1] ** 2 * _rot(q[:, 0], w1)
               + t12dd[:, None] * _rot_d(t12, w2) - t12d[:, None] ** 2 * _rot(t12, w2))
        return acc - self.mass * np.broadcast_to(np.asarray(field, dtype=np.float64), q.shape)


def _leg_bodies(robot: RobotModel, leg: str) -> list[int]:
    """Pinocchio joint ids whose bodies belong to ``leg`` (its hip and knee joints)."""
    d = robot.desc.legs[leg]
    return [robot.model.getJointId(d.hip), robot.model.getJointId(d.knee)]
