"""Pronk flight rules of the WholeBodyController (short flights): extension on reaching the attack angle,
attack length fitted to the hips' height, and the scenario's pronk gain schedule."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from wbc_modes.control.controller import WholeBodyController
from wbc_modes.control.presets import PRONK_SHORT_FLIGHT_ENERGY, preset, pronk_swing
from wbc_modes.control.settings import with_overrides
from wbc_modes.errors import ParameterError
from wbc_modes.gaits import GaitLibrary
from wbc_modes.robot import description as robots
from wbc_modes.robot.kinematics import leg_ik
from wbc_modes.robot.model import RobotModel
from wbc_modes.robot.springs import JointSprings

DESC = robots.load("elastic_quadruped")


@pytest.fixture(scope="module")
def parts(model):
    return RobotModel(DESC), JointSprings(DESC, mode="exact"), GaitLibrary(model.params, mu=0.8)


def make(parts, **overrides) -> WholeBodyController:
    """The anchored pronk preset (the rules measured at 10 / 14 J, :func:`presets.pronk_anchored`) at 10 J with
    ``overrides`` (held fixed over the swing schedule)."""
    robot, springs, lib = parts
    return WholeBodyController(robot, springs, with_overrides(preset("pronk", "anchored"), overrides), lib,
                               energy=10.0)


def flight_state(c: WholeBodyController, beta: float, z: float, zdot: float, t: float = 0.0):
    """All legs at trunk-frame angle β and length 0.18 m, trunk at height z, pitch 0, no contact."""
    q = np.zeros(11)
    q[1] = z
    for i in range(4):
        q[3 + 2 * i], q[4 + 2 * i] = leg_ik(beta, 0.18, c.flight.knee_signs[i], c.l1, c.l2)
    v = np.zeros(11)
    v[1] = zdot
    return SimpleNamespace(t=t, q=q, v=v, foot_forces=np.zeros((4, 2)))


def test_arguments_are_validated(parts):
    with pytest.raises(ParameterError):
        make(parts, extend_angle_tol=-0.1)
    with pytest.raises(ParameterError):
        make(parts, fit_attack_length=math.nan)


def test_fitted_attack_length_reaches_the_ground_from_the_hips(parts):
    c = make(parts, fit_attack_length=0.0)
    a = c.p_atk[0]
    z = 0.18  # lower than the plan's touch-down height: the fitted length is shorter than r_atk
    hip_z = float(c.robot.legs[c.legs[0]].hip[1])  # the first leg's hip in the trunk frame [m]
    hips = (z + hip_z, z + hip_z)  # level trunk: both hips at the same height
    p = c.flight.fitted_attack(c.p_atk, hips, c.foot_radius, np.zeros(4))
    assert p[1] == pytest.approx(min(c.p_atk[1], (hips[0] - c.foot_radius) / math.cos(a)))
    assert p[1] < c.p_atk[1] and p[3] < c.p_atk[3]
    assert p[0] == c.p_atk[0] and p[2] == c.p_atk[2]  # angles unchanged
    high = (0.30 + hip_z,) * 2  # high above the ground: r_atk itself
    assert np.allclose(c.flight.fitted_attack(c.p_atk, high, c.foot_radius, np.zeros(4)), c.p_atk)
    c = make(parts, fit_attack_length=None)  # off: the plan's r_atk at any height
    assert np.array_equal(c.flight.fitted_attack(c.p_atk, hips, c.foot_radius, np.zeros(4)), c.p_atk)


def test_legs_extend_on_reaching_the_attack_angle_not_at_the_apex(parts):
    for tol, beta, zdot, expect in ((0.05, -0.1, -0.2, "sweep"),  # past the apex, still swinging: wait
                                    (0.05, None, 0.2, "attack"),  # at α_atk before the apex: extend
                                    (None, None, 0.2, "sweep"),  # apex rule: wait for ż <= 0
                                    (None, -0.1, -0.2, "attack")):
        c = make(parts, extend_angle_tol=tol)
        b = c.p_atk[0] if beta is None else beta
        c.step(flight_state(c, b, 0.25, zdot, 0.0))
        c.flight.schedule.set(range(4), "sweep", 0.0)
        c.step(flight_state(c, b, 0.25, zdot, 0.001))
        assert c.flight.schedule.mode == [expect] * 4, (tol, beta, zdot)


def test_pronk_swing_schedule_switches_regime_at_a_touchdown(parts):
    lo, hi = pronk_swing(10.0), pronk_swing(14.0)
    assert lo.extend_angle_tol is not None and lo.fit_attack_length is not None and lo.kp > hi.kp
    assert hi.extend_angle_tol is None and hi.fit_attack_length is None
    assert pronk_swing(PRONK_SHORT_FLIGHT_ENERGY).extend_angle_tol is None
    c = make(parts)
    assert c.flight.settings == lo and np.all(c.flight.kp == lo.kp)
    c.set_target(14.0, ramp_per_stride=10.0)
    assert c.energy_target == 10.0 and c.target == 14.0  # a target, not yet E^d
    st = flight_state(c, c.p_atk[0], 0.25, -0.1)
    st.foot_forces[:, 1] = 30.0  # every foot loaded: touch-down after the 2 ms dwell
    events = [c.step(SimpleNamespace(**{**st.__dict__, "t": 1e-3 * k})).event for k in range(3)]
    assert events == ["", "", "touchdown"]
    assert c.energy_target == 14.0 and c.flight.settings == hi and np.all(c.flight.kp == hi.kp)
