"""Honest energy accounting of a run: |work|, positive work and an electrical estimate, split by leg phase.

Per joint j and tick k the motor's mechanical power is ``P_jk = τ_jk q̇_jk`` [W] (the springs are passive and
not counted: their energy is stored and returned, the motors pay only for what they do).  Three measures:

* **|work|** ``Σ |P| dt`` — every joint counted with its own sign (what the former ``cost_of_transport`` is);
* **positive work** ``Σ max(P, 0) dt`` per joint (no joint pays for another's negative work; the summary's
  older ``motor_positive_work_J`` clips the *sum* over the joints instead and is kept as it was);
* **electrical** ``Σ max(P + R i², 0) dt`` with ``i = τ / k_t`` the motor current: mechanical power plus the
  copper losses ``R τ² / k_t²`` of each joint's motor, without regeneration (negative electrical power is
  burnt in the drive, not returned to the battery).  ``copper_loss_J`` is the losses alone.

Each is split by the legs' phase: **stance** (the joints of the stance legs on stance ticks), **swing** (every
other joint-tick: the swing legs during the other group's stance *and* every leg in flight — as the existing
``cost_of_transport_swing``), and of the swing the **flight** part (all joints on flight ticks).  A cost of
transport divides a work by ``m_total g · distance``.

The motor constants are stated as :class:`MotorConstants` (an effective winding resistance and the torque
constant at the joint, gear ratio included); :data:`DEFAULT_MOTOR` is a Solo-class actuator (the robot
description has none): a 0.025 N m/A brushless motor behind a 9:1 gear (k_t = 0.225 N m/A at the joint, so the
10 N m torque limit is ≈ 44 A) with R = 0.3 Ω.  At 1 N m a joint then dissipates 5.9 W.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wbc_modes.errors import ParameterError

__all__ = ["DEFAULT_MOTOR", "ENERGY_KEYS", "MotorConstants", "energy_accounting", "leg_power"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MotorConstants:
    """The joint motors' constants of the electrical estimate (the same for every joint).

    Attributes:
        resistance: Effective winding resistance R [Ω] (copper loss R i² per joint).
        torque_constant: k_t at the joint, gear ratio included [N m/A] (i = τ / k_t).
    """

    resistance: float = 0.3  # [Ω]
    torque_constant: float = 0.225  # [N m/A] (0.025 N m/A × 9)

    def __post_init__(self) -> None:
        for name in ("resistance", "torque_constant"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ParameterError(f"MotorConstants.{name} must be finite and > 0, got {v!r}")

    @property
    def loss_coefficient(self) -> float:
        """R / k_t² [W/(N m)²]: copper loss per squared joint torque."""
        return self.resistance / self.torque_constant**2


#: The motors of the energy accounting unless a run states others (see the module docstring).
DEFAULT_MOTOR = MotorConstants()

#: Summary keys written by :func:`energy_accounting` (the CoT ones only over a distance > the minimum).
ENERGY_KEYS = (
    "motor_abs_work_flight_J", "motor_positive_work_joints_J", "motor_positive_work_stance_J",
    "motor_positive_work_swing_J", "motor_positive_work_flight_J", "motor_electrical_J", "motor_electrical_stance_J",
    "motor_electrical_swing_J", "motor_electrical_flight_J", "copper_loss_J", "motor_resistance_ohm",
    "motor_torque_constant_Nm_per_A",
    "cost_of_transport_flight", "cost_of_transport_positive_work_joints", "cost_of_transport_positive_work_stance",
    "cost_of_transport_positive_work_swing", "cost_of_transport_electrical", "cost_of_transport_electrical_stance",
    "cost_of_transport_electrical_swing", "cost_of_transport_electrical_flight", "swing_share",
)


def _phase_masks(stance_joints: Array, flight: Array) -> tuple[Array, Array, Array]:
    st = np.asarray(stance_joints, dtype=bool)
    fl = np.broadcast_to(np.asarray(flight, dtype=bool)[:, None], st.shape)
    return st, ~st, fl & ~st


def energy_accounting(x: ArrayLike, tau: ArrayLike, joint_power: ArrayLike, stance_joints: ArrayLike,
                      flight: ArrayLike, dt: float, weight: float, motor: MotorConstants = DEFAULT_MOTOR,
                      min_distance: float = 0.05) -> dict[str, Any]:
    """|work|, positive work and electrical energy of the motors, split stance / swing / flight.

    Args:
        x: Trunk x per row [m] (≥ 1 row); the distance is |x(T) − x(t₀)|.
        tau: Motor torques (rows, n_j) [N m].
        joint_power: τ q̇ per joint (rows, n_j) [W].
        stance_joints: True on the joints of stance legs (rows, n_j).
        flight: True on flight rows (no leg in stance) (rows,).
        dt: Tick [s].
        weight: m_total g [N].
        motor: Motor constants of the electrical estimate.
        min_distance: Costs of transport only over more than this distance [m].

    Returns:
        The works [J] of :data:`ENERGY_KEYS` (``…_swing`` includes flight), the motor constants used, and over
        more than ``min_distance``: the costs of transport ``cost_of_transport_flight`` (|work|),
        ``…_positive_work_joints`` / ``_stance`` / ``_swing``, ``cost_of_transport_electrical`` / ``_stance`` /
        ``_swing`` / ``_flight`` and ``swing_share`` (swing |work| / total |work|, ``None`` if no work).

    Raises:
        ParameterError: arrays of mismatched shapes or a non-positive tick or weight.
    """
    tau_a = np.asarray(tau, dtype=np.float64)
    P = np.asarray(joint_power, dtype=np.float64)
    st, sw, fl = _phase_masks(np.asarray(stance_joints), np.asarray(flight))
    if tau_a.shape != P.shape or st.shape != P.shape or P.ndim != 2:
        raise ParameterError(f"tau {tau_a.shape}, joint_power {P.shape}, stance_joints {st.shape} must be (rows, n_j)")
    if not (dt > 0 and weight > 0):
        raise ParameterError(f"dt and weight must be > 0, got {dt!r}, {weight!r}")
    xa = np.asarray(x, dtype=np.float64)
    dist = float(abs(xa[-1] - xa[0]))
    pos = np.maximum(P, 0.0)
    copper = motor.loss_coefficient * tau_a**2
    elec = np.maximum(P + copper, 0.0)

    def part(a: Array, m: Array) -> float:
        return float(np.sum(a[m]) * dt)

    absP = np.abs(P)
    out: dict[str, Any] = {
        "motor_abs_work_flight_J": part(absP, fl),
        "motor_positive_work_joints_J": float(np.sum(pos) * dt),
        "motor_positive_work_stance_J": part(pos, st),
        "motor_positive_work_swing_J": part(pos, sw),
        "motor_positive_work_flight_J": part(pos, fl),
        "motor_electrical_J": float(np.sum(elec) * dt),
        "motor_electrical_stance_J": part(elec, st),
        "motor_electrical_swing_J": part(elec, sw),
        "motor_electrical_flight_J": part(elec, fl),
        "copper_loss_J": float(np.sum(copper) * dt),
        "motor_resistance_ohm": motor.resistance,
        "motor_torque_constant_Nm_per_A": motor.torque_constant,
    }
    total_abs = float(np.sum(absP) * dt)
    out["swing_share"] = part(absP, sw) / total_abs if total_abs > 0 else None
    if dist > min_distance:
        wd = weight * dist
        out["cost_of_transport_flight"] = out["motor_abs_work_flight_J"] / wd
        out["cost_of_transport_positive_work_joints"] = out["motor_positive_work_joints_J"] / wd
        out["cost_of_transport_positive_work_stance"] = out["motor_positive_work_stance_J"] / wd
        out["cost_of_transport_positive_work_swing"] = out["motor_positive_work_swing_J"] / wd
        for k in ("", "_stance", "_swing", "_flight"):
            out[f"cost_of_transport_electrical{k}"] = out[f"motor_electrical{k}_J"] / wd
    else:
        out["cost_of_transport_electrical"] = None
    return out


def leg_power(tau: ArrayLike, joint_power: ArrayLike, motor: MotorConstants = DEFAULT_MOTOR,
              joints_per_leg: int = 2) -> tuple[Array, Array]:
    """Mechanical and electrical power per leg, per row (for the figure of power over a stride).

    Args:
        tau: Motor torques (rows, n_j) [N m], joints grouped by leg (hip, knee, hip, knee, ...).
        joint_power: τ q̇ per joint (rows, n_j) [W].
        motor: Motor constants of the electrical estimate.
        joints_per_leg: Joints of one leg.

    Returns:
        ``(P_mech, P_elec)`` (rows, n_legs) [W]: Σ over the leg's joints of τ q̇, and of max(τ q̇ + R τ²/k_t², 0).
    """
    tau_a, P = np.asarray(tau, dtype=np.float64), np.asarray(joint_power, dtype=np.float64)
    if tau_a.shape != P.shape or P.ndim != 2 or P.shape[1] % joints_per_leg:
        raise ParameterError(f"tau {tau_a.shape} and joint_power {P.shape} must be (rows, n_legs·{joints_per_leg})")
    n = P.shape[1] // joints_per_leg
    elec = np.maximum(P + motor.loss_coefficient * tau_a**2, 0.0)
    return (P.reshape(-1, n, joints_per_leg).sum(axis=2), elec.reshape(-1, n, joints_per_leg).sum(axis=2))
