"""Commanded locomotion in PyBullet (wbc_modes.control.command): standing, stops from the top of each gait's range,
gait switches that hold the speed, a reverse, and another robot.  The scenario with a TOML timeline is tested in
test_commands_scenario.py; these drive the library API directly."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pytest

from wbc_modes.control.command import LocomotionController


@dataclass
class Run:
    t: np.ndarray
    x: np.ndarray
    phi: np.ndarray
    vx: np.ndarray
    feet: np.ndarray
    states: list[str]
    marks: list[tuple[float, object]]
    fell: bool

    def speed(self, t0: float, t1: float, direction: int = 1) -> float:
        """Mean speed direction·ẋ over [t0, t1) [m/s]."""
        m = (self.t >= t0) & (self.t < t1)
        return direction * float(self.x[m][-1] - self.x[m][0]) / float(self.t[m][-1] - self.t[m][0])

    def max_pitch_deg(self, t0: float, t1: float) -> float:
        m = (self.t >= t0) & (self.t < t1)
        return math.degrees(float(np.max(np.abs(self.phi[m]))))

    def standing_after(self, t0: float, window: float = 0.2) -> float | None:
        """Seconds from ``t0`` until four feet are loaded and the mean |ẋ| over ``window`` is below 0.02 m/s."""
        for j in np.where(self.t >= t0)[0]:
            w = (self.t > self.t[j] - window) & (self.t <= self.t[j])
            if self.feet[j] == 4 and abs(float(self.vx[w].mean())) < 0.02:
                return float(self.t[j] - t0)
        return None


def drive(loco: LocomotionController, timeline: list[tuple[float, object]], duration: float) -> Run:
    """Run ``timeline`` ((t, "stop") or (t, command kwargs)) from standing for ``duration`` [s] in PyBullet."""
    from sim.world import PyBulletWorld

    world = PyBulletWorld(loco.robot.desc, dt=1e-3)
    world.reset(loco.standing_configuration(), np.zeros(loco.robot.nv))
    rows, states, marks, i, fell = [], [], [], 0, False
    try:
        for _ in range(round(duration / world.dt)):
            st = world.read()
            while i < len(timeline) and st.t >= timeline[i][0] - 1e-9:
                c = timeline[i][1]
                loco.stop() if c == "stop" else loco.command(**c)  # type: ignore[arg-type]
                marks.append((float(st.t), c))
                i += 1
            out = loco.step(st)
            world.apply(out.tau)
            rows.append((st.t, st.q[0], st.q[2], st.v[0], len(out.stance_legs)))
            if not states or states[-1] != loco.state:
                states.append(loco.state)
            if st.q[1] < 0.08 or abs(st.q[2]) > 0.6 or st.body_contact:
                fell = True
                break
    finally:
        world.close()
    a = np.array(rows)
    return Run(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], states, marks, fell)


@pytest.fixture(scope="module")
def paper():
    from wbc_modes.robot import description as robots
    from wbc_modes.robot.model import RobotModel
    from wbc_modes.robot.springs import JointSprings

    desc = robots.load("elastic_quadruped")
    return RobotModel(desc), JointSprings(desc, mode="exact")


def test_standing_holds_still_with_the_springs(paper):
    """Two seconds of standing: no drift, level, on four feet, and the motors nearly idle."""
    loco = LocomotionController(*paper)
    run = drive(loco, [], 2.0)
    assert not run.fell and run.states == ["standing"]
    assert np.all(run.feet[100:] == 4)
    assert abs(run.x[-1] - run.x[0]) < 1e-3 and run.max_pitch_deg(0.0, 2.0) < 0.1


@pytest.mark.slow
@pytest.mark.parametrize("gait", ["trot", "pronk"])
def test_stop_from_the_top_of_the_range(paper, gait):
    """From the fastest speed of the gait to standing: four feet loaded and |ẋ| < 0.02 m/s within 3 s, max |φ| ≤ 3°."""
    loco = LocomotionController(*paper)
    v1 = loco.speed_range(gait)[1]
    run = drive(loco, [(0.3, {"gait": gait, "speed": 0.99 * v1}), (6.0, "stop")], 9.5)
    assert not run.fell
    after = run.standing_after(6.0)
    assert after is not None and after < 3.0
    assert run.max_pitch_deg(6.0, 9.5) <= 3.0
    assert run.states[-1] == "standing"


@pytest.mark.slow
def test_gait_switches_hold_the_speed(paper):
    """Trot → pronk → trot at 1.0 m/s, a speed change to 0.7 m/s, pronk → trot again: within 10 % of the command
    through every switch (1 s means from 1 s before it), 3 % in steady state, max |φ| ≤ 3° during the switches;
    the speed change within 10 % 3 s after it."""
    loco = LocomotionController(*paper)
    tl = [(0.3, {"gait": "trot", "speed": 1.0}), (5.0, {"gait": "pronk"}), (10.0, {"gait": "trot"}),
          (15.0, {"speed": 0.7}), (20.0, {"gait": "pronk"}), (25.0, {"gait": "trot"}), (30.0, "stop")]
    run = drive(loco, tl, 31.5)
    assert not run.fell
    assert "switching" in run.states and run.states[-1] == "standing"
    for (t0, _), (t1, _), v in zip(tl[1:-1], tl[2:], (1.0, 1.0, None, 0.7, 0.7)):
        if v is None:  # the speed change
            assert run.speed(t0 + 3.0, t0 + 4.0) == pytest.approx(0.7, rel=0.10)
            assert run.speed(t1 - 2.0, t1) == pytest.approx(0.7, rel=0.03)
            continue
        for a in np.arange(t0 - 1.0, t1 - 1.0, 0.5):  # 1 s means across and after the switch
            assert run.speed(a, a + 1.0) == pytest.approx(v, rel=0.10), (t0, a)
        assert run.speed(t1 - 2.0, t1) == pytest.approx(v, rel=0.03)
        assert run.max_pitch_deg(t0, t0 + 1.0) <= 3.0


@pytest.mark.slow
def test_reverse_through_a_stop(paper):
    """+x trot, then the other direction at the same speed (defaults: the last move's gait and speed), then stop."""
    loco = LocomotionController(*paper)
    run = drive(loco, [(0.3, {"gait": "trot", "speed": 0.8}), (4.0, {"direction": -1}), (11.0, "stop")], 13.0)
    assert not run.fell
    assert run.speed(2.0, 4.0) == pytest.approx(0.8, rel=0.03)
    assert run.speed(9.0, 11.0, direction=-1) == pytest.approx(0.8, rel=0.03)
    assert "switching" in run.states and run.states[-1] == "standing"  # a reverse switches through a stop
    assert run.standing_after(11.0) is not None


@pytest.mark.slow
def test_another_robot_stands_trots_pronks_and_stops():
    """Solo8 (its description's springs): stand → trot → pronk → stop without a fall, ending standing."""
    from wbc_modes.robot import description as robots
    from wbc_modes.robot.model import RobotModel
    from wbc_modes.robot.springs import JointSprings

    desc = robots.load("solo8")
    loco = LocomotionController(RobotModel(desc), JointSprings(desc, mode="exact"))
    vt, vp = loco.speed_range("trot")[0], loco.speed_range("pronk")[0]
    run = drive(loco, [(0.5, {"gait": "trot", "speed": 1.15 * vt}), (6.0, {"gait": "pronk", "speed": 1.2 * vp}),
                       (11.0, "stop")], 13.5)
    assert not run.fell and run.states[-1] == "standing"
    assert run.speed(3.0, 6.0) == pytest.approx(1.15 * vt, rel=0.15)
    assert run.standing_after(11.0) is not None


@pytest.mark.parametrize("gait", ["trot", "pronk"])
def test_a_gait_scenario_started_standing_is_a_commanded_start(gait):
    """``--option start=stand``: standing, the hop, then the gait at the speed of the config's energy (built the
    same way by make_scenario and the runner)."""
    from sim.runner import run_scenario
    from sim.scenarios import ScenarioConfig, make_scenario

    config = ScenarioConfig(gait, energy=11.0, duration=2.5, options={"start": "stand"})
    assert run_scenario(replace(config, duration=0.05), progress=False).summary["final_state"] == "starting"
    sc = make_scenario(config)
    assert sc.name == "commands" and sc.step()  # the command is issued at the first tick
    assert sc.loco.state == "starting"
    planned = float(sc.loco.gaits[gait].planner.touchdown(11.0).speed)
    assert sc.loco.current_command.speed == pytest.approx(planned)
    while sc.step():
        pass
    s = sc.summary()
    assert not s["fell"] and s["states"][0] == "starting" and sc.loco.gait == gait
    assert s["segments"][0]["commanded_speed"] == pytest.approx(planned)


def test_start_stand_refuses_the_options_of_a_start_from_rest():
    from sim.scenarios import ScenarioConfig, make_scenario
    from wbc_modes.errors import ParameterError

    with pytest.raises(ParameterError, match="energy_switch does not apply to start=stand"):
        make_scenario(ScenarioConfig("trot", energy=11.0, options={"start": "stand", "energy_switch": (1.0, 12.0)}))
