"""Joint springs U_k(q) per diagonal pair (§VI-A, issue 4 item 3): analytic torques, the double-support
wrench equals the reduced model's, the per-leg alternative is not equivalent, polynomial approximation."""

from __future__ import annotations

import numpy as np
import pytest

from wbc_modes.errors import ParameterError
from wbc_modes.params import SagittalParams
from wbc_modes.reduced.model import ReducedModel
from wbc_modes.robot import JointSprings, RobotModel
from wbc_modes.robot import description as robots

RNG = np.random.default_rng(7)

#: The description springs the reference was recorded with (Solo8's were illustrative then; it now has designed ones).
RECORDED_SPRINGS = {"elastic_quadruped": {}, "solo8": {"k_alpha": 5.0, "k_r": 400.0, "r0": 0.28}}


#: JointSprings.torques / .potential of commit e5e38dc (before the scalar kernel) at the standing pose, a
#: perturbed q_fix and a random configuration: (q (3, 8) [rad], τ (3, 8) [N m], U (3,) [J]).
REFERENCE = {
    "elastic_quadruped": (
        [
            [-0.6906480685579224, 1.3812961371158448, -0.6906480685579224, 1.3812961371158448,
             0.6906480685579224, -1.3812961371158452, 0.6906480685579224, -1.3812961371158452],
            [-0.9648337324037437, 1.5428646402476516, -1.0381095938236617, 1.6598932193549667,
             1.2991604197730933, -1.4715536369439897, 1.1157451067523998, -1.463835237260629],
            [-0.33684745994555776, -0.792913800703084, 0.21302235729535246, 0.2803380331770673,
             -0.9470743686038985, 0.1577545224619934, -1.188888856011874, -0.0837139214188265],
        ],
        [
            [-8.410780489584518e-16, -1.2422218941779268, -8.410780489584518e-16, -1.2422218941779268,
             6.59223335670138e-16, 1.2422218941779282, 6.59223335670138e-16, 1.2422218941779282],
            [1.4984386654195598, -0.5298227219024699, 1.0965599582175511, -0.33161031844728284,
             -8.212500662708274, -0.9953519748264894, -4.641422352736846, 0.0236034401735965],
            [9.46246588288335, 5.882192548520459, -5.1883170545090636, -2.3644032344011636,
             6.75501775643967, 3.590250548332605, 2.6043731390703813, 1.1078530904896833],
        ],
        [0.8124999999999988, 4.788462079230387, 11.45859272879044],
    ),
    "solo8": (
        [
            [0.8795472901215273, -1.7590945802430538, 0.8795472901215273, -1.7590945802430538,
             -0.8795472901215269, 1.7590945802430538, -0.8795472901215269, 1.7590945802430538],
            [1.0951244395257076, -1.5401143123097008, 1.0193644733408238, -1.6349300689834556,
             -1.258731217722894, 1.388545113418567, -1.2443917200515968, 1.4749915680252448],
            [-0.6884223702384774, -0.5418119897873267, 0.7372367675228599, -0.5559232176600518,
             -0.5566491130376897, -1.0298837178476237, -0.0786988468191816, -0.5659069441428756],
        ],
        [
            [-2.040851148208009e-15, 3.7474705282363465, -2.040851148208009e-15, 3.7474705282363465,
             -0.0, -3.747470528236346, -0.0, -3.747470528236346],
            [-0.882078052432242, 0.9810885252539976, -0.46084313055684856, 1.4192407394806577,
             4.43084157354418, -0.06479612712789973, 3.7735116924377015, -0.6639534594714187],
            [1.977163762438633, 0.2387917148044667, -30.981799244588768, -18.516073225772903,
             30.65548405584258, 6.199267930120088, 1.16800327870441, 0.47002623262806525],
        ],
        [4.620800000000001, 3.7919337732245753, 22.60120733115962],
    ),
}


@pytest.fixture(scope="module", params=["elastic_quadruped", "solo8"])
def setup(request):
    desc = robots.load(request.param)
    return desc, RobotModel(desc), JointSprings(desc)


@pytest.fixture(scope="module")
def eq_poly():
    return JointSprings(robots.load("elastic_quadruped"), mode="polynomial")


def _workspace(sp, n=6):
    L = sum(sp.hind.lengths)
    return sp.sample_workspace(n, RNG, (-0.5, 0.5), (0.6 * L, 0.92 * L))


