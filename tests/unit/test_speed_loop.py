"""The speed loop (wbc_modes.control.speed): the stride speed, its rule and its validation; in PyBullet, a
commanded speed held and the rigid baseline at the elastic robot's speed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc_modes.control.speed import SpeedLoop, SpeedLoopSettings, StrideSpeed
from wbc_modes.errors import ParameterError, PlanningError
from wbc_modes.gaits import paper_library


def test_stride_speed_is_the_mean_over_the_last_window_steps():
    m = StrideSpeed(window=2, direction=-1)
    assert m.touchdown(0.0, 0.0) is None and m.touchdown(0.25, -0.2) is None
    assert m.touchdown(0.5, -0.5) == pytest.approx(1.0)  # 0.5 m towards -x in 0.5 s
    assert m.touchdown(0.75, -0.6) == pytest.approx(0.8)  # the window slides: 0.4 m in 0.5 s
    m.reset()
    assert m.speed is None


@pytest.fixture(scope="module")
def planner():
    return paper_library(0.8)["trot"].planner


def test_the_loop_corrects_through_the_map_after_the_gait_settles(planner):
    loop = SpeedLoop(planner, SpeedLoopSettings(gain=0.5, window_steps=1, settle_steps=2, quantum=0.01))
    E0 = loop.command(1.0)
    assert E0 == pytest.approx(round(planner.energy_for_speed(1.0) / 0.01) * 0.01)
    # the robot runs 10 % slow: x advances 0.9 m/s
    t, x, out = 0.0, 0.0, []
    for _ in range(4):
        out.append(loop.update(t, x, E0, E0))
        t, x = t + 0.25, x + 0.9 * 0.25
    assert out[:3] == [None, None, None]  # no speed yet, then two steps to settle at the target
    new = out[3]
    expected = E0 + 0.5 * (planner.energy_for_speed(1.0) - planner.energy_for_speed(0.9))
    assert new == pytest.approx(round(expected / 0.01) * 0.01) and new > E0
    # on its way to a new target the loop waits
    assert loop.update(t, x, E0, new) is None


def test_a_measured_speed_past_the_top_of_the_range_still_corrects(planner):
    """Near the top of the range the robot may run faster than the fastest plan: the map's end slope continues
    it, so the target comes down by what the measured speed says (not only to the top's energy)."""
    lo, hi = planner.gait_energy_range
    v1 = float(planner.touchdown(hi).speed)
    loop = SpeedLoop(planner, SpeedLoopSettings(gain=1.0, window_steps=1, settle_steps=1, quantum=0.01))
    E0 = loop.command(0.98 * v1)
    t, x, out = 0.0, 0.0, []
    for _ in range(3):  # runs 7 % faster than the top plan
        out.append(loop.update(t, x, E0, E0))
        t, x = t + 0.25, x + 1.07 * v1 * 0.25
    new = out[-1]
    slope = (1.0 / (v1 - float(planner.touchdown(hi - 1.0).speed)))  # [J s/m]
    expected = E0 + (planner.energy_for_speed(0.98 * v1) - (hi + 0.07 * v1 * slope))
    assert new == pytest.approx(round(expected / 0.01) * 0.01, abs=0.011) and new < hi - 0.5


def test_at_the_commanded_speed_the_target_stays(planner):
    loop = SpeedLoop(planner, SpeedLoopSettings(window_steps=1, settle_steps=1))
    E0 = loop.command(0.8)
    v = float(planner.touchdown(E0).speed)  # the robot runs exactly the plan of E0
    t, x = 0.0, 0.0
    for _ in range(6):
        new = loop.update(t, x, E0, E0)
        assert new is None or abs(new - E0) < 0.05  # within the rounding of the map's inverse
        t, x = t + 0.2, x + v * 0.2


def test_bad_commands_and_settings_are_refused_with_their_values(planner):
    loop = SpeedLoop(planner)
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ParameterError, match="speed"):
            loop.command(bad)
    with pytest.raises(PlanningError, match="outside the speeds"):
        loop.command(25.0)
    for bad in ({"gain": 0.0}, {"gain": 1.5}, {"window_steps": 0}, {"settle_steps": True}, {"quantum": -0.1}):
        with pytest.raises(ParameterError, match=next(iter(bad))):
            SpeedLoopSettings(**bad)


def test_a_trot_holds_its_commanded_speed_within_3_percent():
    from sim.scenarios import ScenarioConfig, make_scenario

    sc = make_scenario(ScenarioConfig("trot", energy=10.0, duration=7.0))
    sc.ctrl.track_speed(0.8)
    xs, ts = [], []
    while sc.step():
        s = sc.world.read()
        xs.append(s.q[0])
        ts.append(s.t)
    xs, ts = np.array(xs), np.array(ts)
    last = ts >= ts[-1] - 2.0
    v = (xs[last][-1] - xs[last][0]) / (ts[last][-1] - ts[last][0])
    assert abs(v / 0.8 - 1.0) < 0.03, v
    assert sc.ctrl.target != pytest.approx(sc.ctrl.planner.energy_for_speed(0.8), abs=1e-3)  # the loop corrected


@pytest.mark.slow  # ≥ 10 s on 2 cores: `make test-all`
def test_the_rigid_baseline_runs_at_the_elastic_robots_speed():
    """The rigid pronk at 14 J runs ≈ 15 % slower than the elastic one at the same energy; speed-matched within 3 %."""
    from sim.scenarios import ScenarioConfig, make_scenario

    sc = make_scenario(ScenarioConfig("pronk", energy=14.0, duration=6.0, options={"baseline": True}))
    while sc.step():
        pass
    s = sc.summary()
    assert not s["fell"] and not s["baseline_no_springs"]["fell"]
    assert abs(s["baseline_speed_ratio"] - 1.0) < 0.03, s["baseline_speed_ratio"]


def test_without_a_command_the_loop_only_measures(planner):
    loop = SpeedLoop(planner, SpeedLoopSettings(window_steps=1, settle_steps=1))
    assert loop.commanded is None
    assert [loop.update(0.25 * k, 0.2 * k, 10.0, 10.0) for k in range(5)] == [None] * 5
    assert loop.meter.speed == pytest.approx(0.8)
    loop.command(0.9)
    loop.stop()
    assert loop.commanded is None and loop.update(1.5, 1.2, 10.0, 10.0) is None
