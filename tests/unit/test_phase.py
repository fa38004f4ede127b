"""PhaseEstimator (wbc_modes.control.phase.estimator): touch-down, take-off rules as objects, added / removed by
name."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from wbc_modes.control.phase import (
    FeasibilityTakeoff,
    ForceTakeoff,
    PhaseEstimator,
    PhaseInputs,
    PhaseTakeoff,
    StretchTakeoff,
    flight_too_low,
    passive_margin,
)
from wbc_modes.control.settings import ContactSettings
from wbc_modes.errors import ParameterError

LEGS = ("FL", "FR", "HL", "HR")
ENDS = ("front", "front", "hind", "hind")
TROT = (("FL", "HR"), ("FR", "HL"))
PRONK = (LEGS,)


def inp(t, fz, r=0.2, xz=(0.0, 0.2, 0.0), v=(0.0, 0.0, 0.0), feet_x=(0.2, 0.2, -0.1, -0.1), margin=math.inf,
        r_atk=0.21, x_to=0.05, direction=1, z_td=-math.inf) -> PhaseInputs:
    return PhaseInputs(t, np.asarray(fz, float), np.full(4, r) if np.isscalar(r) else np.asarray(r, float),
                       np.asarray(xz, float), np.asarray(v, float), np.asarray(feet_x, float), margin, r_atk, x_to,
                       direction, z_td)


def landed(est: PhaseEstimator, t0: float = 0.0) -> float:
    """Drive a touch-down of the scheduled group (dwell of the settings); returns the touch-down time."""
    t = t0
    while True:
        ev = est.update(inp(t, [30.0] * 4))
        if ev is not None:
            assert ev.kind == "touchdown"
            return t
        t += 1e-3


def test_default_rules_follow_the_settings():
    assert PhaseEstimator(TROT, LEGS, ENDS, ContactSettings()).rule_names == ("force", "stretch")
    s = ContactSettings(stretch_margin=None, takeoff_feasibility=True, contact_rule="per_end")
    est = PhaseEstimator(PRONK, LEGS, ENDS, s)
    assert est.rule_names == ("force", "feasibility")
    est.add_rule(PhaseTakeoff(margin=0.01))  # a rule no setting names: added by the user, by its object
    assert est.rule_names == ("force", "feasibility", "phase")
    assert est.remove_rule("phase").margin == 0.01 and est.rule_names == ("force", "feasibility")


def test_touchdown_needs_every_scheduled_foot_for_the_dwell_then_force_takeoff_after_its_dwell():
    est = PhaseEstimator(TROT, LEGS, ENDS, ContactSettings(touchdown_dwell=0.002, takeoff_block=0.01,
                                                           takeoff_dwell=0.003, single_support_after=None))
    assert est.scheduled == ("FL", "HR")
    assert est.update(inp(0.0, [30, 0, 0, 0])) is None  # HR not loaded
    t_td = landed(est, 0.001)
    assert t_td == pytest.approx(0.003) and est.in_stance
    low = [30, 0, 0, 1.0]  # HR unloaded
    events = [est.update(inp(t_td + 1e-3 * k, low)) for k in range(1, 15)]
    kinds = [(k, e.reason, e.trigger_legs) for k, e in enumerate(events, 1) if e is not None]
    assert kinds == [(10, "force", ("HR",))]  # the block (10 ms) is longer than the dwell (3 ms)
    assert est.scheduled == ("FR", "HL") and not est.in_stance


def test_stretch_fires_at_once_and_names_the_leg():
    est = PhaseEstimator(TROT, LEGS, ENDS, ContactSettings(touchdown_dwell=0.0, takeoff_block=0.0))
    t = landed(est)
    ev = est.update(inp(t + 1e-3, [30] * 4, r=[0.215, 0.2, 0.2, 0.2], r_atk=0.21))
    assert ev is not None and ev.reason == "stretch" and ev.trigger_legs == ("FL",)


def test_flight_too_low_is_the_ballistic_apex_below_the_touchdown_height():
    g = 9.81
    # z = 0.15 m rising at 0.4 m/s: apex 0.15 + 0.16 / 19.62 = 0.15815 m
    assert flight_too_low(inp(0.0, [0] * 4, xz=(0, 0.15, 0), v=(0, 0.4, 0), z_td=0.159), 0.0, g)
    assert not flight_too_low(inp(0.0, [0] * 4, xz=(0, 0.15, 0), v=(0, 0.4, 0), z_td=0.158), 0.0, g)
    assert not flight_too_low(inp(0.0, [0] * 4, xz=(0, 0.15, 0), v=(0, 0.4, 0), z_td=0.159), 0.002, g)  # margin
    assert flight_too_low(inp(0.0, [0] * 4, xz=(0, 0.15, 0), v=(0, -0.4, 0), z_td=0.1501), 0.0, g)  # sinking: z
    assert not flight_too_low(inp(0.0, [0] * 4, xz=(0, 0.15, 0), z_td=0.2), None, g)  # off
    assert not flight_too_low(inp(0.0, [0] * 4, xz=(0, 0.15, 0)), 0.0, g)  # no touch-down height given


def test_a_takeoff_needs_a_flight_that_reaches_the_touchdown_height():
    """While the apex is too low, stretch waits for the stretched leg's foot to unload and the per-foot force
    rule needs the whole group unloaded."""
    s = ContactSettings(touchdown_dwell=0.0, takeoff_block=0.0, takeoff_dwell=0.0, takeoff_apex_margin=0.0)
    est = PhaseEstimator(TROT, LEGS, ENDS, s)
    t = landed(est)
    low = dict(xz=(0, 0.15, 0), v=(0, 0.1, 0), z_td=0.166)  # apex 0.1505 m < 0.166 m
    long = [0.215, 0.2, 0.2, 0.2]
    assert est.update(inp(t + 1e-3, [30] * 4, r=long, **low)) is None  # FL stretched: waits
    assert est.update(inp(t + 2e-3, [30, 0, 0, 1.0], **low)) is None  # HR unloaded, FL loaded: waits
    ev = est.update(inp(t + 3e-3, [1.0, 0, 0, 1.0], **low))  # both unloaded: airborne
    assert ev is not None and ev.reason == "force" and set(ev.trigger_legs) == {"FL", "HR"}
    # low, but a stretched leg whose foot is unloaded is lifting off: stretch fires for it
    est = PhaseEstimator(TROT, LEGS, ENDS, s)
    t = landed(est)
    ev = est.update(inp(t + 1e-3, [1.0, 0, 0, 30], r=long, **low))
    assert ev is not None and ev.reason == "stretch" and ev.trigger_legs == ("FL",)
    # a flight that reaches z_TD: the rules as without the margin
    est = PhaseEstimator(TROT, LEGS, ENDS, s)
    t = landed(est)
    ev = est.update(inp(t + 1e-3, [30] * 4, r=long, xz=(0, 0.16, 0), v=(0, 0.46, 0), z_td=0.166))
    assert ev is not None and ev.reason == "stretch" and ev.trigger_legs == ("FL",)
    est = PhaseEstimator(TROT, LEGS, ENDS, s)
    t = landed(est)
    ev = est.update(inp(t + 1e-3, [30, 0, 0, 1.0], xz=(0, 0.16, 0), v=(0, 0.46, 0), z_td=0.166))
    assert ev is not None and ev.reason == "force" and ev.trigger_legs == ("HR",)
    # the same low state without the margin takes off at once
    est = PhaseEstimator(TROT, LEGS, ENDS, replace(s, takeoff_apex_margin=None))
    t = landed(est)
    ev = est.update(inp(t + 1e-3, [30] * 4, r=long, **low))
    assert ev is not None and ev.reason == "stretch"


def test_per_end_rule_ignores_one_foot_lifting_early():
    s = ContactSettings(contact_rule="per_end", stretch_margin=None, touchdown_dwell=0.0, takeoff_block=0.0,
                        takeoff_dwell=0.0)
    est = PhaseEstimator(PRONK, LEGS, ENDS, s)
    assert est.update(inp(0.0, [30, 0, 30, 0])) is not None  # one foot per end loaded: the end is down
    assert est.update(inp(1e-3, [1, 30, 30, 30])) is None  # FL lifted: its end still carries
    ev = est.update(inp(2e-3, [1, 1, 1, 1]))
    assert ev is not None and ev.reason == "force" and set(ev.trigger_legs) == set(LEGS)


def test_phase_rule_fires_at_the_planned_takeoff_point_while_rising():
    rule = PhaseTakeoff(margin=0.0)
    feet = (0.2, 0.2, -0.1, -0.1)  # midpoint of the stance feet FL, HR: 0.05
    assert rule(inp(0, [30] * 4, xz=(0.10, 0.2, 0), v=(1, 0.1, 0), feet_x=feet, x_to=0.04), (0, 3), 0.1) == (0, 3)
    assert rule(inp(0, [30] * 4, xz=(0.08, 0.2, 0), v=(1, 0.1, 0), feet_x=feet, x_to=0.04), (0, 3), 0.1) is None
    assert rule(inp(0, [30] * 4, xz=(0.10, 0.2, 0), v=(1, -0.1, 0), feet_x=feet, x_to=0.04), (0, 3), 0.1) is None
    # backwards: the point lies at -x_TO
    assert rule(inp(0, [30] * 4, xz=(0.0, 0.2, 0), v=(-1, 0.1, 0), feet_x=feet, x_to=-0.04, direction=-1),
                (0, 3), 0.1) == (0, 3)


def test_feasibility_rule_lags_one_tick_and_respects_the_block():
    rule = FeasibilityTakeoff(block=0.01, lag_ticks=1)
    up = (0.0, 0.1, 0.0)
    assert rule(inp(0, [30] * 4, v=up, margin=-1.0), (0, 1, 2, 3), 0.02) is None  # seen now, acts next tick
    assert rule(inp(0, [30] * 4, v=up, margin=2.0), (0, 1, 2, 3), 0.021) == (0, 1, 2, 3)
    rule.reset()
    assert rule(inp(0, [30] * 4, v=up, margin=-1.0), (0, 1, 2, 3), 0.02) is None
    assert rule(inp(0, [30] * 4, v=(0, -0.1, 0), margin=-1.0), (0, 1, 2, 3), 0.021) is None  # falling
    now = FeasibilityTakeoff(block=0.01, lag_ticks=0)
    assert now(inp(0, [30] * 4, v=up, margin=-1.0), (0,), 0.005) is None  # within the block
    assert now(inp(0, [30] * 4, v=up, margin=-1.0), (0,), 0.02) == (0,)
    with pytest.raises(ParameterError):
        FeasibilityTakeoff(lag_ticks=2)


def test_passive_margin_is_the_distance_to_the_cone_and_the_minimum_force():
    lam = np.array([1.0, 20.0, -9.0, 10.0])  # foot 2: |λx| = 9 > μ λz - ... with μ = 0.8: 8 - 9 = -1
    assert passive_margin(lam, 0.8, 8.0) == pytest.approx(-1.0)
    assert passive_margin(np.array([0.0, 20.0]), 0.8, 8.0) == pytest.approx(12.0)
    assert passive_margin(np.zeros(0), 0.8, 8.0) == math.inf


class StopAt:
    """A user rule: take off at a given time (e.g. a scripted experiment)."""

    name = "clock"

    def __init__(self, t: float) -> None:
        self.t = t

    def reset(self) -> None:
        pass

    def __call__(self, inp, stance, t_stance):
        return tuple(stance) if inp.t >= self.t else None


def test_rules_are_added_and_removed_by_name_at_run_time():
    est = PhaseEstimator(TROT, LEGS, ENDS, ContactSettings(touchdown_dwell=0.0, takeoff_block=0.0))
    est.add_rule(StopAt(0.005))
    assert est.rule_names == ("force", "stretch", "clock")
    with pytest.raises(ParameterError, match="exists already"):
        est.add_rule(StopAt(0.0))
    t = landed(est)
    evs = [est.update(inp(t + 1e-3 * k, [30] * 4)) for k in range(1, 8)]
    fired = [e for e in evs if e is not None]
    assert fired[0].reason == "clock" and fired[0].t == pytest.approx(0.005)  # then the next pair lands
    assert isinstance(est.remove_rule("stretch"), StretchTakeoff)
    with pytest.raises(ParameterError, match="no take-off rule named 'stretch'"):
        est.remove_rule("stretch")
    assert est.rule_names == ("force", "clock")
    assert isinstance(est.remove_rule("force"), ForceTakeoff)


def test_the_default_pronk_completes_a_landing_whose_ends_never_carry_together():
    """The 10 J pronk's landing measured on the 5 mm height field (seed 20 from 4.845 s, each end's largest
    normal force per 1 ms tick, rounded): the hind end lands, the trunk pitches nose-down and the hind end
    bounces to 2-8 N (about δ_z = 5 N) while the front end lands with 150 N.  The ends are never above δ_z
    together for the dwell: without the touch-down window the group stayed in flight control and its extending
    legs threw the robot up (+6 J; it pitched over at 5.06 s).  The default pronk's window (its take-off block,
    30 ms) counts the hind end's landing: the touch-down comes the dwell (2 ms) after the front end's."""
    from wbc_modes.control.presets import preset

    front = [0] * 24 + [260, 148, 135, 145, 153, 160, 166, 171, 171, 170, 169, 168, 166, 165, 164, 162, 159, 149, 138,
                        127, 115, 102, 88, 74, 58, 42, 25, 7, 0, 0]
    hind = [61, 49, 51, 50, 49, 47, 46, 45, 43, 41, 39, 37, 35, 34, 33, 32, 31, 30, 29, 28, 27, 24, 19, 14, 9, 6, 4,
            2, 5, 3, 7, 5, 8, 6, 4, 7, 5, 8, 6, 3, 7, 4, 7, 5, 8, 5, 15, 1, 20, 11, 0, 2, 0, 0]
    default = preset("pronk").contact
    assert default.touchdown_window == default.takeoff_block
    for settings, expected in ((replace(default, touchdown_window=0.0), None), (default, 24 + 2)):
        est = PhaseEstimator(PRONK, LEGS, ENDS, settings)
        fired = next((k for k, (f, h) in enumerate(zip(front, hind))
                      if est.update(inp(4.845 + 1e-3 * k, [f, f, h, h]))), None)
        assert fired == expected


def test_single_support_starts_a_stance_on_the_landed_foot_and_the_late_one_joins():
    s = ContactSettings(touchdown_dwell=0.002, takeoff_block=0.01, takeoff_dwell=0.003, single_support_after=0.03)
    est = PhaseEstimator(TROT, LEGS, ENDS, s)
    fl_only = [30.0, 0.0, 0.0, 0.0]
    events = [(k, est.update(inp(1e-3 * k, fl_only))) for k in range(40)]
    fired = [(k, e) for k, e in events if e is not None]
    assert len(fired) == 1
    k, ev = fired[0]
    assert k == 30 and ev.kind == "touchdown" and ev.reason == "single_support" and ev.trigger_legs == ("FL",)
    assert ev.legs == ("FL", "HR") and est.in_stance and est.single_support
    assert est.contacts == ("FL",) and est.contacts_idx == (0,) and est.scheduled == ("FL", "HR")
    # HR unloaded is no take-off (it is not on the ground); past the block FL stays loaded: no event
    t = 0.039
    for _ in range(20):
        t += 1e-3
        assert est.update(inp(t, fl_only)) is None
    # HR lands: it joins after the touch-down dwell, and only then
    both = [30.0, 0.0, 0.0, 30.0]
    joined = []
    for _ in range(4):
        t += 1e-3
        assert est.update(inp(t, both)) is None
        joined.append(est.joined)
    assert joined == [(), (), (3,), ()]
    assert est.contacts == ("FL", "HR") and not est.single_support
    # now the per-foot force rule watches HR too
    for _ in range(5):
        t += 1e-3
        ev = est.update(inp(t, fl_only))
        if ev is not None:
            break
    assert ev is not None and ev.kind == "takeoff" and ev.trigger_legs == ("HR",) and est.contacts == ()


def test_single_support_counts_a_continuous_load_and_ends_with_the_landed_foot():
    s = ContactSettings(touchdown_dwell=0.002, takeoff_block=0.01, takeoff_dwell=0.003, single_support_after=0.03)
    est = PhaseEstimator(TROT, LEGS, ENDS, s)
    forces = [[30.0, 0, 0, 0]] * 20 + [[2.0, 0, 0, 0]] + [[30.0, 0, 0, 0]] * 40  # a bounce at 20 ms
    fired = next(k for k, f in enumerate(forces) if est.update(inp(1e-3 * k, f)) is not None)
    assert fired == 21 + 30  # 30 ms from the reload
    t = 1e-3 * fired
    ev = None
    for k in range(1, 20):  # the landed foot unloads: after the block and the dwell, the take-off
        ev = est.update(inp(t + 1e-3 * k, [1.0, 0, 0, 0]))
        if ev is not None:
            break
    assert ev.kind == "takeoff" and ev.trigger_legs == ("FL",) and k == 10
    assert est.scheduled == ("FR", "HL") and est.contacts == () and not est.single_support


def test_without_single_support_a_lone_foot_never_lands_the_pair():
    est = PhaseEstimator(TROT, LEGS, ENDS, ContactSettings(single_support_after=None))
    assert all(est.update(inp(1e-3 * k, [30.0, 0, 0, 0])) is None for k in range(500))
    assert not est.in_stance and est.contacts == ()


@pytest.mark.parametrize("bad", [-0.01, math.nan, math.inf, "0.03"])
def test_single_support_after_is_validated(bad):
    with pytest.raises(ParameterError, match="single_support_after"):
        ContactSettings(single_support_after=bad)


def test_single_support_of_the_per_end_rule_stands_on_the_landed_end():
    """The 14 J pronk on a 2 cm step up (0.96 s): the front feet land on the riser's edge (38-90 N), the hind end
    never reaches the lower level; with single support the stance begins on the front end's feet."""
    s = ContactSettings(contact_rule="per_end", stretch_margin=None, touchdown_dwell=0.002, takeoff_block=0.03,
                        takeoff_dwell=0.003, touchdown_window=0.03, single_support_after=0.03)
    est = PhaseEstimator(PRONK, LEGS, ENDS, s)
    fired = next(k for k in range(100) if est.update(inp(1e-3 * k, [44.0, 1.0, 0.0, 0.0])) is not None)
    assert fired == 30 and est.contacts == ("FL", "FR") and est.single_support  # FR counts with its end
    t = 0.030
    for k in range(1, 4):  # the touch-down dwell, 2 ms
        est.update(inp(t + 1e-3 * k, [44.0, 40.0, 0.0, 9.0]))
        assert est.contacts == (("FL", "FR", "HL", "HR") if k == 3 else ("FL", "FR"))
    assert est.joined == (2, 3)  # the hind end, by its largest force
