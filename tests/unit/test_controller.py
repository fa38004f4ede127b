"""WholeBodyController (wbc_modes.control.controller): one tick, logged terms that add up, phases, QP on the
real robot model, and the same spring / friction torques the PyBullet world applies."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from wbc_modes.control.controller import ControlOutput, WholeBodyController
from wbc_modes.control.estimation.contact_forces import joint_torque_forces
from wbc_modes.control.presets import preset
from wbc_modes.control.settings import with_overrides
from wbc_modes.control.swing.reflexes import RoughnessMarginSettings
from wbc_modes.errors import ParameterError
from wbc_modes.gaits import GaitLibrary
from wbc_modes.params import SagittalParams
from wbc_modes.robot import description as robots
from wbc_modes.robot.model import RobotModel
from wbc_modes.robot.springs import JointSprings

DESC = robots.load("elastic_quadruped")


@pytest.fixture(scope="module")
def parts(model):
    robot = RobotModel(DESC)
    springs = JointSprings(DESC, mode="exact")
    return robot, springs, GaitLibrary(model.params, mu=0.8)


def make(parts, gait: str = "trot", energy: float = 10.0, **overrides) -> WholeBodyController:
    """The gait's preset with ``overrides`` (flat setting names, as ``--option controller={...}``)."""
    robot, springs, lib = parts
    return WholeBodyController(robot, springs, with_overrides(preset(gait), overrides), lib, energy=energy)


def state(t, q, v=None, fz=None):
    ff = np.zeros((4, 2))
    if fz is not None:
        ff[:, 1] = fz
    return SimpleNamespace(t=t, q=np.asarray(q, float), v=np.zeros(11) if v is None else np.asarray(v, float),
                           foot_forces=ff)


def stance_state(parts, group=("FL", "HR"), v=None):
    robot = parts[0]
    q = robot.stance_configuration(np.array([0.0, 0.17, 0.0]),
                                   feet_x={"HR": -0.165 + 0.03, "FL": 0.165 + 0.03}, legs=group)
    return q


def check_sums(out: ControlOutput) -> None:
    assert np.array_equal(out.tau, out.tau_motor)
    assert np.allclose(out.tau_total, out.tau_motor + out.tau_spring + out.tau_friction, atol=0, rtol=0)
    assert np.allclose(out.tau_motor, out.tau_stance + out.tau_swing, atol=0, rtol=0)
    assert np.all((out.tau_stance == 0) | (out.tau_swing == 0))  # disjoint legs
    assert np.allclose(out.wrench, out.u_st + out.u_in + out.u_k, atol=1e-12)


def test_flight_tick_terms_add_up_and_follow_eq19(parts):
    c = make(parts)
    q = stance_state(parts)
    q[1] = 0.25
    rng = np.random.default_rng(0)
    v = np.concatenate([[0.3, -0.2, 0.1], rng.normal(scale=0.5, size=8)])
    out = c.step(state(0.0, q, v))
    check_sums(out)
    assert out.phase == "flight" and out.stance_legs == () and out.qp_ok
    assert np.all(out.wrench == 0)
    springs = parts[1]
    assert np.allclose(out.tau_spring, springs.torques(q[3:]))
    assert np.allclose(out.tau_friction, -0.025 * v[3:])
    # eq. (19) with spring compensation: motor + spring = K_p (q_d - q) - K_v q̇ (inside the torque limits), the
    # gains of this energy's swing settings
    sw = c.settings.swing_for(10.0)
    assert np.all(c.flight.kp == sw.kp) and np.all(c.flight.kv == sw.kv)
    pd = sw.kp * (out.q_des - q[3:]) - sw.kv * v[3:]
    inside = np.abs(out.tau_swing) < 10.0 - 1e-9
    assert np.allclose((out.tau_swing + out.tau_spring)[inside], pd[inside], atol=1e-12)


