"""Full-robot scenarios: the elastic quadruped trotting and pronking in PyBullet at 1 kHz (paper §VI).

``trot`` (E^d = 10 J default), ``pronk`` and ``speed-change`` (10 → 14 J at half time, or
``options["energy_switch"] = (t_switch, E_2)``).  Every run starts at z = 0.25 m, x = φ = 0, at rest, with
the first stance group at its attack configuration and the other legs tucked.

Any robot description runs (``ScenarioConfig.robot``: a name or a path): its reduced model, gait library,
default and start-up energies, ramp and start height come from the description
(:func:`wbc_modes.gaits.library_for`, :func:`wbc_modes.gaits.gait_defaults`; the numbers above are the paper
robot's), and the presets' forces are scaled to its weight (:func:`wbc_modes.control.presets.for_robot`).

Options (``ScenarioConfig.options``): :class:`sim.scenarios.options.RobotOptions`, typed, frozen and validated
(``wbc-modes run --help`` lists them with type, default and unit).  A simulation failure (NaN) or a controller
failure (QP / numerical error) ends the run like a fall, with its reason in ``fall_reason``.

Per-tick log and summary keys: :mod:`sim.scenarios.robot_summary`.
"""

from __future__ import annotations

import functools
import math
import os
import time
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from wbc_modes.control.presets import PRONK_SHORT_FLIGHT_ENERGY
from wbc_modes.control.speed import StrideSpeed
from wbc_modes.errors import NumericalError, ParameterError, QPError, SimulationError
from wbc_modes.gaits import DEFAULT_ENERGY_RANGE

from ..metrics import TickLog
from .base import ChannelSpec, Frame, Scenario, ScenarioConfig
from .options import RobotOptions
from .robot_summary import TRANSIENT, RobotRunMetrics, RunState, _log_column, tick_columns

__all__ = [
    "PLANNER_MU",
    "TRANSIENT",
    "PronkScenario",
    "RobotScenario",
    "SpeedChangeScenario",
    "TrotScenario",
    "build_controller",
    "tick_columns",
    "tick_row",
]

SCENE_EVERY = 10  # 3-D scene every 10th frame (100 Hz at 1 kHz)

#: Fall detection: the trunk or a knee touches the ground, the trunk is lower than this [m] or pitched more
#: than :data:`FALL_PITCH` [rad].
FALL_Z = 0.08

#: Default folder of the failing torque QPs (replay them with ``wbc_modes.control.torque_qp.replay``).
FALL_PITCH = 0.6

#: The start-up (from the robot description's ``gait`` block, :func:`wbc_modes.gaits.gait_defaults`; the
#: paper's robot: ``robots/elastic_quadruped/description.json``): the robot starts at rest at ``start_height``
#: (0.25 m, §VI-C), its first touch-down uses the plan of ``default_energy`` (10 J) and E^d then ramps to the
#: target by ``ramp_per_stride`` (1 J) at every touch-down (also for a speed change).  From rest at 0.25 m the
#: paper's robot has ≈ 13.5 J; landing with zero forward speed on the 14 J attack angle (≈ 32°) splays the
#: legs and the trunk hits the ground, the 10 J one (≈ 22°) lands fine.


#: Friction coefficient of the gait planning (eq. 15) and of the QP's cone on the full robot (§VI-A margin).
PLANNER_MU = 0.8


def build_controller(robot: Any, springs: Any, gait: str, energy: float, direction: int = 1,
                     overrides: dict[str, Any] | None = None, emulate_springs: Any = None,
                     preset: str = "default") -> Any:
    """The :class:`~wbc_modes.control.controller.WholeBodyController` of a scenario: the gait's preset made for
    the robot (:func:`wbc_modes.control.presets.preset`) with ``overrides``
    (:func:`wbc_modes.control.settings.with_overrides`) on the robot's gait library at μ = :data:`PLANNER_MU`
    (:func:`wbc_modes.gaits.library_for`; an overridden ``mu`` changes the QP's cone only).
    """
    from wbc_modes.control import presets
    from wbc_modes.control.controller import WholeBodyController
    from wbc_modes.control.settings import with_overrides
    from wbc_modes.gaits import library_for

    settings = with_overrides(presets.preset(gait, preset, robot), dict(overrides or {}))
    return WholeBodyController(robot, springs, settings, library_for(robot, PLANNER_MU), energy=energy,
                               direction=direction, emulate_springs=emulate_springs)


