"""Eq. (19): the swing legs' target schedule and PD (paper §VI-B).

Every leg that is not in stance is driven by the joint PD of eq. (19) with spring compensation::

    τ_fly = K_p (q_d - q_fl) - K_v q̇_fl + f_k,       f_k = ∂U_k/∂q_fl                        (19)

so that with the springs' own torque ``-∂U_k/∂q`` the net joint torque is a pure PD and ``q_d`` a stable
equilibrium (K_p = 4.5 I, K_v = 0.1 I in the paper).  The target ``q_d`` follows a per-leg schedule that
keeps the feet clear of the ground (the paper's q_fix clears it by only 1-3 cm on this robot):

* ``"retract"`` — the leg has just lifted off: tuck it short (``tuck_length`` ≈ 0.11 m hip-to-foot), at the
  angle of q_fix;
* ``"sweep"``   — released on the other pair's touch-down: swing forward at the attack angle but short
  (``sweep_length`` ≈ 0.12 m) while the other pair is in stance;
* ``"attack"``  — after the other pair lifts off (pronk: once a leg has swung to within ``extend_angle_tol``
  of its attack angle, or at the apex): extend to the attack configuration
  q_atk(p_atk) (eq. 15, ``p_atk`` from the planner), attack angle in the world frame (the pitch is
  subtracted) and advanced by *leg retraction*: ``α_cmd = α_atk + ω_ret · t_TD`` with ``t_TD`` the predicted
  time to touch-down, so that the leg sweeps backwards as it lands and the foot's horizontal speed at impact is
  small (ground-speed matching).

Leg kinematics (2-link, planar, in the trunk frame; x forward, z up): the foot relative to the hip is
``l₁ (sin θ₁, -cos θ₁) + l₂ (sin(θ₁+θ₂), -cos(θ₁+θ₂))`` for hip angle θ₁ and knee angle θ₂ (positive hip
angle = foot forward).  A leg's polar coordinates (β, r) in the trunk frame are its angle from the trunk's
downward axis (β > 0: foot ahead of the hip) and the hip-to-foot distance; in the world frame α = β + φ.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import ParameterError
from ...robot.kinematics import leg_fk, leg_ik, leg_polar, leg_polar_scalar
from ._targets_kernel import MODE_CODES, rate_limit, swing_targets
from .sensing import time_to_touchdown  # noqa: F401 - re-exported
from .settings import SwingSettings

__all__ = [
    "FlightController",
    "FlightTargets",
    "SwingSchedule",
    "flight_pd",
    "leg_fk",
    "leg_ik",
    "leg_polar",
    "time_to_touchdown",
]

Array = NDArray[np.float64]

SWING_MODES = ("retract", "sweep", "attack")
_MODE_CODE = {m: i for i, m in enumerate(MODE_CODES)}  # the compiled targets' mode codes


def flight_pd(
    q: ArrayLike, qd: ArrayLike, q_des: ArrayLike, spring_grad: ArrayLike, kp: ArrayLike, kv: ArrayLike
) -> Array:
    """Eq. (19): τ = K_p (q_d - q) - K_v q̇ + ∂U_k/∂q [N m] (diagonal gains, elementwise)."""
    return (
        np.asarray(kp) * (np.asarray(q_des) - np.asarray(q))
        - np.asarray(kv) * np.asarray(qd)
        + np.asarray(spring_grad)
    )


class FlightTargets(NamedTuple):
    """Targets of the swing legs for one tick.

    Attributes:
        q_des: Desired joint angles, 8-vector in joint order [rad] (stance legs: their current angles).
        beta: Commanded trunk-frame leg angle per leg [rad] (4,).
        r: Commanded leg length per leg [m] (4,).
    """

    q_des: Array
    beta: Array
    r: Array


class SwingSchedule:
    """Per-leg swing mode ("stance", "retract", "sweep", "attack") with the time it was entered."""

    def __init__(self, n_legs: int = 4) -> None:
        self.mode = ["attack"] * n_legs
        self.since = np.zeros(n_legs)
        self._codes: dict[tuple[str, ...], NDArray[np.int64]] = {}  # the compiled targets' codes, per mode tuple

    def codes(self) -> NDArray[np.int64]:
        """The legs' modes as the compiled targets' codes (:data:`MODE_CODES`; a cached array: do not write)."""
        key = tuple(self.mode)
        c = self._codes.get(key)
        if c is None:
            c = self._codes[key] = np.array([_MODE_CODE[m] for m in key], dtype=np.int64)
        return c

    def set(self, legs: Sequence[int], mode: str, t: float) -> None:
        if mode not in (*SWING_MODES, "stance"):
            raise ParameterError(f"unknown swing mode {mode!r}; expected one of {(*SWING_MODES, 'stance')}")
        for i in legs:
            if self.mode[i] != mode:
                self.mode[i] = mode
                self.since[i] = t


class FlightController:
    """Swing / flight leg control: target schedule + eq. (19) PD with spring compensation.

    Legs are indexed 0..3 in the robot's leg order (FL, FR, HL, HR); joint vectors are 8 entries
    (hip, knee per leg).  The settings (gains, lengths, retraction, rate limit, pronk flight rules) are one
    frozen :class:`~wbc_modes.control.settings.SwingSettings`, replaced as a whole by :meth:`apply` (e.g. by
    an energy schedule).

    Args:
        knee_signs: Sign of the knee angle per leg (4,): -1 knee forward (hind), +1 knee backward (front).
        is_front: Whether each leg is a front leg (4,) (selects α_f, r_f of p_atk, else α_h, r_h).
        q_fix: Retracted configuration, 8-vector [rad] (paper: [+1.2, -1.4] hind, [-1.0, +1.6] front).
        settings: Swing settings (default: the paper's gains K_p = 4.5, K_v = 0.1).
        l1: Thigh length [m].
        l2: Shank length [m].
        direction: Direction of travel (+1 towards +x): the retraction angle of q_fix is set for walking
            towards +x and mirrored (β_fix → −β_fix) for −1 in the retraction targets (the start pose keeps
            q_fix), so that a lifted leg retracts the same way relative to its motion (with q_fix's angles a
            backward trot pitches over: docs/guides/results.md, "Measurements behind the docstrings").
    """

    def __init__(
        self,
        knee_signs: ArrayLike,
        is_front: ArrayLike,
        q_fix: ArrayLike,
        settings: SwingSettings | None = None,
        l1: float = 0.12,
        l2: float = 0.12,
        direction: int = 1,
    ) -> None:
        if direction not in (1, -1) or isinstance(direction, bool):
            raise ParameterError(f"direction must be +1 or -1, got {direction!r}")
        self.knee_signs = np.sign(np.asarray(knee_signs, dtype=np.float64))
        self.is_front = np.asarray(is_front, dtype=bool)
        self.q_fix = np.asarray(q_fix, dtype=np.float64)
        if self.knee_signs.shape != (4,) or self.is_front.shape != (4,) or self.q_fix.shape != (8,):
            raise ParameterError("knee_signs and is_front need 4 entries, q_fix 8")
        if np.any(self.knee_signs == 0):
            raise ParameterError(f"knee_signs must be ±1, got {knee_signs!r}")
        self.l1, self.l2 = float(l1), float(l2)
        self.kp = np.zeros(8)
        self.kv = np.zeros(8)
        self.settings = SwingSettings()
        self.apply(settings if settings is not None else SwingSettings())
        self._q_cmd: Array | None = None
        self._t_last: float | None = None
        #: Rate of the rate-limited swing targets q̇_d (8,) [rad/s] (0 on stance legs and without a rate limit).
        self.v_des = np.zeros(8)
        self.schedule = SwingSchedule(4)
        beta_fix, r_fix = leg_polar(self.q_fix[0::2], self.q_fix[1::2], self.l1, self.l2)
        self.beta_fix: Array = beta_fix  # the start pose's tuck (WholeBodyController.initial_configuration)
        self.r_fix: Array = r_fix
        # the compiled targets' arrays (swing._targets_kernel): retraction mirrored for walking towards -x
        self._beta_fix_a, self._knee_a = float(direction) * self.beta_fix, self.knee_signs.copy()
        self._front_a = self.is_front.copy()
        self._zeros4, self._false4 = np.zeros(4), np.zeros(4, dtype=np.bool_)

    def apply(self, settings: SwingSettings) -> None:
        """Use ``settings`` from now on (checked against the leg's reach).

        Raises:
            ParameterError: not a :class:`SwingSettings`, or a tuck / sweep length the leg cannot reach.
        """
        if not isinstance(settings, SwingSettings):
            raise ParameterError(f"FlightController.apply needs SwingSettings, got {type(settings).__name__}")
        lo, hi = abs(self.l1 - self.l2), self.l1 + self.l2
        for name in ("tuck_length", "sweep_length"):
            v = getattr(settings, name)
            if v is not None and not lo < v < hi:
                raise ParameterError(f"SwingSettings.{name} must lie in (|l1-l2|, l1+l2) = ({lo}, {hi}) m, got {v}")
        self.settings = settings
        self.kp[:] = settings.kp
        self.kv[:] = settings.kv
        # the compiled targets' view of the optional lengths and angle: (set?, value) once per settings
        self._clear_k = (settings.clearance is not None, float(settings.clearance or 0.0))
        self._hold_k = (settings.hold_angle is not None, float(settings.hold_angle or 0.0))

    @property
    def last_target_time(self) -> float | None:
        """When the rate-limited targets were last advanced [s] (``None``: not since :meth:`reset`)."""
        return self._t_last

    def reset(self) -> None:
        """Forget the rate limiter's state (a new run starts from the measured joint angles)."""
        self._q_cmd = None
        self._t_last = None
        self.v_des[:] = 0.0

    def attack_polar(self, p_atk: ArrayLike, phi: float, t_td: float = 0.0) -> tuple[Array, Array]:
        """Trunk-frame (β, r) of every leg at the attack configuration, with leg retraction.

        Args:
            p_atk: [α_h, r_h, α_f, r_f] world-frame attack configuration (eq. 15) [rad, m].
            phi: Trunk pitch [rad] (subtracted: the attack angle is defined relative to the ground).
            t_td: Predicted time to touch-down [s] (for leg retraction).
        """
        s = self.settings
        p = np.asarray(p_atk, dtype=np.float64)
        alpha = np.where(self.is_front, p[2], p[0])
        r = np.where(self.is_front, p[3], p[1])
        # aim ahead in the direction of travel (the sign of α_atk): the leg then sweeps back onto it
        alpha = alpha + np.sign(alpha) * min(s.retraction_rate * max(t_td, 0.0), s.retraction_max)
        return alpha - phi, r

    def ready_to_extend(self, beta: Array, phi: float, zdot: float, p_atk: Array, t_td: float = math.inf) -> list[int]:
        """Pronk flight: the sweeping legs to extend to the attack configuration now.

        With ``extend_angle_tol`` set, each leg once its world-frame angle β + φ is within that of its attack
        angle (short flights: the apex comes before the legs have swung forward, and extending there strikes
        the ground ahead of the hips); with ``extend_lead_time`` set, only once the predicted time to
        touch-down is at most that (both rules: both must hold); with neither, every sweeping leg at the apex
        (ż <= 0).

        Args:
            beta: Trunk-frame leg angles (4,) [rad].
            phi: Trunk pitch [rad].
            zdot: Trunk vertical velocity [m/s].
            p_atk: Attack configuration [α_h, r_h, α_f, r_f].
            t_td: Predicted time to touch-down [s].
        """
        modes = self.schedule.mode
        sweeping = [i for i in range(4) if modes[i] == "sweep"]
        tol = self.settings.extend_angle_tol
        lead = self.settings.extend_lead_time
        if lead is not None and t_td > lead:
            return []
        if tol is None:
            return sweeping if (lead is not None or zdot <= 0.0) else []
        out = []
        for i in sweeping:
            a_atk = float(p_atk[2] if self.is_front[i] else p_atk[0])
            if math.copysign(1.0, a_atk) * (beta[i] + phi - a_atk) >= -tol:
                out.append(i)
        return out

    def fitted_attack(self, p_atk: Array, z_hips: tuple[float, float], foot_radius: float, out: Array) -> Array:
        """p_atk with each end's leg length cut to reach the ground from the hips' current height.

        ``r_e = min(r_atk,e, (z_hip,e - ρ + d) / cos α_atk,e)`` with ρ the foot radius and d =
        ``fit_attack_length`` [m] (unchanged if that setting is ``None``): when the trunk runs lower than the
        reduced model's orbit (leg masses, motors), the feet then land at the attack angle without striking
        the ground while still swinging.

        Args:
            p_atk: Planned attack configuration (4,).
            z_hips: World heights of a hind and a front hip [m].
            foot_radius: ρ [m].
            out: Buffer (4,) for the result.
        """
        out[:] = p_atk
        d = self.settings.fit_attack_length
        if d is None:
            return out
        for k, z_hip in ((1, z_hips[0]), (3, z_hips[1])):
            ca = math.cos(out[k - 1])
            if ca > 1e-6:
                out[k] = min(out[k], (z_hip - foot_radius + d) / ca)
        return out

    def targets(
        self,
        q_joints: ArrayLike,
        p_atk: ArrayLike,
        phi: float,
        t_td: float = 0.0,
        t: float | None = None,
        polar: tuple[Array, Array] | None = None,
        hip_heights: Sequence[float] | None = None,
        lift: Sequence[float] | None = None,
        hold: Sequence[bool] | None = None,
        free_lift: bool = False,
    ) -> FlightTargets:
        """Desired joint angles of every leg from its swing mode (stance legs keep their angles).

        Per leg in one compiled call (:mod:`~wbc_modes.control.swing._targets_kernel`; the Python loop it replaced
        is the test's oracle, tests/unit/test_flight.py).

        Args:
            q_joints: Current joint angles (8,) [rad].
            p_atk: World-frame attack configuration [α_h, r_h, α_f, r_f].
            phi: Trunk pitch [rad].
            t_td: Predicted time to touch-down [s] (leg retraction).
            t: Time [s] (needed for a finite ``target_rate``; the mode targets are returned unfiltered if None).
            polar: The legs' trunk-frame (β, r) at ``q_joints`` if already computed this tick.
            hip_heights: Each hip's height over the ground minus the foot radius (4,) [m] (needed with
                ``clearance`` set: retract / sweep lengths ``(z_hip − ρ − c) / cos α`` at the leg's world angle).
            lift: Per leg, clearance added this tick [m] (4,) (with ``clearance`` set: a retracting / sweeping
                leg clears the ground by ``clearance + lift``; the scuff reflex,
                :class:`~wbc_modes.control.swing.reflexes.ScuffReflex`).
            hold: Per leg, keep the current angle while lifting (4,) (a lifted foot blocked by an obstacle).
            free_lift: Shortening knee targets are not rate-limited this tick
                (:class:`~wbc_modes.control.swing.reflexes.RoughLift`: the ground is rough).
        """
        st = self.settings
        q = np.ascontiguousarray(q_joints, dtype=np.float64)
        pa = np.ascontiguousarray(p_atk, dtype=np.float64)
        if polar is None:
            ql = q.tolist()
            pol = [leg_polar_scalar(ql[2 * i], ql[2 * i + 1], self.l1, self.l2) for i in range(4)]
            bl, rl = np.array([b for b, _ in pol]), np.array([r for _, r in pol])
        else:
            bl, rl = np.array(polar[0], dtype=np.float64), np.array(polar[1], dtype=np.float64)
        codes = self.schedule.codes()
        (has_clear, clear), (has_hold, h_ang) = self._clear_k, self._hold_k
        use_clear = has_clear and hip_heights is not None
        z4 = self._zeros4
        qd = np.empty(8)
        ret = min(st.retraction_rate * max(t_td, 0.0), st.retraction_max)  # leg retraction (aims ahead)
        swing_targets(q, pa, float(phi), float(ret), codes, bl, rl, use_clear, clear,
                      np.asarray(hip_heights, dtype=np.float64) if use_clear else z4,
                      np.asarray(lift, dtype=np.float64) if lift is not None else z4,
                      np.asarray(hold, dtype=np.bool_) if hold is not None else self._false4, has_hold, h_ang,
                      self._front_a, self._beta_fix_a, self._knee_a, self.l1, self.l2,
                      st.sweep_length, st.tuck_length, qd)
        if math.isfinite(st.target_rate) and t is not None:
            if self._q_cmd is None or self._t_last is None:
                self._q_cmd = q.copy()
                self._t_last = float(t)
            dt = max(float(t) - self._t_last, 0.0)
            self._t_last = float(t)
            rate_limit(q, qd, codes, bool(free_lift), st.target_rate * dt, dt, self._q_cmd, self.v_des)
        return FlightTargets(qd, bl, rl)

    def torques(self, q_joints: Array, qd_joints: Array, q_des: Array, spring_grad: Array) -> Array:
        """Eq. (19) for all 8 joints: K_p (q_d - q) - K_v q̇ + ∂U_k/∂q [N m] (mask the stance legs yourself)."""
        return self.kp * (q_des - q_joints) - self.kv * qd_joints + spring_grad
