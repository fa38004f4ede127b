"""Pronking on the full robot (all four legs together; the doubled-potential reduced model).

Pronking is the open research part of the issue.  What works (measured): from rest at 14 J (E^d ramps from
10 J) the robot pronks forward at ≈ 1.0 m/s without falling; at 10 J it does not fall but stalls into a
near-standing rocking at ≈ 0.1 m/s (the planned 10 J pronk has only 23 ms of flight and lands at
0.11 m/s; the impacts and the joint friction take out more than the controller puts in).  The 10 J speed
target is therefore an expected failure, kept as a strict xfail so a fix shows up.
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


@pytest.mark.slow
@pytest.mark.parametrize("energy", [10.0, 14.0])
def test_pronk_10s_without_a_fall(energy):
    s = run(energy, 10.0)
    assert not s["fell"], s["fall_reason"]
    assert s["qp_fallbacks"] <= 0.01 * s["ticks"]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="open: the 10 J pronk stalls at ≈ 0.1 m/s (near-standing rocking)")
def test_pronk_at_10J_reaches_its_planned_speed():
    s = run(10.0, 10.0)
    assert s["mean_speed"] >= 0.35
