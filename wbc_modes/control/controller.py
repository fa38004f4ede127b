"""Whole-body controller of an elastic sagittal quadruped (paper Fig. 5, §V–VI): one tick, one direction.

::

    state ─► TickState       joint split, forces, spring + friction torques, leg polar coordinates (once)
          ─► PhaseEstimator  touch-down (Fig. 5) / take-off rules (force, stretch, phase, feasibility)
          ─► SwingStage      eq. (19) PD to the scheduled targets (retract / sweep / attack), the reflexes, the
                             paths planned with the springs (:mod:`wbc_modes.control.swing.stage`)
          ─► stance legs     ModeController (eqs. 16–18) → trunk wrench w → torque QP (eq. 1, cone μ) → τ
          ─► ControlOutput   τ = τ_stance + τ_swing, and every logged term

Gaits.  ``"trot"``: the diagonal pairs (FL, HR) and (FR, HL) alternate; each pair is the reduced model's hind +
front leg and carries one copy of U_k.  ``"pronk"``: all four legs together on the doubled potential (the
gait library's pronk model).  The controller owns its energy schedule: :meth:`set_target` sets the target and
E^d moves towards it by ``ramp_per_stride`` at every touch-down; the swing settings follow E^d through the
settings' schedule.  Nothing outside the controller sets its parts.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..errors import ParameterError
from ..gaits import GaitLibrary, library_for
from ..robot.kinematics import leg_ik, legs_polar_compiled
from ._checks import check_passive_axes, check_straight_legs
from .estimation.contact_forces import contact_forces
from .estimation.delay import DelayEstimator
from .estimation.estimators import Estimator, Estimators, TickRecord
from .estimation.flight_energy import FlightEnergy
from .estimation.ground import GroundEstimate
from .estimation.spring_adapt import ModelSpringTorques, SpringEstimator
from .landing import LandingPitch, NoLanding, landing_target
from .mode_controller import ModeController
from .phase.estimator import PhaseEstimator
from .phase.takeoff import PhaseInputs
from .presets import preset
from .profile import Clock, NullClock
from .qp import default_stack
from .settings import ControllerSettings, EnergySchedule, bind_schedule
from .speed import SpeedLoop, SpeedLoopSettings
from .stance import StanceController
from .swing.design import SwingGeometry
from .swing.eq19 import FlightController
from .swing.follower import PathSchedule, PlannedSwing
from .swing.redesign import delay_follower
from .swing.stage import SwingInputs, SwingStage
from .swing.torques import ObserverFeed, SwingTorques
from .tick import (
    ControlOutput,
    PhaseResult,
    RobotState,
    TickState,
    TickTorques,
    control_output,
)

if TYPE_CHECKING:  # pragma: no cover
    from ..robot.model import RobotModel
    from ..robot.springs import JointSprings

__all__ = ["GAITS", "ControlOutput", "WholeBodyController"]

Array = NDArray[np.float64]

GAITS = ("trot", "pronk")


def _no_path(energy: float, direction: int) -> None:
    """The path schedule of a controller without a planned swing: no energy has a path."""
    return None


class WholeBodyController:
    """Mode controller + torque QP in stance, eq. (19) for swing legs, scheduled by the phase estimator.

    Args:
        robot: Pinocchio model of the robot.
        springs: The joint springs the robot carries (``None``: a robot without springs, k = 0).
        settings: Controller settings (default: the trot preset, :func:`wbc_modes.control.presets.trot`).
        gaits: Gait library providing the reduced model, manifold and planner of ``settings.gait``
            (default: :func:`~wbc_modes.gaits.library_for` the robot at the QP's μ).  A swing schedule that
            follows from physics (``bind``) is bound to this robot and library (:func:`bind_schedule`).
        energy: Initial E^d [J] (also the initial target).
        direction: Direction of travel (+1 towards +x).
        initial_group: Index of the stance group scheduled first (in the gait's groups of the robot description).
        emulate_springs: Baseline without physical springs (``springs=None``): these springs' reduced-model
            wrench ``-∂U_k/∂x_b`` is added to the QP's trunk wrench so that the motors track the same modal
            motion, and their potential is used for the energy.

    Attributes:
        qp: The torque-QP stack: tasks and constraints by name (``ctrl.qp.add(task)``, ``ctrl.qp.remove(name)``,
            ``ctrl.qp.names``).
        phase: The phase estimator: take-off rules by name (``add_rule`` / ``remove_rule`` / ``rule_names``).
        swing: The swing stage: reflexes by name (``add_reflex`` / ``remove_reflex`` / ``reflex_names``), eq. (19)'s
            schedule (``swing.flight``), the planned paths (``swing.planned``) and the torques (``swing.torques``).
        flight: The swing-leg controller (eq. 19): the swing schedule and targets (``swing.flight``).
        swing_torques: Eq. (19)'s torques from those targets (spring feed-forward, disturbance observer, limits).
        plan: The gait plan of the current E^d (eq. 15).
    """

    def __init__(
        self,
        robot: RobotModel,
        springs: JointSprings | None,
        settings: ControllerSettings | None = None,
        gaits: GaitLibrary | None = None,
        *,
        energy: float = 10.0,
        direction: int = 1,
        initial_group: int = 0,
        emulate_springs: JointSprings | None = None,
    ) -> None:
        s = settings if settings is not None else preset("trot")
        if not isinstance(s, ControllerSettings):
            raise ParameterError(f"settings must be ControllerSettings, got {type(s).__name__}")
        if direction not in (1, -1) or isinstance(direction, bool):
            raise ParameterError(f"direction must be +1 or -1, got {direction!r}")
        if emulate_springs is not None and springs is not None:
            raise ParameterError("emulate_springs is for a robot without springs (springs=None)")
        self.robot = robot
        self.desc = desc = robot.desc
        self.springs = springs
        self.emulate_springs = emulate_springs
        self.gait = s.gait
        self.direction = int(direction)
        self.gaits = gaits if gaits is not None else library_for(robot, s.qp.mu)
        bound = bind_schedule(s.swing_schedule, robot, self.gaits)  # physics schedules: this robot's plans, legs
        self.settings = s = s if bound is s.swing_schedule else replace(s, swing_schedule=bound)
        gm = self.gaits[s.gait]
        self.planner = gm.planner
        self.reduced = gm.model
        self.legs: tuple[str, ...] = tuple(desc.leg_names)
        self._leg_idx = {leg: i for i, leg in enumerate(self.legs)}
        self.groups: tuple[tuple[str, ...], ...] = tuple(tuple(g) for g in desc.gaits[s.gait])
        if isinstance(initial_group, bool) or not isinstance(initial_group, int) or not 0 <= initial_group < len(self.groups):
            raise ParameterError(f"initial_group must be the index of one of the {len(self.groups)} stance groups, "
                                 f"got {initial_group!r}")
        is_front = np.array([desc.legs[n].end == "front" for n in self.legs])
        knee = np.array([1.0 if desc.legs[n].knee_points == "backward" else -1.0 for n in self.legs])
        self.l1, self.l2 = check_straight_legs(robot, self.legs)
        #: Joint signs between the robot's joint angles and the swing kinematics' (hip axes along -y): +1, or -1
        #: for a robot whose joints turn about +y (Solo's); q_swing = jsign q, τ = jsign τ_swing.
        self._jsign = np.repeat([float(robot.legs[n].sigma) for n in self.legs], 2)
        self._hip_xz = np.array([robot.legs[n].hip for n in self.legs])  # trunk frame (4, 2)
        self._hip_l = [(float(h[0]), float(h[1])) for h in self._hip_xz]
        self.foot_radius = float(desc.foot_radius)
        #: The ground under the robot from its stance feet (``settings.ground``; ``"flat"``: z = 0).
        self.ground = GroundEstimate(s.ground, self.foot_radius, s.ground_stances, s.roughness_stances)
        self.tau_limits = np.array(desc.torque_limit_vector() if s.tau_limits is None else s.tau_limits, dtype=np.float64)
        #: The springs' parameter estimate (``settings.spring_adaptation``; None: off, or no springs).
        self.spring_estimate: SpringEstimator | None = None
        if s.spring_adaptation > 0.0 and springs is not None:
            p = springs.params
            # the actuation delay from the same residual (estimation/delay.py)
            delay = (DelayEstimator(8, s.spring_adaptation, s.delay_max_ticks, s.delay_contrast, s.delay_min_samples)
                     if s.delay_adaptation else None)
            self.spring_estimate = SpringEstimator((p.k_alpha, p.k_r, p.k_r * p.r0), s.spring_adaptation,
                                                   s.spring_adaptation_settle,
                                                   estimate=s.spring_adaptation_parameters,
                                                   foot_radius=self.foot_radius, delay=delay)
        #: The plant's spring torques in the sense stage: the estimator's, or the model's (its null object).
        self.spring_source: SpringEstimator | ModelSpringTorques = (
            self.spring_estimate if self.spring_estimate is not None else ModelSpringTorques())
        self.flight = FlightController(knee, is_front, self._jsign * np.asarray(desc.q_fix_joints()),
                                       s.swing_for(energy), l1=self.l1, l2=self.l2, direction=self.direction)
        self.swing_torques = SwingTorques(self.flight, self.tau_limits, self._leg_idx)
        #: The paths of the swing planned with the springs per energy (``settings.swing_path``; ``None``: no path,
        #: eq. (19)'s schedule flies every swing).
        self.path_schedule: PathSchedule | None = None
        legs_dyn: list = [None] * 4
        if s.swing_path is not None:
            from ..modes import default_cache_dir

            sp = springs.params if springs is not None else None
            k = (sp.k_alpha, sp.k_r, sp.r0) if sp is not None else (0.0, 0.0, 0.0)
            self.path_schedule = PathSchedule(s.gait, robot, self.gaits, k, s.joint_friction, s.swing_path,
                                              cache_dir=default_cache_dir())
            dyn = self.path_schedule.legs()
            legs_dyn = [dyn[n] for n in self.legs]
        #: The swing legs on their planned paths (none while it has no path: :attr:`path_schedule`).
        self.planned = PlannedSwing(legs_dyn, spring_torques=self._path_springs)
        self._path_for = self.path_schedule if self.path_schedule is not None else _no_path
        #: The swing legs' stage of the tick: eq. (19)'s schedule, the reflexes (by name), the planned paths and
        #: the torques (:mod:`wbc_modes.control.swing.stage`).
        self.swing = SwingStage(self.flight, self.swing_torques, self.planned, self.ground, s.swing_reflexes,
                                self._hip_xz, self._jsign, self.foot_radius, SwingGeometry.of(robot).leg_inertia,
                                s.contact.force_threshold, self.direction, s.gait, float(self.reduced.params.g))
        self.swing.design = s.swing_for  # this run's swing design (a delay event redesigns it: delay_redesign)
        #: The swing stage's redesign for the loop's actuation delay (``settings.delay_adaptation``; a null object
        #: without a delay estimator: :mod:`wbc_modes.control.swing.redesign`).
        self.delay_redesign = delay_follower(self.spring_estimate.delay if self.spring_estimate is not None else None,
                                             s.swing_schedule, self.swing)
        self.phase = PhaseEstimator(self.groups, self.legs, [desc.legs[n].end for n in self.legs], s.contact,
                                    initial_group, g=float(self.reduced.params.g))
        self.mode = ModeController(self.reduced, gm.manifold, energy, **s.mode.as_kwargs(s.qp.weights.force_axes))
        check_passive_axes(gm.manifold, s.qp.passive_axes)
        self.qp = default_stack(self.reduced.M_b, s.qp).prepare()  # ProxQP loaded now, not in a tick
        #: The stance's angular-momentum target that lands the trunk level (``settings.landing_pitch``, its QP task
        #: ``landing_momentum``; :class:`~wbc_modes.control.landing.NoLanding` without it).
        self.landing: LandingPitch | NoLanding = landing_target(s.landing_pitch, robot, self.legs, self.foot_radius,
                                                                self.direction)
        for task in self.landing.qp_tasks():
            self.qp.add(task)
        if springs is None and emulate_springs is None:  # closed-chain pair geometry for the fallback (k = 0)
            from ..robot.springs import JointSprings as _Springs

            geometry = _Springs(desc)
        else:
            geometry = springs if springs is not None else emulate_springs
        self.stance = StanceController(robot, self.groups, self.mode, self.qp, self.tau_limits,
                                       springs if springs is not None else emulate_springs, geometry, emulate_springs)
        #: The energy reported in flight (carried along the ballistic centre of mass).
        self.flight_energy = FlightEnergy(self.stance.m_b, self.stance.g_acc)
        #: Where the sense stage reads the foot forces (``settings.contact.force_source``): the sensors, or the
        #: previous tick's joint torques (then also an estimator).
        self.contact_forces = contact_forces(s.contact.force_source, robot, self.legs)
        #: The estimators, updated once at the end of every tick (:mod:`wbc_modes.control.estimation.estimators`; by
        #: name).
        self.estimators = Estimators([self.ground, self.flight_energy, ObserverFeed(self.swing_torques),
                                      *([self.spring_estimate] if self.spring_estimate is not None else []),
                                      *([self.contact_forces] if isinstance(self.contact_forces, Estimator) else [])])
        #: Where each tick reports its stages (:meth:`profile`; the default measures nothing).
        self.clock: Clock = NullClock()
        self.stance.clock = self.clock
        self._schedule = s.energy
        self._target = float(energy)
        #: The loop that holds a commanded speed (:meth:`track_speed`; without a command it only measures).
        self.speed_loop = SpeedLoop(self.planner, None, self.direction)
        self._zeros8 = np.zeros(8)
        self.ticks = 0
        self._apply_energy(float(energy))

    # ------------------------------------------------------------------ targets and schedule
    @property
    def energy_target(self) -> float:
        """E^d in force now [J]."""
        return self.mode.energy_target

    @property
    def target(self) -> float:
        """The energy E^d is heading for [J]."""
        return self._target

    @property
    def joint_signs(self) -> Array:
        """The joint signs (8,) between the robot's joint angles and the swing kinematics' (q_swing = signs · q)."""
        return self._jsign

    @property
    def n_mode_failures(self) -> int:
        """Stance ticks whose mode controller hit a singular leg geometry."""
        return self.stance.n_mode_failures

    def set_target(self, energy: float, ramp_per_stride: float | None = None) -> None:
        """Aim E^d at ``energy`` [J]: it moves there by ``ramp_per_stride`` [J] (default: the settings') at
        every touch-down.  Plans every energy of the ramp now, so that none is planned inside the loop.

        Raises:
            EnergyOutOfRangeError: ``energy`` outside the gait's manifold.
        """
        if ramp_per_stride is not None:
            self._schedule = EnergySchedule(ramp_per_stride)
        self.planner.touchdown(float(energy), self.direction)  # validates the range
        self._target = float(energy)
        self.prepare_energies(self._schedule.path(self.energy_target, self._target))

    def track_speed(self, speed: float | None, settings: SpeedLoopSettings | None = None, *,
                    follow: bool = False) -> None:
        """Hold the mean speed ``speed`` [m/s]: E^d starts at the planner's energy for it and the target is
        corrected at touch-downs by the measured speed (:mod:`wbc_modes.control.speed`); ``None`` stops the loop
        (the target energy stays where it is).  A new speed keeps the loop's measurements; with ``follow`` (a
        command that moves continuously, e.g. another robot's measured speed) it keeps its target too.

        Raises:
            ParameterError: ``speed`` not finite and > 0.
            PlanningError: ``speed`` outside what the gait reaches.
        """
        if speed is None:
            self.speed_loop.stop()
            return
        if settings is not None and settings != self.speed_loop.settings:
            self.speed_loop = SpeedLoop(self.planner, settings, self.direction)
            follow = False
        if follow and self.speed_loop.commanded is not None:
            self.speed_loop.follow(float(speed))
        else:
            self.set_target(self.speed_loop.command(float(speed)))

    def prepare_energies(self, energies: Sequence[float]) -> None:
        """Plan (eq. 15) energies the schedule will visit, so that no planning happens inside the loop."""
        for e in energies:
            self.planner.touchdown(float(e), self.direction)

    def _apply_energy(self, energy: float) -> None:
        """E^d = ``energy``: re-plan the attack configuration, apply the swing settings of that energy."""
        self.mode.energy_target = energy
        self.plan = self.planner.touchdown(self.mode.energy_target, self.direction)
        self.p_atk = np.asarray(self.plan.p_atk, dtype=np.float64).copy()
        self.z_td = float(self.plan.x_b[1]) + self.foot_radius  # trunk height at touch-down over the feet
        self._U_atk = float(self.reduced.potential_p(self.p_atk))
        if (gains := self.settings.mode).pitch_rate_decay is not None:  # D_φφ from this energy's stance, K_φφ by it
            self.mode.set_damping(D := gains.damping(float(self.plan.t_stance)))
            self.mode.set_stiffness(gains.stiffness(D))
        self.swing.apply(self.swing.settings_for(self.mode.energy_target), float(self.plan.r_atk),
                         self._path_for(self.mode.energy_target, self.direction))

    @property
    def actuation_delay(self) -> int:
        """The actuation delay the swing settings are made for [ticks] (``settings.delay_adaptation``)."""
        return self.delay_redesign.ticks

    def profile(self, clock: Clock | None) -> None:
        """Report every tick's stages to ``clock`` (e.g. a :class:`~wbc_modes.control.profile.StageClock`;
        ``None``: stop).  The public profiling hook: the stages are listed in :mod:`wbc_modes.control.profile`."""
        self.clock = NullClock() if clock is None else clock
        self.stance.clock = self.clock

    # ------------------------------------------------------------------ start
    def reset(self, t: float = 0.0) -> None:
        """Start in flight with the first group at the attack configuration and the others retracted.

        Clears every run-dependent state (rate limiter, rule states, previous torques, tick count), so a
        controller can be reused for a new run from ``t``.
        """
        self.phase.reset(t)
        self.swing.reset(t, self.phase.scheduled_idx)
        self.qp.reset()
        self.estimators.reset()
        self.speed_loop.meter.reset()
        self.ticks = 0
        self.stance.n_mode_failures = 0
        self.landing.reset()

    def aim(self, p_atk: Sequence[float]) -> None:
        """Land the coming touch-down at the attack configuration ``p_atk`` = (α_h, r_h, α_f, r_f) in rad and m (eq. 15)
        instead of E^d's plan (until the next change of E^d): a handover to another gait aims the legs at that
        gait's attack configuration in the flight before it (:class:`~wbc_modes.control.command.LocomotionController`).

        Raises:
            ParameterError: ``p_atk`` not four finite numbers with positive lengths.
        """
        p = np.asarray(p_atk, dtype=np.float64)
        if p.shape != (4,) or not np.all(np.isfinite(p)) or p[1] <= 0 or p[3] <= 0:
            raise ParameterError(f"p_atk must be [α_h, r_h, α_f, r_f] with r > 0, got {p_atk!r}")
        self.p_atk = p.copy()

    def begin(self, energy: float) -> None:
        """Start a new run at the next tick, in flight (:meth:`reset`), with E^d = ``energy`` [J] (the energy of its
        first touch-down; the target stays, :meth:`set_target` / :meth:`track_speed` set it).  A commanded start hands
        the gait over this way (:class:`~wbc_modes.control.command.LocomotionController`)."""
        self.ticks = 0
        self._apply_energy(float(energy))

    def begin_in_stance(self, energy: float, state: RobotState, group_index: int = 0) -> None:
        """Start a new run at ``state`` in stance of the group ``group_index`` with E^d = ``energy`` [J]: its loaded
        feet on the ground (the group's others late: single support), the other legs in swing from there.  A gait
        switch hands over this way at the old gait's touch-down (:class:`~wbc_modes.control.command.LocomotionController`).
        """
        self._apply_energy(float(energy))
        t = float(state.t)
        self.reset(t)
        self.ticks = 1  # begun: the next step is this run's
        forces = np.asarray(state.foot_forces, dtype=np.float64)
        loaded = [i for i in range(4) if forces[i, 1] > self.settings.contact.force_threshold]
        self.phase.start_stance(t, group_index, loaded)
        qj = np.asarray(state.q, dtype=np.float64)[3:]
        vj = np.asarray(state.v, dtype=np.float64)[3:]
        ph = self.phase
        self.swing.event("touchdown", list(ph.scheduled_idx), ph.contacts_idx, ph.scheduled_idx, t, self._jsign * qj,
                         self._jsign * vj)

    def initial_configuration(self, z0: float) -> Array:
        """Start pose (11,): trunk at (0, ``z0``, 0), the first group at its attack configuration, the other
        legs tucked (the swing schedule's start)."""
        fl = self.flight
        qj = fl.q_fix.copy()  # the swing kinematics' joint angles
        first = set(self.phase.scheduled_idx)
        beta_atk, r_atk = fl.attack_polar(self.p_atk, 0.0, 0.0)
        for i in range(4):
            b, r = (beta_atk[i], r_atk[i]) if i in first else (fl.beta_fix[i], fl.settings.tuck_length)
            qj[2 * i], qj[2 * i + 1] = leg_ik(b, r, fl.knee_signs[i], self.l1, self.l2)
        return np.concatenate([[0.0, float(z0), 0.0], self._jsign * qj])

    def touchdown_state(self, clearance: float = 0.005) -> tuple[Array, Array]:
        """``(q0, v0)`` ``clearance`` [m] above the planned touch-down state of E^d, falling onto it (eq. 15)."""
        plan = self.plan
        q0 = self.initial_configuration(float(plan.x_b[1]) + self.foot_radius + clearance)
        v0 = np.zeros(self.robot.nv)
        v0[:3] = plan.xdot_b
        v0[1] = -math.sqrt(plan.xdot_b[1] ** 2 + 2 * self.stance.g_acc * clearance)
        return q0, v0

    # ------------------------------------------------------------------ the tick
    def step(self, state: RobotState) -> ControlOutput:
        """One control tick: sense → phase → swing (eq. 19) → stance (eqs. 16–18 + QP) → torques."""
        t0 = time.perf_counter()
        clock = self.clock
        clock.start()
        if self.ticks == 0:
            self.reset(float(state.t))
        self.ticks += 1
        tick = self.sense(state)
        self.delay_redesign(self.mode.energy_target, self.plan)  # a new confident delay estimate: an event
        clock.lap("sense")
        ph = self._update_phase(tick)
        ev, group, stance = ph.event, ph.group, ph.stance
        clock.lap("phase")
        q_des, tau_swing, _ = self.swing(tick, SwingInputs(stance, not stance or self.phase.single_support,
                                                           self.phase.scheduled_idx, self.p_atk, self.z_td,
                                                           tick.t - self.phase.phase_start if stance else math.inf,
                                                           float(self.plan.t_stance), float(self.plan.t_flight)))
        clock.lap("swing")
        if stance:
            dyn_g = ph.terms or self.stance.terms(tick, group)
            dyn = self.stance.restrict(dyn_g, stance)
            clock.lap("robot_terms")
            landing = self.landing.stance_target(tick, dyn, dyn_g, self.p_atk, float(self.plan.t_stance))
            st = self.stance(tick, group, dyn_g, tau_swing,
                             self.spring_source.relative if self.settings.spring_matching else None, dyn, landing)
            tau_stance, energy = st.tau_stance, st.energy
        else:  # flight: the reduced model's legs are at p_atk, so its energy is E_flight + U_k(p_atk)
            st, tau_stance = None, self._zeros8
            vb = tick.v[:3]
            z_over = tick.q[1] - self.foot_radius - self.ground.height(tick.q[0])  # over the estimated ground
            energy = 0.5 * float(vb @ self.reduced.M_b @ vb) + self.stance.m_b * self.stance.g_acc * z_over + self._U_atk
            M_f, h_f, (_, z_c, vx_c, vz_c) = self.robot.mass_terms(tick.q, tick.v)  # one pass: M, h, the CoM
            energy = self.flight_energy(energy, z_c, vx_c, vz_c)
            clock.lap("energy")
        tau_motor = tau_stance + tau_swing
        tau_total = tau_motor + tick.tau_spring + tick.tau_friction
        # ---- the estimators, once, at the end of the tick: their estimates are inputs of the next one
        est = self.estimators
        if len(est):
            if est.needs_dynamics:
                M, h = (dyn.M, dyn.h) if stance else (M_f, h_f)
            else:
                M = h = None
            est.end_tick(TickRecord(tick.t, tick.q, tick.v, self.phase.contacts_idx if stance else (),
                                    self.phase.phase_start, M, h,
                                    dyn.J if stance else None, dyn.J_wy if stance else None,
                                    dyn.foot_pos if stance else None,
                                    tuple(self._leg_idx[f] for f in dyn.feet) if stance else (),
                                    tau_total, tau_motor))
        clock.lap("estimators")
        out = control_output(tick, ph, st, TickTorques(tau_stance, tau_swing, tau_motor, tau_total), q_des, energy,
                             self.mode.energy_target, self.p_atk, self.ground.state(tick.q[0]), t0)
        clock.lap("output")
        if ev is not None and ev.kind == "touchdown":  # the measured speed (a commanded one: a new target)
            new = self.speed_loop.update(tick.t, float(tick.q[0]), self.energy_target, self._target)
            if new is not None:
                self.set_target(new)
        if ev is not None and ev.kind == "touchdown" and abs(self._target - self.energy_target) > 1e-12:
            self._apply_energy(self._schedule.next_energy(self.energy_target, self._target))
        clock.end(bool(stance))
        return out

    def sense(self, state: RobotState) -> TickState:
        """The sense stage: this tick's :class:`TickState` (joint split, forces, leg polar coordinates, the spring
        torques of the plant's estimated springs; the spring estimator's sensed-time update)."""
        q = np.asarray(state.q, dtype=np.float64)
        v = np.asarray(state.v, dtype=np.float64)
        qj, vj = q[3:], v[3:]
        forces = self.contact_forces(state, q)  # the sensors', or estimated from the last tick's torques
        beta, r = np.empty(4), np.empty(4)
        legs_polar_compiled(qj, self._jsign, self.l1, self.l2, beta, r)  # each leg's (β, r), trunk frame
        src = self.spring_source  # the plant's springs θ + Δθ̂ (eq. 1 of spring_adapt), Δθ̂ up to the last tick
        src.update(float(state.t), v, forces, float(state.t) - self.phase.phase_start,
                   self.settings.contact.force_threshold)
        tau_spring = src.spring_torques(self.springs, qj)
        return TickState(float(state.t), q, v, qj, vj, forces, beta, r, tau_spring,
                         -self.settings.joint_friction * vj)

    def _update_phase(self, tick: TickState) -> PhaseResult:
        """Touch-down / take-off of this tick, and the legs on the ground after it; the group's stance terms,
        when the phase rules needed them, are passed on for the QP (computed once)."""
        est = self.phase
        terms = None
        margin = math.inf
        if est.in_stance and est.needs_passive:
            terms = self.stance.terms(tick, est.scheduled)
            margin = self.stance.passive_margin(tick, self.stance.restrict(terms, est.contacts),
                                                self.settings.qp.mu, self.settings.qp.fz_min)
        q = tick.q
        ev = est.update(PhaseInputs(tick.t, tick.forces[:, 1], tick.r, q[:3], tick.v[:3], self._feet_x(tick),
                                    margin, float(self.plan.r_atk), float(self.plan.x_b_takeoff[0]), self.direction,
                                    self.z_td + self.ground.height(q[0])))
        if ev is not None:
            terms = None
            self._on_event(ev.kind, [self._leg_idx[leg] for leg in ev.legs], tick)
        elif est.joined or est.left:  # single support: late legs landed, bounced legs are late again
            terms = None
            self.swing.regroup(est.joined, est.left, tick.t)
        if not est.in_stance and self.gait == "pronk":
            self.swing.extend(tick, self.p_atk, self.z_td)
        group = tuple(est.scheduled) if est.in_stance else ()
        return PhaseResult(ev, est.phase, tuple(est.contacts), group, terms)

    def _feet_x(self, tick: TickState) -> Array:
        """World x of every foot centre [m] from the legs' polar coordinates and the hips (trunk frame)."""
        phi = float(tick.q[2])
        c, s = math.cos(phi), math.sin(phi)
        x0 = float(tick.q[0])
        out = []
        for (hx, hz), b, r in zip(self._hip_l, tick.beta.tolist(), tick.r.tolist()):
            fx, fz = hx + r * math.sin(b), hz - r * math.cos(b)  # trunk frame
            out.append(x0 + c * fx - s * fz)
        return np.array(out)

    def _on_event(self, kind: str, idx: list[int], tick: TickState) -> None:
        """The swing stage's reaction to a phase transition of the legs ``idx`` (and the landing target's)."""
        self.landing.event(kind, tick.t)
        self.swing.event(kind, idx, self.phase.contacts_idx, self.phase.scheduled_idx, tick.t, self._jsign * tick.qj,
                         self._jsign * tick.vj)

    def _path_springs(self, q_sw: Array) -> Array:
        """The springs' torques (8,) at the swing-convention angles ``q_sw`` (the plant's estimate if it runs)."""
        js = self._jsign
        if self.springs is None:
            return np.zeros(8)
        return js * self.spring_source.spring_torques(self.springs, js * q_sw)

    def leg_index(self, leg: str) -> int:
        """Index of ``leg`` in the controller's leg order (rows of ``foot_forces``, pairs of the joint vector)."""
        return self._leg_idx[leg]
