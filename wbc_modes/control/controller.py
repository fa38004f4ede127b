"""Whole-body controller of the elastic quadruped (paper Fig. 5, §V–VI).

One tick (1 kHz), in one direction only::

    state ─► phase estimate (ContactStateMachine, Fig. 5, on foot-force estimates)
          ─► stance: ModeController (eqs. 16–18) → trunk wrench w = u_st + u_in
                     TorqueQP on the full dynamics (eq. 1 + springs + friction, friction cone μ = 0.8)
             swing / flight legs: eq. (19) PD to the scheduled target (retract / sweep / attack)
          ─► motor torques τ (8,), clipped to the limits

Gaits.  ``"trot"``: the diagonal pairs (FL, HR) and (FR, HL) alternate; each pair is the reduced model's
hind + front leg and carries one copy of U_k (see :mod:`wbc_modes.robot.springs`).  ``"pronk"``: all four
legs together; the reduced model's hind leg is HL + HR and its front leg FL + FR, the two pairs act in
parallel so the trunk sees the doubled potential (reduced model with 2 k_α, 2 k_r: pass a mode controller
and planner built on that model), and the wrench is shared by the four feet through the QP.

Swing schedule (the clearance / timing lessons of the prototypes, see :mod:`wbc_modes.control.flight`):
legs that lift off retract (tuck short); on the other group's touch-down they are released to sweep forward
short at the attack angle; on the other group's take-off they extend to the attack configuration.  In a
pronk every leg sweeps short at the attack angle from take-off to the apex (ż <= 0), then extends to the
attack configuration (extending at once scuffs the hind feet: the trunk is below the touch-down height at
take-off).  Short flights (≈ 20–40 ms, the low-energy pronk): each leg extends once it has swung to within
``extend_angle_tol`` of its attack angle, to an attack length fitted to the hips' height
(``fit_attack_length``), both scheduled with E^d by the scenario.

Phase detection (Fig. 5, §V-A, on the foot sensors or on forces estimated from the joint torques).  Trot,
the paper's rule with the prototypes' timing fixes: touch-down when both feet of the scheduled pair carry
more than δ_z for ``touchdown_dwell``; take-off when one of them stays below δ_z for ``takeoff_dwell`` or a
leg stretches past r_atk, never within ``takeoff_block`` of the touch-down (the impact bounce).  Pronk: the
forces are taken per end (hind / front), and the take-off also fires when the springs' own ground forces
(the QP's passive solution) leave the feasible set — eq. (15)'s take-off point measured on the robot.

Every threshold and gain is a constructor argument; arrays are preallocated and the constant matrices
(the QP's Hessian and inequalities per contact set) built once.  :meth:`WholeBodyController.step` returns a
:class:`ControlOutput` whose terms add up: ``tau_total = tau_motor + tau_spring + tau_friction`` (what the
joints receive), ``tau_motor = tau_stance + tau_swing`` (disjoint legs), ``wrench = u_st + u_in``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import NumericalError, ParameterError
from .flight import FlightController, leg_polar, time_to_touchdown
from .mode_controller import ModeController
from .state_machine import ContactStateMachine
from .torque_qp import TorqueQP, TorqueQPBuilder, TorqueQPWeights, pseudo_inverse_torques

if TYPE_CHECKING:  # pragma: no cover
    from ..planning import GaitPlanner
    from ..robot.model import RobotModel
    from ..robot.springs import JointSprings

__all__ = ["GAITS", "ControlOutput", "WholeBodyController"]

Array = NDArray[np.float64]

GAITS = ("trot", "pronk")


class ControlOutput(NamedTuple):
    """Everything one tick computed (arrays are fresh copies; legs in ``desc.leg_names`` order).

    Attributes:
        t: Time of the state [s].
        tau: Motor torques to apply (8,) [N m] (= ``tau_motor``).
        tau_motor: Motor torques (8,) [N m], ``tau_stance + tau_swing``.
        tau_stance: Motor torques of the stance legs (QP or fallback), zeros elsewhere (8,) [N m].
        tau_swing: Motor torques of the swing legs (eq. 19), zeros on stance legs (8,) [N m].
        tau_spring: Spring torques -∂U_k/∂q at this state (8,) [N m].
        tau_friction: Viscous joint friction -b q̇ (8,) [N m].
        tau_total: Net joint torque ``tau_motor + tau_spring + tau_friction`` (8,) [N m].
        phase: "stance" or "flight" (state machine).
        stance_legs: Legs in stance (empty in flight).
        event: "touchdown", "takeoff" or "" (a transition at this tick).
        wrench: Trunk wrench w (3,) [N, N, N m] (zeros in flight), ``u_st + u_in``.
        u_st: Mode stabilisation (3,), eq. (17).
        u_in: Energy injection (3,), eq. (17).
        u_p: Reduced-model leg actuation (4,) [N m, N, N m, N], eq. (16) (zeros in flight).
        f_k: Reduced-model spring forces f_k(h(x_b)) (4,) (zeros in flight).
        energy: Mechanical energy of the reduced model [J]: in stance E_st of eq. (18) (½ẋ_bᵀM_bẋ_b + m g z over
            the feet + U_k of the stance pairs' joint springs); in flight ½ẋ_bᵀM_bẋ_b + m g z over the ground
            + U_k(p_atk) (the reduced model's legs wait at p_atk), so it is continuous at a planned touch-down.
        energy_target: E^d [J].
        x_b, xdot_b: Trunk pose and twist (3,), (3,).
        foot_forces: Measured / estimated ground forces [F_x, F_z] per leg (4, 2) [N] (the state machine's input).
        grf_qp: QP contact forces per leg (4, 2) [N] (zeros for legs not in stance).
        qp_ok: The QP solved and passed its checks (True in flight: no QP).
        qp_fallback: Fallback used ("" none, "given" = pseudo-inverse, "previous", "zero").
        qp_solve_time: Wall time of the QP solve [s] (0 in flight).
        qp_iterations: ProxQP iterations.
        q_des: Swing targets (8,) [rad] (stance legs: their angles).
        p_atk: Attack configuration used (4,) [α_h, r_h, α_f, r_f].
        tick_time: Wall time of the whole tick [s].
    """

    t: float
    tau: Array
    tau_motor: Array
    tau_stance: Array
    tau_swing: Array
    tau_spring: Array
    tau_friction: Array
    tau_total: Array
    phase: str
    stance_legs: tuple[str, ...]
    event: str
    wrench: Array
    u_st: Array
    u_in: Array
    u_p: Array
    f_k: Array
    energy: float
    energy_target: float
    x_b: Array
    xdot_b: Array
    foot_forces: Array
    grf_qp: Array
    qp_ok: bool
    qp_fallback: str
    qp_solve_time: float
    qp_iterations: int
    q_des: Array
    p_atk: Array
    tick_time: float


class WholeBodyController:
    """Mode controller + torque QP in stance, eq. (19) for swing legs, scheduled by the contact state machine.

    Args:
        robot: Pinocchio model of the robot.
        springs: The joint springs the robot carries (``None``: a robot without springs, k = 0).
        mode_controller: Eqs. (16)–(18) on the reduced model matching the gait (trot: one copy of U_k; pronk:
            doubled potential).
        planner: Gait planner (eq. 15) on the same reduced model (attack configuration, r_atk, TD height).
        gait: "trot" or "pronk".
        energy: Desired energy E^d [J].
        direction: Direction of travel (+1 towards +x).
        mu: Friction coefficient of the QP's cone on the total ground force (§VI-A margin: 0.8).
        fz_min: Minimum normal force per stance foot in the QP [N].
        tau_limits: Motor torque limits (8,) [N m] (default: the description's).
        joint_friction: Viscous joint friction b [N m s/rad] (the world's, paper: 0.025).
        qp_weights: Torque-QP objective weights.
        qp_eps_abs: ProxQP tolerance.
        qp_residual_tol: Accept a QP solution only with a dynamics residual below this [N, N m].
        qp_save_dir: Where failing QPs are saved (``None``: not saved).
        force_threshold: δ_z of the state machine [N].
        touchdown_dwell: Time all scheduled forces must exceed δ_z before touch-down [s].
        takeoff_block: No take-off for this long after a touch-down (the impact bounce) [s].
        takeoff_dwell: A force must stay below δ_z this long to trigger a take-off [s] (the stretch rule acts
            at once).
        stretch_margin: Take-off when a stance leg is longer than r_atk + this [m] (``None``: no stretch rule).
        force_source: "sensor" (the simulator's foot sensors) or "joint_torque" (estimated from the
            previous tick's joint torques through the massless-leg statics λ = -J_legᵀ⁻¹ τ_leg).
        kp, kv: Flight PD gains of eq. (19) [N m/rad], [N m s/rad] (paper: 4.5, 0.1).
        tuck_length, sweep_length: Swing leg lengths [m] (see :mod:`wbc_modes.control.flight`).
        retract_to_q_fix: Retract to the paper's q_fix instead of tucking.
        retraction_rate, retraction_max: Leg retraction [rad/s], [rad].
        target_rate: Largest speed of the swing targets [rad/s] (``inf``: step targets).
        gain_schedule: Optional ``f(E^d) -> dict`` of flight settings (``kp``, ``kv``, ``retraction_rate``,
            ``retraction_max``, ``tuck_length``, ``sweep_length``) applied whenever E^d changes.
        initial_group: Stance group scheduled first.
        contact_rule: How the state machine sees the feet.  "per_foot" (the paper's rule, trot): touch-down
            when every scheduled foot is loaded, take-off when one is unloaded.  "per_end" (pronk): each foot
            reports the largest force of its end (hind / front) at touch-down, and the largest force of the
            whole group at take-off, so one foot landing late or lifting early does not switch the phase.
        takeoff_phase: Also take off when the trunk reaches the planned take-off point of the mode,
            ``s (x - x_mid) >= s x_TO - takeoff_phase_margin`` with ż > 0 (s: direction; the mirror of the
            touch-down state, eq. 15) — the take-off "from the phase of the trunk's motion on the mode".
        takeoff_phase_margin: See ``takeoff_phase`` [m].
        takeoff_feasibility: Also take off (with ż > 0) when the *passive* ground forces of the last tick
            (springs and gravity alone, the QP's λ_p) leave the feasible set ``λ_z >= f_z,min``,
            ``|λ_x| <= μ λ_z`` at some foot: eq. (15)'s definition of the take-off point (the mode leaves the
            feasible arc), measured on the full robot.  Default: on for the pronk.
        extend_angle_tol: Pronk flight: extend each leg from the short sweep to the attack configuration once its
            world-frame angle is within this of α_atk [rad] (``None``: all legs at the apex, ż <= 0).  With a
            planned flight of ≈ 20 ms the apex comes before the legs have swung forward, and extending there
            makes the feet strike the ground ahead of the hips.
        fit_attack_length: Pronk flight: cut each end's attack length to what reaches the ground from the hips'
            current height plus this [m], ``r = min(r_atk, (z_hip - ρ_foot + d) / cos α_atk)`` (``None``: r_atk).
            The robot runs a few mm lower than the reduced model's orbit; with almost no flight the full r_atk
            strikes the ground with the foot still swinging.
            ``gain_schedule`` may also set ``kp``, ``kv``, ``extend_angle_tol`` and ``fit_attack_length``.
        emulate_springs: Baseline without physical springs (``springs=None``): these springs' reduced-model
            wrench ``-∂U_k/∂x_b`` is added to the QP's trunk wrench so that the motors track the same modal
            motion, and their potential is used for the energy.
    """

    def __init__(
        self,
        robot: RobotModel,
        springs: JointSprings | None,
        mode_controller: ModeController,
        planner: GaitPlanner,
        *,
        gait: str = "trot",
        energy: float = 10.0,
        direction: int = 1,
        mu: float = 0.8,
        fz_min: float = 8.0,
        tau_limits: ArrayLike | None = None,
        joint_friction: float = 0.025,
        qp_weights: TorqueQPWeights | None = None,
        qp_eps_abs: float = 1e-9,
        qp_residual_tol: float = 1e-6,
        qp_save_dir: str | None = None,
        force_threshold: float = 5.0,
        touchdown_dwell: float = 0.002,
        takeoff_block: float = 0.03,
        takeoff_dwell: float = 0.003,
        stretch_margin: float | None = 0.0,
        force_source: str = "sensor",
        kp: ArrayLike = 4.5,
        kv: ArrayLike = 0.1,
        tuck_length: float = 0.11,
        sweep_length: float = 0.12,
        retract_to_q_fix: bool = False,
        retraction_rate: float = 0.0,
        retraction_max: float = 0.3,
        target_rate: float = np.inf,
        gain_schedule: Callable[[float], Mapping[str, float]] | None = None,
        initial_group: int = 0,
        emulate_springs: JointSprings | None = None,
        contact_rule: str | None = None,
        takeoff_phase: bool | None = None,
        takeoff_phase_margin: float = 0.0,
        takeoff_feasibility: bool | None = None,
        extend_angle_tol: float | None = None,
        fit_attack_length: float | None = None,
    ) -> None:
        if gait not in GAITS:
            raise ParameterError(f"gait must be one of {GAITS}, got {gait!r}")
        if force_source not in ("sensor", "joint_torque"):
            raise ParameterError(f"force_source must be 'sensor' or 'joint_torque', got {force_source!r}")
        for name, v in (("takeoff_block", takeoff_block), ("takeoff_dwell", takeoff_dwell),
                        ("touchdown_dwell", touchdown_dwell), ("joint_friction", joint_friction)):
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"{name} must be finite and >= 0, got {v!r}")
        self.robot = robot
        self.desc = robot.desc
        self.springs = springs
        if emulate_springs is not None and springs is not None:
            raise ParameterError("emulate_springs is for a robot without springs (springs=None)")
        self.emulate_springs = emulate_springs
        self._energy_springs = springs if springs is not None else emulate_springs
        self.mode = mode_controller
        self.planner = planner
        self.gait = gait
        self.direction = int(direction)
        self.joint_friction = float(joint_friction)
        self.force_source = force_source
        self.takeoff_block = float(takeoff_block)
        self.takeoff_dwell = float(takeoff_dwell)
        self.gain_schedule = gain_schedule
        desc = self.desc
        self.legs: tuple[str, ...] = tuple(desc.leg_names)
        self._leg_idx = {leg: i for i, leg in enumerate(self.legs)}
        self.groups: tuple[tuple[str, ...], ...] = tuple(tuple(g) for g in desc.gaits[gait])
        self._is_front = np.array([desc.legs[n].end == "front" for n in self.legs])
        knee = np.array([1.0 if desc.legs[n].knee_points == "backward" else -1.0 for n in self.legs])
        l1, l2 = robot.legs[self.legs[0]].lengths
        for name in self.legs:  # the swing kinematics (flight.leg_fk / leg_ik) assume this leg design
            leg = robot.legs[name]
            if leg.sigma != 1.0 or leg.u1 != (0.0, -l1) or leg.u2 != (0.0, -l2):
                raise ParameterError(
                    f"WholeBodyController needs straight legs hanging along -z with hip axes along -y and equal "
                    f"links ({l1} m, {l2} m); robot {robot.desc.name!r} leg {name} has sigma = {leg.sigma}, "
                    f"u1 = {leg.u1}, u2 = {leg.u2}"
                )
        self.l1, self.l2 = l1, l2
        self._hip_xz = np.array([robot.legs[n].hip for n in self.legs])  # trunk frame (4, 2)
        self.flight = FlightController(
            knee, self._is_front, desc.q_fix_joints(), kp=kp, kv=kv, tuck_length=tuck_length,
            sweep_length=sweep_length, retract_to_q_fix=retract_to_q_fix, retraction_rate=retraction_rate,
            retraction_max=retraction_max, l1=l1, l2=l2, target_rate=target_rate,
        )
        self.tau_limits = np.array(desc.torque_limit_vector() if tau_limits is None else tau_limits, dtype=np.float64)
        if self.tau_limits.shape != (8,) or np.any(self.tau_limits <= 0):
            raise ParameterError(f"tau_limits must be 8 positive values [N m], got {tau_limits!r}")
        self.fsm = ContactStateMachine(
            self.groups, force_threshold=force_threshold, dwell_time=touchdown_dwell,
            stretch_margin=0.0 if stretch_margin is None else stretch_margin, min_stance_time=takeoff_block,
            initial_phase="flight", initial_group=initial_group,
        )
        self._use_stretch = stretch_margin is not None
        if contact_rule is None:
            contact_rule = "per_end" if gait == "pronk" else "per_foot"
        if contact_rule not in ("per_foot", "per_end"):
            raise ParameterError(f"contact_rule must be 'per_foot' or 'per_end', got {contact_rule!r}")
        self.contact_rule = contact_rule
        self.takeoff_phase = False if takeoff_phase is None else bool(takeoff_phase)
        self.takeoff_feasibility = (gait == "pronk") if takeoff_feasibility is None else bool(takeoff_feasibility)
        self._passive_margin = np.inf  # feasibility margin of the last stance tick's passive forces [N]
        self._mu, self._fz_min = float(mu), float(fz_min)
        self.takeoff_phase_margin = float(takeoff_phase_margin)
        if extend_angle_tol is not None and not (math.isfinite(extend_angle_tol) and extend_angle_tol >= 0):
            raise ParameterError(f"extend_angle_tol must be finite and >= 0 (or None), got {extend_angle_tol!r}")
        self.extend_angle_tol = None if extend_angle_tol is None else float(extend_angle_tol)
        if fit_attack_length is not None and not math.isfinite(fit_attack_length):
            raise ParameterError(f"fit_attack_length must be finite (or None), got {fit_attack_length!r}")
        self.fit_attack_length = None if fit_attack_length is None else float(fit_attack_length)
        self._p_cmd = np.zeros(4)
        self._end_leg = (int(np.argmin(self._is_front)), int(np.argmax(self._is_front)))  # a hind, a front leg
        self.builder = TorqueQPBuilder(mode_controller.model.M_b, mu=mu, fz_min=fz_min, weights=qp_weights)
        self.qp = TorqueQP(eps_abs=qp_eps_abs, residual_tol=qp_residual_tol, save_dir=qp_save_dir)
        self.reduced = mode_controller.model
        self.m_b = float(self.reduced.params.m)
        self.g_acc = float(self.reduced.params.g)
        self.foot_radius = float(desc.foot_radius)
        # joint indices in v for every stance group (hind legs first, then front legs: reduced-model order)
        self._group_hind = {}
        self._group_front = {}
        self._group_act = {}
        for g in self.groups:
            hind = tuple(l for l in g if desc.legs[l].end == "hind")
            front = tuple(l for l in g if desc.legs[l].end == "front")
            if not hind or not front or len(hind) != len(front):
                raise ParameterError(f"stance group {g} needs as many hind as front legs")
            self._group_hind[g], self._group_front[g] = hind, front
            self._group_act[g] = np.array(robot.leg_indices(list(g)), dtype=int)
        # closed-chain pair geometry (J_pq) for the pseudo-inverse fallback, also without springs (k = 0)
        if springs is None and emulate_springs is None:
            from ..robot.springs import JointSprings as _Springs

            self._geometry = _Springs(desc)
        else:
            self._geometry = springs if springs is not None else emulate_springs
        # spring pairs used for the energy: the pairs whose legs are in a group
        self._pairs_of_group = {}
        for g in self.groups:
            self._pairs_of_group[g] = [k for k, pr in enumerate(desc.diagonal_pairs) if set(pr) <= set(g)]
        # preallocated buffers
        self._zeros8 = np.zeros(8)
        self._f_known = np.zeros(robot.nv)
        self._tau_prev_total = np.zeros(8)
        self._est_forces = np.zeros((4, 2))
        self._below_since: float | None = None
        self.n_mode_failures = 0  # stance ticks whose mode controller hit a singular leg geometry
        self.ticks = 0
        self.set_energy(energy)

    # ------------------------------------------------------------------ configuration
    @property
    def energy_target(self) -> float:
        """E^d [J]."""
        return self.mode.energy_target

    def prepare_energies(self, energies: Sequence[float]) -> None:
        """Plan (eq. 15) every energy that :meth:`set_energy` will be given, before the run.

        Planning a new energy refines its orbit (≈ 1 s); the planner caches the plans, so a later
        :meth:`set_energy` inside the 1 kHz loop costs microseconds.
        """
        for e in energies:
            self.planner.touchdown(float(e), self.direction)

    def set_energy(self, energy: float) -> None:
        """Change E^d [J]: re-plans the attack configuration and applies the gain schedule.

        A not yet planned energy costs ≈ 1 s here (see :meth:`prepare_energies`).
        """
        self.mode.energy_target = energy
        self.plan = self.planner.touchdown(self.mode.energy_target, self.direction)
        self.p_atk = np.asarray(self.plan.p_atk, dtype=np.float64).copy()
        self.fsm.set_attack_length(float(self.plan.r_atk))
        # trunk height at touch-down over the foot centres (manifold frame: feet at z = 0)
        self.z_td = float(self.plan.x_b[1]) + self.foot_radius
        self._U_atk = float(self.reduced.potential_p(self.p_atk))
        if self.gain_schedule is not None:
            s = dict(self.gain_schedule(self.mode.energy_target))
            self.flight.set_gains(s.pop("kp", None), s.pop("kv", None))
            for k in ("retraction_rate", "retraction_max", "tuck_length", "sweep_length", "target_rate"):
                if k in s:
                    setattr(self.flight, k, float(s.pop(k)))
            for k in ("extend_angle_tol", "fit_attack_length"):  # pronk flight rules (None: off)
                if k in s:
                    val = s.pop(k)
                    setattr(self, k, None if val is None else float(val))
            if s:
                raise ParameterError(f"unknown gain_schedule keys {sorted(s)}")

    def reset(self, t: float = 0.0) -> None:
        """Start in flight with the first group at the attack configuration and the others retracted.

        Clears every run-dependent state (rate limiter, take-off dwell, previous torques, tick count), so a
        controller can be reused for a new run from ``t``.
        """
        self.fsm.reset("flight", t, group_index=self.fsm.group_index)
        self.flight.reset()
        self._set_flight_schedule(t, initial=True)
        self.qp.reset()
        self._passive_margin = np.inf
        self._tau_prev_total[:] = 0.0
        self._below_since = None
        self.ticks = 0
        self.n_mode_failures = 0

    def _set_flight_schedule(self, t: float, initial: bool = False) -> None:
        sched = self.fsm.scheduled
        idx_s = [self._leg_idx[l] for l in sched]
        self.flight.schedule.set(idx_s, "attack", t)
        if initial:
            others = [i for i in range(4) if i not in idx_s]
            self.flight.schedule.set(others, "retract", t)

    # ------------------------------------------------------------------ helpers
    def _leg_lengths(self, qj: Array) -> Array:
        _, r = leg_polar(qj[0::2], qj[1::2], self.l1, self.l2)
        return r

    def _fitted_attack(self, q: Array) -> Array:
        """p_atk with each end's leg length cut to reach the ground from the hips' current height.

        ``r_e = min(r_atk,e, (z_hip,e - ρ + d) / cos α_atk,e)`` with ρ the foot radius and d =
        ``fit_attack_length`` [m]: when the trunk runs lower than the reduced model's orbit (leg masses,
        motors), the feet land at the attack angle without striking the ground while still swinging.
        """
        p = self._p_cmd
        p[:] = self.p_atk
        c, s = math.cos(q[2]), math.sin(q[2])
        for k, i in ((1, self._end_leg[0]), (3, self._end_leg[1])):
            hx, hz = self._hip_xz[i]
            z_hip = q[1] + s * hx + c * hz
            ca = math.cos(p[k - 1])
            if ca > 1e-6:
                p[k] = min(p[k], (z_hip - self.foot_radius + self.fit_attack_length) / ca)
        return p

    def _foot_rel_x(self, qj: Array, i: int) -> float:
        """Trunk-frame x of leg i's foot relative to its hip [m] (planar 2-link kinematics)."""
        t1, t2 = qj[2 * i], qj[2 * i + 1]
        return self.l1 * math.sin(t1) + self.l2 * math.sin(t1 + t2)

    def _foot_rel_z(self, qj: Array, i: int) -> float:
        """Trunk-frame z of leg i's foot relative to its hip [m]."""
        t1, t2 = qj[2 * i], qj[2 * i + 1]
        return -self.l1 * math.cos(t1) - self.l2 * math.cos(t1 + t2)

    def _foot_x(self, q: Array, leg: str) -> float:
        """World x of a foot centre from the planar leg kinematics [m]."""
        i = self._leg_idx[leg]
        f, _ = self.robot.legs[leg].fk(q[3 + 2 * i:5 + 2 * i])
        c, s = math.cos(q[2]), math.sin(q[2])
        return float(q[0] + c * f[0] - s * f[1])

    def _estimate_forces(self, q: Array) -> Array:
        """Ground force on each foot from the joint torques of the previous tick (massless-leg statics)."""
        phi = q[2]
        c, s = math.cos(phi), math.sin(phi)
        R = np.array([[c, -s], [s, c]])
        out = self._est_forces
        for i, leg in enumerate(self.legs):
            _, J = self.robot.legs[leg].fk(q[3 + 2 * i:5 + 2 * i])
            Jw = R @ J
            try:
                out[i] = -np.linalg.solve(Jw.T, self._tau_prev_total[2 * i:2 * i + 2])
            except np.linalg.LinAlgError:
                out[i] = 0.0
        return out

    def _energy_of(self, q: Array, v: Array, group: tuple[str, ...], feet_z: float) -> float:
        """½ ẋ_bᵀ M_b ẋ_b + m g (z - z_feet) + U_k of the group's pairs [J] (eq. 18; continuous at touch-down)."""
        Mb = self.reduced.M_b
        vb = v[:3]
        e = 0.5 * float(vb @ Mb @ vb) + self.m_b * self.g_acc * (q[1] - feet_z)
        spr = self._energy_springs
        if spr is not None:
            qj = q[3:]
            for k in self._pairs_of_group[group]:
                e += float(spr.pairs[k].potential_exact(qj[spr.pair_indices[k]]))
        return e

    # ------------------------------------------------------------------ the tick
    def step(self, state: object) -> ControlOutput:
        """One control tick from a :class:`sim.world.RobotState`-like object (t, q, v, foot_forces).

        Returns:
            :class:`ControlOutput` (``.tau`` goes to ``world.apply``).
        """
        t0 = time.perf_counter()
        t = float(state.t)  # type: ignore[attr-defined]
        q = np.asarray(state.q, dtype=np.float64)  # type: ignore[attr-defined]
        v = np.asarray(state.v, dtype=np.float64)  # type: ignore[attr-defined]
        qj, vj = q[3:], v[3:]
        if self.force_source == "sensor":
            forces = np.asarray(state.foot_forces, dtype=np.float64)  # type: ignore[attr-defined]
        else:
            forces = self._estimate_forces(q)
        if self.ticks == 0:
            self.reset(t)
        self.ticks += 1
        fz = {leg: float(forces[i, 1]) for i, leg in enumerate(self.legs)}
        if self.contact_rule == "per_end":
            f_end = {e: max(float(forces[i, 1]) for i, l in enumerate(self.legs) if self.desc.legs[l].end == e)
                     for e in ("hind", "front")}
            f_all = max(f_end.values())
        r_legs = self._leg_lengths(qj)
        # ---- phase estimate (Fig. 5) with the take-off dwell on low force
        event = ""
        fsm = self.fsm
        if fsm.in_stance:
            if self.contact_rule == "per_end":  # the dwell watches the same force the take-off rule uses
                low = f_all < fsm.force_threshold
            else:
                low = any(fz[l] < fsm.force_threshold for l in fsm.scheduled)
            if low:
                if self._below_since is None:
                    self._below_since = t
            else:
                self._below_since = None
            lengths = {l: float(r_legs[self._leg_idx[l]]) for l in fsm.scheduled} if self._use_stretch else None
            # the force rule only after the dwell; the stretch rule at once
            force_ok = self._below_since is not None and (t - self._below_since) >= self.takeoff_dwell - 1e-12
            fz_sm = fz if force_ok else {l: max(fz[l], fsm.force_threshold) for l in fz}
            if self.contact_rule == "per_end":
                fz_sm = {l: (f_all if force_ok else max(f_all, fsm.force_threshold)) for l in fz}
            if self.takeoff_phase and v[1] > 0.0:
                feet_x = [self._foot_x(q, l) for l in fsm.scheduled]
                xi = q[0] - 0.5 * (min(feet_x) + max(feet_x))
                d = self.direction
                if d * xi >= d * float(self.plan.x_b_takeoff[0]) - self.takeoff_phase_margin:
                    fz_sm = {l: 0.0 for l in fz}  # the trunk reached the planned take-off point
            if (self.takeoff_feasibility and v[1] > 0.0 and self._passive_margin < 0.0
                    and t - fsm.t_phase_start >= self.takeoff_block - 1e-12):
                fz_sm = {l: 0.0 for l in fz}  # the springs alone would leave the feasible set: take off
            ev = fsm.update(t, fz_sm, lengths)
        else:
            if self.contact_rule == "per_end":
                fz = {l: f_end[self.desc.legs[l].end] for l in fz}
            ev = fsm.update(t, fz, None)
        if ev is not None:
            event = ev.kind
            self._passive_margin = np.inf
            self._below_since = None
            g = ev.legs
            idx = [self._leg_idx[l] for l in g]
            if ev.kind == "touchdown":
                self.flight.schedule.set(idx, "stance", t)
                others = [i for i in range(4) if i not in idx]
                rel = [i for i in others if self.flight.schedule.mode[i] == "retract"]
                self.flight.schedule.set(rel, "sweep", t)  # release the next group toward q_atk
            else:  # take-off
                if self.gait == "pronk":  # short at the attack angle until the apex, then extend
                    self.flight.schedule.set(idx, "sweep", t)
                else:
                    self.flight.schedule.set(idx, "retract", t)
                    self._set_flight_schedule(t)
        if self.gait == "pronk" and not fsm.in_stance:
            modes = self.flight.schedule.mode
            if self.extend_angle_tol is None:  # extend at the apex
                sw = [i for i in range(4) if modes[i] == "sweep"] if v[1] <= 0.0 else []
            else:  # extend each leg once it has swung to within extend_angle_tol of its attack angle
                sw = []
                for i in range(4):
                    if modes[i] != "sweep":
                        continue
                    a_atk = float(self.p_atk[2] if self._is_front[i] else self.p_atk[0])
                    b_i = math.atan2(self._foot_rel_x(qj, i), -self._foot_rel_z(qj, i))
                    if math.copysign(1.0, a_atk) * (b_i + q[2] - a_atk) >= -self.extend_angle_tol:
                        sw.append(i)
            if sw:
                self.flight.schedule.set(sw, "attack", t)
        stance = fsm.scheduled if fsm.in_stance else ()
        # ---- known torques
        tau_spring = self.springs.torques(qj) if self.springs is not None else self._zeros8.copy()
        tau_fric = -self.joint_friction * vj
        # ---- swing legs: eq. (19)
        t_td = time_to_touchdown(q[1], v[1], self.z_td, self.g_acc) if not stance else 0.0
        p_fly = self.p_atk
        if self.fit_attack_length is not None and not stance:
            p_fly = self._fitted_attack(q)
        tg = self.flight.targets(qj, p_fly, q[2], t_td, t)
        tau_fly = self.flight.torques(qj, vj, tg.q_des, -tau_spring)  # f_k = ∂U/∂q = -τ_spring
        swing_mask = np.ones(8, dtype=bool)
        for l in stance:
            i = self._leg_idx[l]
            swing_mask[2 * i:2 * i + 2] = False
        tau_swing = np.where(swing_mask, np.clip(tau_fly, -self.tau_limits, self.tau_limits), 0.0)
        tau_stance = np.zeros(8)
        z3 = np.zeros(3)
        wrench, u_st, u_in, u_p, f_k = z3, z3, z3, np.zeros(4), np.zeros(4)
        grf_qp = np.zeros((4, 2))
        qp_ok, qp_fb, qp_time, qp_it = True, "", 0.0, 0
        if stance:
            hind, front = self._group_hind[stance], self._group_front[stance]
            feet_legs = hind + front
            dyn = self.robot.compute(q, v, feet_legs)
            nh = len(hind)
            fh = dyn.foot_pos[:nh].mean(axis=0)
            ff = dyn.foot_pos[nh:].mean(axis=0)
            feet = np.array([fh, ff])
            try:
                cmd = self.mode(q[:3], v[:3], feet)
                wrench, u_st, u_in, u_p = cmd.wrench, cmd.u_st, cmd.u_in, cmd.u_p
            except NumericalError:  # singular leg geometry: ask nothing of the legs this tick (counted)
                self.n_mode_failures += 1
            p_now = self.reduced.h(q[:3], feet)
            f_k = self.reduced.spring_forces_p(p_now)
            if self.emulate_springs is not None:  # baseline: the motors also provide the springs' wrench
                wrench = wrench + self.reduced.spring_force_xb(q[:3], feet)
            act = self._group_act_ordered(feet_legs)
            fk_gen = self._f_known
            fk_gen[:3] = 0.0
            fk_gen[3:] = tau_spring + tau_fric + tau_swing
            prob = self.builder.build(dyn.M, dyn.h, dyn.J, dyn.Jdot_v, fk_gen, act, wrench,
                                      self.tau_limits[act - 3], key=feet_legs)
            lp = prob.lam_passive
            self._passive_margin = float(np.min(np.minimum(lp[1::2] - self._fz_min,
                                                           self._mu * lp[1::2] - np.abs(lp[0::2]))))
            sol = self.qp.solve(prob, fallback_tau=lambda: self._pseudo_inverse(qj, u_p, stance, act))
            tau_stance[act - 3] = sol.tau
            for k, l in enumerate(feet_legs):
                grf_qp[self._leg_idx[l]] = sol.lam[2 * k:2 * k + 2]
            qp_ok, qp_fb, qp_time, qp_it = sol.ok, sol.fallback, sol.solve_time, sol.iterations
            energy = self._energy_of(q, v, stance, float(feet[:, 1].mean()))
        else:  # flight: the reduced model's legs are at p_atk, so its energy is E_flight + U_k(p_atk)
            vb = v[:3]
            energy = (0.5 * float(vb @ self.reduced.M_b @ vb) + self.m_b * self.g_acc * (q[1] - self.foot_radius)
                      + self._U_atk)
        tau_motor = tau_stance + tau_swing
        tau_total = tau_motor + tau_spring + tau_fric
        self._tau_prev_total[:] = tau_total
        return ControlOutput(
            t=t, tau=tau_motor.copy(), tau_motor=tau_motor, tau_stance=tau_stance, tau_swing=tau_swing,
            tau_spring=np.array(tau_spring), tau_friction=tau_fric, tau_total=tau_total, phase=fsm.phase,
            stance_legs=tuple(stance), event=event, wrench=np.array(wrench), u_st=np.array(u_st),
            u_in=np.array(u_in), u_p=np.array(u_p), f_k=np.array(f_k), energy=float(energy),
            energy_target=self.mode.energy_target, x_b=q[:3].copy(), xdot_b=v[:3].copy(),
            foot_forces=np.array(forces), grf_qp=grf_qp, qp_ok=qp_ok, qp_fallback=qp_fb, qp_solve_time=qp_time,
            qp_iterations=qp_it, q_des=tg.q_des, p_atk=self.p_atk.copy(), tick_time=time.perf_counter() - t0,
        )

    def leg_index(self, leg: str) -> int:
        """Index of ``leg`` in the controller's leg order (rows of ``foot_forces``, pairs of the joint vector)."""
        return self._leg_idx[leg]

    def _pseudo_inverse(self, qj: Array, u_p: Array, stance: tuple[str, ...], act: Array) -> Array:
        """The QP's fallback, the paper's τ_st = J_pqᵀ u_p (§VI-C, eq. 16), clipped to the torque limits.

        Each diagonal pair in stance carries an equal share of u_p through its own closed-chain Jacobian
        J_pq = ∂p/∂q (two pairs in the pronk); computed only when a QP fails.
        """
        pairs = self._pairs_of_group[stance]
        tau8 = np.zeros(8)
        for k in pairs:
            geo = self._geometry.pair_geometry(qj, k)
            tau8[self._geometry.pair_indices[k]] += pseudo_inverse_torques(geo.dp_dq, u_p / len(pairs))
        lim = self.tau_limits[act - 3]
        return np.clip(tau8[act - 3], -lim, lim)

    def _group_act_ordered(self, feet_legs: Sequence[str]) -> Array:
        key = ("act",) + tuple(feet_legs)
        a = self._group_act.get(key)  # type: ignore[arg-type]
        if a is None:
            a = np.array(self.robot.leg_indices(list(feet_legs)), dtype=int)
            self._group_act[key] = a  # type: ignore[index]
        return a