def test_planar_leg_fk_jacobian_fd_and_ik_branches(setup):
    _, _, springs = setup
    eps = 1e-7
    for leg in (springs.pairs[0].hind, springs.pairs[0].front):
        for _ in range(4):
            q = RNG.uniform(-1.5, 1.5, 2)
            _, J = leg.fk(q)
            fd = np.column_stack([(leg.fk(q + eps * e)[0] - leg.fk(q - eps * e)[0]) / (2 * eps) for e in np.eye(2)])
            assert J == pytest.approx(fd, abs=1e-8)
        L = sum(leg.lengths)
        foot = np.array([leg.hip[0] + 0.03, leg.hip[1] - 0.7 * L])
        q = leg.ik(foot)
        assert leg.fk(q)[0] == pytest.approx(foot, abs=1e-12)
        assert (leg.sigma * q[1] < 0) == leg.knee_forward  # the documented knee branch
        with pytest.raises(ParameterError, match="out of reach"):
            leg.ik(np.array([leg.hip[0], leg.hip[1] - 1.1 * L]))


def test_torques_are_minus_the_gradient_fd(setup):
    _, _, springs = setup
    eps = 1e-6
    for sp in springs.pairs:
        for q in _workspace(sp):
            fd = np.array([-(sp.potential_exact(q + eps * e) - sp.potential_exact(q - eps * e)) / (2 * eps)
                           for e in np.eye(4)])
            assert sp.torques_exact(q) == pytest.approx(fd, abs=1e-7)
            assert sp.torques_exact(q) == pytest.approx(sp.torques_from_geometry(q), abs=1e-12)


def test_dp_dq_fd(setup):
    _, _, springs = setup
    sp, eps = springs.pairs[0], 1e-6
    for q in _workspace(sp):
        fd = np.column_stack([(sp.geometry(q + eps * e).p - sp.geometry(q - eps * e).p) / (2 * eps)
                              for e in np.eye(4)])
        assert sp.geometry(q).dp_dq == pytest.approx(fd, abs=1e-8)


def test_full_vector_torques_and_potential(setup):
    desc, _, springs = setup
    q = RNG.uniform(-1, 1, 8)
    q[desc.leg_joint_indices(["HR", "HL"])] = np.tile(desc.q_fix_pair[:2], 2)
    q[desc.leg_joint_indices(["FL", "FR"])] = np.tile(desc.q_fix_pair[2:], 2)
    q += RNG.uniform(-0.1, 0.1, 8)
    tau = springs.torques(q)
    eps = 1e-6
    fd = np.array([-(springs.potential(q + eps * e) - springs.potential(q - eps * e)) / (2 * eps) for e in np.eye(8)])
    assert tau == pytest.approx(fd, abs=1e-7)
    # each pair's torques only load that pair's joints
    for (h, f), sp in zip(desc.diagonal_pairs, springs.pairs):
        idx = desc.leg_joint_indices([h, f])
        assert tau[idx] == pytest.approx(sp.torques_exact(q[idx]))
    assert springs.torques(np.stack([q, q])).shape == (2, 8)


def _pair_in_double_support(robot, desc, pair, xb, feet_x):
    q = robot.stance_configuration(xb, dict(zip(pair, feet_x)), legs=list(pair))
    feet = robot.foot_positions(q, list(pair))  # (hind, front) foot centres, at height foot_radius
    return q, feet


def test_p_of_q_is_eq5_h_of_xb_in_double_support(setup):
    desc, robot, springs = setup
    red = springs.reduced
    for _ in range(5):
        xb = np.array([RNG.uniform(-0.05, 0.05), RNG.uniform(0.55, 0.8) * 2 * springs.params.r0 / 2,
                       RNG.uniform(-0.25, 0.25)])
        pair = desc.diagonal_pairs[RNG.integers(2)]
        q, feet = _pair_in_double_support(robot, desc, pair, xb, xb[0] + np.array([-1, 1]) * robot.hip_offset
                                          + RNG.uniform(-0.04, 0.04, 2))
        g = springs.pair_geometry(q[3:], pair)
        assert g.p == pytest.approx(red.h(xb, feet=feet), abs=1e-12)
        assert g.phi == pytest.approx(xb[2], abs=1e-12)  # the pitch comes from the joints themselves


