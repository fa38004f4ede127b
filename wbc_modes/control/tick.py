"""What flows through one controller tick: the state it reads, what it computes once, what it returns.

* :class:`RobotState` — the protocol of the controller's input (``sim.world.RobotState`` satisfies it, so does
  any object with these attributes, e.g. a real robot's estimator output);
* :class:`TickState` — the per-tick quantities computed once at the start of a tick and handed down the
  pipeline (joint split, forces, spring and friction torques, leg polar coordinates);
* :class:`ControlOutput` — everything the tick computed; its terms add up (tested):
  ``tau_total = tau_motor + tau_spring + tau_friction``, ``tau_motor = tau_stance + tau_swing`` (disjoint
  legs), ``wrench = u_st + u_in + u_k``.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover
    from .phase.state_machine import ContactEvent

__all__ = ["ControlOutput", "PhaseResult", "RobotState", "StanceResult", "TickState", "TickTorques", "control_output"]

Array = NDArray[np.float64]


class RobotState(Protocol):
    """The controller's input at one tick (legs in the description's order).

    Attributes:
        t: Time [s].
        q: Generalised positions [x, z, φ, q_joints (8)] (11,) [m, m, rad, rad].
        v: Generalised velocities (11,).
        foot_forces: Ground force on each foot [F_x, F_z] (4, 2) [N] (sensors; ignored with
            ``force_source="joint_torque"``).
    """

    @property
    def t(self) -> float: ...

    @property
    def q(self) -> Array: ...

    @property
    def v(self) -> Array: ...

    @property
    def foot_forces(self) -> Array: ...


class TickState(NamedTuple):
    """Per-tick quantities, computed once by :meth:`WholeBodyController.step` and handed down.

    Attributes:
        t: Time [s].
        q, v: Generalised positions and velocities (11,).
        qj, vj: Joint angles and rates (8,) (views of q, v).
        forces: Ground forces per foot (4, 2) [N] (the phase estimator's input).
        beta, r: Trunk-frame polar coordinates of every leg (4,), (4,) [rad], [m].
        tau_spring: Spring torques -∂U_k/∂q (8,) [N m].
        tau_friction: Viscous joint friction -b q̇ (8,) [N m].
    """

    t: float
    q: Array
    v: Array
    qj: Array
    vj: Array
    forces: Array
    beta: Array
    r: Array
    tau_spring: Array
    tau_friction: Array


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
        phase: "stance" or "flight".
        stance_legs: Legs in stance (empty in flight): the feet on the ground of the stance group.
        event: "touchdown", "takeoff" or "" (a transition at this tick).
        event_reason: Why the transition happened (the take-off rule's name, "force" for a touch-down).
        wrench: Trunk wrench the QP realises (3,) [N, N, N m] (zeros in flight), ``u_st + u_in + u_k``.
        u_st: Mode stabilisation (3,), eq. (17).
        u_in: Energy injection (3,), eq. (17).
        u_p: Reduced-model leg actuation (4,) [N m, N, N m, N], eq. (16) (zeros in flight).
        f_k: Reduced-model spring forces f_k(h(x_b)) (4,) (zeros in flight).
        energy: Mechanical energy of the reduced model [J]: in stance E_st of eq. (18); in flight
            ½ẋ_bᵀM_bẋ_b + m g z over the ground + U_k(p_atk), continuous at a planned touch-down.
        energy_target: E^d [J].
        x_b, xdot_b: Trunk pose and twist (3,), (3,).
        foot_forces: Measured / estimated ground forces [F_x, F_z] per leg (4, 2) [N].
        grf_qp: QP contact forces per leg (4, 2) [N] (zeros for legs not in stance).
        qp_ok: The QP solved and passed its checks (True in flight: no QP).
        qp_fallback: Fallback used ("" none, "given" = pseudo-inverse, "previous", "zero").
        qp_solve_time: Wall time of the QP solve [s] (0 in flight).
        qp_iterations: ProxQP iterations.
        q_des: Swing targets (8,) [rad] (stance legs: their angles).
        p_atk: Attack configuration used (4,) [α_h, r_h, α_f, r_f].
        tick_time: Wall time of the whole tick [s].
        u_k: The springs' share of the wrench (3,): the reduced model's spring wrench the motors supply — all
            of it for the baseline without springs, the model's minus the estimated plant's for the elastic
            robot (``ControllerSettings.spring_matching``); zeros otherwise and in flight.
        ground: The ground estimate under the trunk [z_g, slope, roughness] (3,).
        stance_group: The stance group scheduled (empty in flight): ``stance_legs`` plus, in single support
            (``ContactSettings.single_support_after``), its legs still landing.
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
    event_reason: str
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
    u_k: Array
    ground: Array
    stance_group: tuple[str, ...] = ()


class StanceResult(NamedTuple):
    """What the stance stage of one tick computed (:class:`~wbc_modes.control.stance.StanceController`)."""

    tau_stance: Array
    wrench: Array
    u_st: Array
    u_in: Array
    u_p: Array
    f_k: Array
    grf_qp: Array
    qp_ok: bool
    qp_fallback: str
    qp_solve_time: float
    qp_iterations: int
    energy: float
    u_k: Array


class PhaseResult(NamedTuple):
    """The phase stage's result: this tick's event and the legs on the ground.

    Attributes:
        event: The touch-down / take-off of this tick, or ``None``.
        phase: ``"stance"`` or ``"flight"`` after it.
        stance: The legs on the ground (the group less its late legs in single support; empty in flight).
        group: The stance group (empty in flight).
        terms: The group's stance terms (M, h, J, ...) the phase rules computed this tick, reused by the stance
            stage (``None``: none computed, or the legs changed).
    """

    event: ContactEvent | None
    phase: str
    stance: tuple[str, ...]
    group: tuple[str, ...]
    terms: Any


class TickTorques(NamedTuple):
    """The tick's joint torques (8,) [N m]: stance (QP), swing (eq. 19), their sum sent to the motors, and what
    the plant receives with the springs and friction."""

    stance: Array
    swing: Array
    motor: Array
    total: Array


def control_output(tick: TickState, phase: PhaseResult, stance: StanceResult | None, torques: TickTorques,
                   q_des: Array, energy: float, energy_target: float, p_atk: Array, ground: Array,
                   t0: float) -> ControlOutput:
    """The tick's :class:`ControlOutput`, assembled from the stage results (zeros for the stance terms in flight).

    Args:
        tick: The sensed state.
        phase: The phase stage's result.
        stance: The stance stage's result (``None`` in flight).
        torques: The tick's torques.
        q_des: The swing stage's joint targets (8,) [rad].
        energy: The energy reported this tick [J]; energy_target: E^d [J].
        p_atk: The attack configuration (4,).
        ground: [z_g(x_b), slope, roughness] of the ground estimate.
        t0: The tick's start (``time.perf_counter()``).
    """
    z3 = np.zeros(3)
    ev, st = phase.event, stance
    return ControlOutput(
        t=tick.t, tau=torques.motor.copy(), tau_motor=torques.motor, tau_stance=np.array(torques.stance),
        tau_swing=torques.swing, tau_spring=np.array(tick.tau_spring), tau_friction=tick.tau_friction,
        tau_total=torques.total, phase=phase.phase, stance_legs=tuple(phase.stance),
        event=ev.kind if ev is not None else "", event_reason=ev.reason if ev is not None else "",
        wrench=st.wrench if st else z3, u_st=st.u_st if st else z3, u_in=st.u_in if st else z3,
        u_p=st.u_p if st else np.zeros(4), f_k=st.f_k if st else np.zeros(4), energy=float(energy),
        energy_target=energy_target, x_b=tick.q[:3].copy(), xdot_b=tick.v[:3].copy(),
        foot_forces=np.array(tick.forces), grf_qp=st.grf_qp if st else np.zeros((4, 2)),
        qp_ok=st.qp_ok if st else True, qp_fallback=st.qp_fallback if st else "",
        qp_solve_time=st.qp_solve_time if st else 0.0, qp_iterations=st.qp_iterations if st else 0,
        q_des=q_des, p_atk=p_atk.copy(), tick_time=time.perf_counter() - t0, u_k=st.u_k if st else z3,
        ground=ground, stance_group=tuple(phase.group) if phase.group else tuple(phase.stance),
    )
