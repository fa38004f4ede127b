"""Joint springs realising the reduced model's elastic potential U_k on the segmented legs (paper §VI-A).

"The spring potential is determined by writing the polar coordinates of the legs as function of q such
that U_k = U_k(q).  In general, the spring force at one joint depends nonlinearly on other joint angles -
these relationships can be well approximated with 5th to 7th degree polynomials."  (§VI-A)

Construction used here.  Each **diagonal pair** (hind leg H, front leg F: HR+FL and HL+FR) carries one
copy of U_k(p) of eq. (10).  From the pair's four joint angles ``q_pair = [q_H,hip, q_H,knee, q_F,hip,
q_F,knee]`` the forward kinematics of the two planar 2-link legs gives both feet in the trunk frame; the
"ground" is the line through the two feet, and the pitch that makes it horizontal is
``φ(q) = -atan2(d_z, d_x)`` with ``d = foot_F - foot_H``.  The polar coordinates of eq. (5) in that
ground-aligned frame are

    α_j = -atan2(s_x,j, s_z,j) + φ(q),   r_j = |s_j|,   s_j = hip_j - foot_j   (trunk frame),

which is exactly eq. (5)'s ``p = h(x_b)`` for a trunk in double support with both feet on flat ground.
Hence ``U_pair(q) = U_k(p(q))`` and in double support the pair's joint torques ``τ_k = -∂U_pair/∂q`` load
the trunk with exactly the reduced model's spring wrench ``-∂U_k(h(x_b))/∂x_b`` (tested).  A per-leg
spring with α measured from the trunk instead of the ground is *not* equivalent: it adds a pitch torque
``≈ 2 k_α α`` that the reduced model does not have.

Pronking: with all four feet down both pairs act in parallel on (left/right-overlapping) legs, so the
trunk sees twice the potential, i.e. the reduced model with ``2 k_α, 2 k_r`` (see
:meth:`wbc_modes.robot.model.RobotModel.sagittal_params`, ``pairs_in_stance=2``).

The foot point is the centre of the foot sphere (the foot frame): with the sphere resting on the ground
the hips stand ``foot_radius`` higher than the reduced model's (use ``feet`` at height ``foot_radius`` in
``ReducedModel`` calls to compare exactly).

Two implementations, selectable: ``mode="exact"`` (the closed form above with its analytic gradient) and
``mode="polynomial"`` (a multivariate polynomial potential of degree 7 in the pair's four joints, fitted by
least squares to the exact torques over the pair's workspace: both legs' α in [-0.55, 0.55] rad relative
to the feet line and r in [0.58, 0.94] (l_thigh + l_shank), which holds the stance, attack and q_fix
configurations; its torques, the analytic gradient, are 6th-degree polynomials and stay conservative).
For the elastic quadruped the max torque error on fresh workspace samples is about 0.27 N m (rms
0.012 N m, max torque 9.1 N m); degree 6 / 8 potentials give about 0.49 / 0.18 N m.  Outside the fitted
workspace a polynomial is meaningless, so by default the exact torques are used there (``guard``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from itertools import product
from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ..errors import ParameterError, RobotDescriptionError
from ..params import SagittalParams
from ..reduced.model import ReducedModel

if TYPE_CHECKING:  # pragma: no cover
    from robots import RobotDescription

__all__ = [
    "JointSprings",
    "PairGeometry",
    "PairSpring",
    "PlanarLeg",
    "PolynomialFit",
    "planar_legs",
]

Array = NDArray[np.float64]
SpringMode = Literal["exact", "polynomial"]


def _rot(theta: Array) -> tuple[Array, Array]:
    return np.cos(theta), np.sin(theta)


def _apply(c: Array, s: Array, u: Array) -> tuple[Array, Array]:
    """R(θ) u for a counter-clockwise rotation in the (x, z) plane (x right, z up)."""
    return c * u[0] - s * u[1], s * u[0] + c * u[1]


@dataclass(frozen=True)
class PlanarLeg:
    """Sagittal kinematics of one 2-link leg in the trunk frame.

    ``foot = hip + R(σ q_hip) u1 + R(σ (q_hip + q_knee)) u2`` with R a counter-clockwise rotation in
    (x, z); σ = +1 when the joint axes are -y (counter-clockwise positive), -1 for +y axes (Solo).

    Attributes:
        name: Leg name.
        hip: Hip position in the trunk frame [x, z] [m].
        u1: Hip-to-knee vector at q = 0 [x, z] [m].
        u2: Knee-to-foot vector at q = 0 [x, z] [m].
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


