"""Pronking on the full robot (all four legs together; the doubled-potential reduced model).

Measured (10 s runs from rest): at 10 J the robot pronks at 0.71 m/s (planner, doubled model: 0.717 m/s),
max |φ| 1.01°, energy RMS error 2.6 %, spring/motor torque 5.0; at 14 J (ramped from 11.5 J) at 1.32 m/s
(planner 1.38 m/s), max |φ| 1.56°, energy RMS error 3.7 % (stance 1.0 %), spring/motor torque 6.4.  Below 11.5 J the planned flight is
shorter than ≈ 45 ms (23 ms at 10 J) and the pronk uses the short-flight swing rules of
:func:`sim.scenarios.robot.pronk_gain_schedule` (stiffer swing PD, extension on reaching the attack angle,
attack length fitted to the hips' height); with the paper's flight PD the 10 J pronk stalled into a
near-standing rocking at ≈ 0.12 m/s.
"""

from __future__ import annotations

import pytest

from sim.scenarios import ScenarioConfig, make_scenario


def run(energy: float, duration: float, **options) -> dict:
    sc = make_scenario(ScenarioConfig("pronk", energy=energy, duration=duration, options=options))
    while sc.step():
        pass
    return sc.summary()


def test_short_pronk_at_14J_moves_forward_without_falling():
    s = run(14.0, 4.5)
    assert not s["fell"], s["fall_reason"]
    assert s["strides"] >= 12
    assert 0.8 <= s["mean_speed"] <= 1.5
    assert s["qp_fallbacks"] <= 0.01 * s["ticks"]
    assert s["energy_rms_error_rel_stance"] <= 0.05


def test_short_pronk_at_10J_pronks_at_the_planned_speed():
    s = run(10.0, 4.5)
    assert not s["fell"], s["fall_reason"]
    assert s["strides"] >= 25
    assert 0.35 <= s["mean_speed"] <= 1.0  # planner: 0.717 m/s
    assert s["max_abs_pitch_deg"] <= 1.5
    assert s["energy_rms_error_rel"] <= 0.05
    assert s["spring_to_motor_torque_rms"] >= 3.0
    assert s["qp_fallbacks"] <= 0.01 * s["ticks"]


@pytest.mark.slow
@pytest.mark.parametrize("energy", [10.0, 14.0])
def test_pronk_10s_without_a_fall(energy):
    s = run(energy, 10.0)
    assert not s["fell"], s["fall_reason"]
    assert s["qp_fallbacks"] <= 0.01 * s["ticks"]


@pytest.mark.slow
def test_pronk_at_10J_reaches_its_planned_speed():
    from wbc_modes.gaits import paper_library

    planned = paper_library(0.8).planner("pronk").touchdown(10.0, 1).speed
    s = run(10.0, 10.0)
    assert not s["fell"], s["fall_reason"]
    assert s["mean_speed"] >= 0.35
    assert abs(s["mean_speed"] - planned) <= 0.15 * planned
    assert s["max_abs_pitch_deg"] <= 1.5
    assert s["energy_rms_error_rel"] <= 0.05


@pytest.mark.slow
def test_pronk_at_14J_tracks_its_energy_and_planned_speed():
    from wbc_modes.gaits import paper_library

    planned = paper_library(0.8).planner("pronk").touchdown(14.0, 1).speed
    s = run(14.0, 10.0)
    assert not s["fell"], s["fall_reason"]
    assert abs(s["mean_speed"] - planned) <= 0.15 * planned
    assert s["max_abs_pitch_deg"] <= 2.0
    assert s["energy_rms_error_rel"] <= 0.05
    assert s["spring_to_motor_torque_rms"] >= 3.0


@pytest.mark.slow
@pytest.mark.parametrize("energy", [9.5, 11.0])
def test_short_flight_pronk_tracks_the_planner_speed(energy):
    from wbc_modes.gaits import paper_library

    planned = paper_library(0.8).planner("pronk").touchdown(energy, 1).speed
    s = run(energy, 6.0)
    assert not s["fell"], s["fall_reason"]
    assert abs(s["mean_speed"] - planned) <= 0.15 * planned
    assert s["max_abs_pitch_deg"] <= 1.5


@pytest.mark.slow  # an opt-in preset variant, two 3 s runs
def test_the_active_pitch_pronk_is_the_same_gait_on_level_ground():
    """``preset=active_pitch`` cancels the springs' passive pitch moment in stance (``QPSettings.passive_axes``);
    on level ground that moment is small and the gait is the default's (measured over 10 s at 10–16 J: speed and
    CoT within 0.01, energy error within 0.1 %); its pitch-moment error is not defined (None)."""
    base, act = run(14.0, 3.0), run(14.0, 3.0, preset="active_pitch")
    assert not base["fell"] and not act["fell"], act["fall_reason"]
    assert act["strides"] == base["strides"]
    assert act["mean_speed"] == pytest.approx(base["mean_speed"], rel=0.01)
    assert abs(act["energy_rms_error_rel"] - base["energy_rms_error_rel"]) <= 0.002
    assert act["max_abs_pitch_deg"] <= 2.5
    assert act["wrench_error_rms_Nm"] is None and base["wrench_error_rms_Nm"] >= 0.0
    assert 0.0 <= act["wrench_error_rms_N"] <= 1.1 * base["wrench_error_rms_N"]  # measured 1.77 vs 2.14 N
