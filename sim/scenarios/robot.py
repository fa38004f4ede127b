"""Full-robot scenarios: the elastic quadruped trotting and pronking in PyBullet at 1 kHz (paper §VI).

``trot`` (E^d = 10 J default), ``pronk`` and ``speed-change`` (10 → 14 J at half time, or
``options["energy_switch"] = (t_switch, E_2)``).  Every run starts at z = 0.25 m, x = φ = 0, at rest, with
the first stance group at its attack configuration and the other legs tucked.

Options (``ScenarioConfig.options``):
    springs (bool, default True): False runs the **baseline** robot without springs (k = 0); the same QP
        then also produces the wrench the springs would have given (``-∂U_k/∂x_b``), so it tracks the
        same modal motion.
    controller (dict): overrides of :class:`wbc_modes.control.controller.WholeBodyController` arguments.
    preset (str, default "default"): the controller preset variant (:data:`wbc_modes.control.presets.VARIANTS`):
        ``"default"``, ``"paper_anchors"`` (the measured 10 / 14 J schedules) or ``"physics"`` (swing settings
        from each energy's plan and the robot, :mod:`wbc_modes.control.swing_design`).
    energy_switch ((t, E)): speed-change time [s] and second energy [J].
    baseline (bool, default False): also run the robot without springs in lockstep and report its work,
        cost of transport and the ratios baseline / elastic in the summary (``baseline_no_springs``).
    start ("rest" | "touchdown"): start at rest at z = 0.25 m (the paper's) or 5 mm above the planned
        touch-down state of E^d with its velocity (for the pronk experiments).
    start_energy, ramp_per_stride: the start-up ramp (see :data:`START_ENERGY`).
    qp_save_dir (str | None): where failing QPs are saved for :func:`wbc_modes.control.torque_qp.replay`
        (default ``logs/qp_failures``; ``None``: not saved).
    disturbances (dict): pushes, model mismatch, ground / terrain, sensing and actuation, applied in the
        simulator only (:mod:`sim.disturbances`, :class:`sim.plant.DisturbedPlant`); the summary then holds
        ``disturbance``, ``pushes_applied``, ``recovery_times_s`` and ``recovery_time_s`` (:mod:`sim.robustness`).
        A simulation failure (NaN) or a controller failure (QP / numerical error) ends the run like a fall,
        with its reason in ``fall_reason``.

Per-tick log: :attr:`RobotScenario.log`, a :class:`sim.metrics.TickLog` with the columns of
:func:`tick_columns` (the former ``log_*`` arrays remain as read-only views of its columns); the summary is
assembled from the functions of :mod:`sim.metrics` on it.

Summary keys (:meth:`RobotScenario.summary`; *new* marks the keys added with :mod:`sim.metrics`).  Always:
``scenario, gait, springs, energy_target, planned_speed`` (*new*: the planner's speed at ``energy_target``
[m/s]), ``requested_speed, duration, sim_time, strides, fell, fall_reason, ticks, wall_time_s,
real_time_factor`` and ``energy_switch`` for a speed change.  With at least 2 ticks in the metrics window
(the ticks after the first :data:`TRANSIENT` = 2 s; the whole run if it is shorter than 4 s), over that window
unless said otherwise:

* ``metrics_from_s``; ``mean_speed`` — (x(T) − x(t₀)) / (T − t₀) [m/s]; ``max_abs_pitch_deg`` — max |φ| [deg];
* ``energy_error_rel`` / ``energy_rms_error_rel`` — mean |E − E^d| / E^d and its RMS over every tick, with E
  the controller's energy (eq. 18 in stance; ½ẋ_bᵀM_bẋ_b + m g z + U_k(p_atk) in flight);
  ``energy_rms_error_rel_stance``: stance ticks only;
* ``stance_motor_torque_rms``, ``stance_spring_torque_rms`` [N m] and their ratio ``spring_to_motor_torque_rms``
  — the stance legs' joints over the stance ticks (Fig. 13); ``u_p_to_spring_ratio`` — RMS ‖u_p‖ / RMS
  ‖f_k(h(x_b))‖ in p space (eq. 16);
* ``wrench_error_rms_N`` (*new*) — RMS over the stance ticks of ‖(Δw_x, Δw_z)‖, Δw = delivered − commanded
  trunk wrench [N]; ``wrench_error_rms_Nm`` (*new*) the same for the pitch moment [N m].  Commanded: the mode
  controller's w (``ControlOutput.wrench``); delivered: ``M_b (v̇_b − v̇_b,p)`` of the applied stance torques with
  the stance feet fixed (:func:`sim.metrics.delivered_wrench`; for a solved QP its solution's, to 1e-8 N);
* ``wrench_bound_active_fraction`` (*new*) — fraction of the stance ticks with a solved QP on which the friction
  cone or the minimum normal force binds on a stance foot (``|λ_x| ≥ μ λ_z − 1e-6`` or ``λ_z ≤ f_z,min + 1e-6``,
  ``ControlOutput.grf_qp`` against ``ctrl.settings.qp``);
* over every tick: ``qp_fallbacks`` — ticks whose QP failed its checks (the pseudo-inverse torques were
  applied), ``qp_fallback_fraction``, ``qp_solves``, ``qp_saved_failures``, ``qp_solve_time_mean_s`` /
  ``_max_s`` (stance ticks), ``controller_tick_time_mean_s``, ``controller_tick_time_median_s`` (*new*, the
  controller's ``tick_time``), ``physics_step_time_median_s`` (*new*, the wall time of ``world.apply``) [s];
* ``distance_m``; ``motor_positive_work_J``, ``motor_abs_work_J`` = ``motor_abs_work_stance_J`` +
  ``motor_abs_work_swing_J`` (split by the legs' phase); over more than 5 cm: ``cost_of_transport`` —
  Σ_ticks Σ_joints |τ_motor q̇| dt / (m_total g distance) (the springs are passive and not counted),
  ``cost_of_transport_positive_work`` (only positive motor power), ``cost_of_transport_stance`` / ``_swing``,
  ``motor_work_per_distance_J_per_m`` (the absolute work per metre; it and ``cost_of_transport`` are ``None``
  over a shorter distance);
* energy accounting (:mod:`sim.metrics.energy`, motors :data:`sim.metrics.DEFAULT_MOTOR`): per-joint positive
  work, an electrical estimate (τ q̇ + R τ²/k_t², no regeneration) and |work| in flight, split stance / swing /
  flight — ``cost_of_transport_electrical`` (+ ``_stance``, ``_swing``, ``_flight``),
  ``cost_of_transport_positive_work_joints`` (+ ``_stance``, ``_swing``), ``cost_of_transport_flight``,
  ``swing_share``, the works in J (:data:`sim.metrics.ENERGY_KEYS`);
* speed change: ``speed_before_switch`` (from 2 s to the switch) and ``speed_after_switch`` (from 2 s after it);
* ``stance_duration_mean_s``; ``stance_foot_slip_mean_mm`` / ``_max_mm`` — horizontal travel of the stance feet
  from touch-down to take-off (includes the 5 mm foot sphere rolling: ≈ 4–5 mm is no slip);
* with ``baseline``: ``baseline_no_springs`` (:data:`sim.metrics.BASELINE_KEYS` of the robot without springs),
  ``cot_ratio_baseline_to_elastic``, ``stance_cot_ratio_baseline_to_elastic``,
  ``positive_cot_ratio_baseline_to_elastic``, ``electrical_cot_ratio_baseline_to_elastic``.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from wbc_modes.control.presets import PRONK_SHORT_FLIGHT_ENERGY
from wbc_modes.errors import NumericalError, ParameterError, QPError, SimulationError
from wbc_modes.gaits import DEFAULT_ENERGY_RANGE

from .. import metrics as mx
from ..metrics import ColumnSpec, TickLog
from .base import ChannelSpec, Frame, Scenario, ScenarioConfig

__all__ = [
    "TRANSIENT",
    "PronkScenario",
    "RobotScenario",
    "SpeedChangeScenario",
    "TrotScenario",
    "PLANNER_MU",
    "build_controller",
    "tick_columns",
]

#: Metrics ignore this initial transient [s] (paper: "after the small initial transient").
TRANSIENT = 2.0
SCENE_EVERY = 10  # 3-D scene every 10th frame (100 Hz at 1 kHz)

#: Default start: z = 0.25 m, x = φ = 0, at rest (§VI-C).
Z0 = 0.25

#: Fall detection: the trunk or a knee touches the ground, the trunk is lower than this [m] or pitched more
#: than :data:`FALL_PITCH` [rad].
FALL_Z = 0.08

#: Default folder of the failing torque QPs (replay them with ``wbc_modes.control.torque_qp.replay``).
QP_FAILURE_DIR = "logs/qp_failures"
FALL_PITCH = 0.6

#: Start-up: the first touch-down from rest uses the plan of this energy [J] and E^d then ramps to the
#: target by :data:`RAMP_PER_STRIDE` [J] at every touch-down (also for a speed change).  From rest at
#: z = 0.25 m the robot has ≈ 13.5 J; landing with zero forward speed on the 14 J attack angle (≈ 32°)
#: splays the legs and the trunk hits the ground, the 10 J one (≈ 22°) lands fine.
START_ENERGY = 10.0
RAMP_PER_STRIDE = 1.0


#: Friction coefficient of the gait planning (eq. 15) and of the QP's cone on the full robot (§VI-A margin).
PLANNER_MU = 0.8


def tick_columns(nv: int, n_joints: int = 8, n_legs: int = 4) -> dict[str, ColumnSpec]:
    """The per-tick log of a full-robot run (:class:`~sim.metrics.TickLog` columns: name → (shape, dtype)).

    Args:
        nv: Generalised velocities of the robot (3 trunk + joints).
        n_joints: Actuated joints (2 per leg).
        n_legs: Legs, in the description's order (rows of the force columns).
    """
    f8 = np.float64
    return {
        "t": ((), f8),  # [s] time of the state
        "q": ((nv,), f8),  # [m, m, rad] generalised coordinates; x_b = q[:3]
        "xdot_b": ((3,), f8),  # [m/s, m/s, rad/s]
        "E": ((), f8),  # [J] the controller's energy (eq. 18 in stance)
        "E_d": ((), f8),  # [J]
        "stance": ((), np.int8),  # 0 flight, 1 + index of the stance group in ctrl.groups
        "stance_joints": ((n_joints,), bool),  # joints of the stance legs
        "stance_feet": ((n_legs,), bool),  # the stance legs
        "tau_motor": ((n_joints,), f8),  # [N m]
        "tau_stance": ((n_joints,), f8),  # [N m] the stance legs' share (QP or fallback)
        "tau_spring": ((n_joints,), f8),  # [N m]
        "tau_friction": ((n_joints,), f8),  # [N m]
        "foot_forces": ((n_legs, 2), f8),  # [N] measured / estimated [F_x, F_z]
        "grf_qp": ((n_legs, 2), f8),  # [N] the QP's contact forces (0 off stance)
        "wrench": ((3,), f8),  # [N, N, N m] commanded trunk wrench w
        "wrench_delivered": ((3,), f8),  # [N, N, N m] M_b Δv̇_b of tau_stance; filled by summary() (NaN: not yet)
        "u_p": ((4,), f8),  # [N m, N, N m, N] eq. (16)
        "f_k": ((4,), f8),  # [N m, N, N m, N]
        "qp_ok": ((), bool),
        "qp_solve_time": ((), f8),  # [s]
        "tick_time": ((), f8),  # [s] the controller's tick
        "physics_time": ((), f8),  # [s] world.apply (one physics step)
        "power": ((), f8),  # [W] motor mechanical power Σ τ q̇
        "abs_power": ((), f8),  # [W] Σ |τ q̇|
        "abs_power_stance": ((), f8),  # [W] the stance legs' share of Σ |τ q̇|
        "joint_power": ((n_joints,), f8),  # [W] τ_motor q̇ per joint (energy accounting)
    }


def _log_column(name: str, cols: Any = None) -> property:
    """A read-only ``log_*`` attribute: the whole preallocated column ``name`` of ``self.log`` (``cols``: a slice)."""
    def get(self: RobotScenario) -> np.ndarray:
        col = self.log.column(name)
        return col if cols is None else col[:, cols]

    return property(get, doc=f"``self.log.column({name!r})`` (the per-tick log; rows ``[:self.ticks]`` filled).")


def build_controller(robot: Any, springs: Any, gait: str, energy: float, direction: int = 1,
                     overrides: dict[str, Any] | None = None, emulate_springs: Any = None,
                     preset: str = "default") -> Any:
    """The :class:`~wbc_modes.control.controller.WholeBodyController` of a scenario: the gait's preset
    (:mod:`wbc_modes.control.presets`) with ``overrides`` (:func:`wbc_modes.control.settings.with_overrides`)
    on the paper robot's gait library at μ = :data:`PLANNER_MU` (an overridden ``mu`` changes the QP's cone only).
    """
    from wbc_modes.control import presets
    from wbc_modes.control.controller import WholeBodyController
    from wbc_modes.control.settings import with_overrides
    from wbc_modes.gaits import paper_library

    settings = with_overrides(presets.preset(gait, preset), dict(overrides or {}))
    return WholeBodyController(robot, springs, settings, paper_library(PLANNER_MU), energy=energy,
                               direction=direction, emulate_springs=emulate_springs)


class RobotScenario(Scenario):
    """Base of the full-robot scenarios (see the module docstring)."""

    name: ClassVar[str] = ""
    gait: ClassVar[str] = "trot"
    default_energy: ClassVar[float] = 10.0
    energy_range: ClassVar[tuple[float, float]] = DEFAULT_ENERGY_RANGE
    #: Robots the gait controller and its reduced model (Table I, §VI-A) are made for.
    robots_supported: ClassVar[tuple[str, ...]] = ("elastic_quadruped",)

    @classmethod
    def energy_for_speed(cls, config: ScenarioConfig, speed: float) -> float:
        """E^d [J] of ``speed`` [m/s] from the same gait library (model, μ) the controller plans with."""
        from wbc_modes.gaits import paper_library

        return paper_library(PLANNER_MU).energy_for_speed(cls.gait, speed)

    def __init__(self, config: ScenarioConfig) -> None:
        super().__init__(config)
        import robots

        if config.robot not in self.robots_supported:
            raise ParameterError(
                f"robot {config.robot!r} has no gait controller: the {self.name} scenario is made for "
                f"{list(self.robots_supported)} (its reduced model is the paper's Table I); other robots load "
                "for modelling and simulation (robots.load, RobotModel, JointSprings, PyBulletWorld)"
            )
        from sim.world import PyBulletWorld
        from wbc_modes.control.settings import EnergySchedule
        from wbc_modes.robot.model import RobotModel
        from wbc_modes.robot.springs import JointSprings

        opts = dict(config.options or {})
        self.energy = float(config.energy if config.energy is not None else self.default_energy)
        lo, hi = self.energy_range
        if not lo <= self.energy <= hi:
            raise ParameterError(f"energy {self.energy} J outside [{lo}, {hi}] J")
        self.duration = float(config.duration)
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ParameterError(f"duration must be > 0 s, got {config.duration!r}")
        self.with_springs = bool(opts.pop("springs", True))
        want_baseline = bool(opts.pop("baseline", False))
        self.energy_switch = opts.pop("energy_switch", None)
        ctrl_over = dict(opts.pop("controller", {}) or {})
        self.preset = str(opts.pop("preset", "default"))
        qp_dir = opts.pop("qp_save_dir", QP_FAILURE_DIR)
        self.start = str(opts.pop("start", "rest"))
        if self.start not in ("rest", "touchdown"):
            raise ParameterError(f"option start must be 'rest' or 'touchdown', got {self.start!r}")
        default_start = self._default_start_energy() if self.start == "rest" else self.energy
        self.start_energy = float(opts.pop("start_energy", default_start))
        self.requested_speed = opts.pop("requested_speed", None)  # [m/s] the CLI's --speed, kept for the record
        self.ramp_per_stride = float(opts.pop("ramp_per_stride", RAMP_PER_STRIDE))
        from sim.disturbances import Disturbances
        from sim.plant import DisturbedPlant

        self.disturbances = Disturbances.from_options(opts.pop("disturbances", None))
        if self.ramp_per_stride <= 0:
            raise ParameterError(f"ramp_per_stride must be > 0 J, got {self.ramp_per_stride}")
        if opts:
            raise ParameterError(f"unknown options {sorted(opts)} for scenario {self.name!r}")
        self.desc = robots.load(config.robot)
        self.robot = RobotModel(self.desc)
        self.springs = JointSprings(self.desc, mode="exact") if self.with_springs else None
        self.plant = DisturbedPlant(self.disturbances, self.desc, int(config.seed))  # the simulator's side only
        self.world = PyBulletWorld(self.desc, dt=1e-3, **self.plant.world_kwargs(self.springs))
        self.plant.attach(self.world)
        if qp_dir is not None:  # one folder per run (created on the first failure only)
            tag = f"{self.name}_{self.energy:g}J{'' if self.with_springs else '_nosprings'}"
            run_dir = f"{tag}_{time.strftime('%Y%m%d-%H%M%S')}_{os.getpid()}_{id(self) % 10000:04d}"
            ctrl_over.setdefault("qp_save_dir", str(Path(qp_dir) / run_dir))
        else:
            ctrl_over.setdefault("qp_save_dir", None)
        emulate = None if self.with_springs else JointSprings(self.desc, mode="exact")
        ctrl_over.setdefault("joint_friction", self.plant.nominal_joint_friction())  # the model's (nominal) value
        self.ctrl = build_controller(self.robot, self.springs, self.gait, self.start_energy, int(config.direction),
                                     ctrl_over, emulate, self.preset)
        self.ctrl.set_target(self.energy, self.ramp_per_stride)  # E^d ramps there, one step per touch-down
        if self.energy_switch is not None:  # plan the speed change's energies now, not inside the loop
            self.ctrl.prepare_energies(EnergySchedule(self.ramp_per_stride).path(self.energy, float(self.energy_switch[1])))
        # initial state: at rest at z = 0.25 m, or 5 mm above the planned touch-down state (eq. 15)
        if self.start == "rest":
            q0, v0 = self.ctrl.initial_configuration(Z0), np.zeros(self.robot.nv)
        else:
            q0, v0 = self.ctrl.touchdown_state(0.005)
        self.world.reset(q0, v0)
        self.dt = self.world.dt
        self.n_total = round(self.duration / self.dt)
        n = self.n_total + 1
        self._k = 0
        self._switched = False
        self._fell = False
        self._touchdown = False  # a touch-down at the previous tick (the push schedule's phase clock)
        self._fall_reason = ""
        self._t = 0.0
        # per-tick logs (preallocated, one row per tick; see tick_columns)
        self.log = TickLog(tick_columns(self.robot.nv, len(self.desc.joint_names), len(self.desc.leg_names)), n,
                           fill={"qp_ok": True, "wrench_delivered": np.nan})
        self._n_delivered = 0  # rows of log["wrench_delivered"] computed so far (lazily, by summary())
        self.n_touchdowns = 0
        self.events: list[tuple[float, str, tuple[str, ...]]] = []
        self.slips: list[tuple[float, float]] = []  # (take-off time, max stance-foot slip [m])
        self._td_feet: np.ndarray | None = None
        self._td_legs: tuple[str, ...] = ()
        self._last_out = None
        self._last_q: np.ndarray | None = None
        self.baseline: RobotScenario | None = None
        if want_baseline:
            if not self.with_springs:
                raise ParameterError("option baseline needs the elastic robot (springs=True)")
            bopts = {**dict(config.options or {}), "springs": False, "baseline": False}
            self.baseline = type(self)(ScenarioConfig(**{**config.__dict__, "options": bopts}))
        self._wall0 = time.perf_counter()
        self._wall = 0.0

    # ------------------------------------------------------------------ Scenario API
    @property
    def time(self) -> float:
        return self._t

    @property
    def ticks(self) -> int:
        """Control ticks simulated so far (rows filled in the per-tick logs)."""
        return self._k

    # the per-tick log under its former attribute names (figures, benchmarks, tests read these)
    log_t = _log_column("t")
    log_xb = _log_column("q", slice(0, 3))
    log_vb = _log_column("xdot_b")
    log_E = _log_column("E")
    log_Ed = _log_column("E_d")
    log_stance = _log_column("stance")
    log_tau_m = _log_column("tau_motor")
    log_tau_k = _log_column("tau_spring")
    log_tau_f = _log_column("tau_friction")
    log_stance_mask = _log_column("stance_joints")
    log_ff = _log_column("foot_forces")
    log_wrench = _log_column("wrench")
    log_up = _log_column("u_p")
    log_fk = _log_column("f_k")
    log_qp_ok = _log_column("qp_ok")
    log_qp_time = _log_column("qp_solve_time")
    log_tick_time = _log_column("tick_time")
    log_power = _log_column("power")
    log_abs_power = _log_column("abs_power")
    log_abs_power_stance = _log_column("abs_power_stance")

    @property
    def frame_dt(self) -> float:
        return self.dt

    def scene_urdf(self) -> str | None:
        return self.desc.urdf

    def channels(self) -> dict[str, ChannelSpec]:
        legs = tuple(self.desc.leg_names)
        joints = tuple(self.desc.joint_names)
        return {
            "trunk/x_b": ChannelSpec("vector", ("x", "z", "phi"), "m, m, rad", group="trunk"),
            "trunk/xdot_b": ChannelSpec("vector", ("xdot", "zdot", "phidot"), "m/s, m/s, rad/s", group="trunk"),
            "energy/E": ChannelSpec("scalar", unit="J", group="energy"),
            "energy/E_d": ChannelSpec("scalar", unit="J", group="energy"),
            "phase": ChannelSpec("text", group="state"),
            "torques/motor": ChannelSpec("vector", joints, "N m", group="torques"),
            "torques/spring": ChannelSpec("vector", joints, "N m", group="torques"),
            "torques/friction": ChannelSpec("vector", joints, "N m", group="torques"),
            "control/wrench": ChannelSpec("vector", ("x", "z", "phi"), "N, N, N m", group="control"),
            "control/u_p": ChannelSpec("vector", ("tau_h", "f_h", "tau_f", "f_f"), "N m, N", group="control"),
            "forces/fz": ChannelSpec("vector", legs, "N", group="forces"),
            "forces/fx": ChannelSpec("vector", legs, "N", group="forces"),
            "qp/ok": ChannelSpec("scalar", group="qp"),
            "qp/solve_time": ChannelSpec("scalar", unit="s", group="qp"),
            # 3-D scene: the URDF's links follow the joint states; ground forces at the feet; the CoM path
            "state/q": ChannelSpec("vector", tuple(self.desc.all_joint_names), "m, m, rad", group="state"),
            "scene/grf": ChannelSpec("arrows", unit="N", every=SCENE_EVERY, group="scene"),
            "scene/com": ChannelSpec("points", unit="m", every=SCENE_EVERY, group="scene"),
        }

    def _fall_check(self, st: Any) -> str:
        q = st.q
        if not np.all(np.isfinite(q)):
            return "non-finite state"
        if st.body_contact:
            return "trunk or knee touched the ground"
        z = q[1] - self.plant.ground_height(q[0]) if self.plant.terrain is not None else q[1]
        if z < FALL_Z:
            return f"trunk too low (z = {z:.3f} m above the ground)"
        if abs(q[2]) > FALL_PITCH:
            return f"pitch too large ({math.degrees(q[2]):.1f} deg)"
        return ""

    def _default_start_energy(self) -> float:
        """E^d of the first touch-down from rest [J] (:data:`START_ENERGY`, or the target if lower)."""
        return min(self.energy, START_ENERGY)

    def step(self) -> bool:
        if self.baseline is not None:  # the robot without springs, in lockstep
            self.baseline.step()
        if self._fell or self._k >= self.n_total:
            return False
        st = self.world.read()
        reason = self._fall_check(st)
        if reason:
            self._fell, self._fall_reason = True, reason
            return False
        if self.energy_switch is not None and not self._switched and st.t >= float(self.energy_switch[0]):
            self.ctrl.set_target(float(self.energy_switch[1]))  # the speed change: a new target, once
            self._switched = True
        plant = self.plant
        try:
            out = self.ctrl.step(plant.sense(st) if plant.active else st)
        except (QPError, NumericalError) as exc:  # ends the run like a fall, with its reason
            self._fell, self._fall_reason = True, f"controller failed: {type(exc).__name__}: {exc}"
            return False
        t_apply = time.perf_counter()
        try:
            if plant.active:
                plant.before_step(self.world, st.t, self._touchdown)
                self.world.apply(plant.actuate(out.tau))
            else:
                self.world.apply(out.tau)
        except SimulationError as exc:
            self._fell, self._fall_reason = True, f"simulation failed: {exc}"
            return False
        physics_time = time.perf_counter() - t_apply
        self._touchdown = out.event == "touchdown"
        self._log_tick(st, out, physics_time)
        if out.event:
            self.events.append((st.t, out.event, tuple(out.stance_legs) if out.event == "touchdown" else ()))
            if out.event == "touchdown":
                self.n_touchdowns += 1
                self._td_legs = tuple(out.stance_legs)
                self._td_feet = self.robot.foot_positions(st.q, self._td_legs)[:, 0].copy()
            elif self._td_feet is not None:  # take-off: how far the stance feet slid [m]
                x_to = self.robot.foot_positions(st.q, self._td_legs)[:, 0]
                self.slips.append((st.t, float(np.max(np.abs(x_to - self._td_feet)))))
                self._td_feet = None
        self._last_out = out
        self._last_q = st.q.copy()
        self._k += 1
        self._t = self.world.t
        self._wall = time.perf_counter() - self._wall0
        return self._k < self.n_total

    def _log_tick(self, st: Any, out: Any, physics_time: float) -> None:
        """Append this tick's row to :attr:`log` (state ``st``, controller output ``out``, physics wall time [s])."""
        n_legs = len(self.desc.leg_names)
        feet = np.zeros(n_legs, dtype=bool)
        joints = np.zeros(2 * n_legs, dtype=bool)
        group = 0
        if out.stance_legs:
            group = 1 + self.ctrl.groups.index(tuple(out.stance_legs))
            for leg in out.stance_legs:
                i = self.ctrl.leg_index(leg)
                feet[i] = True
                joints[2 * i:2 * i + 2] = True
        pw = out.tau_motor * st.v[3:]
        self.log.append(
            t=st.t, q=st.q, xdot_b=st.v[:3], E=out.energy, E_d=out.energy_target, stance=group,
            stance_joints=joints, stance_feet=feet, tau_motor=out.tau_motor, tau_stance=out.tau_stance,
            tau_spring=out.tau_spring, tau_friction=out.tau_friction, foot_forces=out.foot_forces, grf_qp=out.grf_qp,
            wrench=out.wrench, u_p=out.u_p, f_k=out.f_k, qp_ok=out.qp_ok, qp_solve_time=out.qp_solve_time,
            tick_time=out.tick_time, physics_time=physics_time, power=float(pw.sum()),
            abs_power=float(np.abs(pw).sum()), abs_power_stance=float(np.abs(pw[joints]).sum()), joint_power=pw,
        )

    def frame(self) -> Frame:
        out = self._last_out
        if out is None:
            return {}
        return {
            "trunk/x_b": out.x_b,
            "trunk/xdot_b": out.xdot_b,
            "energy/E": out.energy,
            "energy/E_d": out.energy_target,
            "phase": out.phase if not out.stance_legs else "stance " + "+".join(out.stance_legs),
            "torques/motor": out.tau_motor,
            "torques/spring": out.tau_spring,
            "torques/friction": out.tau_friction,
            "control/wrench": out.wrench,
            "control/u_p": out.u_p,
            "forces/fz": out.foot_forces[:, 1],
            "forces/fx": out.foot_forces[:, 0],
            "qp/ok": float(out.qp_ok),
            "qp/solve_time": out.qp_solve_time,
            "state/q": self._last_q,
            **self._scene(),
        }

    def _scene(self) -> dict[str, np.ndarray]:
        """The 3-D scene every ``SCENE_EVERY``-th frame (forward kinematics only then)."""
        if (self._k - 1) % SCENE_EVERY or self._last_q is None:
            return {}
        q = self._last_q
        feet = self.robot.foot_points(q, self.desc.leg_names)
        forces = np.zeros_like(feet)
        forces[:, [0, 2]] = self._last_out.foot_forces
        return {
            "scene/grf": np.concatenate([feet, forces], axis=1),
            "scene/com": np.array([[q[0], 0.0, q[1]]]),
        }

    # ------------------------------------------------------------------ metrics
    def _window(self) -> np.ndarray:
        """Rows of the metrics window (after :data:`TRANSIENT`, or all if the run is shorter than twice it)."""
        return mx.metrics_window(self.log["t"], TRANSIENT)

    def _delivered_wrenches(self) -> np.ndarray:
        """``log["wrench_delivered"]`` of the rows so far, computed for the new stance rows (NaN elsewhere).

        The trunk wrench the stance torques add to the passive motion with the stance feet fixed
        (:func:`sim.metrics.delivered_wrench` on M(q) and the stance feet's J_c(q) of each row); for a solved QP
        this is ``M_b (v̇_b − v̇_b,p)`` of its solution.  Computed here, not in :meth:`step`, so the tick is not
        slowed by a metric.
        """
        log, n = self.log, len(self.log)
        col = log.column("wrench_delivered")
        tau = np.zeros(self.robot.nv)
        M_b = self.ctrl.reduced.M_b
        for k in np.nonzero(log.column("stance")[self._n_delivered:n])[0] + self._n_delivered:
            q = log.column("q")[k]
            legs = self.ctrl.groups[int(log.column("stance")[k]) - 1]
            tau[3:] = log.column("tau_stance")[k]
            try:
                col[k] = mx.delivered_wrench(self.robot.mass_matrix(q), self.robot.contact_jacobian(q, legs), tau, M_b)
            except NumericalError:  # a singular contact system: left NaN, not counted
                pass
        self._n_delivered = n
        return col[:n]

    def summary(self) -> dict[str, Any]:
        """The run's metrics (see the module docstring); valid at any time, also after a fall."""
        log, n = self.log, len(self.log)
        idx = self._window()
        out: dict[str, Any] = {
            "scenario": self.name,
            "gait": self.gait,
            "springs": self.with_springs,
            "energy_target": self.energy,
            "planned_speed": float(self.ctrl.planner.speed(self.energy)),
            "requested_speed": None if self.requested_speed is None else float(self.requested_speed),
            "duration": self.duration,
            "sim_time": float(log["t"][n - 1] + self.dt) if n else 0.0,
            "strides": int(self.n_touchdowns),
            "fell": bool(self._fell),
            "fall_reason": self._fall_reason or None,
            "ticks": int(n),
            "wall_time_s": float(self._wall),
            "real_time_factor": float(n * self.dt / self._wall) if self._wall > 0 else None,
        }
        if self.energy_switch is not None:
            out["energy_switch"] = [float(self.energy_switch[0]), float(self.energy_switch[1])]
        out.update(self.plant.summary(log["t"], log["E"], log["E_d"], log["q"][:, 2]))
        if n < 2 or idx.size < 2:
            return out
        t, xb = log["t"][idx], log["q"][idx, :3]
        stance = log["stance"][idx] > 0
        out["metrics_from_s"] = float(t[0])
        out["mean_speed"] = mx.mean_speed(t, xb[:, 0])
        out["max_abs_pitch_deg"] = mx.max_abs_pitch_deg(xb[:, 2])
        out.update(mx.energy_errors(log["E"][idx], log["E_d"][idx], stance))
        out.update(mx.torque_ratios(log["tau_motor"][idx], log["tau_spring"][idx], log["stance_joints"][idx],
                                    log["u_p"][idx], log["f_k"][idx], stance))
        if np.any(stance):
            w_del = self._delivered_wrenches()[idx][stance]
            ok = np.all(np.isfinite(w_del), axis=1)
            if np.any(ok):
                out.update(mx.wrench_errors(w_del[ok], log["wrench"][idx][stance][ok]))
            solved = log["qp_ok"][idx] & stance  # the QP's own contact forces (a fallback's are the passive ones)
            qp = self.ctrl.settings.qp
            out.update(mx.bound_active_fraction(log["grf_qp"][idx][solved], log["stance_feet"][idx][solved],
                                                qp.mu, qp.fz_min))
        out.update(mx.qp_statistics(log["qp_ok"], log["qp_solve_time"], log["stance"] > 0,
                                    int(self.ctrl.qp.solver.n_solves),
                                    [str(p) for p in self.ctrl.qp.solver.saved_paths]))
        out.update(mx.tick_timings(log["tick_time"], log["physics_time"]))
        out.update(mx.motor_work(xb[:, 0], log["power"][idx], log["abs_power"][idx], log["abs_power_stance"][idx],
                                 self.dt, self.robot.total_mass * 9.81))
        out.update(mx.energy_accounting(xb[:, 0], log["tau_motor"][idx], log["joint_power"][idx],
                                        log["stance_joints"][idx], ~stance, self.dt, self.robot.total_mass * 9.81))
        if self.energy_switch is not None:
            ts = float(self.energy_switch[0])
            t_all, x_all = log["t"], log["q"][:, 0]
            for name, a, b in (("speed_before_switch", TRANSIENT, ts), ("speed_after_switch", ts + TRANSIENT,
                                                                        t_all[-1])):
                v = mx.speed_between(t_all, x_all, a, b)
                if v is not None:
                    out[name] = v
        out.update(mx.stance_duration_mean(self.events, t[0]))
        out.update(mx.foot_slip(self.slips, t[0]))
        if self.baseline is not None:
            out.update(mx.baseline_comparison(out, self.baseline.summary()))
        return out


