"""ContactStateMachine (Fig. 5, §V-A): dwell, force and stretch take-off, schedules, validation."""

from __future__ import annotations

import pytest

from wbc_modes.control import ContactStateMachine
from wbc_modes.control.phase.state_machine import ContactEvent
from wbc_modes.errors import ParameterError

DT = 1e-3


def _sm(**kw) -> ContactStateMachine:
    kw.setdefault("force_threshold", 5.0)
    kw.setdefault("dwell_time", 0.004)
    kw.setdefault("attack_length", 0.2)
    return ContactStateMachine([("hind", "front")], **kw)


def test_touchdown_needs_both_feet_above_threshold_for_the_dwell_time():
    sm = _sm()
    t = 0.0
    # one foot only: never
    for _ in range(20):
        t += DT
        assert sm.update(t, {"hind": 50.0, "front": 0.0}) is None
    assert sm.phase == "flight"
    # both, but broken after 3 ms: the timer restarts
    for _ in range(3):
        t += DT
        assert sm.update(t, {"hind": 50.0, "front": 10.0}) is None
    t += DT
    assert sm.update(t, {"hind": 50.0, "front": 4.0}) is None
    t_start = t + DT
    fired = None
    for _ in range(10):
        t += DT
        fired = sm.update(t, {"hind": 50.0, "front": 10.0})
        if fired:
            break
    assert fired is not None and fired.kind == "touchdown" and fired.reason == "force"
    assert fired.t == pytest.approx(t_start + 0.004)
    assert sm.phase == "stance" and sm.in_stance and fired.legs == ("hind", "front")


def test_zero_dwell_fires_at_once_and_threshold_is_strict():
    sm = _sm(dwell_time=0.0)
    assert sm.update(0.0, {"hind": 5.0, "front": 9.0}) is None  # F = δ_z is not above δ_z
    ev = sm.update(0.001, {"hind": 5.0001, "front": 9.0})
    assert ev is not None and ev.kind == "touchdown"


def _land_one_by_one(sm: ContactStateMachine, t: float, gap_ms: int) -> ContactEvent | None:
    """The hind end loads for 5 ms and bounces off; ``gap_ms`` later the front loads and stays."""
    for k in range(5 + gap_ms + 10):
        hind = 40.0 if k < 5 else 0.0
        front = 60.0 if k >= 5 + gap_ms else 0.0
        ev = sm.update(t + k * DT, {"hind": hind, "front": front})
        if ev is not None:
            return ev
    return None


def test_a_group_that_lands_end_by_end_touches_down_within_the_window():
    """Never both ends at once: no touch-down without a window (the pronk's staggered landing on rough ground);
    with one, the front's load 20 ms after the hind's bounce completes it (after the dwell); 40 ms is too late."""
    assert _land_one_by_one(_sm(), 0.0, 20) is None
    ev = _land_one_by_one(_sm(touchdown_window=0.03), 0.0, 20)
    assert ev is not None and ev.kind == "touchdown" and ev.t == pytest.approx((5 + 20) * DT + 0.004)
    assert _land_one_by_one(_sm(touchdown_window=0.03), 0.0, 40) is None


def test_loads_before_the_flight_began_do_not_count_in_the_window():
    """The stance's own loads are forgotten at the take-off: a front foot that lifts last does not complete a
    touch-down with the hind foot's stance load."""
    sm = _sm(touchdown_window=0.03, dwell_time=0.0, min_stance_time=0.0)
    assert sm.update(0.0, {"hind": 40.0, "front": 40.0}).kind == "touchdown"
    ev = sm.update(0.001, {"hind": 0.0, "front": 40.0})
    assert ev is not None and ev.kind == "takeoff"
    # next flight: only the front is loaded (the previous stance's hind load is not remembered)
    assert sm.update(0.002, {"hind": 0.0, "front": 40.0}) is None
    assert sm.update(0.003, {"hind": 0.0, "front": 40.0}) is None
    assert sm.update(0.004, {"hind": 30.0, "front": 0.0}).kind == "touchdown"  # the front's, 1 ms before


@pytest.mark.parametrize(
    "forces, lengths, reason, legs",
    [
        ({"hind": 4.9, "front": 30.0}, {"hind": 0.18, "front": 0.18}, "force", ("hind",)),
        ({"hind": 30.0, "front": 0.0}, None, "force", ("front",)),
        ({"hind": 30.0, "front": 30.0}, {"hind": 0.18, "front": 0.2001}, "stretch", ("front",)),
        ({"hind": 30.0, "front": 30.0}, {"hind": 0.21, "front": 0.21}, "stretch", ("hind", "front")),
    ],
)
def test_takeoff_rules(forces, lengths, reason, legs):
    sm = _sm(initial_phase="stance")
    ev = sm.update(0.1, forces, lengths)
    assert ev is not None and ev.kind == "takeoff"
    assert ev.reason == reason and ev.trigger_legs == legs and ev.legs == ("hind", "front")
    assert sm.phase == "flight"


