"""PyBulletWorld vs Pinocchio and vs the reduced model (issue 4, items 4 and 5).

Numbers reported by ``pytest -s``: mass-matrix / inverse-dynamics mismatch, passive standing height.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pybullet as pb
import pytest

from sim import PyBulletWorld
from sim.world import WorldConfig
from wbc_modes.errors import ParameterError
from wbc_modes.robot import JointSprings, RobotModel
from wbc_modes.robot import description as robots

RNG = np.random.default_rng(3)
G = 9.81


@pytest.fixture(scope="module")
def eq():
    return robots.load("elastic_quadruped")


@pytest.fixture(scope="module")
def world(eq):
    w = PyBulletWorld(eq, dt=1e-3)
    yield w
    w.close()


def _random_q(n=5):
    return [np.concatenate([RNG.uniform([-0.5, -0.2, -1.0], [0.5, 0.5, 1.0]), RNG.uniform(-2.5, 2.5, 8)])
            for _ in range(n)]


@pytest.mark.parametrize("name", ["elastic_quadruped", "solo8"])
def test_mass_matrix_and_inverse_dynamics_match_pinocchio(name):
    desc = robots.load(name)
    with PyBulletWorld(desc, springs=None) as w:
        robot, cid, body = w.robot, w._cid, w.body
        # PyBullet's coordinates are its movable joints in URDF order; map them by name to ours
        pb_names = [pb.getJointInfo(body, i, physicsClientId=cid)[1].decode()
                    for i in range(pb.getNumJoints(body, physicsClientId=cid))
                    if pb.getJointInfo(body, i, physicsClientId=cid)[2] != pb.JOINT_FIXED]
        perm = [pb_names.index(n) for n in robot.joint_names]  # our coordinate i is PyBullet's perm[i]
        worst_M = worst_id = 0.0
        for q in _random_q():
            v, a = RNG.uniform(-3, 3, 11), RNG.uniform(-10, 10, 11)
            qb, vb, ab = (np.empty(11) for _ in range(3))
            qb[perm], vb[perm], ab[perm] = q, v, a
            Mb = np.array(pb.calculateMassMatrix(body, qb.tolist(), physicsClientId=cid))[np.ix_(perm, perm)]
            tb = np.array(pb.calculateInverseDynamics(body, qb.tolist(), vb.tolist(), ab.tolist(),
                                                      physicsClientId=cid))[perm]
            worst_M = max(worst_M, np.abs(Mb - robot.mass_matrix(q)).max())
            worst_id = max(worst_id, np.abs(tb - robot.rnea(q, v, a)).max())
        print(f"\n{name}: max |M_pin - M_bullet| = {worst_M:.2e}, max |rnea - calculateInverseDynamics| = {worst_id:.2e}")
        assert worst_M <= 1e-9 and worst_id <= 1e-9


@pytest.mark.parametrize("name", ["elastic_quadruped", "solo8"])
def test_foot_positions_and_total_mass_agree(name):
    desc = robots.load(name)
    with PyBulletWorld(desc, springs=None) as w:
        cid, body = w._cid, w.body
        mass = sum(pb.getDynamicsInfo(body, i, physicsClientId=cid)[0]
                   for i in range(pb.getNumJoints(body, physicsClientId=cid)))
        assert mass == pytest.approx(desc.total_mass, abs=1e-4)
        if name == "elastic_quadruped":
            assert mass == pytest.approx(4.53, abs=1e-12)
        links = {pb.getJointInfo(body, i, physicsClientId=cid)[12].decode(): i
                 for i in range(pb.getNumJoints(body, physicsClientId=cid))}
        for q in _random_q(3):
            w.reset(q)
            pos = w.robot.foot_positions(q)
            for k, leg in enumerate(desc.leg_names):
                ls = pb.getLinkState(body, links[desc.legs[leg].foot_frame], computeForwardKinematics=True,
                                     physicsClientId=cid)
                # URDF link frame; getLinkState reports in single precision (float32: ~1e-8 m here)
                assert np.array(ls[4])[[0, 2]] == pytest.approx(pos[k], abs=1e-7)
            assert w.read().q == pytest.approx(q, abs=1e-12)


def test_world_settings(world, eq):
    cid, body = world._cid, world.body
    g = pb.getDynamicsInfo(world.ground, -1, physicsClientId=cid)
    for k in world._foot_link:
        info = pb.getDynamicsInfo(body, k, physicsClientId=cid)
        assert info[1] * g[1] == pytest.approx(1.0)  # Bullet multiplies frictions: μ = 1
        assert info[8] + g[8] == pytest.approx(10.0)  # dampings add
        assert 1 / (1 / info[9] + 1 / g[9]) == pytest.approx(1e6)  # stiffnesses in series
        assert info[5] == 0.0 and info[6] == 0.0 and info[7] == 0.0  # restitution, rolling, spinning
    assert world.dt == 1e-3 and world.config.joint_friction == 0.025
    # no self-collision: standing, the overlapping left / right legs do not touch each other
    world.reset(world.default_q0())
    world.apply(np.zeros(8), steps=5)
    assert pb.getContactPoints(bodyA=body, bodyB=body, physicsClientId=cid) == ()
    assert pb.getPhysicsEngineParameters(physicsClientId=cid)["fixedTimeStep"] == pytest.approx(1e-3)


def test_free_fall_base_joints_free_no_damping(eq):
    """No springs, high in the air: z follows semi-implicit Euler free fall exactly, joints stay put."""
    with PyBulletWorld(eq, springs=None) as w:
        q0 = w.default_q0()
        q0[1] = 2.0
        v0 = np.zeros(11)
        v0[0] = 0.5  # no pitch rate: a rotating trunk would swing the legs (centrifugal)
        w.reset(q0, v0)
        n = 200
        w.apply(np.zeros(8), steps=n)
        s = w.read()
        dt = w.dt
        assert s.t == pytest.approx(n * dt)
        # the CoM of the whole robot falls at g; its horizontal momentum is conserved (a linear damping
        # of Bullet's default 0.04 1/s would lose 0.8 % in 0.2 s)
        M0 = w.robot.mass_matrix(q0)
        M1 = w.robot.mass_matrix(s.q)
        m = w.robot.total_mass
        assert (M1 @ s.v)[0] == pytest.approx((M0 @ v0)[0], rel=1e-6)
        assert (M1 @ s.v)[1] == pytest.approx(-m * G * n * dt, rel=1e-6)
        assert s.q[3:] == pytest.approx(q0[3:], abs=1e-6)  # no motor holds or moves the joints
        assert not s.contact.any() and not s.body_contact and np.all(s.foot_forces == 0)


def test_joint_torques_springs_and_friction_reach_the_dynamics(world):
    """One step in the air: Δv/dt = ABA(q, v, τ_motor + τ_spring(q) - b q̇) (semi-implicit Euler)."""
    q0 = world.default_q0()
    q0[1] += 0.5
    v0 = RNG.uniform(-1, 1, 11)
    world.reset(q0, v0)
    tau = RNG.uniform(-2, 2, 8)
    world.apply(tau)
    s = world.read()
    tk = world.springs.torques(q0[3:])
    assert s.tau_spring == pytest.approx(tk) and s.tau_motor == pytest.approx(tau)
    r = world.robot
    T = np.concatenate([np.zeros(3), tau + tk - 0.025 * v0[3:]])
    a = pin.aba(r.model, r.data, q0, v0, T)
    assert (s.v - v0) / world.dt == pytest.approx(a, rel=1e-9, abs=1e-8)
    assert s.q == pytest.approx(q0 + world.dt * s.v, abs=1e-14)


def test_foot_force_sensor_momentum_balance(world):
    """Σ_feet F dt = Δ(total linear momentum) + m g T: the sensor's sign and frame are right."""
    _momentum_balance(world)


