"""Trotting on the full robot in PyBullet (paper §VI-C, issue acceptance criteria).

Default suite: 4.5 s runs at 10 J and 14 J (the metrics skip the first 2 s) checked against the same
criteria as the full runs, and the runner's JSON summary.  ``-m slow``: the full 20 s runs, the speed change
and the baseline without springs.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from sim.scenarios import ScenarioConfig, make_scenario

REQUIRED_KEYS = {
    # the reduced scenario's keys
    "scenario", "energy_target", "duration", "strides", "fell", "fall_reason", "mean_speed", "energy_error_rel",
    "max_abs_pitch_deg", "u_p_to_spring_ratio", "wall_time_s",
    # the full robot's
    "energy_rms_error_rel", "spring_to_motor_torque_rms", "qp_fallbacks", "ticks", "real_time_factor",
    "cost_of_transport",
}

SPEED = {10.0: (0.35, 0.8), 14.0: (0.8, 1.5)}


def run(name: str, energy: float, duration: float, **options) -> dict:
    sc = make_scenario(ScenarioConfig(name, energy=energy, duration=duration, options=options))
    while sc.step():
        pass
    return sc.summary()


def check_acceptance(s: dict, energy: float, duration: float) -> None:
    assert not s["fell"], s["fall_reason"]
    assert s["ticks"] == round(duration * 1000)
    lo, hi = SPEED[energy]
    assert lo <= s["mean_speed"] <= hi
    assert s["max_abs_pitch_deg"] <= 1.5
    assert s["energy_rms_error_rel"] <= 0.05
    assert s["spring_to_motor_torque_rms"] >= 3.0
    assert s["qp_fallbacks"] <= 0.01 * s["ticks"]


@pytest.fixture(scope="module")
def short_runs() -> dict[float, dict]:
    return {e: run("trot", e, 4.5) for e in (10.0, 14.0)}


@pytest.mark.parametrize("energy", [10.0, 14.0])
def test_short_trot_meets_the_acceptance_criteria(short_runs, energy):
    s = short_runs[energy]
    check_acceptance(s, energy, 4.5)
    assert s["strides"] >= 12
    assert REQUIRED_KEYS <= set(s)


def test_faster_at_higher_energy(short_runs):
    assert short_runs[14.0]["mean_speed"] > short_runs[10.0]["mean_speed"] + 0.3


def test_runner_writes_the_summary_keys(tmp_path):
    from sim.runner import Runner

    path = tmp_path / "trot.json"
    Runner(ScenarioConfig("trot", energy=14.0, duration=0.5), json_path=path, progress=False).run()
    s = json.loads(path.read_text())
    assert REQUIRED_KEYS <= set(s)
    assert s["ticks"] == 500 and s["scenario"] == "trot" and s["real_time_factor"] > 0


@pytest.mark.slow
@pytest.mark.parametrize("energy", [10.0, 14.0])
def test_trot_20s(energy):
    s = run("trot", energy, 20.0)
    check_acceptance(s, energy, 20.0)


@pytest.mark.slow
def test_speed_change_10_to_14():
    s = run("speed-change", 10.0, 20.0)
    assert not s["fell"], s["fall_reason"]
    assert s["speed_after_switch"] > s["speed_before_switch"] + 0.3
    assert SPEED[10.0][0] <= s["speed_before_switch"] <= SPEED[10.0][1]
    assert SPEED[14.0][0] <= s["speed_after_switch"] <= SPEED[14.0][1]
    assert s["qp_fallbacks"] <= 0.01 * s["ticks"]


@pytest.mark.slow
@pytest.mark.parametrize("energy", [10.0, 14.0])
def test_baseline_without_springs_tracks_the_same_gait_with_more_stance_work(energy):
    elastic = run("trot", energy, 8.0)
    rigid = run("trot", energy, 8.0, springs=False)
    assert not rigid["fell"], rigid["fall_reason"]
    lo, hi = SPEED[energy]
    assert lo <= rigid["mean_speed"] <= hi
    # the springs do the stance work: the stance legs' motors work far less on the elastic robot
    assert elastic["cost_of_transport_stance"] < 0.5 * rigid["cost_of_transport_stance"]


def test_figures_10_11_13_14_from_a_short_run(tmp_path, saved_figures):
    """Each figure plots the run's own channels: trunk pose and twist (φ in degrees), E and E^d, the stance
    joints' spring and motor torques (NaN off stance), each leg's F_z and F_x over the last 1.5 s."""
    from sim.figures.robot import plot_run

    sc = make_scenario(ScenarioConfig("trot", energy=10.0, duration=1.5))
    while sc.step():
        pass
    paths = plot_run(sc, tmp_path)
    assert [p.name for p in paths] == ["fig10_trunk.png", "fig11_energy.png", "fig13_torques.png", "fig14_grf.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    n = sc.ticks
    t = sc.log_t[:n]

    def line(ax, k=0):
        xy = ax.lines[k].get_xydata()
        return xy[:, 0], xy[:, 1]

    axs = saved_figures["fig10_trunk.png"].axes  # 3 × 2, row-major: (x, ẋ), (z, ż), (φ, φ̇)
    for i in range(3):
        scale = np.degrees(1.0) if i == 2 else 1.0
        for col, series in ((0, sc.log_xb), (1, sc.log_vb)):
            tt, y = line(axs[2 * i + col])
            np.testing.assert_array_equal(tt, t)
            np.testing.assert_allclose(y, series[:n, i] * scale)
    assert abs(sc.log_xb[n - 1, 0] - line(axs[0])[1][-1]) < 1e-12 and line(axs[0])[1][-1] > 0.5  # it walked
    ax11 = saved_figures["fig11_energy.png"].axes[0]
    np.testing.assert_allclose(line(ax11, 0)[1], sc.log_E[:n])
    np.testing.assert_allclose(line(ax11, 1)[1], sc.log_Ed[:n])
    sel = t >= max(t[-1] - 1.5, 0.0)
    mask = sc.log_stance_mask[:n][sel]
    for j, ax in enumerate(saved_figures["fig13_torques.png"].axes):
        spring, motor = line(ax, 0)[1], line(ax, 1)[1]
        np.testing.assert_allclose(spring[mask[:, j]], sc.log_tau_k[:n][sel][mask[:, j], j])
        np.testing.assert_allclose(motor[mask[:, j]], sc.log_tau_m[:n][sel][mask[:, j], j])
        assert np.isnan(motor[~mask[:, j]]).all() and mask[:, j].any() and (~mask[:, j]).any()
    fz_ax, fx_ax = saved_figures["fig14_grf.png"].axes
    for i in range(4):
        np.testing.assert_allclose(line(fz_ax, i)[1], sc.log_ff[:n][sel][:, i, 1])
        np.testing.assert_allclose(line(fx_ax, i)[1], sc.log_ff[:n][sel][:, i, 0])
    # the feet carry the robot: over the run the mean of Σ F_z is its weight (momentum from rest to rest, ±10 %)
    total = sum(line(fz_ax, i)[1] for i in range(4))
    assert abs(total.mean() / (sc.robot.total_mass * 9.81) - 1.0) < 0.1


@pytest.mark.parametrize("gait", ["trot", "pronk"])
def test_backward_at_14J_mirrors_forward(gait):
    """direction = -1: the planner mirrors the attack angles and leg retraction aims ahead along -x."""
    sc = make_scenario(ScenarioConfig(gait, energy=14.0, duration=4.5, direction=-1))
    while sc.step():
        pass
    s = sc.summary()
    assert not s["fell"], s["fall_reason"]
    assert -1.5 <= s["mean_speed"] <= -0.8
    # the trot's acceptance bound; the pronk has none in the issue (forward: 1.56 deg over 10 s)
    assert s["max_abs_pitch_deg"] <= (1.5 if gait == "trot" else 2.0)


def test_energy_decrease_ramps_per_stride():
    """A switch to a lower E^d moves it by at most ramp_per_stride (1 J) per touch-down, as documented."""
    import numpy as np

    sc = make_scenario(ScenarioConfig("trot", energy=14.0, duration=5.0, options={"energy_switch": [3.0, 10.0]}))
    while sc.step():
        pass
    s = sc.summary()
    assert not s["fell"], s["fall_reason"]
    t, ed = sc.log_t[: sc.ticks], sc.log_Ed[: sc.ticks]
    after = t >= 3.0
    changes = t[after][1:][np.diff(ed[after]) != 0]
    assert np.allclose(np.diff(ed[after])[np.diff(ed[after]) != 0], -1.0)  # 14 -> 13 -> 12 -> 11 -> 10
    assert len(changes) == 4 and np.all(np.diff(changes) > 0.1)  # one step per stride, not per tick
    assert ed[-1] == 10.0
