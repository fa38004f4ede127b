"""The planned swing (wbc_modes.control.swing): leg dynamics against Pinocchio, the polar map against finite
differences, the path problem's boundary values, costs and constraints, and the follower's tables."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from wbc_modes.control.settings import ControllerSettings, with_overrides
from wbc_modes.control.swing import JointPath, LegDynamics, PathSettings
from wbc_modes.control.swing.follower import PlannedSwing, SolvedPath
from wbc_modes.control.swing.path import build_problem, stance_states, swing_timeline
from wbc_modes.errors import ParameterError, WbcModesError
from wbc_modes.gaits import paper_library
from wbc_modes.robot.model import RobotModel


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel("elastic_quadruped")


@pytest.fixture(scope="module")
def trot10():
    gm = paper_library(0.8)["trot"]
    return gm, gm.planner.touchdown(10.0)


def test_leg_identification_is_exact_for_every_leg(robot):
    for leg in robot.desc.leg_names:
        dyn, resid = LegDynamics.of(robot, leg, 10.0, 650.0, 0.21)
        assert resid < 1e-12, leg
        assert dyn.knee_sign == (-1.0 if robot.legs[leg].knee_forward else 1.0)
        assert dyn.mass == pytest.approx(0.184)


def test_inverse_dynamics_equals_pinocchio_rnea_with_base_acceleration(robot):
    """u with k = 0 and b = 0 is Pinocchio's RNEA of the leg joints, the trunk translating with (ẍ, z̈)."""
    rng = np.random.default_rng(3)
    desc = robot.desc
    for leg in ("FL", "HR"):
        dyn, _ = LegDynamics.of(robot, leg, 0.0, 0.0, 0.21)
        i = list(desc.joint_names).index(desc.legs[leg].hip)
        for _ in range(5):
            q = np.concatenate([[0.0, 1.0, 0.0], np.array(desc.q_fix_joints())])
            v, a = np.zeros(11), np.zeros(11)
            th, thd, thdd = rng.normal(size=2), 3 * rng.normal(size=2), 20 * rng.normal(size=2)
            acc = rng.normal(size=2) * 5
            q[3 + i:5 + i], v[3 + i:5 + i], a[3 + i:5 + i], a[:2] = th, thd, thdd, acc
            ref = robot.rnea(q, v, a)[3 + i:5 + i]
            field = np.array([[-acc[0], -robot.gravity_acc - acc[1]]])
            got = dyn.inverse_dynamics(JointPath(th[None], thd[None], thdd[None]), field)
            np.testing.assert_allclose(got.net[0], ref, atol=1e-12)
            np.testing.assert_allclose(got.motor[0], ref, atol=1e-12)  # no springs, no friction: u = net


