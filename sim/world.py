"""PyBullet world for the sagittal robots at 1 kHz (paper §VI, Fig. 9): the "Gazebo" of this project.

Set-up (paper §VI and Fig. 9, with Bullet's conventions made explicit):

* the robot's URDF is the **same file** Pinocchio loads, with its planar base (``base_x``, ``base_z``,
  ``base_pitch``) fixed to the world (``useFixedBase=True``), inertia from the file
  (``URDF_USE_INERTIA_FROM_FILE``), zero linear / angular link damping;
* friction μ = 1 between feet and ground.  Bullet multiplies the two bodies' coefficients
  (``btManifoldResult::calculateCombinedFriction``: μ = μ_A μ_B), so both the ground and every robot
  link get ``lateralFriction = 1`` (product 1); rolling / spinning friction 0, restitution 0;
* contact stiffness 1e6 N/m and damping 10 N s/m.  Bullet combines stiffnesses in series
  (1/k = 1/k_A + 1/k_B) and adds dampings, so the robot links get (1e6, 10) and the ground (1e30, 0):
  the combined values are (1e6, 10).  A static foot load F then penetrates by F/k plus up to Bullet's
  contact slop (1e-5 m): ≈ 0.02 mm when standing;
* every joint's default velocity motor is disabled (``VELOCITY_CONTROL`` with zero force), including
  the planar-base joints, which are therefore free;
* motor torques, the joint springs (:class:`wbc_modes.robot.springs.JointSprings`, the code the
  controller uses) and the viscous joint friction ``-0.025 q̇`` [N m s/rad] are summed and sent as
  ``TORQUE_CONTROL`` every step (Bullet clears applied torques after each step); motor torques are
  clipped to the description's limits;
* the foot force sensor sums, per foot link, the normal and both lateral friction forces of
  ``getContactPoints`` into the world-frame force the ground exerts on the foot, ``[F_x, F_z]`` — the ground
  and every other body in the world (boxes, stairs, ramps a user adds with PyBullet's API through
  :attr:`PyBulletWorld.client`).  Contacts of the trunk or knees with any of them set ``body_contact`` (a fall).

One tick::

    state = world.read()         # RobotState: t, q, v, foot_forces, contact, ...
    world.apply(tau)             # motor torques (8,) in desc.joint_names order -> one physics step
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import pybullet as pb
from numpy.typing import ArrayLike, NDArray

from wbc_modes.errors import ParameterError, SimulationError
from wbc_modes.robot.model import RobotModel
from wbc_modes.robot.springs import JointSprings

if TYPE_CHECKING:  # pragma: no cover
    from wbc_modes.robot.description import RobotDescription

__all__ = ["PyBulletWorld", "RobotState", "WorldConfig"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class WorldConfig:
    """Physical settings of the world (defaults: paper §VI / Fig. 9).

    Attributes:
        dt: Time step [s] (1 kHz).
        mu: Foot-ground friction coefficient (the combined, i.e. product, value).
        contact_stiffness: Ground contact stiffness k_p [N/m].
        contact_damping: Ground contact damping k_d [N s/m].
        joint_friction: Viscous friction on the leg joints [N m s/rad].
        gravity: Gravity acceleration [m/s^2].
        solver_iterations: Bullet's constraint solver iterations.
        clip_torques: Clip motor torques to the description's limits.
    """

    dt: float = 1e-3
    mu: float = 1.0
    contact_stiffness: float = 1e6
    contact_damping: float = 10.0
    joint_friction: float = 0.025
    gravity: float = 9.81
    solver_iterations: int = 50
    clip_torques: bool = True


@dataclass
class RobotState:
    """What the world's sensors report after a step (arrays are copies owned by the caller).

    Attributes:
        t: Simulation time [s].
        q: [x, z, φ, q_joints] (11,) [m, m, rad, rad] (φ > 0 nose up; joints in ``desc.joint_names`` order).
        v: [ẋ, ż, φ̇, q̇_joints] (11,).
        foot_forces: Ground force on each foot, world [F_x, F_z] (4, 2) [N], legs in ``feet`` order.
        contact: Foot in contact (normal force > 0) (4,).
        body_contact: The trunk or a knee touches the ground (a fall).
        tau_motor: Motor torques applied in the last step (after clipping) (8,) [N m].
        tau_spring: Spring torques applied in the last step (8,) [N m].
        feet: Leg names of the rows of ``foot_forces`` / ``contact``.
    """

    t: float
    q: Array
    v: Array
    foot_forces: Array
    contact: NDArray[np.bool_]
    body_contact: bool
    tau_motor: Array
    tau_spring: Array
    feet: tuple[str, ...] = field(default=("FL", "FR", "HL", "HR"))

    @property
    def x_b(self) -> Array:
        """Trunk pose [x, z, φ]."""
        return self.q[:3]

    @property
    def xdot_b(self) -> Array:
        """Trunk twist [ẋ, ż, φ̇]."""
        return self.v[:3]


class PyBulletWorld:
    """A PyBullet (DIRECT) simulation of one robot description on flat ground.

    Args:
        desc: Robot description (``robots.load(...)``) or a robot name.
        dt: Time step [s].
        springs: "exact" / "polynomial" (joint springs of §VI-A with the description's constants, or
            ``k_alpha, k_r, r0`` if given), a ready :class:`JointSprings`, or None for no springs (k = 0).
        k_alpha: Angular stiffness overriding the description's [N m/rad] (Table I's by default).
        k_r: Radial stiffness overriding the description's [N/m].
        r0: Rest length overriding the description's [m].
        q0: Initial configuration (default: standing on four feet at the springs' rest length).
        v0: Initial velocity (default: zero).
        config: Other physical settings (:class:`WorldConfig`); ``dt`` overrides ``config.dt``.
        gui: Open the PyBullet GUI instead of DIRECT.
        terrain: Uneven ground instead of the plane: an object with ``build(client_id) -> body_id`` (e.g.
            :class:`sim.terrain.Terrain`); its body gets the plane's contact settings.
    """

    def __init__(self, desc: RobotDescription | str, dt: float = 1e-3,
                 springs: Literal["exact", "polynomial"] | JointSprings | None = "exact",
                 k_alpha: float | None = None, k_r: float | None = None, r0: float | None = None,
                 q0: ArrayLike | None = None, v0: ArrayLike | None = None,
                 config: WorldConfig | None = None, gui: bool = False, terrain: Any = None) -> None:
        if not (np.isfinite(dt) and dt > 0):
            raise ParameterError(f"dt must be a positive time step [s], got {dt!r}")
        cfg = config or WorldConfig()
        self.config = WorldConfig(**{**cfg.__dict__, "dt": float(dt)})
        self.robot = RobotModel(desc)
        self.desc = desc = self.robot.desc
        if isinstance(springs, str):
            self.springs: JointSprings | None = JointSprings(desc, k_alpha, k_r, r0, mode=springs)  # type: ignore[arg-type]
        elif springs is None or isinstance(springs, JointSprings):
            self.springs = springs
        else:
            raise ParameterError(f"springs must be 'exact', 'polynomial', a JointSprings or None, got {springs!r}")
        self.terrain = terrain
        self._impulse: list[float] | None = None
        self._cid = pb.connect(pb.GUI if gui else pb.DIRECT)
        if self._cid < 0:
            raise SimulationError("cannot connect to PyBullet")
        try:
            self._setup()
        except Exception:
            pb.disconnect(self._cid)
            raise
        self.reset(q0 if q0 is not None else self.default_q0(), v0)

    # ------------------------------------------------------------------ set-up
    def _setup(self) -> None:
        c, cfg, cid = self.config, self.config, self._cid
        pb.resetSimulation(physicsClientId=cid)
        pb.setGravity(0, 0, -c.gravity, physicsClientId=cid)
        pb.setPhysicsEngineParameter(fixedTimeStep=c.dt, numSubSteps=0, numSolverIterations=c.solver_iterations,
                                     deterministicOverlappingPairs=1, physicsClientId=cid)
        if self.terrain is None:
            plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=cid)
            self.ground = pb.createMultiBody(0, plane, physicsClientId=cid)
        else:
            self.ground = int(self.terrain.build(cid))
        pb.changeDynamics(self.ground, -1, lateralFriction=1.0, rollingFriction=0.0, spinningFriction=0.0,
                          restitution=0.0, contactStiffness=1e30, contactDamping=0.0, physicsClientId=cid)
        #: +1, or -1 where Bullet reports this ground's friction on the robot with the wrong sign (see
        #: :func:`_friction_report_sign`).
        self._friction_sign = 1.0 if self.terrain is None else _friction_report_sign(self.terrain)
        self._signs: dict[tuple[int, str], float] = {}  # friction report sign per shape kind of other bodies
        try:
            self.body = pb.loadURDF(self.desc.urdf, useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE,
                                    physicsClientId=cid)
        except pb.error as exc:
            raise SimulationError(f"PyBullet cannot load {self.desc.urdf!r}: {exc}") from exc
        n = pb.getNumJoints(self.body, physicsClientId=cid)
        by_name: dict[str, int] = {}
        link_by_name: dict[str, int] = {}
        for i in range(n):
            info = pb.getJointInfo(self.body, i, physicsClientId=cid)
            by_name[info[1].decode()] = i
            link_by_name[info[12].decode()] = i
        missing = [j for j in self.robot.joint_names if j not in by_name]
        if missing:
            raise SimulationError(f"joints {missing} of {self.desc.name!r} not found in PyBullet's model "
                                  f"(PyBullet joints: {sorted(by_name)})")
        #: PyBullet joint index of each entry of q (mapped by name).
        self.joint_indices = [by_name[j] for j in self.robot.joint_names]
        self._act = self.joint_indices[3:]
        self._link_by_name = link_by_name
        #: PyBullet link index of the trunk (the child of the pitch joint).
        self.trunk_link = self.joint_indices[2]
        feet = self.desc.leg_names
        self._foot_link = {link_by_name[self.desc.legs[leg].foot_link]: k for k, leg in enumerate(feet)}
        mu = float(cfg.mu)
        for link in range(-1, n):
            pb.changeDynamics(self.body, link, lateralFriction=mu, rollingFriction=0.0, spinningFriction=0.0,
                              restitution=0.0, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                              contactStiffness=cfg.contact_stiffness, contactDamping=cfg.contact_damping,
                              physicsClientId=cid)
        movable = self.joint_indices
        pb.setJointMotorControlArray(self.body, movable, pb.VELOCITY_CONTROL, forces=[0.0] * len(movable),
                                     physicsClientId=cid)
        self._limits = np.array(self.desc.torque_limit_vector())
        na = len(self._act)
        self._tau_motor = np.zeros(na)
        self._tau_spring = np.zeros(na)
        self._q = np.zeros(len(movable))
        self._v = np.zeros(len(movable))
        self._forces = np.zeros((len(feet), 2))
        self._contact = np.zeros(len(feet), dtype=bool)
        self._body_contact = False
        self._t = 0.0

    def default_q0(self) -> Array:
        """Standing on four feet, level trunk, hips at the springs' rest length above the foot centres."""
        r0 = self.springs.params.r0 if self.springs is not None else float(self.desc.springs["r0"])
        return self.robot.stance_configuration(np.array([0.0, r0 + self.desc.foot_radius, 0.0]))

    # ------------------------------------------------------------------ state
    def reset(self, q: ArrayLike, v: ArrayLike | None = None, t: float = 0.0) -> None:
        """Teleport the robot to (q, v) (11,) and set the clock to ``t`` [s]."""
        qq = np.asarray(q, dtype=float)
        vv = np.zeros_like(qq) if v is None else np.asarray(v, dtype=float)
        if qq.shape != (self.robot.nq,) or vv.shape != (self.robot.nv,):
            raise ParameterError(f"q and v must have shape ({self.robot.nq},) in order {self.robot.joint_names}, "
                                 f"got {qq.shape} and {vv.shape}")
        for j, qi, vi in zip(self.joint_indices, qq, vv):
            pb.resetJointState(self.body, j, float(qi), float(vi), physicsClientId=self._cid)
        self._t = float(t)
        self._tau_motor[:] = 0.0
        pb.performCollisionDetection(physicsClientId=self._cid)
        self._fetch()
        self._forces[:] = 0.0  # no force has acted yet (Bullet would report the previous step's)
        self._contact[:] = False
        self._tau_spring[:] = self.spring_torques(self._q)

    def _fetch(self) -> None:
        cid = self._cid
        js = pb.getJointStates(self.body, self.joint_indices, physicsClientId=cid)
        self._q[:] = [s[0] for s in js]
        self._v[:] = [s[1] for s in js]
        self._forces[:] = 0.0
        self._contact[:] = False
        self._body_contact = False
        for cp in pb.getContactPoints(bodyA=self.body, physicsClientId=cid):  # the ground and every other body
            if cp[2] == self.body:  # the robot's own links
                continue
            k = self._foot_link.get(cp[3])
            if k is None:  # trunk or knee: only a real touch counts (Bullet also lists near points)
                if cp[9] > 0.0 or cp[8] < 0.0:
                    self._body_contact = True
                continue
            # contactNormalOnB points from the ground (B) to the robot (A): the force on the robot is
            # normalForce * n; lateralFriction{1,2} are signed magnitudes along lateralFrictionDir{1,2}
            # acting on A as well (checked in tests/integration/test_world.py against momentum balance).
            sign = self._friction_sign if cp[2] == self.ground else self._sign_of(cp[2], cp[4])
            fn, f1, f2, n, d1, d2 = cp[9], cp[10], cp[12], cp[7], cp[11], cp[13]  # floats: x and z only
            self._forces[k, 0] += fn * n[0] + sign * (f1 * d1[0] + f2 * d2[0])
            self._forces[k, 1] += fn * n[2] + sign * (f1 * d1[2] + f2 * d2[2])
            if cp[9] > 0.0:
                self._contact[k] = True

    @property
    def client(self) -> int:
        """The PyBullet physics client id: bodies added with PyBullet's own API (boxes, stairs, ramps) are felt by
        the feet like the ground, and a trunk or knee touching one is a fall."""
        return self._cid

    def _sign_of(self, body: int, link: int) -> float:
        """The friction report sign of a contact with ``body``'s ``link`` (see :func:`_friction_report_sign`),
        measured once per kind of collision shape (it depends on the pair of shapes, not on the body)."""
        shapes = pb.getCollisionShapeData(body, link, physicsClientId=self._cid)
        if not shapes:
            return 1.0
        geom, dims, fname = int(shapes[0][2]), tuple(shapes[0][3]), shapes[0][4]
        key = (geom, fname.decode() if isinstance(fname, bytes) else str(fname))
        if key not in self._signs:
            self._signs[key] = _shape_friction_sign(geom, dims, key[1])
        return self._signs[key]

    def read(self) -> RobotState:
        """The current state and foot force sensors (copies)."""
        return RobotState(self._t, self._q.copy(), self._v.copy(), self._forces.copy(), self._contact.copy(),
                          self._body_contact, self._tau_motor.copy(), self._tau_spring.copy(),
                          tuple(self.desc.leg_names))

    @property
    def t(self) -> float:
        """Simulation time [s]."""
        return self._t

    @property
    def dt(self) -> float:
        """Time step [s]."""
        return self.config.dt

    def spring_torques(self, q: ArrayLike) -> Array:
        """Joint spring torques (8,) [N m] at the full configuration q (11,) (zeros without springs)."""
        if self.springs is None:
            return np.zeros(len(self._act))
        return self.springs.torques(np.asarray(q, dtype=float)[3:])

    # ------------------------------------------------------------------ stepping
    def apply(self, tau: ArrayLike | None = None, steps: int = 1) -> None:
        """Apply motor torques (8,) [N m] (``desc.joint_names`` order) and advance ``steps`` steps.

        Each step sends ``τ_motor + τ_spring(q) - b q̇`` as joint torques and calls ``stepSimulation``;
        springs and friction are re-evaluated at every step, ``τ_motor`` is held.
        """
        if tau is None:
            self._tau_motor[:] = 0.0
        else:
            t = np.asarray(tau, dtype=float)
            if t.shape != self._tau_motor.shape:
                raise ParameterError(f"tau must have shape {self._tau_motor.shape} in order {self.desc.joint_names}, "
                                     f"got {t.shape}")
            if not np.isfinite(t).all():
                raise SimulationError(f"non-finite motor torque {t}")
            if self.config.clip_torques:
                np.clip(t, -self._limits, self._limits, out=self._tau_motor)
            else:
                self._tau_motor[:] = t
        b = self.config.joint_friction
        for _ in range(int(steps)):
            self._tau_spring[:] = self.spring_torques(self._q)
            total = self._tau_motor + self._tau_spring - b * self._v[3:]
            pb.setJointMotorControlArray(self.body, self._act, pb.TORQUE_CONTROL, forces=total.tolist(),
                                         physicsClientId=self._cid)
            if self._impulse is not None:
                self._push()
            pb.stepSimulation(physicsClientId=self._cid)
            self._t += self.config.dt
            self._fetch()
        if not np.isfinite(self._q).all():
            raise SimulationError(f"simulation diverged at t = {self._t:.4f} s: q = {self._q}")

    # ------------------------------------------------------------------ disturbance hooks
    def apply_impulse(self, impulse: ArrayLike, point: ArrayLike | None = None) -> None:
        """Push the trunk with ``impulse`` = (J_x, J_z) [N s] (world frame) during the next physics step.

        Applied as the force J / dt at ``point`` (world (x, z) [m]; default: the trunk link's CoM).
        """
        j = np.asarray(impulse, dtype=float)
        if j.shape != (2,) or not np.all(np.isfinite(j)):
            raise ParameterError(f"impulse must be a finite [J_x, J_z] [N s], got {impulse!r}")
        pt = None if point is None else np.asarray(point, dtype=float)
        if pt is not None and (pt.shape != (2,) or not np.all(np.isfinite(pt))):
            raise ParameterError(f"point must be a finite world [x, z] [m], got {point!r}")
        self._impulse = [float(j[0]), float(j[1])] + ([] if pt is None else [float(pt[0]), float(pt[1])])

    def _push(self) -> None:
        jx, jz, *pt = self._impulse  # type: ignore[misc]
        self._impulse = None
        pos = [pt[0], 0.0, pt[1]] if pt else self.link_com(self.trunk_link).tolist()
        dt = self.config.dt
        pb.applyExternalForce(self.body, self.trunk_link, [jx / dt, 0.0, jz / dt], pos, pb.WORLD_FRAME,
                              physicsClientId=self._cid)

    def has_link(self, name: str) -> bool:
        """Whether the URDF has a link ``name``."""
        return name in self._link_by_name

    def link_index(self, link: str | int) -> int:
        """PyBullet index of the link ``link`` (a name or an index)."""
        if isinstance(link, (int, np.integer)):
            return int(link)
        try:
            return self._link_by_name[link]
        except KeyError:
            raise ParameterError(f"unknown link {link!r}; expected one of {sorted(self._link_by_name)}") from None

    def link_com(self, link: str | int) -> Array:
        """World position (x, y, z) [m] of a link's CoM."""
        return np.array(pb.getLinkState(self.body, self.link_index(link), physicsClientId=self._cid)[0])

    def link_dynamics(self, link: str | int) -> tuple[float, Array]:
        """PyBullet's (mass [kg], local inertia diagonal [kg m^2]) of a link."""
        info = pb.getDynamicsInfo(self.body, self.link_index(link), physicsClientId=self._cid)
        return float(info[0]), np.array(info[2], dtype=float)

    def set_link_dynamics(self, link: str | int, mass: float | None = None,
                          inertia: ArrayLike | None = None) -> None:
        """Change a link's mass [kg] and / or local inertia diagonal [kg m^2] in the plant only."""
        kw: dict[str, Any] = {}
        if mass is not None:
            if not (np.isfinite(mass) and mass > 0):
                raise ParameterError(f"mass of link {link!r} must be > 0 kg, got {mass!r}")
            kw["mass"] = float(mass)
        if inertia is not None:
            d = np.asarray(inertia, dtype=float)
            if d.shape != (3,) or not np.all(np.isfinite(d)) or np.any(d < 0):
                raise ParameterError(f"inertia of link {link!r} must be a diagonal of 3 values >= 0, got {inertia!r}")
            kw["localInertiaDiagonal"] = d.tolist()
        pb.changeDynamics(self.body, self.link_index(link), physicsClientId=self._cid, **kw)

    def close(self) -> None:
        """Disconnect from PyBullet (idempotent)."""
        if getattr(self, "_cid", -1) >= 0:
            try:
                pb.disconnect(self._cid)
            except pb.error:
                pass
            self._cid = -1

    def __enter__(self) -> PyBulletWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover
        try:
            self.close()
        except Exception:
            pass


def _probe_friction_sign(build: Any, x: float, z_top: float, what: str) -> float:
    """The sign of the friction ``getContactPoints(bodyA=sphere, bodyB=body)`` reports on a sphere pushed along +x
    over the static body ``build(cid)`` makes (top at ``z_top`` over ``x``), in a scratch client: +1 if it is the
    force on the sphere, −1 if it is the force on the body."""
    cid = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(0, 0, -9.81, physicsClientId=cid)
        body = int(build(cid))
        pb.changeDynamics(body, -1, lateralFriction=1.0, physicsClientId=cid)
        r = 0.01
        ball = pb.createMultiBody(0.1, pb.createCollisionShape(pb.GEOM_SPHERE, radius=r, physicsClientId=cid),
                                  basePosition=[x, 0.0, z_top + r], physicsClientId=cid)
        pb.changeDynamics(ball, -1, lateralFriction=0.5, physicsClientId=cid)
        fx = 0.0  # the reported friction along x, summed over the steps (a height field's contacts flicker)
        for _ in range(30):  # 1 N against at most 0.49 N of friction: it slides along +x
            pos = pb.getBasePositionAndOrientation(ball, physicsClientId=cid)[0]
            pb.applyExternalForce(ball, -1, [1.0, 0.0, 0.0], pos, pb.WORLD_FRAME, physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)
            cps = pb.getContactPoints(bodyA=ball, bodyB=body, physicsClientId=cid)
            fx += sum(cp[10] * cp[11][0] + cp[12] * cp[13][0] for cp in cps)
        if abs(fx) < 1e-3:
            raise SimulationError(f"friction probe on {what} saw no friction (f_x = {fx!r} N)")
        return 1.0 if fx < 0.0 else -1.0
    finally:
        pb.disconnect(cid)


def _shape_friction_sign(geom: int, dims: tuple[float, ...], filename: str) -> float:
    """:func:`_probe_friction_sign` on a static body of one collision shape of kind ``geom`` (PyBullet's GEOM_*,
    with ``getCollisionShapeData``'s dimensions): a box, sphere, cylinder, capsule, plane or mesh; +1 for a kind
    the probe cannot rebuild (the contact normal, which carries a riser's push, is right either way)."""
    def build(cid: int) -> int:
        if geom == pb.GEOM_BOX:
            shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[1.0, 1.0, 0.05], physicsClientId=cid)
        elif geom == pb.GEOM_SPHERE:
            shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=1.0, physicsClientId=cid)
        elif geom in (pb.GEOM_CYLINDER, pb.GEOM_CAPSULE):
            shape = pb.createCollisionShape(geom, radius=1.0, height=0.1, physicsClientId=cid)
        elif geom == pb.GEOM_PLANE:
            shape = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=cid)
        else:
            shape = pb.createCollisionShape(pb.GEOM_MESH, fileName=filename, meshScale=list(dims[:3]),
                                            physicsClientId=cid)
        return pb.createMultiBody(0, shape, physicsClientId=cid)

    if geom not in (pb.GEOM_BOX, pb.GEOM_SPHERE, pb.GEOM_CYLINDER, pb.GEOM_CAPSULE, pb.GEOM_PLANE, pb.GEOM_MESH):
        return 1.0
    cid = pb.connect(pb.DIRECT)
    try:  # the top of the probe body under x = 0 (its AABB; the shapes above are flat or round on top there)
        top = float(pb.getAABB(build(cid), physicsClientId=cid)[1][2]) if geom != pb.GEOM_PLANE else 0.0
    finally:
        pb.disconnect(cid)
    return _probe_friction_sign(build, 0.0, top, f"a shape of kind {geom}")


def _friction_report_sign(terrain: Any) -> float:
    """+1 if ``getContactPoints(bodyA=robot, bodyB=ground)`` reports the friction on the robot, -1 if it
    reports the friction on the ground.

    Bullet orders a contact manifold by shape type; when the ground is the manifold's first body (a sphere on
    a box or a height field, not on a plane) PyBullet swaps the normal and the points for the caller's order
    but not the lateral friction, whose reported force then has the wrong sign (the physics is right: plane
    and box floors give the same motion to the digit).  Measured here, not assumed: a sphere pushed along +x
    slides on the terrain's flat floor (x < ``x_start``) in a scratch client, where friction must point to −x.
    """
    x = float(terrain.x0) - 0.5
    return _probe_friction_sign(terrain.build, x, terrain.height(x), f"the {terrain.kind!r} terrain")
