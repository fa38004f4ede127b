"""Contact / phase estimation of the full robot (paper Fig. 5, §V-A) with explicit take-off rules.

The :class:`~wbc_modes.control.phase.state_machine.ContactStateMachine` keeps the phase and the stance-group
schedule and decides the touch-downs (every scheduled foot loaded above δ_z for a dwell).  Whether a stance
ends is decided by **take-off rules** (:mod:`wbc_modes.control.phase.takeoff`: force, stretch, phase,
feasibility, and the flight rule that a take-off needs a flight).

Rules are added and removed by name at run time (``est.add_rule(rule)``, ``est.remove_rule("stretch")``,
``est.rule_names``).  The first rule that fires (in the order they were added) names the event's reason; no
take-off happens within ``takeoff_block`` of a touch-down.  Contact rules: ``"per_foot"`` (the paper's) uses
each foot's normal force; ``"per_end"`` (pronk) gives each foot the largest force of its end (hind / front)
for the touch-down and of the whole group for the take-off, so one foot landing late or lifting early does
not switch the phase.

**Single support** (``ContactSettings.single_support_after``; in both presets, the per-end rule judging each
foot by its end's largest force): the paper's touch-down needs every foot of the group loaded together; a pair whose second foot comes late (a bump under the
first, a step, the trunk pitched by a low flight) otherwise keeps the landed foot under the flight PD — held at the
attack length, a pole the trunk vaults over — until the other lands, and on the +2 cm step at 14 J it never
did (the trot's hind foot; the pronk's hind end, its front feet on the riser's edge).  Once a scheduled foot has been loaded continuously for ``single_support_after`` while another is not, the
stance begins on the loaded feet (:attr:`PhaseEstimator.contacts`; the event's reason ``"single_support"``,
its ``trigger_legs`` the landed legs); a late leg whose foot then stays loaded for the touch-down dwell joins
(:attr:`PhaseEstimator.joined`).  Within the take-off block a foot that bounces off (below ``bounce_fraction``
δ_z for the take-off dwell: in the air, not at the QP's minimum force) while another stays loaded is late
again (:attr:`PhaseEstimator.left`): held as a contact the QP swings it, and stretched past r_atk it ends the
stance while the trunk sinks (docs/guides/results.md, "Measurements behind the docstrings").  The take-off rules
look at the legs on the ground only.
"""

from __future__ import annotations

from collections.abc import Sequence

from ...errors import ParameterError
from .settings import ContactSettings
from .state_machine import ContactEvent, ContactStateMachine
from .takeoff import FeasibilityTakeoff, ForceTakeoff, PhaseInputs, StretchTakeoff, TakeoffRule

__all__ = ["PhaseEstimator"]  # the rules: their module, wbc_modes.control.phase.takeoff (and the package)