def tick_row(st: Any, out: Any, physics_time: float, group: int, leg_index: Any) -> dict[str, Any]:
    """One tick's columns of the per-tick log (:func:`tick_columns`): the state ``st``, the controller's output
    ``out``, the physics step's wall time [s], the stance group's number ``group`` (0: none) and ``leg_index(leg)``,
    the legs' order in the joint vector."""
    feet, joints = _stance_masks(tuple(leg_index(leg) for leg in out.stance_legs), len(out.foot_forces))
    pw = out.tau_motor * st.v[3:]
    apw = np.abs(pw)
    return dict(
        t=st.t, q=st.q, xdot_b=st.v[:3], E=out.energy, E_d=out.energy_target, stance=group,
        stance_joints=joints, stance_feet=feet, tau_motor=out.tau_motor, tau_stance=out.tau_stance,
        tau_spring=out.tau_spring, tau_friction=out.tau_friction, foot_forces=out.foot_forces, grf_qp=out.grf_qp,
        wrench=out.wrench, u_p=out.u_p, f_k=out.f_k, qp_ok=out.qp_ok, qp_solve_time=out.qp_solve_time,
        tick_time=out.tick_time, physics_time=physics_time, power=float(pw.sum()),
        abs_power=float(apw.sum()), abs_power_stance=float(apw[joints].sum()), joint_power=pw,
    )


@functools.lru_cache(maxsize=256)
def _stance_masks(legs: tuple[int, ...], n_legs: int) -> tuple[Any, Any]:
    """The feet ``legs`` (n_legs,) and their joints (2 n_legs,) as boolean masks (read-only: shared between ticks)."""
    feet = np.zeros(n_legs, dtype=bool)
    joints = np.zeros(2 * n_legs, dtype=bool)
    for i in legs:
        feet[i] = True
        joints[2 * i:2 * i + 2] = True
    feet.flags.writeable = joints.flags.writeable = False
    return feet, joints


