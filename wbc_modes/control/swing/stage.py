"""The swing stage of one tick: eq. (19)'s schedule, the reflexes, the planned paths and the torques, in one place.

::

    TickState, phase ─► reflexes (by name)  margin, lifts, holds, free lift, searched attack lengths
                     ─► FlightController   eq. (19)'s targets (retract / sweep / attack), ground-following
                     ─► PlannedSwing       legs on a path planned with the springs (eq. 19''), capped to the ground
                     ─► SwingTorques       τ (eq. 19 / 19''), observer, limits, zero on the stance legs
                     ─► SwingResult

The stage also keeps the swing schedule in step with the phase estimator (:meth:`SwingStage.event`,
:meth:`SwingStage.regroup`) and is re-configured at every energy (:meth:`SwingStage.apply`).  The whole-body
controller holds one and hands it what the phase and the plan say (:class:`SwingInputs`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...errors import ParameterError
from ...robot.kinematics import leg_ik, leg_polar_scalar
from .eq19 import FlightController
from .reflexes import ReflexContext, ReflexInputs, ReflexSettings, SwingAdjustment, SwingReflex, build_reflex
from .sensing import time_to_touchdown
from .settings import SwingSettings
from .torques import SwingTorques

if TYPE_CHECKING:  # pragma: no cover
    from ..estimation.ground import GroundEstimate
    from ..tick import TickState
    from .follower import PlannedSwing, SolvedPath

__all__ = ["SwingInputs", "SwingResult", "SwingStage"]

Array = NDArray[np.float64]


class SwingInputs(NamedTuple):
    """What the swing stage takes from the phase and the plan in one tick.

    Attributes:
        stance: The legs on the ground (names; the group less its late legs in single support).
        flying: The scheduled group (or some of it) is landing: flight, or single support.
        scheduled: Indices of the legs scheduled to touch down.
        p_atk: The plan's attack configuration [α_h, r_h, α_f, r_f] (eq. 15).
        z_touchdown: The trunk's planned touch-down height over the feet [m] (eq. 15, plus ρ).
        stance_age: Time since the stance group touched down [s] (``inf`` in flight).
        stance_time: The plan's stance time t_st [s] (eq. 15).
        flight_time: The plan's flight time t_fl [s] (eq. 15).
    """

    stance: tuple[str, ...]
    flying: bool
    scheduled: tuple[int, ...]
    p_atk: Array
    z_touchdown: float
    stance_age: float = math.inf
    stance_time: float = math.inf
    flight_time: float = 0.0


class SwingResult(NamedTuple):
    """The swing stage's output.

    Attributes:
        q_des: The swing targets in the robot's joint angles (8,) [rad] (stance legs: their angles).
        tau: The swing torques (8,) [N m] (zero on the stance legs).
        on_path: The legs on a planned path this tick (indices).
    """

    q_des: Array
    tau: Array
    on_path: tuple[int, ...]


class SwingStage:
    """The swing legs of one tick (see the module docstring).

    Args:
        flight: Eq. (19)'s target schedule and PD.
        torques: Eq. (19)'s torque stage.
        planned: The legs on planned paths.
        ground: The ground estimate (the clearances are measured from it; read only).
        reflexes: The reflexes' settings, in the order they act.
        hips: Each hip in the trunk frame (4, 2) [m].
        jsign: Joint signs between the robot's joints and the swing kinematics' (8,).
        foot_radius: ρ [m].
        leg_inertia: The swing leg's inertia I_leg [kg m²] (the PD's natural frequency sqrt(K_p / I_leg)).
        force_threshold: δ_z [N].
        direction: Direction of travel (±1).
        gait: ``"trot"`` or ``"pronk"`` (the pronk's legs sweep short until the extension rule fires).
        g: Gravity [m/s²].
    """

    def __init__(self, flight: FlightController, torques: SwingTorques, planned: PlannedSwing,
                 ground: GroundEstimate, reflexes: Iterable[ReflexSettings], hips: Array, jsign: Array,
                 foot_radius: float, leg_inertia: float, force_threshold: float, direction: int, gait: str,
                 g: float) -> None:
        self.flight, self.torques, self.planned, self.ground = flight, torques, planned, ground
        self._hip_l = [(float(h[0]), float(h[1])) for h in np.asarray(hips, dtype=np.float64)]
        self._front_l = [bool(f) for f in flight.is_front]
        self._end_leg = (self._front_l.index(False), self._front_l.index(True))  # a hind, a front leg
        self.jsign = np.asarray(jsign, dtype=np.float64)
        self.foot_radius, self.leg_inertia = float(foot_radius), float(leg_inertia)
        self.threshold, self.direction, self.gait, self.g = float(force_threshold), int(direction), gait, float(g)
        self._reflexes: dict[str, SwingReflex] = {}
        self._adj = SwingAdjustment()
        self._p_cmd = np.zeros(4)
        self._ctx: ReflexContext | None = None
        #: This run's swing design, energy -> settings (the controller's ``settings.swing_for`` until an event
        #: such as a new delay estimate replaces it: :meth:`redesign`).
        self.design: Callable[[float], SwingSettings] | None = None
        for s in reflexes:
            self.add_reflex(build_reflex(s))

    # ------------------------------------------------------------------ reflexes
    @property
    def reflex_names(self) -> tuple[str, ...]:
        """Names of the reflexes, in the order they act."""
        return tuple(self._reflexes)

    def reflex(self, name: str) -> SwingReflex:
        """The reflex called ``name``."""
        if name not in self._reflexes:
            raise ParameterError(f"no swing reflex named {name!r}; reflexes: {self.reflex_names}")
        return self._reflexes[name]

    def add_reflex(self, reflex: SwingReflex) -> None:
        """Add a reflex (acting after the existing ones); its ``name`` must be new."""
        name = getattr(reflex, "name", None)
        if not isinstance(name, str) or not name:
            raise ParameterError(f"a swing reflex needs a non-empty string name, got {name!r}")
        if name in self._reflexes:
            raise ParameterError(f"a swing reflex named {name!r} exists already; reflexes: {self.reflex_names}")
        if self._ctx is not None:
            reflex.configure(self._ctx)
        self._reflexes[name] = reflex

    def remove_reflex(self, name: str) -> SwingReflex:
        """Remove and return the reflex called ``name``."""
        return self._reflexes.pop(self.reflex(name).name)

    # ------------------------------------------------------------------ energy and run
    def settings_for(self, energy: float) -> SwingSettings:
        """The swing settings of E^d = ``energy`` [J] under this run's design (:attr:`design`)."""
        if self.design is None:
            raise ParameterError("the swing stage has no design yet: set SwingStage.design (energy -> SwingSettings)")
        s = self.design(float(energy))
        if not isinstance(s, SwingSettings):
            raise ParameterError(f"the swing design must give SwingSettings, got {type(s).__name__}")
        return s

    def redesign(self, design: Callable[[float], SwingSettings], energy: float, r_atk: float) -> None:
        """A new design for the rest of the run (an explicit event, e.g. a new actuation delay estimate): the
        stage holds it, flies its settings at ``energy`` from now on and at every later energy; the controller's
        settings stay as they were given."""
        self.design = design
        self.apply(self.settings_for(energy), r_atk)

    def apply(self, settings: SwingSettings, r_atk: float, path: SolvedPath | None | bool = False) -> None:
        """Use ``settings`` (and ``path``, unless ``False``: the path stays) from now on; the reflexes are
        configured from them and the plan's attack length ``r_atk`` [m]."""
        fl = self.flight
        fl.apply(settings)
        self._ctx = ReflexContext(settings.clearance, float(r_atk), math.sqrt(settings.kp / self.leg_inertia),
                                  fl.l1 + fl.l2, abs(fl.l1 - fl.l2), self.foot_radius,
                                  settings.kv / (2.0 * self.leg_inertia))
        for r in self._reflexes.values():
            r.configure(self._ctx)
        if path is not False:
            self.planned.apply(path)  # type: ignore[arg-type]

    def reset(self, t: float, scheduled: Sequence[int]) -> None:
        """A new run from ``t``: the scheduled legs at the attack configuration, the others retracted."""
        fl = self.flight
        fl.reset()
        fl.schedule.set(list(scheduled), "attack", t)
        fl.schedule.set([i for i in range(4) if i not in scheduled], "retract", t)
        self.torques.reset()
        self.planned.reset()
        for r in self._reflexes.values():
            r.reset()

    # ------------------------------------------------------------------ phase
    def event(self, kind: str, idx: list[int], on_ground: Sequence[int], scheduled: Sequence[int], t: float,
              q_sw: Array, v_sw: Array) -> None:
        """The swing schedule's reaction to a phase transition of the legs ``idx``.

        Args:
            kind: ``"touchdown"`` or ``"takeoff"``.
            idx: The legs of the transition (indices).
            on_ground: The legs on the ground after it (a touch-down of some only: single support).
            scheduled: The legs scheduled to touch down next (after a take-off).
            t: Time [s].
            q_sw: Joint angles in the swing kinematics' convention (8,) [rad].
            v_sw: Joint rates in the same convention (8,) [rad/s].
        """
        sched = self.flight.schedule
        complete = not (kind == "touchdown" and len(on_ground) < len(idx))
        if not complete:  # single support: the late legs go on searching, extended (a pronk end in sweep too)
            sched.set([i for i in idx if i not in on_ground], "attack", t)
            idx = list(on_ground)
        for r in self._reflexes.values():
            r.event(kind, complete)
        self.planned.event(kind, idx, t, q_sw, v_sw)  # paths start at lift-off
        if kind == "touchdown":
            sched.set(idx, "stance", t)
            sched.set([i for i in range(4) if i not in idx and sched.mode[i] == "retract"], "sweep", t)
        elif self.gait == "pronk":  # short at the attack angle until the extension rule fires
            sched.set(idx, "sweep", t)
        else:
            sched.set(idx, "retract", t)
            sched.set(list(scheduled), "attack", t)

    def regroup(self, joined: Sequence[int], left: Sequence[int], t: float) -> None:
        """Single support: late legs that landed join the stance, legs that bounced off are late again."""
        self.flight.schedule.set(list(joined), "stance", t)
        self.flight.schedule.set(list(left), "attack", t)
        self.planned.join(list(joined), t)
        self.planned.leave(list(left), t)

    def extend(self, tick: TickState, p_atk: Array, z_touchdown: float) -> None:
        """Pronk flight: the sweeping legs the extension rule picks go to the attack configuration."""
        fl, q = self.flight, tick.q
        t_td = (time_to_touchdown(q[1], tick.v[1], z_touchdown + self.ground.height(q[0]), self.g)
                if fl.settings.extend_lead_time is not None else math.inf)
        ext = fl.ready_to_extend(tick.beta, q[2], tick.v[1], p_atk, t_td)
        if ext:
            fl.schedule.set(ext, "attack", tick.t)

    # ------------------------------------------------------------------ the tick
    def __call__(self, tick: TickState, inp: SwingInputs) -> SwingResult:
        """Eq. (19) targets (with the reflexes and the planned paths) and torques; zeros on the stance legs."""
        q = tick.q
        fl = self.flight
        fs = fl.settings
        c, s = math.cos(q[2]), math.sin(q[2])
        gr = self.ground
        flying = inp.flying
        if flying or fs.clearance is not None:  # each hip's height (world) and the ground's under it
            z_hip = [q[1] + s * hx + c * hz for hx, hz in self._hip_l]
            z_gr = [gr.height(q[0] + c * hx - s * hz) for hx, hz in self._hip_l]
        if not flying:
            t_td, p_fly = 0.0, inp.p_atk
        else:  # flight, or the late legs of a single-support stance
            t_td = time_to_touchdown(q[1], tick.v[1], inp.z_touchdown + gr.height(q[0]), self.g)
            hz = [z_hip[i] - z_gr[i] for i in self._end_leg]
            p_fly = fl.fitted_attack(inp.p_atk, (hz[0], hz[1]), self.foot_radius, self._p_cmd)
        adj = self._adj
        adj.clear(p_fly)
        if self._reflexes:
            rin = ReflexInputs(tick.t, tick.forces, self.threshold, self.direction, gr.roughness, flying,
                               inp.scheduled, self._front_l, inp.stance_age, inp.stance_time, inp.flight_time)
            for r in self._reflexes.values():
                r(rin, adj)
        hips = None
        if fs.clearance is not None:  # hip heights over the ground minus ρ and the reflexes' margin
            margin = self.foot_radius + adj.margin
            hips = [zh - margin - zg for zh, zg in zip(z_hip, z_gr)]
        js = self.jsign
        tg = fl.targets(js * tick.qj, adj.attack, q[2], t_td, tick.t, polar=(tick.beta, tick.r), hip_heights=hips,
                        lift=adj.lift, hold=adj.hold, free_lift=adj.free_lift)
        ff = None
        on: list[int] = []
        if self.planned.active:  # the legs on their planned paths (eq. 19'')
            q_sw, qd_sw, u_sw = tg.q_des.copy(), np.zeros(8), np.zeros(8)
            on = self.planned.targets(tick.t, q_sw, qd_sw, u_sw)
            if on:
                if hips is not None:  # never below the estimated ground (+ its roughness margin)
                    self._cap_to_ground(q_sw, on, hips, q[2])
                mask = np.zeros(8, dtype=bool)
                for i in on:
                    mask[2 * i:2 * i + 2] = True
                tg = tg._replace(q_des=np.where(mask, q_sw, tg.q_des))
                ff = (mask, js * qd_sw, js * u_sw)
        q_des = js * tg.q_des  # the robot's joint angles (eq. 19 is sign-covariant: its PD runs on them)
        return SwingResult(q_des, self.torques(tick, inp.stance, q_des, self.threshold, ff), tuple(on))

    def _cap_to_ground(self, q_sw: Array, legs: list[int], hips: list[float], phi: float) -> None:
        """Shorten the path targets of ``legs`` whose feet would be below the estimated ground (in place)."""
        fl = self.flight
        l1, l2 = fl.l1, fl.l2
        for i in legs:
            b, r = leg_polar_scalar(float(q_sw[2 * i]), float(q_sw[2 * i + 1]), l1, l2)
            r_c = hips[i] / max(math.cos(b + phi), 0.2)
            if r > r_c:
                r_c = max(r_c, abs(l1 - l2) + 0.02)
                q_sw[2 * i], q_sw[2 * i + 1] = leg_ik(b, r_c, fl.knee_signs[i], l1, l2)
