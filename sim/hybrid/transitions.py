"""Discrete transitions of the reduced hybrid model (paper §II-C, Fig. 2; Fig. 5 state machine).

Transitions are located as events of :mod:`sim.hybrid.dop853` (the event functions are listed by
:func:`~sim.hybrid.events.event_specs`):

* touch-down of a foot: ``z_foot = z ∓ a sin φ − r_atk cos α_atk`` crosses 0 downwards (Fig. 2); the
  foot is pinned where it touched (foot positions update at every touch-down);
* lift-off of a passive contact leg: its normal force would turn negative (``F_z = 0``), or it stretches
  past ``r_atk`` (the flight controller retracts it);
* take-off from stance: the :class:`~wbc_modes.control.phase.state_machine.ContactStateMachine` rule (a normal force
  below δ_z or a leg longer than r_atk); both stance legs lift together;
* touch-down of the state machine: both normal forces above δ_z for the dwell time (a deadline).

Event thresholds are offset by ``event_bias`` (1e-9 of the unit) so that at a located event the state
machine's strict comparisons see the crossed side.  A leg that lifts off is put at ``p_atk`` at once
(massless); if its foot would then be below the ground (the trunk lower than the nominal take-off height)
the leg stays retracted ("unarmed") until the foot at ``p_atk`` clears the ground ("arm" event).  If its
hip starts descending before that, the flight controller extends the leg along ``α_atk`` only as far as
the ground, and it touches down *short*: length ``ρ = z_hip / cos α_atk < r_atk`` (event
``"foot-touchdown"`` with detail ``"short"``; the energy jumps by ``U_k(α_atk, ρ) − U_k(p_atk)`` there).
A short touch-down with ``ρ < min_short_ratio · r_atk`` is a fall (``"foot_penetration"``).

:class:`TransitionsMixin` is the part of :class:`~sim.hybrid.simulator.HybridSimulator` that applies them at a
located event time (it uses the simulator's state: ``_t``, ``_y``, ``_contact``, ``_armed``, ``_feet``,
``plan``, ``sm``, ``controller``, ``events``, and its ``_eval`` / ``_record_now`` / ``_mode_changed``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from . import kernel
from .events import LEGS, EventSpec, HybridEvent, TouchdownRecord, event_specs

__all__ = ["TransitionsMixin"]

Array = NDArray[np.float64]

_SIGMA = (-1.0, 1.0)  # hind hip at -a along the trunk, front at +a


class TransitionsMixin:
    """Geometry of the airborne legs and the transitions of :class:`~sim.hybrid.simulator.HybridSimulator`."""

    # ------------------------------------------------------------------ geometry and forces
    def _hips(self, y: Array) -> Array:
        a = self.model.params.a
        c, s = math.cos(y[2]), math.sin(y[2])
        return np.array([[y[0] - a * c, y[1] - a * s], [y[0] + a * c, y[1] + a * s]])

    def _p_atk(self) -> Array:
        return self.plan.p_atk

    def _airborne_feet(self, y: Array) -> Array:
        p = self._p_atk()
        hips = self._hips(y)
        al, r = p[0::2], p[1::2]
        return hips + np.stack([r * np.sin(al), -r * np.cos(al)], axis=-1)

    def _phase(self) -> str:
        c = self._contact
        if c[0] and c[1]:
            return "stance" if self.sm.in_stance else "double"
        if c[0]:
            return "single-hind"
        if c[1]:
            return "single-front"
        return "flight"

    # ------------------------------------------------------------------ events
    def _event_specs(self) -> list[EventSpec]:
        sm = self.sm
        return event_specs(
            contact=self._contact, armed=self._armed,
            sm_stance=bool(self._contact.all() and sm.in_stance),
            sm_condition_holds=sm.next_deadline() is not None and sm.phase == "flight",
            z_min=self.z_min, pitch_max=self.pitch_max, force_threshold=sm.force_threshold,
            attack_lengths=(sm.attack_length(LEGS[0]), sm.attack_length(LEGS[1])),
            stretch_margin=sm.stretch_margin, r_atk=float(self.plan.r_atk), event_bias=self.event_bias,
        )

    def _forces_lengths(self, y: Array) -> tuple[dict[str, float], dict[str, float]]:
        out = self._eval(y)
        grf, p = out[kernel.OUT["grf"]], out[kernel.OUT["p"]]
        forces = {leg: float(grf[2 * i + 1]) if self._contact[i] else 0.0 for i, leg in enumerate(LEGS)}
        lengths = {leg: float(p[2 * i + 1]) for i, leg in enumerate(LEGS)}
        return forces, lengths

    def _log_event(self, kind: str, leg: int | None, detail: str) -> None:
        y = self._y
        energy = float(self._eval(y)[kernel.OUT["energy"]])
        self.events.append(
            HybridEvent(self._t, kind, None if leg is None else LEGS[leg], detail, self._phase(), y[:3].copy(),
                        y[3:].copy(), energy)
        )

    def _fall(self, reason: str) -> None:
        self.fell = True
        self.fall_reason = reason
        self._log_event("fall", None, reason)
        self._record_now()

    def _lift(self, i: int) -> None:
        self._contact[i] = False
        self._mode_changed()
        zf = self._airborne_feet(self._y)[i, 1]
        self._armed[i] = bool(zf > 0.0)

    def _hip_vz(self, y: Array, i: int) -> float:
        """Vertical velocity of hip ``i`` [m/s]."""
        return float(y[4] + _SIGMA[i] * self.model.params.a * math.cos(y[2]) * y[5])

    def _touchdown(self, i: int, short: bool) -> None:
        was_flight = not self._contact.any()
        hips = self._hips(self._y)
        if short:
            al = float(self.plan.p_atk[2 * i])
            rho = hips[i, 1] / math.cos(al)
            if hips[i, 1] <= 0.0 or rho < self.min_short_ratio * self.plan.p_atk[2 * i + 1]:
                self._fall(f"foot_penetration: the {LEGS[i]} leg would need length {rho:.4g} m to touch down")
                return
            foot = hips[i] + rho * np.array([math.sin(al), -math.cos(al)])
        else:
            foot = self._airborne_feet(self._y)[i]
        foot[1] = 0.0
        self._feet[i] = foot
        self._contact[i] = True
        self._armed[i] = True
        self._mode_changed()
        self._log_event("foot-touchdown", i, "short" if short else "")
        if was_flight:
            self.touchdowns.append(
                TouchdownRecord(len(self.touchdowns), self._t, self._y[:3].copy(), self._y[3:].copy(),
                                self.events[-1].energy, self.controller.energy_target, LEGS[i])
            )

    def _settle(self) -> None:
        """Apply the transitions that hold at the current instant until nothing changes: short
        touch-downs of unarmed legs whose hip descends, and the state machine."""
        for _ in range(6):
            changed = False
            for i in range(2):
                if self._contact[i]:
                    continue
                zf = float(self._airborne_feet(self._y)[i, 1])
                vz = self._hip_vz(self._y, i)  # the foot of a leg held at p_atk moves with its hip
                if not self._armed[i]:
                    if zf >= 0.0:
                        self._armed[i] = True
                        self._log_event("arm", i, "")
                    elif vz <= 0.0:
                        self._touchdown(i, short=True)
                        if self.fell:
                            return
                        changed = True
                        continue
                if self._armed[i] and zf <= self.touchdown_tol and vz < 0.0:
                    self._touchdown(i, short=False)  # on the ground and descending: touch down now
                    changed = True
            changed |= self._update_sm()
            if not changed:
                return

    def _update_sm(self) -> bool:
        """Feed the state machine the current forces and lengths once; True if it made a transition."""
        self._mode_changed()
        forces, lengths = self._forces_lengths(self._y)
        ev = self.sm.update(self._t, forces, lengths)
        if ev is None:
            return False
        if ev.kind == "touchdown":
            self._log_event("stance", None, ev.reason)
        else:
            for i in range(2):
                if self._contact[i]:
                    self._lift(i)
            if self._pending_plan is not None:
                self.plan, self._pending_plan = self._pending_plan, None
                self.sm.set_attack_length(self.plan.r_atk)
                for i in range(2):
                    self._lift(i)  # re-arm with the new attack configuration
            self._log_event("takeoff", None, ev.reason + ":" + ",".join(ev.trigger_legs))
        return True

    def _apply_due_schedule(self) -> None:
        while self._schedule and self._schedule[0][0] <= self._t + 1e-12:
            _, e = self._schedule.pop(0)
            self.controller.energy_target = e
            self._pending_plan = self.planner.touchdown(e, self.direction)
            self._mode_changed()
            self._log_event("energy-target", None, f"{e:g}")

    def _transition(self, tag: str, ev: EventSpec | None) -> None:
        """Apply the discrete transition that ended a segment at the current time."""
        self._recent = [t for t in self._recent if t > self._t - self.zeno_window] + [self._t]
        if len(self._recent) > self.zeno_events:
            self._fall(f"zeno: too many transitions within {self.zeno_window:.3g} s")
            return
        if tag.startswith("fall:"):
            self._fall(tag[5:])
            return
        leg = None if ev is None or ev.leg < 0 else ev.leg
        if tag in ("foot-touchdown", "short-touchdown") and leg is not None:
            self._touchdown(leg, short=tag == "short-touchdown")
            if self.fell:
                return
        elif tag == "arm" and leg is not None:
            self._armed[leg] = True
            self._log_event("arm", leg, "")
        elif tag.startswith("foot-liftoff") and leg is not None:
            self._lift(leg)
            self._log_event("foot-liftoff", leg, tag.split(":", 1)[1])
        self._apply_due_schedule()
        self._settle()

