"""The command API (wbc_modes.control.command): validation, states, pending commands, the posture's maths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc_modes.control.command import (
    STATES,
    CommandSettings,
    LocomotionController,
    PostureSettings,
    PostureWrench,
    static_equilibrium,
)
from wbc_modes.control.command.posture import Posture
from wbc_modes.errors import CommandError, NumericalError, ParameterError, WbcModesError


@pytest.fixture(scope="module")
def robot():
    from wbc_modes.robot import description as robots
    from wbc_modes.robot.model import RobotModel

    return RobotModel(robots.load("elastic_quadruped"))


@pytest.fixture(scope="module")
def springs(robot):
    from wbc_modes.robot.springs import JointSprings

    return JointSprings(robot.desc, mode="exact")


@pytest.fixture()
def loco(robot, springs):
    return LocomotionController(robot, springs)


class _State:
    def __init__(self, t, q, v, forces):
        self.t, self.q, self.v, self.foot_forces = t, q, v, forces


def test_command_error_is_a_parameter_error():
    assert issubclass(CommandError, ParameterError) and issubclass(CommandError, WbcModesError)


def test_starts_standing_with_a_stand_command(loco):
    assert loco.state == "standing" and loco.state in STATES
    assert loco.stage == "stand" and loco.gait is None and loco.active is None
    assert loco.current_command.kind == "stand"


@pytest.mark.parametrize("gait", ["trot", "pronk"])
def test_speed_range_is_the_planned_range(loco, gait):
    v0, v1 = loco.speed_range(gait)
    planner = loco.gaits[gait].planner
    e0 = loco.stop_energy(gait)
    assert 0.0 < v0 < v1
    assert v0 == pytest.approx(float(planner.touchdown(e0).speed))
    assert e0 >= float(planner.gait_energy_range[0])


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"gait": "gallop", "speed": 1.0}, r"unknown gait 'gallop'; expected one of \['trot', 'pronk'\]"),
    ({"gait": "trot", "speed": float("nan")}, "speed must be a finite number"),
    ({"gait": "trot", "speed": "fast"}, "speed must be a finite number"),
    ({"gait": "trot", "speed": True}, "speed must be a finite number"),
    ({"gait": "trot", "speed": -0.8}, "the direction is its own argument"),
    ({"gait": "trot", "speed": 0.8, "direction": 2}, "direction must be"),
    ({"gait": "trot", "speed": 0.8, "direction": True}, "direction must be"),
])
def test_bad_commands_name_the_value(loco, kwargs, match):
    with pytest.raises(CommandError, match=match):
        loco.command(**kwargs)
    assert loco.current_command.kind == "stand"  # nothing pending after a refused command


@pytest.mark.parametrize("gait", ["trot", "pronk"])
def test_speed_outside_the_range_names_the_range(loco, gait):
    v0, v1 = loco.speed_range(gait)
    for speed in (0.5 * v0, 1.1 * v1):
        with pytest.raises(CommandError) as exc:
            loco.command(speed=speed, gait=gait)
        msg = str(exc.value)
        assert f"{v0:.3f}" in msg and f"{v1:.3f}" in msg and repr(speed) in msg


def test_speed_zero_is_a_stop_and_a_later_command_replaces_a_pending_one(loco):
    v0, v1 = loco.speed_range("trot")
    c1 = loco.command(speed=v0 + 0.1, gait="trot")
    assert c1.kind == "move" and c1.gait == "trot" and c1.direction == 1
    assert loco.state == "starting"  # pending: standing until the start
    c2 = loco.command(speed=v0 + 0.2, gait="pronk", direction=-1)
    assert loco.current_command == c2 and c2.gait == "pronk" and c2.direction == -1
    c3 = loco.command(speed=0.0)
    assert c3.kind == "stand" and c3.direction == -1 and loco.state == "standing"
    # defaults: the last move's gait, speed and direction, also after a stop; another gait: its start speed
    c4 = loco.command()
    assert (c4.gait, c4.speed, c4.direction) == ("pronk", c2.speed, -1)
    c5 = loco.command(gait="trot")  # a switch keeps the speed the other gait runs
    assert (c5.gait, c5.speed, c5.direction) == ("trot", c2.speed, -1)
    p0, p1 = loco.speed_range("pronk")
    fast = 0.5 * (max(v1, p1) + min(v1, p1))  # run by one gait only
    one, other = ("pronk", "trot") if p1 > v1 else ("trot", "pronk")
    loco.command(speed=fast, gait=one)
    c6 = loco.command(gait=other)  # a speed the gait does not run: its start energy's
    assert c6.speed == pytest.approx(float(loco.gaits[other].planner.touchdown(loco._start_energy(other)).speed))


def test_a_commanded_speed_is_held_by_the_gait_loop(loco):
    """Once a gait runs, a new speed goes to its speed loop at once (E^d follows at touch-downs)."""
    v0, _ = loco.speed_range("trot")
    loco.command(speed=v0 + 0.1, gait="trot")
    ctrl = loco.controller("trot", 1)
    loco._active, loco._mode, loco._running = ctrl, "gait", loco.current_command  # as after a start's lift-off
    loco.command(speed=v0 + 0.3)
    assert ctrl.speed_loop.commanded == pytest.approx(v0 + 0.3)
    assert loco.state == "starting"  # E^d has not reached the target yet
    loco.stop()
    assert loco.state == "stopping"
    loco.command(speed=v0 + 0.2, gait="pronk")
    assert loco.state == "switching"


def test_standing_configuration_is_the_springs_equilibrium(loco, robot):
    q = loco.standing_configuration()
    feet = robot.foot_positions(q, robot.desc.leg_names)
    assert np.allclose(feet[:, 1], robot.desc.foot_radius, atol=1e-9)  # on the ground
    model = loco.posture.wrench.model
    assert q[1] - robot.desc.foot_radius == pytest.approx(model.params.z_eq, abs=1e-9)
    assert q[0] == 0.0 and q[2] == 0.0


def test_static_equilibrium_residual_and_default_feet(loco):
    model = loco.posture.wrench.model
    x = static_equilibrium(model, model.default_feet)
    assert np.allclose(x, model.equilibrium(), atol=1e-9)
    feet = np.array([[-0.20, 0.005], [0.15, 0.005]])  # spread and shifted
    x = static_equilibrium(model, feet)
    res = model.spring_gradient(x, feet) + model.gravity_force
    assert np.max(np.abs(res[:2])) < 1e-8 and x[2] == 0.0
    assert feet[0, 0] < x[0] < feet[1, 0]


def test_static_equilibrium_refuses_feet_the_springs_cannot_carry(loco):
    model = loco.posture.wrench.model
    with pytest.raises(NumericalError, match="no static equilibrium"):
        static_equilibrium(model, np.array([[-1.0, 0.0], [1.0, 0.0]]))


def test_posture_wrench_restores_and_vanishes_at_rest(loco):
    model = loco.posture.wrench.model
    pw = PostureWrench(model, PostureSettings())
    feet = model.default_feet
    x_eq = static_equilibrium(model, feet)
    cmd = pw(x_eq, np.zeros(3), feet)
    assert np.allclose(cmd.wrench, 0.0, atol=1e-9)
    cmd = pw(x_eq + np.array([0.01, -0.01, 0.02]), np.zeros(3), feet)
    assert cmd.wrench[0] < 0 and cmd.wrench[1] > 0 and cmd.wrench[2] < 0
    # critically damped on each axis with the springs' stiffness at the equilibrium
    k_s = np.diag(model.stiffness(x_eq, feet)) / np.diag(model.M_b)
    assert np.allclose(pw.D, 2.0 * np.sqrt(pw.K + k_s))
    # the hop pumps in phase with ż, crouches at rest, and stops at its energy
    pw.mode, pw.hop_energy = "pump", 1e3
    m_g = model.params.m * model.params.g
    assert pw(x_eq, np.array([0.0, 0.3, 0.0]), feet).u_in[1] == pytest.approx(1.5 * m_g)
    assert pw(x_eq, np.array([0.0, -0.3, 0.0]), feet).u_in[1] == pytest.approx(-1.5 * m_g)
    assert pw(x_eq, np.zeros(3), feet).u_in[1] < 0
    pw.hop_energy = 0.0
    assert pw(x_eq, np.array([0.0, 0.3, 0.0]), feet).u_in[1] == 0.0


def test_posture_holds_the_standing_robot_with_the_springs(loco, robot):
    """At the springs' equilibrium on four loaded feet the QP asks nothing of the motors."""
    q = loco.standing_configuration()
    weight = robot.total_mass * 9.81
    forces = np.tile([0.0, weight / 4], (4, 1))
    out = loco.step(_State(0.0, q, np.zeros(robot.nv), forces))
    assert out.qp_ok and len(out.stance_legs) == 4
    assert np.max(np.abs(out.tau)) < 0.05  # [N m]: the legs' own weight only
    assert math.isclose(out.tau_total.sum(), (out.tau_motor + out.tau_spring + out.tau_friction).sum())