class RobotScenario(Scenario):
    """Base of the full-robot scenarios (see the module docstring)."""

    name: ClassVar[str] = ""
    gait: ClassVar[str] = "trot"
    #: The paper robot's energies (other robots: :meth:`energy_range_for`, their description's).
    default_energy: ClassVar[float] = 10.0
    energy_range: ClassVar[tuple[float, float]] = DEFAULT_ENERGY_RANGE

    #: A run of this scenario with ``start="stand"`` is a commanded start from standing
    #: (:func:`sim.scenarios.create`, :func:`sim.scenarios.commands.standing_start`).
    starts_standing: ClassVar[bool] = True

    @classmethod
    def default_energy_for(cls, config: ScenarioConfig) -> float:
        """The robot's default E^d [J] (:func:`wbc_modes.gaits.gait_defaults`)."""
        from wbc_modes.gaits import gait_defaults

        return float(gait_defaults(config.robot).default_energy)

    @classmethod
    def energy_for_speed(cls, config: ScenarioConfig, speed: float) -> float:
        """E^d [J] of ``speed`` [m/s] from the same gait library (model, μ) the controller plans with."""
        from wbc_modes.gaits import library_for

        return library_for(config.robot, PLANNER_MU).energy_for_speed(cls.gait, speed)

    @classmethod
    def energy_range_for(cls, config: ScenarioConfig) -> tuple[float, float]:
        """E^d range [J] of ``config.robot`` (:func:`wbc_modes.gaits.gait_defaults`)."""
        from wbc_modes.gaits import gait_defaults

        return gait_defaults(config.robot).energy_range

    def __init__(self, config: ScenarioConfig) -> None:
        super().__init__(config)
        from sim.world import PyBulletWorld
        from wbc_modes.control.settings import EnergySchedule
        from wbc_modes.gaits import gait_defaults
        from wbc_modes.robot import description as robots
        from wbc_modes.robot.model import RobotModel
        from wbc_modes.robot.springs import JointSprings

        self.desc = robots.load(config.robot)
        self.robot = RobotModel(self.desc)
        self.gait_defaults = gait_defaults(self.robot)
        if config.energy is None and config.speed is not None:  # built directly: the speed's energy, as the runner's
            self.energy = float(type(self).energy_for_speed(config, float(config.speed)))  # resolve_config gives
        else:
            self.energy = float(config.energy if config.energy is not None else self.gait_defaults.default_energy)
        lo, hi = self.gait_defaults.energy_range
        if not lo <= self.energy <= hi:
            raise ParameterError(f"energy {self.energy} J outside [{lo}, {hi}] J of robot {self.desc.name!r}")
        self.duration = float(config.duration)
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ParameterError(f"duration must be > 0 s, got {config.duration!r}")
        o = RobotOptions.from_mapping(config.options, self.name)
        self.options = o
        self.with_springs = o.springs
        want_baseline = o.baseline
        self.baseline_speed_match = o.baseline_speed_match
        self.energy_switch = o.energy_switch
        ctrl_over = dict(o.controller)
        self.preset = o.preset
        qp_dir = o.qp_save_dir
        self.start = o.start
        default_start = self._default_start_energy() if self.start == "rest" else self.energy
        self.start_energy = float(o.start_energy if o.start_energy is not None else default_start)
        self.requested_speed = o.requested_speed if o.requested_speed is not None else config.speed  # [m/s] kept
        self.ramp_per_stride = float(o.ramp_per_stride if o.ramp_per_stride is not None
                                     else self.gait_defaults.ramp_per_stride)
        from sim.disturbances import Disturbances
        from sim.plant import DisturbedPlant

        self.disturbances = Disturbances.from_options(o.disturbances)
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
        # initial state: at rest at the start height (z = 0.25 m for the paper's robot), or 5 mm above the
        # planned touch-down state (eq. 15)
        if self.start == "rest":
            q0, v0 = self.ctrl.initial_configuration(self.gait_defaults.start_height), np.zeros(self.robot.nv)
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
        self.n_touchdowns = 0
        self.events: list[tuple[float, str, tuple[str, ...]]] = []
        self.slips: list[tuple[float, float]] = []  # (take-off time, max stance-foot slip [m])
        #: The run's metrics, from the log, events and controller above (:mod:`sim.scenarios.robot_summary`).
        self.metrics = RobotRunMetrics(name=self.name, gait=self.gait, springs=self.with_springs, energy=self.energy,
                                       requested_speed=self.requested_speed, duration=self.duration, dt=self.dt,
                                       energy_switch=self.energy_switch, log=self.log, ctrl=self.ctrl,
                                       robot=self.robot, plant=self.plant, events=self.events, slips=self.slips)
        self._td_feet: np.ndarray | None = None
        self._td_legs: tuple[str, ...] = ()
        self._last_out = None
        self._last_q: np.ndarray | None = None
        self.baseline: RobotScenario | None = None
        if want_baseline:
            if not self.with_springs:
                raise ParameterError("option baseline needs the elastic robot (springs=True)")
            bopts = {**dict(config.options or {}), "springs": False, "baseline": False}
            bopts.pop("baseline_speed_match", None)
            self.baseline = type(self)(ScenarioConfig(**{**config.__dict__, "options": bopts}))
        #: The elastic robot's stride speed, which the baseline's speed loop follows (``baseline_speed_match``).
        self._stride_speed = StrideSpeed(2, int(config.direction)) if self.baseline is not None else None
        self._wall0 = time.perf_counter()
        self._wall = 0.0

    # ------------------------------------------------------------------ Scenario API
    def summary(self) -> dict[str, Any]:
        """The run's metrics (:meth:`RobotRunMetrics.summary`, keys in :mod:`sim.scenarios.robot_summary`); valid at
        any time, also after a fall."""
        base = self.baseline.summary() if self.baseline is not None else None
        return self.metrics.summary(RunState(self._fell, self._fall_reason, self.n_touchdowns, self._wall, base))

    @property
    def time(self) -> float:
        return self._t

    @property
    def fell(self) -> bool:
        """The run ended in a fall (or a failed controller or simulation step): the summary says why."""
        return self._fell

    @property
    def last_output(self) -> Any:
        """The controller's output of the last tick (:class:`~wbc_modes.control.tick.ControlOutput`; ``None``
        before the first)."""
        return self._last_out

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
            "control/u_k": ChannelSpec("vector", ("x", "z", "phi"), "N, N, N m", group="control"),
            "ground/estimate": ChannelSpec("vector", ("z_g", "slope", "roughness"), "m, 1, m", group="ground"),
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
        if not np.isfinite(q).all():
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
        """E^d of the first touch-down from rest [J] (the robot's ``default_energy``, or the target if lower)."""
        return min(self.energy, self.gait_defaults.default_energy)

    def step(self) -> bool:
        if self.baseline is not None:  # the robot without springs, in lockstep
            self.baseline.step()
        st = self._read()
        if st is None:
            return False
        if self.energy_switch is not None and not self._switched and st.t >= float(self.energy_switch[0]):
            self.ctrl.set_target(float(self.energy_switch[1]))  # the speed change: a new target, once
            self._switched = True
        out = self._control(st, self.ctrl.step)
        if out is None:
            return False
        if self._stride_speed is not None and self.baseline_speed_match and out.event == "touchdown":
            v = self._stride_speed.touchdown(st.t, float(st.q[0]))
            if v is not None and v > 0 and self.baseline is not None:  # the rigid robot at the elastic one's speed
                self.baseline.ctrl.track_speed(v, follow=True)
        physics_time = self._actuate(st, out)
        if physics_time is None:
            return False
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
        return self._advance(st, out)

    def _advance(self, st: Any, out: Any) -> bool:
        """The tick's end: its output and state kept for the frame, the clocks moved on; ``True`` while the run
        has ticks left."""
        self._last_out = out
        self._last_q = st.q.copy()
        self._k += 1
        self._t = self.world.t
        self._wall = time.perf_counter() - self._wall0
        return self._k < self.n_total

    def _read(self) -> Any:
        """This tick's state from the world, or ``None`` at the run's end or after a fall (its reason recorded)."""
        if self._fell or self._k >= self.n_total:
            return None
        st = self.world.read()
        reason = self._fall_check(st)
        if reason:
            self._fell, self._fall_reason = True, reason
            return None
        return st

    def _control(self, st: Any, step: Any) -> Any:
        """``step(state)`` (a controller's tick) on the state the plant senses; a controller failure (QP or
        numerical error) ends the run like a fall, with its reason (``None``)."""
        plant = self.plant
        try:
            return step(plant.sense(st) if plant.active else st)
        except (QPError, NumericalError) as exc:
            self._fell, self._fall_reason = True, f"controller failed: {type(exc).__name__}: {exc}"
            return None

    def _actuate(self, st: Any, out: Any) -> float | None:
        """``out.tau`` through the plant (its disturbances, actuation) into one physics step; the step's wall time
        [s], or ``None`` after a simulation failure (the run ends like a fall, with its reason)."""
        plant = self.plant
        t_apply = time.perf_counter()
        try:
            if plant.active:
                plant.before_step(self.world, st.t, self._touchdown)
                self.world.apply(plant.actuate(out.tau))
            else:
                self.world.apply(out.tau)
        except SimulationError as exc:
            self._fell, self._fall_reason = True, f"simulation failed: {exc}"
            return None
        return time.perf_counter() - t_apply

    def _log_tick(self, st: Any, out: Any, physics_time: float) -> None:
        """Append this tick's row to :attr:`log` (state ``st``, controller output ``out``, physics wall time [s])."""
        group = 1 + self.ctrl.groups.index(tuple(out.stance_group)) if out.stance_legs else 0
        self.log.append(**tick_row(st, out, physics_time, group, self.ctrl.leg_index))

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
            "control/u_k": out.u_k,
            "ground/estimate": out.ground,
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

        Targets below it start at the robot's ``default_energy`` (or the target if lower); targets above it start at
        the threshold itself (doubled springs: 11.5 J lands from rest at a 14° attack angle).  Measured:
        14 J ramped from 10 J through the short-flight rules fell at ≈ 1 s (the switch of the swing rules
        while the gait is still building up), from 11.5 J it pronks like before (1.02 m/s).
        """
        start = min(self.energy, self.gait_defaults.default_energy)
        if self.energy < PRONK_SHORT_FLIGHT_ENERGY or self.preset != "anchored":
            return start  # the physics presets: one rule set
        return max(start, PRONK_SHORT_FLIGHT_ENERGY)


class SpeedChangeScenario(RobotScenario):
    """Trot whose E^d switches from 10 J to 14 J half-way (``options["energy_switch"] = (t, E_2)``)."""

    name: ClassVar[str] = "speed-change"
    gait: ClassVar[str] = "trot"
    starts_standing: ClassVar[bool] = False  # its energy switch has no commanded form

    def __init__(self, config: ScenarioConfig) -> None:
        opts = dict(config.options or {})
        if "energy_switch" not in opts:
            opts["energy_switch"] = (0.5 * float(config.duration), 14.0)
        cfg = ScenarioConfig(**{**config.__dict__, "options": opts})
        super().__init__(cfg)
