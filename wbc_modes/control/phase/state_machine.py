"""Contact state machine scheduling the stance and flight controllers (paper Fig. 5, §V-A).

Two phases, for any set of legs grouped into a *schedule* of stance groups:

* ``"flight"`` — the aerial controller holds the scheduled group's legs at the attack configuration.
  **Touch-down** when every leg of the scheduled group has an estimated normal force ``F_z > δ_z``
  continuously for at least ``dwell_time`` (with a ``touchdown_window`` W > 0: every leg loaded at some time
  within the last W of this flight and one loaded now — a group that lands leg by leg and bounces).
* ``"stance"`` — the mode controller acts through the scheduled group.  **Take-off** when any leg of the
  group has ``F_z < δ_z``, or stretches past its attack length (``r > r_atk + stretch_margin``); after
  a take-off the next group of the schedule becomes the scheduled one.

Schedules: the reduced model uses ``[("hind", "front")]``; a trot ``[("FL", "HR"), ("FR", "HL")]``
(diagonal pairs alternate); a pronk ``[("FL", "FR", "HL", "HR")]``.

The machine is sampled (``update`` at every control tick, as on the full robot at 1 kHz) and also used
by the event-located hybrid simulator, which calls ``update`` exactly at the threshold crossings.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import NamedTuple

from ..._validate import positive
from ...errors import ParameterError

__all__ = ["PHASES", "ContactEvent", "ContactStateMachine"]

PHASES = ("flight", "stance")

#: Time tolerance of the dwell comparison [s] (an event-located caller reaches it exactly).
_T_EPS = 1e-12


class ContactEvent(NamedTuple):
    """A transition of the state machine.

    Attributes:
        kind: ``"touchdown"`` or ``"takeoff"``.
        t: Time of the transition [s].
        legs: The stance group concerned (touching down, or lifting off).
        reason: ``"force"`` (all forces above δ_z for the dwell time / a force below δ_z), ``"stretch"``
            (a leg longer than r_atk), ``"single_support"`` (a stance on the landed feet, the others late), or
            ``"forced"`` (set by :meth:`ContactStateMachine.reset`).
        trigger_legs: Legs that triggered a take-off; for a ``"single_support"`` touch-down the legs on the
            ground (empty for other touch-downs).
    """

    kind: str
    t: float
    legs: tuple[str, ...]
    reason: str
    trigger_legs: tuple[str, ...] = ()


class ContactStateMachine:
    """Fig. 5's stance/flight scheduler for any set of legs.

    Args:
        schedule: Stance groups in the order they are used, e.g. ``[("hind", "front")]``.
        force_threshold: δ_z > 0 [N], threshold on the estimated normal forces.
        dwell_time: Minimum time [s] all scheduled forces must stay above δ_z before touch-down (>= 0).
        attack_length: r_atk [m]: one value for every leg or a mapping leg -> value; ``None`` disables
            the stretch rule until :meth:`set_attack_length` is called.
        stretch_margin: Take-off when ``r > r_atk + stretch_margin`` [m] (>= 0; absorbs tracking error
            on a real robot, 0 on the reduced model).
        min_stance_time: No take-off earlier than this after touch-down [s] (>= 0).
        touchdown_window: A leg loaded above δ_z within this time [s] counts as loaded for the touch-down
            (>= 0; 0: every leg at once).  Loads before the current flight began never count.
        initial_phase: ``"flight"`` or ``"stance"``.
        initial_group: Index in ``schedule`` of the group scheduled first.

    Raises:
        ParameterError: empty schedule, a leg in two groups, bad thresholds or phase.
    """

    def __init__(
        self,
        schedule: Sequence[Sequence[str]] = (("hind", "front"),),
        *,
        force_threshold: float = 1.0,
        dwell_time: float = 0.0,
        attack_length: float | Mapping[str, float] | None = None,
        stretch_margin: float = 0.0,
        min_stance_time: float = 0.0,
        touchdown_window: float = 0.0,
        initial_phase: str = "flight",
        initial_group: int = 0,
    ) -> None:
        groups = tuple(tuple(str(leg) for leg in g) for g in schedule)
        if not groups or any(len(g) == 0 for g in groups):
            raise ParameterError(f"schedule must be a non-empty list of non-empty leg groups, got {schedule!r}")
        for g in groups:
            if len(set(g)) != len(g):
                raise ParameterError(f"a stance group lists a leg twice: {g!r}")
        self.schedule: tuple[tuple[str, ...], ...] = groups
        self.legs: tuple[str, ...] = tuple(dict.fromkeys(leg for g in groups for leg in g))
        self.force_threshold = positive(force_threshold, "force_threshold")
        self.dwell_time = positive(dwell_time, "dwell_time", allow_zero=True)
        self.stretch_margin = positive(stretch_margin, "stretch_margin", allow_zero=True)
        self.min_stance_time = positive(min_stance_time, "min_stance_time", allow_zero=True)
        self.touchdown_window = positive(touchdown_window, "touchdown_window", allow_zero=True)
        #: When each leg was last loaded above δ_z in the current flight [s] (for ``touchdown_window``).
        self._loaded_at: dict[str, float] = {}
        if initial_phase not in PHASES:
            raise ParameterError(f"initial_phase must be one of {PHASES}, got {initial_phase!r}")
        if not (isinstance(initial_group, int) and 0 <= initial_group < len(groups)):
            raise ParameterError(f"initial_group must be an index in [0, {len(groups)}), got {initial_group!r}")
        self._r_atk: dict[str, float] = {}
        if attack_length is not None:
            self.set_attack_length(attack_length)
        self.phase: str = initial_phase
        self.group_index: int = initial_group
        self.t_phase_start: float = 0.0
        self._cond_since: float | None = None
        self.events: list[ContactEvent] = []

    def __repr__(self) -> str:
        return (
            f"ContactStateMachine(phase={self.phase!r}, scheduled={self.scheduled}, "
            f"force_threshold={self.force_threshold}, dwell_time={self.dwell_time})"
        )

    # ------------------------------------------------------------------ configuration
    @property
    def scheduled(self) -> tuple[str, ...]:
        """The stance group scheduled now (in stance: the legs in stance)."""
        return self.schedule[self.group_index]

    @property
    def in_stance(self) -> bool:
        return self.phase == "stance"

    def attack_length(self, leg: str) -> float | None:
        """r_atk of ``leg`` [m], or ``None`` if the stretch rule is off."""
        return self._r_atk.get(leg)

    def set_attack_length(self, attack_length: float | Mapping[str, float]) -> None:
        """Set r_atk [m] for every leg (a number) or for some legs (a mapping)."""
        if isinstance(attack_length, Mapping):
            for leg, r in attack_length.items():
                if leg not in self.legs:
                    raise ParameterError(f"unknown leg {leg!r} in attack_length; legs are {self.legs}")
                self._r_atk[leg] = positive(r, f"attack_length[{leg!r}]")
        else:
            r = positive(attack_length, "attack_length")
            self._r_atk = {leg: r for leg in self.legs}

    def reset(self, phase: str, t: float = 0.0, group_index: int | None = None) -> None:
        """Force a phase (e.g. a run that starts standing in double support)."""
        if phase not in PHASES:
            raise ParameterError(f"phase must be one of {PHASES}, got {phase!r}")
        if group_index is not None:
            if not 0 <= group_index < len(self.schedule):
                raise ParameterError(f"group_index must be in [0, {len(self.schedule)}), got {group_index!r}")
            self.group_index = group_index
        self.phase = phase
        self.t_phase_start = float(t)
        self._cond_since = None
        self._loaded_at.clear()
        self.events.append(ContactEvent("touchdown" if phase == "stance" else "takeoff", float(t), self.scheduled, "forced"))

    # ------------------------------------------------------------------ logic
    def touchdown_condition(self, normal_forces: Mapping[str, float], t: float | None = None) -> bool:
        """True iff every scheduled leg has ``F_z > δ_z`` (with ``touchdown_window`` and a time ``t`` [s]: or
        had it within the window, while one leg has it now; the loads seen at ``t`` are remembered, so call it
        once per tick).  :meth:`next_deadline` does not include the window's expiry (the event-located hybrid
        simulator runs with no window)."""
        d = self.force_threshold
        if self.touchdown_window <= 0.0 or t is None:
            return all(float(normal_forces.get(leg, 0.0)) > d for leg in self.scheduled)
        now = False
        seen = self._loaded_at
        for leg in self.scheduled:
            if float(normal_forces.get(leg, 0.0)) > d:
                seen[leg] = t
                now = True
        return now and all(t - seen.get(leg, -math.inf) <= self.touchdown_window + _T_EPS for leg in self.scheduled)

    def takeoff_triggers(
        self, normal_forces: Mapping[str, float], leg_lengths: Mapping[str, float] | None = None
    ) -> tuple[str, tuple[str, ...]] | None:
        """``(reason, legs)`` if a take-off condition holds for the stance group, else ``None``."""
        low = tuple(leg for leg in self.scheduled if float(normal_forces.get(leg, 0.0)) < self.force_threshold)
        if low:
            return "force", low
        if leg_lengths is not None:
            long = tuple(
                leg
                for leg in self.scheduled
                if leg in self._r_atk and leg in leg_lengths
                and float(leg_lengths[leg]) > self._r_atk[leg] + self.stretch_margin
            )
            if long:
                return "stretch", long
        return None

    def next_deadline(self) -> float | None:
        """The next time [s] at which :meth:`update` may fire without any input change (or ``None``).

        In flight with the touch-down condition holding: ``t_cond + dwell_time``; in stance before
        ``min_stance_time``: the end of that interval.  Event-located callers stop there.
        """
        if self.phase == "flight" and self._cond_since is not None:
            return self._cond_since + self.dwell_time
        if self.phase == "stance" and self.min_stance_time > 0.0:
            return self.t_phase_start + self.min_stance_time
        return None

    def update(
        self, t: float, normal_forces: Mapping[str, float], leg_lengths: Mapping[str, float] | None = None
    ) -> ContactEvent | None:
        """Advance the machine to time ``t`` with the current estimates; returns the transition, if any.

        Args:
            t: Time [s] (non-decreasing between calls).
            normal_forces: Estimated normal force per leg [N] (missing legs count as 0).
            leg_lengths: Current leg length per leg [m] (for the stretch rule; optional).
        """
        t = float(t)
        if self.phase == "flight":
            if self.touchdown_condition(normal_forces, t):
                if self._cond_since is None:
                    self._cond_since = t
                if t - self._cond_since >= self.dwell_time - _T_EPS:
                    self.phase = "stance"
                    self.t_phase_start = t
                    self._cond_since = None
                    self._loaded_at.clear()
                    ev = ContactEvent("touchdown", t, self.scheduled, "force")
                    self.events.append(ev)
                    return ev
            else:
                self._cond_since = None
            return None
        trig = self.takeoff_triggers(normal_forces, leg_lengths)
        if trig is None:
            return None
        return self.takeoff(t, trig[0], trig[1])

    def touchdown(self, t: float, reason: str, trigger_legs: Sequence[str] = ()) -> ContactEvent | None:
        """Start the stance of the scheduled group at ``t`` for a reason decided outside (e.g. a stance on the
        feet that have landed while the others are late: :class:`~wbc_modes.control.phase.estimator.PhaseEstimator`).

        Does nothing in stance.

        Args:
            t: Time [s].
            reason: Why (e.g. ``"single_support"``).
            trigger_legs: The legs that are on the ground.
        """
        t = float(t)
        if self.phase != "flight":
            return None
        self.phase = "stance"
        self.t_phase_start = t
        self._cond_since = None
        self._loaded_at.clear()
        ev = ContactEvent("touchdown", t, self.scheduled, str(reason), tuple(trigger_legs))
        self.events.append(ev)
        return ev

    def takeoff(self, t: float, reason: str, trigger_legs: Sequence[str] = ()) -> ContactEvent | None:
        """Lift the stance group off at ``t`` for a reason decided outside (a take-off rule of the caller).

        Respects ``min_stance_time`` (returns ``None`` before it has passed) and does nothing in flight.

        Args:
            t: Time [s].
            reason: Why (e.g. ``"force"``, ``"stretch"``, ``"phase"``, ``"feasibility"``).
            trigger_legs: The legs that triggered it.
        """
        t = float(t)
        if self.phase != "stance" or t - self.t_phase_start < self.min_stance_time - _T_EPS:
            return None
        legs = self.scheduled
        self.phase = "flight"
        self.t_phase_start = t
        self._cond_since = None
        self._loaded_at.clear()
        self.group_index = (self.group_index + 1) % len(self.schedule)
        ev = ContactEvent("takeoff", t, legs, str(reason), tuple(trigger_legs))
        self.events.append(ev)
        return ev