class TrotScenario(RobotScenario):
    """Trot: diagonal pairs FL+HR and FR+HL alternate (§VI-C; E^d = 10 J ≈ 0.5 m/s, 14 J ≈ 1.1 m/s)."""

    name: ClassVar[str] = "trot"
    gait: ClassVar[str] = "trot"


class PronkScenario(RobotScenario):
    """Pronk: all four legs together on the doubled-potential mode (open research, see the README)."""

    name: ClassVar[str] = "pronk"
    gait: ClassVar[str] = "pronk"

    def _default_start_energy(self) -> float:
        """The start-up ramp stays on one side of :data:`PRONK_SHORT_FLIGHT_ENERGY` (one flight regime).

        Targets below it start at :data:`START_ENERGY` (or the target if lower); targets above it start at
        the threshold itself (doubled springs: 11.5 J lands from rest at a 14° attack angle).  Measured:
        14 J ramped from 10 J through the short-flight rules fell at ≈ 1 s (the switch of the swing rules
        while the gait is still building up), from 11.5 J it pronks like before (1.02 m/s).
        """
        if self.energy < PRONK_SHORT_FLIGHT_ENERGY or self.preset == "physics":  # physics: one rule set
            return min(self.energy, START_ENERGY)
        return max(min(self.energy, START_ENERGY), PRONK_SHORT_FLIGHT_ENERGY)


class SpeedChangeScenario(RobotScenario):
    """Trot whose E^d switches from 10 J to 14 J half-way (``options["energy_switch"] = (t, E_2)``)."""

    name: ClassVar[str] = "speed-change"
    gait: ClassVar[str] = "trot"

    def __init__(self, config: ScenarioConfig) -> None:
        opts = dict(config.options or {})
        if "energy_switch" not in opts:
            opts["energy_switch"] = (0.5 * float(config.duration), 14.0)
        cfg = ScenarioConfig(**{**config.__dict__, "options": opts})
        super().__init__(cfg)