def test_double_support_spring_wrench_equals_reduced_model(setup):
    """Pair torques mapped through the contact-constrained kinematics = ReducedModel.spring_force_xb.

    With both feet fixed, J_b ẋ_b + J_q q̇_pair = 0, so q̇_pair = -J_q^{-1} J_b ẋ_b and the joint
    torques τ_k exert on the trunk the generalised force F_b = -(J_q^{-1} J_b)^T τ_k (virtual work).
    J comes from Pinocchio, τ_k from the springs, the reference from the reduced model.
    """
    desc, robot, springs = setup
    red = springs.reduced
    r0 = springs.params.r0
    for _ in range(6):
        xb = np.array([RNG.uniform(-0.06, 0.06), RNG.uniform(0.7, 0.95) * r0, RNG.uniform(-0.2, 0.2)])
        for k, pair in enumerate(desc.diagonal_pairs):
            feet_x = xb[0] + np.array([-1, 1]) * robot.hip_offset + RNG.uniform(-0.04, 0.04, 2)
            q, feet = _pair_in_double_support(robot, desc, pair, xb, feet_x)
            J = robot.contact_jacobian(q, list(pair))
            cols = robot.leg_indices(list(pair))
            Jb, Jq = J[:, :3], J[:, cols]
            tau = springs.torques(q[3:])[np.array(cols) - 3]
            F_b = -np.linalg.solve(Jq, Jb).T @ tau
            assert F_b == pytest.approx(red.spring_force_xb(xb, feet=feet), rel=1e-9, abs=1e-9)


def test_pronking_two_pairs_act_as_twice_the_potential():
    desc = robots.load("elastic_quadruped")
    robot, springs = RobotModel(desc), JointSprings(desc)
    xb = np.array([0.02, 0.18, 0.05])
    q = robot.stance_configuration(xb)  # all four feet down, left = right
    J = robot.contact_jacobian(q)
    Jb, Jq = J[:, :3], J[:, 3:]
    F_b = -np.linalg.solve(Jq, Jb).T @ springs.torques(q[3:])
    feet = robot.foot_positions(q, ["HL", "FL"])
    red2 = ReducedModel(robot.sagittal_params(pairs_in_stance=2))
    assert F_b == pytest.approx(red2.spring_force_xb(xb, feet=feet), rel=1e-9)
    assert F_b == pytest.approx(2 * springs.reduced.spring_force_xb(xb, feet=feet), rel=1e-9)


def test_per_leg_trunk_relative_spring_is_not_equivalent():
    """α measured from the trunk adds a pitch torque ≈ 2 k_α α that the reduced model does not have."""
    desc = robots.load("elastic_quadruped")
    robot, springs = RobotModel(desc), JointSprings(desc)
    k_a, k_r, r0 = 10.0, 650.0, 0.21
    red = springs.reduced
    alpha = 0.4  # roughly the 10 J attack angle
    z = 0.19
    xb = np.array([0.0, z, 0.0])
    pair = ("HR", "FL")
    feet_x = np.array([-1, 1]) * robot.hip_offset + (z - desc.foot_radius) * np.tan(alpha)  # legs at α
    q, feet = _pair_in_double_support(robot, desc, pair, xb, feet_x)
    p = red.h(xb, feet=feet)
    assert p[[0, 2]] == pytest.approx([alpha, alpha], abs=1e-3)

    def per_leg_U(qp):  # α from the trunk normal, r the leg length: ½k_α α_T² + ½k_r (r - r0)² per leg
        U = 0.0
        for leg, qq in ((robot.legs[pair[0]], qp[:2]), (robot.legs[pair[1]], qp[2:])):
            f, _ = leg.fk(qq)
            s = np.array(leg.hip) - f
            U += 0.5 * k_a * np.arctan2(s[0], s[1]) ** 2 + 0.5 * k_r * (np.hypot(*s) - r0) ** 2
        return U

    cols = robot.leg_indices(list(pair))
    qp = q[cols]
    eps = 1e-6
    tau_leg = np.array([-(per_leg_U(qp + eps * e) - per_leg_U(qp - eps * e)) / (2 * eps) for e in np.eye(4)])
    J = robot.contact_jacobian(q, list(pair))
    T = -np.linalg.solve(J[:, cols], J[:, :3]).T
    F_pair, F_leg = T @ springs.torques(q[3:])[np.array(cols) - 3], T @ tau_leg
    assert F_pair[2] == pytest.approx(0.0, abs=1e-9)  # pitch decoupling of §III-B
    assert abs(F_leg[2]) == pytest.approx(2 * k_a * alpha, rel=0.05)  # ≈ 8 N m
    assert F_leg[:2] == pytest.approx(F_pair[:2], rel=1e-6)


