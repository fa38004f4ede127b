"""Closed-loop hybrid simulator of the reduced-order model (paper §II-C, Fig. 2, §V).

Phases (``phase`` strings) and their dynamics, on massless legs:

* ``"flight"`` — no foot on the ground: ballistic, eq. (9); both legs held at the attack configuration
  ``p_atk`` (angles measured from the vertical, so the feet are at ``hip + r_atk (sin α_atk, −cos α_atk)``).
* ``"single-hind"`` / ``"single-front"`` — one foot pinned on the ground: the trunk rides on one passive
  elastic leg, ``M_b ẍ_b + g = H_i^T f_k,i`` (the airborne massless leg transmits nothing); the
  under-actuated phase the nominal gait avoids.
* ``"double"`` — both feet pinned, the state machine has not yet declared touch-down (dwell time): eq. (7)
  with passive legs, ``u_p = 0``.
* ``"stance"`` — both feet pinned and the mode controller active: eq. (7) with ``u_p`` of eqs. (16)–(18).

Transitions are located as events of ``scipy.integrate.solve_ivp`` (DOP853, tight tolerances;
the event functions are listed by :func:`~sim.hybrid.events.event_specs`):

* touch-down of a foot: ``z_foot = z ∓ a sin φ − r_atk cos α_atk`` crosses 0 downwards (Fig. 2); the
  foot is pinned where it touched (foot positions update at every touch-down);
* lift-off of a passive contact leg: its normal force would turn negative (``F_z = 0``), or it stretches
  past ``r_atk`` (the flight controller retracts it);
* take-off from stance: the :class:`~wbc_modes.control.state_machine.ContactStateMachine` rule (a normal force below
  δ_z or a leg longer than r_atk); both stance legs lift together;
* touch-down of the state machine: both normal forces above δ_z for the dwell time (a deadline).

Event thresholds are offset by ``event_bias`` (1e-9 of the unit) so that at a located event the state
machine's strict comparisons see the crossed side.  A leg that lifts off is put at ``p_atk`` at once
(massless); if its foot would then be below the ground (the trunk lower than the nominal take-off height)
the leg stays retracted ("unarmed") until the foot at ``p_atk`` clears the ground ("arm" event).  If its
hip starts descending before that, the flight controller extends the leg along ``α_atk`` only as far as
the ground, and it touches down *short*: length ``ρ = z_hip / cos α_atk < r_atk`` (event
``"foot-touchdown"`` with detail ``"short"``; the energy jumps by ``U_k(α_atk, ρ) − U_k(p_atk)`` there).
A short touch-down with ``ρ < min_short_ratio · r_atk`` is a fall (``"foot_penetration"``).

Energy bookkeeping.  The recorded energy is ``½ ẋ_b^T M_b ẋ_b + m g z + U_k(p)`` with ``p`` the legs'
actual configuration: ``h(x_b)`` for a leg on the ground, ``p_atk`` for a leg in the air — i.e. the spring
energy of the held attack configuration *is* counted in flight.  It equals E_st (eq. 18) in stance and
is continuous across every touch-down (the leg lands at exactly ``p_atk``); it jumps at a lift-off by
``U_k(p_atk) − U_k(p_liftoff)`` (the massless legs are re-set by their actuators), which is zero on the
nominal gait by symmetry.  The energy at a touch-down is therefore the flight energy plus ``U_k(p_atk)``:
the value the mode controller starts the stance with.

Falls never raise: trunk CoM below ``z_min``, ``|φ| > pitch_max``, a short touch-down shorter than
``min_short_ratio · r_atk`` (a foot that cannot be placed without penetrating), or more than ``zeno_events``
transitions within ``zeno_window`` set ``fell`` / ``fall_reason`` and stop the run.
"""

from __future__ import annotations

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from wbc_modes.control.state_machine import ContactStateMachine
from wbc_modes.errors import ParameterError, SimulationError
from wbc_modes.reduced.model import ReducedModel

from . import history as _hist
from .dynamics import grf_blocks, leg_terms
from .events import LEGS, PHASES, EventSpec, HybridEvent, Quantity, TouchdownRecord, event_specs
from .history import HybridHistory, Instant

if TYPE_CHECKING:  # pragma: no cover
    from wbc_modes.control.mode_controller import ModeController
    from wbc_modes.planning import GaitPlan, GaitPlanner

__all__ = ["HybridSimulator"]