def test_touchdown_needs_dwell_then_stance_qp_realises_full_dynamics(parts):
    c = make(parts, touchdown_dwell=0.002, force_threshold=5.0)
    q = stance_state(parts)
    v = np.zeros(11)
    v[0] = 0.5
    fz = np.array([20.0, 0.0, 0.0, 20.0])  # FL and HR loaded
    o1 = c.step(state(0.000, q, v, fz))
    o2 = c.step(state(0.001, q, v, fz))
    o3 = c.step(state(0.002, q, v, fz))
    assert o1.phase == o2.phase == "flight"
    assert o3.event == "touchdown" and o3.phase == "stance" and o3.stance_legs == ("FL", "HR")
    check_sums(o3)
    assert o3.qp_ok and o3.qp_fallback == ""
    # stance legs get QP torques, the other pair eq. (19); the other pair was released to sweep
    st = np.array([0, 1, 6, 7])
    assert np.all(o3.tau_swing[st] == 0) and np.all(o3.tau_stance[[2, 3, 4, 5]] == 0)
    assert [c.flight.schedule.mode[i] for i in (1, 2)] == ["sweep", "sweep"]
    # the QP's solution satisfies eq. (1) with the springs, friction and swing torques, and the cone
    robot = parts[0]
    dyn = robot.compute(q, v, ("HR", "FL"))
    lam = np.concatenate([o3.grf_qp[3], o3.grf_qp[0]])  # HR, FL
    gen = np.zeros(11)
    gen[3:] = o3.tau_total
    # v̇ from the no-slip dynamics with these torques
    K = np.block([[dyn.M, -dyn.J.T], [dyn.J, np.zeros((4, 4))]])
    sol = np.linalg.solve(K, np.concatenate([gen - dyn.h, -dyn.Jdot_v]))
    assert np.allclose(sol[11:], lam, atol=1e-6)
    fx, fzq = lam[0::2], lam[1::2]
    fz_min = c.settings.qp.fz_min  # [N] (the contact threshold δ_z in the presets)
    assert np.all(np.abs(fx) <= 0.8 * fzq + 1e-7) and np.all(fzq >= fz_min - 1e-7)
    assert np.all(np.abs(o3.tau) <= 10.0 + 1e-9)


def test_takeoff_blocked_after_touchdown_and_needs_a_low_force_dwell(parts):
    # the paper's per-foot rule (the preset's flight rule would wait for both feet: the trunk is at rest here)
    c = make(parts, touchdown_dwell=0.0, takeoff_block=0.03, takeoff_dwell=0.003, stretch_margin=None,
             takeoff_apex_margin=None)
    q = stance_state(parts)
    hi = np.array([20.0, 0.0, 0.0, 20.0])
    lo = np.array([1.0, 0.0, 0.0, 20.0])
    assert c.step(state(0.0, q, fz=hi)).event == "touchdown"
    t = 0.001
    # the impact bounce: a force drop inside the block does nothing
    for _ in range(20):
        assert c.step(state(t, q, fz=lo)).phase == "stance"
        t += 0.001
    c.step(state(t, q, fz=hi))
    t = 0.05
    # after the block: a single low sample is not enough, the dwell is
    assert c.step(state(t, q, fz=lo)).phase == "stance"
    assert c.step(state(t + 0.001, q, fz=hi)).phase == "stance"
    evs = [c.step(state(t + 0.002 + 0.001 * k, q, fz=lo)).event for k in range(5)]
    assert "takeoff" in evs and evs.index("takeoff") == 3  # low at +2, +3, +4, +5 ms: dwell 3 ms
    # the lifted pair retracts, the next pair extends to the attack configuration
    assert [c.flight.schedule.mode[i] for i in (0, 3)] == ["retract", "retract"]
    assert [c.flight.schedule.mode[i] for i in (1, 2)] == ["attack", "attack"]
    assert c.phase.scheduled == ("FR", "HL")


def test_a_stance_at_rest_below_the_touchdown_height_ends_only_when_the_group_is_unloaded(parts):
    """The flight rule (ContactSettings.takeoff_apex_margin = 0): at rest in the stance state the apex is the
    trunk's height, below the plan's touch-down height, so one foot unloading is not a take-off."""
    c = make(parts, touchdown_dwell=0.0, takeoff_block=0.0, takeoff_dwell=0.003, stretch_margin=None,
             takeoff_apex_margin=0.0)
    assert c.settings.contact.takeoff_apex_margin == 0.0
    q = stance_state(parts)
    assert q[1] < c.z_td
    assert c.step(state(0.0, q, fz=np.array([20.0, 0.0, 0.0, 20.0]))).event == "touchdown"
    one = [c.step(state(0.001 * k, q, fz=np.array([1.0, 0.0, 0.0, 20.0]))).event for k in range(1, 8)]
    assert "takeoff" not in one
    both = [c.step(state(0.008 + 0.001 * k, q, fz=np.array([1.0, 0.0, 0.0, 1.0]))).event for k in range(5)]
    assert both.index("takeoff") == 3  # both low from +0 ms: the dwell of 3 ms


