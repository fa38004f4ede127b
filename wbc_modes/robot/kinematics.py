"""Planar two-link leg kinematics: the single source for the springs, the robot model and the controllers.

Two descriptions of the same sagittal leg (x forward, z up, trunk frame):

* :class:`PlanarLeg` — the general leg measured on a URDF by :func:`planar_legs`:
  ``foot = hip + R(σ q_hip) u1 + R(σ (q_hip + q_knee)) u2`` with R a counter-clockwise rotation in (x, z)
  and σ = ±1 the joint-axis sign (Solo's joints rotate about +y: σ = -1).
* the vectorised *straight-leg* functions :func:`leg_fk`, :func:`leg_polar`, :func:`leg_ik` and their
  all-legs forms :func:`legs_fk`, :func:`legs_polar`, :func:`legs_kinematics` (joint vector ``[hip₀,
  knee₀, hip₁, knee₁, ...]``, e.g. the 8 joints of ``desc.joint_names``) — the design of the elastic
  quadruped (u1 = (0, -l₁), u2 = (0, -l₂), σ = +1): the foot relative to the hip is

      f = l₁ (sin θ₁, -cos θ₁) + l₂ (sin(θ₁+θ₂), -cos(θ₁+θ₂)).

  For a σ = -1 leg of the same design pass ``σ q``.

A leg's polar coordinates in the trunk frame are β = atan2(f_x, -f_z), the angle of the foot from the
trunk's downward axis (β > 0: foot ahead of the hip), and r = |f|; eq. (5)'s α relative to flat ground is
β + φ for trunk pitch φ (the springs measure it from the line through both feet, eq. (10)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._compiled import F1, F, kernel
from ..errors import ParameterError, RobotDescriptionError

if TYPE_CHECKING:  # pragma: no cover
    from .description import RobotDescription

__all__ = [
    "LegsKinematics",
    "PlanarLeg",
    "leg_fk",
    "leg_ik",
    "leg_jacobian",
    "leg_polar",
    "leg_polar_jacobian",
    "legs_fk",
    "legs_jacobian",
    "legs_kinematics",
    "legs_polar",
    "legs_polar_jacobian",
    "pair_configuration",
    "pair_polar",
    "planar_legs",
    "polar_jacobian",
]

Array = NDArray[np.float64]


# ---------------------------------------------------------------------- general leg (URDF-measured)
def _rot(theta: Array) -> tuple[Array, Array]:
    return np.cos(theta), np.sin(theta)


def _apply(c: Array, s: Array, u: Array) -> tuple[Array, Array]:
    """R(θ) u for a counter-clockwise rotation in the (x, z) plane (x right, z up)."""
    return c * u[0] - s * u[1], s * u[0] + c * u[1]


def polar_jacobian(foot_rel: ArrayLike, J: ArrayLike) -> Array:
    """∂(β, r)/∂q (..., 2, 2) from the foot relative to the hip ``foot_rel`` (..., 2) [m] and ``J = ∂foot/∂q``.

    ``β = atan2(f_x, -f_z)``, ``r = |f|``:  ``∂β/∂f = (-f_z, f_x) / r²``, ``∂r/∂f = (f_x, f_z) / r``.
    """
    f = np.asarray(foot_rel, dtype=np.float64)
    JJ = np.asarray(J, dtype=np.float64)
    fx, fz = f[..., 0], f[..., 1]
    r2 = fx * fx + fz * fz
    r = np.sqrt(r2)
    out = np.empty(np.broadcast_shapes(f.shape[:-1], JJ.shape[:-2]) + (2, 2))
    out[..., 0, :] = (-fz / r2)[..., None] * JJ[..., 0, :] + (fx / r2)[..., None] * JJ[..., 1, :]
    out[..., 1, :] = (fx / r)[..., None] * JJ[..., 0, :] + (fz / r)[..., None] * JJ[..., 1, :]
    return out


@dataclass(frozen=True)
class PlanarLeg:
    """Sagittal kinematics of one 2-link leg in the trunk frame.

    ``foot = hip + R(σ q_hip) u1 + R(σ (q_hip + q_knee)) u2`` with R a counter-clockwise rotation in
    (x, z); σ = +1 when the joint axes are -y (counter-clockwise positive), -1 for +y axes (Solo).

    Attributes:
        name: Leg name.
        hip: Hip position in the trunk frame (x, z) [m].
        u1: Hip-to-knee vector at q = 0 (x, z) [m].
        u2: Knee-to-foot vector at q = 0 (x, z) [m].
        sigma: +1 / -1, see above.
        knee_forward: True if the knee points forward (the IK branch).
    """

    name: str
    hip: tuple[float, float]
    u1: tuple[float, float]
    u2: tuple[float, float]
    sigma: float
    knee_forward: bool

    @property
    def lengths(self) -> tuple[float, float]:
        """(thigh, shank) lengths [m]."""
        return math.hypot(*self.u1), math.hypot(*self.u2)

    def foot(self, q: ArrayLike) -> Array:
        """Foot position in the trunk frame (..., 2) [m] for ``q = [hip, knee]`` (no Jacobian: cheaper)."""
        qq = np.asarray(q, dtype=float)
        s = self.sigma
        c1, s1 = _rot(s * qq[..., 0])
        c12, s12 = _rot(s * (qq[..., 0] + qq[..., 1]))
        a1x, a1z = _apply(c1, s1, np.asarray(self.u1))
        a2x, a2z = _apply(c12, s12, np.asarray(self.u2))
        return np.stack([self.hip[0] + a1x + a2x, self.hip[1] + a1z + a2z], axis=-1)

    def knee(self, q: ArrayLike) -> Array:
        """Knee position in the trunk frame (..., 2) [m] for ``q = [hip, knee]``: ``hip + R(σ q_hip) u1``."""
        qq = np.asarray(q, dtype=float)
        c1, s1 = _rot(self.sigma * qq[..., 0])
        a1x, a1z = _apply(c1, s1, np.asarray(self.u1))
        return np.stack([self.hip[0] + a1x, self.hip[1] + a1z], axis=-1)

    def fk(self, q: ArrayLike) -> tuple[Array, Array]:
        """Foot position in the trunk frame and its Jacobian for ``q = [hip, knee]`` (..., 2).

        Returns:
            ``foot`` (..., 2) [m] and ``J = ∂foot/∂q`` (..., 2, 2) [m/rad].
        """
        qq = np.asarray(q, dtype=float)
        s = self.sigma
        u1, u2 = np.asarray(self.u1), np.asarray(self.u2)
        c1, s1 = _rot(s * qq[..., 0])
        c12, s12 = _rot(s * (qq[..., 0] + qq[..., 1]))
        a1x, a1z = _apply(c1, s1, u1)
        a2x, a2z = _apply(c12, s12, u2)
        foot = np.stack([self.hip[0] + a1x + a2x, self.hip[1] + a1z + a2z], axis=-1)
        # d/dθ R u = perp(R u) = (-z, x)
        J = np.empty(qq.shape[:-1] + (2, 2))
        J[..., 0, 0] = -s * (a1z + a2z)
        J[..., 1, 0] = s * (a1x + a2x)
        J[..., 0, 1] = -s * a2z
        J[..., 1, 1] = s * a2x
        return foot, J

    def polar(self, q: ArrayLike) -> tuple[Array, Array]:
        """Trunk-frame polar coordinates (β [rad], r [m]) of the foot relative to the hip (eq. 5 before φ)."""
        f = self.foot(q) - np.asarray(self.hip)
        return np.arctan2(f[..., 0], -f[..., 1]), np.hypot(f[..., 0], f[..., 1])

    def polar_jacobian(self, q: ArrayLike) -> Array:
        """∂(β, r)/∂[q_hip, q_knee] (..., 2, 2) [1, m/rad]."""
        foot, J = self.fk(q)
        return polar_jacobian(foot - np.asarray(self.hip), J)

    def ik(self, foot: ArrayLike) -> Array:
        """Joint angles [hip, knee] (..., 2) [rad] placing the foot at ``foot`` (trunk frame, (..., 2)).

        The branch is the leg's knee direction.  Raises :class:`ParameterError` if out of reach.
        """
        f = np.asarray(foot, dtype=float)
        L1, L2 = self.lengths
        th1 = math.atan2(self.u1[0], -self.u1[1])  # angle of u1 from straight down, counter-clockwise
        th2 = math.atan2(self.u2[0], -self.u2[1])
        dx, dz = f[..., 0] - self.hip[0], f[..., 1] - self.hip[1]
        d2 = dx * dx + dz * dz
        cd = (d2 - L1 * L1 - L2 * L2) / (2 * L1 * L2)
        if np.any(cd > 1 + 1e-12) or np.any(cd < -1 - 1e-12):
            bad = float(np.sqrt(np.max(d2)))
            raise ParameterError(
                f"leg {self.name}: foot out of reach (hip-foot distance up to {bad:.4g} m, reachable "
                f"[{abs(L1 - L2):.4g}, {L1 + L2:.4g}] m)"
            )
        delta = np.arccos(np.clip(cd, -1.0, 1.0))
        if self.knee_forward:  # knee ahead of the hip-foot line: shank turns clockwise from the thigh
            delta = -delta
        gamma = np.arctan2(dx, -dz)
        psi1 = gamma - np.arctan2(L2 * np.sin(delta), L1 + L2 * np.cos(delta))
        q_hip = self.sigma * (psi1 - th1)
        q_knee = self.sigma * (delta - (th2 - th1))
        out = np.stack([q_hip, q_knee], axis=-1)
        return (out + np.pi) % (2 * np.pi) - np.pi


def planar_legs(desc: RobotDescription) -> dict[str, PlanarLeg]:
    """Sagittal leg kinematics of ``desc`` measured on its URDF with Pinocchio at q = 0.

    The hip, knee and foot positions are expressed in the trunk frame (x, z components; the lateral
    offsets do not matter in the plane); σ comes from the hip joint axis (y component).
    """
    return dict(_planar_legs_cached(desc.urdf, desc.trunk_frame,
                                    tuple((n, leg.hip, leg.knee, leg.foot_frame, leg.knee_points)
                                          for n, leg in desc.legs.items())))


@lru_cache(maxsize=8)
def _planar_legs_cached(urdf: str, trunk: str, legs: tuple[tuple[str, str, str, str, str], ...]
                        ) -> tuple[tuple[str, PlanarLeg], ...]:
    import pinocchio as pin

    model = pin.buildModelFromUrdf(urdf)
    data = model.createData()
    q0 = pin.neutral(model)
    pin.forwardKinematics(model, data, q0)
    pin.updateFramePlacements(model, data)
    if not model.existFrame(trunk):
        raise RobotDescriptionError(f"{urdf}: no trunk frame {trunk!r}")
    T_trunk = data.oMf[model.getFrameId(trunk)]
    out = []
    for name, hip, knee, foot, knee_points in legs:
        for j in (hip, knee):
            if not model.existJointName(j):
                raise RobotDescriptionError(f"{urdf}: no joint {j!r} (leg {name})")
        if not model.existFrame(foot):
            raise RobotDescriptionError(f"{urdf}: no foot frame {foot!r} (leg {name})")
        jh, jk = model.getJointId(hip), model.getJointId(knee)
        p_h = T_trunk.actInv(data.oMi[jh]).translation
        p_k = T_trunk.actInv(data.oMi[jk]).translation
        p_f = T_trunk.actInv(data.oMf[model.getFrameId(foot)]).translation
        # joint axis in the trunk frame from the joint's motion subspace (angular part)
        axis = T_trunk.rotation.T @ data.oMi[jh].rotation @ _joint_axis(model, jh)
        if abs(abs(axis[1]) - 1.0) > 1e-9:
            raise RobotDescriptionError(f"{urdf}: hip joint {hip!r} axis {axis} is not along ±y (sagittal)")
        sigma = -float(np.sign(axis[1]))  # axis -y -> counter-clockwise positive -> σ = +1
        out.append((name, PlanarLeg(
            name=name,
            hip=(float(p_h[0]), float(p_h[2])),
            u1=(float(p_k[0] - p_h[0]), float(p_k[2] - p_h[2])),
            u2=(float(p_f[0] - p_k[0]), float(p_f[2] - p_k[2])),
            sigma=sigma,
            knee_forward=(knee_points == "forward"),
        )))
    return tuple(out)


def _joint_axis(model: object, jid: int) -> Array:
    """Rotation axis of a revolute joint in its own frame (from a unit joint velocity)."""
    import pinocchio as pin

    m = model  # type: ignore[assignment]
    data = m.createData()  # type: ignore[attr-defined]
    v = np.zeros(m.nv)  # type: ignore[attr-defined]
    v[m.joints[jid].idx_v] = 1.0  # type: ignore[attr-defined]
    pin.forwardKinematics(m, data, pin.neutral(m), v)
    return np.asarray(data.v[jid].angular, dtype=float)


def pair_polar(hind: PlanarLeg, front: PlanarLeg, q_pair: ArrayLike) -> Array:
    """Polar coordinates p = [α_h, r_h, α_f, r_f] (..., 4) [rad, m, rad, m] of a diagonal pair's legs relative
    to the line through both feet (eq. 5 in the joints ``q_pair = [hind hip, hind knee, front hip, front knee]``).

    ``α_j = -atan2(s_x,j, s_z,j) - β``, ``r_j = |s_j|`` with ``s_j = hip_j - foot_j`` and β the angle of the
    feet line ``foot_F - foot_H`` in the trunk frame; inverse of :func:`pair_configuration`.
    """
    q = np.asarray(q_pair, dtype=float)
    fh, ff = hind.foot(q[..., 0:2]), front.foot(q[..., 2:4])
    sh, sf = np.asarray(hind.hip) - fh, np.asarray(front.hip) - ff
    d = ff - fh
    beta = np.arctan2(d[..., 1], d[..., 0])  # the ground line through both feet, in the trunk frame
    return np.stack([-np.arctan2(sh[..., 0], sh[..., 1]) - beta, np.hypot(sh[..., 0], sh[..., 1]),
                     -np.arctan2(sf[..., 0], sf[..., 1]) - beta, np.hypot(sf[..., 0], sf[..., 1])], axis=-1)


def pair_configuration(hind: PlanarLeg, front: PlanarLeg, p: ArrayLike) -> Array:
    """A diagonal pair's joints [hind hip, hind knee, front hip, front knee] (..., 4) [rad] for the polar
    coordinates p = [α_h, r_h, α_f, r_f] (..., 4) of both legs relative to the line through the feet (eq. 5).

    The pitch follows from the closed chain, ``2 a sin φ = r_f cos α_f - r_h cos α_h`` (feet line
    horizontal); each foot is then placed in the trunk frame and the legs' IK (knee branch) is solved.
    """
    pp = np.asarray(p, dtype=float)
    hh, hf = np.asarray(hind.hip), np.asarray(front.hip)
    span = hf - hh  # hip_f - hip_h in the trunk frame
    L = float(np.hypot(*span))
    tilt = math.atan2(span[1], span[0])
    ah, rh, af, rf = pp[..., 0], pp[..., 1], pp[..., 2], pp[..., 3]
    sin_phi = (rf * np.cos(af) - rh * np.cos(ah)) / L
    if np.any(np.abs(sin_phi) > 1):
        raise ParameterError("polar coordinates p are not reachable by the closed chain (|sin φ| > 1)")
    phi = np.arcsin(sin_phi) - tilt
    c, s = np.cos(-phi), np.sin(-phi)
    q = []
    for hip, al, r in ((hh, ah, rh), (hf, af, rf)):
        sx, sz = -r * np.sin(al), r * np.cos(al)  # hip - foot in the ground frame (eq. 5)
        tx, tz = c * sx - s * sz, s * sx + c * sz  # rotated into the trunk frame
        q.append(np.stack([hip[0] - tx, hip[1] - tz], axis=-1))
    return np.concatenate([hind.ik(q[0]), front.ik(q[1])], axis=-1)


# ---------------------------------------------------------------------- straight legs, vectorised
def leg_fk(q_hip: ArrayLike, q_knee: ArrayLike, l1: float = 0.12, l2: float = 0.12) -> Array:
    """Foot position relative to the hip in the trunk frame, (..., 2) = (x, z) [m] (the legs of eq. 5)."""
    t1 = np.asarray(q_hip, dtype=np.float64)
    t12 = t1 + np.asarray(q_knee, dtype=np.float64)
    return np.stack([l1 * np.sin(t1) + l2 * np.sin(t12), -l1 * np.cos(t1) - l2 * np.cos(t12)], axis=-1)


def leg_polar(q_hip: ArrayLike, q_knee: ArrayLike, l1: float = 0.12, l2: float = 0.12) -> tuple[Array, Array]:
    """Trunk-frame polar coordinates (β [rad], r [m]) of the foot relative to the hip (eq. 5's α, r before
    the pitch is subtracted)."""
    f = leg_fk(q_hip, q_knee, l1, l2)
    return np.arctan2(f[..., 0], -f[..., 1]), np.hypot(f[..., 0], f[..., 1])


def leg_ik(
    beta: ArrayLike, r: ArrayLike, knee_sign: ArrayLike, l1: float = 0.12, l2: float = 0.12
) -> tuple[Array, Array]:
    """Joint angles (θ₁, θ₂) [rad] putting the foot at trunk-frame polar coordinates (β, r).

    Args:
        beta: Leg angle from the trunk's downward axis [rad] (β > 0: foot ahead).
        r: Hip-to-foot distance [m]; clipped to the reachable range [|l₁-l₂|+1e-6, l₁+l₂-1e-6].
        knee_sign: Sign of θ₂: -1 for knees pointing forward (hind legs), +1 backward (front legs).
        l1: Thigh length [m].
        l2: Shank length [m].
    """
    rr = np.clip(np.asarray(r, dtype=np.float64), abs(l1 - l2) + 1e-6, l1 + l2 - 1e-6)
    c2 = (rr**2 - l1**2 - l2**2) / (2 * l1 * l2)
    t2 = np.sign(np.asarray(knee_sign, dtype=np.float64)) * np.arccos(np.clip(c2, -1.0, 1.0))
    # angle of the foot from the thigh direction: atan2(l2 sin θ₂, l1 + l2 cos θ₂)
    t1 = np.asarray(beta, dtype=np.float64) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2))
    return t1, t2


def leg_polar_scalar(t1: float, t2: float, l1: float = 0.12, l2: float = 0.12) -> tuple[float, float]:
    """:func:`leg_polar` of one leg on plain floats (the 1 kHz loop's form: no small-array overhead)."""
    t12 = t1 + t2
    fx = l1 * math.sin(t1) + l2 * math.sin(t12)
    fz = -l1 * math.cos(t1) - l2 * math.cos(t12)
    return math.atan2(fx, -fz), math.hypot(fx, fz)


@kernel(F1, F1, F, F, F1, F1)
def legs_polar_compiled(q_joints: Array, signs: Array, l1: float, l2: float, beta: Array, r: Array) -> None:
    """:func:`leg_polar_scalar` of every leg (pairs of ``signs · q_joints``, (2 n,)) into ``beta``, ``r`` (n,), in
    one compiled call (the same formulas: β to every digit, r to an ulp — the C library's hypot; tested)."""
    for i in range(beta.shape[0]):
        t1, t2 = signs[2 * i] * q_joints[2 * i], signs[2 * i + 1] * q_joints[2 * i + 1]
        t12 = t1 + t2
        fx = l1 * math.sin(t1) + l2 * math.sin(t12)
        fz = -l1 * math.cos(t1) - l2 * math.cos(t12)
        beta[i], r[i] = math.atan2(fx, -fz), math.hypot(fx, fz)


def leg_ik_scalar(beta: float, r: float, knee_sign: float, l1: float = 0.12, l2: float = 0.12) -> tuple[float, float]:
    """:func:`leg_ik` of one leg on plain floats (same clipping of r to the reachable range)."""
    rr = min(max(r, abs(l1 - l2) + 1e-6), l1 + l2 - 1e-6)
    c2 = min(max((rr * rr - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0), 1.0)
    t2 = math.copysign(math.acos(c2), knee_sign) if knee_sign != 0.0 else 0.0
    return beta - math.atan2(l2 * math.sin(t2), l1 + l2 * math.cos(t2)), t2


def leg_jacobian(q_hip: ArrayLike, q_knee: ArrayLike, l1: float = 0.12, l2: float = 0.12) -> Array:
    """∂f/∂[θ₁, θ₂] (..., 2, 2) [m/rad] of :func:`leg_fk`: columns ``perp(f)`` and ``l₂ (cos θ₁₂, sin θ₁₂)``."""
    return _straight(np.asarray(q_hip, dtype=np.float64), np.asarray(q_knee, dtype=np.float64), l1, l2).jacobian


def leg_polar_jacobian(q_hip: ArrayLike, q_knee: ArrayLike, l1: float = 0.12, l2: float = 0.12) -> Array:
    """∂(β, r)/∂[θ₁, θ₂] (..., 2, 2) of :func:`leg_polar` (first row [1, l₂(l₂ + l₁ cos θ₂)/r²], second
    [0, -l₁ l₂ sin θ₂ / r])."""
    return _straight(np.asarray(q_hip, dtype=np.float64), np.asarray(q_knee, dtype=np.float64),
                     l1, l2).polar_jacobian


class LegsKinematics(NamedTuple):
    """Everything a controller needs of its legs per tick, all legs at once (n legs, leading dims allowed).

    Attributes:
        foot: Foot positions relative to the hips, trunk frame (..., n, 2) [m].
        jacobian: ∂foot/∂[hip, knee] per leg (..., n, 2, 2) [m/rad].
        beta: Leg angles from the trunk's downward axis (..., n) [rad].
        r: Hip-to-foot distances (..., n) [m].
        polar_jacobian: ∂(β, r)/∂[hip, knee] per leg (..., n, 2, 2) [1, m/rad].
    """

    foot: Array
    jacobian: Array
    beta: Array
    r: Array
    polar_jacobian: Array


def _straight(t1: Array, t2: Array, l1: float, l2: float) -> LegsKinematics:
    """Fused straight-leg kinematics: one evaluation of the trigonometric functions for every output."""
    t12 = t1 + t2
    s1, c1, s12, c12 = np.sin(t1), np.cos(t1), np.sin(t12), np.cos(t12)
    fx = l1 * s1 + l2 * s12
    fz = -l1 * c1 - l2 * c12
    shape = np.broadcast_shapes(fx.shape, np.shape(l1), np.shape(l2))
    J = np.empty(shape + (2, 2))
    J[..., 0, 0] = -fz
    J[..., 1, 0] = fx
    J[..., 0, 1] = l2 * c12
    J[..., 1, 1] = l2 * s12
    r2 = fx * fx + fz * fz
    r = np.sqrt(r2)
    P = np.empty(shape + (2, 2))
    P[..., 0, 0] = 1.0  # (-f_z · -f_z + f_x · f_x) / r²
    P[..., 0, 1] = (-fz * J[..., 0, 1] + fx * J[..., 1, 1]) / r2
    P[..., 1, 0] = 0.0  # the hip only turns the leg
    P[..., 1, 1] = (fx * J[..., 0, 1] + fz * J[..., 1, 1]) / r
    return LegsKinematics(np.stack([fx, fz], axis=-1), J, np.arctan2(fx, -fz), r, P)


def _split(q_joints: ArrayLike) -> tuple[Array, Array]:
    q = np.asarray(q_joints, dtype=np.float64)
    if q.ndim == 0 or q.shape[-1] % 2:
        raise ParameterError(f"q_joints must be (..., 2 n) = [hip, knee] per leg, got shape {q.shape}")
    return q[..., 0::2], q[..., 1::2]


def legs_kinematics(q_joints: ArrayLike, l1: float = 0.12, l2: float = 0.12) -> LegsKinematics:
    """Straight-leg kinematics of all legs from the joint vector ``[hip₀, knee₀, hip₁, knee₁, ...]`` (..., 2n).

    Vectorised (no per-leg loop); leg i is ``q_joints[..., 2i:2i+2]``, i.e. the legs of
    ``desc.leg_names`` for the joint order ``desc.joint_names``.
    """
    return _straight(*_split(q_joints), l1, l2)


def legs_fk(q_joints: ArrayLike, l1: float = 0.12, l2: float = 0.12) -> Array:
    """Feet relative to their hips (..., n, 2) [m] from the joint vector (..., 2n) (see :func:`legs_kinematics`)."""
    return leg_fk(*_split(q_joints), l1, l2)


def legs_polar(q_joints: ArrayLike, l1: float = 0.12, l2: float = 0.12) -> tuple[Array, Array]:
    """(β (..., n) [rad], r (..., n) [m]) of every leg from the joint vector (..., 2n)."""
    return leg_polar(*_split(q_joints), l1, l2)


def legs_jacobian(q_joints: ArrayLike, l1: float = 0.12, l2: float = 0.12) -> Array:
    """Per-leg 2x2 Jacobians ∂foot/∂[hip, knee] (..., n, 2, 2) [m/rad] from the joint vector (..., 2n)."""
    return legs_kinematics(q_joints, l1, l2).jacobian


def legs_polar_jacobian(q_joints: ArrayLike, l1: float = 0.12, l2: float = 0.12) -> Array:
    """Per-leg ∂(β, r)/∂[hip, knee] (..., n, 2, 2) from the joint vector (..., 2n)."""
    return legs_kinematics(q_joints, l1, l2).polar_jacobian
