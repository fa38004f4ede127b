"""Spring-model adaptation: the plant's k_α, k_r and r0 estimated from the legs' torque balance.

The controller cancels (swing, eq. 19) and counts on (stance, the QP's passive term) the *model's* spring
torque τ_k(q).  A plant whose springs differ turns the difference into position errors of the soft swing PD
of the order of the clearance, and into contact forces the QP did not plan; the rest length r0 is the worst
(each leg's radial force is off by ``k_r Δr0``, 13.7 N per leg for Table I's 650 N/m at Δr0 = 2.1 cm, a third
of the robot's weight: the held attack legs sit 3 cm short and the trot fell at its first landing).

Eq. (10) is linear in θ = (k_α, k_r, k_r r0) (U_k = ½ k_α Σ α² + ½ k_r Σ r² − k_r r0 Σ r + const), so

    τ_k(q; θ + Δθ) = τ_k(q; θ) + Φ(q) Δθ,     Φ = ∂τ_k/∂θ                                                    (1)

exactly (:meth:`~wbc_modes.robot.springs.JointSprings.parameter_gradients`).  The whole robot's dynamics
(Pinocchio) with the sensed ground forces ``f`` give the joint torque the model does not explain::

    e_k = [M(q_{k-1}) (v_k − v_{k-1}) / Δt + h(q_{k-1}, v_{k-1}) − J_c(q_{k-1})ᵀ f_k]_joints − τ_{k-1}        (2)

with J_c the Jacobian of the contact points, ρ below the foot centres (the friction force's lever about the
centre: with the centre's Jacobian the fit read k_α × 0.993–0.9996 on the nominal robot, with the contact
point's 1 ± 1e-12 in the same runs)
and τ_{k-1} the joint torque the controller expected (its motor torques, the model's springs with the current
estimate, and friction), on the joints of every leg whose foot is in stance and loaded, or in the air and
unloaded (a swinging foot that touches the ground adds an unknown force).  With the plant's θ + Δθ,
``y = e + Φ Δθ̂ = Φ Δθ`` plus noise, and Δθ̂ is the exponentially weighted least-squares fit over the last
T_a, in parameters relative to the model's (x = Δθ / θ), with a weak prior at x = 0::

    R ← λ R + Φ̃ᵀ Φ̃,   z ← λ z + Φ̃ᵀ y,   x̂ = (R + ρ I)⁻¹ z,   Φ̃ = Φ diag(θ),  λ = 1 − Δt / T_a          (3)

ρ = (σ_e / σ_x)² with σ_e = 0.1 N m the residual's per-tick noise and σ_x = 10 % the prior (:data:`PRIOR`):
a direction the motion does not excite keeps x = 0 instead of winding up.  Ticks younger than a settle time
after a phase change are left out (the touch-down impact and the swing ↔ stance torque step are not a spring
error); x̂ is clipped to ``bounds``.  The estimate is applied wherever the model's spring torque is used
(eq. 1 in :meth:`WholeBodyController.sense`).

Why a window T_a and not one tick: under an actuation delay a swing leg's PD torque moves by τ̇ · delay
between what the controller sent and what acts, which eq. (2) reads as a spring error; the window averages it.

No back-flow: the estimator reads the sensed state, the sensed foot forces and the controller's own previous
output.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ...errors import ParameterError
from .._checks import SPRING_PARAMETERS
from ._kernels import spring_record, spring_update

if TYPE_CHECKING:  # pragma: no cover
    from ...robot.springs import JointSprings
    from .delay import DelayEstimator
    from .estimators import TickRecord

__all__ = ["PARAMETERS", "PRIOR", "ModelSpringTorques", "SpringEstimator"]

Array = NDArray[np.float64]

#: The parameters of eq. (1), in the order of its columns (``"r0"`` is the column of k_r r0).
PARAMETERS = SPRING_PARAMETERS
#: ρ of eq. (3): (0.1 N m per-tick residual noise / 10 % prior)² [(N m)²].
PRIOR = (0.1 / 0.1) ** 2


class SpringEstimator:
    """Eqs. (2)–(3) of the module docstring: Δθ̂ for θ = (k_α, k_r, k_r r0).

    Args:
        theta: The model's θ = (k_α [N m/rad], k_r [N/m], k_r r0 [N]) (all > 0).
        time_constant: T_a of eq. (3) [s] (> 0).
        settle_time: Ticks younger than this after a phase change are not used [s] (>= 0).
        bounds: Smallest and largest relative change x = Δθ / θ of each parameter (lo < 0 < hi).
        estimate: Which of :data:`PARAMETERS` are estimated (the others keep the model's value).
        foot_radius: ρ [m]: the contact point's depth below the foot centre (eq. 2).

    Raises:
        ParameterError: a non-positive θ or time constant, a negative settle time, bounds that do not hold 0,
            an unknown or empty parameter set.
    """

    def __init__(self, theta: tuple[float, float, float], time_constant: float, settle_time: float,
                 bounds: tuple[float, float] = (-0.5, 0.5), estimate: tuple[str, ...] = PARAMETERS,
                 foot_radius: float = 0.0, delay: DelayEstimator | None = None) -> None:
        th = np.asarray(theta, dtype=np.float64)
        if th.shape != (3,) or not np.all(np.isfinite(th)) or np.any(th <= 0):
            raise ParameterError(f"spring adaptation needs the model's (k_alpha, k_r, k_r r0) > 0, got {theta!r}")
        if not (isinstance(time_constant, (int, float)) and math.isfinite(time_constant) and time_constant > 0):
            raise ParameterError(f"spring adaptation time constant must be finite and > 0 [s], got {time_constant!r}")
        if not (isinstance(settle_time, (int, float)) and math.isfinite(settle_time) and settle_time >= 0):
            raise ParameterError(f"spring adaptation settle time must be finite and >= 0 [s], got {settle_time!r}")
        lo, hi = (float(b) for b in bounds)
        if not (math.isfinite(lo) and math.isfinite(hi) and -1.0 < lo < 0.0 < hi):
            raise ParameterError(f"spring adaptation bounds must be relative changes with -1 < lo < 0 < hi, got {bounds!r}")
        if not (isinstance(foot_radius, (int, float)) and math.isfinite(foot_radius) and foot_radius >= 0):
            raise ParameterError(f"spring adaptation foot radius must be finite and >= 0 [m], got {foot_radius!r}")
        self.foot_radius = float(foot_radius)
        names = tuple(estimate)
        if not names or any(n not in PARAMETERS for n in names) or len(set(names)) != len(names):
            raise ParameterError(f"spring adaptation estimates a non-empty subset of {PARAMETERS}, got {estimate!r}")
        self.estimate = names
        self._cols = [PARAMETERS.index(n) for n in names]
        self._cols_arr = np.array(self._cols, dtype=np.int64)
        self.theta = th
        self.time_constant = float(time_constant)
        self.settle_time = float(settle_time)
        self.bounds = (lo, hi)
        self._x = np.zeros(3)
        self._x_sel = np.zeros(len(self._cols))  # x̂ of the estimated parameters (eq. 3's unknowns)
        self._offset = np.zeros(3)  # θ x̂, and θ (1 + x̂): kept with x̂
        self._theta_est = th.copy()
        self._set_offset()
        self._scale = th[self._cols]
        self._phi_now = np.zeros((0, 3))  # Φ(q) of this tick's spring_torques
        self._w = np.zeros(0)  # 1 on the rows of eq. (2) this tick uses (sized by the first record)
        k = len(self._cols)
        self._R = np.zeros((k, k))
        self._z = np.zeros(k)
        self._x_fit = np.zeros(k)  # eq. (3)'s solution (the kernel's output)
        self._y = np.zeros(0)  # eq. (2)'s residual + offset (sized by the first update)
        self._no_j = np.zeros((0, 0))  # the kernels' empty J_c / J_ωy / J_cᵀ (flight; not read)
        self._feet_cache: dict[tuple[int, ...], NDArray[np.int64]] = {}
        self._buf: tuple[Array, Array, Array, Array, Array] | None = None  # record's terms, reused every tick
        #: Ticks that entered eq. (3) since the last reset.
        self.samples = 0
        #: The actuation delay's estimate fed by this residual (:mod:`wbc_modes.control.estimation.delay`; None: none).
        self.delay: DelayEstimator | None = delay
        self._prev: tuple[float, Array, Array, Array, Array | None, Array, NDArray[np.int64]] | None = None

    # ------------------------------------------------------------------ the estimate
    @property
    def offset(self) -> Array:
        """Δθ̂ = θ x̂ (3,) [N m/rad, N/m, N]: add ``Φ(q) @ offset`` to the model's spring torque (eq. 1).

        The estimator's own array, updated in place by :meth:`update`: copy it to keep it.
        """
        return self._offset

    @property
    def relative(self) -> Array:
        """x̂ = Δθ̂ / θ (3,): the plant's (k_α, k_r, k_r r0) over the model's, minus 1 (a copy)."""
        return self._x.copy()

    @property
    def factors(self) -> tuple[float, float, float]:
        """The plant's k_α, k_r and r0 over the model's."""
        x = self._x
        return float(1.0 + x[0]), float(1.0 + x[1]), float((1.0 + x[2]) / (1.0 + x[1]))

    def spring_torques(self, springs: JointSprings, q_joints: Array) -> Array:
        """The plant's spring torque τ_k(q; θ + Δθ̂) (8,) [N m] by eq. (1); keeps Φ(q) for :meth:`record`.

        Exact springs take τ_k(q; θ) = Φ θ from the same kernel pass; a polynomial model keeps its own τ_k.
        Where Φ cannot be evaluated (non-finite angles) the model's torques are returned as they are.
        """
        try:
            phi = springs.parameter_gradients(q_joints)
        except (ValueError, ZeroDivisionError):
            self._phi_now = np.zeros((len(q_joints), 3))
            return springs.torques(q_joints)
        self._phi_now = phi
        if springs.mode == "exact":
            return phi @ self._theta_est
        return springs.torques(q_joints) + phi @ self._offset

    def correction(self, springs: JointSprings, q_joints: Array) -> Array:
        """Φ(q) Δθ̂ (8,) [N m]: what eq. (1) adds to the model's spring torque at ``q_joints``."""
        return springs.parameter_gradients(q_joints) @ self.offset

    def reset(self) -> None:
        """Forget the estimate and the previous tick (a new run)."""
        self._x[:] = 0.0
        self._set_offset()
        self._R[:] = 0.0
        self._z[:] = 0.0
        self.samples = 0
        self._prev = None
        if self.delay is not None:
            self.delay.reset()

    # ------------------------------------------------------------------ per tick
    #: Its name among the controller's estimators (:mod:`wbc_modes.control.estimation.estimators`); it reads M and h.
    name = "springs"
    needs_dynamics = True

    def end_tick(self, record: TickRecord) -> None:
        """Keep this tick's terms of eq. (2) (:meth:`record`): the stance feet's Jacobian in stance, none in
        flight; the row is completed by the next tick's :meth:`update`."""
        if record.stance:
            self.record(record.t, record.v, record.M, record.h, record.tau_total, record.J, list(record.feet),
                        J_wy=record.J_wy, tau_motor=record.tau_motor)
        else:
            self.record(record.t, record.v, record.M, record.h, record.tau_total, None, [],
                        tau_motor=record.tau_motor)

    def record(self, t: float, v: Array, M: Array, h: Array, tau_expected: Array, J: Array | None,
               feet: list[int], gradients: Array | None = None, J_wy: Array | None = None,
               tau_motor: Array | None = None) -> None:
        """Keep this tick's terms of eq. (2) for the next tick.

        Args:
            t: Time [s].
            v: Generalised velocities (nv,).
            M: Mass matrix (nv, nv) at this tick.
            h: Nonlinear effects (nv,) at this tick.
            tau_expected: The joint torque the controller expects (2 n_legs,) [N m], two joints per leg.
            J: The stance feet's centre Jacobian (2 n_feet, nv) at this tick (None in flight).
            feet: The legs (rows of ``forces``, see :meth:`update`) of those feet, in ``J``'s order.
            gradients: Φ(q) of eq. (1) at this tick (2 n_legs, 3) (default: the one :meth:`spring_torques`
                evaluated).
            J_wy: Those feet's angular-velocity rows about y (n_feet, nv): the contact point's x row is
                ``J[2 i] − ρ J_wy[i]`` (None: the centre's).
            tau_motor: The motor torque commanded at this tick (2 n_legs,) [N m] (kept by :attr:`delay`).
        """
        if self.delay is not None and tau_motor is not None:
            self.delay.command(tau_motor)
        if gradients is None:
            gradients = self._phi_now
        n = len(tau_expected)
        if self._w.shape != (n,):
            self._w = np.zeros(n)
        nv = len(v)
        b = self._buf
        if b is None or b[1].shape != (n, M.shape[1]) or b[0].shape != (nv,):  # eq. (2)'s terms, preallocated
            b = self._buf = (np.zeros(nv), np.zeros((n, M.shape[1])), np.zeros(n), np.zeros((n, n)),
                             np.zeros((n, len(self._cols))))
        stance = J is not None and len(feet) > 0
        spring_record(v, M, h, tau_expected, J if stance else self._no_j, self._feet_arr(feet if stance else ()),
                      J_wy if stance and J_wy is not None else self._no_j, self.foot_radius, gradients,
                      self._cols_arr, self._scale, *b)
        self._prev = (float(t), *b[:3], b[3] if stance else None, b[4], self._feet_arr(feet))

    def update(self, t: float, v: Array, forces: Array, phase_age: float, loaded: float) -> Array:
        """Eq. (3) with this tick's velocity and the sensed ground forces.

        Args:
            t: Time [s].
            v: Generalised velocities (nv,).
            forces: Sensed ground force on every foot (n_legs, 2) [N] ([f_x, f_z], world frame).
            phase_age: Time since the recorded tick's phase (a stance or a flight) began [s].
            loaded: A foot is loaded above this normal force [N].

        Returns:
            :attr:`offset`.
        """
        prev = self._prev
        if prev is None or phase_age < self.settle_time:
            return self.offset
        t0, v0, m_rows, rest, jt, p, feet = prev
        dt = float(t) - t0
        if not dt > 0.0:
            return self.offset
        n = len(rest)
        if self._y.shape != (n,):
            self._y = np.zeros(n)
        lo, hi = self.bounds
        # eqs. (2)-(3) in one compiled call
        fitted = spring_update(m_rows, v, v0, dt, rest, self._no_j if jt is None else jt, jt is not None,
                               forces.ravel(), feet, float(loaded), p, self._cols_arr, self.theta,
                               max(1.0 - dt / self.time_constant, 0.0), self._R, self._z, PRIOR, lo, hi, self._x,
                               self._offset, self._theta_est, self._x_sel, self._y, self._w, self._x_fit)
        if self.delay is not None:  # the residual with the springs' estimate, on the rows eq. (3) uses
            self.delay.update(self._y, self._w, dt)
        if fitted:
            self.samples += 1
        return self.offset

    def _feet_arr(self, feet: list[int] | tuple[int, ...]) -> NDArray[np.int64]:
        """``feet`` as the kernel's index array (one per stance set)."""
        key = tuple(feet)
        a = self._feet_cache.get(key)
        if a is None:
            a = self._feet_cache[key] = np.array(key, dtype=np.int64)
        return a

    def _set_offset(self) -> None:
        self._x_sel[:] = self._x[self._cols_arr]
        np.multiply(self.theta, self._x, out=self._offset)
        np.add(self.theta, self._offset, out=self._theta_est)


class ModelSpringTorques:
    """The springs' torques of the controller's model, where no :class:`SpringEstimator` runs
    (``ControllerSettings.spring_adaptation`` = 0): its null object in the sense stage, called the same way.

    Attributes:
        relative: ``None``: no estimate of the plant's springs over the model's (no spring matching).
    """

    relative = None

    def update(self, t: float, v: Array, forces: Array, phase_age: float, loaded: float) -> None:
        """Nothing to estimate."""
        return None

    def spring_torques(self, springs: JointSprings | None, q_joints: Array) -> Array:
        """The model's spring torque τ_k(q) (8,) [N m]; zeros for a robot without springs."""
        return springs.torques(q_joints) if springs is not None else np.zeros(len(q_joints))