class PairGeometry(NamedTuple):
    """A diagonal pair's closed-chain coordinates (all arrays broadcast over leading dimensions).

    Attributes:
        p: Polar coordinates relative to the feet line [α_h, r_h, α_f, r_f] (..., 4) [rad, m, rad, m] (eq. 5).
        dp_dq: ∂p/∂q_pair (..., 4, 4); columns [hind hip, hind knee, front hip, front knee].
        phi: Trunk pitch that puts both feet at the same height (..., ) [rad].
        feet: Hind and front foot positions in the trunk frame (..., 2, 2) [m].
    """

    p: Array
    dp_dq: Array
    phi: Array
    feet: Array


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


def _exponents(n_vars: int, degree: int) -> Array:
    exps = [e for e in product(range(degree + 1), repeat=n_vars) if 0 < sum(e) <= degree]
    exps.sort(key=lambda e: (sum(e), e))
    return np.array(exps, dtype=np.int64)


class PairSpring:
    """One diagonal pair's spring: U_pair(q) = U_k(p(q)), eq. (10) composed with the closed chain.

    Args:
        hind: Hind leg kinematics.
        front: Front leg kinematics.
        model: Reduced model whose ``potential_p`` / ``spring_forces_p`` (eq. 10) are used.
    """

    def __init__(self, hind: PlanarLeg, front: PlanarLeg, model: ReducedModel) -> None:
        self.hind, self.front, self.model = hind, front, model
        self._poly: tuple[Array, Array, Array, Array, Array] | None = None
        self.fit: PolynomialFit | None = None

    # ------------------------------------------------------------------ exact
    def geometry(self, q_pair: ArrayLike) -> PairGeometry:
        """Closed-chain polar coordinates p(q) and ∂p/∂q, analytic (eq. 5 written in the joints)."""
        q = np.asarray(q_pair, dtype=float)
        if q.shape[-1:] != (4,):
            raise ParameterError(f"q_pair must be (..., 4) = [hind hip, hind knee, front hip, front knee], got {q.shape}")
        fh, Jh = self.hind.fk(q[..., 0:2])
        ff, Jf = self.front.fk(q[..., 2:4])
        sh = np.asarray(self.hind.hip) - fh
        sf = np.asarray(self.front.hip) - ff
        d = ff - fh
        beta = np.arctan2(d[..., 1], d[..., 0])
        rh = np.hypot(sh[..., 0], sh[..., 1])
        rf = np.hypot(sf[..., 0], sf[..., 1])
        p = np.stack([-np.arctan2(sh[..., 0], sh[..., 1]) - beta, rh,
                      -np.arctan2(sf[..., 0], sf[..., 1]) - beta, rf], axis=-1)
        # gradients with respect to s (of atan2(s_x, s_z)) and d (of β)
        gh = np.stack([sh[..., 1], -sh[..., 0]], axis=-1) / (rh**2)[..., None]
        gf = np.stack([sf[..., 1], -sf[..., 0]], axis=-1) / (rf**2)[..., None]
        # (the feet never coincide in practice: |d| > 0 unless both legs reach to the same point)
        b = np.stack([-d[..., 1], d[..., 0]], axis=-1) / np.maximum(np.sum(d * d, axis=-1), 1e-12)[..., None]
        vJ = lambda v, J: np.einsum("...i,...ij->...j", v, J)
        D = np.zeros(q.shape[:-1] + (4, 4))
        D[..., 0, 0:2] = vJ(gh + b, Jh)
        D[..., 0, 2:4] = -vJ(b, Jf)
        D[..., 1, 0:2] = -vJ(sh / rh[..., None], Jh)
        D[..., 2, 0:2] = vJ(b, Jh)
        D[..., 2, 2:4] = vJ(gf - b, Jf)
        D[..., 3, 2:4] = -vJ(sf / rf[..., None], Jf)
        return PairGeometry(p, D, -beta, np.stack([fh, ff], axis=-2))

    def coordinates(self, q_pair: ArrayLike) -> Array:
        """p(q) = [α_h, r_h, α_f, r_f] only (..., 4): :meth:`geometry` without the Jacobian (eq. 5)."""
        q = np.asarray(q_pair, dtype=float)
        fh, ff = self.hind.foot(q[..., 0:2]), self.front.foot(q[..., 2:4])
        sh, sf = np.asarray(self.hind.hip) - fh, np.asarray(self.front.hip) - ff
        d = ff - fh
        beta = np.arctan2(d[..., 1], d[..., 0])  # the ground line through both feet, in the trunk frame
        return np.stack([-np.arctan2(sh[..., 0], sh[..., 1]) - beta, np.hypot(sh[..., 0], sh[..., 1]),
                         -np.arctan2(sf[..., 0], sf[..., 1]) - beta, np.hypot(sf[..., 0], sf[..., 1])], axis=-1)

    def potential_exact(self, q_pair: ArrayLike) -> Array:
        """U_k(p(q)) [J], eq. (10)."""
        return self.model.potential_p(self.coordinates(q_pair))

    def torques_exact(self, q_pair: ArrayLike) -> Array:
        """τ_k = -∂U_k(p(q))/∂q = (∂p/∂q)^T f_k(p) [N m] (..., 4), eqs. (10)-(11) by the chain rule.

        Same result as ``dp_dq^T f_k`` from :meth:`geometry`, written out component-wise (no matrices) so
        that one evaluation costs tens of microseconds in the 1 kHz simulation loop.
        """
        q = np.asarray(q_pair, dtype=float)
        if q.shape[-1:] != (4,):
            raise ParameterError(f"q_pair must be (..., 4) = [hind hip, hind knee, front hip, front knee], got {q.shape}")
        legs = []
        for leg, q1, q2 in ((self.hind, q[..., 0], q[..., 1]), (self.front, q[..., 2], q[..., 3])):
            sg = leg.sigma
            t1, t12 = sg * q1, sg * (q1 + q2)
            c1, s1, c12, s12 = np.cos(t1), np.sin(t1), np.cos(t12), np.sin(t12)
            a1x, a1z = c1 * leg.u1[0] - s1 * leg.u1[1], s1 * leg.u1[0] + c1 * leg.u1[1]
            a2x, a2z = c12 * leg.u2[0] - s12 * leg.u2[1], s12 * leg.u2[0] + c12 * leg.u2[1]
            # foot = hip + a1 + a2; s = hip - foot; J columns σ perp(a1 + a2), σ perp(a2)
            legs.append((leg.hip[0] + a1x + a2x, leg.hip[1] + a1z + a2z, -(a1x + a2x), -(a1z + a2z),
                         sg, a1x + a2x, a1z + a2z, a2x, a2z))
        fhx, fhz, shx, shz, sgh, Ah_x, Ah_z, Bh_x, Bh_z = legs[0]
        ffx, ffz, sfx, sfz, sgf, Af_x, Af_z, Bf_x, Bf_z = legs[1]
        dx, dz = ffx - fhx, ffz - fhz
        d2 = np.maximum(dx * dx + dz * dz, 1e-12)
        beta = np.arctan2(dz, dx)
        rh2, rf2 = shx * shx + shz * shz, sfx * sfx + sfz * sfz
        rh, rf = np.sqrt(rh2), np.sqrt(rf2)
        k = self.model.params
        f_ah = -k.k_alpha * (-np.arctan2(shx, shz) - beta)  # spring forces of eq. (10)-(11)
        f_af = -k.k_alpha * (-np.arctan2(sfx, sfz) - beta)
        f_rh = -k.k_r * (rh - k.r0)
        f_rf = -k.k_r * (rf - k.r0)
        bx, bz = -dz / d2, dx / d2  # ∂β/∂d
        # w = Σ f_i ∂p_i/∂foot, per foot; then τ = J^T w
        whx = f_ah * (shz / rh2 + bx) + f_af * bx - f_rh * shx / rh
        whz = f_ah * (-shx / rh2 + bz) + f_af * bz - f_rh * shz / rh
        wfx = -f_ah * bx + f_af * (sfz / rf2 - bx) - f_rf * sfx / rf
        wfz = -f_ah * bz + f_af * (-sfx / rf2 - bz) - f_rf * sfz / rf
        out = np.empty(q.shape)
        out[..., 0] = sgh * (-Ah_z * whx + Ah_x * whz)
        out[..., 1] = sgh * (-Bh_z * whx + Bh_x * whz)
        out[..., 2] = sgf * (-Af_z * wfx + Af_x * wfz)
        out[..., 3] = sgf * (-Bf_z * wfx + Bf_x * wfz)
        return out

    def torques_from_geometry(self, q_pair: ArrayLike) -> Array:
        """Reference form of :meth:`torques_exact`: ``(∂p/∂q)^T f_k(p)`` with the matrices of :meth:`geometry`."""
        g = self.geometry(q_pair)
        return np.einsum("...ij,...i->...j", g.dp_dq, self.model.spring_forces_p(g.p))

    # ------------------------------------------------------------------ polynomial
    def configuration(self, p: ArrayLike) -> Array:
        """Inverse of :meth:`geometry`: the pair's joints (..., 4) [rad] for polar coordinates p (..., 4).

        The pitch follows from the closed chain, ``2 a sin φ = r_f cos α_f - r_h cos α_h`` (feet line
        horizontal); each foot is then placed in the trunk frame and the legs' IK (knee branch) is solved.
        """
        pp = np.asarray(p, dtype=float)
        hh, hf = np.asarray(self.hind.hip), np.asarray(self.front.hip)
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
        return np.concatenate([self.hind.ik(q[0]), self.front.ik(q[1])], axis=-1)

    def sample_workspace(self, n: int, rng: np.random.Generator, alpha: tuple[float, float],
                         reach: tuple[float, float]) -> Array:
        """Random pair configurations (n, 4) with both legs' α (relative to the feet line) in ``alpha``
        [rad] and r in ``reach`` [m]: the stance, attack and retracted (q_fix) configurations."""
        p = np.stack([rng.uniform(*alpha, n), rng.uniform(*reach, n), rng.uniform(*alpha, n),
                      rng.uniform(*reach, n)], axis=-1)
        return self.configuration(p)

    def fit_polynomial(self, degree: int = 7, n_fit: int = 4000, n_check: int = 4000,
                       alpha: tuple[float, float] = (-0.55, 0.55), reach: tuple[float, float] | None = None,
                       seed: int = 0) -> PolynomialFit:
        """Fit a degree-``degree`` polynomial potential to the exact torques (least squares on ∇U).

        The potential (without constant) ``P(x) = Σ c_e x^e``, ``x = (q - center)/scale`` is fitted so
        that ``-∇_q P`` matches :meth:`torques_exact` on ``n_fit`` random workspace samples; the error is
        then measured on ``n_check`` fresh samples.  Torques are polynomials of degree ``degree - 1``.
        """
        if not 2 <= degree <= 9:
            raise ParameterError(f"polynomial degree must be in [2, 9] (paper: 5th-7th degree), got {degree}")
        if reach is None:
            L = sum(self.hind.lengths)
            reach = (0.58 * L, 0.94 * L)
        rng = np.random.default_rng(seed)
        qs = self.sample_workspace(n_fit, rng, alpha, reach)
        center = 0.5 * (qs.max(0) + qs.min(0))
        scale = 0.5 * (qs.max(0) - qs.min(0))
        E = _exponents(4, degree)
        x = (qs - center) / scale
        tau = self.torques_exact(qs)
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
        self._poly = (center, scale, full, G, np.concatenate([[0.0], c]))
        self.fit = None
        qc = self.sample_workspace(n_check, np.random.default_rng(seed + 1), alpha, reach)
        err = self.torques_polynomial(qc, guard=False) - self.torques_exact(qc)
        self.fit = PolynomialFit(
            degree=degree, n_terms=int(E.shape[0]), max_torque_error=float(np.abs(err).max()),
            rms_torque_error=float(np.sqrt(np.mean(err**2))),
            max_torque=float(np.abs(self.torques_exact(qc)).max()), n_fit=n_fit, n_check=n_check,
            workspace=(tuple(alpha), tuple(reach)),  # type: ignore[arg-type]
        )
        return self.fit

    def _monomials(self, q: Array) -> Array:
        assert self._poly is not None
        center, scale, full, _, _ = self._poly
        x = (q - center) / scale
        deg = int(full.max())
        pw = np.stack([x**k for k in range(deg + 1)], axis=-1)  # (..., 4, deg+1)
        m = pw[..., 0, full[:, 0]]
        for v in range(1, 4):
            m = m * pw[..., v, full[:, v]]
        return m

    def in_workspace(self, q_pair: ArrayLike) -> NDArray[np.bool_]:
        """True where p(q) lies inside the fitted workspace box (α and r ranges of both legs)."""
        if self.fit is None:
            self.fit_polynomial()
        assert self.fit is not None
        p = self.geometry(q_pair).p
        (a_lo, a_hi), (r_lo, r_hi) = self.fit.workspace
        al, r = p[..., 0::2], p[..., 1::2]
        return np.all((al >= a_lo) & (al <= a_hi) & (r >= r_lo) & (r <= r_hi), axis=-1)

    def torques_polynomial(self, q_pair: ArrayLike, guard: bool = True) -> Array:
        """Polynomial approximation of τ_k(q) [N m] (..., 4); fits on first use (degree 7).

        A polynomial is only valid where it was fitted: with ``guard`` (default) configurations whose
        p(q) leaves the fitted workspace box use the exact torques instead (e.g. a leg folded in a fall).
        """
        if self._poly is None:
            self.fit_polynomial()
        assert self._poly is not None
        q = np.asarray(q_pair, dtype=float)
        tau = -self._monomials(q) @ self._poly[3].T
        if guard:
            inside = self.in_workspace(q)
            if not np.all(inside):
                tau = np.where(inside[..., None], tau, self.torques_exact(q))
        return tau

    def potential_polynomial(self, q_pair: ArrayLike) -> Array:
        """Polynomial potential [J], equal to U_k(p(q)) up to an additive constant."""
        if self._poly is None:
            self.fit_polynomial()
        assert self._poly is not None
        return self._monomials(np.asarray(q_pair, dtype=float)) @ self._poly[4]