def test_infeasible_stance_qp_falls_back_to_the_pseudo_inverse(parts, tmp_path):
    # a minimum normal force far above the robot's weight cannot be met: fallback, counted, saved
    c = make(parts, touchdown_dwell=0.0, fz_min=500.0, qp_save_dir=str(tmp_path))
    q = stance_state(parts)
    out = c.step(state(0.0, q, fz=np.array([20.0, 0.0, 0.0, 20.0])))
    assert out.phase == "stance" and not out.qp_ok and out.qp_fallback == "given"
    check_sums(out)
    assert c.qp.solver.n_fallbacks == 1 and len(c.qp.solver.saved_paths) == 1
    from wbc_modes.control.qp import replay

    again, meta = replay(c.qp.solver.saved_paths[0])
    assert not again.ok  # the saved problem reproduces the failure
    assert str(meta["status"]).startswith("PROXQP_") and str(meta["status"]) != "PROXQP_SOLVED"


def test_logged_spring_and_friction_torques_are_what_the_world_applies(parts):
    from sim.world import PyBulletWorld

    springs = parts[1]
    c = make(parts)
    with PyBulletWorld(DESC, springs=springs) as world:
        q0 = stance_state(parts)
        q0[1] = 0.25
        v0 = np.zeros(11)
        v0[3:] = 0.7
        world.reset(q0, v0)
        for _ in range(5):
            st = world.read()
            out = c.step(st)
            world.apply(out.tau)
            after = world.read()
            assert np.allclose(after.tau_spring, out.tau_spring, atol=1e-12)
            assert np.allclose(after.tau_motor, out.tau_motor, atol=1e-12)
            assert np.allclose(after.tau_motor + after.tau_spring - 0.025 * st.v[3:], out.tau_total, atol=1e-12)


def test_bad_arguments(parts):
    with pytest.raises(ParameterError):
        make(parts, gait="gallop")
    with pytest.raises(ParameterError):
        make(parts, force_source="magic")
    with pytest.raises(ParameterError):
        make(parts, takeoff_block=-1.0)
    with pytest.raises(ParameterError, match="unknown controller setting 'kpp'"):
        make(parts, kpp=3.0)
    robot, springs, lib = parts
    with pytest.raises(ParameterError):
        WholeBodyController(robot, springs, None, lib, emulate_springs=springs)
    for bad in (2, -1, True, 1.0):  # the trot has two stance groups
        with pytest.raises(ParameterError, match=f"initial_group must be the index of one of the 2 .*got {bad!r}"):
            WholeBodyController(robot, springs, None, lib, initial_group=bad)


def test_the_initial_group_is_the_first_scheduled(parts):
    robot, springs, lib = parts
    groups = robot.desc.gaits["trot"]
    for k in (0, 1):
        c = WholeBodyController(robot, springs, None, lib, initial_group=k)
        assert c.phase.scheduled == tuple(groups[k])


def test_joint_torque_force_estimate_inverts_the_massless_leg_statics(parts):
    c = make(parts, force_source="joint_torque")
    q = stance_state(parts)
    q[2] = 0.05  # pitched trunk: the estimate rotates the leg Jacobians into the world frame
    rng = np.random.default_rng(3)
    lam = np.column_stack([rng.uniform(-5, 5, 4), rng.uniform(5, 40, 4)])  # [F_x, F_z] per leg
    tau = np.zeros(8)
    R = np.array([[np.cos(q[2]), -np.sin(q[2])], [np.sin(q[2]), np.cos(q[2])]])
    for i, leg in enumerate(DESC.leg_names):
        _, J = parts[0].legs[leg].fk(q[3 + 2 * i:5 + 2 * i])
        tau[2 * i:2 * i + 2] = -(R @ J).T @ lam[i]  # static balance τ + J_wᵀ λ = 0
    assert np.allclose(joint_torque_forces(c.robot, c.legs, q, tau), lam, atol=1e-9)
    # the controller's source: an estimator that keeps the plant's torques of the tick at its end, read by the next
    # tick's sense stage (zeros before the first tick)
    src = c.contact_forces
    assert "joint_torque_forces" in c.estimators.names and c.estimators["joint_torque_forces"] is src
    state = SimpleNamespace(foot_forces=np.full((4, 2), 99.0))  # the sensors are not read
    assert np.array_equal(src(state, q), np.zeros((4, 2)))
    src.end_tick(SimpleNamespace(tau_total=tau))
    assert np.allclose(src(state, q), lam, atol=1e-9)
    src.reset()
    assert np.array_equal(src(state, q), np.zeros((4, 2)))
    sensed = make(parts)
    assert "joint_torque_forces" not in sensed.estimators.names
    assert np.array_equal(sensed.contact_forces(state, q), state.foot_forces)