def test_spring_gradient_matches_the_potential_by_finite_differences():
    dyn = LegDynamics(0.12, 0.12, -1.0, (2e-3, 4e-4, 0.0, 3e-4, 3e-4), (0.0, -0.015), (0.0, -0.004), 0.184,
                      10.0, 650.0, 0.21, 0.025)
    q = np.array([[0.3, -1.1], [-0.4, -0.6]])

    def U(qq):
        b, r = dyn.polar(qq)
        return 0.5 * 10.0 * b**2 + 0.5 * 650.0 * (r - 0.21) ** 2

    h = 1e-7
    fd = np.stack([(U(q + h * e) - U(q - h * e)) / (2 * h) for e in np.eye(2)], -1)
    np.testing.assert_allclose(dyn.spring_gradient(q), fd, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("knee", [1.0, -1.0])
def test_joints_from_polar_inverts_the_polar_map_and_its_derivatives(knee):
    dyn = LegDynamics(0.12, 0.11, knee, (2e-3, 4e-4, 0.0, 3e-4, 3e-4), (0.0, -0.015), (0.0, -0.004), 0.184,
                      0.0, 0.0, 0.21)
    t = np.linspace(0.0, 0.3, 6001)
    b, r = 0.4 * np.sin(20 * t), 0.17 + 0.02 * np.cos(30 * t)
    jp = dyn.joints_from_polar(b, r, 8 * np.cos(20 * t), -0.6 * np.sin(30 * t), -160 * np.sin(20 * t),
                               -18 * np.cos(30 * t))
    bb, rr = dyn.polar(jp.q)
    np.testing.assert_allclose(bb, b, atol=1e-12)
    np.testing.assert_allclose(rr, r, atol=1e-12)
    assert np.all(np.sign(jp.q[:, 1]) == knee)
    np.testing.assert_allclose(np.gradient(jp.q, t, axis=0)[5:-5], jp.qd[5:-5], atol=2e-5)
    np.testing.assert_allclose(np.gradient(jp.qd, t, axis=0)[5:-5], jp.qdd[5:-5], atol=2e-3)


def test_a_length_out_of_reach_is_refused_with_its_value():
    dyn = LegDynamics(0.12, 0.12, 1.0, (2e-3, 4e-4, 0.0, 3e-4, 3e-4), (0.0, -0.015), (0.0, -0.004), 0.184,
                      0.0, 0.0, 0.21)
    with pytest.raises(ParameterError, match=r"0\.25"):
        dyn.joints_from_polar([0.0], [0.25], [0.0], [0.0], [0.0], [0.0])


def test_timeline_is_ballistic_in_flight_and_follows_the_stance(trot10):
    gm, plan = trot10
    tl = swing_timeline(gm.model, plan, "trot", 400.0)
    assert tl.t[-1] == pytest.approx(plan.t_stance + 2 * plan.t_flight)
    assert np.all(tl.field[tl.flight] == 0.0)
    assert tl.z_hip[0] == pytest.approx(plan.x_b_takeoff[1])
    st = ~tl.flight
    assert st.any() and np.all(tl.z_hip[st] < plan.x_b_takeoff[1] + 1e-9)  # the stance compresses the legs
    tp = swing_timeline(paper_library(0.8)["pronk"].model, paper_library(0.8)["pronk"].planner.touchdown(14.0),
                        "pronk", 400.0)
    assert tp.flight.all() and tp.pairs == 2
    with pytest.raises(ParameterError, match="bound"):
        swing_timeline(gm.model, plan, "bound", 400.0)


def test_problem_boundary_values_hold_for_any_free_coefficients(robot, trot10):
    gm, plan = trot10
    p = gm.model.params
    prob = build_problem(robot, gm.model, plan, "trot", (p.k_alpha, p.k_r, p.r0), 0.025, PathSettings())
    rng = np.random.default_rng(0)
    c = prob.coefficients(prob.free(prob.starts()["uniform"]) + 0.01 * rng.normal(size=prob._free.size))
    np.testing.assert_allclose(prob.equalities(c), 0.0, atol=1e-12)
    b, r, bd, rd, _, _ = prob.polar(c)
    np.testing.assert_allclose([b[0], r[0], bd[0], rd[0]], [*prob.p0, *prob.pd0], atol=1e-12)
    np.testing.assert_allclose([b[-1], r[-1], bd[-1], rd[-1]], [*prob.p1, 0.0, 0.0], atol=1e-12)
    # the take-off state is the stance leg's: the plan's attack angle mirrored, swinging backwards
    assert prob.p0[0] == pytest.approx(-plan.p_atk[0], abs=1e-9) and prob.pd0[0] < 0.0
    assert prob.clearance == PathSettings().clearance
    assert build_problem(robot, gm.model, plan, "trot", (p.k_alpha, p.k_r, p.r0), 0.025,
                         PathSettings(clearance=None)).clearance == robot.desc.foot_radius


def test_costs_add_up_and_the_objective_is_their_smoothed_sum(robot, trot10):
    gm, plan = trot10
    p = gm.model.params
    s = PathSettings(abs_work_weight=0.0, smoothing=1e-6)
    prob = build_problem(robot, gm.model, plan, "trot", (p.k_alpha, p.k_r, p.r0), 0.025, s)
    c = prob.starts()["uniform"]
    costs = prob.costs(c)
    assert costs.copper <= costs.electrical <= costs.copper + costs.positive_work + 1e-9
    assert costs.positive_work <= costs.abs_work
    assert prob.objective(c) == pytest.approx(costs.electrical + costs.compensation, rel=1e-4)
    assert costs.compensation > 0.0
    # the copper loss is R u² / k_t² of the torques recomputed independently from the joint path
    ev = prob.evaluate(c)
    loss = s.resistance / s.torque_constant**2
    cu = sum(float(np.sum(loss * t.motor**2 * prob.dt[:, None])) for t in ev["torques"])
    assert costs.copper == pytest.approx(cu)


def test_the_solved_path_is_feasible_and_cheaper_than_its_starts(robot, trot10):
    gm, plan = trot10
    p = gm.model.params
    prob = build_problem(robot, gm.model, plan, "trot", (p.k_alpha, p.k_r, p.r0), 0.025,
                         PathSettings(pitch_max=math.radians(5.0), max_iterations=60))
    starts = {"uniform": prob.starts()["uniform"]}
    path = prob.solve(starts)
    assert np.min(prob.inequalities(path.coefficients)) > -1e-3
    assert prob.objective(path.coefficients) < prob.objective(starts["uniform"])
    assert path.costs.max_torque <= prob.tau_max * 1.001
    assert path.costs.min_clearance > -1e-4


def test_follower_flies_each_swing_in_the_robots_last_swing_time(robot):
    legs = [LegDynamics.of(robot, n, 10.0, 650.0, 0.21)[0] for n in robot.desc.leg_names]
    n = 20
    coef = np.concatenate([np.linspace(-0.4, 0.4, n), np.full(n, 0.18)])
    sp = SolvedPath(0.3, coef, {"electrical": 1.0}, np.zeros((11, 2)), np.array([0.0, 0.2, 0.8, 1.0]))
    ps = PlannedSwing(legs, dt=1e-3)
    ps.apply(sp)
    q, qd, u = np.zeros(8), np.zeros(8), np.zeros(8)
    assert ps.targets(0.0, q, qd, u) == []
    ps.event("takeoff", [0, 3], 1.0)  # no angles given: no lift-off offset
    assert ps.targets(1.0, q, qd, u) == [0, 3]
    b, r = legs[0].polar(q[None, 0:2])
    assert b[0] == pytest.approx(-0.4) and r[0] == pytest.approx(0.18)
    assert ps.path_time(0, 1.1) == (pytest.approx(0.1), 1.0)  # no swing measured yet: the path's own time
    ps.event("takeoff", [0], 1.05)  # a repeated take-off does not restart a leg in flight
    assert ps.liftoff[0] == 1.0
    ps.event("touchdown", [0, 3], 1.25)
    assert ps.swing_duration == pytest.approx(0.25) and ps.rate == pytest.approx(1.2)
    assert ps.targets(1.26, q, qd, u) == []
    ps.event("takeoff", [1, 2], 2.0)
    assert ps.path_time(1, 2.1) == (pytest.approx(0.12), pytest.approx(1.2))  # stretched into 0.25 s
    assert ps.path_time(1, 2.3) == (pytest.approx(0.3), 0.0)  # past its end: held there until its touch-down
    ps.leave([0], 2.3)  # a bounced leg holds the end of its path
    assert 0 in ps.targets(2.3, q, qd, u)
    ps.join([0], 2.31)
    assert ps.liftoff[0] != ps.liftoff[0]
    ps.event("touchdown", [1, 2], 2.32)
    # the lift-off offset decays to the path over the first flight
    def on_path(leg: int, s: float) -> np.ndarray:  # the path's joints at path time s, from its own spline
        return legs[leg].joints_from_polar(*(np.atleast_1d(x) for x in sp.polar(np.array([s])))).q[0]

    q0 = np.zeros(8)
    q0[6:8] = on_path(3, 0.0) + np.array([0.05, -0.02])
    ps.event("takeoff", [3], 3.0, q0, np.zeros(8))
    ps.targets(3.0, q, qd, u)
    np.testing.assert_allclose(q[6:8], q0[6:8])
    ps.targets(3.0 + 0.2 * 0.3 / ps.rate + 1e-9, q, qd, u)
    k = int(round(0.2 * 0.3 / 1e-3))
    np.testing.assert_allclose(q[6:8], on_path(3, k * 1e-3), atol=1e-9)
    # another energy's path (or none) from now on: the leg in flight finishes the one it lifted off on
    other = SolvedPath(0.3, np.concatenate([np.linspace(0.3, -0.3, n), np.full(n, 0.2)]), {"electrical": 1.0},
                       np.zeros((11, 2)), np.array([0.0, 0.2, 0.8, 1.0]))
    ps.apply(other)
    assert ps.path is other and ps.flown(3) is sp
    t1 = 3.0 + 0.15 / ps.rate
    assert ps.targets(t1, q, qd, u) == [3]
    np.testing.assert_allclose(q[6:8], on_path(3, round(0.15 / 1e-3) * 1e-3), atol=1e-9)
    ps.apply(None)  # no path at this energy: the legs lifting off from now on fly the swing schedule
    assert ps.active and ps.targets(3.01, q, qd, u) == [3]
    ps.event("touchdown", [3], 3.25)
    ps.event("takeoff", [0, 1], 3.3)
    assert not ps.active and ps.targets(3.31, q, qd, u) == [] and ps.flown(0) is None
    ps.reset()
    assert np.all(np.isnan(ps.liftoff)) and ps.swing_duration is None


def test_swing_path_setting_is_typed_and_reaches_the_controller_by_override():
    s = with_overrides(ControllerSettings(), {"swing_path": {"abs_work_weight": 2.0}})
    assert s.swing_path == PathSettings(abs_work_weight=2.0)
    assert with_overrides(ControllerSettings(), {"swing_path": True}).swing_path == PathSettings()
    with pytest.raises(ParameterError, match="swing_path"):
        ControllerSettings(swing_path={"clearance": 0.01})  # type: ignore[arg-type]
    for bad in ({"torque_fraction": 1.5}, {"pitch_max": -1.0}, {"control_points": 3}, {"clearance": math.nan}):
        with pytest.raises(ParameterError):
            PathSettings(**bad)


def test_efficiency_report_names_its_commit_and_tabulates_bound_and_runs(tmp_path):
    from sim.efficiency_report import bound_rows, provenance, write_report

    rows = bound_rows([10.0], [1.0], pitch_max_deg=5.0, max_iterations=5)
    run = tmp_path / "trot10.json"
    run.write_text(json.dumps({"cost_of_transport": 1.2, "mean_speed": 0.7,
                               "baseline_no_springs": {"cost_of_transport": 0.7, "mean_speed": 0.69}}))
    out = tmp_path / "eff.md"
    stamp = provenance()
    fig = tmp_path / "eff" / "f.png"
    fig.parent.mkdir()
    fig.write_bytes(b"png")
    write_report(rows + [{"energy": 14.0, "abs_work_weight": 1.0, "clearance_m": 0.015, "pitch_max_deg": 0.5,
                          "feasible": False, "reason": "no feasible ... least margin torque [N m] -2.5'), ..."}],
                 [run], out, stamp, [fig])
    text = out.read_text()
    assert "| 14 | 15 | 1 | no (least margin: torque [N m] -2.5) |" in text
    assert "![f](eff/f.png)" in text
    assert stamp["commit"] in text and "| 10 | 15 | 1 |" in text
    assert "| trot10 | elastic | 1.200 |" in text and "| trot10 | rigid | 0.700 |" in text
    data = json.loads(out.with_suffix(".json").read_text())
    assert data["provenance"]["commit"] == stamp["commit"] and data["bound"][0]["energy"] == 10.0


def test_gradients_equal_central_differences(robot, trot10):
    """The objective's gradient and the constraints' Jacobian (pointwise derivatives chained through the spline)
    against central differences of the objective and constraints themselves."""
    gm, plan = trot10
    p = gm.model.params
    prob = build_problem(robot, gm.model, plan, "trot", (p.k_alpha, p.k_r, p.r0), 0.025, PathSettings())
    x = prob.free(prob.starts()["uniform"]) + 0.002 * np.random.default_rng(0).normal(size=prob._free.size)
    assert prob.objective_free(x) == pytest.approx(prob.objective(prob.coefficients(x)), rel=1e-12)
    h = 1e-6
    E = np.eye(x.size)
    fd = np.array([(prob.objective_free(x + h * e) - prob.objective_free(x - h * e)) / (2 * h) for e in E])
    g = prob.objective_gradient(x)
    assert np.max(np.abs(g - fd)) < 1e-4 * np.max(np.abs(fd))
    fdJ = np.stack([(prob.inequalities_free(x + h * e) - prob.inequalities_free(x - h * e)) / (2 * h) for e in E], 1)
    J = prob.inequality_jacobian(x)
    assert J.shape == fdJ.shape
    assert np.max(np.abs(J - fdJ)) < 1e-5 * np.max(np.abs(fdJ))


def test_path_cache_key_carries_the_settings_the_format_and_the_numerics(robot, monkeypatch):
    from wbc_modes.control.swing import follower
    from wbc_modes.modes import manifold

    lib = paper_library(0.8)
    ps = follower.PathSchedule("trot", robot, lib, (10.0, 650.0, 0.21), 0.025, PathSettings())
    k = ps.cache_key(10.0, 1)
    assert k == ps.cache_key(10.0, 1) and k != ps.cache_key(10.0, -1) and k != ps.cache_key(11.0, 1)
    other = follower.PathSchedule("trot", robot, lib, (10.0, 650.0, 0.21), 0.025, PathSettings(clearance=0.01))
    assert other.cache_key(10.0, 1) != k
    monkeypatch.setattr(manifold, "NUMERICS_VERSION", manifold.NUMERICS_VERSION + 1)
    assert ps.cache_key(10.0, 1) != k
    monkeypatch.setattr(follower, "PATH_FORMAT", follower.PATH_FORMAT + 1)
    assert ps.cache_key(10.0, 1) != k


def test_a_free_arrival_frees_only_the_angles_rate_at_the_touch_down(robot, trot10):
    """``free_arrival``: the leg still lands at its attack configuration, radially at rest, but its angle's rate at
    the touch-down is one more free coefficient (the leg may swing through its attack angle); it needs no hold."""
    gm, plan = trot10
    p = gm.model.params
    s = PathSettings(hold_fraction=0.0, free_arrival=True)
    prob = build_problem(robot, gm.model, plan, "trot", (p.k_alpha, p.k_r, p.r0), 0.025, s)
    held = build_problem(robot, gm.model, plan, "trot", (p.k_alpha, p.k_r, p.r0), 0.025,
                         PathSettings(hold_fraction=0.0))
    assert prob._free.size == held._free.size + 1
    rng = np.random.default_rng(1)
    rates = set()
    for _ in range(3):
        c = prob.coefficients(prob.free(prob.starts()["uniform"]) + 0.01 * rng.normal(size=prob._free.size))
        b, r, bd, rd, _, _ = prob.polar(c)
        np.testing.assert_allclose([b[-1], r[-1], rd[-1]], [prob.p1[0], prob.p1[1], 0.0], atol=1e-12)
        rates.add(round(float(bd[-1]), 9))
    assert len(rates) == 3  # the arrival rate moves with the free coefficients
    with pytest.raises(ParameterError, match="free_arrival needs hold_fraction = 0"):
        PathSettings(free_arrival=True)
    with pytest.raises(ParameterError, match="free_arrival must be True or False"):
        PathSettings(hold_fraction=0.0, free_arrival=1)  # type: ignore[arg-type]


def test_which_assumption_binds_section_sets_each_swing_beside_the_runs_stance_and_rigid_baseline(tmp_path):
    """The stride ratios are (swing + measured stance) / rigid, computed here by hand from the same numbers; the
    relaxations reach the solver (a dropped torque margin is the row's torque fraction); an unknown name is an
    error that names it."""
    from sim.efficiency_report import RELAXATIONS, assumption_rows, assumption_section, run_rows

    rows = assumption_rows([10.0], [1.0], clearance=0.005, relaxations=["none", "torque"], max_iterations=5)
    assert [r["relaxation"] for r in rows] == ["none", "torque"]
    assert rows[0]["torque_fraction"] == PathSettings().torque_fraction and rows[1]["torque_fraction"] == 1.0
    assert RELAXATIONS["all"][1]["clearance"] == 0.0 and RELAXATIONS["all"][1]["free_arrival"] is True
    with pytest.raises(WbcModesError, match="bogus"):
        assumption_rows([10.0], [1.0], relaxations=["bogus"])
    run = tmp_path / "trot10_eq19.json"
    run.write_text(json.dumps({
        "cost_of_transport": 1.2, "cost_of_transport_stance": 0.1, "cost_of_transport_electrical": 8.0,
        "cost_of_transport_electrical_swing": 7.9,
        "baseline_no_springs": {"cost_of_transport": 0.8, "cost_of_transport_electrical": 3.0,
                                "cost_of_transport_stance": 0.7, "cost_of_transport_electrical_swing": 0.1}}))
    fake = [{"energy": 10.0, "relaxation": "none", "abs_work_weight": 1.0, "clearance_m": 0.005, "feasible": True,
             "cot_electrical": 4.0, "cot_abs_work": 0.5, "cot_compensation": 0.2, "max_torque_Nm": 7.0},
            {"energy": 10.0, "relaxation": "torque", "abs_work_weight": 20.0, "clearance_m": 0.005,
             "feasible": False, "reason": "no feasible ... least margin torque [N m] -1.5'), ..."}]
    text = "\n".join(assumption_section(fake, run_rows([run])))
    work, elec = (0.5 + 0.1) / 0.8, (4.0 + 0.2 + (8.0 - 7.9)) / 3.0
    assert f"| 10 | none | 1 | yes | 4.00 | 0.50 | 7.00 | {work:.2f} | {elec:.2f} |" in text
    assert "| 10 | torque | 20 | no (least margin: torque [N m] -1.5) |" in text
    assert "one swing meeting both targets (|work| ≤ 0.7, electrical ≤ 1.5): none" in text  # 0.75 > 0.7
    assert "feasible as planned" in text and "not a lower bound" in text and "weights w = 1, 20 " in text


def test_the_copper_rows_add_up_to_the_paths_copper_and_the_section_states_what_they_show():
    """copper_rows splits the solved path's copper by segment and joint: the twelve entries sum to the path's own
    copper; the radial forces are k_r (r0 − r) of the path and of the reduced model's stance; the section prints
    each row, the control-point comparison and the lean a leg at rest length would need (acos((z − c)/r0))."""
    from sim.efficiency_report import copper_rows, copper_section

    rows = copper_rows([10.0], ["none"], clearance=0.005, control_points=[26, 30], max_iterations=5)
    assert [r["control_points"] for r in rows] == [26, 30]
    for r in rows:  # (both feasible at 10 J even with 5 SLSQP iterations: the checks below always run)
        assert r["feasible"], r.get("reason")
        assert sum(map(sum, r["copper_cot"])) == pytest.approx(r["cot_copper"], rel=1e-9)
        assert r["swing_radial_force_N"] > 0.0 and r["longest_swing_leg_m"] < r["r0_m"]
    gm = paper_library(0.8)["trot"]
    plan, p = gm.planner.touchdown(10.0), gm.model.params
    _, xs, _ = stance_states(gm.model, plan)
    r_st = np.array([[gm.model.h(x[:3])[1], gm.model.h(x[:3])[3]] for x in xs])  # eq. (5) along eq. (7)'s stance
    assert rows[0]["stance_radial_force_N"] == pytest.approx(p.k_r * (p.r0 - r_st.mean()), rel=1e-12)
    assert 20.0 < rows[0]["stance_radial_force_N"] < 30.0  # the trunk's weight shared by a pair, about
    fake = [{"energy": 10.0, "relaxation": "none", "control_points": n, "clearance_m": 0.005, "r0_m": 0.21,
             "k_r": 650.0, "k_alpha": 10.0, "stance_radial_force_N": 24.0, "lowest_stance_hip_m": 0.16,
             "highest_hip_m": 0.18, "feasible": True, "cot_electrical": el, "cot_copper": 2.0,
             "cot_abs_work": 0.7, "copper_cot": [[0.1, 0.1, 0.1, 0.1], [0.1, 0.6, 0.1, 0.6], [0.1, 0.0, 0.0, 0.0]],
             "swing_radial_force_N": 30.0, "longest_swing_leg_m": 0.176} for n, el in ((26, 4.0), (40, 4.2))]
    fake.append({**fake[0], "energy": 12.0, "feasible": False, "reason": "no"})
    measured = [{"run": "trot10_eq19", "robot": "rigid", "cost_of_transport_electrical": 3.0,
                 "cost_of_transport_electrical_swing": 0.1}]
    text = "\n".join(copper_section(fake, None, measured))
    assert "10 J: 1.20 against 2.90." in text  # the knees' 0.6 + 0.6 beside the rigid stance's 3.0 − 0.1
    assert "| 10 | none | 26 | 4.00 | 2.00 | 0.10 | 0.10 | 0.10 | 0.10 | 0.10 | 0.60 |" in text
    assert "| 12 | none | 26 | no | – |" in text and "– / 0.210" in text
    assert "within 5 % of each other" in text  # (4.2 − 4.0) / 4.0
    assert "carry 60–60 %" in text  # (0.6 + 0.6) / 2.0
    ang = math.acos((0.18 - 0.005) / 0.21)
    assert f"{math.degrees(ang):.0f}° from the vertical" in text and f"{10.0 * ang:.1f} N m of the hip" in text


def test_the_report_runs_the_planned_swing_at_each_work_weight_through_the_controllers_settings():
    from sim.efficiency_report import run_swings

    swings = run_swings([1.0, 20.0])
    assert [t for t, _ in swings] == ["eq19", "path", "pathw20"]
    s = with_overrides(ControllerSettings(), swings[2][1])
    assert s.swing_path == PathSettings(abs_work_weight=20.0)
    assert with_overrides(ControllerSettings(), swings[1][1]).swing_path == PathSettings()
    assert with_overrides(ControllerSettings(), swings[0][1]).swing_path is None
