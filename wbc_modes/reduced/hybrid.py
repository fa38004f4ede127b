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

Transitions are located as events of ``scipy.integrate.solve_ivp`` (DOP853, tight tolerances):

* touch-down of a foot: ``z_foot = z ∓ a sin φ − r_atk cos α_atk`` crosses 0 downwards (Fig. 2); the
  foot is pinned where it touched (foot positions update at every touch-down);
* lift-off of a passive contact leg: its normal force would turn negative (``F_z = 0``), or it stretches
  past ``r_atk`` (the flight controller retracts it);
* take-off from stance: the :class:`~wbc_modes.control.ContactStateMachine` rule (a normal force below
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

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from .._validate import positive
from ..control.state_machine import ContactStateMachine
from ..errors import ParameterError, SimulationError
from .model import ReducedModel

if TYPE_CHECKING:  # pragma: no cover
    from ..control.mode_controller import ModeController
    from ..planning import GaitPlan, GaitPlanner

__all__ = ["LEGS", "PHASES", "HybridEvent", "HybridHistory", "HybridSimulator", "Instant", "TouchdownRecord"]

Array = NDArray[np.float64]

LEGS = ("hind", "front")
PHASES = ("flight", "single-hind", "single-front", "double", "stance")
_SIGMA = np.array([-1.0, 1.0])  # hind hip at -a along the trunk, front at +a


class HybridEvent(NamedTuple):
    """One discrete transition.

    Attributes:
        t: Time [s].
        kind: ``"foot-touchdown"``, ``"foot-liftoff"``, ``"arm"``, ``"stance"`` (state-machine touch-down),
            ``"takeoff"`` (state-machine take-off), ``"energy-target"``, ``"fall"``.
        leg: ``"hind"``, ``"front"`` or ``None``.
        detail: Reason (e.g. ``"force"``, ``"stretch"``, a fall reason, the new energy).
        phase: Phase after the transition.
        x_b: Trunk configuration (3,).
        xdot_b: Trunk velocity (3,).
        energy: Hybrid energy after the transition [J].
    """

    t: float
    kind: str
    leg: str | None
    detail: str
    phase: str
    x_b: Array
    xdot_b: Array
    energy: float


class TouchdownRecord(NamedTuple):
    """The first foot contact after a flight phase (one per stride).

    Attributes:
        index: Stride number (0, 1, ...).
        t: Time [s].
        x_b: Trunk configuration in the world (3,).
        xdot_b: Trunk velocity (3,).
        energy: Hybrid energy (= flight energy + U_k(p_atk)) [J].
        energy_target: E^d at that time [J].
        leg: The foot that touched first (``"both"`` if simultaneous within 1e-9 s is not resolved: the
            event that fired first is named).
    """

    index: int
    t: float
    x_b: Array
    xdot_b: Array
    energy: float
    energy_target: float
    leg: str


class Instant(NamedTuple):
    """Everything about the simulator at one time.

    Attributes:
        t: Time [s].
        x_b, xdot_b: Trunk state (3,), (3,).
        phase: One of :data:`PHASES`.
        contact: Per leg (hind, front) whether its foot is on the ground (2,).
        feet: Foot positions in the world (2, 2) (airborne feet at the attack configuration).
        p: Leg coordinates [α_h, r_h, α_f, r_f] (4,).
        u_p: Mode-controller input (4,) (zero outside ``"stance"``).
        f_k: Spring forces f_k(p) of both legs (4,) (airborne legs: at p_atk, held by the actuators).
        grf: Ground reaction forces on the robot [F_x,h, F_z,h, F_x,f, F_z,f] (4,) (zero for airborne feet).
        energy: Hybrid energy [J] (module docstring).
        energy_target: E^d [J].
    """

    t: float
    x_b: Array
    xdot_b: Array
    phase: str
    contact: NDArray[np.bool_]
    feet: Array
    p: Array
    u_p: Array
    f_k: Array
    grf: Array
    energy: float
    energy_target: float


@dataclass
class HybridHistory:
    """Recorded histories (one row per recorded instant; events add a row before and after)."""

    t: list[float] = field(default_factory=list)
    state: list[Array] = field(default_factory=list)
    phase: list[str] = field(default_factory=list)
    contact: list[NDArray[np.bool_]] = field(default_factory=list)
    feet: list[Array] = field(default_factory=list)
    u_p: list[Array] = field(default_factory=list)
    f_k: list[Array] = field(default_factory=list)
    grf: list[Array] = field(default_factory=list)
    energy: list[float] = field(default_factory=list)
    energy_target: list[float] = field(default_factory=list)

    def append(self, ins: Instant) -> None:
        self.t.append(ins.t)
        self.state.append(np.concatenate([ins.x_b, ins.xdot_b]))
        self.phase.append(ins.phase)
        self.contact.append(ins.contact.copy())
        self.feet.append(ins.feet.copy())
        self.u_p.append(ins.u_p.copy())
        self.f_k.append(ins.f_k.copy())
        self.grf.append(ins.grf.copy())
        self.energy.append(ins.energy)
        self.energy_target.append(ins.energy_target)

    def arrays(self) -> dict[str, Any]:
        """The histories as numpy arrays (``phase`` as an object array of strings)."""
        return {
            "t": np.asarray(self.t, dtype=float),
            "state": np.asarray(self.state, dtype=float).reshape(-1, 6),
            "phase": np.asarray(self.phase, dtype=object),
            "contact": np.asarray(self.contact, dtype=bool).reshape(-1, 2),
            "feet": np.asarray(self.feet, dtype=float).reshape(-1, 2, 2),
            "u_p": np.asarray(self.u_p, dtype=float).reshape(-1, 4),
            "f_k": np.asarray(self.f_k, dtype=float).reshape(-1, 4),
            "grf": np.asarray(self.grf, dtype=float).reshape(-1, 4),
            "energy": np.asarray(self.energy, dtype=float),
            "energy_target": np.asarray(self.energy_target, dtype=float),
        }


def _leg_terms(q: Array, feet: Array, a: float) -> tuple[Array, Array, Array]:
    """p = h(x_b, feet) (eq. 5), H = ∂h/∂x_b (eq. 6) and J_xp(p) (eq. 8) for one state, in scalar maths.

    The same quantities as :meth:`ReducedModel.h`, :meth:`~ReducedModel.H`, :meth:`~ReducedModel.J_xp`
    (a test checks they agree), about 5x faster for a single state in the integrator's inner loop.
    """
    x, z, phi = float(q[0]), float(q[1]), float(q[2])
    c, s = math.cos(phi), math.sin(phi)
    p = np.empty(4)
    H = np.zeros((4, 3))
    J = np.zeros((4, 4))
    for i, sg in enumerate((-1.0, 1.0)):
        sx = x + sg * a * c - feet[i, 0]
        sz = z + sg * a * s - feet[i, 1]
        r2 = sx * sx + sz * sz
        r = math.sqrt(r2)
        al = -math.atan2(sx, sz)
        dsx, dsz = -sg * a * s, sg * a * c
        da_x, da_z = -sz / r2, sx / r2
        dr_x, dr_z = sx / r, sz / r
        k = 2 * i
        p[k], p[k + 1] = al, r
        H[k, 0], H[k, 1], H[k, 2] = da_x, da_z, da_x * dsx + da_z * dsz
        H[k + 1, 0], H[k + 1, 1], H[k + 1, 2] = dr_x, dr_z, dr_x * dsx + dr_z * dsz
        ca, sa = math.cos(al), math.sin(al)
        J[k, k], J[k, k + 1] = -r * ca, -sa
        J[k + 1, k], J[k + 1, k + 1] = -r * sa, ca
    return p, H, J


def _grf_blocks(J: Array, gen: Array) -> Array:
    """``J_xp^{-T} gen`` for the block-diagonal J_xp (two 2x2 blocks), eq. (8)."""
    out = np.empty(4)
    for k in (0, 2):
        a11, a12, a21, a22 = J[k, k], J[k, k + 1], J[k + 1, k], J[k + 1, k + 1]
        det = a11 * a22 - a12 * a21
        g0, g1 = gen[k], gen[k + 1]
        # solve [[a11, a21], [a12, a22]] F = g  (the transpose of the block)
        out[k] = (a22 * g0 - a21 * g1) / det
        out[k + 1] = (-a12 * g0 + a11 * g1) / det
    return out


class _Ev:
    """A terminal solve_ivp event with a tag."""

    def __init__(self, fn: Callable[[float, Array], float], direction: float, tag: str, leg: int | None = None):
        self.fn = fn
        self.direction = direction
        self.terminal = True
        self.tag = tag
        self.leg = leg

    def __call__(self, t: float, y: Array) -> float:
        return self.fn(t, y)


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
        self._seg_end: tuple[str, _Ev | None] = ("none", None)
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
        p, Hm, J = _leg_terms(q, feet, m.params.a)
        fk = m.spring_forces_p(p)
        u = np.zeros(4)
        stance = bool(self._contact.all() and self.sm.in_stance)
        if stance:
            u = self.controller(q, v, feet, p=p, H=Hm).u_p
        mask = np.repeat(self._contact, 2).astype(float)
        gen = (fk + u) * mask
        if self._contact.any():
            acc = (Hm.T @ gen - m.gravity_force) * self._m_inv
            grf = _grf_blocks(J, gen)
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
    def _events(self) -> list[_Ev]:
        evs: list[_Ev] = [
            _Ev(lambda t, y: y[1] - self.z_min, -1.0, "fall:trunk_low"),
            _Ev(lambda t, y: y[2] - self.pitch_max, 1.0, "fall:pitch"),
            _Ev(lambda t, y: y[2] + self.pitch_max, -1.0, "fall:pitch"),
        ]
        b = self.event_bias
        dz = self.sm.force_threshold
        stance = bool(self._contact.all() and self.sm.in_stance)
        cond_holds = self.sm.next_deadline() is not None and self.sm.phase == "flight"
        for i, leg in enumerate(LEGS):
            if not self._contact[i]:
                zf = functools.partial(self._foot_z, i=i)
                if self._armed[i]:
                    evs.append(_Ev(zf, -1.0, "foot-touchdown", i))
                else:
                    evs.append(_Ev(zf, 1.0, "arm", i))
                    evs.append(_Ev(lambda t, y, i=i: self._hip_vz(y, i), -1.0, "short-touchdown", i))
                continue
            fz = functools.partial(self._normal_force, i=i)
            r = functools.partial(self._leg_length, i=i)
            r_atk = self.sm.attack_length(leg)
            if stance:
                evs.append(_Ev(lambda t, y, fz=fz: fz(t, y) - (dz - b), -1.0, "sm", i))
                if r_atk is not None:
                    lim = r_atk + self.sm.stretch_margin + b
                    evs.append(_Ev(lambda t, y, r=r, lim=lim: r(t, y) - lim, 1.0, "sm", i))
                continue
            evs.append(_Ev(fz, -1.0, "foot-liftoff:force", i))
            lim_p = self.plan.r_atk + b
            evs.append(_Ev(lambda t, y, r=r, lim=lim_p: r(t, y) - lim, 1.0, "foot-liftoff:stretch", i))
            if self._contact.all():
                if cond_holds:
                    evs.append(_Ev(lambda t, y, fz=fz: fz(t, y) - (dz - b), -1.0, "sm", i))
                else:
                    evs.append(_Ev(lambda t, y, fz=fz: fz(t, y) - (dz + b), 1.0, "sm", i))
        return evs

    def _foot_z(self, t: float, y: Array, i: int) -> float:
        return float(self._eval(t, y)["feet"][i, 1])

    def _normal_force(self, t: float, y: Array, i: int) -> float:
        return float(self._eval(t, y)["grf"][2 * i + 1])

    def _leg_length(self, t: float, y: Array, i: int) -> float:
        return float(self._eval(t, y)["p"][2 * i + 1])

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

    def _transition(self, tag: str, ev: _Ev | None) -> None:
        """Apply the discrete transition that ended a segment at the current time."""
        self._recent = [t for t in self._recent if t > self._t - self.zeno_window] + [self._t]
        if len(self._recent) > self.zeno_events:
            self._fall(f"zeno: too many transitions within {self.zeno_window:.3g} s")
            return
        if tag.startswith("fall:"):
            self._fall(tag[5:])
            return
        leg = None if ev is None else ev.leg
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
        evs = self._events()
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
            self._seg_end = (evs[k].tag, evs[k])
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
        out, start = [], None
        for e in self.events:
            if e.kind == "stance":
                start = e.t
            elif e.kind == "takeoff" and start is not None:
                out.append((start, e.t))
                start = None
        return out

    def stride_metrics(self) -> list[dict[str, float]]:
        """Per stride (touch-down k): time, energy error, pitch and the ratio max ‖u_p‖ / ‖f_k‖ of the stance
        that follows (NaN if it has not ended)."""
        H = self.history.arrays()
        t = H["t"]
        stance_int = self.stances()
        out = []
        for td in self.touchdowns:
            nxt = [s for s in stance_int if s[0] >= td.t - 1e-12]
            ratio = float("nan")
            if nxt:
                s0, s1 = nxt[0]
                sel = (t > s0 + 1e-12) & (t < s1 - 1e-12) & (H["phase"] == "stance")
                if np.any(sel):
                    ratio = float(
                        np.max(np.linalg.norm(H["u_p"][sel], axis=1) / np.linalg.norm(H["f_k"][sel], axis=1))
                    )
            out.append(
                {
                    "t": td.t,
                    "energy": td.energy,
                    "energy_target": td.energy_target,
                    "energy_error_rel": abs(td.energy - td.energy_target) / td.energy_target,
                    "pitch": float(td.x_b[2]),
                    "x": float(td.x_b[0]),
                    "u_p_to_spring_ratio": ratio,
                }
            )
        return out
