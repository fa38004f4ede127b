"""Full-robot scenarios: the elastic quadruped trotting and pronking in PyBullet at 1 kHz (paper §VI).

``trot`` (E^d = 10 J default), ``pronk`` and ``speed-change`` (10 → 14 J at half time, or
``options["energy_switch"] = (t_switch, E_2)``).  Every run starts at z = 0.25 m, x = φ = 0, at rest, with
the first stance group at its attack configuration and the other legs tucked.

Options (``ScenarioConfig.options``):
    springs (bool, default True): False runs the **baseline** robot without springs (k = 0); the same QP
        then also produces the wrench the springs would have given (``-∂U_k/∂x_b``), so it tracks the
        same modal motion.
    controller (dict): overrides of :class:`wbc_modes.control.controller.WholeBodyController` arguments.
    energy_switch ((t, E)): speed-change time [s] and second energy [J].
    baseline (bool, default False): also run the robot without springs in lockstep and report its work,
        cost of transport and the ratios baseline / elastic in the summary (``baseline_no_springs``).
    start ("rest" | "touchdown"): start at rest at z = 0.25 m (the paper's) or 5 mm above the planned
        touch-down state of E^d with its velocity (for the pronk experiments).
    start_energy, ramp_per_stride: the start-up ramp (see :data:`START_ENERGY`).
    qp_save_dir (str | None): where failing QPs are saved for :func:`wbc_modes.control.torque_qp.replay`
        (default ``logs/qp_failures``; ``None``: not saved).

Summary keys: those of the reduced scenario (``scenario, energy_target, duration, strides, fell, fall_reason,
mean_speed, energy_error_rel, max_abs_pitch_deg, u_p_to_spring_ratio, wall_time_s``) plus
``energy_rms_error_rel, spring_to_motor_torque_rms, qp_fallbacks, ticks, real_time_factor,
cost_of_transport`` and details (see :meth:`RobotScenario.summary`).  Metrics skip the first
``transient`` seconds (2 s; the whole run if it is shorter than 4 s):

* ``mean_speed`` — (x(T) − x(t₀)) / (T − t₀) [m/s]; ``max_abs_pitch_deg`` — max |φ| [deg];
* ``energy_error_rel`` / ``energy_rms_error_rel`` — mean |E − E^d| / E^d and its RMS over every tick, with E
  the controller's energy (eq. 18 in stance; ½ẋ_bᵀM_bẋ_b + m g z + U_k(p_atk) in flight); ``*_stance``: stance
  ticks only;
* ``spring_to_motor_torque_rms`` — RMS spring torque / RMS motor torque of the stance legs' joints over the
  stance ticks (Fig. 13); ``u_p_to_spring_ratio`` — RMS ‖u_p‖ / RMS ‖f_k(h(x_b))‖ in p space (eq. 16);
* ``cost_of_transport`` — Σ_ticks Σ_joints |τ_motor q̇| dt / (m_total g distance) (the springs are passive and
  not counted); ``cost_of_transport_positive_work`` counts only positive motor power, ``*_stance`` /
  ``*_swing`` split the absolute work by the legs' phase; ``motor_work_per_distance_J_per_m`` the same
  absolute work per metre;
* ``qp_fallbacks`` — ticks whose QP failed its checks (the pseudo-inverse torques were applied);
* ``stance_foot_slip_*_mm`` — horizontal travel of the stance feet from touch-down to take-off (includes the
  5 mm foot sphere rolling: ≈ 4–5 mm is no slip).
"""

from __future__ import annotations

import math
import os
import time
from functools import lru_cache
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from wbc_modes.errors import ParameterError

from wbc_modes.control.presets import PRONK_SHORT_FLIGHT_ENERGY

from .base import ChannelSpec, Frame, Scenario, ScenarioConfig

