"""Torque QP (wbc_modes.control.qp, default stack): build / solve / check / fallback / replay.

The first block uses a generic random "robot" (any M, J, h satisfy the same algebra); the second uses the
real elastic quadruped in Pinocchio at a stance configuration.
"""

from __future__ import annotations

import numpy as np
import pytest

from wbc_modes.control.qp import (
    QPInputs,
    TorqueQP,
    TorqueQPProblem,
    TorqueQPWeights,
    build_torque_qp,
    default_stack,
    pseudo_inverse_torques,
    replay,
)
from wbc_modes.errors import ParameterError

M_B = np.diag([4.3, 4.3, 0.1])
ACT = np.array([3, 4, 9, 10])


class Builder:
    """The default stack behind the positional build arguments of these tests."""

    def __init__(self, M_b, **settings):
        self.stack = default_stack(M_b, **settings)

    def build(self, M, nle, J, jdv, fk, act, wrench, tau_max, key=None):
        return self.stack.build(QPInputs(M, nle, J, jdv, fk, act, wrench, tau_max, key))


def generic(seed: int = 0, n_c: int = 2, spring_fz: float = 21.0):
    """A random planar "quadruped" with the structure of the real one: base (x, z, φ) + 4 legs × 2 joints;
    each foot's Jacobian is [I₂ | lever arm | its own leg's 2×2 block]; stance legs 0 (joints 3, 4) and 3
    (joints 9, 10).  The springs (f_known) hold each stance foot at ≈ ``spring_fz`` upward."""
    rng = np.random.default_rng(seed)
    n_v = 11
    L = rng.normal(size=(n_v, n_v)) * 0.02
    M = L @ L.T + np.diag([4.3, 4.3, 0.1] + [3e-3] * 8)
    legs = [(3, 4), (9, 10), (5, 6), (7, 8)][:n_c]
    J = np.zeros((2 * n_c, n_v))
    fk = np.zeros(n_v)
    fk[3:] = 0.1 * rng.normal(size=8)
    for i, cols in enumerate(legs):
        J[2 * i:2 * i + 2, 0:2] = np.eye(2)
        J[2 * i:2 * i + 2, 2] = rng.normal(size=2) * 0.2
        B = np.array([[0.2, 0.1], [0.05, 0.15]]) + 0.03 * rng.normal(size=(2, 2))
        J[2 * i:2 * i + 2, list(cols)] = B
        fk[list(cols)] = -B.T @ np.array([0.0, spring_fz])  # static balance: τ + Bᵀλ = 0
    nle = 0.1 * rng.normal(size=n_v)
    nle[1] += 4.3 * 9.81
    jdv = 0.1 * rng.normal(size=2 * n_c)
    return M, nle, J, jdv, fk


def test_solution_satisfies_dynamics_and_constraints():
    M, nle, J, jdv, fk = generic(1)
    prob = build_torque_qp(M, nle, J, jdv, fk, ACT, [5.0, -3.0, 0.4], 2.0, M_B, mu=0.8, fz_min=0.5)
    sol = TorqueQP().solve(prob)
    assert sol.ok and sol.fallback == "" and sol.status == "PROXQP_SOLVED"
    x = np.concatenate([sol.qdd, sol.lam, sol.tau])
    # full dynamics M v̇ + h = f + S_aᵀ τ + Jᵀ λ, and no slip J v̇ + J̇v = 0, to ~1e-8
    gen = fk.copy()
    gen[ACT] += sol.tau
    assert np.max(np.abs(M @ sol.qdd + nle - gen - J.T @ sol.lam)) < 1e-8
    assert np.max(np.abs(J @ sol.qdd + jdv)) < 1e-8
    assert prob.dynamics_residual(x) < 1e-8
    lx, lz = sol.lam[0::2], sol.lam[1::2]
    assert np.all(np.abs(lx) <= 0.8 * lz + 1e-8)
    assert np.all(lz >= 0.5 - 1e-8)
    assert np.all(np.abs(sol.tau) <= 2.0 + 1e-8)


