"""Standing on four feet, the hop that starts a gait from it, and the catch that ends one in it.

The posture's trunk wrench replaces the mode controller's in the same stance stage (the torque QP on the full
robot, its friction cones and torque limits, :class:`~wbc_modes.control.stance.StanceController`)::

    x_eq(feet):  ∂U_k/∂x_b (x_eq, feet) + g(z) = 0         the springs' static equilibrium over the feet (eq. 7)
    w_hold = −M_b (K (x_b − x_eq) + D ẋ_b)                 stand: a PD about it (at x_eq the motors give nothing)
    w_pump = w_hold with its z row m a_p sgn(ż)             hop: the vertical spring-mass pumped in phase with ż
             while E_st < E_hop, 0 after                       (a crouch, sgn = −1, while |ż| < ż_min), released
                                                               once it holds E_hop

with the four legs' doubled potential (the pronk's reduced model: both pairs carry the trunk) and E_st of eq. (18).
The hop's energy E_hop is the trunk at rest at the gait's start height (the description's ``start_height``): the
state every gait already starts from, so that a start from standing hands the gait the start it is made for.
Legs not on the ground (a landing, the flight of a hop, the swing legs of a catch) are placed: their feet under
their hips, at the height of the loaded feet (eq. (19)'s PD to that configuration, with the springs' feed-forward).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..._validate import positive
from ...errors import NumericalError, ParameterError
from ...robot.kinematics import leg_polar_scalar
from ..mode_controller import PAPER_GAINS, ModeCommand, weighted_distribution
from ..stance import StanceController
from ..tick import ControlOutput, PhaseResult, TickState, TickTorques, control_output

if TYPE_CHECKING:  # pragma: no cover
    from ...reduced.model import ReducedModel
    from ..controller import WholeBodyController
    from ..tick import RobotState

__all__ = ["Posture", "PostureSettings", "PostureWrench", "static_equilibrium"]

Array = NDArray[np.float64]


def _triple(value: object, name: str) -> tuple[float, float, float]:
    try:
        t = tuple(float(v) for v in value)  # type: ignore[attr-defined]
    except TypeError:
        raise ParameterError(f"PostureSettings.{name} must be three numbers (x, z, φ), got {value!r}") from None
    if len(t) != 3 or not all(math.isfinite(v) and v > 0 for v in t):
        raise ParameterError(f"PostureSettings.{name} must be three finite numbers > 0 (x, z, φ), got {value!r}")
    return t  # type: ignore[return-value]


@dataclass(frozen=True)
class PostureSettings:
    """The standing posture's gains and the hop's push.

    Attributes:
        stiffness: K of the hold, (x, z, φ) [1/s²]: the trunk's added stiffness about the springs' equilibrium.
        damping_ratio: ζ of the hold on every axis: D_i = 2 ζ ω_i with ω_i² = K_i + K_s,ii / M_b,ii, K_s the
            springs' stiffness at the equilibrium (the reduced model's ∂²U_k/∂x_b²): a landing's vertical and
            forward speed are taken out without the springs bouncing the trunk back up.
        pump_acceleration: The hop's vertical push m a_p as a fraction of g: the QP's friction cone and torque
            limits clip it, the spring-mass makes it resonant.
        pump_speed_min: Below this |ż| [m/s] the hop crouches (there is no phase to pump in yet).
        loaded_force: A foot joins the QP's contacts above this normal force [N]: a touch, well below the gaits'
            δ_z, so that a placed leg is loaded by the QP's least normal force (``QPSettings.fz_min``) rather
            than by its own PD.
        settle_speed: Standing is reached when |ẋ| is below this [m/s] with all four feet loaded.
        place_depth: A leg off the ground is aimed this far below the loaded feet [m], so that it presses until it
            carries (its PD alone cannot load a foot aimed at the ground's surface).
    """

    stiffness: tuple[float, float, float] = (25.0, 100.0, 100.0)  # [1/s²]
    damping_ratio: float = 1.0
    pump_acceleration: float = 1.5  # [g]
    pump_speed_min: float = 0.02  # [m/s]
    loaded_force: float = 1.0  # [N]
    settle_speed: float = 0.02  # [m/s]
    place_depth: float = 0.01  # [m]

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffness", _triple(self.stiffness, "stiffness"))
        for name in ("damping_ratio", "pump_acceleration", "pump_speed_min", "loaded_force", "settle_speed",
                     "place_depth"):
            positive(getattr(self, name), f"PostureSettings.{name}")


def static_equilibrium(model: ReducedModel, feet: Array, guess: Array | None = None, *, tol: float = 1e-10,
                       max_iter: int = 50) -> Array:
    """The level trunk (φ = 0) the springs carry over ``feet`` at rest: the x and z rows of ∂U_k/∂x_b + g(z) = 0
    (eq. 7 with ẍ_b = 0); the pitch moment the springs leave there is the motors' (the posture holds φ = 0).

    Newton's method on the reduced model's spring gradient and stiffness (``spring_gradient_and_stiffness``),
    from above the feet's midpoint at the model's upright equilibrium height.

    Args:
        model: The reduced model (the pronk's: four legs, the doubled potential).
        feet: [[x_h, z_h], [x_f, z_f]] the ends' feet midpoints [m].

    Raises:
        NumericalError: no equilibrium with both legs' radial springs compressed (they cannot carry the trunk
            over these feet).
    """
    f = np.asarray(feet, dtype=np.float64)
    x0 = np.array([0.5 * (f[0, 0] + f[1, 0]), model.params.z_eq + 0.5 * (f[0, 1] + f[1, 1]), 0.0])
    x = x0.copy() if guess is None else np.array([guess[0], guess[1], 0.0], dtype=np.float64)
    g = model.gravity_force
    r0 = float(model.params.r0)
    for _ in range(max_iter):
        grad, K = model.spring_gradient_and_stiffness(x, f)
        res = (grad + g)[:2]
        if float(np.max(np.abs(res))) < tol:
            p = model.h(x, f)
            if abs(x[0] - x0[0]) < r0 and 0.0 < p[1] < r0 and 0.0 < p[3] < r0:  # both legs carry, compressed
                return x
            break
        try:
            x[:2] = x[:2] - np.linalg.solve(K[:2, :2], res)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(x)):
            break
    raise NumericalError(f"no static equilibrium of the springs over the feet {f.tolist()} (Newton did not converge)")


class PostureWrench:
    """The posture's trunk wrench (see the module docstring), in the mode controller's place in the stance stage.

    Args:
        model: The reduced model of four legs on the ground (the pronk's).
        settings: Gains and the hop's push.
        A: Eq. (16)'s GRF weight (4, 4), the mode controller's (default: the paper's).
    """

    def __init__(self, model: ReducedModel, settings: PostureSettings, A: np.ndarray | None = None) -> None:
        self.model = model
        self.settings = settings
        self.K = np.array(settings.stiffness)
        self.D = np.zeros(3)  # [1/s], from the springs' stiffness at the equilibrium (:meth:`equilibrium`)
        self._A_inv = np.linalg.inv(PAPER_GAINS["A"] if A is None else A)
        self._m = float(model.params.m)
        self._g = float(model.params.g)
        self._Mb = np.diag(model.M_b).copy()  # [kg, kg, kg m²]
        #: ``"hold"`` (stand), ``"pump"`` (hop to :attr:`hop_energy`).
        self.mode = "hold"
        self.hop_energy = math.inf  # [J]
        self.x_eq: Array | None = None
        self._feet_key: tuple[float, ...] | None = None

    def equilibrium(self, feet: Array) -> Array:
        """The springs' static equilibrium over ``feet`` (cached while the feet stay within 1 mm)."""
        key = tuple(round(c, 3) for c in np.asarray(feet).ravel().tolist())
        if self.x_eq is None or key != self._feet_key:
            self.x_eq = static_equilibrium(self.model, feet, self.x_eq)
            self._feet_key = key
            k_s = np.diag(self.model.stiffness(self.x_eq, feet)) / np.diag(self.model.M_b)
            self.D = 2.0 * self.settings.damping_ratio * np.sqrt(self.K + np.maximum(k_s, 0.0))
        return self.x_eq

    def __call__(self, x_b: Array, xdot_b: Array, feet: Array, energy_target: float | None = None) -> ModeCommand:
        """The wrench at one state (the mode controller's call in the stance stage; p and H of eqs. 5–6 once, in
        floats: ``ReducedModel.leg_terms``)."""
        q = np.asarray(x_b, dtype=np.float64)
        v = np.asarray(xdot_b, dtype=np.float64)
        f = np.asarray(feet, dtype=np.float64)
        x_eq = self.equilibrium(f)
        u_st = -self._Mb * (self.K * (q - x_eq) + self.D * v)  # M_b is diagonal
        u_in = np.zeros(3)
        pl, Hl = self.model.leg_terms(float(q[0]), float(q[1]), float(q[2]),
                                      (float(f[0, 0]), float(f[0, 1]), float(f[1, 0]), float(f[1, 1])))
        k = self.model.params
        vx, vz, vp = v.tolist()
        energy = (0.5 * (self._m * (vx * vx + vz * vz) + k.I_b * vp * vp)  # eq. (18) over the feet's height
                  + self._m * self._g * (float(q[1]) - 0.5 * float(f[0, 1] + f[1, 1]))
                  + 0.5 * k.k_alpha * (pl[0] ** 2 + pl[2] ** 2) + 0.5 * k.k_r * ((pl[1] - k.r0) ** 2 + (pl[3] - k.r0) ** 2))
        if self.mode == "pump":
            u_st[1] = 0.0  # the height is the spring-mass's: pumped, not held
            if energy < self.hop_energy:
                s = self.settings
                sign = math.copysign(1.0, vz) if abs(vz) >= s.pump_speed_min else -1.0
                u_in[1] = self._m * s.pump_acceleration * self._g * sign
        w = u_st + u_in
        p = np.array(pl)
        H = np.array(Hl).reshape(4, 3)
        u_p = weighted_distribution(H, self.model.J_xp(p), w, A_inv=self._A_inv)  # the QP's fallback (eq. 16)
        return ModeCommand(u_p=u_p, wrench=w, u_st=u_st, u_in=u_in, energy=energy,
                           energy_target=self.hop_energy if self.mode == "pump" else energy,
                           X=x_eq, Xdot=np.zeros(3), xi=float(q[0] - x_eq[0]), xi_dot=vx,
                           grf_u=np.zeros(4), p=p, H=None)


class Posture:
    """Four feet on the ground: the posture's wrench through the torque QP; legs off the ground held.

    Built on a controller of the four-legged gait (the pronk's :class:`WholeBodyController`: its robot, springs,
    sensing, QP stack and torque limits); it has its own stance stage (:attr:`stance`) with the posture's
    wrench in the mode controller's place.

    Args:
        ctrl: The pronk's whole-body controller (one stance group of all four legs).
        settings: The posture's settings.
    """

    def __init__(self, ctrl: WholeBodyController, settings: PostureSettings | None = None) -> None:
        if ctrl.gait != "pronk" or len(ctrl.groups) != 1 or len(ctrl.groups[0]) != 4:
            raise ParameterError(f"Posture needs the pronk's controller (one group of four legs), got gait {ctrl.gait!r}")
        self.ctrl = ctrl
        self.settings = settings if settings is not None else PostureSettings()
        self.wrench = PostureWrench(ctrl.reduced, self.settings, ctrl.mode.A)
        self.group = ctrl.groups[0]
        st = ctrl.stance
        self.stance = StanceController(ctrl.robot, [self.group], self.wrench, ctrl.qp, ctrl.tau_limits,  # type: ignore[arg-type]
                                       st.energy_springs, st.geometry, st.emulate_springs)
        self._feet = self.stance.feet_of(self.group)
        self._idx = [ctrl.leg_index(leg) for leg in self._feet]
        self._z_feet = float(ctrl.robot.desc.foot_radius)  # the loaded feet's height [m] (flat ground at first)
        reach = ctrl.l1 + ctrl.l2
        self._r_min, self._r_max = 0.5 * reach, 0.95 * reach
        self.kp = float(ctrl.flight.settings.kp)
        self.kv = float(ctrl.flight.settings.kv)

    def standing_configuration(self) -> Array:
        """q (11,) standing at the springs' static equilibrium with the feet under the hips (trunk at x = 0)."""
        robot = self.ctrl.robot
        feet = np.array([[robot.legs[self._feet[0]].hip[0], robot.desc.foot_radius],
                         [robot.legs[self._feet[-1]].hip[0], robot.desc.foot_radius]])
        x = static_equilibrium(self.wrench.model, feet)
        return robot.stance_configuration(x)

    def hold(self) -> None:
        """Stand: the PD about the springs' static equilibrium."""
        self.wrench.mode = "hold"

    def hop(self, apex_height: float) -> None:
        """Pump the vertical spring-mass until E_st is the trunk at rest ``apex_height`` [m] over the feet."""
        m, g = self.wrench._m, self.wrench._g
        self.wrench.hop_energy = m * g * float(apex_height)
        self.wrench.mode = "pump"

    def _place(self, leg: str, q: Array, depth: float) -> Array:
        """Joint angles (2,) putting ``leg``'s foot under its hip, ``depth`` [m] below the loaded feet's height."""
        lg = self.ctrl.robot.legs[leg]
        phi = float(q[2])
        hz = float(q[1]) + math.sin(phi) * lg.hip[0] + math.cos(phi) * lg.hip[1]  # the hip's height [m]
        r = min(max(hz - self._z_feet + depth, self._r_min), self._r_max)
        return self.ctrl.robot.leg_configuration(leg, 0.0, r, phi)

    def loaded(self, forces: Array) -> tuple[str, ...]:
        """The feet carrying more than ``loaded_force`` (QP order)."""
        th = self.settings.loaded_force
        return tuple(leg for leg, i in zip(self._feet, self._idx) if forces[i, 1] > th)

    def _sense(self, state: RobotState) -> TickState:
        """The posture's sense stage: the description's springs (a gait's spring estimate is made for its own
        phases and is neither read nor updated here)."""
        ctrl = self.ctrl
        q = np.asarray(state.q, dtype=np.float64)
        v = np.asarray(state.v, dtype=np.float64)
        qj, vj = q[3:], v[3:]
        ql = (ctrl.joint_signs * qj).tolist()
        pol = [leg_polar_scalar(ql[2 * i], ql[2 * i + 1], ctrl.l1, ctrl.l2) for i in range(4)]
        tau_spring = ctrl.springs.torques(qj) if ctrl.springs is not None else np.zeros(8)
        return TickState(float(state.t), q, v, qj, vj, np.asarray(state.foot_forces, dtype=np.float64),
                         np.array([b for b, _ in pol]), np.array([r for _, r in pol]), tau_spring,
                         -ctrl.settings.joint_friction * vj)

    def step(self, state: RobotState) -> ControlOutput:
        """One tick: the feet on the ground through the QP, the others held at their angles."""
        t0 = time.perf_counter()
        ctrl = self.ctrl
        tick = self._sense(state)
        loaded = self.loaded(tick.forces)
        tau_swing = np.zeros(8)
        q_des = tick.qj.copy()
        depth = self.settings.place_depth if loaded else 0.0  # pressed only while other feet carry the trunk
        for leg, i in zip(self._feet, self._idx):
            if leg in loaded:
                continue
            j = slice(2 * i, 2 * i + 2)
            q_des[j] = self._place(leg, tick.q, depth)
            tau_swing[j] = self.kp * (q_des[j] - tick.qj[j]) - self.kv * tick.vj[j] - tick.tau_spring[j]
        tau_swing = np.clip(tau_swing, -ctrl.tau_limits, ctrl.tau_limits)
        st = None
        tau_stance = np.zeros(8)
        if loaded:
            dyn = self.stance.terms(tick, self.group)
            contact = self.stance.restrict(dyn, loaded)
            self._z_feet = float(np.mean(contact.foot_pos[:, 1]))
            st = self.stance(tick, self.group, dyn, tau_swing, None, contact)
            tau_stance = st.tau_stance
            energy = st.energy
        else:
            vb = tick.v[:3]
            energy = 0.5 * float(vb @ ctrl.reduced.M_b @ vb) + self.stance.m_b * self.stance.g_acc * (
                float(tick.q[1]) - ctrl.foot_radius)
        tau_motor = tau_stance + tau_swing
        tau_total = tau_motor + tick.tau_spring + tick.tau_friction
        ph = PhaseResult(None, "stance" if loaded else "flight", loaded, self.group if loaded else (), None)
        target = self.wrench.hop_energy if self.wrench.mode == "pump" else energy
        return control_output(tick, ph, st, TickTorques(tau_stance, tau_swing, tau_motor, tau_total), q_des, energy,
                              target, ctrl.p_atk, ctrl.ground.state(tick.q[0]), t0)