@pytest.mark.parametrize("ground", [{"terrain": "step", "step_height": 0.02}, {"terrain": "slope", "slope_deg": 3.0},
                                    {"terrain": "heightfield", "rms": 0.005}])
def test_foot_force_sensor_momentum_balance_on_terrain(eq, ground):
    """The same balance on a terrain's flat floor: Bullet reports a box floor's friction with the wrong sign
    (a sphere on a box, unlike on a plane), which the world measures and undoes (``_friction_report_sign``)."""
    from sim.disturbances import Ground
    from sim.terrain import Terrain

    w = PyBulletWorld(eq, dt=1e-3, terrain=Terrain(Ground.parse(ground)))
    try:
        _momentum_balance(w)
    finally:
        w.close()


def _momentum_balance(world):
    q0 = world.default_q0()
    q0[1] += 0.02
    v0 = np.zeros(11)
    v0[0], v0[2] = 0.4, 0.5  # forward speed and pitch rate: the feet land and slide/stick with friction
    world.reset(q0, v0)
    r = world.robot
    s = world.read()
    p0 = (r.mass_matrix(s.q) @ s.v)[:2]
    impulse = np.zeros(2)
    n = 500
    saw_friction = 0.0
    for _ in range(n):
        world.apply(np.zeros(8))
        s = world.read()
        impulse += s.foot_forces.sum(0) * world.dt
        saw_friction = max(saw_friction, np.abs(s.foot_forces[:, 0]).max())
    assert not s.body_contact
    p1 = (r.mass_matrix(s.q) @ s.v)[:2]
    expected = p1 - p0 + np.array([0.0, r.total_mass * G * n * world.dt])
    assert saw_friction > 1.0
    assert impulse == pytest.approx(expected, abs=2e-3 * np.abs(expected).max())
    # friction within the cone μ = 1
    assert np.all(np.abs(s.foot_forces[:, 0]) <= s.foot_forces[:, 1] + 1e-6)