@pytest.mark.parametrize(("field", "value", "match"), [
    ("stiffness", (1.0, 2.0), "three finite numbers"),
    ("stiffness", (1.0, -2.0, 3.0), "three finite numbers"),
    ("damping_ratio", -1.0, "damping_ratio"),
    ("pump_acceleration", True, "pump_acceleration"),
    ("place_depth", float("nan"), "place_depth"),
])
def test_posture_settings_are_validated(field, value, match):
    with pytest.raises(ParameterError, match=match):
        PostureSettings(**{field: value})


def test_command_settings_are_validated():
    with pytest.raises(ParameterError, match="stop_ramp_factor"):
        CommandSettings(stop_ramp_factor=0.0)
    with pytest.raises(ParameterError, match="speed_loop"):
        CommandSettings(speed_loop={"gain": 0.5})  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="command_settings"):
        LocomotionController.__init__(object.__new__(LocomotionController), None, None,  # type: ignore[arg-type]
                                      command_settings="fast")  # type: ignore[arg-type]


def test_settings_for_unknown_gaits_are_refused(robot, springs):
    with pytest.raises(ParameterError, match="unknown gaits"):
        LocomotionController(robot, springs, settings={"gallop": None})  # type: ignore[dict-item]


def test_posture_needs_the_four_legged_controller(loco):
    with pytest.raises(ParameterError, match="pronk"):
        Posture(loco.controller("trot", 1))