def test_the_legs_shorten_at_the_pds_pace_only_on_rough_ground(parts):
    """The controller lifts the swing legs without the rate limit once the ground estimate's roughness margin
    exceeds the foot's radius (:class:`~wbc_modes.control.swing.reflexes.RoughLift`), not before."""
    sw = preset("pronk").swing_for(14.0)
    assert math.isfinite(sw.target_rate)
    q0 = np.concatenate([[0.0, 0.17, 0.0], DESC.q_fix_joints()])
    robot = parts[0]
    for i, leg in enumerate(DESC.leg_names):  # every leg long and behind its hip: just lifted off
        hip = np.asarray(robot.legs[leg].hip)
        q0[3 + 2 * i:5 + 2 * i] = robot.legs[leg].ik(hip + 0.22 * np.array([math.sin(-0.25), -math.cos(-0.25)]))

    def knee_steps(roughness: float) -> np.ndarray:
        c = make(parts, "pronk", 14.0)
        first = c.step(state(0.0, q0))  # (the first tick resets the run: level ground)
        c.ground.roughness = roughness  # what the estimate would read after footholds off its plane
        return np.abs(c.step(state(1e-3, q0)).q_des - first.q_des)[1::2]

    rough = DESC.foot_radius / RoughnessMarginSettings().factor  # the roughness whose margin is one radius
    lim = sw.target_rate * 1e-3 + 1e-9
    assert np.all(knee_steps(0.0) <= lim) and np.all(knee_steps(0.9 * rough) <= lim)
    assert np.max(knee_steps(1.1 * rough)) > 3 * lim


def test_reset_forgets_the_previous_run(parts):
    """A controller reused for a second run from t = 0 must not keep the first run's state (e.g. the swing
    targets' rate limiter, which would otherwise freeze until the old clock is reached)."""
    q0 = np.concatenate([[0.0, 0.25, 0.0], DESC.q_fix_joints()])
    c = make(parts, target_rate=10.0)
    for k in range(50):
        c.step(state(20.0 + 1e-3 * k, q0))
    assert c.ticks == 50 and c.flight.last_target_time == pytest.approx(20.049)
    c.reset(0.0)
    assert c.ticks == 0 and c.flight.last_target_time is None
    out = [c.step(state(1e-3 * k, q0)) for k in range(100)]
    assert np.max(np.abs(out[-1].q_des - out[0].q_des)) > 0.05  # the targets move again


def test_legs_whose_joints_turn_the_other_way_are_driven_through_joint_signs(parts):
    """Solo8's hip axes point along +y (sigma = -1): the swing kinematics run on sign-flipped joint angles, and
    the commanded joint angles put each foot where the swing schedule says (checked through Pinocchio)."""
    from wbc_modes.robot.kinematics import leg_polar

    solo = RobotModel(robots.load("solo8"))
    c = WholeBodyController(solo, None, None, parts[2], energy=10.0)
    assert np.all(c.joint_signs == -1.0)
    q0 = c.initial_configuration(0.3)
    first = c.phase.scheduled_idx
    beta_atk, r_atk = c.flight.attack_polar(c.p_atk, 0.0, 0.0)
    for i, leg in enumerate(c.legs):
        foot, _ = solo.legs[leg].fk(q0[3 + 2 * i:5 + 2 * i])  # trunk frame, Pinocchio's own joint convention
        rel = foot - np.asarray(solo.legs[leg].hip)
        beta, r = np.arctan2(rel[0], -rel[1]), np.hypot(*rel)
        want = (beta_atk[i], r_atk[i]) if i in first else (c.flight.beta_fix[i], c.flight.settings.tuck_length)
        assert (beta, r) == pytest.approx(want, abs=1e-9), leg
    out = c.step(state(0.0, q0))  # a flight tick: the swing targets, in the robot's joint angles
    for i, leg in enumerate(c.legs):
        b, r = leg_polar(-out.q_des[2 * i], -out.q_des[2 * i + 1], c.l1, c.l2)
        foot, _ = solo.legs[leg].fk(out.q_des[2 * i:2 * i + 2])
        rel = foot - np.asarray(solo.legs[leg].hip)
        assert (np.arctan2(rel[0], -rel[1]), np.hypot(*rel)) == pytest.approx((b, r), abs=1e-9)
    check_sums(out)