__all__ = [
    "TRANSIENT",
    "PronkScenario",
    "RobotScenario",
    "SpeedChangeScenario",
    "TrotScenario",
    "PLANNER_MU",
    "build_controller",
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


def build_controller(robot: Any, springs: Any, gait: str, energy: float, direction: int = 1,
                     overrides: dict[str, Any] | None = None, emulate_springs: Any = None) -> Any:
    """The :class:`~wbc_modes.control.controller.WholeBodyController` of a scenario: the gait's preset
    (:mod:`wbc_modes.control.presets`) with ``overrides`` (:func:`wbc_modes.control.settings.with_overrides`)
    on the paper robot's gait library at μ = :data:`PLANNER_MU` (an overridden ``mu`` changes the QP's cone only).
    """
    from wbc_modes.control import presets
    from wbc_modes.control.controller import WholeBodyController
    from wbc_modes.control.settings import with_overrides
    from wbc_modes.gaits import paper_library

    settings = with_overrides(presets.preset(gait), dict(overrides or {}))
    return WholeBodyController(robot, springs, settings, paper_library(PLANNER_MU), energy=energy,
                               direction=direction, emulate_springs=emulate_springs)


class RobotScenario(Scenario):
    """Base of the full-robot scenarios (see the module docstring)."""

    name: ClassVar[str] = ""
    gait: ClassVar[str] = "trot"
    default_energy: ClassVar[float] = 10.0
    energy_range: ClassVar[tuple[float, float]] = (8.8, 20.0)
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
        qp_dir = opts.pop("qp_save_dir", QP_FAILURE_DIR)
        self.start = str(opts.pop("start", "rest"))
        if self.start not in ("rest", "touchdown"):
            raise ParameterError(f"option start must be 'rest' or 'touchdown', got {self.start!r}")
        default_start = self._default_start_energy() if self.start == "rest" else self.energy
        self.start_energy = float(opts.pop("start_energy", default_start))
        self.requested_speed = opts.pop("requested_speed", None)  # [m/s] the CLI's --speed, kept for the record
        self.ramp_per_stride = float(opts.pop("ramp_per_stride", RAMP_PER_STRIDE))
        if self.ramp_per_stride <= 0:
            raise ParameterError(f"ramp_per_stride must be > 0 J, got {self.ramp_per_stride}")
        if opts:
            raise ParameterError(f"unknown options {sorted(opts)} for scenario {self.name!r}")
        self.desc = robots.load(config.robot)
        self.robot = RobotModel(self.desc)
        self.springs = JointSprings(self.desc, mode="exact") if self.with_springs else None
        self.world = PyBulletWorld(self.desc, dt=1e-3, springs=self.springs)
        if qp_dir is not None:  # one folder per run (created on the first failure only)
            tag = f"{self.name}_{self.energy:g}J{'' if self.with_springs else '_nosprings'}"
            run_dir = f"{tag}_{time.strftime('%Y%m%d-%H%M%S')}_{os.getpid()}_{id(self) % 10000:04d}"
            ctrl_over.setdefault("qp_save_dir", str(Path(qp_dir) / run_dir))
        else:
            ctrl_over.setdefault("qp_save_dir", None)
        emulate = None if self.with_springs else JointSprings(self.desc, mode="exact")
        ctrl_over.setdefault("joint_friction", self.world.config.joint_friction)  # one value for plant and model
        self.ctrl = build_controller(self.robot, self.springs, self.gait, self.start_energy, int(config.direction),
                                     ctrl_over, emulate)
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
        self._fall_reason = ""
        self._t = 0.0
        # per-tick logs (preallocated)
        self.log_t = np.zeros(n)
        self.log_xb = np.zeros((n, 3))
        self.log_vb = np.zeros((n, 3))
        self.log_E = np.zeros(n)
        self.log_Ed = np.zeros(n)
        self.log_stance = np.zeros(n, dtype=np.int8)  # 0 flight, 1+ group index + 1
        self.log_tau_m = np.zeros((n, 8))
        self.log_tau_k = np.zeros((n, 8))
        self.log_tau_f = np.zeros((n, 8))
        self.log_stance_mask = np.zeros((n, 8), dtype=bool)
        self.log_ff = np.zeros((n, 4, 2))
        self.log_wrench = np.zeros((n, 3))
        self.log_up = np.zeros((n, 4))
        self.log_fk = np.zeros((n, 4))
        self.log_qp_ok = np.ones(n, dtype=bool)
        self.log_qp_time = np.zeros(n)
        self.log_tick_time = np.zeros(n)
        self.log_power = np.zeros(n)  # motor mechanical power Σ τ q̇ [W]
        self.log_abs_power = np.zeros(n)  # Σ |τ q̇| [W]
        self.log_abs_power_stance = np.zeros(n)  # the stance legs' share of Σ |τ q̇| [W]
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
        if q[1] < FALL_Z:
            return f"trunk too low (z = {q[1]:.3f} m)"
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
        out = self.ctrl.step(st)
        self.world.apply(out.tau)
        k = self._k
        self.log_t[k] = st.t
        self.log_xb[k] = st.q[:3]
        self.log_vb[k] = st.v[:3]
        self.log_E[k] = out.energy
        self.log_Ed[k] = out.energy_target
        if out.stance_legs:
            self.log_stance[k] = 1 + self.ctrl.groups.index(tuple(out.stance_legs))
            for l in out.stance_legs:
                i = self.ctrl.leg_index(l)
                self.log_stance_mask[k, 2 * i:2 * i + 2] = True
        self.log_tau_m[k] = out.tau_motor
        self.log_tau_k[k] = out.tau_spring
        self.log_tau_f[k] = out.tau_friction
        self.log_ff[k] = out.foot_forces
        self.log_wrench[k] = out.wrench
        self.log_up[k] = out.u_p
        self.log_fk[k] = out.f_k
        self.log_qp_ok[k] = out.qp_ok
        self.log_qp_time[k] = out.qp_solve_time
        self.log_tick_time[k] = out.tick_time
        pw = out.tau_motor * st.v[3:]
        self.log_power[k] = float(pw.sum())
        self.log_abs_power[k] = float(np.abs(pw).sum())
        self.log_abs_power_stance[k] = float(np.abs(pw[self.log_stance_mask[k]]).sum())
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
        n = self._k
        t = self.log_t[:n]
        t_end = t[-1] if n else 0.0
        start = TRANSIENT if t_end >= 2 * TRANSIENT else 0.0
        return np.nonzero(t >= start)[0]

    def summary(self) -> dict[str, Any]:
        n = self._k
        idx = self._window()
        out: dict[str, Any] = {
            "scenario": self.name,
            "gait": self.gait,
            "springs": self.with_springs,
            "energy_target": self.energy,
            "requested_speed": None if self.requested_speed is None else float(self.requested_speed),
            "duration": self.duration,
            "sim_time": float(self.log_t[n - 1] + self.dt) if n else 0.0,
            "strides": int(self.n_touchdowns),
            "fell": bool(self._fell),
            "fall_reason": self._fall_reason or None,
            "ticks": int(n),
            "wall_time_s": float(self._wall),
            "real_time_factor": float(n * self.dt / self._wall) if self._wall > 0 else None,
        }
        if self.energy_switch is not None:
            out["energy_switch"] = [float(self.energy_switch[0]), float(self.energy_switch[1])]
        if n < 2 or idx.size < 2:
            return out
        t = self.log_t[idx]
        xb = self.log_xb[idx]
        T = t[-1] - t[0]
        out["metrics_from_s"] = float(t[0])
        out["mean_speed"] = float((xb[-1, 0] - xb[0, 0]) / T) if T > 0 else 0.0
        out["max_abs_pitch_deg"] = float(np.degrees(np.max(np.abs(xb[:, 2]))))
        E, Ed = self.log_E[idx], self.log_Ed[idx]
        err = (E - Ed) / Ed
        out["energy_error_rel"] = float(np.mean(np.abs(err)))
        out["energy_rms_error_rel"] = float(np.sqrt(np.mean(err**2)))
        st = self.log_stance[idx] > 0
        if np.any(st):
            es = err[st]
            out["energy_rms_error_rel_stance"] = float(np.sqrt(np.mean(es**2)))
        mask = self.log_stance_mask[idx]
        if np.any(mask):
            tm = self.log_tau_m[idx][mask]
            tk = self.log_tau_k[idx][mask]
            rm = float(np.sqrt(np.mean(tm**2)))
            rk = float(np.sqrt(np.mean(tk**2)))
            out["stance_motor_torque_rms"] = rm
            out["stance_spring_torque_rms"] = rk
            out["spring_to_motor_torque_rms"] = rk / rm if rm > 0 else None
            up = self.log_up[idx][st]
            fk = self.log_fk[idx][st]
            nf = float(np.sqrt(np.mean(np.sum(fk**2, axis=1))))
            out["u_p_to_spring_ratio"] = float(np.sqrt(np.mean(np.sum(up**2, axis=1)))) / nf if nf > 0 else None
        qp_fail = ~self.log_qp_ok[:n]
        out["qp_fallbacks"] = int(qp_fail.sum())
        out["qp_fallback_fraction"] = float(qp_fail.sum() / n)
        out["qp_solves"] = int(self.ctrl.qp.solver.n_solves)
        out["qp_saved_failures"] = [str(p) for p in self.ctrl.qp.solver.saved_paths]
        qt = self.log_qp_time[:n][self.log_stance[:n] > 0]
        if qt.size:
            out["qp_solve_time_mean_s"] = float(qt.mean())
            out["qp_solve_time_max_s"] = float(qt.max())
        out["controller_tick_time_mean_s"] = float(self.log_tick_time[:n].mean())
        dist = abs(xb[-1, 0] - xb[0, 0])
        work_pos = float(np.sum(np.maximum(self.log_power[idx], 0.0)) * self.dt)
        work_abs = float(np.sum(self.log_abs_power[idx]) * self.dt)
        mg = self.robot.total_mass * 9.81
        out["distance_m"] = float(dist)
        out["motor_positive_work_J"] = work_pos
        out["motor_abs_work_J"] = work_abs
        work_st = float(np.sum(self.log_abs_power_stance[idx]) * self.dt)
        out["motor_abs_work_stance_J"] = work_st
        out["motor_abs_work_swing_J"] = work_abs - work_st
        if dist > 0.05:
            out["motor_work_per_distance_J_per_m"] = work_abs / dist
            out["cost_of_transport"] = work_abs / (mg * dist)
            out["cost_of_transport_positive_work"] = work_pos / (mg * dist)
            out["cost_of_transport_stance"] = work_st / (mg * dist)
            out["cost_of_transport_swing"] = (work_abs - work_st) / (mg * dist)
        else:
            out["motor_work_per_distance_J_per_m"] = None
            out["cost_of_transport"] = None
        if self.energy_switch is not None:
            ts = float(self.energy_switch[0])
            t_all, x_all = self.log_t[:n], self.log_xb[:n, 0]
            for name, a, b in (("speed_before_switch", TRANSIENT, ts), ("speed_after_switch", ts + TRANSIENT,
                                                                        t_all[-1])):
                sel = np.nonzero((t_all >= a) & (t_all <= b))[0]
                if sel.size > 1 and t_all[sel[-1]] > t_all[sel[0]]:
                    out[name] = float((x_all[sel[-1]] - x_all[sel[0]]) / (t_all[sel[-1]] - t_all[sel[0]]))
        # per-stance durations
        tds = [e[0] for e in self.events if e[1] == "touchdown"]
        tos = [e[0] for e in self.events if e[1] == "takeoff"]
        durs = []
        for a in tds:
            later = [b for b in tos if b > a]
            if later and a >= t[0]:
                durs.append(later[0] - a)
        if durs:
            out["stance_duration_mean_s"] = float(np.mean(durs))
        sl = [d for (tt, d) in self.slips if tt >= t[0]]
        if sl:  # horizontal travel of the stance feet between touch-down and take-off (includes the foot
            # sphere's rolling, r Δθ ≈ 5 mm x the shank's rotation in rad, so ≈ 4-5 mm is "no slip")
            out["stance_foot_slip_mean_mm"] = float(1e3 * np.mean(sl))
            out["stance_foot_slip_max_mm"] = float(1e3 * np.max(sl))
        if self.baseline is not None:
            b = self.baseline.summary()
            keys = ("fell", "fall_reason", "mean_speed", "max_abs_pitch_deg", "energy_rms_error_rel",
                    "stance_motor_torque_rms", "qp_fallbacks", "motor_abs_work_J", "motor_positive_work_J",
                    "motor_work_per_distance_J_per_m", "cost_of_transport", "cost_of_transport_positive_work",
                    "cost_of_transport_stance", "cost_of_transport_swing")
            out["baseline_no_springs"] = {k: b.get(k) for k in keys}
            ce, cb = out.get("cost_of_transport"), b.get("cost_of_transport")
            out["cot_ratio_baseline_to_elastic"] = (cb / ce) if ce and cb else None
            se, sb = out.get("cost_of_transport_stance"), b.get("cost_of_transport_stance")
            out["stance_cot_ratio_baseline_to_elastic"] = (sb / se) if se and sb else None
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
        if self.energy < PRONK_SHORT_FLIGHT_ENERGY:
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