def test_matches_equality_constrained_kkt_when_no_inequality_is_active():
    M, nle, J, jdv, fk = generic(2)
    # loose bounds: nothing active
    prob = build_torque_qp(M, nle, J, jdv, fk, ACT, [1.0, 2.0, 0.05], 1e6, M_B, mu=1e6, fz_min=0.0)
    prob.l[2 * prob.n_c:3 * prob.n_c] = -1e20  # drop unilaterality as well
    sol = TorqueQP().solve(prob)
    n, m = prob.n, prob.n_eq
    K = np.block([[prob.H, prob.A.T], [prob.A, np.zeros((m, m))]])
    ref = np.linalg.solve(K, np.concatenate([-prob.g, prob.b]))[:n]
    assert np.max(np.abs(np.concatenate([sol.qdd, sol.lam, sol.tau]) - ref)) < 1e-7


def test_zero_wrench_feasible_passive_motion_needs_no_torque():
    M, nle, J, jdv, fk = generic(3)
    prob = build_torque_qp(M, nle, J, jdv, fk, ACT, np.zeros(3), 10.0, M_B, mu=1e6, fz_min=0.0)
    prob.l[2 * prob.n_c:3 * prob.n_c] = -1e20
    sol = TorqueQP().solve(prob)
    assert sol.ok
    assert np.max(np.abs(sol.tau)) < 1e-7
    assert np.allclose(sol.lam, prob.lam_passive, atol=1e-6)


def test_wrench_is_realised_on_the_trunk():
    M, nle, J, jdv, fk = generic(4)
    w = np.array([3.0, 6.0, 0.2])
    # light force/torque weights: the wrench is met to 0.1 %; the defaults trade ≈ 1 % of it for small forces
    for weights, rtol in ((TorqueQPWeights(force=1e-4, torque=1e-5), 1e-3), (TorqueQPWeights(), 1e-2)):
        prob = build_torque_qp(M, nle, J, jdv, fk, ACT, w, 1e6, M_B, mu=1e6, fz_min=0.0, weights=weights)
        sol = TorqueQP().solve(prob)
        assert sol.ok
        achieved = M_B @ (sol.qdd[:3] - prob.qdd_passive[:3])
        assert np.allclose(achieved, w, rtol=rtol, atol=1e-4)


def test_torque_limits_and_friction_cone_bind():
    M, nle, J, jdv, fk = generic(5)
    w = np.array([30.0, 60.0, 2.0])
    prob = build_torque_qp(M, nle, J, jdv, fk, ACT, w, 0.3, M_B, mu=1e6, fz_min=0.0)
    prob.l[2 * prob.n_c:3 * prob.n_c] = -1e20
    # a hard problem (a 60 N wrench against 0.3 N m of torque): 50 outer iterations, as in the retry test below
    # (the default 1000 run 1.5 M inner iterations, ≈ 7 s, before the form that solves it is tried)
    sol = TorqueQP(max_iter=50).solve(prob)
    assert sol.ok
    assert np.max(np.abs(sol.tau)) == pytest.approx(0.3, abs=1e-7)  # the limit is active


def test_a_failed_solve_is_retried_in_the_other_form():
    """ProxQP's path on these hard problems (a torque limit binding under a large wrench) depends on rounding:
    3–4 of 200 failed in the full form on each proxsuite build (which ones depending on the build), 0–1 in
    the reduced form.  Each form's solver retries in the other: all 200 are solved, the limit active."""
    w = np.array([30.0, 60.0, 2.0])
    other = 0
    for seed in range(200):
        M, nle, J, jdv, fk = generic(seed)
        prob = build_torque_qp(M, nle, J, jdv, fk, ACT, w, 0.3, M_B, mu=1e6, fz_min=0.0)
        prob.l[2 * prob.n_c:3 * prob.n_c] = -1e20
        for reduce in (False, True):
            qp = TorqueQP(max_iter=50, reduce=reduce)
            sol = qp.solve(prob)
            assert sol.ok, (seed, reduce, sol.status)
            assert np.max(np.abs(sol.tau)) == pytest.approx(0.3, abs=1e-7)
            other += qp.n_other_form
            assert qp.n_fallbacks == 0
    assert other >= 1  # the retry was needed (ProxQP failed somewhere in one form)