def test_scenarios_run_any_robot_on_its_own_gait_library_and_weight():
    """Solo8's scenario plans on Solo8's reduced model (through Pinocchio) and its description's energies; the
    presets' forces scale with its weight; the paper's robot keeps Table I and 5 N exactly."""
    from sim.scenarios import ScenarioConfig, make_scenario
    from wbc_modes.gaits import library_for, paper_library

    sc = make_scenario(ScenarioConfig("trot", robot="solo8", duration=0.01, options={"qp_save_dir": None}))
    lib = library_for("solo8")
    assert sc.ctrl.gaits is lib and sc.energy == 4.9 and lib.energy_range == (4.45, 5.6)
    geo = SagittalParams.from_robot(sc.robot)
    assert lib.params.m == pytest.approx(geo.m) and lib.params.k_r == sc.desc.springs["k_r"]
    w = sc.robot.total_mass * 9.81
    assert sc.ctrl.settings.contact.force_threshold == pytest.approx(5.0 * w / (4.53 * 9.81), rel=1e-12)
    assert sc.ctrl.settings.qp.fz_min == sc.ctrl.settings.contact.force_threshold
    with pytest.raises(ParameterError, match=r"energy 10.0 J outside \[4.45, 5.6\] J of robot 'solo8'"):
        make_scenario(ScenarioConfig("trot", robot="solo8", energy=10.0, duration=0.01))
    paper = make_scenario(ScenarioConfig("trot", duration=0.01, options={"qp_save_dir": None}))
    assert paper.ctrl.gaits is paper_library(0.8) and paper.ctrl.settings.contact.force_threshold == 5.0


def test_pronk_takeoff_dwell_watches_the_force_the_rule_uses():
    """Per-end contact (pronk): one foot lifting early must not start the take-off dwell, or a single tick
    in which every foot reads low (an impact bounce) would end the stance at once."""
    from sim.scenarios.robot import build_controller

    robot, springs = RobotModel(DESC), JointSprings(DESC)
    c = build_controller(robot, springs, "pronk", 12.0, overrides=dict(
        takeoff_feasibility=False, touchdown_dwell=0.0, takeoff_block=0.0, takeoff_dwell=0.003, qp_save_dir=None,
        swing_schedule=None))
    q = robot.stance_configuration(np.array([0.0, 0.17, 0.0]))
    fl = c.legs.index("FL")
    loaded, one_low, all_low = np.full(4, 30.0), np.full(4, 30.0), np.full(4, 1.0)
    one_low[fl] = 1.0
    assert c.step(state(0.0, q, fz=loaded)).event == "touchdown"
    for k in range(1, 6):
        assert c.step(state(1e-3 * k, q, fz=one_low)).phase == "stance"
    assert c.step(state(6e-3, q, fz=all_low)).phase == "stance"  # one low tick: not yet (dwell 3 ms)
    for k in range(7, 10):
        out = c.step(state(1e-3 * k, q, fz=all_low))
    assert out.phase == "flight"  # low for the whole dwell: take-off


def test_a_singular_leg_geometry_in_stance_asks_no_wrench_and_is_counted(parts):
    from wbc_modes.errors import NumericalError

    c = make(parts, touchdown_dwell=0.0)

    class Singular(type(c.mode)):  # the same mode controller, whose evaluation hits a singular geometry
        def __call__(self, *args, **kwargs):
            raise NumericalError("H^T W^-1 H is singular")

    c.mode.__class__ = Singular
    out = c.step(state(0.0, stance_state(parts), fz=np.array([20.0, 0.0, 0.0, 20.0])))
    assert out.phase == "stance" and out.qp_ok
    assert np.all(out.wrench == 0.0) and np.all(out.u_p == 0.0)
    assert c.n_mode_failures == 1
    check_sums(out)


