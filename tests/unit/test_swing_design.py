"""wbc_modes.control.swing.design: swing settings from the plan and the robot (no energy anchors), the spring
bound of the swing, the physics presets, and the flight controller's new rules (clearance lengths, time-based
pronk extension, spring feed-forward at the target)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc_modes.control import presets
from wbc_modes.control.settings import SwingSettings
from wbc_modes.control.swing.bounds import quasi_static_swing_work, swing_spring_bound
from wbc_modes.control.swing.design import (
    SwingDesign,
    SwingGeometry,
    clearance_length,
    stance_hip_heights,
    swing_settings_from_plan,
)
from wbc_modes.control.swing.eq19 import FlightController
from wbc_modes.errors import ParameterError
from wbc_modes.gaits import paper_library

ENERGIES = np.arange(9.5, 20.01, 0.5)


@pytest.fixture(scope="module")
def lib():
    return paper_library(0.8)


@pytest.fixture(scope="module")
def geometry():
    from wbc_modes.robot.model import RobotModel

    return SwingGeometry.of(RobotModel("elastic_quadruped"))


def test_geometry_from_pinocchio(geometry):
    # thigh 0.124 kg, shank 0.060 kg on 0.12 m links: the leg's inertia about the hip is a few 1e-3 kg m²
    assert 1.5e-3 < geometry.leg_inertia < 4e-3
    assert geometry.l1 == geometry.l2 == 0.12 and geometry.hip_x == pytest.approx(0.165)
    assert geometry.tau_max == 10.0
    with pytest.raises(ParameterError):
        SwingGeometry(0.12, 0.12, 0.165, 0.005, 0.0, 10.0)


def test_hip_heights_follow_the_planned_stance(lib):
    gm = lib["trot"]
    plan = gm.planner.touchdown(14.0)
    t, zh = stance_hip_heights(gm.model, plan)
    assert t[-1] == pytest.approx(plan.t_stance)
    # starts at the touch-down height, ends at the (mirrored) take-off height, dips in between
    assert zh[0].mean() == pytest.approx(plan.x_b[1], abs=2e-3)
    assert zh[-1].mean() == pytest.approx(plan.x_b_takeoff[1], abs=2e-3)
    assert zh.min() < plan.x_b[1] - 0.01


def test_clearance_length():
    assert clearance_length(0.18, 0.0, 0.02) == pytest.approx(0.16)
    assert clearance_length(0.18, 0.5, 0.02) == pytest.approx(0.16 / math.cos(0.5))


@pytest.mark.parametrize("gait", ["trot", "pronk"])
def test_settings_vary_smoothly_and_monotonically_over_the_range(lib, geometry, gait):
    """No regime switch: every setting is a continuous, monotonic function of E^d over 9.5–20 J."""
    gm = lib[gait]
    rows = [swing_settings_from_plan(gm.planner.touchdown(e), gm.model, geometry, gait) for e in ENERGIES]
    for name in ("sweep_length", "tuck_length", "retraction_rate", "retraction_max"):
        v = np.array([getattr(s, name) for s in rows])
        d = np.diff(v)
        assert np.all(d <= 1e-12) or np.all(d >= -1e-12), name  # monotonic
        assert not np.any(v) or np.max(np.abs(d)) < 0.2 * np.max(np.abs(v)), name  # no jump between 0.5 J steps
    kp = np.array([s.kp for s in rows])
    assert np.max(np.abs(np.diff(kp))) < 0.25 * kp.max()
    lo = abs(geometry.l1 - geometry.l2)
    for s, e in zip(rows, ENERGIES):
        plan = gm.planner.touchdown(e)
        assert lo < s.sweep_length <= plan.r_atk + 1e-12 and lo < s.tuck_length <= plan.r_atk + 1e-12
        assert s.kp * 2 * plan.alpha_atk <= geometry.tau_max + 1e-9  # the PD does not saturate over the swing
    if gait == "pronk":
        assert all(s.extend_lead_time is not None and s.fit_attack_length == 0.0 for s in rows)
        assert all(s.retraction_rate > 0.0 for s in rows)
    else:  # the trot lands on its plan without leg retraction (RETRACTION_MATCH)
        assert all(s.retraction_rate == 0.0 and s.retraction_max == 0.0 for s in rows)


def test_trot_lengths_clear_the_lowest_hip(lib, geometry):
    gm = lib["trot"]
    c = 0.03
    plan = gm.planner.touchdown(16.0)
    s = swing_settings_from_plan(plan, gm.model, geometry, "trot", SwingDesign(clearance=c))
    _, zh = stance_hip_heights(gm.model, plan)
    assert zh.min() - s.sweep_length == pytest.approx(c)  # the foot under the lowest hip clears by c
    with pytest.raises(ParameterError):
        swing_settings_from_plan(plan, gm.model, geometry, "gallop")
    with pytest.raises(ParameterError):
        SwingDesign(retraction_match=1.5)
    assert s.clearance == pytest.approx(c)  # the lengths follow the ground (the clearance reflexes' c)
    fixed = swing_settings_from_plan(plan, gm.model, geometry, "trot", SwingDesign(follow_ground=False))
    assert fixed.clearance is None


def test_spring_bound(lib):
    gm = lib["trot"]
    plan = gm.planner.touchdown(14.0)
    b = swing_spring_bound(gm.model, plan, 650.0, 0.21, 4.53, clearance=0.02)
    expect = 650.0 * ((0.21 - b.r_min) ** 2 - (0.21 - b.r_takeoff) ** 2)  # two legs × ½ k_r Δ(r0 − r)²
    assert b.energy_per_stride == pytest.approx(expect)
    assert b.cot == pytest.approx(expect / (4.53 * 9.81 * plan.stride)) and b.cot_abs == pytest.approx(2 * b.cot)
    # more clearance, more spring energy
    assert swing_spring_bound(gm.model, plan, 650.0, 0.21, 4.53, clearance=0.03).energy_per_stride > expect
    # the angular springs held through a swing from -α_atk to +α_atk: k_α α_atk² per leg, two legs a pair
    w, cot = quasi_static_swing_work(plan, 10.0, 4.53)
    assert w == pytest.approx(2 * 10.0 * plan.alpha_atk ** 2) and cot == pytest.approx(w / (4.53 * 9.81 * plan.stride))
    assert quasi_static_swing_work(plan, 10.0, 4.53, pairs=2)[0] == pytest.approx(2 * w)


def test_physics_presets_have_no_energy_anchor():
    for make in (presets.trot_physics, presets.pronk_physics):
        s = make()
        a, b = s.swing_for(11.49), s.swing_for(11.51)  # where the measured pronk preset switched rules
        assert abs(a.kp - b.kp) < 0.05 * a.kp and abs(a.sweep_length - b.sweep_length) < 1e-3
    assert presets.preset("trot", "physics").swing_schedule is not None
    for gait in ("trot", "pronk"):  # the defaults are the physics presets
        assert isinstance(presets.preset(gait).swing_schedule, presets.PhysicsSwingSchedule)
        assert presets.preset(gait, "anchored").swing_schedule in (presets.trot_swing, presets.pronk_swing)
    assert "paper_anchors" not in presets.VARIANTS["pronk"]  # retired with the fixtures it kept
    with pytest.raises(ParameterError):
        presets.preset("trot", "nope")
    s = presets.trot_physics(clearance=0.02).swing_for(14.0)
    assert s.clearance == 0.02
    with pytest.raises(ParameterError):
        presets.trot_physics(target_rate=-1.0)


def _flight(settings: SwingSettings) -> FlightController:
    return FlightController([1, 1, -1, -1], [True, True, False, False], [-1.0, 1.6, -1.0, 1.6, 1.2, -1.4, 1.2, -1.4],
                            settings)


def test_clearance_lengths_follow_the_hips():
    fc = _flight(SwingSettings(clearance=0.02))
    fc.schedule.set([0, 1, 2, 3], "sweep", 0.0)
    q = np.array([-0.3, 0.8, -0.3, 0.8, 0.3, -0.8, 0.3, -0.8])
    p_atk = np.array([0.4, 0.19, 0.4, 0.19])
    low = fc.targets(q, p_atk, 0.0, hip_heights=[0.15] * 4)
    high = fc.targets(q, p_atk, 0.0, hip_heights=[0.175] * 4)
    _, r_now = fc.targets(q, p_atk, 0.0).beta, fc.targets(q, p_atk, 0.0).r
    beta_now = np.array([fc.targets(q, p_atk, 0.0).beta])  # noqa: F841 (same angles)
    assert np.all(low.r < high.r) and np.all(high.r <= 0.19 + 1e-12)
    from wbc_modes.robot.kinematics import leg_polar
    b, _ = leg_polar(q[0::2], q[1::2])
    np.testing.assert_allclose(low.r, np.minimum((0.15 - 0.02) / np.cos(b), 0.19), rtol=1e-12)
    assert np.all(r_now == 0.12)  # without hip heights: the fixed sweep length


def test_time_rule_of_the_pronk_extension():
    fc = _flight(SwingSettings(extend_lead_time=0.03))
    fc.schedule.set([0, 1, 2, 3], "sweep", 0.0)
    beta = np.zeros(4)
    p = np.array([0.3, 0.19, 0.3, 0.19])
    assert fc.ready_to_extend(beta, 0.0, 0.5, p, t_td=0.05) == []
    assert fc.ready_to_extend(beta, 0.0, 0.5, p, t_td=0.02) == [0, 1, 2, 3]  # rising, but touch-down is near
    both = _flight(SwingSettings(extend_lead_time=0.03, extend_angle_tol=0.05))
    both.schedule.set([0, 1, 2, 3], "sweep", 0.0)
    assert both.ready_to_extend(np.array([0.28, 0.0, 0.28, 0.0]), 0.0, 0.5, p, t_td=0.02) == [0, 2]
    assert both.ready_to_extend(np.array([0.28, 0.0, 0.28, 0.0]), 0.0, 0.5, p, t_td=0.04) == []


def test_damping_bound_is_the_delayed_recurrence_stability_limit():
    """e_{k+1} = e_k − a e_{k−n}: decays just below a_n = 2 sin(π / (2 (2n + 1))), grows just above (simulated,
    independent of the closed form)."""
    from wbc_modes.control.swing.design import damping_bound

    def peak_after(a: float, n: int, steps: int = 4000) -> float:
        e = [1.0] * (n + 1)
        for _ in range(steps):
            e.append(e[-1] - a * e[-1 - n])
        return max(abs(x) for x in e[-200:])

    for n in (0, 1, 2, 3):
        a_n = damping_bound(1.0, 1.0, n)  # I = Δt = 1: the bound is a itself
        assert peak_after(0.98 * a_n, n) < 1e-3 and peak_after(1.02 * a_n, n) > 1.0
    assert damping_bound(1.7e-4, 1e-3, 1) == pytest.approx(0.17)  # a_1 = 1: K_v ≤ I / Δt


def test_pronk_damping_is_capped_by_the_legs_fastest_mode(lib, geometry):
    """K_v of every swing setting stays within damping_bound(I_min, Δt, 1); the pronk's short flights would
    ask for more (ζ = 0.7 at ω_n = 2π / t_flight), the trot's stay below it."""
    from wbc_modes.control.swing.design import damping_bound

    cap = damping_bound(geometry.leg_inertia_min, 1e-3, 1)
    assert geometry.leg_inertia_min < geometry.leg_inertia
    pr = swing_settings_from_plan(lib["pronk"].planner.touchdown(10.0), lib["pronk"].model, geometry, "pronk")
    assert pr.kv == pytest.approx(cap)
    free = swing_settings_from_plan(lib["pronk"].planner.touchdown(10.0), lib["pronk"].model, geometry, "pronk",
                                    SwingDesign(delay_ticks=0))
    assert free.kv > pr.kv  # a = 2 lets the uncapped value through
    for e in (9.5, 14.0, 20.0):
        tr = swing_settings_from_plan(lib["trot"].planner.touchdown(e), lib["trot"].model, geometry, "trot")
        assert tr.kv < cap
    with pytest.raises(ParameterError, match="delay_ticks"):
        SwingDesign(delay_ticks=-1)
    with pytest.raises(ParameterError, match="control_period"):
        SwingDesign(control_period=0.0)
