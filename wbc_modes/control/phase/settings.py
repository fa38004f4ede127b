"""The contact phase's settings (:mod:`~wbc_modes.control.phase`), frozen and validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from ...errors import ParameterError
from .._checks import _nonneg, _optional_nonneg, _positive

__all__ = ["ContactRule", "ContactSettings", "ForceSource"]

ContactRule = Literal["per_foot", "per_end"]
ForceSource = Literal["sensor", "joint_torque"]


@dataclass(frozen=True)
class ContactSettings:
    """Contact / phase detection (Fig. 5, §V-A) and the take-off rules that run.

    Attributes:
        force_threshold: δ_z [N]: a foot (or an end) is loaded above it.
        touchdown_dwell: Time all scheduled forces must exceed δ_z before a touch-down [s].
        takeoff_block: No take-off for this long after a touch-down (the impact bounce) [s].
        takeoff_dwell: A force must stay below δ_z this long to trigger a take-off [s].
        touchdown_window: A foot (per-end rule: an end) loaded above δ_z within this time of the flight counts as
            loaded for the touch-down [s] (0: all at once; see
            :class:`~wbc_modes.control.phase.state_machine.ContactStateMachine`).
        stretch_margin: Take-off when a stance leg is longer than r_atk + this [m] (``None``: no stretch rule).
        force_source: ``"sensor"`` (the simulator's foot sensors) or ``"joint_torque"`` (forces estimated from
            the previous tick's joint torques through the massless-leg statics λ = -J_legᵀ⁻¹ τ_leg).
        contact_rule: ``"per_foot"`` (the paper's, trot: touch-down when every scheduled foot is loaded,
            take-off when one is unloaded) or ``"per_end"`` (pronk: the largest force of each end, hind /
            front, at touch-down and of the whole group at take-off).
        takeoff_feasibility: Also take off (ż > 0) when the *passive* ground forces of this tick (springs,
            gravity and friction alone, τ_motor = 0) leave the feasible set λ_z >= f_z,min, |λ_x| <= μ λ_z:
            eq. (15)'s take-off point measured on the full robot.
        takeoff_apex_margin: A take-off needs a flight [m] (``None``: off; the trot preset's 0): while the trunk's ballistic apex from
            this tick is below the planned touch-down height minus this, the stretch rule waits for the stretched
            leg's foot to unload and the per-foot force rule needs every foot of the group unloaded
            (:func:`~wbc_modes.control.phase.takeoff.flight_too_low`).
        single_support_after: A stance on the landed feet of the group [s] (``None``: off; the presets' 0.03, the
            take-off block — the impact's bounce time): once a scheduled foot
            (per-end rule: an end) has been loaded above δ_z this long while another of the group is not, the stance
            begins on the loaded feet (the mode controller's wrench realised through them alone) and the late
            legs keep reaching for the ground under the flight controller until their feet load for
            ``touchdown_dwell`` and join.  Without it the landed foot stays under the flight PD (held at the
            attack length) until its partner lands.  Within ``takeoff_block`` a foot on the ground whose force
            falls below ``bounce_fraction`` δ_z for ``takeoff_dwell`` has bounced off: it is late again (while
            another of the group stays loaded).
        bounce_fraction: With ``single_support_after``: the fraction of δ_z under which a stance foot is in the
            air, in (0, 1].  Not δ_z itself: a foot on the ground carries the QP's f_z,min (= δ_z in the presets)
            and measures a few tenths of a newton under it (4.8 N for δ_z = 5 N in the level 14 J trot).
    """

    force_threshold: float = 5.0  # [N]
    touchdown_dwell: float = 0.002  # [s]
    takeoff_block: float = 0.03  # [s]
    takeoff_dwell: float = 0.003  # [s]
    touchdown_window: float = 0.0  # [s]
    stretch_margin: float | None = 0.0  # [m]
    force_source: ForceSource = "sensor"
    contact_rule: ContactRule = "per_foot"
    takeoff_feasibility: bool = False
    takeoff_apex_margin: float | None = 0.0  # [m]
    single_support_after: float | None = 0.03  # [s]
    bounce_fraction: float = 0.5

    def __post_init__(self) -> None:
        _positive(self, "force_threshold")
        _nonneg(self, "touchdown_dwell", "takeoff_block", "takeoff_dwell", "touchdown_window")
        _optional_nonneg(self, "stretch_margin", "single_support_after")
        b = self.bounce_fraction
        if not (isinstance(b, (int, float)) and not isinstance(b, bool) and 0.0 < b <= 1.0):
            raise ParameterError(f"ContactSettings.bounce_fraction must be in (0, 1], got {b!r}")
        m = self.takeoff_apex_margin
        if m is not None and not (isinstance(m, (int, float)) and not isinstance(m, bool) and math.isfinite(m)):
            raise ParameterError(f"ContactSettings.takeoff_apex_margin must be a finite length [m] or None, got {m!r}")
        if self.force_source not in ("sensor", "joint_torque"):
            raise ParameterError(f"ContactSettings.force_source must be 'sensor' or 'joint_torque', got {self.force_source!r}")
        if self.contact_rule not in ("per_foot", "per_end"):
            raise ParameterError(f"ContactSettings.contact_rule must be 'per_foot' or 'per_end', got {self.contact_rule!r}")