def test_stance_energy_uses_the_exact_pair_potential(parts):
    """E_st (eq. 18) of the stance side: kinetic + gravity + U_k of the group's pairs by ``potential_exact``."""
    from wbc_modes.control.tick import TickState

    c = make(parts)
    rng = np.random.default_rng(2)
    for group in c.groups:
        for _ in range(5):
            q = stance_state(parts, group) + np.concatenate([[0.0, 0.0, 0.0], rng.normal(scale=0.05, size=8)])
            v = rng.normal(scale=0.5, size=11)
            z4 = np.zeros(4)
            tick = TickState(0.0, q, v, q[3:], v[3:], np.zeros((4, 2)), z4, z4, np.zeros(8), np.zeros(8))
            spr, st = c.springs, c.stance
            pairs = [k for k, pr in enumerate(DESC.diagonal_pairs) if set(pr) <= set(group)]
            expected = (0.5 * v[:3] @ c.reduced.M_b @ v[:3] + st.m_b * st.g_acc * (q[1] - 0.02)
                        + sum(float(spr.pairs[k].potential_exact(q[3:][spr.pair_indices[k]])) for k in pairs))
            assert st.energy(tick, group, 0.02) == pytest.approx(expected, rel=0, abs=1e-12)


@pytest.mark.parametrize("gait", ["trot", "pronk"])
def test_spring_matching_adds_the_reduced_models_spring_wrench_difference(parts, gait):
    """With a spring mismatch x = Δθ/θ the stance asks the QP for the mode's wrench plus the reduced model's
    spring wrench of θ minus that of θ (1 + x) (two reduced models, eqs. 7, 11): the trunk feels the planned
    springs."""
    from dataclasses import replace

    from wbc_modes.control.tick import TickState
    from wbc_modes.reduced.model import ReducedModel

    c = make(parts, gait=gait, energy=14.0)
    group = c.groups[0]
    q = stance_state(parts, ("FL", "HR")) if gait == "trot" else parts[0].stance_configuration(
        np.array([0.0, 0.17, 0.0]), feet_x={leg: (-0.135 if leg[0] == "H" else 0.195) for leg in group}, legs=group)
    v = np.zeros(11)
    z4 = np.zeros(4)
    tick = TickState(0.0, q, v, q[3:], v[3:], np.zeros((4, 2)), z4, z4, c.springs.torques(q[3:]), np.zeros(8))
    st = c.stance
    dyn = st.terms(tick, group)
    r0 = st(tick, group, dyn, np.zeros(8))
    base = r0.wrench
    assert np.all(r0.u_k == 0.0)
    x = np.array([-0.08, 0.0, -0.1])  # k_α × 0.92, r0 × 0.9
    r1 = st(tick, group, dyn, np.zeros(8), x)
    got = r1.wrench
    np.testing.assert_allclose(r1.u_k, got - base, rtol=0, atol=1e-12)
    P = c.reduced.params
    other = ReducedModel(replace(P, k_alpha=P.k_alpha * (1 + x[0]), r0=P.r0 * (1 + x[2])))
    fp = dyn.foot_pos
    nh = len(fp) // 2
    feet = np.array([fp[:nh].mean(0), fp[nh:].mean(0)])
    expected = c.reduced.spring_force_xb(q[:3], feet) - other.spring_force_xb(q[:3], feet)
    assert np.linalg.norm(expected) > 1.0  # a real difference (r0 × 0.9 is 13.7 N a leg)
    np.testing.assert_allclose(got - base, expected, rtol=1e-9, atol=1e-9)


def test_robot_terms_give_the_feet_angular_rows(parts):
    """RobotDynamics.J_wy: the feet's angular velocity about y, against Pinocchio's frame velocity (so the contact
    point ρ below a foot centre moves by (J[0::2] − ρ J_wy) v along x)."""
    import pinocchio as pin

    robot = parts[0]
    rng = np.random.default_rng(5)
    q = stance_state(parts) + np.concatenate([[0.0, 0.0, 0.1], rng.normal(scale=0.1, size=8)])
    v = rng.normal(size=11)
    dyn = robot.compute(q, v, ("FL", "HR"))
    for i, leg in enumerate(dyn.feet):
        w = pin.getFrameVelocity(robot.model, robot.data, robot.foot_frame_ids[leg], pin.LOCAL_WORLD_ALIGNED)
        assert dyn.J_wy[i] @ v == pytest.approx(w.angular[1], abs=1e-12)


