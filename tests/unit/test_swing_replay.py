"""wbc_modes.control.swing.replay: the swing the controller flies, replayed on a plan (the design's swing check)."""

from __future__ import annotations

import numpy as np
import pytest

from wbc_modes.control.swing.design import SwingDesign, SwingGeometry, swing_settings_from_plan
from wbc_modes.control.swing.path import stance_states
from wbc_modes.control.swing.replay import flown_swing
from wbc_modes.errors import ParameterError
from wbc_modes.gaits import paper_library
from wbc_modes.robot.model import RobotModel
from wbc_modes.robot.springs import JointSprings


@pytest.fixture(scope="module")
def setup():
    robot = RobotModel("elastic_quadruped")
    return robot, JointSprings(robot.desc, mode="exact"), paper_library(0.8), SwingGeometry.of(robot)


def test_the_trot_swing_follows_the_controllers_schedule_over_one_stride(setup):
    """Retract from lift-off, sweep from the other pair's touch-down, attack from its take-off; the whole swing is
    t_stance + 2 t_flight long; the pair's spring torques are the robot's springs at the targets; under the other
    pair's stance the feet clear the ground by the design's c; the last target is the attack configuration."""
    robot, springs, lib, geo = setup
    gm = lib["trot"]
    plan = gm.planner.touchdown(12.0)
    st = swing_settings_from_plan(plan, gm.model, geo, "trot", SwingDesign())
    fs = flown_swing(robot, springs, gm.model, plan, st, "trot")
    T = plan.t_stance + 2 * plan.t_flight
    assert fs.t[-1] == pytest.approx(T, abs=1e-3) and len(fs.t) == len(fs.mode) == fs.q.shape[0]
    first = {m: fs.t[[i for i, x in enumerate(fs.mode) if x == m][0]] for m in ("retract", "sweep", "attack")}
    assert first["retract"] == 0.0
    assert first["sweep"] == pytest.approx(plan.t_flight, abs=1.5e-3)
    assert first["attack"] == pytest.approx(plan.t_flight + plan.t_stance, abs=1.5e-3)
    sweep = np.array([m == "sweep" for m in fs.mode])
    assert np.all(np.abs(fs.clearance[sweep][-50:] - 0.02) < 1e-3)  # held at c once the sweep has settled
    np.testing.assert_allclose(fs.r[-1], [plan.r_atk, plan.r_atk], atol=1e-6)
    names = list(robot.desc.leg_names)
    cols = [2 * names.index(fs.legs[0]), 2 * names.index(fs.legs[0]) + 1, 2 * names.index(fs.legs[1]),
            2 * names.index(fs.legs[1]) + 1]
    q8 = np.array(robot.desc.q_fix_joints(), dtype=np.float64)
    q8[cols] = fs.q[-1]
    np.testing.assert_allclose(fs.tau_spring[-1], springs.torques(q8)[cols], atol=1e-12)
    np.testing.assert_allclose(fs.ratio, np.abs(fs.tau_spring) / 10.0)
    same = flown_swing(robot, springs, gm.model, plan, st, "trot", stance=stance_states(gm.model, plan))
    np.testing.assert_array_equal(same.q, fs.q)  # precomputed stance states: the same replay
    m = fs.shortened(float(plan.r_atk))
    assert m.shape == fs.ratio.shape and m.any() and not m[0].any() and not m[-1].any()
    ratio, k, j = fs.worst_shortened(float(plan.r_atk))
    assert ratio == pytest.approx(fs.ratio[m].max()) and m[k, j]


def test_the_pronk_swings_within_its_flight_and_bad_requests_are_refused(setup):
    robot, springs, lib, geo = setup
    gm = lib["pronk"]
    plan = gm.planner.touchdown(14.0)
    st = swing_settings_from_plan(plan, gm.model, geo, "pronk", SwingDesign())
    fs = flown_swing(robot, springs, gm.model, plan, st, "pronk")
    assert fs.t[-1] == pytest.approx(plan.t_flight, abs=1e-3)
    assert fs.mode[0] == "sweep" and fs.mode[-1] == "attack"  # extended by the pronk's extension rule
    with pytest.raises(ParameterError, match="gait"):
        flown_swing(robot, springs, gm.model, plan, st, "gallop")
    with pytest.raises(ParameterError, match="dt"):
        flown_swing(robot, springs, gm.model, plan, st, "pronk", dt=0.0)


