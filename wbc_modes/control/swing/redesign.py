"""The swing stage follows the loop's actuation delay: a confident new delay estimate is an explicit event that
redesigns it.

The swing PD of eq. (19) is designed for the loop's delay (``SwingDesign.delay_ticks``: the controller's tick plus
the actuation's).  When :class:`~wbc_modes.control.estimation.delay.DelayEstimator` becomes confident of a delay
other than the one the stage's settings were made for, :class:`DelayRedesign` asks the swing schedule for the
design of that delay (``for_delay``) and hands it to the stage (:meth:`SwingStage.redesign`), which flies it at
this and every later energy; the controller's settings stay as they were given.  :class:`NoDelayRedesign` is its
null object (no delay estimator, or a schedule without ``for_delay``): the controller's tick calls either the same
way.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:  # pragma: no cover
    from ..estimation.delay import DelayEstimator
    from .stage import SwingStage

__all__ = ["DelayFollower", "DelayRedesign", "NoDelayRedesign", "delay_follower"]


class DelayFollower(Protocol):
    """What the controller's tick calls after the sense stage."""

    #: The actuation delay the swing stage's settings are made for [ticks].
    ticks: int

    def __call__(self, energy: float, plan: Any) -> None:
        """Redesign the swing stage if the delay estimate is new (``plan``: the current plan, its ``r_atk``)."""


class DelayRedesign:
    """Redesigns ``stage`` with ``for_delay(1 + d̂)`` when ``delay``'s confident estimate d̂ changes.

    Args:
        delay: The actuation delay estimator (its ``estimate``: d̂ [ticks] when confident, else ``None``).
        for_delay: The swing schedule's ``for_delay``: the design of a loop delay [ticks].
        stage: The swing stage that flies the design.
    """

    def __init__(self, delay: DelayEstimator, for_delay: Callable[[int], Any], stage: SwingStage) -> None:
        self.delay, self.for_delay, self.stage = delay, for_delay, stage
        self.ticks = 0

    def __call__(self, energy: float, plan: Any) -> None:
        ticks = self.delay.estimate
        if ticks is None or ticks == self.ticks:
            return
        self.ticks = ticks
        self.stage.redesign(self.for_delay(1 + ticks), energy, float(plan.r_atk))


class NoDelayRedesign:
    """No delay to follow: the swing settings stay those of the actuation delay 0."""

    ticks = 0

    def __call__(self, energy: float, plan: Any) -> None:
        return None


def delay_follower(delay: DelayEstimator | None, schedule: object, stage: SwingStage) -> DelayFollower:
    """:class:`DelayRedesign` when there is a delay estimator and the swing schedule designs for a delay
    (``for_delay``), else :class:`NoDelayRedesign`."""
    for_delay = getattr(schedule, "for_delay", None)
    if delay is None or not callable(for_delay):
        return NoDelayRedesign()
    return DelayRedesign(delay, for_delay, stage)