def test_single_support_realises_the_wrench_through_the_landed_foot_while_the_late_leg_searches(parts):
    c = make(parts, touchdown_dwell=0.002, single_support_after=0.01)
    q = stance_state(parts)
    v = np.zeros(11)
    v[0], v[1] = 0.5, -0.2
    fz = np.array([20.0, 0.0, 0.0, 0.0])  # FL loaded, HR late
    outs = [c.step(state(1e-3 * k, q, v, fz)) for k in range(12)]
    assert [o.phase for o in outs[:10]] == ["flight"] * 10
    o = outs[10]
    assert o.event == "touchdown" and o.event_reason == "single_support"
    assert o.stance_legs == ("FL",) and o.stance_group == ("FL", "HR") and c.phase.single_support
    check_sums(o)
    assert o.qp_ok
    # only FL's joints are the QP's; HR is a swing leg reaching for the ground (attack mode), FL's motors
    # carry the stance, and the QP's force is on FL alone
    assert np.all(o.tau_stance[[2, 3, 4, 5, 6, 7]] == 0) and np.any(o.tau_stance[[0, 1]] != 0)
    assert np.all(o.tau_swing[[0, 1]] == 0) and np.any(o.tau_swing[[6, 7]] != 0)
    assert [c.flight.schedule.mode[i] for i in range(4)] == ["stance", "sweep", "sweep", "attack"]
    assert np.all(o.grf_qp[[1, 2, 3]] == 0) and o.grf_qp[0, 1] >= c.settings.qp.fz_min - 1e-7
    # the QP's force on FL satisfies eq. (1) with FL alone in contact
    robot = parts[0]
    dyn = robot.compute(q, v, ("FL",))
    gen = np.zeros(11)
    gen[3:] = o.tau_total
    K = np.block([[dyn.M, -dyn.J.T], [dyn.J, np.zeros((2, 2))]])
    sol = np.linalg.solve(K, np.concatenate([gen - dyn.h, -dyn.Jdot_v]))
    assert np.allclose(sol[11:], o.grf_qp[0], atol=1e-6)
    # HR lands: it joins after the dwell and the QP then acts through both feet
    fz2 = np.array([20.0, 0.0, 0.0, 20.0])
    o2 = [c.step(state(0.012 + 1e-3 * k, q, v, fz2)) for k in range(3)]
    assert [x.stance_legs for x in o2] == [("FL",), ("FL",), ("FL", "HR")] and o2[-1].event == ""
    assert c.flight.schedule.mode[3] == "stance" and np.any(o2[-1].tau_stance[[6, 7]] != 0)
    assert np.all(o2[-1].tau_swing[[0, 1, 6, 7]] == 0)


def test_single_support_extends_a_late_end_still_short(parts):
    """A pronk end still in its short sweep when the other end starts a single-support stance (the front feet never
    left the ground at a take-off, so the hind end had not been extended yet) is extended to the attack length at
    that touch-down: the extension rule runs in flight only, and a short end would never reach the ground."""
    c = make(parts, "pronk", energy=14.0, touchdown_dwell=0.002, single_support_after=0.01)
    legs = ("FL", "FR", "HL", "HR")
    q = parts[0].stance_configuration(np.array([0.0, 0.19, 0.0]),
                                      feet_x={"HL": -0.135, "HR": -0.135, "FL": 0.195, "FR": 0.195}, legs=legs)
    v = np.zeros(11)
    v[0], v[1] = 1.0, 0.3  # rising: the extension rule does not fire
    fz = np.array([20.0, 20.0, 0.0, 0.0])  # the front end loaded, the hind end late
    c.step(state(0.0, q, v, fz))
    c.flight.schedule.set([2, 3], "sweep", 0.0)  # the hind end short, as after a take-off
    outs = [c.step(state(1e-3 * k, q, v, fz)) for k in range(1, 12)]
    k_td = next(k for k, o in enumerate(outs) if o.event == "touchdown")
    assert all(c_.phase == "flight" for c_ in outs[:k_td])
    o = outs[k_td]
    assert o.event_reason == "single_support" and o.stance_legs == ("FL", "FR")
    assert [c.flight.schedule.mode[i] for i in range(4)] == ["stance", "stance", "attack", "attack"]
    assert np.all(o.tau_swing[[0, 1, 2, 3]] == 0) and np.any(o.tau_swing[[4, 5, 6, 7]] != 0)