def _static_equilibrium(robot: RobotModel, springs: JointSprings, feet_x: dict, guess: np.ndarray) -> np.ndarray:
    """Full-model static equilibrium x_b with the feet fixed where they are: g(q) = S^T τ_k(q) + J^T λ.

    The joint rows give each leg's contact force, λ = J_q^{-T} (g_q - τ_k); the base rows then read
    g_b = J_b^T λ, three equations in x_b solved by Newton.  J is the Jacobian of the contact points (the
    bottom of the foot spheres): the friction force's 5 mm lever about the foot centre shifts z by 0.02 mm.
    """
    rho = robot.desc.foot_radius

    def contact_point_jacobian(q):
        # the ground force acts at the sphere's lowest point, rho below the foot centre: v_c = v_f + ω × r
        pin.computeJointJacobians(robot.model, robot.data, q)
        pin.updateFramePlacements(robot.model, robot.data)
        rows = []
        for leg in robot.desc.leg_names:
            Jf = pin.getFrameJacobian(robot.model, robot.data, robot.foot_frame_ids[leg], pin.LOCAL_WORLD_ALIGNED)
            rows += [Jf[0] - rho * Jf[4], Jf[2]]
        return np.array(rows)

    def residual(xb):
        q = robot.stance_configuration(xb, feet_x)
        J = contact_point_jacobian(q)
        g = robot.gravity(q)
        lam = np.linalg.solve(J[:, 3:].T, g[3:] - springs.torques(q[3:]))
        return g[:3] - J[:, :3].T @ lam

    xb = np.array(guess, dtype=float)
    for _ in range(20):  # Newton with a central-difference Jacobian
        r = residual(xb)
        if np.abs(r).max() < 1e-10:
            break
        K = np.column_stack([(residual(xb + 1e-7 * e) - residual(xb - 1e-7 * e)) / 2e-7 for e in np.eye(3)])
        xb = xb - np.linalg.solve(K, r)
    assert np.abs(residual(xb)).max() < 1e-9
    return xb