def test_a_switch_taken_back_before_its_touchdown_restores_the_gaits_attack(loco):
    """A pending trot → pronk switch aims the flight at the pronk's attack; a trot command before the touch-down
    undoes it (the trot lands at its own plan's attack configuration) and clears the switching state."""
    v0, _ = loco.speed_range("trot")
    loco.command(speed=v0 + 0.3, gait="trot")
    ctrl = loco.controller("trot", 1)
    loco._active, loco._mode, loco._running = ctrl, "gait", loco.current_command  # as after a start's lift-off
    loco._reached = True
    loco.command(gait="pronk")
    assert loco.state == "switching"
    pronk_atk = np.asarray(loco._new_plan(loco.current_command).p_atk)
    ctrl.aim(pronk_atk)  # what the take-off before the switch does
    loco._aimed = True
    loco.command(gait="trot")
    assert loco.state == "moving"

    class _Quiet:  # one tick's worth of the gait's step, without a simulator: only the aim matters here
        def __getattr__(self, name):
            raise AssertionError(name)

    step = ctrl.step
    ctrl.step = lambda state: type("Out", (), {"event": ""})()  # type: ignore[method-assign]
    try:
        loco._step_gait(_Quiet())  # type: ignore[arg-type]
    finally:
        ctrl.step = step  # type: ignore[method-assign]
    assert np.allclose(ctrl.p_atk, ctrl.plan.p_atk) and not np.allclose(ctrl.p_atk, pronk_atk)
    assert not loco._aimed
