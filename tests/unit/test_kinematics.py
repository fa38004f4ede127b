"""Planar two-link leg kinematics (wbc_modes.robot.kinematics): FK against Pinocchio for both robots,
IK ∘ FK = id, Jacobians and polar Jacobians against finite differences, all-legs forms against per-leg."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc_modes.errors import ParameterError
from wbc_modes.robot import description as robots
from wbc_modes.robot.kinematics import (
    LegsKinematics,
    leg_fk,
    leg_ik,
    leg_jacobian,
    leg_polar,
    leg_polar_jacobian,
    legs_fk,
    legs_jacobian,
    legs_kinematics,
    legs_polar,
    legs_polar_jacobian,
    pair_configuration,
    pair_polar,
    planar_legs,
    polar_jacobian,
)
from wbc_modes.robot.model import RobotModel

ROBOTS = ["elastic_quadruped", "solo8"]
EPS = 1e-6


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request) -> RobotModel:
    return RobotModel(robots.load(request.param))


def _fd(f, q, eps=EPS):
    """Central differences of f (returning (..., m)) with respect to the last axis of q: (..., m, n)."""
    cols = []
    for e in np.eye(q.shape[-1]):
        cols.append((np.asarray(f(q + eps * e)) - np.asarray(f(q - eps * e))) / (2 * eps))
    return np.stack(cols, axis=-1)


def _random_q(desc, rng, n=4):
    """Configurations (n, 11): random base pose, joints around q_fix and the standing pose."""
    qs = []
    for k in range(n):
        q = np.zeros(11)
        q[:3] = [rng.uniform(-0.2, 0.2), rng.uniform(0.1, 0.4), rng.uniform(-0.4, 0.4)]
        q[3:] = np.array(desc.q_fix_joints()) * (k % 2) + rng.uniform(-0.6, 0.6, 8)
        qs.append(q)
    return qs


def test_planar_leg_fk_and_jacobian_match_pinocchio(robot):
    desc = robot.desc
    rng = np.random.default_rng(11)
    for q in _random_q(desc, rng):
        x, z, phi = q[:3]
        R = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])  # trunk -> world (x, z)
        pos = robot.foot_positions(q)
        T = robot.trunk(q).T_world_trunk
        for i, name in enumerate(desc.leg_names):
            leg = robot.legs[name]
            j = desc.leg_joint_indices([name])
            foot, J = leg.fk(q[3:][j])
            # foot placement of Pinocchio's foot frame expressed in the trunk frame
            p3 = np.linalg.solve(T, np.append(robot.foot_points(q, [name])[0], 1.0))[:3]
            assert foot == pytest.approx(p3[[0, 2]], abs=1e-12)
            assert pos[i] == pytest.approx(np.array([x, z]) + R @ foot, abs=1e-12)
            # the leg columns of the world-frame contact Jacobian are R J
            Jc = robot.contact_jacobian(q, [name])[:, robot.leg_indices([name])]
            assert Jc == pytest.approx(R @ J, abs=1e-12)


def test_straight_leg_functions_match_pinocchio(robot):
    """Both robots are straight 2-link legs; leg_fk is in σ-signed joint angles (Solo: σ = -1)."""
    desc = robot.desc
    rng = np.random.default_rng(12)
    for q in _random_q(desc, rng):
        T = robot.trunk(q).T_world_trunk
        qj = q[3:]
        for name in desc.leg_names:
            leg = robot.legs[name]
            assert leg.u1[0] == 0.0 and leg.u2[0] == 0.0  # the straight-leg design
            l1, l2 = leg.lengths
            hip_knee = qj[desc.leg_joint_indices([name])] * leg.sigma
            p3 = np.linalg.solve(T, np.append(robot.foot_points(q, [name])[0], 1.0))[:3]
            rel = p3[[0, 2]] - np.array(leg.hip)
            assert leg_fk(*hip_knee, l1, l2) == pytest.approx(rel, abs=1e-12)
            beta, r = leg_polar(*hip_knee, l1, l2)
            assert beta == pytest.approx(math.atan2(rel[0], -rel[1]), abs=1e-12)
            assert r == pytest.approx(math.hypot(*rel), abs=1e-12)
            b2, r2 = leg.polar(qj[desc.leg_joint_indices([name])])
            assert (b2, r2) == pytest.approx((beta, r), abs=1e-12)


def test_planar_leg_ik_inverts_fk_on_its_knee_branch(robot):
    rng = np.random.default_rng(13)
    for leg in robot.legs.values():
        L = sum(leg.lengths)
        beta = rng.uniform(-0.8, 0.8, 20)
        r = rng.uniform(0.4 * L, 0.97 * L, 20)
        foot = np.array(leg.hip) + np.stack([r * np.sin(beta), -r * np.cos(beta)], axis=-1)
        q = leg.ik(foot)
        assert np.all((leg.sigma * q[:, 1] < 0) == leg.knee_forward)
        assert leg.fk(q)[0] == pytest.approx(foot, abs=1e-12)
        assert leg.ik(leg.foot(q)) == pytest.approx(q, abs=1e-10)  # and FK then IK returns the angles


def test_straight_leg_ik_inverts_fk_on_both_branches():
    rng = np.random.default_rng(14)
    for l1, l2 in ((0.12, 0.12), (0.16, 0.16), (0.15, 0.11)):
        t1 = rng.uniform(-1.2, 1.2, 40)
        for sign in (-1.0, 1.0):
            t2 = sign * rng.uniform(0.1, 2.8, 40)
            b, r = leg_polar(t1, t2, l1, l2)
            u1, u2 = leg_ik(b, r, sign, l1, l2)
            assert u1 == pytest.approx(t1, abs=1e-10) and u2 == pytest.approx(t2, abs=1e-10)


def test_jacobians_match_finite_differences():
    rng = np.random.default_rng(15)
    for l1, l2 in ((0.12, 0.12), (0.16, 0.12)):
        q = rng.uniform(-1.5, 1.5, (6, 2))
        q[:, 1] = np.sign(q[:, 1]) * np.maximum(np.abs(q[:, 1]), 0.2)  # away from the straight-leg singularity
        fk = lambda x: leg_fk(x[..., 0], x[..., 1], l1, l2)  # noqa: E731
        polar = lambda x: np.stack(leg_polar(x[..., 0], x[..., 1], l1, l2), axis=-1)  # noqa: E731
        J = leg_jacobian(q[:, 0], q[:, 1], l1, l2)
        P = leg_polar_jacobian(q[:, 0], q[:, 1], l1, l2)
        assert J == pytest.approx(_fd(fk, q), abs=1e-8)
        assert P == pytest.approx(_fd(polar, q), abs=1e-7)
        # the closed form of the docstring: [[1, l2 (l2 + l1 cos θ2) / r²], [0, -l1 l2 sin θ2 / r]]
        _, r = leg_polar(q[:, 0], q[:, 1], l1, l2)
        assert P[:, 0, 0] == pytest.approx(1.0, abs=1e-12) and P[:, 1, 0] == pytest.approx(0.0, abs=1e-12)
        assert P[:, 0, 1] == pytest.approx(l2 * (l2 + l1 * np.cos(q[:, 1])) / r**2, abs=1e-12)
        assert P[:, 1, 1] == pytest.approx(-l1 * l2 * np.sin(q[:, 1]) / r, abs=1e-12)
        # the generic chain rule gives the same
        assert polar_jacobian(fk(q), J) == pytest.approx(P, abs=1e-12)


def test_planar_leg_polar_jacobian_matches_finite_differences(robot):
    rng = np.random.default_rng(16)
    for leg in robot.legs.values():
        q = rng.uniform(-1.2, 1.2, (5, 2))
        q[:, 1] = np.sign(q[:, 1]) * np.maximum(np.abs(q[:, 1]), 0.2)
        polar = lambda x: np.stack(leg.polar(x), axis=-1)  # noqa: E731
        assert leg.polar_jacobian(q) == pytest.approx(_fd(polar, q), abs=1e-7)


def test_all_legs_forms_equal_the_per_leg_functions():
    desc = robots.load("elastic_quadruped")
    rng = np.random.default_rng(17)
    Q = np.array(desc.q_fix_joints()) + rng.uniform(-0.5, 0.5, (3, 8))
    l1, l2 = 0.12, 0.13
    for q in [*Q, Q]:  # one tick's 8-vector and a batch (3, 8)
        k = legs_kinematics(q, l1, l2)
        assert isinstance(k, LegsKinematics)
        n_batch = q.shape[:-1]
        assert k.foot.shape == n_batch + (4, 2) and k.jacobian.shape == n_batch + (4, 2, 2)
        assert k.beta.shape == n_batch + (4,) and k.polar_jacobian.shape == n_batch + (4, 2, 2)
        for i in range(4):
            t1, t2 = q[..., 2 * i], q[..., 2 * i + 1]
            b, r = leg_polar(t1, t2, l1, l2)
            np.testing.assert_allclose(k.foot[..., i, :], leg_fk(t1, t2, l1, l2), rtol=0, atol=1e-15)
            np.testing.assert_allclose(k.beta[..., i], b, rtol=0, atol=1e-15)
            np.testing.assert_allclose(k.r[..., i], r, rtol=0, atol=1e-15)
            np.testing.assert_allclose(k.jacobian[..., i, :, :], leg_jacobian(t1, t2, l1, l2), rtol=0, atol=1e-15)
            np.testing.assert_allclose(k.polar_jacobian[..., i, :, :], leg_polar_jacobian(t1, t2, l1, l2),
                                       rtol=0, atol=1e-15)
        np.testing.assert_allclose(legs_fk(q, l1, l2), k.foot, rtol=0, atol=1e-15)
        np.testing.assert_allclose(np.stack(legs_polar(q, l1, l2)), np.stack([k.beta, k.r]), rtol=0, atol=1e-15)
        np.testing.assert_allclose(legs_jacobian(q, l1, l2), k.jacobian, rtol=0, atol=1e-15)
        np.testing.assert_allclose(legs_polar_jacobian(q, l1, l2), k.polar_jacobian, rtol=0, atol=1e-15)
    with pytest.raises(ParameterError, match=r"\(\.\.\., 2 n\)"):
        legs_kinematics(np.zeros(7))


def test_planar_leg_batches_equal_single_evaluations(robot):
    rng = np.random.default_rng(18)
    Q = rng.uniform(-1.0, 1.0, (5, 2))
    for leg in robot.legs.values():
        foot, J = leg.fk(Q)
        for k, q in enumerate(Q):
            f1, J1 = leg.fk(q)
            np.testing.assert_allclose(foot[k], f1, rtol=0, atol=1e-15)
            np.testing.assert_allclose(J[k], J1, rtol=0, atol=1e-15)
            np.testing.assert_allclose(leg.foot(q), f1, rtol=0, atol=1e-15)


def test_pair_polar_inverts_pair_configuration(robot):
    desc = robot.desc
    legs = planar_legs(desc)
    rng = np.random.default_rng(19)
    for hind, front in desc.diagonal_pairs:
        L = sum(legs[hind].lengths)
        p = np.stack([rng.uniform(-0.5, 0.5, 8), rng.uniform(0.6 * L, 0.92 * L, 8),
                      rng.uniform(-0.5, 0.5, 8), rng.uniform(0.6 * L, 0.92 * L, 8)], axis=-1)
        q = pair_configuration(legs[hind], legs[front], p)
        assert pair_polar(legs[hind], legs[front], q) == pytest.approx(p, abs=1e-12)
    with pytest.raises(ParameterError, match="not reachable"):
        pair_configuration(legs[hind], legs[front], np.array([0.0, 0.01, 0.0, 5.0]))