@pytest.mark.parametrize("reduce", [True, False])
def test_warm_start_one_init_per_contact_set_and_fewer_iterations(reduce):
    M, nle, J, jdv, fk = generic(6)
    builder = Builder(M_B, fz_min=0.0)
    qp = TorqueQP(reduce=reduce)
    iters = []
    for k in range(20):
        w = np.array([1.0, 2.0, 0.1]) * (1 + 0.01 * k)
        prob = builder.build(M * (1 + 1e-3 * k), nle, J, jdv, fk, ACT, w, 5.0, key=("FL", "HR"))
        sol = qp.solve(prob)
        assert sol.ok
        iters.append(sol.iterations)
    assert qp.n_inits == 1
    assert qp.n_reduced == (20 if reduce else 0)
    # a second contact configuration gets its own solver, the first one is kept
    prob2 = builder.build(M, nle, J[:2], jdv[:2], fk, ACT[:2], np.ones(3), 5.0, key=("FR",))
    assert qp.solve(prob2).ok
    prob = builder.build(M, nle, J, jdv, fk, ACT, np.ones(3), 5.0, key=("FL", "HR"))
    assert qp.solve(prob).ok
    assert qp.n_inits == 2
    # cold start of the same last problem takes more iterations than the warm-started ones (the full form: the
    # reduced 4-variable QP takes 2 either way)
    cold = TorqueQP(reduce=reduce).solve(builder.build(M * 1.019, nle, J, jdv, fk, ACT, [1.19, 2.38, 0.119], 5.0,
                                                       key="c"))
    if reduce:
        assert np.mean(iters[1:]) <= cold.iterations
    else:
        assert np.mean(iters[1:]) < cold.iterations


def test_infeasible_problem_falls_back_is_counted_saved_and_replays(tmp_path):
    M, nle, J, jdv, fk = generic(7)
    # a minimum normal force no 0.01 N m torque can provide
    prob = build_torque_qp(M, nle, J, jdv, fk, ACT, np.zeros(3), 0.01, M_B, fz_min=1e4)
    qp = TorqueQP(save_dir=tmp_path)
    fb = np.array([0.1, -0.2, 0.3, -0.4])
    sol = qp.solve(prob, fallback_tau=fb)
    assert not sol.ok and sol.fallback == "given"
    assert np.array_equal(sol.tau, fb)
    assert qp.n_fallbacks == 1 and qp.n_saved == 1 and sol.saved
    # without a given fallback and no previous success: zeros
    sol2 = qp.solve(prob)
    assert sol2.fallback == "zero" and np.all(sol2.tau == 0) and qp.n_fallbacks == 2
    # replay: same matrices, same failure
    loaded, meta = TorqueQPProblem.load(sol.saved)
    for name in ("H", "g", "A", "b", "C", "l", "u"):
        assert np.array_equal(getattr(loaded, name), getattr(prob, name))
    assert str(meta["status"]) == sol.status
    again, _ = replay(sol.saved)
    assert not again.ok


def test_fallback_previous_torques_after_a_success(tmp_path):
    M, nle, J, jdv, fk = generic(8)
    builder = Builder(M_B, fz_min=0.0)
    qp = TorqueQP()
    good = qp.solve(builder.build(M, nle, J, jdv, fk, ACT, [1.0, 1.0, 0.0], 5.0, key="k"))
    assert good.ok
    bad = builder.build(M, nle, J, jdv, fk, ACT, [1.0, 1.0, 0.0], 5.0, key="k")
    bad.b[:] = np.nan  # a broken tick
    sol = qp.solve(bad)
    assert not sol.ok and sol.fallback == "previous" and np.array_equal(sol.tau, good.tau)
    # a broken tick is not sent to ProxQP (which iterated on the NaN to its limit: ≈ 6 s per attempt)
    assert sol.status == "NON_FINITE_DATA" and sol.iterations == 0 and qp.n_cold_retries == 0
    # the solver is re-initialised after a failure and works again
    ok = qp.solve(builder.build(M, nle, J, jdv, fk, ACT, [1.0, 1.0, 0.0], 5.0, key="k"))
    assert ok.ok and qp.n_inits == 2