def test_passive_standing_settles_at_the_predicted_height(world, eq):
    """No motor torque, four feet down: the springs alone hold the robot.

    Reduced model: with four feet down both pairs act (twice U_k), so the trunk stands at
    ``z = r0 - m g / (4 k_r)`` plus the foot radius (the springs measure from the foot-sphere centres):
    0.21 - 4.3*9.81/2600 + 0.005 = 0.19878 m for the paper's m = 4.3 kg (0.19791 m with the whole 4.53 kg
    on the springs, 0.20068 m with only trunk + shoulders, 3.794 kg).  The full robot differs because the
    thigh / shank weights are carried partly by the ground directly and partly through the joints, and
    because the contact penetrates by F/k + slop ≈ 11 N / 1e6 N/m + 0.01 mm ≈ 0.02 mm.  Expected: within that
    bracket, and within 0.05 mm of the full model's static equilibrium (Pinocchio + the same springs).
    """
    world.reset(world.default_q0())
    world.apply(np.zeros(8), steps=3500)
    s = world.read()
    robot = world.robot
    assert s.contact.all() and not s.body_contact
    assert np.abs(s.v).max() < 1e-3  # settled (the slowest mode decays in ≈ 0.4 s)
    assert s.foot_forces[:, 1].sum() == pytest.approx(robot.total_mass * G, rel=2e-3)
    z = s.q[1]
    rho, r0, kr = eq.foot_radius, 0.21, 650.0
    z_red = {m: r0 + rho - m * G / (4 * kr) for m in (4.3, 4.53, 3.794)}
    pos = robot.foot_positions(s.q)
    penetration = rho - pos[:, 1].mean()
    xb = _static_equilibrium(robot, world.springs, {leg: pos[k, 0] for k, leg in enumerate(eq.leg_names)}, s.q[:3])
    z_full = xb[1] - penetration
    print(f"\npassive standing: PyBullet z = {z:.6f} m; full-model static equilibrium {z_full:.6f} m; "
          f"reduced model (2 pairs, +foot radius) {z_red[4.3]:.5f} m for m = 4.3 kg "
          f"[{z_red[4.53]:.5f}, {z_red[3.794]:.5f}] for m in [4.53, 3.794] kg; penetration {penetration * 1e3:.3f} mm; "
          f"φ = {s.q[2]:.2e} rad")
    # the contact spring's F/k, plus up to Bullet's contact slop of 1e-5 m (it creeps back over seconds)
    f_over_k = s.foot_forces[0, 1] / 1e6
    assert f_over_k - 2e-6 < penetration < f_over_k + 1.2e-5
    assert z == pytest.approx(z_full, abs=1e-5)
    assert z_red[4.53] < z < z_red[3.794]
    assert z == pytest.approx(z_red[4.3], abs=1e-3)
    assert abs(s.q[2]) < 1e-4 and abs(s.q[0]) < 1e-4


def test_polynomial_springs_stand_like_exact(eq):
    with PyBulletWorld(eq, springs="polynomial") as w:
        w.apply(np.zeros(8), steps=1500)
        s = w.read()
    assert s.contact.all() and not s.body_contact
    assert s.q[1] == pytest.approx(0.199, abs=1.5e-3)


def test_without_springs_the_robot_falls_and_it_is_detected(eq):
    """k = 0 baseline: landing at 1 m/s without springs, the legs buckle and the knees / trunk hit."""
    with PyBulletWorld(eq, springs=None) as w:
        q0 = w.default_q0()
        q0[1] = 0.3
        v0 = np.zeros(11)
        v0[0] = 1.0
        w.reset(q0, v0)
        assert w.spring_torques(q0) == pytest.approx(np.zeros(8))
        fell = False
        for _ in range(100):
            w.apply(np.zeros(8), steps=10)
            if w.read().body_contact:
                fell = True
                break
        assert fell and w.read().q[1] < 0.15


def test_solo8_stands_on_its_springs():
    d = robots.load("solo8")
    with PyBulletWorld(d) as w:
        w.apply(np.zeros(8), steps=1500)
        s = w.read()
    assert s.contact.all() and not s.body_contact
    assert s.foot_forces[:, 1].sum() == pytest.approx(2.1778 * G, rel=2e-2)


def test_torque_limits_and_errors(world):  # the tick time is measured in bench/bench_controller.py
    world.reset(world.default_q0())
    world.apply(np.full(8, 100.0))
    assert world.read().tau_motor == pytest.approx(np.full(8, 10.0))
    with pytest.raises(ParameterError, match=r"tau must have shape \(8,\)"):
        world.apply(np.zeros(7))
    with pytest.raises(ParameterError, match="q and v must have shape"):
        world.reset(np.zeros(5))
    assert WorldConfig().contact_stiffness == 1e6