Array = NDArray[np.float64]

_SIGMA = (-1.0, 1.0)  # hind hip at -a along the trunk, front at +a


def positive(value: object, name: str, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (>= 0 with ``allow_zero``), else :class:`ParameterError`."""
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        raise ParameterError(f"{name} must be finite and {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return v


class HybridSimulator:
    """Event-located simulation of the closed-loop reduced model (module docstring).

    Args:
        model: The reduced model.
        planner: Gait planner (attack configuration for each E^d, eq. 15).
        controller: Mode controller (eqs. 16–18); its ``energy_target`` is driven by the simulator.
        energy_target: Initial E^d [J].
        direction: +1 (towards +x) or -1.
        force_threshold: δ_z of the state machine [N].
        dwell_time: Dwell of the state machine's touch-down [s].
        state_machine: A ready :class:`ContactStateMachine` with schedule ``[("hind", "front")]``
            (overrides ``force_threshold`` / ``dwell_time``).
        z_min: Fall if the CoM height drops below this [m].
        pitch_max: Fall if ``|φ|`` exceeds this [rad].
        min_short_ratio: Fall if a short touch-down (module docstring) needs a leg shorter than this
            fraction of r_atk (0 < ratio < 1).
        zeno_events: Fall ("zeno") after this many transitions within ``zeno_window`` [s].
        zeno_window: See ``zeno_events`` [s].
        rtol: Relative tolerance of the integration.
        atol: Absolute tolerance of the integration.
        horizon: Longest segment integrated ahead of the requested time [s] (events end segments early).
        max_step: Largest integration step [s]; events are sought between steps, so this bounds the
            duration of a sign excursion of an event function that could be missed (ballistic flight
            would otherwise be crossed in one step).
        touchdown_tol: An armed foot this close to the ground [m] and descending at a transition touches
            down at once (an event function that starts at its root would not be seen).
        event_bias: Offset of the state-machine thresholds in the event functions (N for forces, m for
            lengths, relative to the unit), so the located side is unambiguous.

    Raises:
        ParameterError: a bad threshold or tolerance.
        PlanningError: no gait for ``energy_target`` / ``direction``.
    """

    def __init__(
        self,
        model: ReducedModel,
        planner: GaitPlanner,
        controller: ModeController,
        energy_target: float,
        direction: int = 1,
        *,
        force_threshold: float = 1.0,
        dwell_time: float = 0.002,
        state_machine: ContactStateMachine | None = None,
        z_min: float = 0.06,
        pitch_max: float = 0.7,
        min_short_ratio: float = 0.6,
        zeno_events: int = 40,
        zeno_window: float = 1e-3,
        rtol: float = 1e-10,
        atol: float = 1e-11,
        horizon: float = 0.25,
        max_step: float = 5e-3,
        touchdown_tol: float = 1e-12,
        event_bias: float = 1e-9,
    ) -> None:
        if direction not in (1, -1) or isinstance(direction, bool):
            raise ParameterError(f"direction must be +1 or -1, got {direction!r}")
        self.model = model
        self.planner = planner
        self.controller = controller
        self.direction = int(direction)
        self.z_min = positive(z_min, "z_min")
        self.pitch_max = positive(pitch_max, "pitch_max")
        self.min_short_ratio = positive(min_short_ratio, "min_short_ratio")
        if self.min_short_ratio >= 1.0:
            raise ParameterError(f"min_short_ratio must be in (0, 1), got {min_short_ratio!r}")
        if int(zeno_events) != zeno_events or zeno_events < 2:
            raise ParameterError(f"zeno_events must be an integer >= 2, got {zeno_events!r}")
        self.zeno_events = int(zeno_events)
        self.zeno_window = positive(zeno_window, "zeno_window")
        self.rtol = positive(rtol, "rtol")
        self.atol = positive(atol, "atol")
        self.horizon = positive(horizon, "horizon")
        self.max_step = positive(max_step, "max_step")
        self.event_bias = positive(event_bias, "event_bias", allow_zero=True)
        self.touchdown_tol = positive(touchdown_tol, "touchdown_tol", allow_zero=True)
        if state_machine is None:
            state_machine = ContactStateMachine(
                [LEGS], force_threshold=force_threshold, dwell_time=dwell_time, initial_phase="flight"
            )
        if set(state_machine.scheduled) != set(LEGS) or len(state_machine.schedule) != 1:
            raise ParameterError(f"state_machine must schedule the single group {LEGS}, got {state_machine.schedule}")
        self.sm = state_machine
        self.plan: GaitPlan = planner.touchdown(energy_target, self.direction)
        self._pending_plan: GaitPlan | None = None
        self.controller.energy_target = float(energy_target)
        self.sm.set_attack_length(self.plan.r_atk)
        self._schedule: list[tuple[float, float]] = []
        self.fell = False
        self.fall_reason: str | None = None
        self.events: list[HybridEvent] = []
        self.touchdowns: list[TouchdownRecord] = []
        self.history = HybridHistory()
        self.record = True
        self._t = 0.0
        self._y = np.zeros(6)
        self._contact = np.array([False, False])
        self._armed = np.array([True, True])
        self._feet = model.default_feet.copy()
        self._seg: Any = None
        self._seg_t1 = 0.0
        self._seg_end: tuple[str, EventSpec | None] = ("none", None)
        self._cache_key: bytes | None = None
        self._cache_val: dict[str, Any] = {}
        self._recent: list[float] = []
        self.n_rhs = 0
        self._started = False
        self._m_inv = np.diag(model.M_b_inv).copy()

    # ------------------------------------------------------------------ set-up
    def reset(
        self,
        x_b: ArrayLike,
        xdot_b: ArrayLike,
        *,
        t0: float = 0.0,
        start: str = "stance",
        feet: ArrayLike | None = None,
    ) -> None:
        """Set the initial state.

        Args:
            x_b, xdot_b: Trunk state at ``t0`` in the world.
            t0: Initial time [s].
            start: ``"stance"`` — standing in double support on ``feet`` (default: ``(x(0) ∓ a, 0)``)
                with the mode controller active from ``t0``; ``"double"`` — the same with passive legs
                until the state machine's touch-down; ``"flight"`` — airborne, legs at ``p_atk``.
            feet: Foot positions for the contact starts (2, 2).

        Raises:
            ParameterError: bad shapes, unknown start, or a flight start with a foot under the ground.
        """
        q = np.asarray(x_b, dtype=float)
        v = np.asarray(xdot_b, dtype=float)
        if q.shape != (3,) or v.shape != (3,) or not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise ParameterError(f"x_b and xdot_b must be finite (3,) arrays, got {q!r}, {v!r}")
        if start not in ("stance", "double", "flight"):
            raise ParameterError(f"start must be 'stance', 'double' or 'flight', got {start!r}")
        self._t = float(t0)
        self._y = np.concatenate([q, v])
        self.fell, self.fall_reason = False, None
        self.events, self.touchdowns, self.history = [], [], HybridHistory()
        self._recent = []
        if start == "flight":
            self._contact[:] = False
            zf = self._airborne_feet(self._y)[:, 1]
            if np.any(zf < 0.0):
                raise ParameterError(f"flight start with a foot at p_atk under the ground (z_foot = {zf.tolist()})")
            self._armed[:] = True
            self.sm.reset("flight", self._t)
        else:
            f = (
                np.array([[q[0] - self.model.params.a, 0.0], [q[0] + self.model.params.a, 0.0]])
                if feet is None
                else np.asarray(feet, dtype=float)
            )
            if f.shape != (2, 2):
                raise ParameterError(f"feet must be (2, 2), got {f.shape}")
            self._feet = f.copy()
            self._contact[:] = True
            self.sm.reset("stance" if start == "stance" else "flight", self._t)
        self._cache_key = None
        self._started = True
        self._seg = None
        self._record_now()
        reason = self._fall_now()
        if reason is not None:
            self._fall(reason)

    def _fall_now(self) -> str | None:
        """A fall condition that already holds (the events only see crossings)."""
        y = self._y
        if y[1] < self.z_min:
            return "trunk_low"
        if abs(y[2]) > self.pitch_max:
            return "pitch"
        return None

    def schedule_energy(self, t: float, energy: float) -> None:
        """Switch E^d to ``energy`` [J] at time ``t`` [s]: the stance controller at once, the attack
        configuration (and the state machine's r_atk) at the next take-off."""
        plan = self.planner.touchdown(energy, self.direction)  # validates now
        del plan
        self._schedule.append((float(t), float(energy)))
        self._schedule.sort()
        if self._seg is not None and float(t) < self._seg_t1:
            self._truncate()

    def set_energy_target(self, energy: float) -> None:
        """Switch E^d now (see :meth:`schedule_energy`)."""
        self.schedule_energy(self._t, energy)
        self._apply_due_schedule()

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

    def _eval(self, t: float, y: Array) -> dict[str, Any]:
        key = y.tobytes() + np.float64(t).tobytes()
        if key == self._cache_key:
            return self._cache_val
        m = self.model
        q, v = y[:3], y[3:]
        feet = np.where(self._contact[:, None], self._feet, self._airborne_feet(y))
        p, Hm, J = leg_terms(q, feet, m.params.a)
        fk = m.spring_forces_p(p)
        u = np.zeros(4)
        stance = bool(self._contact.all() and self.sm.in_stance)
        if stance:
            u = self.controller(q, v, feet, p=p, H=Hm).u_p
        mask = np.repeat(self._contact, 2).astype(float)
        gen = (fk + u) * mask
        if self._contact.any():
            acc = (Hm.T @ gen - m.gravity_force) * self._m_inv
            grf = grf_blocks(J, gen)
        else:
            acc = m.accel_flight()
            grf = np.zeros(4)
        out = {"acc": acc, "feet": feet, "p": p, "fk": fk, "u": u, "grf": grf}
        self._cache_key, self._cache_val = key, out
        self.n_rhs += 1
        return out

    def _rhs(self, t: float, y: Array) -> Array:
        return np.concatenate([y[3:], self._eval(t, y)["acc"]])

    def _energy(self, y: Array, feet: Array) -> float:
        return float(self.model.energy(y[:3], y[3:], feet))

    def instant(self) -> Instant:
        """The simulator's values at the current time."""
        y = self._y
        ev = self._eval(self._t, y)
        return Instant(
            t=self._t,
            x_b=y[:3].copy(),
            xdot_b=y[3:].copy(),
            phase=self._phase(),
            contact=self._contact.copy(),
            feet=ev["feet"].copy(),
            p=ev["p"].copy(),
            u_p=ev["u"].copy(),
            f_k=ev["fk"].copy(),
            grf=ev["grf"].copy(),
            energy=self._energy(y, ev["feet"]),
            energy_target=self.controller.energy_target,
        )

    def _record_now(self) -> None:
        if self.record:
            self.history.append(self.instant())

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

    def _event_value(self, spec: EventSpec, y: Array) -> float:
        """``quantity(y) - offset`` of one event (:class:`~sim.hybrid.events.Quantity`)."""
        q, i = spec.quantity, spec.leg
        if q == Quantity.TRUNK_Z:
            v = float(y[1])
        elif q == Quantity.PITCH:
            v = float(y[2])
        elif q == Quantity.HIP_VZ:
            v = self._hip_vz(y, i)
        else:
            ev = self._eval(0.0, y)
            if q == Quantity.FOOT_Z:
                v = float(ev["feet"][i, 1])
            elif q == Quantity.NORMAL_FORCE:
                v = float(ev["grf"][2 * i + 1])
            else:
                v = float(ev["p"][2 * i + 1])
        return v - spec.offset

    def _forces_lengths(self, t: float, y: Array) -> tuple[dict[str, float], dict[str, float]]:
        ev = self._eval(t, y)
        forces = {leg: float(ev["grf"][2 * i + 1]) if self._contact[i] else 0.0 for i, leg in enumerate(LEGS)}
        lengths = {leg: float(ev["p"][2 * i + 1]) for i, leg in enumerate(LEGS)}
        return forces, lengths

    def _log_event(self, kind: str, leg: int | None, detail: str) -> None:
        y = self._y
        self._cache_key = None
        ev = self._eval(self._t, y)
        self.events.append(
            HybridEvent(self._t, kind, None if leg is None else LEGS[leg], detail, self._phase(), y[:3].copy(),
                        y[3:].copy(), self._energy(y, ev["feet"]))
        )

    def _fall(self, reason: str) -> None:
        self.fell = True
        self.fall_reason = reason
        self._log_event("fall", None, reason)
        self._record_now()

    def _lift(self, i: int) -> None:
        self._contact[i] = False
        self._cache_key = None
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
        self._cache_key = None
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
        self._cache_key = None
        forces, lengths = self._forces_lengths(self._t, self._y)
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
            self._cache_key = None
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

    def _truncate(self) -> None:
        """Drop the look-ahead beyond the current time (an input changed)."""
        self._seg = None

    def _new_segment(self) -> None:
        t0 = self._t
        t1 = t0 + self.horizon
        deadline = self.sm.next_deadline()
        end_tag = "horizon"
        if deadline is not None and deadline < t1:
            t1, end_tag = max(deadline, t0), "deadline"
        if self._schedule and self._schedule[0][0] < t1:
            t1, end_tag = max(self._schedule[0][0], t0), "schedule"
        specs = self._event_specs()
        evs = []
        for spec in specs:
            fn = lambda t, y, spec=spec: self._event_value(spec, y)  # noqa: E731
            fn.terminal, fn.direction = True, spec.direction  # type: ignore[attr-defined]
            evs.append(fn)
        if t1 <= t0:
            self._seg, self._seg_t1, self._seg_end = None, t0, (end_tag, None)
            return
        sol = solve_ivp(
            self._rhs, (t0, t1), self._y, method="DOP853", rtol=self.rtol, atol=self.atol, events=evs,
            dense_output=True, max_step=self.max_step,
        )
        if sol.status == -1:
            raise SimulationError(f"integration failed at t = {sol.t[-1]:.6g} s: {sol.message}")
        if sol.status == 1:
            k = next(i for i, te in enumerate(sol.t_events) if len(te))
            self._seg_end = (specs[k].tag, specs[k])
            self._seg_t1 = float(sol.t_events[k][0])
            self._seg_y1 = np.asarray(sol.y_events[k][0], dtype=float)
        else:
            self._seg_end = (end_tag, None)
            self._seg_t1 = float(sol.t[-1])
            self._seg_y1 = sol.y[:, -1].copy()
        self._seg = sol.sol

    # ------------------------------------------------------------------ public stepping
    @property
    def t(self) -> float:
        """Current time [s]."""
        return self._t

    @property
    def phase(self) -> str:
        """Current phase (one of :data:`PHASES`)."""
        return self._phase()

    @property
    def state(self) -> Array:
        """Current state [x, z, φ, ẋ, ż, φ̇] (6,)."""
        return self._y.copy()

    @property
    def feet(self) -> Array:
        """Current foot positions (2, 2) (airborne feet at the attack configuration)."""
        return self._eval(self._t, self._y)["feet"].copy()

    def advance_to(self, t: float) -> bool:
        """Integrate up to time ``t`` [s], applying every transition on the way.

        Returns:
            ``False`` if the robot has fallen (the time stops at the fall), else ``True``.
        """
        if not self._started:
            raise SimulationError("call reset() before advance_to()")
        t = float(t)
        guard = 0
        while not self.fell and self._t < t:
            if self._seg is None:
                self._new_segment()
            if self._seg_t1 <= t:
                self._t = self._seg_t1
                self._y = self._seg_y1.copy() if self._seg is not None else self._y
                self._cache_key = None
                tag, ev = self._seg_end
                self._seg = None
                if tag in ("horizon",):
                    continue
                self._record_now()
                self._transition(tag, ev)
                if not self.fell:
                    self._record_now()
                guard += 1
                if guard > 100000:  # pragma: no cover
                    raise SimulationError("hybrid simulator made no progress")
            else:
                self._t = t
                self._y = np.asarray(self._seg(t), dtype=float)
                self._cache_key = None
        if not self.fell:
            self._record_now()
        return not self.fell

    def run(self, duration: float, record_dt: float = 2e-3) -> bool:
        """Advance by ``duration`` [s] in steps of ``record_dt`` (one history row each); ``False`` on a fall."""
        d = positive(duration, "duration")
        dt = positive(record_dt, "record_dt")
        t_end = self._t + d
        n = math.ceil(d / dt - 1e-9)
        t0 = self._t
        for k in range(1, n + 1):
            if not self.advance_to(min(t0 + k * dt, t_end)):
                return False
        return True

    # ------------------------------------------------------------------ analysis
    def stances(self) -> list[tuple[float, float]]:
        """``(t_start, t_end)`` of every mode-controlled stance (state-machine touch-down to take-off)."""
        return _hist.stances(self.events)

    def stride_metrics(self) -> list[dict[str, float]]:
        """Per stride (touch-down k): time, energy error, pitch and the ratio max ‖u_p‖ / ‖f_k‖ of the stance
        that follows (NaN if it has not ended)."""
        return _hist.stride_metrics(self.history, self.events, self.touchdowns)