def test_polynomial_fit_quality(eq_poly):
    fit = eq_poly.fit
    assert fit is not None and fit.degree == 7 and fit.n_terms == 329
    print(f"\npolynomial springs: degree {fit.degree} potential ({fit.degree - 1} torques), max |Δτ| = "
          f"{fit.max_torque_error:.3g} N m, rms {fit.rms_torque_error:.3g} N m, max |τ| = {fit.max_torque:.3g} N m "
          f"over α ∈ {fit.workspace[0]}, r ∈ {tuple(round(r, 4) for r in fit.workspace[1])}")
    assert fit.max_torque_error < 0.5
    assert fit.rms_torque_error < 0.02
    # a fresh realistic sample: q_fix, the standing pose and stance / attack configurations
    desc = robots.load("elastic_quadruped")
    robot = RobotModel(desc)
    exact = JointSprings(desc)
    qs = [np.array(desc.q_fix_joints()), robot.stance_configuration(np.array([0.0, 0.19, 0.0]))[3:]]
    for x in (-0.08, 0.0, 0.08):
        qs.append(robot.stance_configuration(np.array([x, 0.17, 0.0]), legs=["HR", "FL"])[3:])
    err = np.abs(eq_poly.torques(np.array(qs)) - exact.torques(np.array(qs))).max()
    assert err < 0.1


def test_polynomial_is_conservative_and_guarded(eq_poly):
    sp = eq_poly.pairs[0]
    q = _workspace(sp, 1)[0]
    eps = 1e-6
    fd = np.array([-(sp.potential_polynomial(q + eps * e) - sp.potential_polynomial(q - eps * e)) / (2 * eps)
                   for e in np.eye(4)])
    assert sp.torques_polynomial(q) == pytest.approx(fd, abs=1e-6)
    # far outside the fitted workspace the guard falls back to the exact torques
    q_out = np.array([1.3, -2.7, -1.3, 2.7])  # both legs folded: r ≈ 0.05, far below the fitted range
    assert not sp.in_workspace(q_out)
    assert sp.torques_polynomial(q_out) == pytest.approx(sp.torques_exact(q_out))
    assert not np.allclose(sp.torques_polynomial(q_out, guard=False), sp.torques_exact(q_out), atol=0.5)


def test_modes_and_errors():
    desc = robots.load("elastic_quadruped")
    with pytest.raises(ParameterError, match="'exact' or 'polynomial'"):
        JointSprings(desc, mode="cubic")  # type: ignore[arg-type]
    s = JointSprings(desc, k_alpha=12.0, k_r=700.0, r0=0.2)
    assert (s.params.k_alpha, s.params.k_r, s.params.r0) == (12.0, 700.0, 0.2)
    s2 = JointSprings(desc, params=SagittalParams.paper())
    assert s2.params == SagittalParams.paper() and s2.fit is None
    with pytest.raises(ParameterError, match=r"\(\.\.\., 8\)"):
        s.torques(np.zeros(7))
    with pytest.raises(ParameterError, match="unknown diagonal pair"):
        s.pair_geometry(np.zeros(8), ("FL", "HR"))


def test_coordinates_equal_the_geometry_without_its_jacobian():
    from wbc_modes.robot import description as robots
    from wbc_modes.robot.springs import JointSprings

    rng = np.random.default_rng(5)
    for name in ("elastic_quadruped", "solo8"):
        springs = JointSprings(robots.load(name))
        for sp in springs.pairs:
            q = rng.uniform(-1.0, 1.0, size=(7, 4))
            np.testing.assert_allclose(sp.coordinates(q), sp.geometry(q).p, atol=1e-14)
            np.testing.assert_allclose(sp.hind.foot(q[:, :2]), sp.hind.fk(q[:, :2])[0], atol=1e-15)


# ---------------------------------------------------------------------- the scalar kernel (1 kHz path)
def _close(a, ref):
    """Equal to 1e-12 relative to the magnitude of the reference (entries near 0 cancel to ~1e-16)."""
    ref = np.asarray(ref, dtype=float)
    np.testing.assert_allclose(a, ref, rtol=1e-12, atol=1e-12 * max(np.abs(ref).max(), 1.0))


@pytest.mark.parametrize("name", list(REFERENCE))
def test_torques_and_potential_equal_the_recorded_reference(name):
    springs = JointSprings(robots.load(name), **RECORDED_SPRINGS[name])
    Q, T, U = (np.array(x) for x in REFERENCE[name])
    for q, t, u in zip(Q, T, U):  # one configuration: the scalar kernel
        _close(springs.torques(q), t)
        _close(springs.potential(q), u)
        tau, pot = springs.torques_and_potential(q)
        _close(tau, t)
        _close(pot, u)
    _close(springs.torques(Q), T)  # a batch: the vectorised numpy form
    _close(springs.potential(Q), U)


