"""The swing / flight legs' settings (eq. 19's PD and the swing schedule), frozen and validated on construction.

Re-exported by :mod:`wbc_modes.control.settings` (one of its groups); the physics design that fills them from
each energy's plan is :mod:`wbc_modes.control.swing.design`.  The reflexes that change the targets when the ground
is not the plan's (scuff, late search, roughness margin, rough lift) are objects with their own settings:
:mod:`wbc_modes.control.swing.reflexes`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from ...errors import ParameterError
from .._checks import _nonneg, _optional_nonneg, _positive

__all__ = ["LENGTH_MARGIN", "SwingSchedule", "SwingSettings"]

#: Commanded swing lengths stay this far inside the leg's reach, |l1 − l2| + margin ≤ r ≤ l1 + l2 − margin [m].
LENGTH_MARGIN = 0.02


@dataclass(frozen=True)
class SwingSettings:
    """Swing / flight legs: eq. (19) PD and the target schedule (see :mod:`wbc_modes.control.swing.eq19`).

    Attributes:
        kp: K_p of eq. (19) [N m/rad] (paper 4.5).
        kv: K_v of eq. (19) [N m s/rad] (paper 0.1; keep ≤ ≈ 0.1 at a 1 ms step with the paper's K_p).
        tuck_length: Hip-to-foot length of a retracted leg [m].
        sweep_length: Hip-to-foot length while sweeping forward during the other group's stance [m].
        retraction_rate: Leg retraction ω_ret [rad/s] (0: aim at α_atk directly).
        retraction_max: Largest angle added by leg retraction [rad].
        target_rate: Largest speed of the swing targets [rad/s] (``inf``: step targets).
        extend_angle_tol: Pronk flight: extend each leg from the short sweep to the attack configuration once
            its world-frame angle is within this of α_atk [rad] (``None``: all legs at the apex, ż <= 0).
        fit_attack_length: Pronk flight: cut each end's attack length to what reaches the ground from the
            hips' current height plus this [m] (``None``: the planned r_atk).
        extend_lead_time: Pronk flight: extend a sweeping leg only once the predicted time to touch-down is at
            most this [s] (its extension time; with ``extend_angle_tol`` both must hold; ``None``: no time rule).
        clearance: Retract / sweep lengths follow the ground: each swing leg is commanded the longest length
            whose foot clears the ground by this [m] at the leg's current world angle and hip height,
            ``(z_hip − ρ − c) / cos α``, between the reach's lower end and the attack length (``None``: the fixed
            ``tuck_length`` / ``sweep_length``).
        hold_angle: Retracting and sweeping legs aim at this world-frame angle ahead of the hip (in the direction
            of travel) [rad] instead of q_fix's and the attack angle (``None``): a leg held shortened under the
            other pair's stance costs the motors the springs' torque there, which depends on the angle
            (:class:`~wbc_modes.control.swing.design.SwingDesign` ``hold="least_torque"`` picks the angle whose
            hold costs least at the lowest hip height).
        observer_time_constant: T_o of the swing legs' disturbance observer [s]
        (:mod:`wbc_modes.control.estimation.observer`:
            the joint torque the model does not explain, from the whole robot's dynamics, subtracted from eq. (19)
            on swing legs with unloaded feet; 0: off).
    """

    kp: float = 4.5  # [N m/rad]
    kv: float = 0.1  # [N m s/rad]
    tuck_length: float = 0.11  # [m]
    sweep_length: float = 0.12  # [m]
    retraction_rate: float = 0.0  # [rad/s]
    retraction_max: float = 0.3  # [rad]
    target_rate: float = math.inf  # [rad/s]
    extend_angle_tol: float | None = None  # [rad]
    fit_attack_length: float | None = None  # [m]
    extend_lead_time: float | None = None  # [s]
    clearance: float | None = None  # [m]
    hold_angle: float | None = None  # [rad]
    observer_time_constant: float = 0.0  # [s]

    def __post_init__(self) -> None:
        _nonneg(self, "kp", "kv", "retraction_rate", "retraction_max")
        _optional_nonneg(self, "extend_lead_time")
        _optional_nonneg(self, "clearance", "hold_angle")
        if self.hold_angle is not None and not (math.isfinite(self.hold_angle) and self.hold_angle < math.pi / 2):
            raise ParameterError(f"SwingSettings.hold_angle must lie in [0, pi/2) [rad] or be None, got {self.hold_angle!r}")
        _nonneg(self, "observer_time_constant")
        _positive(self, "tuck_length", "sweep_length")
        if isinstance(self.target_rate, bool) or not (
                isinstance(self.target_rate, (int, float)) and self.target_rate > 0 and not math.isnan(self.target_rate)):
            raise ParameterError(f"SwingSettings.target_rate must be > 0 (inf: no limit) [rad/s], got {self.target_rate!r}")
        _optional_nonneg(self, "extend_angle_tol")
        if self.fit_attack_length is not None and not (
            isinstance(self.fit_attack_length, (int, float)) and math.isfinite(self.fit_attack_length)
        ):
            raise ParameterError(f"SwingSettings.fit_attack_length must be finite or None [m], got {self.fit_attack_length!r}")


#: A schedule of the swing settings with the desired energy: ``f(E^d [J]) -> SwingSettings``.
SwingSchedule = Callable[[float], SwingSettings]
