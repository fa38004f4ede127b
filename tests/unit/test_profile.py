"""The controller's public profiling hook (wbc_modes/control/profile.py): every tick reports its stages, the laps
partition the tick exactly, flight and stance ticks are told apart, and the default clock measures nothing."""

from __future__ import annotations

import math

from sim.scenarios import ScenarioConfig, make_scenario
from wbc_modes.control.profile import NullClock, StageClock


def test_a_profiled_run_reports_every_tick_and_its_stages():
    sc = make_scenario(ScenarioConfig("trot", energy=12.0, duration=0.6, options={"qp_save_dir": None}))
    assert isinstance(sc.ctrl.clock, NullClock) and sc.ctrl.stance.clock is sc.ctrl.clock
    clock = StageClock()
    sc.ctrl.profile(clock)
    stance_ticks = 0
    while sc.step():
        stance_ticks += bool(sc.last_output.stance_legs)
    assert len(clock.rows) == sc.ticks and sum(st for st, _, _ in clock.rows) == stance_ticks > 50
    for st, total, acc in clock.rows:
        assert math.isclose(sum(acc.values()), total, rel_tol=1e-9, abs_tol=1e-12)  # the laps partition it
        stages = set(acc)
        if st:
            assert {"sense", "phase", "swing", "mode_controller", "qp_build", "qp_solve", "energy",
                    "estimators", "output", "other"} <= stages
        else:
            assert "qp_solve" not in stages and "energy" in stages  # the flight energy
    med = clock.medians_us(stance=False)
    assert med["total"] > 0 and set(med) >= {"sense", "swing", "energy", "total"}
    sc.ctrl.profile(None)
    assert isinstance(sc.ctrl.clock, NullClock) and isinstance(sc.ctrl.stance.clock, NullClock)