class PhaseEstimator:
    """Stance / flight of a gait's leg groups from foot forces and take-off rules (see the module docstring).

    Args:
        groups: Stance groups in schedule order (leg names).
        legs: All legs in the controller's order (the index space of :class:`PhaseInputs`).
        ends: ``"hind"`` / ``"front"`` per leg (for the per-end rule).
        settings: Thresholds, dwells and which rules run.
        initial_group: Index of the group scheduled first.
        g: Gravity [m/s²] (the apex of :func:`flight_too_low`).
    """

    def __init__(
        self,
        groups: Sequence[Sequence[str]],
        legs: Sequence[str],
        ends: Sequence[str],
        settings: ContactSettings,
        initial_group: int = 0,
        g: float = 9.81,
    ) -> None:
        self.legs = tuple(legs)
        self.settings = settings
        self.fsm = ContactStateMachine(
            groups, force_threshold=settings.force_threshold, dwell_time=settings.touchdown_dwell,
            min_stance_time=settings.takeoff_block, touchdown_window=settings.touchdown_window,
            initial_phase="flight", initial_group=initial_group,
        )
        idx = {leg: i for i, leg in enumerate(self.legs)}
        unknown = [leg for g in self.fsm.schedule for leg in g if leg not in idx]
        if unknown:
            raise ParameterError(f"stance groups name legs {unknown} that are not in {self.legs}")
        self._group_idx = [tuple(idx[leg] for leg in g) for g in self.fsm.schedule]
        self._ends = tuple(ends)
        self.per_end = settings.contact_rule == "per_end"
        self._rules: dict[str, TakeoffRule] = {}
        self._contacts_idx: tuple[int, ...] = ()
        self._contacts: tuple[str, ...] = ()
        #: Legs that joined the stance / were late again on this tick (indices).
        self.joined: tuple[int, ...] = ()
        self.left: tuple[int, ...] = ()
        self._loaded_since: dict[int, float] = {}  # flight / late legs: loaded above δ_z since [s]
        self._unloaded_since: dict[int, float] = {}  # legs on the ground: unloaded since [s]
        apex = settings.takeoff_apex_margin
        self.add_rule(ForceTakeoff(settings.force_threshold, settings.takeoff_dwell, self.per_end, apex, g))
        if settings.takeoff_feasibility:
            self.add_rule(FeasibilityTakeoff(settings.takeoff_block))
        if settings.stretch_margin is not None:
            self.add_rule(StretchTakeoff(settings.stretch_margin, apex, g, settings.force_threshold))

    # ------------------------------------------------------------------ rules
    @property
    def rule_names(self) -> tuple[str, ...]:
        """Names of the take-off rules, in evaluation order."""
        return tuple(self._rules)

    def add_rule(self, rule: TakeoffRule) -> None:
        """Add a take-off rule (evaluated after the existing ones); its ``name`` must be new."""
        name = getattr(rule, "name", None)
        if not isinstance(name, str) or not name:
            raise ParameterError(f"a take-off rule needs a non-empty string name, got {name!r}")
        if name in self._rules:
            raise ParameterError(f"a take-off rule named {name!r} exists already; rules: {self.rule_names}")
        self._rules[name] = rule

    def remove_rule(self, name: str) -> TakeoffRule:
        """Remove and return the rule called ``name``."""
        if name not in self._rules:
            raise ParameterError(f"no take-off rule named {name!r}; rules: {self.rule_names}")
        return self._rules.pop(name)

    @property
    def needs_passive(self) -> bool:
        """A rule reads ``passive_margin`` (the controller then computes it in stance)."""
        return any(getattr(r, "needs_passive", False) for r in self._rules.values())

    # ------------------------------------------------------------------ state
    @property
    def in_stance(self) -> bool:
        """The scheduled group is in stance."""
        return self.fsm.in_stance

    @property
    def phase(self) -> str:
        """``"stance"`` or ``"flight"``."""
        return self.fsm.phase

    @property
    def phase_start(self) -> float:
        """Time the current phase began [s] (in stance: the touch-down's)."""
        return self.fsm.t_phase_start

    @property
    def scheduled(self) -> tuple[str, ...]:
        """The stance group scheduled now (in stance: the legs in stance)."""
        return self.fsm.scheduled

    @property
    def scheduled_idx(self) -> tuple[int, ...]:
        """Indices of the scheduled group's legs."""
        return self._group_idx[self.fsm.group_index]

    @property
    def contacts_idx(self) -> tuple[int, ...]:
        """Indices of the legs on the ground in stance (all of the group but the late ones of a single-support
        touch-down); ``()`` in flight."""
        return self._contacts_idx

    @contacts_idx.setter
    def contacts_idx(self, idx: tuple[int, ...]) -> None:
        self._contacts_idx = idx
        self._contacts = tuple(self.legs[i] for i in idx)  # the names, once per change (read every tick)

    @property
    def contacts(self) -> tuple[str, ...]:
        """The legs in stance now (the scheduled group, less its late legs in single support); ``()`` in flight."""
        return self._contacts if self.fsm.in_stance else ()

    @property
    def single_support(self) -> bool:
        """In stance with some of the group's legs still late (``ContactSettings.single_support_after``)."""
        return self.fsm.in_stance and len(self.contacts_idx) < len(self.scheduled_idx)

    def reset(self, t: float = 0.0) -> None:
        """Start in flight with the current group scheduled; clears every rule's state."""
        self.fsm.reset("flight", t, group_index=self.fsm.group_index)
        self.contacts_idx, self.joined = (), ()
        self._loaded_since.clear()
        for r in self._rules.values():
            r.reset()

    def start_stance(self, t: float, group_index: int, contacts: Sequence[int]) -> None:
        """Start in stance of group ``group_index`` at ``t`` with the feet ``contacts`` (indices) on the ground, the
        group's others late (single support); clears every rule's state (a gait switch hands over in stance)."""
        self.reset(t)
        self.fsm.reset("stance", t, group_index=group_index)
        on = tuple(i for i in self.scheduled_idx if i in contacts)
        self.contacts_idx = on if on else self.scheduled_idx

    def update(self, inp: PhaseInputs) -> ContactEvent | None:
        """Advance by one tick; returns the transition, if any."""
        fsm = self.fsm
        self.joined = self.left = ()
        single = self.settings.single_support_after is not None
        if fsm.in_stance:
            t_stance = inp.t - fsm.t_phase_start
            if single:
                fl = self._end_max(inp.fz.tolist()) if self.per_end else inp.fz.tolist()
                if t_stance < self.settings.takeoff_block - 1e-12:
                    self._drop_bounced(inp.t, fl)
                if len(self.contacts_idx) < len(self.scheduled_idx):
                    self._join_late(inp.t, fl)
            stance = self.contacts_idx
            fired = [(name, rule(inp, stance, t_stance)) for name, rule in self._rules.items()]
            ev = None
            for name, legs in fired:
                if legs is not None:
                    ev = fsm.takeoff(inp.t, name, tuple(self.legs[i] for i in legs))
                    break
        else:
            fl = inp.fz.tolist()
            if self.per_end:
                fl = self._end_max(fl)
            ev = fsm.update(inp.t, dict(zip(self.legs, fl)), None)
            if ev is not None:
                self.contacts_idx = self.scheduled_idx
            elif single:
                ev = self._single_support(inp.t, fl)
        if ev is not None:
            self._loaded_since.clear()
            self._unloaded_since.clear()
            if ev.kind == "takeoff":
                self.contacts_idx = ()
            for r in self._rules.values():
                r.reset()
        return ev

    def _end_max(self, fl: list[float]) -> list[float]:
        """Each foot's force replaced by the largest of its end (the per-end rule)."""
        f_end = {e: max(f for f, e2 in zip(fl, self._ends) if e2 == e) for e in ("hind", "front")}
        return [f_end[e] for e in self._ends]

    def _loaded(self, t: float, fl: Sequence[float], legs: Sequence[int]) -> list[int]:
        """Of ``legs``, those loaded above δ_z now (forces ``fl`` [N]); remembers since when each has been
        (continuously)."""
        thr, since = self.settings.force_threshold, self._loaded_since
        out = []
        for i in legs:
            if fl[i] > thr:
                since.setdefault(i, t)
                out.append(i)
            else:
                since.pop(i, None)
        return out

    def _single_support(self, t: float, fl: Sequence[float]) -> ContactEvent | None:
        """Flight: a stance on the landed feet once one has been loaded for ``single_support_after`` while
        another of the group is not (``ContactSettings.single_support_after``)."""
        group = self.scheduled_idx
        loaded = self._loaded(t, fl, group)
        after = self.settings.single_support_after
        if not loaded or len(loaded) == len(group):
            return None
        if max(t - self._loaded_since[i] for i in loaded) < after - 1e-12:  # type: ignore[operator]
            return None
        ev = self.fsm.touchdown(t, "single_support", tuple(self.legs[i] for i in loaded))
        if ev is not None:
            self.contacts_idx = tuple(i for i in group if i in loaded)
        return ev

    def _drop_bounced(self, t: float, fl: Sequence[float]) -> None:
        """Single support, within the take-off block: a foot on the ground that bounced off (below
        ``bounce_fraction`` δ_z for the take-off dwell) while another of the group stays loaded is late again
        (no take-off happens in the block, and the QP must not hold a foot in the air as a contact)."""
        thr, since = self.settings.force_threshold * self.settings.bounce_fraction, self._unloaded_since
        dwell = self.settings.takeoff_dwell
        gone = []
        for i in self.contacts_idx:
            if fl[i] < thr:
                t0 = since.setdefault(i, t)
                if t - t0 >= dwell - 1e-12:
                    gone.append(i)
            else:
                since.pop(i, None)
        if gone and len(gone) < len(self.contacts_idx):
            self.contacts_idx = tuple(i for i in self.contacts_idx if i not in gone)
            self.left = tuple(gone)
            for i in gone:
                since.pop(i, None)
                self._loaded_since.pop(i, None)

    def _join_late(self, t: float, fl: Sequence[float]) -> None:
        """Single support: a late leg whose foot has been loaded for ``touchdown_dwell`` joins the stance."""
        late = [i for i in self.scheduled_idx if i not in self.contacts_idx]
        dwell = self.settings.touchdown_dwell
        joined = tuple(i for i in self._loaded(t, fl, late) if t - self._loaded_since[i] >= dwell - 1e-12)
        if joined:
            self.contacts_idx = tuple(i for i in self.scheduled_idx if i in self.contacts_idx or i in joined)
            self.joined = joined