def test_single_support_drops_a_foot_that_bounces_off_within_the_block():
    """The 14 J trot on the 5 mm field (seed 7, 8.690 s): HL lands with 97 N, FR with 38 N, the pair touches
    down, then HL bounces off (0 N for 20 ms) while FR carries.  Held as a contact, HL was swung back 58° by the
    QP in 30 ms, stretched past r_atk and ended the stance while the trunk sank.  Within the take-off block a
    foot below δ_z for the take-off dwell is late again (while another stays loaded), and joins again."""
    s = ContactSettings(touchdown_dwell=0.002, takeoff_block=0.03, takeoff_dwell=0.003, single_support_after=0.03)
    est = PhaseEstimator(TROT[::-1], LEGS, ENDS, s)  # FR + HL scheduled
    assert est.update(inp(0.0, [0, 38, 97, 0])) is None  # bounce: below 0.5 δ_z = 2.5 N
    ev = est.update(inp(0.002, [0, 38, 16, 0]))
    assert ev is not None and ev.reason == "force" and est.contacts == ("FR", "HL")
    left = []
    for k in range(1, 6):
        assert est.update(inp(0.002 + 1e-3 * k, [0, 5.5, 0, 0])) is None
        left.append(est.left)
    assert left == [(), (), (), (2,), ()]  # 3 ms below δ_z, then late again
    assert est.contacts == ("FR",) and est.single_support and est.in_stance
    # FR bouncing too: the last foot on the ground is no drop (the block holds the stance)
    for k in range(6, 12):
        assert est.update(inp(0.002 + 1e-3 * k, [0, 1.0, 0, 0])) is None
    assert est.contacts == ("FR",)
    t = 0.002 + 0.012
    for k in range(3):
        est.update(inp(t + 1e-3 * k, [0, 30, 200, 0]))
    assert est.contacts == ("FR", "HL") and est.joined == (2,)