def test_problem_is_inspectable():
    M, nle, J, jdv, fk = generic(9)
    prob = build_torque_qp(M, nle, J, jdv, fk, ACT, np.zeros(3), 3.0, M_B)
    assert prob.n == 11 + 4 + 4 and prob.n_eq == 15 and prob.n_in == 3 * 2 + 4
    names = prob.variable_names()
    assert names[11] == "lam_x[0]" and names[-1] == "tau[10]"
    assert np.allclose(prob.H, prob.H.T)
    assert np.all(np.linalg.eigvalsh(prob.H) > 0)


def test_bad_parameters_are_rejected():
    with pytest.raises(ParameterError):
        default_stack(M_B, mu=-1.0)
    with pytest.raises(ParameterError):
        default_stack(np.eye(2))
    with pytest.raises(ParameterError):
        TorqueQP(eps_abs=0.0)
    with pytest.raises(ParameterError):
        TorqueQPWeights(torque=-1.0)


# ---------------------------------------------------------------------------------------------- real robot
def _robot_problem(wrench, fz_min=8.0, mu=0.8):
    from wbc_modes.robot import description as robots
    from wbc_modes.robot.model import RobotModel
    from wbc_modes.robot.springs import JointSprings

    desc = robots.load("elastic_quadruped")
    robot = RobotModel(desc)
    springs = JointSprings(desc)
    # trunk low and pitched, FL + HR on the ground behind / ahead of the hips, moving forward
    q = robot.stance_configuration(np.array([0.02, 0.165, 0.01]), feet_x={"HR": -0.2, "FL": 0.13},
                                   legs=("FL", "HR"))
    v = np.zeros(11)
    v[:3] = [0.8, -0.3, 0.1]
    feet = ("HR", "FL")
    dyn = robot.compute(q, v, feet)
    act = np.array(robot.leg_indices(list(feet)))
    f_known = np.zeros(11)
    f_known[3:] = springs.torques(q[3:]) - 0.025 * v[3:]
    swing = np.setdiff1d(np.arange(3, 11), act)
    f_known[swing] += 0.5  # some swing-leg torques
    tmax = np.array(desc.torque_limit_vector())[act - 3]
    prob = build_torque_qp(dyn.M, dyn.h, dyn.J, dyn.Jdot_v, f_known, act, wrench, tmax, np.diag([4.3, 4.3, 0.1]),
                           mu=mu, fz_min=fz_min, key=feet)
    return prob, dyn, f_known, act


def test_real_robot_qp_satisfies_full_dynamics_cone_and_limits():
    prob, dyn, f_known, act = _robot_problem(np.array([4.0, -6.0, 0.3]))
    sol = TorqueQP().solve(prob)
    assert sol.ok
    gen = f_known.copy()
    gen[act] += sol.tau
    assert np.max(np.abs(dyn.M @ sol.qdd + dyn.h - gen - dyn.J.T @ sol.lam)) < 1e-8
    assert np.max(np.abs(dyn.J @ sol.qdd + dyn.Jdot_v)) < 1e-8
    fx, fz = sol.lam[0::2], sol.lam[1::2]
    assert np.all(np.abs(fx) <= 0.8 * fz + 1e-8) and np.all(fz >= 8.0 - 1e-8)
    assert np.all(np.abs(sol.tau) <= 10.0 + 1e-8)
    achieved = np.diag([4.3, 4.3, 0.1]) @ (sol.qdd[:3] - prob.qdd_passive[:3])
    assert np.allclose(achieved, [4.0, -6.0, 0.3], rtol=2e-2, atol=0.05)


def test_real_robot_qp_enforces_the_cone_on_the_total_force():
    # a large backward wrench: the spring + controller force would slide; the QP keeps |F_x| <= μ F_z
    prob, _, _, _ = _robot_problem(np.array([-60.0, 0.0, 0.0]))
    sol = TorqueQP().solve(prob)
    assert sol.ok
    fx, fz = sol.lam[0::2], sol.lam[1::2]
    assert np.max(np.abs(fx) - 0.8 * fz) > -1e-6  # a cone face is active
    assert np.all(np.abs(fx) <= 0.8 * fz + 1e-8)
    achieved = np.diag([4.3, 4.3, 0.1]) @ (sol.qdd[:3] - prob.qdd_passive[:3])
    assert achieved[0] > -60.0 + 1.0  # so the wrench is not fully met