def test_a_robot_with_a_bent_or_unequal_leg_is_refused_naming_the_leg():
    from dataclasses import replace

    from wbc_modes.control._checks import check_straight_legs

    robot = RobotModel(DESC)
    legs = tuple(robot.legs)
    assert check_straight_legs(robot, legs) == robot.legs[legs[0]].lengths
    for bad in ({"u2": (0.02, -0.12)}, {"u1": (0.0, -0.10)}, {"sigma": 0.5}):
        bent = dict(robot.legs, HL=replace(robot.legs["HL"], **bad))
        with pytest.raises(ParameterError, match=r"leg HL") as err:
            check_straight_legs(SimpleNamespace(legs=bent, desc=robot.desc), legs)
        assert "straight legs" in str(err.value) and str(next(iter(bad.values()))) in str(err.value)


def test_the_swing_stage_holds_the_reflexes_by_name_configured_from_each_energys_physics(parts):
    """``ctrl.swing`` holds the preset's reflexes (added and removed by name, like the take-off rules); at each
    energy they are configured from its plan and the swing PD: the scuff lift is the clearance c, the late
    search grows from r_atk to the reach minus its margin at (L − r_atk) ω_n, ω_n = sqrt(K_p / I_leg)."""
    from wbc_modes.control.swing.design import SwingGeometry
    from wbc_modes.control.swing.reflexes import LateSearch, ScuffSettings, build_reflex

    c = make(parts, "trot", 10.0)
    assert c.swing.reflex_names == ("roughness_margin", "rough_lift", "scuff", "late_search")
    sw = c.settings.swing_for(10.0)
    omega = math.sqrt(sw.kp / SwingGeometry.of(parts[0]).leg_inertia)
    search = c.swing.reflex("late_search")
    assert search.length == pytest.approx(0.24 - 0.02)
    assert search.rate == pytest.approx((search.length - c.plan.r_atk) * omega)
    assert c.swing.reflex("scuff").lift == pytest.approx(sw.clearance)
    c.set_target(14.0, ramp_per_stride=10.0)
    c.begin(14.0)  # E^d = 14 J from the next tick
    assert search.rate == pytest.approx((search.length - c.plan.r_atk)
                                        * math.sqrt(c.settings.swing_for(14.0).kp / SwingGeometry.of(parts[0]).leg_inertia))
    removed = c.swing.remove_reflex("late_search")
    assert isinstance(removed, LateSearch) and "late_search" not in c.swing.reflex_names
    c.swing.add_reflex(removed)
    assert c.swing.reflex_names[-1] == "late_search"
    with pytest.raises(ParameterError, match="exists already"):
        c.swing.add_reflex(build_reflex(ScuffSettings()))
    with pytest.raises(ParameterError, match="no swing reflex named 'skid'"):
        c.swing.remove_reflex("skid")
    bare = make(parts, "trot", 10.0, swing_reflexes={"scuff": None, "late_search": {"rate": 0.5}})
    assert bare.swing.reflex_names == ("roughness_margin", "rough_lift", "late_search")
    assert bare.swing.reflex("late_search").rate == 0.5
    from sim.cli import _option  # the CLI's --option parses JSON: null removes a reflex

    key, value = _option('controller={"swing_reflexes": {"scuff": null, "late_search": {"rate": 0.5}}}')
    assert key == "controller" and value == {"swing_reflexes": {"scuff": None, "late_search": {"rate": 0.5}}}


def test_the_sense_stage_reads_the_springs_from_the_estimator_or_the_model(parts):
    """With the spring estimator the sense stage's source is it; without (``spring_adaptation`` = 0) the model's
    springs, through the estimator's null object: no update, no relative estimate, the model's torques."""
    from wbc_modes.control.estimation.spring_adapt import ModelSpringTorques

    on = make(parts)
    assert on.spring_estimate is not None and on.spring_source is on.spring_estimate
    off = make(parts, spring_adaptation=0.0)
    assert off.spring_estimate is None and isinstance(off.spring_source, ModelSpringTorques)
    q = stance_state(parts)
    src = off.spring_source
    assert src.update(0.0, np.zeros(11), np.zeros((4, 2)), 1.0, 5.0) is None and src.relative is None
    assert np.array_equal(src.spring_torques(off.springs, q[3:]), parts[1].torques(q[3:]))
    assert np.array_equal(src.spring_torques(None, q[3:]), np.zeros(8))
