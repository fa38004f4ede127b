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

The continuous dynamics run compiled (:mod:`sim.hybrid.kernel`: eqs. 5–9 and the mode controller of
eqs. 16–18 on plain floats) and are integrated by :mod:`sim.hybrid.dop853`, scipy's ``solve_ivp`` DOP853
with dense output and terminal events re-done on preallocated arrays (rtol 1e-10, atol 1e-11 by default),
one segment ahead at a time; the discrete transitions are in :mod:`sim.hybrid.transitions`.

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

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wbc_modes._validate import positive
from wbc_modes.control.phase.state_machine import ContactStateMachine
from wbc_modes.errors import ParameterError, SimulationError
from wbc_modes.reduced.model import ReducedModel

from . import dop853, kernel
from . import history as _hist
from .events import LEGS, PHASES, EventSpec, HybridEvent, TouchdownRecord
from .history import ROW, HybridHistory, Instant
from .transitions import TransitionsMixin

if TYPE_CHECKING:  # pragma: no cover
    from wbc_modes.control.mode_controller import ModeController
    from wbc_modes.planning import GaitPlan, GaitPlanner

__all__ = ["HybridSimulator"]

Array = NDArray[np.float64]

class HybridSimulator(TransitionsMixin):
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
        self._seg = False  # a segment (possibly of zero length) is integrated ahead, its end not yet applied
        self._seg_n = 0
        self._seg_t1 = 0.0
        self._seg_y1 = np.zeros(6)
        self._seg_end: tuple[str, EventSpec | None] = ("none", None)
        self._recent: list[float] = []
        self._started = False
        # compiled dynamics and controller (kernel.py): parameters + mode, output and step buffers
        self._par = kernel.pack(model, controller)
        mismatch = kernel.controller_mismatch(model, controller, self._par)
        if not mismatch < 1e-9:
            raise SimulationError(
                f"the compiled mode controller (sim/hybrid/kernel.py) disagrees with {type(controller).__name__} "
                f"by {mismatch:.3g} (relative): eqs. (16)-(18) changed in one of them"
            )
        self._dirty = True
        self._out = np.empty(kernel.N_OUT)
        self._scratch = np.empty(ROW)
        self._count = np.zeros(1, dtype=np.int64)
        self._alloc(512)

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
        self._mode_changed()
        self._started = True
        self._seg = False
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
        if self._seg and float(t) < self._seg_t1:
            self._truncate()

    def set_energy_target(self, energy: float) -> None:
        """Switch E^d now (see :meth:`schedule_energy`)."""
        self.schedule_energy(self._t, energy)
        self._apply_due_schedule()

    @property
    def n_rhs(self) -> int:
        """Right-hand-side evaluations so far (integration steps, event location, records)."""
        return int(self._count[0])

    def _alloc(self, cap: int) -> None:
        """Step buffers of a segment for ``cap`` steps (dop853.py)."""
        self._ts = np.empty(cap + 1)
        self._Y = np.empty((cap + 1, 6))
        self._F = np.empty((cap, 7, 6))
        self._Hd = np.empty(cap)

    def _sync(self) -> np.ndarray:
        """The kernel's parameters with the current discrete mode written in."""
        if self._dirty:
            kernel.set_mode(self._par, self._contact, bool(self._contact.all() and self.sm.in_stance), self._feet,
                            self.plan.p_atk, float(self.controller.energy_target))
            self._dirty = False
        return self._par

    def _eval(self, y: Array) -> Array:
        """:func:`kernel.evaluate` at ``y`` in the current mode (a view of the shared output vector)."""
        self._dirty = True  # the mode may have changed since the last call (transitions are rare)
        kernel.evaluate(np.ascontiguousarray(y, dtype=float), self._sync(), self._out)
        self._count[0] += 1
        return self._out

    def _row_now(self) -> Array:
        """The history row at the current time (the last recorded one if it is current)."""
        last = self.history.last_row() if self.record else None
        if last is not None and self._row_valid:
            return last
        row = self._scratch
        kernel.record(self._t, self._y, self._sync(), PHASES.index(self._phase()), float(self.controller.energy_target),
                      row)
        return row

    def row(self) -> Array:
        """A copy of the current history row (columns :data:`~sim.hybrid.history.COLUMNS`).

        The cheap form of :meth:`instant` for per-frame consumers: one copy, whose slices are views.
        """
        return self._row_now().copy()

    def instant(self) -> Instant:
        """The simulator's values at the current time."""
        r = self._row_now()
        return Instant(
            t=self._t,
            x_b=r[1:4].copy(),
            xdot_b=r[4:7].copy(),
            phase=PHASES[int(r[31])],
            contact=r[32:34] > 0.5,
            feet=r[10:14].reshape(2, 2).copy(),
            p=r[14:18].copy(),
            u_p=r[22:26].copy(),
            f_k=r[18:22].copy(),
            grf=r[26:30].copy(),
            energy=float(r[30]),
            energy_target=float(r[34]),
        )

    def _record_now(self) -> None:
        if self.record:
            row = self.history.next_row()
            kernel.record(self._t, self._y, self._sync(), PHASES.index(self._phase()),
                          float(self.controller.energy_target), row)
            self._row_valid = True

    def _mode_changed(self) -> None:
        """The discrete mode or the state changed outside a segment: re-sync the kernel, re-record."""
        self._dirty = True
        self._row_valid = False

    def _truncate(self) -> None:
        """Drop the look-ahead beyond the current time (an input changed)."""
        self._seg = False

    def _new_segment(self) -> None:
        """Integrate ahead from the current time to the next event, deadline, schedule entry or horizon."""
        t0 = self._t
        t1 = t0 + self.horizon
        deadline = self.sm.next_deadline()
        end_tag = "horizon"
        if deadline is not None and deadline < t1:
            t1, end_tag = max(deadline, t0), "deadline"
        if self._schedule and self._schedule[0][0] < t1:
            t1, end_tag = max(self._schedule[0][0], t0), "schedule"
        specs = self._event_specs()
        if t1 <= t0:
            self._seg, self._seg_n, self._seg_t1, self._seg_end = True, 0, t0, (end_tag, None)
            self._seg_y1 = self._y.copy()
            return
        self._dirty = True
        par = self._sync()
        ev_q = np.array([e.quantity for e in specs], dtype=np.int64)
        ev_leg = np.array([e.leg for e in specs], dtype=np.int64)
        ev_off = np.array([e.offset for e in specs], dtype=float)
        ev_dir = np.array([e.direction for e in specs], dtype=float)
        while True:
            status, n, k = dop853.integrate(t0, t1, self._y, par, ev_q, ev_leg, ev_off, ev_dir, self.rtol, self.atol,
                                            self.max_step, self._ts, self._Y, self._F, self._Hd, self._count)
            if status != dop853.FULL:
                break
            self._alloc(2 * len(self._Hd))  # start the segment again with room for twice the steps
        if status == dop853.FAILED:
            raise SimulationError(f"integration failed at t = {self._ts[n]:.6g} s: the step size became too small")
        self._seg_n = n
        self._seg_t1 = float(self._ts[n])
        self._seg_y1 = self._Y[n].copy()
        self._seg_end = (specs[k].tag, specs[k]) if status == dop853.TERMINATED else (end_tag, None)
        self._seg = True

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
        return self._eval(self._y)[kernel.OUT["feet"]].reshape(2, 2).copy()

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
            if not self._seg:
                self._new_segment()
            if self._seg_t1 <= t:
                self._t = self._seg_t1
                self._y = self._seg_y1.copy()
                self._row_valid = False
                tag, ev = self._seg_end
                self._seg = False
                if tag == "horizon":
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
                dop853.sample(t, self._ts, self._Y, self._F, self._Hd, self._seg_n, self._y)
                self._row_valid = False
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