def test_scalar_kernel_equals_the_vectorised_pair_springs(setup):
    desc, robot, springs = setup
    rng = np.random.default_rng(3)
    qs = [robot.stance_configuration(np.array([x, 0.9 * springs.params.r0, phi]))[3:]
          for x, phi in ((0.0, 0.0), (0.03, 0.1), (-0.04, -0.15))]
    qs += list(np.array(desc.q_fix_joints()) + rng.uniform(-0.3, 0.3, (10, 8)))
    qs += list(rng.uniform(-2.0, 2.0, (10, 8)))
    for q in qs:
        tau, pot = springs.torques_and_potential(q)
        for sp, idx in zip(springs.pairs, springs.pair_indices):
            _close(tau[idx], sp.torques_exact(q[idx]))
            _close(springs.torques(q)[idx], sp.torques_from_geometry(q[idx]))
        ref_u = sum(sp.potential_exact(q[idx]) for sp, idx in zip(springs.pairs, springs.pair_indices))
        _close(pot, ref_u)
        _close(springs.potential(q), ref_u)
        assert isinstance(springs.torques(q), np.ndarray) and springs.torques(q).shape == (8,)
        assert np.ndim(springs.potential(q)) == 0


def test_scalar_kernel_falls_back_on_values_it_cannot_evaluate():
    """math.cos(inf) raises: the single-configuration path then gives the numpy form's nan."""
    springs = JointSprings(robots.load("elastic_quadruped"))
    q = np.array(robots.load("elastic_quadruped").q_fix_joints())
    q[0] = np.inf
    with np.errstate(invalid="ignore"):
        tau, pot = springs.torques_and_potential(q)
        ref = springs.torques(q[None])[0]
        ref_u = springs.potential(q[None])[0]
    np.testing.assert_array_equal(tau, ref)
    assert np.isnan(tau[[0, 1, 6, 7]]).all() and np.isfinite(tau[[2, 3, 4, 5]]).all()
    assert np.isnan(pot) and np.isnan(ref_u)


def test_polynomial_mode_single_and_batched_agree(eq_poly):
    q = np.array(robots.load("elastic_quadruped").q_fix_joints())
    tau, pot = eq_poly.torques_and_potential(q)
    np.testing.assert_array_equal(tau, eq_poly.torques(q[None])[0])
    _close(pot, JointSprings(robots.load("elastic_quadruped")).potential(q))  # the potential is always exact


def test_the_compiled_all_pairs_kernels_equal_the_scalar_functions_to_every_digit(setup):
    """springs_compiled / regressors_compiled are the scalar closed forms compiled from the same source."""
    from wbc_modes.robot.spring_kernels import (
        pair_spring_regressors,
        pair_spring_scalar,
        regressors_compiled,
        springs_compiled,
    )

    desc, _, springs = setup
    rng = np.random.default_rng(11)
    consts = np.array([list(sp.constants) for sp in springs.pairs])
    idx = np.array(springs.pair_indices)
    for q in list(np.array(desc.q_fix_joints()) + rng.uniform(-0.4, 0.4, (20, 8))):
        tau, grad = np.full(8, np.nan), np.full((8, 3), np.nan)
        U = springs_compiled(q, consts, idx, True, tau)
        assert regressors_compiled(q, consts, idx, grad)
        ref_tau, ref_grad, ref_u = np.zeros(8), np.zeros((8, 3)), 0.0
        for sp, ii in zip(springs.pairs, springs.pair_indices):
            *t, u = pair_spring_scalar(*q[ii], sp.constants)
            ref_tau[ii], ref_u = t, ref_u + u
            ref_grad[ii] = np.array(pair_spring_regressors(*q[ii], sp.constants)).T
        np.testing.assert_array_equal(tau, ref_tau)
        np.testing.assert_array_equal(grad, ref_grad)
        assert U == ref_u
        np.testing.assert_array_equal(springs.parameter_gradients(q), ref_grad)
    q[0] = np.inf  # not finite: reported, the Python callers fall back / raise
    assert not regressors_compiled(q, consts, idx, grad)
    with pytest.raises(ValueError, match="not finite"):
        springs.parameter_gradients(q)