class JointSprings:
    """The robot's joint springs: one :class:`PairSpring` per diagonal pair (§VI-A).

    Torques are in the description's joint order (``desc.joint_names``: FL hip, FL knee, ..., HR knee).

    Args:
        desc: Robot description (``robots.load(...)``).
        k_alpha: Torsional stiffness per leg [N m/rad] (default: the description's, Table I: 10).
        k_r: Radial stiffness per leg [N/m] (default: Table I: 650).
        r0: Rest length [m] (default: Table I: 0.21).
        mode: "exact" or "polynomial".
        degree: Degree of the polynomial potential (torques: degree - 1) for ``mode="polynomial"``.
        params: Full reduced-model parameters instead of ``k_alpha, k_r, r0`` (only k_α, k_r, r0 are used).
    """

    def __init__(self, desc: RobotDescription, k_alpha: float | None = None, k_r: float | None = None,
                 r0: float | None = None, mode: SpringMode = "exact", degree: int = 7,
                 params: SagittalParams | None = None) -> None:
        if mode not in ("exact", "polynomial"):
            raise ParameterError(f"spring mode must be 'exact' or 'polynomial', got {mode!r}")
        self.desc = desc
        self.mode: SpringMode = mode
        legs = planar_legs(desc)
        if params is None:
            s = desc.springs
            k_alpha = float(s["k_alpha"] if k_alpha is None else k_alpha)
            k_r = float(s["k_r"] if k_r is None else k_r)
            r0 = float(s["r0"] if r0 is None else r0)
            a = 0.5 * abs(legs[desc.diagonal_pairs[0][1]].hip[0] - legs[desc.diagonal_pairs[0][0]].hip[0])
            # only k_alpha, k_r, r0 enter U_k; m, I_b are the lumped trunk's (§VI-A) for a valid SagittalParams
            params = SagittalParams(m=desc.total_mass, I_b=0.1, k_alpha=k_alpha, k_r=k_r, a=a, r0=r0)
        self.params = params
        self.reduced = ReducedModel(params)
        names = desc.joint_names
        self.pairs: list[PairSpring] = []
        self.pair_indices: list[Array] = []
        fitted: dict[tuple[tuple, tuple], PairSpring] = {}
        for hind, front in desc.diagonal_pairs:
            sp = PairSpring(legs[hind], legs[front], self.reduced)
            key = (_shape_key(legs[hind]), _shape_key(legs[front]))
            if mode == "polynomial":
                ck = (key, params.k_alpha, params.k_r, params.r0, degree)
                if key in fitted:  # left and right pairs are identical in the plane: share the fit
                    sp._poly, sp.fit = fitted[key]._poly, fitted[key].fit
                elif ck in _FIT_CACHE:  # the same fit made earlier in this process
                    sp._poly, sp.fit = _FIT_CACHE[ck]
                    fitted[key] = sp
                else:
                    sp.fit_polynomial(degree=degree)
                    _FIT_CACHE[ck] = (sp._poly, sp.fit)
                    fitted[key] = sp
            self.pairs.append(sp)
            idx = [names.index(j) for leg in (hind, front) for j in desc.legs[leg].joints]
            self.pair_indices.append(np.array(idx))
        self._n_joints = len(names)
        keys = {(_shape_key(legs[h]), _shape_key(legs[f])) for h, f in desc.diagonal_pairs}
        self._shared = len(keys) == 1 and (mode == "exact" or all(p._poly is self.pairs[0]._poly for p in self.pairs))
        self._all_idx = np.stack(self.pair_indices)  # (n_pairs, 4)

    @property
    def fit(self) -> PolynomialFit | None:
        """Polynomial fit report of the first pair (None in exact mode)."""
        return self.pairs[0].fit

    def torques(self, q_joints: ArrayLike) -> Array:
        """τ_k = -∂U_k(q)/∂q [N m] for the 8 joints (..., 8), summed over the diagonal pairs (eqs. 10-11, §VI-A)."""
        q = np.asarray(q_joints, dtype=float)
        if q.shape[-1:] != (self._n_joints,):
            raise ParameterError(f"q_joints must be (..., {self._n_joints}) in order {self.desc.joint_names}, "
                                 f"got shape {q.shape}")
        out = np.zeros(q.shape)
        if self._shared:  # identical pairs (left/right overlap in the plane): one batched evaluation
            sp = self.pairs[0]
            qp = q[..., self._all_idx]
            tp = sp.torques_exact(qp) if self.mode == "exact" else sp.torques_polynomial(qp)
            out[..., self._all_idx] = tp
            return out
        for sp, idx in zip(self.pairs, self.pair_indices):
            qp = q[..., idx]
            out[..., idx] = sp.torques_exact(qp) if self.mode == "exact" else sp.torques_polynomial(qp)
        return out

    def potential(self, q_joints: ArrayLike) -> Array:
        """Total spring potential Σ_pairs U_k(p_pair(q)) [J] (exact; eq. 10)."""
        q = np.asarray(q_joints, dtype=float)
        total = np.zeros(q.shape[:-1])
        for sp, idx in zip(self.pairs, self.pair_indices):
            total = total + sp.potential_exact(q[..., idx])
        return total

    def pair_geometry(self, q_joints: ArrayLike, pair: int | tuple[str, str]) -> PairGeometry:
        """Closed-chain coordinates of one pair (index, or (hind, front) names)."""
        i = self._pair_index(pair)
        return self.pairs[i].geometry(np.asarray(q_joints, dtype=float)[..., self.pair_indices[i]])

    def _pair_index(self, pair: int | tuple[str, str]) -> int:
        if isinstance(pair, int):
            if not 0 <= pair < len(self.pairs):
                raise ParameterError(f"pair index must be in [0, {len(self.pairs)}), got {pair}")
            return pair
        pairs = [tuple(p) for p in self.desc.diagonal_pairs]
        if tuple(pair) not in pairs:
            raise ParameterError(f"unknown diagonal pair {pair!r}; pairs (hind, front) are {pairs}")
        return pairs.index(tuple(pair))


#: Polynomial fits by (pair geometry, k_alpha, k_r, r0, degree): fitting takes about a second.
_FIT_CACHE: dict[tuple, tuple] = {}


def _shape_key(leg: PlanarLeg) -> tuple:
    return (leg.hip, leg.u1, leg.u2, leg.sigma, leg.knee_forward)
