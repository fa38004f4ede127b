"""Parameters of the reduced-order sagittal model (paper Table I), their validation, and their derivation
from a robot description (:meth:`SagittalParams.from_robot`, :class:`SagittalGeometry`, :class:`LegWorkspace`).

A robot gives the reduced model its *geometry* — trunk mass and pitch inertia (with what the legs add,
§VI-A), the shoulder half-distance a, the legs' reachable polar coordinates — through Pinocchio; the spring
constants k_α, k_r, r0 of eq. (10) are a design choice (:mod:`wbc_modes.design.search`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from typing import Any, Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ParameterError

__all__ = ["GRAVITY", "LegWorkspace", "SagittalGeometry", "SagittalParams"]


class LegLike(Protocol):
    """What :meth:`LegWorkspace.from_legs` reads of a leg (:class:`~wbc_modes.robot.kinematics.PlanarLeg` has
    it); a protocol, so that the parameters do not import the kinematics that import them."""

    name: str
    lengths: tuple[float, float]
    u1: Any
    u2: Any
    sigma: float
    knee_forward: bool


class RobotLike(Protocol):
    """What the ``from_robot`` constructors read of a robot model (:class:`~wbc_modes.robot.model.RobotModel`
    has it); a protocol, so that the parameters do not import the Pinocchio model that imports them."""

    model: Any
    desc: Any
    legs: Any
    kinematics: Any
    nv: int
    hip_offset: float
    gravity_acc: float

    def mass_matrix(self, q: ArrayLike) -> NDArray[np.float64]: ...

    def lumped_trunk_inertia(self, q_joints: ArrayLike | None = None) -> Any: ...

    def sagittal_params(self, *args: Any, **kwargs: Any) -> Any: ...

#: How the legs' inertia is lumped into the trunk: "paper" (§VI-A: hips locked, shanks neglected) or
#: "whole" (every link locked at the given joint angles).
Lumping = Literal["paper", "whole"]

GRAVITY = 9.81  # [m/s^2]


@dataclass(frozen=True)
class SagittalParams:
    """Reduced-order model parameters (paper Table I).

    Attributes:
        m: Trunk mass [kg] (the legs are massless, condition C1).
        I_b: Trunk pitch inertia about the CoM [kg m^2].
        k_alpha: Torsional stiffness of each leg's angular spring [N m/rad] (eq. 10).
        k_r: Radial stiffness of each leg's length spring [N/m] (eq. 10).
        a: Half distance between the hips, CoM to shoulder [m].
        r0: Rest length of the radial springs [m].
        g: Gravity acceleration [m/s^2].

    Construction validates every value (finite, positive) and that the potential yields a
    stable upright equilibrium (paper §III-C: "the spring forces must be sufficiently strong").
    """

    m: float
    I_b: float
    k_alpha: float
    k_r: float
    a: float
    r0: float
    g: float = GRAVITY

    @classmethod
    def paper(cls) -> SagittalParams:
        """Table I: m = 4.3 kg, I_b = 0.1 kg m^2, k_α = 10 N m/rad, k_r = 650 N/m, a = 16.5 cm, r0 = 21 cm."""
        return cls(m=4.3, I_b=0.1, k_alpha=10.0, k_r=650.0, a=0.165, r0=0.21)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise ParameterError(f"SagittalParams.{f.name} must be a real number, got {value!r}") from None
            if not math.isfinite(v) or v <= 0.0:
                raise ParameterError(f"SagittalParams.{f.name} must be finite and > 0, got {value!r}")
            object.__setattr__(self, f.name, v)
        # Upright equilibrium (x = φ = 0): m g = 2 k_r (r0 - z)  ->  z_eq = r0 - m g / (2 k_r).
        weight = self.m * self.g
        if 2.0 * self.k_r * self.r0 <= weight:
            raise ParameterError(
                "no upright equilibrium with 0 < r < r0: the radial springs carry at most "
                f"2 k_r r0 = {2 * self.k_r * self.r0:.4g} N < m g = {weight:.4g} N "
                f"(short by {weight - 2 * self.k_r * self.r0:.4g} N); increase k_r or r0"
            )
        z = self.z_eq
        # Linear stiffnesses at the equilibrium (see ReducedModel.linearize): K_zz = 2 k_r,
        # K_φφ = 2 k_r a^2, K_xx = 2 k_α / z^2 - 2 k_r (r0 - z) / z.  Only K_xx can turn negative.
        k_xx = self.stiffness_xx
        if k_xx <= 0.0:
            need = 0.5 * weight * z
            raise ParameterError(
                "the upright equilibrium is unstable in x (negative stiffness of the swing mode): "
                f"K_xx = 2 k_alpha / z_eq^2 - 2 k_r (r0 - z_eq) / z_eq = {k_xx:.4g} N/m; "
                f"k_alpha = {self.k_alpha:.4g} N m/rad must exceed m g z_eq / 2 = {need:.4g} N m/rad "
                f"(short by {need - self.k_alpha:.4g})"
            )

    @property
    def z_eq(self) -> float:
        """Height of the upright equilibrium [m] (paper: 17.76 cm for Table I)."""
        return self.r0 - self.m * self.g / (2.0 * self.k_r)

    @property
    def stiffness_xx(self) -> float:
        """Linear stiffness of the horizontal (swing) direction at the equilibrium [N/m]."""
        z = self.z_eq
        return 2.0 * self.k_alpha / z**2 - 2.0 * self.k_r * (self.r0 - z) / z

    def as_dict(self) -> dict[str, float]:
        """The parameters as a plain dict (for saving next to computed results)."""
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_robot(cls, robot: RobotLike, k_alpha: float | None = None, k_r: float | None = None,
                   r0: float | None = None, *, pairs_in_stance: int = 1, q_joints: ArrayLike | None = None,
                   lump: Lumping = "paper") -> SagittalParams:
        """Reduced-model parameters of a robot: its geometry (:meth:`SagittalGeometry.from_robot`) and springs.

        Args:
            robot: The Pinocchio model of a description (``RobotModel(robots.load(...))``).
            k_alpha: Torsional stiffness of one copy of U_k [N m/rad] (default: the description's).
            k_r: Radial stiffness [N/m] (default: the description's).
            r0: Rest length [m] (default: the description's).
            pairs_in_stance: 1 (trot: one diagonal pair carries the trunk) or 2 (pronk: both pairs in parallel,
                the trunk sees ``2 k_α, 2 k_r``, §VI-A).
            q_joints: Joint angles (8,) at which the legs are locked for the inertia (default: straight).
            lump: ``"paper"`` (§VI-A, equals ``robot.sagittal_params``) or ``"whole"``.

        Raises:
            ParameterError: bad arguments, or springs without a stable upright equilibrium.
        """
        if pairs_in_stance not in (1, 2) or isinstance(pairs_in_stance, bool):
            raise ParameterError(f"pairs_in_stance must be 1 (trot) or 2 (pronk), got {pairs_in_stance!r}")
        s = robot.desc.springs
        geom = SagittalGeometry.from_robot(robot, q_joints=q_joints, lump=lump)
        n = float(pairs_in_stance)
        return geom.params(n * float(s["k_alpha"] if k_alpha is None else k_alpha),
                           n * float(s["k_r"] if k_r is None else k_r), float(s["r0"] if r0 is None else r0))


@dataclass(frozen=True)
class LegWorkspace:
    """Polar coordinates (α, r) of eq. (5) that every leg can reach within its joint limits.

    A box ``r_min <= r <= r_max``, ``alpha_min <= α <= alpha_max`` (α relative to the trunk's downward axis,
    which is the ground normal on the swing mode where φ = 0): the r range is exact for each leg's knee
    branch; the α range is the part reachable at *every* r of that range, intersected over the legs
    (conservative).  Build it with :meth:`from_robot` or :meth:`from_legs`.

    Attributes:
        r_min: Shortest reachable leg length [m] (knee folded to its limit).
        r_max: Longest reachable leg length [m] (knee stretched to its limit).
        alpha_min: Most backward leg angle reachable at every r [rad].
        alpha_max: Most forward leg angle reachable at every r [rad].
    """

    r_min: float
    r_max: float
    alpha_min: float
    alpha_max: float

    def __post_init__(self) -> None:
        for f in fields(self):
            v = float(getattr(self, f.name))
            if not math.isfinite(v):
                raise ParameterError(f"LegWorkspace.{f.name} must be finite, got {getattr(self, f.name)!r}")
            object.__setattr__(self, f.name, v)
        if not 0.0 <= self.r_min < self.r_max:
            raise ParameterError(f"LegWorkspace needs 0 <= r_min < r_max, got [{self.r_min}, {self.r_max}] m")
        if not self.alpha_min < self.alpha_max:
            raise ParameterError(f"LegWorkspace needs alpha_min < alpha_max, got [{self.alpha_min}, "
                                 f"{self.alpha_max}] rad (no leg angle is reachable at every length)")

    def contains(self, alpha: ArrayLike, r: ArrayLike) -> NDArray[np.bool_]:
        """True where (α [rad], r [m]) lies in the box (broadcasts)."""
        a, rr = np.asarray(alpha, dtype=float), np.asarray(r, dtype=float)
        return (rr >= self.r_min) & (rr <= self.r_max) & (a >= self.alpha_min) & (a <= self.alpha_max)

    @classmethod
    def from_legs(cls, legs: Iterable[LegLike], limits: Mapping[str, tuple[tuple[float, float], tuple[float, float]]],
                  n: int = 721) -> LegWorkspace:
        """The box from the legs' kinematics (lengths, σ, knee branch) and joint limits.

        Per leg, the knee's relative angle is ``γ = (θ_u2 - θ_u1) + σ q_knee`` (θ_u: a link's angle from
        straight down at q = 0), restricted to the IK branch (γ <= 0 for a forward knee), so
        ``r = sqrt(l1² + l2² + 2 l1 l2 cos γ)`` and the foot's angle is
        ``β = θ_u1 + σ q_hip + atan2(l2 sin γ, l1 + l2 cos γ)``.

        Args:
            legs: :class:`~wbc_modes.robot.kinematics.PlanarLeg` of each leg.
            limits: Leg name -> ((hip_lo, hip_hi), (knee_lo, knee_hi)) [rad].
            n: Samples of the knee range.

        Raises:
            ParameterError: a leg without limits, or limits with an empty reachable set.
        """
        r_lo, r_hi, a_lo, a_hi = 0.0, math.inf, -math.pi, math.pi
        for leg in legs:
            if leg.name not in limits:
                raise ParameterError(f"no joint limits for leg {leg.name!r}; have {sorted(limits)}")
            (h_lo, h_hi), (k_lo, k_hi) = limits[leg.name]
            l1, l2 = leg.lengths
            t1 = math.atan2(leg.u1[0], -leg.u1[1])
            t2 = math.atan2(leg.u2[0], -leg.u2[1])
            g_a, g_b = sorted(((t2 - t1) + leg.sigma * k_lo, (t2 - t1) + leg.sigma * k_hi))
            b_lo, b_hi = (-math.pi, 0.0) if leg.knee_forward else (0.0, math.pi)
            g_a, g_b = max(g_a, b_lo), min(g_b, b_hi)
            if g_a > g_b:
                raise ParameterError(f"leg {leg.name}: the knee limits {k_lo, k_hi} exclude its IK branch")
            gam = np.linspace(g_a, g_b, n)
            r = np.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * np.cos(gam))
            psi = np.arctan2(l2 * np.sin(gam), l1 + l2 * np.cos(gam))
            r_lo, r_hi = max(r_lo, float(r.min())), min(r_hi, float(r.max()))
            if h_hi - h_lo < 2.0 * math.pi:  # else the hip turns all the way round: every angle
                th_a, th_b = sorted((t1 + leg.sigma * h_lo, t1 + leg.sigma * h_hi))
                a_lo, a_hi = max(a_lo, th_a + float(psi.max())), min(a_hi, th_b + float(psi.min()))
        return cls(r_lo, r_hi, a_lo, a_hi)

    @classmethod
    def from_robot(cls, robot: RobotLike) -> LegWorkspace:
        """The box of a robot: leg kinematics measured on its URDF, joint limits from its Pinocchio model."""
        mdl = robot.model
        limits = {}
        for name in robot.desc.leg_names:
            pair = []
            for j in robot.desc.legs[name].joints:
                iq = mdl.joints[mdl.getJointId(j)].idx_q
                pair.append((float(mdl.lowerPositionLimit[iq]), float(mdl.upperPositionLimit[iq])))
            limits[name] = (pair[0], pair[1])
        return cls.from_legs(robot.legs.values(), limits)


@dataclass(frozen=True)
class SagittalGeometry:
    """What a robot fixes of the reduced model (everything but the springs of eq. 10).

    Attributes:
        m: Trunk mass with what the legs add [kg].
        I_b: Pitch inertia about that CoM [kg m^2].
        a: Half distance between the hips [m].
        workspace: The legs' reachable (α, r).
        g: Gravity [m/s^2].
        com_offset: CoM of the lumped body in the trunk frame (x, z) [m] (the reduced model puts it on the
            hip line; a non-zero offset is a modelling error of C1/C3, reported, not used).
    """

    m: float
    I_b: float
    a: float
    workspace: LegWorkspace
    g: float = GRAVITY
    com_offset: tuple[float, float] = (0.0, 0.0)

    def params(self, k_alpha: float, k_r: float, r0: float) -> SagittalParams:
        """SagittalParams with these springs (validated: raises ParameterError without stable equilibrium)."""
        return SagittalParams(m=self.m, I_b=self.I_b, k_alpha=k_alpha, k_r=k_r, a=self.a, r0=r0, g=self.g)

    def stability_ratios(self, k_alpha: float, k_r: float, r0: float) -> tuple[float, float]:
        """The two conditions of a stable upright equilibrium (§III-C) as ratios that must exceed 1.

        Returns:
            ``(2 k_r r0 / (m g), k_α / (m g z_eq / 2))``: the radial springs carry the weight with 0 < r < r0,
            and the swing stiffness K_xx is positive (see :class:`SagittalParams`); the second is
            ``-inf`` when z_eq <= 0.
        """
        w = self.m * self.g
        z = r0 - w / (2.0 * k_r)
        return 2.0 * k_r * r0 / w, (k_alpha / (0.5 * w * z) if z > 0.0 else -math.inf)

    def as_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return {"m": self.m, "I_b": self.I_b, "a": self.a, "g": self.g, "com_offset": list(self.com_offset),
                "workspace": {f.name: getattr(self.workspace, f.name) for f in fields(self.workspace)}}

    @classmethod
    def from_robot(cls, robot: RobotLike, *, q_joints: ArrayLike | None = None,
                   lump: Lumping = "paper") -> SagittalGeometry:
        """The reduced model's geometry of a robot, through Pinocchio (§VI-A).

        Args:
            robot: The robot's :class:`~wbc_modes.robot.model.RobotModel`.
            q_joints: Joint angles (8,) at which the legs are locked (default: zeros, legs straight down).
            lump: ``"paper"``: trunk + shoulders + thighs, hips locked, shanks neglected (§VI-A; the paper gets
                M_b ≈ diag(4.3, 4.3, 0.1)); same numbers as ``robot.lumped_trunk_inertia``.  ``"whole"``: every
                link locked, from the planar-base block of the CRBA mass matrix, I_b about the total CoM.

        Raises:
            ParameterError: unknown ``lump`` or a bad ``q_joints``.
        """
        if lump == "paper":
            li = robot.lumped_trunk_inertia(q_joints)
            m, I_b, com = li.mass, li.I_yy, (float(li.com[0]), float(li.com[1]))
        elif lump == "whole":
            qj = np.zeros(robot.nv - 3) if q_joints is None else np.asarray(q_joints, dtype=float)
            if qj.shape != (robot.nv - 3,):
                raise ParameterError(f"q_joints must have shape ({robot.nv - 3},), got {qj.shape}")
            M = robot.mass_matrix(np.concatenate([np.zeros(3), qj]))
            m = float(M[0, 0])
            # base block (φ about -y, so a point c moves with φ̇ (-c_z, c_x)): M_xφ = -m c_z, M_zφ = m c_x,
            # and I_φφ about the trunk origin = I_com + m |c|²
            I_b = float(M[2, 2] - (M[0, 2] ** 2 + M[1, 2] ** 2) / m)
            com = (float(M[1, 2] / m), float(-M[0, 2] / m))
        else:
            raise ParameterError(f"lump must be 'paper' or 'whole', got {lump!r}")
        return cls(m=m, I_b=I_b, a=robot.hip_offset, workspace=LegWorkspace.from_robot(robot),
                   g=robot.gravity_acc, com_offset=com)