def test_changed_torque_limits_reach_the_warm_started_solver():
    """A new tau_max for an existing contact set must change the solver's bounds, not only the problem's."""
    rng = np.random.default_rng(3)
    n_v = 5
    L = rng.normal(size=(n_v, n_v))
    M = L @ L.T + n_v * np.eye(n_v)
    J = np.zeros((2, n_v))
    J[0, 0] = J[1, 1] = 1.0
    args = dict(M=M, h=np.zeros(n_v), J=J, Jdot_v=np.zeros(2), f_known=np.zeros(n_v),
                actuated_idx=np.array([3, 4]), wrench=np.array([5.0, 40.0, 2.0]))
    stack = default_stack(np.diag([4.3, 4.3, 0.1]), mu=0.8, fz_min=0.0)
    qp = TorqueQP()
    first = qp.solve(stack.build(QPInputs(tau_max=np.array([100.0, 100.0]), **args)))
    assert first.ok
    tight = qp.solve(stack.build(QPInputs(tau_max=np.array([0.5, 0.5]), **args)))
    assert tight.ok, tight.status  # solved within the new bounds (no fallback, no re-init needed)
    assert np.all(np.abs(tight.tau) <= 0.5 + 1e-7)
    assert qp.n_fallbacks == 0


def test_pseudo_inverse_torques_realise_the_trunk_wrench_on_the_real_robot():
    """§VI-C: τ_st = J_pqᵀ u_p gives the trunk the reduced model's wrench Hᵀ u_p (virtual work over the
    admissible motions, feet fixed on the ground: Φᵀ τ = Hᵀ u_p with Φ = ∂q_legs/∂x_b by finite differences)."""
    from wbc_modes import JointSprings, ReducedModel, RobotModel
    from wbc_modes.robot import description as robots

    desc = robots.load("elastic_quadruped")
    robot, springs, red = RobotModel(desc), JointSprings(desc), ReducedModel()
    pair = ("HR", "FL")
    legs = 3 + springs.pair_indices[springs._pair_index(pair)]  # [hind hip, hind knee, front hip, front knee]
    feet_x = {"HR": -0.15, "FL": 0.18}
    u_p = np.array([0.3, -2.0, 0.5, 4.0])
    for x_b in ([0.02, 0.17, 0.0], [-0.03, 0.16, 0.05]):
        x_b = np.asarray(x_b)
        q = robot.stance_configuration(x_b, feet_x, pair)
        geo = springs.pair_geometry(q[3:], pair)
        tau = pseudo_inverse_torques(geo.dp_dq, u_p)
        eps = 1e-6
        Phi = np.stack([(robot.stance_configuration(x_b + eps * e, feet_x, pair)[legs]
                         - robot.stance_configuration(x_b - eps * e, feet_x, pair)[legs]) / (2 * eps)
                        for e in np.eye(3)], axis=-1)
        feet = robot.foot_positions(q, pair)
        np.testing.assert_allclose(Phi.T @ tau, red.H(x_b, feet).T @ u_p, atol=1e-6)



def test_a_misled_warm_start_is_retried_cold_before_falling_back():
    """ProxQP warm-started from a distant previous solution can call a feasible QP primal infeasible (seen once
    in a 20 s speed change); the solver then solves it again from a fresh solver instead of falling back."""

    class Misled(TorqueQP):
        def _attempt(self, problem, varying):
            x, status, iters, res, viol = super()._attempt(problem, varying)
            if self.n_solves == 1 and self.n_cold_retries == 0:  # the second solve's warm attempt "fails"
                return x, "PROXQP_PRIMAL_INFEASIBLE", iters, res, viol
            return x, status, iters, res, viol

    M, nle, J, jdv, fk = generic(11)
    builder = Builder(M_B, fz_min=0.0)
    qp = Misled()
    first = qp.solve(builder.build(M, nle, J, jdv, fk, ACT, [1.0, 1.0, 0.0], 5.0, key="k"))
    second = qp.solve(builder.build(M, nle, J, jdv, fk, ACT, [2.0, 0.5, 0.0], 5.0, key="k"))
    assert first.ok and second.ok and second.fallback == ""
    assert qp.n_cold_retries == 1 and qp.n_fallbacks == 0 and qp.n_inits == 2


