"""The planned swing's settings (:mod:`wbc_modes.control.swing.path`), frozen and validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...errors import ParameterError

__all__ = ["PathSettings"]


@dataclass(frozen=True)
class PathSettings:
    """The chosen numbers of the planned swing (everything else follows from the plan and the legs).

    Attributes:
        clearance: Least foot clearance over level ground c [m] while the other pair is in stance (in the
            flights the trunk carries the feet off and onto the ground); ``None``: the foot's radius ρ.  The
            controller adds the ground estimate's roughness margin on line (its cap on the path's lengths).
        abs_work_weight: Weight of the motors' |work| beside their electrical energy (1: a joule of |work|
            costs as much as a joule from the battery).
        torque_fraction: The path's motor torques stay within this fraction of the limits (the PD's room).
        pitch_max: Largest trunk pitch the legs' reaction may cause within a flight [rad].
        resistance: Motor winding resistance R [Ω] (the energy accounting's).
        torque_constant: k_t at the joint [N m/A].
        control_points: B-spline coefficients per polar coordinate.
        samples_per_second: Grid of the cost and the constraints [1/s].
        smoothing: Width of the smoothed |·| and max(·, 0) [W].
        length_margin: Lengths stay this far inside the reach [m].
        max_iterations: SLSQP iterations per start.
        hold_fraction: The leg reaches the attack configuration this fraction of the last flight before the
            planned touch-down and holds it (a touch-down earlier than planned then meets a leg at rest at its
            attack configuration, not one still swinging forward near the ground).
        free_arrival: The leg angle's rate at the touch-down is free instead of 0 (needs ``hold_fraction`` 0):
            the leg may swing through its attack angle as a pendulum released ahead of it, with the springs,
            instead of being held there against them.
    """

    clearance: float | None = 0.015  # [m]
    abs_work_weight: float = 1.0
    torque_fraction: float = 0.8
    pitch_max: float = math.radians(0.5)  # [rad]
    resistance: float = 0.3  # [Ω]
    torque_constant: float = 0.225  # [N m/A]
    control_points: int = 26
    samples_per_second: float = 400.0  # [1/s]
    smoothing: float = 0.5  # [W]
    length_margin: float = 0.02  # [m]
    max_iterations: int = 300
    hold_fraction: float = 0.5
    free_arrival: bool = False

    def __post_init__(self) -> None:
        for name in ("abs_work_weight", "torque_fraction", "pitch_max", "resistance", "torque_constant",
                     "samples_per_second", "smoothing", "length_margin"):
            v = getattr(self, name)
            if (isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0)
                    or (name != "abs_work_weight" and v == 0)):
                bound = ">= 0" if name == "abs_work_weight" else "> 0"
                raise ParameterError(f"PathSettings.{name} must be finite and {bound}, got {v!r}")
        c = self.clearance
        if c is not None and (isinstance(c, bool) or not isinstance(c, (int, float)) or not (math.isfinite(c) and c >= 0)):
            raise ParameterError(f"PathSettings.clearance must be >= 0 or None [m], got {self.clearance!r}")
        if isinstance(self.control_points, bool) or not (isinstance(self.control_points, int) and self.control_points >= 8):
            raise ParameterError(f"PathSettings.control_points must be an integer >= 8, got {self.control_points!r}")
        if isinstance(self.max_iterations, bool) or not (isinstance(self.max_iterations, int) and self.max_iterations >= 1):
            raise ParameterError(f"PathSettings.max_iterations must be an integer >= 1, got {self.max_iterations!r}")
        if not (isinstance(self.hold_fraction, (int, float)) and 0.0 <= self.hold_fraction < 1.0):
            raise ParameterError(f"PathSettings.hold_fraction must lie in [0, 1), got {self.hold_fraction!r}")
        if not isinstance(self.free_arrival, bool):
            raise ParameterError(f"PathSettings.free_arrival must be True or False, got {self.free_arrival!r}")
        if self.free_arrival and self.hold_fraction != 0.0:
            raise ParameterError(f"PathSettings.free_arrival needs hold_fraction = 0 (a held leg arrives at rest), "
                                 f"got hold_fraction = {self.hold_fraction!r}")
        if self.torque_fraction > 1.0:
            raise ParameterError(f"PathSettings.torque_fraction must lie in (0, 1], got {self.torque_fraction!r}")
