"""The controller's estimators behind one protocol (wbc_modes/control/estimation/estimators.py): by name, updated
once at the end of the tick with that tick's record, their estimates inputs of the next tick; removing one leaves
its estimate as it was; the run summary lists the ones that ran."""

from __future__ import annotations

import numpy as np
import pytest

from sim.scenarios import ScenarioConfig, make_scenario
from wbc_modes.control.estimation import Estimator, Estimators, TickRecord
from wbc_modes.errors import ParameterError


class Counter:
    """A user's estimator: counts the stance ticks and keeps the last record."""

    name = "counter"
    needs_dynamics = True

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.stance_ticks, self.ticks, self.last = 0, 0, None

    def end_tick(self, record: TickRecord) -> None:
        self.ticks += 1
        self.stance_ticks += bool(record.stance)
        self.last = record


def test_the_registry_by_name():
    est = Estimators([Counter()])
    assert est.names == ("counter",) and "counter" in est and est.needs_dynamics and len(est) == 1
    assert isinstance(est["counter"], Estimator)
    with pytest.raises(ParameterError, match="'counter' is already there"):
        est.add(Counter())
    with pytest.raises(ParameterError, match="needs name, needs_dynamics, reset"):
        est.add(object())  # type: ignore[arg-type]
    est.remove("counter")
    with pytest.raises(ParameterError, match="no estimator named 'counter'; expected one of \\[\\]"):
        est.remove("counter")


def test_the_controller_updates_its_estimators_once_per_tick_in_order():
    sc = make_scenario(ScenarioConfig("trot", energy=12.0, duration=0.8, options={"qp_save_dir": None}))
    ctrl = sc.ctrl
    assert ctrl.estimators.names == ("ground", "flight_energy", "swing_observer", "springs")
    counter = Counter()
    ctrl.estimators.add(counter)
    stance_ticks = 0
    while sc.step():
        stance_ticks += bool(sc.last_output.stance_legs)
    assert counter.ticks == sc.ticks and counter.stance_ticks == stance_ticks > 100
    rec = counter.last
    # the record is this tick's: the state the controller read and the torques it sent
    np.testing.assert_array_equal(rec.tau_motor, sc.last_output.tau_motor)
    assert rec.M is not None and rec.M.shape == (11, 11) and np.allclose(rec.M, rec.M.T)
    assert sc.summary()["estimators"] == ["ground", "flight_energy", "swing_observer", "springs", "counter"]


def test_a_removed_ground_estimate_stays_level():
    """Without the ground estimator the ground stays the level z = 0 it starts from, whatever the feet find; with
    it a 2 cm step up is measured."""
    opts = {"qp_save_dir": None, "disturbances": {"ground": {"terrain": "step", "step_height": 0.02, "x_start": 0.4}}}
    runs = {}
    for remove in (False, True):
        sc = make_scenario(ScenarioConfig("trot", energy=10.0, duration=2.0, options=opts))
        if remove:
            sc.ctrl.estimators.remove("ground")
        while sc.step():
            pass
        runs[remove] = sc.ctrl.ground.height(float(sc.world.read().q[0]))
    assert runs[True] == 0.0
    assert runs[False] == pytest.approx(0.02, abs=0.004)