def test_a_slow_warm_solve_is_kept_and_the_next_tick_starts_cold():
    """A warm-started solve that needed more than ``warm_restart_iterations`` (seen after a trot → pronk switch:
    hundreds per tick for 0.3 s, while the same problem solved cold takes 5) keeps its solution, and its key's
    solver is created anew for the next tick; fast warm solves keep their solver."""

    class Slow(TorqueQP):
        def _attempt(self, problem, varying, reduce=None):
            x, status, iters, res, viol = super()._attempt(problem, varying, reduce)
            return x, status, (400 if self.n_solves == 1 else iters), res, viol  # the second solve "needed" 400

    M, nle, J, jdv, fk = generic(11)
    builder = Builder(M_B, fz_min=0.0)
    qp = Slow(warm_restart_iterations=50)
    sols = [qp.solve(builder.build(M, nle, J, jdv, fk, ACT, [1.0 + k, 1.0, 0.0], 5.0, key="k")) for k in range(4)]
    assert all(s.ok and s.fallback == "" for s in sols) and sols[1].iterations == 400
    assert qp.n_warm_restarts == 1 and qp.n_inits == 2  # one new solver: at the third solve, none after
    with pytest.raises(ParameterError, match="warm_restart_iterations"):
        TorqueQP(warm_restart_iterations=0)


@pytest.mark.parametrize("seed", range(4))
def test_the_compiled_checks_equal_the_problem_methods(seed):
    """The solver's compiled checks (:mod:`wbc_modes.control.qp._kernels`) equal the problem's own methods:
    the residuals at any x (feasible or not), and finiteness with a NaN / inf planted in each array."""
    from wbc_modes.control.qp._kernels import finite_problem, solution_residuals

    M, nle, J, jdv, fk = generic(seed)
    prob = build_torque_qp(M, nle, J, jdv, fk, ACT, [5.0, -3.0, 0.4], 2.0, M_B, mu=0.8, fz_min=0.5)
    rng = np.random.default_rng(seed)
    for x in (TorqueQP().solve(prob).tau, None):
        x = rng.normal(size=prob.n) * 3.0 if x is None else np.concatenate([prob.qdd_passive, prob.lam_passive, x])
        res, viol = solution_residuals(prob.A, prob.b, prob.C, prob.l, prob.u, x)
        assert res == pytest.approx(prob.dynamics_residual(x), rel=1e-12, abs=1e-12)
        assert viol == pytest.approx(prob.inequality_violation(x), rel=1e-12, abs=1e-12)
    arrays = ("H", "g", "A", "b", "C", "l", "u")

    def finite(p):
        return finite_problem(*(getattr(p, a) for a in arrays))

    assert finite(prob)
    for name in arrays:
        for bad in (np.nan, np.inf):
            p = prob.copy()
            getattr(p, name).flat[rng.integers(getattr(p, name).size)] = bad
            # an infinite bound is a free row; a NaN anywhere, or an inf in the data, is a broken problem
            assert finite(p) == (name in ("l", "u") and bad == np.inf)


def test_the_compiled_passive_solve_equals_numpy_and_falls_back_on_a_singular_jacobian():
    """solve_passive with the loop's buffers (one compiled call) = without them (numpy), a repeated foot too."""
    from wbc_modes.control.qp import solve_passive

    M, nle, J, jdv, fk = generic(2)
    for Jc, jd in ((J, jdv), (np.vstack([J[:2], J[:2]]), np.concatenate([jdv[:2], jdv[:2]]))):
        m = M.shape[0] + Jc.shape[0]
        ref = solve_passive(M, nle, Jc, jd, fk)
        got = solve_passive(M, nle, Jc, jd, fk, np.full((m, m), np.nan), np.full(m, np.nan))
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)
        assert np.max(np.abs(M @ got[:11] + nle - fk - Jc.T @ got[11:])) < 1e-9
