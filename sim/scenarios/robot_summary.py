"""The full-robot scenarios' per-tick log and summary (:class:`RobotRunMetrics`, held by
:class:`sim.scenarios.robot.RobotScenario`), assembled from the pure functions of :mod:`sim.metrics`.

Per-tick log: :attr:`RobotScenario.log`, a :class:`sim.metrics.TickLog` with the columns of
:func:`tick_columns` (the former ``log_*`` arrays remain as read-only views of its columns); the summary is
assembled from the functions of :mod:`sim.metrics` on it.

Summary keys (:meth:`RobotScenario.summary`; *new* marks the keys added with :mod:`sim.metrics`).  Always:
``scenario, gait, springs, energy_target, planned_speed`` (*new*: the planner's speed at ``energy_target``
[m/s]), ``requested_speed, duration, sim_time, strides, fell, fall_reason, ticks, wall_time_s,
real_time_factor``, ``spring_estimate`` (the controller's final estimate of the plant's k_α, k_r and r0
over its model's, :mod:`wbc_modes.control.estimation.spring_adapt`; None when it is off), ``actuation_delay_ticks`` (the
actuation delay the controller's swing settings were last made for, :mod:`wbc_modes.control.estimation.delay`; 0
without the estimate) and ``energy_switch`` for a speed change.  With at least 2 ticks in the metrics window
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
  ``None`` for the pitch when the QP tracks it without its passive motion (``QPSettings.passive_axes``: its
  target is then I_b φ̈ = w_φ, which this difference does not measure);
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
* with a planned swing (``controller={"swing_path": true}``): ``swing_path_bound`` — the costs of transport of the
  path chosen at the final E^d (:func:`wbc_modes.control.swing.bounds.path_bound`: ``electrical``, ``abs_work``,
  ``positive_work``, ``copper``, ``max_torque``), beside the measured ``…_swing`` ones; ``None`` where the
  energy has no feasible path (eq. (19) flies);
* speed change: ``speed_before_switch`` (from 2 s to the switch) and ``speed_after_switch`` (from 2 s after it);
* ``stance_duration_mean_s``; ``stance_foot_slip_mean_mm`` / ``_max_mm`` — horizontal travel of the stance feet
  from touch-down to take-off (includes the 5 mm foot sphere rolling: ≈ 4–5 mm is no slip);
* with ``baseline``: ``baseline_no_springs`` (:data:`sim.metrics.BASELINE_KEYS` of the robot without springs),
  ``cot_ratio_baseline_to_elastic``, ``stance_cot_ratio_baseline_to_elastic``,
  ``positive_cot_ratio_baseline_to_elastic``, ``electrical_cot_ratio_baseline_to_elastic``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from .. import metrics as mx
from ..metrics import ColumnSpec

if TYPE_CHECKING:  # pragma: no cover
    from sim.plant import DisturbedPlant
    from wbc_modes.control.controller import WholeBodyController
    from wbc_modes.robot.model import RobotModel

    from ..metrics import TickLog

__all__ = ["TRANSIENT", "RobotRunMetrics", "RunState", "tick_columns"]

#: Metrics ignore this initial transient [s] (paper: "after the small initial transient").
TRANSIENT = 2.0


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
    def get(self: Any) -> np.ndarray:
        col = self.log.column(name)
        return col if cols is None else col[:, cols]

    return property(get, doc=f"``self.log.column({name!r})`` (the per-tick log; rows ``[:self.ticks]`` filled).")


class RunState(NamedTuple):
    """What a run has come to so far (the scenario's, passed to :meth:`RobotRunMetrics.summary`).

    Attributes:
        fell: Whether it fell (or failed); fall_reason: why ("" if not).
        touchdowns: Touch-downs so far.
        wall: Wall time of the run so far [s].
        baseline: The rigid baseline's own summary (``None``: no baseline).
    """

    fell: bool
    fall_reason: str
    touchdowns: int
    wall: float
    baseline: dict[str, Any] | None = None


class RobotRunMetrics:
    """The metrics of a full-robot run: its log, events and controller, given at construction (composition: it
    reads nothing else of the scenario).

    Args:
        name: The scenario's name; gait: its gait; springs: whether the robot has its springs.
        energy: E^d [J]; requested_speed: the ``--speed`` that chose it [m/s] or ``None``; duration: [s].
        dt: The tick [s].
        energy_switch: (t [s], E [J]) of a speed change, or ``None``.
        log: The per-tick log (filled as the run goes).
        ctrl: The controller; robot: its model; plant: the simulator-side disturbances.
        events: (t, event, legs) of each phase event (appended as the run goes).
        slips: (take-off time, max stance-foot slip [m]) (appended as the run goes).
    """

    def __init__(self, *, name: str, gait: str, springs: bool, energy: float, requested_speed: float | None,
                 duration: float, dt: float, energy_switch: tuple[float, float] | None, log: TickLog,
                 ctrl: WholeBodyController, robot: RobotModel, plant: DisturbedPlant,
                 events: list[tuple[float, str, tuple[str, ...]]], slips: list[tuple[float, float]]) -> None:
        self.name, self.gait, self.springs, self.energy = name, gait, springs, energy
        self.requested_speed, self.duration, self.dt, self.energy_switch = requested_speed, duration, dt, energy_switch
        self.log, self.ctrl, self.robot, self.plant, self.events, self.slips = log, ctrl, robot, plant, events, slips
        self._n_delivered = 0  # rows of log["wrench_delivered"] computed so far (lazily, by summary())

    def window(self) -> np.ndarray:
        """Rows of the metrics window (after :data:`TRANSIENT`, or all if the run is shorter than twice it)."""
        return mx.metrics_window(self.log["t"], TRANSIENT)

    def delivered_wrenches(self) -> np.ndarray:
        """``log["wrench_delivered"]`` of the rows so far, computed for the new stance rows (NaN elsewhere).

        The trunk wrench the stance torques add to the passive motion with the stance feet fixed
        (:func:`sim.metrics.delivered_wrench` on M(q) and the stance feet's J_c(q) of each row); for a solved QP
        this is ``M_b (v̇_b − v̇_b,p)`` of its solution.  Computed here, not in the tick, so the tick is not
        slowed by a metric.
        """
        log, n, robot = self.log, len(self.log), self.robot
        col = log.column("wrench_delivered")
        stance, qs, taus = log.column("stance"), log.column("q"), log.column("tau_stance")
        new = np.nonzero(stance[self._n_delivered:n])[0] + self._n_delivered
        for group in np.unique(stance[new]):  # one stacked solve per contact set
            rows = new[stance[new] == group]
            legs = self.ctrl.groups[int(group) - 1]
            tau = np.zeros((rows.size, robot.nv))
            tau[:, 3:] = taus[rows]
            M = np.array([robot.mass_matrix(qs[k]) for k in rows])
            J = np.array([robot.contact_jacobian(qs[k], legs) for k in rows])
            col[rows] = mx.delivered_wrenches(M, J, tau, self.ctrl.reduced.M_b)  # NaN: singular, not counted
        self._n_delivered = n
        return col[:n]

    def summary(self, state: RunState) -> dict[str, Any]:
        """The run's metrics (see the module docstring); valid at any time, also after a fall."""
        log, n = self.log, len(self.log)
        idx = self.window()
        ctrl = self.ctrl
        out: dict[str, Any] = {
            "scenario": self.name,
            "gait": self.gait,
            "springs": self.springs,
            "energy_target": self.energy,
            "planned_speed": float(ctrl.planner.speed(self.energy)),
            "requested_speed": None if self.requested_speed is None else float(self.requested_speed),
            "duration": self.duration,
            "sim_time": float(log["t"][n - 1] + self.dt) if n else 0.0,
            "strides": int(state.touchdowns),
            "fell": bool(state.fell),
            "fall_reason": state.fall_reason or None,
            "ticks": int(n),
            "wall_time_s": float(state.wall),
            "real_time_factor": float(n * self.dt / state.wall) if state.wall > 0 else None,
            "spring_estimate": (dict(zip(("k_alpha", "k_r", "r0"), ctrl.spring_estimate.factors))
                                if ctrl.spring_estimate is not None else None),
            "actuation_delay_ticks": int(ctrl.actuation_delay),
            "estimators": list(ctrl.estimators.names),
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
            w_del = self.delivered_wrenches()[idx][stance]
            ok = np.all(np.isfinite(w_del), axis=1)
            if np.any(ok):
                out.update(mx.wrench_errors(w_del[ok], log["wrench"][idx][stance][ok]))
                if not ctrl.settings.qp.passive_axes[2]:  # the QP's pitch target is I_b φ̈ = w_φ, not Δv̇_b
                    out["wrench_error_rms_Nm"] = None
            solved = log["qp_ok"][idx] & stance  # the QP's own contact forces (a fallback's are the passive ones)
            qp = ctrl.settings.qp
            out.update(mx.bound_active_fraction(log["grf_qp"][idx][solved], log["stance_feet"][idx][solved],
                                                qp.mu, qp.fz_min))
        out.update(mx.qp_statistics(log["qp_ok"], log["qp_solve_time"], log["stance"] > 0,
                                    int(ctrl.qp.solver.n_solves), [str(p) for p in ctrl.qp.solver.saved_paths]))
        out.update(mx.tick_timings(log["tick_time"], log["physics_time"]))
        out.update(mx.motor_work(xb[:, 0], log["power"][idx], log["abs_power"][idx], log["abs_power_stance"][idx],
                                 self.dt, self.robot.total_mass * 9.81))
        out.update(mx.energy_accounting(xb[:, 0], log["tau_motor"][idx], log["joint_power"][idx],
                                        log["stance_joints"][idx], ~stance, self.dt, self.robot.total_mass * 9.81))
        sched = ctrl.path_schedule  # the planned swing's own bound beside the measured swing cost
        if sched is not None:
            from wbc_modes.control.swing.bounds import path_bound

            path = sched(ctrl.energy_target, ctrl.direction)
            out["swing_path_bound"] = (None if path is None else
                                       path_bound(path, ctrl.plan, self.robot.total_mass)._asdict())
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
        if state.baseline is not None:
            out.update(mx.baseline_comparison(out, state.baseline))
        return out