def test_after_the_block_an_unloaded_foot_ends_the_stance_as_before():
    s = ContactSettings(touchdown_dwell=0.0, takeoff_block=0.01, takeoff_dwell=0.003, single_support_after=0.03)
    est = PhaseEstimator(TROT, LEGS, ENDS, s)
    t = landed(est)
    ev = None
    for k in range(1, 30):
        ev = est.update(inp(t + 1e-3 * (10 + k), [30.0, 0, 0, 1.0]))
        if ev is not None:
            break
    assert ev.kind == "takeoff" and ev.trigger_legs == ("HR",)


def test_a_foot_at_the_qps_minimum_force_is_no_bounce():
    """The level 14 J trot: a stance foot carries the QP's f_z,min = δ_z and measures 4.8 N (δ_z = 5 N)."""
    s = ContactSettings(touchdown_dwell=0.0, takeoff_block=0.03, takeoff_dwell=0.003, single_support_after=0.03)
    est = PhaseEstimator(TROT, LEGS, ENDS, s)
    t = landed(est)
    for k in range(1, 25):
        assert est.update(inp(t + 1e-3 * k, [4.8, 0, 0, 60.0])) is None
        assert est.left == () and est.contacts == ("FL", "HR")
    with pytest.raises(ParameterError, match="bounce_fraction"):
        ContactSettings(bounce_fraction=0.0)
