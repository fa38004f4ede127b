"""RobotModel (Pinocchio): dynamics terms, feet, contact Jacobians, J̇v, name mapping, lumped inertia (item 2)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from wbc_modes.errors import ParameterError
from wbc_modes.params import SagittalParams
from wbc_modes.reduced.model import ReducedModel
from wbc_modes.robot import RobotModel
from wbc_modes.robot import description as robots

RNG = np.random.default_rng(42)


@pytest.fixture(scope="module", params=["elastic_quadruped", "solo8"])
def robot(request):
    return RobotModel(robots.load(request.param))


@pytest.fixture(scope="module")
def eq():
    return RobotModel(robots.load("elastic_quadruped"))


def _rand(robot, n=3):
    out = []
    for _ in range(n):
        q = np.concatenate([RNG.uniform([-0.3, 0.1, -0.4], [0.3, 0.3, 0.4]), RNG.uniform(-1.5, 1.5, 8)])
        out.append((q, RNG.uniform(-2, 2, robot.nv), RNG.uniform(-3, 3, robot.nv)))
    return out


def test_total_mass_and_sizes(robot):
    assert robot.nq == robot.nv == 11
    assert robot.total_mass == pytest.approx(robot.desc.total_mass, abs=1e-4)
    if robot.desc.name == "elastic_quadruped":
        assert robot.total_mass == pytest.approx(4.53, abs=1e-12)


def test_mass_matrix_h_and_gravity_are_consistent_with_rnea(robot):
    for q, v, a in _rand(robot):
        M = robot.mass_matrix(q)
        assert np.allclose(M, M.T) and np.all(np.linalg.eigvalsh(M) > 0)
        h = robot.nonlinear_effects(q, v)
        assert robot.rnea(q, v, a) == pytest.approx(M @ a + h, abs=1e-10)
        assert robot.gravity(q) == pytest.approx(robot.rnea(q, np.zeros(11), np.zeros(11)), abs=1e-12)
        # gravity on the base: total weight on z, nothing on x
        assert robot.gravity(q)[:2] == pytest.approx([0.0, robot.total_mass * 9.81])
        # M(q)'s base block is the total mass on x, z
        assert M[0, 0] == pytest.approx(robot.total_mass) and M[1, 1] == pytest.approx(robot.total_mass)


def test_compute_bundles_the_same_terms(robot):
    q, v, _ = _rand(robot, 1)[0]
    d = robot.compute(q, v, ["HR", "FL"])
    assert d.feet == ("HR", "FL")
    assert np.allclose(d.M, robot.mass_matrix(q)) and np.allclose(d.h, robot.nonlinear_effects(q, v))
    assert np.allclose(d.g, robot.gravity(q))
    assert np.allclose(d.J, robot.contact_jacobian(q, ["HR", "FL"]))
    assert np.allclose(d.Jdot_v, robot.contact_jdot_v(q, v, ["HR", "FL"]))
    assert np.allclose(d.foot_pos, robot.foot_positions(q, ["HR", "FL"]))
    assert np.allclose(d.foot_vel, robot.foot_velocities(q, v, ["HR", "FL"]))


def test_mass_terms_bundle_m_h_and_the_centre_of_mass(robot):
    for q, v, _ in _rand(robot, 2):
        M, h, com = robot.mass_terms(q, v)
        assert np.allclose(M, robot.mass_matrix(q), rtol=0, atol=1e-12) and np.array_equal(M, M.T)
        assert np.allclose(h, robot.nonlinear_effects(q, v), rtol=0, atol=1e-12)
        assert np.allclose(com, robot.center_of_mass(q, v), rtol=0, atol=1e-12)


def test_contact_jacobian_matches_finite_differences(robot):
    eps = 1e-6
    for q, v, _ in _rand(robot):
        for feet in (None, ["FL", "HR"], ["HL"]):
            J = robot.contact_jacobian(q, feet)
            n = len(robot.feet_of(feet))
            assert J.shape == (2 * n, 11)
            fd = np.column_stack([
                (robot.foot_positions(q + eps * e, feet) - robot.foot_positions(q - eps * e, feet)).ravel() / (2 * eps)
                for e in np.eye(11)])
            assert J == pytest.approx(fd, abs=1e-8)
            assert robot.foot_velocities(q, v, feet).ravel() == pytest.approx(J @ v, abs=1e-12)


def test_jdot_v_matches_finite_differences(robot):
    eps = 1e-6
    for q, v, _ in _rand(robot):
        feet = ["FR", "HL", "HR"]
        fd = (robot.contact_jacobian(q + eps * v, feet) - robot.contact_jacobian(q - eps * v, feet)) @ v / (2 * eps)
        assert robot.contact_jdot_v(q, v, feet) == pytest.approx(fd, abs=1e-6)


def test_feet_agree_with_the_planar_leg_kinematics(robot):
    for q, _, _ in _rand(robot):
        x, z, phi = q[:3]
        R = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
        pos = robot.foot_positions(q)
        for i, leg in enumerate(robot.desc.leg_names):
            j = robot.desc.leg_joint_indices([leg])
            foot_trunk, _ = robot.legs[leg].fk(q[3:][j])
            assert pos[i] == pytest.approx(np.array([x, z]) + R @ foot_trunk, abs=1e-12)


def test_trunk_pose_twist_and_pitch_sign(robot):
    q, v, _ = _rand(robot, 1)[0]
    tp = robot.trunk(q, v)
    assert tp.x_b == pytest.approx(q[:3], abs=1e-12) and tp.xdot_b == pytest.approx(v[:3], abs=1e-12)
    # phi > 0 is nose up: the front hips rise
    q0 = np.zeros(11)
    q0[2] = 0.1
    T = robot.trunk(q0).T_world_trunk
    assert (T[:3, :3] @ np.array([1.0, 0, 0]))[2] > 0


def test_joint_mapping_is_by_name_not_index():
    """A description whose leg order differs from Pinocchio's still maps every joint correctly."""
    desc = robots.load("elastic_quadruped")
    ref = RobotModel(desc)
    shuffled = dataclasses.replace(desc, leg_names=("HR", "FL", "HL", "FR"))
    r2 = RobotModel(shuffled)
    assert not r2._identity
    q, v, a = _rand(ref, 1)[0]
    perm = [ref.joint_index(n) for n in r2.joint_names]  # r2 coordinate i is ref coordinate perm[i]
    q2, v2, a2 = q[perm], v[perm], a[perm]
    assert r2.mass_matrix(q2) == pytest.approx(ref.mass_matrix(q)[np.ix_(perm, perm)], abs=1e-14)
    assert r2.rnea(q2, v2, a2) == pytest.approx(ref.rnea(q, v, a)[perm], abs=1e-12)
    assert r2.contact_jacobian(q2, ["FL"]) == pytest.approx(ref.contact_jacobian(q, ["FL"])[:, perm], abs=1e-14)
    assert r2.foot_positions(q2, ["HR"]) == pytest.approx(ref.foot_positions(q, ["HR"]))
    d2 = r2.compute(q2, v2, ["FL", "HL"])
    assert d2.h == pytest.approx(ref.nonlinear_effects(q, v)[perm])


