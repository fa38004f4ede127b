"""The planar A1 (robots/a1_planar, issue 31's fallback robot) on its designed springs: it trots and pronks.

The 20 s runs at 0.45-0.65 m/s are the committed report ``docs/robots/a1_runs.json`` (``make a1``); here, slow,
shorter runs of the same scenario check what that report shows: no fall, the energy tracked, the pitch within
issue 31's 2.5° (the pronk's since it lands level: ``landing_pitch``), the speed loop holding a commanded speed.
"""

from __future__ import annotations

import pytest

from sim.scenarios import ScenarioConfig, make_scenario
from sim.scenarios.robot import PLANNER_MU
from wbc_modes.gaits import library_for


def run(gait: str, speed: float, duration: float, loop: bool) -> dict:
    energy = library_for("a1_planar", PLANNER_MU).energy_for_speed(gait, speed)
    sc = make_scenario(ScenarioConfig(gait, energy=energy, duration=duration, robot="a1_planar",
                                      options={"qp_save_dir": None}))
    if loop:
        sc.ctrl.track_speed(speed)
    while sc.step():
        pass
    return sc.summary()


@pytest.mark.slow  # ≈ 15 s on 2 cores
@pytest.mark.parametrize("gait", ["trot", "pronk"])
def test_a1_runs_on_its_designed_springs_and_the_speed_loop_holds_the_command(gait):
    s = run(gait, 0.55, 8.0, loop=True)
    assert not s["fell"], s["fall_reason"]
    assert s["energy_rms_error_rel"] <= 0.05
    assert s["mean_speed"] == pytest.approx(0.55, rel=0.05)
    assert s["max_abs_pitch_deg"] <= 2.5
