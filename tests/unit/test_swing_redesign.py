"""The swing stage's redesign for the loop's actuation delay (wbc_modes/control/swing/redesign.py): an event on a
new confident estimate only, and a null object where there is nothing to follow."""

from __future__ import annotations

from types import SimpleNamespace

from wbc_modes.control.swing.redesign import DelayRedesign, NoDelayRedesign, delay_follower


class _Stage:
    def __init__(self) -> None:
        self.calls: list[tuple[object, float, float]] = []

    def redesign(self, design: object, energy: float, r_atk: float) -> None:
        self.calls.append((design, energy, r_atk))


class _Schedule:
    def for_delay(self, ticks: int) -> str:
        return f"design for {ticks} ticks"


def test_a_new_confident_estimate_redesigns_the_stage_once():
    delay, stage = SimpleNamespace(estimate=None), _Stage()
    follow = delay_follower(delay, _Schedule(), stage)
    assert isinstance(follow, DelayRedesign) and follow.ticks == 0
    plan = SimpleNamespace(r_atk=0.2)
    follow(10.0, plan)  # not confident yet
    assert stage.calls == [] and follow.ticks == 0
    delay.estimate = 2
    follow(10.0, plan)
    follow(11.0, plan)  # the same estimate: no new event
    assert stage.calls == [("design for 3 ticks", 10.0, 0.2)] and follow.ticks == 2
    delay.estimate = 0  # back to no actuation delay: an event too
    follow(12.0, plan)
    assert stage.calls[-1] == ("design for 1 ticks", 12.0, 0.2) and follow.ticks == 0
    delay.estimate = None  # an estimate that is no longer confident keeps the last design
    follow(12.0, plan)
    assert len(stage.calls) == 2 and follow.ticks == 0


def test_nothing_to_follow_is_the_null_object():
    stage = _Stage()
    assert isinstance(delay_follower(None, _Schedule(), stage), NoDelayRedesign)
    follow = delay_follower(SimpleNamespace(estimate=3), object(), stage)  # a schedule without for_delay
    assert isinstance(follow, NoDelayRedesign)
    follow(10.0, SimpleNamespace(r_atk=0.2))
    assert stage.calls == [] and follow.ticks == 0
