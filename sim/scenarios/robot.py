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

from .base import ChannelSpec, Frame, Scenario, ScenarioConfig

__all__ = [
    "TRANSIENT",
    "PronkScenario",
    "RobotScenario",
    "SpeedChangeScenario",
    "TrotScenario",
    "build_controller",
    "gain_schedule",
    "pronk_gain_schedule",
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


def gain_schedule(energy: float) -> dict[str, float]:
    """Flight settings scheduled with the energy (interpolated between 10 J and 14 J, clamped).

    Leg retraction matters most at high speed (foot speed at impact ∝ ẋ); the PD gains stay the paper's.
    From 12 J up the swing targets are rate-limited to 10 rad/s: at 14 J the reaction of a fast tuck
    pitched the trunk by ≈ 1° in flight (max |φ| 1.55° → 1.35°), while at 10 J the limit made the gait
    slightly worse (0.87° → 0.98°, energy RMS 0.8 % → 1.5 %) and is off.
    Swing legs: the swing pair's springs are compressed whenever its legs are short (U_k ≈ 6.5 J at a
    0.11 m tuck), and the motors do that work every stride; at 10 J a 0.15 m tuck / sweep clears the ground
    and cuts the cost of transport from 2.2 to 1.2 with the same gait, at 14 J (the trunk sits lower) it
    scuffs (max |φ| 2–4°, spring/motor torque 2.3), so the lengths shrink to 0.11 / 0.12 m at 14 J.
    """
    s = float(np.clip((energy - 10.0) / 4.0, 0.0, 1.0))
    return {
        "retraction_rate": 2.0 + s * 3.0,  # [rad/s]
        "retraction_max": 0.25,  # [rad]
        "target_rate": 10.0 if energy >= 12.0 - 1e-9 else float("inf"),  # [rad/s]
        "tuck_length": 0.15 - 0.04 * s,  # [m]
        "sweep_length": 0.15 - 0.03 * s,  # [m]
    }


#: Pronk: below this E^d [J] the planned flight is shorter than ≈ 45 ms (doubled model: 23 ms at 10 J,
#: 38 ms at 11 J, 51 ms at 12 J, 73 ms at 14 J) and :func:`pronk_gain_schedule` uses the short-flight rules.
PRONK_SHORT_FLIGHT_ENERGY = 11.5


def pronk_gain_schedule(energy: float) -> dict[str, Any]:
    """Flight settings of the pronk, scheduled with the energy (step at :data:`PRONK_SHORT_FLIGHT_ENERGY`).

    All four legs swing together, so they must travel from -α_atk to +α_atk within the flight itself.
    Above the threshold (14 J: 73 ms of flight): the trot's :func:`gain_schedule` (tuck / sweep lengths, leg
    retraction; short sweep until the apex, then extend) with a stiffer swing PD than the paper's 4.5
    (K_p = 7 N m/rad up to 12 J, rising to 10 from 13 J; K_v = 0.1) and swing targets rate-limited to
    15 rad/s.  Measured at 14 J (10 s): with the paper's gains the legs reach p_atk late, the trunk lands ≈ 3 cm
    below the planned height and the gait runs at 1.02 m/s, energy RMS error 10 %; with these 1.32 m/s
    (planner 1.38), energy RMS error 3.7 %, max |φ| 1.56°.  At 12 J K_p = 10 pitched the trunk by 8.6°, 7 gives
    1.49°.
    Below it (10 J: 23 ms of flight, the trunk rises < 1 mm) that schedule stalls the gait (measured at
    10 J: 0.12 m/s, stance cut to 30–40 ms): the paper's gains get the legs only about half-way to α_atk, the
    legs extend at the apex while still swinging, and the feet strike the ground ahead of the hips, brake
    the trunk and kick it into a long hop.  The short-flight rules (measured, 10 s: 9.5 J 0.60 m/s, 10 J
    0.71 m/s, 11 J 0.92 m/s; planner 0.57, 0.72, 0.94 m/s):

    * stiffer swing PD (K_p = 30 N m/rad, K_v = 0.2 N m s/rad; ≈ 20 ms to swing the 0.4 rad), no leg
      retraction and no target rate limit;
    * sweep shortened to 0.17 m (clears the ground under the hip; 0.19 m scuffs and stalls; 0.16–0.18 m all
      pronk: shorter legs leave the stance to the springs (spring/motor torque 5.8 at 0.16 m, 4.2 at 0.18 m)
      but the swing motors compress the springs every stride (cost of transport 2.7 vs 1.2), 0.17 m: 5.0,
      1.8), and each leg is extended once it is within
      ``extend_angle_tol`` = 0.05 rad of its attack angle (not at the apex; 0.03–0.08 rad all work);
    * the attack length is cut to what reaches the ground from the hips' current height
      (``fit_attack_length`` = 0): the robot runs ≈ 3–4 mm lower than the reduced model's orbit, and the full
      r_atk would strike the ground with the foot still swinging (measured at 10 J: ±1 mm works, aiming
      2 mm above the ground stalls the gait).

    K_p from 20 to 40 N m/rad gives the same gait (10 J: 0.71–0.73 m/s).
    """
    if energy < PRONK_SHORT_FLIGHT_ENERGY:
        return {
            "kp": 30.0, "kv": 0.2, "retraction_rate": 0.0, "retraction_max": 0.25, "target_rate": float("inf"),
            "tuck_length": 0.15, "sweep_length": 0.17, "extend_angle_tol": 0.05, "fit_attack_length": 0.0,
        }
    kp = 7.0 + 3.0 * float(np.clip(energy - 12.0, 0.0, 1.0))
    return {**gain_schedule(energy), "kp": kp, "kv": 0.1, "target_rate": 15.0, "extend_angle_tol": None,
            "fit_attack_length": None}


@lru_cache(maxsize=4)
def _reduced(pairs_in_stance: int, mu: float):  # type: ignore[no-untyped-def]
    """Reduced model, swing eigenmanifold and planner (cached per process)."""
    from wbc_modes.modes import compute_eigenmanifold
    from wbc_modes.params import SagittalParams
    from wbc_modes.planning import GaitPlanner
    from wbc_modes.reduced.model import ReducedModel

    p = SagittalParams.paper()
    if pairs_in_stance == 2:  # pronk: both diagonal pairs in parallel -> doubled potential (§VI-A)
        p = SagittalParams(m=p.m, I_b=p.I_b, k_alpha=2 * p.k_alpha, k_r=2 * p.k_r, a=p.a, r0=p.r0, g=p.g)
    model = ReducedModel(p)
    man = compute_eigenmanifold(model, mode="swing", energy_range=(8.8, 20.0))
    return model, man, GaitPlanner(model, man, mu=mu)


def build_controller(desc: Any, robot: Any, springs: Any, gait: str, energy: float, direction: int = 1,
                     planner_mu: float = 0.8, **overrides: Any):  # type: ignore[no-untyped-def]
    """The :class:`WholeBodyController` of a scenario (paper gains, clearance / timing settings).

    ``planner_mu`` is the friction margin of the attack-configuration planning (eq. 15, §VI-A: 0.8); the
    QP's cone uses the same value unless ``mu`` is overridden (e.g. ``mu=50`` switches the cone off).
    """
    mu = planner_mu
    from wbc_modes.control.controller import WholeBodyController
    from wbc_modes.control.mode_controller import ModeController

    model, man, planner = _reduced(2 if gait == "pronk" else 1, mu)
    mc_kw = {k: overrides.pop(k) for k in ("K", "D", "gamma", "A") if k in overrides}
    mode = ModeController(model, man, energy, **mc_kw)
    kw: dict[str, Any] = {"gait": gait, "energy": energy, "direction": direction, "mu": mu,
                          "gain_schedule": gain_schedule}
    if gait == "pronk":  # four legs at different lengths: the r_atk stretch rule misfires (issue notes)
        kw["stretch_margin"] = None
        kw["gain_schedule"] = pronk_gain_schedule
    kw.update(overrides)
    return WholeBodyController(robot, springs, mode, planner, **kw)


class RobotScenario(Scenario):
    """Base of the full-robot scenarios (see the module docstring)."""

    name: ClassVar[str] = ""
    gait: ClassVar[str] = "trot"
    default_energy: ClassVar[float] = 10.0
    energy_range: ClassVar[tuple[float, float]] = (8.8, 20.0)
    #: Robots the gait controller and its reduced model (Table I, §VI-A) are made for.
    robots_supported: ClassVar[tuple[str, ...]] = ("elastic_quadruped",)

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
        from wbc_modes.control.flight import leg_ik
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
        if not self.with_springs:
            ctrl_over.setdefault("emulate_springs", JointSprings(self.desc, mode="exact"))
        ctrl_over.setdefault("joint_friction", self.world.config.joint_friction)  # one value for plant and model
        self.ctrl = build_controller(self.desc, self.robot, self.springs, self.gait, self.start_energy,
                                     int(config.direction), **ctrl_over)
        self._target = self.energy  # E^d the ramp is heading for
        self.ctrl.prepare_energies(self._ramp_energies())  # plan now: no 1 s re-planning inside the loop
        # initial state: z = 0.25 m, at rest; first group at q_atk, the others tucked
        c = self.ctrl
        qj = np.array(self.desc.q_fix_joints(), dtype=np.float64)
        first = [c.leg_index(l) for l in c.fsm.scheduled]
        beta_atk, r_atk = c.flight.attack_polar(c.p_atk, 0.0, 0.0)
        for i in range(4):
            if i in first:
                b, r = beta_atk[i], r_atk[i]
            else:
                b, r = c.flight.beta_fix[i], c.flight.tuck_length
            qj[2 * i], qj[2 * i + 1] = leg_ik(b, r, c.flight.knee_signs[i], c.l1, c.l2)
        if self.start == "rest":
            q0 = np.concatenate([[0.0, Z0, 0.0], qj])
            v0 = np.zeros(11)
        else:  # "touchdown": 5 mm above the planned touch-down state, with its velocity (eq. 15)
            plan = c.plan
            q0 = np.concatenate([[0.0, plan.x_b[1] + self.desc.foot_radius + 0.005, 0.0], qj])
            v0 = np.zeros(11)
            v0[:3] = plan.xdot_b
            v0[1] = -math.sqrt(plan.xdot_b[1] ** 2 + 2 * 9.81 * 0.005)
        self.world.reset(q0, v0)
        self.dt = self.world.dt
        self.n_total = round(self.duration / self.dt)
        n = self.n_total + 1
        self._k = 0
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

    def _ramp_energies(self) -> list[float]:
        """Every E^d the start-up ramp and the speed change will visit [J] (same arithmetic as :meth:`step`)."""
        out, cur = [], self.start_energy
        targets = [self.energy] + ([float(self.energy_switch[1])] if self.energy_switch is not None else [])
        for tgt in targets:
            while abs(tgt - cur) > 1e-12:
                cur = cur + float(np.clip(tgt - cur, -self.ramp_per_stride, self.ramp_per_stride))
                out.append(cur)
        return out

    def _energy_at(self, t: float) -> float | None:
        if self.energy_switch is None:
            return None
        ts, e2 = self.energy_switch
        return float(e2) if t >= float(ts) else None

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
        e_new = self._energy_at(st.t)
        if e_new is not None:
            self._target = e_new
        out = self.ctrl.step(st)
        if out.event == "touchdown":  # E^d moves towards its target by at most ramp_per_stride per stride
            cur = self.ctrl.energy_target
            if abs(self._target - cur) > 1e-12:
                step = float(np.clip(self._target - cur, -self.ramp_per_stride, self.ramp_per_stride))
                self.ctrl.set_energy(cur + step)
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
        out["qp_solves"] = int(self.ctrl.qp.n_solves)
        out["qp_saved_failures"] = [str(p) for p in self.ctrl.qp.saved_paths]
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