def test_the_least_torque_hold_is_the_cheapest_static_hold_and_the_flown_swing_aims_at_it(setup):
    """``SwingDesign(hold="least_torque")``: the hold angle is the grid's argmin of the shortened pair's static
    spring torque at the lowest hip height (checked against a finer brute force), retracting and sweeping legs aim
    at it (ahead of the hip), and the replayed sweep holds it at the clearance length."""
    import math

    from wbc_modes.control.swing.design import least_torque_hold_angle, stance_hip_heights

    robot, springs, lib, geo = setup
    gm = lib["trot"]
    plan = gm.planner.touchdown(14.0)
    z = float(stance_hip_heights(gm.model, plan)[1].min())
    lo, hi = abs(geo.l1 - geo.l2) + 0.02, float(plan.r_atk)  # the design's commanded lengths

    def cost(a: float) -> float:
        r = float(np.clip((z - 0.02) / math.cos(a), lo, hi))
        pair = springs.pairs[0]
        return float(np.max(np.abs(pair.torques_exact(pair.configuration(np.array([a, r, a, r])))))) / 10.0

    a_max = min(2.0 * abs(float(plan.alpha_atk)), 1.2)
    a = least_torque_hold_angle(z, 0.02, springs, 10.0, (lo, hi), a_max)
    fine = min(cost(x) for x in np.linspace(0.0, a_max, 601))
    assert cost(a) <= fine + 0.01 and cost(a) < cost(abs(float(plan.alpha_atk))) and 0.0 < a < a_max
    st = swing_settings_from_plan(plan, gm.model, geo, "trot", SwingDesign(hold="least_torque"), springs=springs)
    assert st.hold_angle == pytest.approx(a)
    assert swing_settings_from_plan(plan, gm.model, geo, "trot", SwingDesign()).hold_angle is None
    fs = flown_swing(robot, springs, gm.model, plan, st, "trot")
    sweep = np.array([m == "sweep" for m in fs.mode])
    phi = plan.x_b[2]  # the sweep ends at the hold angle (world frame ≈ trunk frame: the stance barely pitches)
    np.testing.assert_allclose(fs.beta[sweep][-1], [st.hold_angle, st.hold_angle], atol=0.02 + abs(float(phi)))
    with pytest.raises(ParameterError, match="springs"):
        swing_settings_from_plan(plan, gm.model, geo, "trot", SwingDesign(hold="least_torque"))
    with pytest.raises(ParameterError, match="hold"):
        SwingDesign(hold="tilted")


def test_a_robot_description_chooses_its_swing_hold_for_the_controller_and_the_design_tool(tmp_path):
    """``gait.swing_hold`` in a description: the preset made for the robot flies it, the design tool checks it."""
    import json

    from wbc_modes.control.presets import preset
    from wbc_modes.design.checks import DesignChecker
    from wbc_modes.errors import RobotDescriptionError
    from wbc_modes.robot import description as robots

    src = json.loads((robots.HERE / "elastic_quadruped" / "description.json").read_text())
    src["urdf"] = str(robots.HERE / "elastic_quadruped" / src["urdf"])
    src.setdefault("gait", {})["swing_hold"] = "least_torque"
    (tmp_path / "description.json").write_text(json.dumps(src))
    robot = RobotModel(robots.load(str(tmp_path)))
    sched = preset("trot", robot=robot).swing_schedule
    assert sched.design.hold == "least_torque"
    assert sched(10.0).hold_angle is not None and 0.0 < sched(10.0).hold_angle < 1.2  # from the robot's springs
    assert preset("trot", robot=RobotModel("elastic_quadruped")).swing_schedule(10.0).hold_angle is None
    assert preset("trot", robot=RobotModel("elastic_quadruped")).swing_schedule.design.hold == "attack"
    assert DesignChecker(robot, (0.5, 1.0)).swing_design.hold == "least_torque"
    src["gait"]["swing_hold"] = "sideways"
    (tmp_path / "description.json").write_text(json.dumps(src))
    with pytest.raises(RobotDescriptionError, match="swing_hold"):
        robots.load(str(tmp_path))


def test_a_robot_description_adds_the_feasibility_takeoff_to_its_gaits(tmp_path):
    """``gait.takeoff_feasibility`` in a description: every gait's preset made for the robot also takes off when
    the passive ground forces leave the feasible set (the planar A1's; the paper robot's trot keeps its rules); a
    value that is not a boolean is refused, named."""
    import json

    from wbc_modes.control.phase import PhaseEstimator
    from wbc_modes.control.presets import preset
    from wbc_modes.errors import RobotDescriptionError
    from wbc_modes.robot import description as robots

    a1 = RobotModel("a1_planar")
    trot = preset("trot", robot=a1)
    assert trot.contact.takeoff_feasibility and trot.contact.stretch_margin == 0.0
    assert preset("pronk", robot=a1).contact.takeoff_feasibility
    assert not preset("trot", robot=RobotModel("elastic_quadruped")).contact.takeoff_feasibility
    legs = a1.desc.leg_names
    ends = [a1.desc.legs[leg].end for leg in legs]
    est = PhaseEstimator(a1.desc.gaits["trot"], legs, ends, trot.contact)
    assert est.rule_names == ("force", "feasibility", "stretch")
    src = json.loads((robots.HERE / "a1_planar" / "description.json").read_text())
    src["gait"]["takeoff_feasibility"] = "yes"
    (tmp_path / "description.json").write_text(json.dumps(src))
    with pytest.raises(RobotDescriptionError, match="takeoff_feasibility.*'yes'"):
        robots.load(str(tmp_path))