def test_no_takeoff_inside_the_limits_and_margin():
    sm = _sm(initial_phase="stance", stretch_margin=0.005)
    assert sm.update(0.1, {"hind": 30.0, "front": 30.0}, {"hind": 0.204, "front": 0.199}) is None
    assert sm.update(0.2, {"hind": 30.0, "front": 30.0}, {"hind": 0.2051, "front": 0.199}).reason == "stretch"
    # without an attack length the stretch rule is off
    sm2 = ContactStateMachine([("hind", "front")], force_threshold=5.0, initial_phase="stance")
    assert sm2.update(0.1, {"hind": 30.0, "front": 30.0}, {"hind": 9.0, "front": 9.0}) is None


def test_min_stance_time_and_deadlines():
    sm = _sm(min_stance_time=0.05)
    sm.update(0.0, {"hind": 10.0, "front": 10.0})
    assert sm.next_deadline() == pytest.approx(0.004)
    ev = sm.update(0.004, {"hind": 10.0, "front": 10.0})
    assert ev is not None and ev.kind == "touchdown"
    assert sm.next_deadline() == pytest.approx(0.054)
    assert sm.update(0.02, {"hind": 0.0, "front": 0.0}) is None  # too early
    assert sm.update(0.054, {"hind": 0.0, "front": 0.0}).kind == "takeoff"
    assert sm.next_deadline() is None


def test_trot_schedule_alternates_diagonal_pairs():
    sm = ContactStateMachine([("FL", "HR"), ("FR", "HL")], force_threshold=2.0, dwell_time=0.0, attack_length=0.2)
    loaded = {leg: 20.0 for leg in ("FL", "FR", "HL", "HR")}
    seen = []
    t = 0.0
    for _ in range(4):
        # only the scheduled pair loaded: the other pair's forces are irrelevant to the touch-down
        t += DT
        pair = sm.scheduled
        ev = sm.update(t, {leg: (20.0 if leg in pair else 0.0) for leg in loaded})
        assert ev.kind == "touchdown" and ev.legs == pair
        seen.append(pair)
        t += DT
        ev = sm.update(t, {**loaded, pair[1]: 0.5})
        assert ev.kind == "takeoff" and ev.trigger_legs == (pair[1],)
    assert seen == [("FL", "HR"), ("FR", "HL"), ("FL", "HR"), ("FR", "HL")]
    assert [e.kind for e in sm.events] == ["touchdown", "takeoff"] * 4


def test_pronk_schedule_uses_all_four_legs():
    legs = ("FL", "FR", "HL", "HR")
    sm = ContactStateMachine([legs], force_threshold=2.0, dwell_time=0.0)
    assert sm.update(0.0, {"FL": 9.0, "FR": 9.0, "HL": 9.0, "HR": 1.0}) is None
    assert sm.update(0.001, {leg: 9.0 for leg in legs}).kind == "touchdown"
    sm.set_attack_length({"HR": 0.19})
    ev = sm.update(0.002, {leg: 9.0 for leg in legs}, {"FL": 0.3, "HR": 0.191})
    assert ev.reason == "stretch" and ev.trigger_legs == ("HR",)  # FL has no attack length set
    assert sm.scheduled == legs


def test_reset_forces_a_phase():
    sm = _sm()
    sm.reset("stance", t=1.0)
    assert sm.in_stance and sm.t_phase_start == 1.0 and sm.events[-1].reason == "forced"
    with pytest.raises(ParameterError):
        sm.reset("hover")


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"schedule": []}, "schedule"),
        ({"schedule": [("hind", "hind")]}, "twice"),
        ({"force_threshold": 0.0}, "force_threshold"),
        ({"force_threshold": float("nan")}, "force_threshold"),
        ({"dwell_time": -1e-3}, "dwell_time"),
        ({"touchdown_window": -0.01}, "touchdown_window"),
        ({"touchdown_window": float("nan")}, "touchdown_window"),
        ({"stretch_margin": -0.1}, "stretch_margin"),
        ({"attack_length": -0.2}, "attack_length"),
        ({"attack_length": {"middle": 0.2}}, "unknown leg"),
        ({"initial_phase": "air"}, "initial_phase"),
        ({"initial_group": 3}, "initial_group"),
    ],
)
def test_validation(kw, match):
    schedule = kw.pop("schedule", [("hind", "front")])
    with pytest.raises(ParameterError, match=match):
        ContactStateMachine(schedule, **kw)


def test_a_touchdown_decided_outside_starts_the_stance_once():
    sm = ContactStateMachine((("FL", "HR"), ("FR", "HL")), force_threshold=5.0, min_stance_time=0.01)
    ev = sm.touchdown(0.2, "single_support", ("FL",))
    assert ev == ContactEvent("touchdown", 0.2, ("FL", "HR"), "single_support", ("FL",))
    assert sm.in_stance and sm.t_phase_start == 0.2 and sm.events[-1] == ev
    assert sm.touchdown(0.21, "single_support", ("FL",)) is None  # in stance already
    assert sm.takeoff(0.205, "force") is None and sm.takeoff(0.21, "force") is not None  # the block holds