def test_lumped_trunk_inertia_is_the_papers_diag_4_3_4_3_0_1(eq):
    lump = eq.lumped_trunk_inertia()
    assert lump.mass == pytest.approx(1.25 + 4 * (0.636 + 0.124))  # 4.29 ≈ 4.3 (shanks neglected)
    assert lump.I_yy == pytest.approx(0.1, abs=0.002)
    assert lump.M_b == pytest.approx(np.diag([4.29, 4.29, lump.I_yy]))
    # locking the hips in the standing posture (thighs tucked towards the CoM) changes I_yy a little
    stand = eq.stance_configuration(np.array([0.0, 0.18, 0.0]))
    assert 0.085 < eq.lumped_trunk_inertia(stand[3:]).I_yy < lump.I_yy


def test_sagittal_params_trot_and_pronk(eq):
    p1 = eq.sagittal_params()
    assert isinstance(p1, SagittalParams)
    assert (p1.m, p1.k_alpha, p1.k_r, p1.a, p1.r0) == pytest.approx((4.29, 10.0, 650.0, 0.165, 0.21))
    assert p1.z_eq == pytest.approx(0.21 - 4.29 * 9.81 / 1300)
    p2 = eq.sagittal_params(pairs_in_stance=2)
    assert (p2.k_alpha, p2.k_r) == (20.0, 1300.0)
    assert eq.sagittal_params(k_alpha=12.0, k_r=700.0, r0=0.2).k_r == 700.0
    with pytest.raises(ParameterError, match="pairs_in_stance"):
        eq.sagittal_params(pairs_in_stance=3)


def test_stance_and_leg_configuration(eq):
    xb = np.array([0.03, 0.17, 0.08])
    feet_x = {"HR": -0.12, "FL": 0.2}
    q = eq.stance_configuration(xb, feet_x, legs=["HR", "FL"])
    pos = eq.foot_positions(q, ["HR", "FL"])
    assert pos == pytest.approx(np.array([[-0.12, 0.005], [0.2, 0.005]]), abs=1e-12)
    assert q[3:][eq.desc.leg_joint_indices(["HL", "FR"])] == pytest.approx(
        [*eq.desc.q_fix["HL"], *eq.desc.q_fix["FR"]])
    # leg_configuration reproduces eq. (5)'s polar coordinates relative to the ground
    red = ReducedModel(SagittalParams.paper())
    p = red.h(xb, feet=pos[[0, 1]])
    qh = eq.leg_configuration("HR", p[0], p[1], phi=xb[2])
    qf = eq.leg_configuration("FL", p[2], p[3], phi=xb[2])
    idx = eq.desc.leg_joint_indices(["HR", "FL"])
    assert np.concatenate([qh, qf]) == pytest.approx(q[3:][idx], abs=1e-10)


def test_errors_name_the_bad_value(eq):
    with pytest.raises(ParameterError, match=r"shape \(11,\)"):
        eq.mass_matrix(np.zeros(10))
    with pytest.raises(ParameterError, match="unknown foot 'XX'"):
        eq.foot_positions(np.zeros(11), ["XX"])
    assert eq.feet_of(["FL_foot", "HR"]) == ("FL", "HR")


def test_the_compiled_symmetrisation_mirrors_the_upper_triangle_of_any_layout():
    """M from CRBA's upper triangle: the kernel equals numpy's mirror bit for bit on column- and row-major input,
    whatever the lower triangle held, and returns a new C-ordered array."""
    from wbc_modes.robot._model_kernel import symmetric_from_upper

    rng = np.random.default_rng(0)
    for order in ("F", "C"):
        A = np.array(rng.normal(size=(11, 11)), order=order)
        ref = np.triu(A) + np.triu(A, 1).T
        out = symmetric_from_upper(A)
        assert np.array_equal(out, ref) and out.flags["C_CONTIGUOUS"] and not np.shares_memory(out, A)
