"""Pinocchio model of the full sagittal robot: eq. (1)'s M, c + g, contact Jacobians and J̇v (paper §II-A).

Coordinates.  ``q = [x, z, φ, q_joints]`` and ``v = [ẋ, ż, φ̇, q̇_joints]`` (11 entries for a quadruped),
with ``(x, z, φ)`` the pose of the trunk frame (φ > 0 nose up; for the elastic quadruped the trunk frame
origin is the CoM of trunk + shoulders, on the hip axis) and ``q_joints`` in the description's order
``desc.joint_names`` (FL hip, FL knee, FR hip, FR knee, HL hip, HL knee, HR hip, HR knee).  Pinocchio may
order the joints differently (it sorts sibling branches); the mapping is by name and internal.

Dynamics (eq. 1): ``M(q) v̇ + h(q, v) = S^T τ + J_c(q)^T λ`` with ``h = c + g`` (:meth:`nonlinear_effects`),
``S = [0_{8x3} I_8]``, the spring torques ``-∂U_k/∂q`` (see :mod:`wbc_modes.robot.springs`) counted in τ,
and ``λ`` the ground reaction forces ``[F_x, F_z]`` per foot in the world frame.  The foot
"acceleration" is ``J_c v̇ + J̇_c v`` (:meth:`contact_jdot_v`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..errors import ParameterError, RobotDescriptionError
from ..params import GRAVITY, SagittalParams
from ._model_kernel import symmetric_from_upper
from .kinematics import PlanarLeg, planar_legs

if TYPE_CHECKING:  # pragma: no cover
    from .description import RobotDescription

__all__ = ["LumpedInertia", "RobotDynamics", "RobotModel", "TrunkPose"]

Array = NDArray[np.float64]
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_XZ = np.array([0, 2])  # rows of the linear part kept in the sagittal plane


class RobotDynamics(NamedTuple):
    """Everything a whole-body controller needs at one state, computed in one pass (:meth:`RobotModel.compute`).

    Attributes:
        M: Joint-space inertia matrix (nv, nv) [kg, kg m, kg m^2] (eq. 1).
        h: Nonlinear effects c(q, v) + g(q) (nv,) [N, N m].
        g: Gravity term g(q) (nv,) [N, N m].
        feet: The feet (leg names) the following rows refer to.
        J: Contact Jacobian (2 n_feet, nv): rows [ẋ_foot, ż_foot] per foot, world frame.
        Jdot_v: J̇ v (2 n_feet,) [m/s^2]: the feet's acceleration at v̇ = 0.
        foot_pos: Foot-centre positions (n_feet, 2) [m], world [x, z].
        foot_vel: Foot-centre velocities (n_feet, 2) [m/s].
        J_wy: The feet's angular-velocity rows about y (n_feet, nv) [rad/s per q̇]: with the foot radius ρ the
            contact point ρ below the centre moves by ``J[0::2] − ρ J_wy`` along x.
    """

    M: Array
    h: Array
    g: Array
    feet: tuple[str, ...]
    J: Array
    Jdot_v: Array
    foot_pos: Array
    foot_vel: Array
    J_wy: Array


class LumpedInertia(NamedTuple):
    """Trunk inertia for the reduced model: hips locked, shanks neglected (paper §VI-A).

    Attributes:
        mass: Lumped mass [kg] (paper: 4.3).
        I_yy: Pitch inertia about the lumped CoM [kg m^2] (paper: 0.1).
        com: Lumped CoM in the trunk frame (x, z) [m].
        M_b: diag(mass, mass, I_yy), the reduced model's M_b.
    """

    mass: float
    I_yy: float
    com: Array
    M_b: Array


class TrunkPose(NamedTuple):
    """Trunk pose and twist.

    Attributes:
        x_b: (x, z, φ) [m, m, rad] (φ > 0 nose up).
        xdot_b: (ẋ, ż, φ̇) [m/s, m/s, rad/s].
        T_world_trunk: Homogeneous transform of the trunk frame (4, 4).
    """

    x_b: Array
    xdot_b: Array
    T_world_trunk: Array


class RobotModel:
    """Pinocchio model of a planar-base robot description.

    Args:
        desc: A robot description (``robots.load("elastic_quadruped")``) or a robot name.

    Attributes:
        desc: The description.
        model, data: Pinocchio model and data (fixed base at the URDF root ``planar_world``).
        nq, nv: 11, 11.
        joint_names: Names of the entries of ``q`` (base joints, then ``desc.joint_names``).
        legs: Sagittal 2-link kinematics per leg (:class:`~wbc_modes.robot.kinematics.PlanarLeg`).
        total_mass: Total mass [kg].
    """

    def __init__(self, desc: RobotDescription | str) -> None:
        if isinstance(desc, str):  # a robot name: robots.load(name)
            from . import description as robots

            desc = robots.load(desc)
        self.desc = desc
        try:
            self.model = pin.buildModelFromUrdf(desc.urdf)
        except Exception as exc:  # pinocchio raises plain RuntimeError / ValueError
            raise RobotDescriptionError(f"Pinocchio cannot load {desc.urdf!r}: {exc}") from exc
        self.data = self.model.createData()
        self.joint_names: tuple[str, ...] = desc.all_joint_names
        if self.model.nq != self.model.nv or self.model.nv != len(self.joint_names):
            raise RobotDescriptionError(
                f"{desc.urdf}: expected {len(self.joint_names)} one-dof joints (planar base + legs), got "
                f"nq={self.model.nq}, nv={self.model.nv}; joints {list(self.model.names)[1:]}"
            )
        self.nq = self.nv = self.model.nv
        idx = []
        for name in self.joint_names:
            if not self.model.existJointName(name):
                raise RobotDescriptionError(f"{desc.urdf}: no joint {name!r}; joints: {list(self.model.names)[1:]}")
            idx.append(self.model.joints[self.model.getJointId(name)].idx_q)
        #: Pinocchio index of each entry of q (map by name; Pinocchio orders sibling branches itself).
        self.pin_index = np.array(idx, dtype=int)
        self._identity = bool(np.all(self.pin_index == np.arange(self.nq)))
        self.trunk_frame_id = self._frame(desc.trunk_frame)
        self.foot_frame_ids = {leg: self._frame(desc.legs[leg].foot_frame) for leg in desc.leg_names}
        self.legs: dict[str, PlanarLeg] = planar_legs(desc)
        self.total_mass = float(pin.computeTotalMass(self.model))
        self.gravity_acc = GRAVITY
        self._zeros = np.zeros(self.nv)
        self._feet: dict[tuple[str, ...], tuple[str, ...]] = {}  # feet_of of the tuples asked before

    def __repr__(self) -> str:
        return f"RobotModel({self.desc.name!r}, nv={self.nv}, mass={self.total_mass:.4g} kg)"

    # ------------------------------------------------------------------ helpers
    def _frame(self, name: str) -> int:
        if not self.model.existFrame(name):
            raise RobotDescriptionError(f"{self.desc.urdf}: no frame {name!r}")
        return int(self.model.getFrameId(name))

    def _q(self, q: ArrayLike, name: str = "q") -> Array:
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.nq,):
            raise ParameterError(f"{name} must have shape ({self.nq},) in order {self.joint_names}, got {arr.shape}")
        if self._identity:
            return arr
        out = np.empty(self.nq)
        out[self.pin_index] = arr
        return out

    def _cols(self, A: Array) -> Array:
        """Pinocchio column order -> user column order."""
        return A if self._identity else A[..., self.pin_index]

    def _vec(self, b: Array) -> Array:
        return b if self._identity else b[self.pin_index]

    def feet_of(self, feet: Iterable[str] | None) -> tuple[str, ...]:
        """Normalise a foot selection: None = all legs; accepts leg names ("FL") or foot frame names."""
        if feet is None:
            return tuple(self.desc.leg_names)
        if isinstance(feet, str):
            feet = (feet,)
        known = self._feet.get(feet) if isinstance(feet, tuple) else None
        if known is not None:
            return known
        frames = {self.desc.legs[l].foot_frame: l for l in self.desc.leg_names}
        out = []
        for f in feet:
            if f in self.foot_frame_ids:
                out.append(f)
            elif f in frames:
                out.append(frames[f])
            else:
                raise ParameterError(f"unknown foot {f!r}; use leg names {list(self.desc.leg_names)} "
                                     f"or foot frames {list(frames)}")
        if isinstance(feet, tuple):
            self._feet[feet] = tuple(out)
        return tuple(out)

    def joint_index(self, name: str) -> int:
        """Index in q / v of the joint ``name``."""
        if name not in self.joint_names:
            raise ParameterError(f"unknown joint {name!r}; joints are {list(self.joint_names)}")
        return self.joint_names.index(name)

    def leg_indices(self, legs: Sequence[str]) -> list[int]:
        """Indices in q / v (3..10) of the joints of ``legs``."""
        return [3 + i for i in self.desc.leg_joint_indices(list(legs))]

    # ------------------------------------------------------------------ dynamics (eq. 1)
    def mass_matrix(self, q: ArrayLike) -> Array:
        """Joint-space inertia M(q) (nv, nv) of eq. (1) (CRBA, symmetrised)."""
        M = symmetric_from_upper(pin.crba(self.model, self.data, self._q(q)))  # CRBA fills the upper triangle
        return M if self._identity else M[np.ix_(self.pin_index, self.pin_index)]

    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> Array:
        """h(q, v) = c(q, v) + g(q) (nv,) of eq. (1) [N, N m]."""
        return self._vec(pin.nonLinearEffects(self.model, self.data, self._q(q), self._q(v, "v")).copy())

    def gravity(self, q: ArrayLike) -> Array:
        """Gravity term g(q) (nv,) of eq. (1) [N, N m]."""
        return self._vec(pin.computeGeneralizedGravity(self.model, self.data, self._q(q)).copy())

    def rnea(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> Array:
        """Inverse dynamics M a + h (nv,) [N, N m] (no contact forces, no springs)."""
        return self._vec(pin.rnea(self.model, self.data, self._q(q), self._q(v, "v"), self._q(a, "a")).copy())

    # ------------------------------------------------------------------ kinematics
    def foot_positions(self, q: ArrayLike, feet: Iterable[str] | None = None) -> Array:
        """Foot-centre positions (n, 2) [m], world [x, z]."""
        fs = self.feet_of(feet)
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return np.array([self.data.oMf[self.foot_frame_ids[f]].translation[_XZ] for f in fs])

    def foot_points(self, q: ArrayLike, feet: Iterable[str] | None = None) -> Array:
        """Foot-centre positions in 3-D (n, 3) [m], world [x, y, z] (y: the legs' lateral offsets; for drawing)."""
        fs = self.feet_of(feet)
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return np.array([self.data.oMf[self.foot_frame_ids[f]].translation for f in fs])

    def foot_velocities(self, q: ArrayLike, v: ArrayLike, feet: Iterable[str] | None = None) -> Array:
        """Foot-centre velocities (n, 2) [m/s], world [ẋ, ż]."""
        fs = self.feet_of(feet)
        pin.forwardKinematics(self.model, self.data, self._q(q), self._q(v, "v"))
        return np.array([pin.getFrameVelocity(self.model, self.data, self.foot_frame_ids[f], _LWA).linear[_XZ]
                         for f in fs])

    def center_of_mass(self, q: ArrayLike, v: ArrayLike) -> tuple[float, float, float, float]:
        """The whole robot's centre of mass ``(x, z, ẋ, ż)`` [m, m/s], world frame (Pinocchio)."""
        pin.centerOfMass(self.model, self.data, self._q(q), self._q(v, "v"))
        c, vc = self.data.com[0], self.data.vcom[0]
        return float(c[0]), float(c[2]), float(vc[0]), float(vc[2])

    def mass_terms(self, q: ArrayLike, v: ArrayLike) -> tuple[Array, Array, tuple[float, float, float, float]]:
        """M(q), h(q, v) of eq. (1) and the centre of mass ``(x, z, ẋ, ż)`` in one Pinocchio pass
        (``computeAllTerms``, as :meth:`compute`): a flight tick's terms, without feet."""
        m, d = self.model, self.data
        pin.computeAllTerms(m, d, self._q(q), self._q(v, "v"))
        M = symmetric_from_upper(d.M)  # CRBA's upper triangle, mirrored
        h = d.nle.copy()
        c, vc = d.com[0], d.vcom[0]
        com = (float(c[0]), float(c[2]), float(vc[0]), float(vc[2]))
        if not self._identity:
            M, h = M[np.ix_(self.pin_index, self.pin_index)], h[self.pin_index]
        return M, h, com

    def centroidal_pitch(self, q: ArrayLike, v: ArrayLike) -> tuple[Array, float, float, float]:
        """The pitch row of the centroidal momentum map and what it gives (Pinocchio's ``ccrba``).

        Returns:
            ``(a, L, x_c, z_c)``: ``a`` (nv,) in ``q``'s order with ``L = a · v`` the whole robot's angular
            momentum about its centre of mass in the pitch direction (about −y: φ > 0 nose up) [kg m²/s], and the
            centre of mass (x, z) [m].  ``a[2]`` is the robot's pitch inertia about its centre of mass with the
            joints held, ``-a[3:] / a[2]`` how far the trunk turns per radian of each joint in a flight
            (L conserved).
        """
        pin.ccrba(self.model, self.data, self._q(q), self._q(v, "v"))
        row = -np.asarray(self.data.Ag[4])[self.pin_index]
        c = self.data.com[0]
        return row, float(-self.data.hg.angular[1]), float(c[0]), float(c[2])

    def contact_jacobian(self, q: ArrayLike, feet: Iterable[str] | None = None) -> Array:
        """Contact Jacobian J_c (2n, nv): rows [x, z] of each foot's world-frame velocity (eq. 1)."""
        fs = self.feet_of(feet)
        pin.computeJointJacobians(self.model, self.data, self._q(q))
        pin.updateFramePlacements(self.model, self.data)
        rows = [pin.getFrameJacobian(self.model, self.data, self.foot_frame_ids[f], _LWA)[_XZ] for f in fs]
        return self._cols(np.vstack(rows)) if rows else np.zeros((0, self.nv))

    def contact_jdot_v(self, q: ArrayLike, v: ArrayLike, feet: Iterable[str] | None = None) -> Array:
        """J̇_c v (2n,) [m/s^2]: each foot centre's classical acceleration [ẍ, z̈] at zero v̇."""
        fs = self.feet_of(feet)
        pin.forwardKinematics(self.model, self.data, self._q(q), self._q(v, "v"), self._zeros)
        return np.concatenate([
            pin.getFrameClassicalAcceleration(self.model, self.data, self.foot_frame_ids[f], _LWA).linear[_XZ]
            for f in fs]) if fs else np.zeros(0)

    def trunk(self, q: ArrayLike, v: ArrayLike | None = None) -> TrunkPose:
        """Trunk pose [x, z, φ] and twist [ẋ, ż, φ̇] computed by Pinocchio (equal to q[:3], v[:3])."""
        qp = self._q(q)
        vp = self._zeros if v is None else self._q(v, "v")
        pin.forwardKinematics(self.model, self.data, qp, vp)
        pin.updateFramePlacements(self.model, self.data)
        T = self.data.oMf[self.trunk_frame_id]
        R = T.rotation
        x_b = np.array([T.translation[0], T.translation[2], math.atan2(R[2, 0], R[0, 0])])
        tw = pin.getFrameVelocity(self.model, self.data, self.trunk_frame_id, _LWA)
        xdot_b = np.array([tw.linear[0], tw.linear[2], -tw.angular[1]])  # φ̇ is about -y
        return TrunkPose(x_b, xdot_b, T.homogeneous.copy())

    def compute(self, q: ArrayLike, v: ArrayLike, feet: Iterable[str] | None = None) -> RobotDynamics:
        """M, h, g, J_c, J̇_c v of eq. (1), foot positions and velocities in one pass (for a 1 kHz controller)."""
        fs = self.feet_of(feet)
        qp, vp = self._q(q), self._q(v, "v")
        m, d = self.model, self.data
        # one pass: CRBA (upper triangle), c(q, v) + g(q), g(q), the joint Jacobians and the kinematics at v̇ = 0
        pin.computeAllTerms(m, d, qp, vp)
        M = symmetric_from_upper(d.M)  # CRBA's upper triangle, mirrored
        h, g = d.nle.copy(), d.g.copy()
        n = len(fs)
        J, Jdv, Jw = np.empty((2 * n, self.nv)), np.empty(2 * n), np.empty((n, self.nv))
        pos = np.empty((n, 2))
        ids = self.foot_frame_ids
        for i, f in enumerate(fs):  # rows x, z of the linear part (and ω_y) by index: no fancy-indexed copies
            fid = ids[f]
            p = pin.updateFramePlacement(m, d, fid).translation  # this frame only: the feet are all we read
            pos[i, 0], pos[i, 1] = p[0], p[2]
            Jf = pin.getFrameJacobian(m, d, fid, _LWA)
            J[2 * i:2 * i + 2], Jw[i] = Jf[0:3:2], Jf[4]
            a = pin.getFrameClassicalAcceleration(m, d, fid, _LWA).linear
            Jdv[2 * i], Jdv[2 * i + 1] = a[0], a[2]
        vel = (J @ vp).reshape(n, 2)  # the feet's world-frame velocities [ẋ, ż], J_c v (Pinocchio's order)
        if not self._identity:
            M = M[np.ix_(self.pin_index, self.pin_index)]
            h, g, J, Jw = h[self.pin_index], g[self.pin_index], J[:, self.pin_index], Jw[:, self.pin_index]
        return RobotDynamics(M, h, g, fs, J, Jdv, pos, vel, Jw)

    # ------------------------------------------------------------------ reduced model (§VI-A)
    def lumped_trunk_inertia(self, q_joints: ArrayLike | None = None) -> LumpedInertia:
        """Trunk + shoulders + thighs as one rigid body (hips locked at ``q_joints``, shanks neglected).

        Args:
            q_joints: Joint angles (8,) at which the hips are locked (default: zeros, legs straight down;
                only the hip angles matter).

        Returns:
            The lumped mass, pitch inertia about its CoM, CoM in the trunk frame and M_b (§VI-A: the paper
            gets diag(4.3, 4.3, 0.1)).
        """
        qj = np.zeros(self.nv - 3) if q_joints is None else np.asarray(q_joints, dtype=float)
        if qj.shape != (self.nv - 3,):
            raise ParameterError(f"q_joints must have shape ({self.nv - 3},), got {qj.shape}")
        q = np.concatenate([np.zeros(3), qj])  # trunk frame = world frame
        pin.forwardKinematics(self.model, self.data, self._q(q))
        trunk_joint = self.model.frames[self.trunk_frame_id].parentJoint
        keep = [trunk_joint] + [self.model.getJointId(self.desc.legs[l].hip) for l in self.desc.leg_names]
        Y = pin.Inertia.Zero()
        for j in keep:
            Y += self.data.oMi[j].act(self.model.inertias[j])
        return LumpedInertia(float(Y.mass), float(Y.inertia[1, 1]), np.array(Y.lever)[_XZ].copy(),
                             np.diag([Y.mass, Y.mass, Y.inertia[1, 1]]))

    @property
    def hip_offset(self) -> float:
        """a [m]: half the distance between the hind and front hips along the trunk axis."""
        h, f = self.desc.diagonal_pairs[0]
        return 0.5 * abs(self.legs[f].hip[0] - self.legs[h].hip[0])

    def sagittal_params(self, k_alpha: float | None = None, k_r: float | None = None, r0: float | None = None,
                        pairs_in_stance: int = 1, q_joints: ArrayLike | None = None) -> SagittalParams:
        """Reduced-model parameters (Table I) built from the robot and the chosen spring constants.

        Args:
            k_alpha: Angular stiffness of one copy of U_k [N m/rad] (default: the description's, Table I).
            k_r: Radial stiffness [N/m] (default: the description's).
            r0: Rest length [m] (default: the description's).
            pairs_in_stance: Diagonal pairs carrying the trunk: 1 for trotting (one pair on the ground) and
                2 for pronking / standing on four feet — both pairs act in parallel, so the trunk sees
                twice the potential: the reduced model with ``2 k_α`` and ``2 k_r``.
            q_joints: Configuration at which the hips are locked for the inertia (default: legs straight).
        """
        if pairs_in_stance not in (1, 2):
            raise ParameterError(f"pairs_in_stance must be 1 (trot) or 2 (pronk), got {pairs_in_stance}")
        s = self.desc.springs
        lump = self.lumped_trunk_inertia(q_joints)
        return SagittalParams(
            m=lump.mass, I_b=lump.I_yy,
            k_alpha=pairs_in_stance * float(s["k_alpha"] if k_alpha is None else k_alpha),
            k_r=pairs_in_stance * float(s["k_r"] if k_r is None else k_r),
            a=self.hip_offset, r0=float(s["r0"] if r0 is None else r0), g=self.gravity_acc,
        )

    # ------------------------------------------------------------------ inverse kinematics
    def leg_configuration(self, leg: str, alpha: float, r: float, phi: float = 0.0) -> Array:
        """Joint angles (hip, knee) [rad] giving ``leg`` the polar coordinates (α, r) of eq. (5) relative
        to the ground when the trunk pitch is φ (e.g. the attack configuration q_atk(p_atk), eq. 19)."""
        lg = self._leg(leg)
        sx, sz = -r * math.sin(alpha), r * math.cos(alpha)  # hip - foot, ground frame
        c, s = math.cos(phi), math.sin(phi)
        tx, tz = c * sx + s * sz, -s * sx + c * sz  # rotate by -φ into the trunk frame
        return lg.ik(np.array([lg.hip[0] - tx, lg.hip[1] - tz]))

    def stance_configuration(self, x_b: ArrayLike, feet_x: dict[str, float] | None = None,
                             legs: Sequence[str] | None = None, q_other: ArrayLike | None = None) -> Array:
        """Full q (nq,) with the trunk at ``x_b`` and the feet of ``legs`` resting on flat ground.

        The foot centres are placed at height ``desc.foot_radius`` (the sphere touches z = 0) and at
        ``feet_x[leg]`` (default: under the hip when the trunk is level, x ∓ a).  Other legs take
        ``q_other`` (8,) (default: ``desc.q_fix_joints()``).
        """
        xb = np.asarray(x_b, dtype=float)
        if xb.shape != (3,):
            raise ParameterError(f"x_b must be [x, z, phi], got shape {xb.shape}")
        legs = tuple(self.desc.leg_names) if legs is None else tuple(legs)
        self.desc.check_legs(legs)
        qj = np.array(self.desc.q_fix_joints() if q_other is None else q_other, dtype=float)
        c, s = math.cos(xb[2]), math.sin(xb[2])
        names = self.desc.joint_names
        for leg in legs:
            lg = self.legs[leg]
            fx = (xb[0] + lg.hip[0]) if feet_x is None or leg not in feet_x else float(feet_x[leg])
            wx, wz = fx - xb[0], self.desc.foot_radius - xb[1]  # foot relative to the trunk origin, world
            foot_trunk = np.array([c * wx + s * wz, -s * wx + c * wz])
            qi = lg.ik(foot_trunk)
            i = names.index(self.desc.legs[leg].hip)
            qj[i], qj[i + 1] = qi
        return np.concatenate([xb, qj])

    def _leg(self, leg: str) -> PlanarLeg:
        if leg not in self.legs:
            raise ParameterError(f"unknown leg {leg!r}; legs are {list(self.legs)}")
        return self.legs[leg]
