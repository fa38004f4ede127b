"""Holding a commanded speed: a loop around the planner's speed → energy map (eq. 15, Fig. 7).

The planner maps a speed to the energy whose planned gait runs at it; on the full robot that map is off by a few
per cent (leg masses, the phase rules, the swing), so a speed command is held by measuring what the robot runs
and correcting the target energy through the map::

    v̄_k = d · (x_k − x_{k−w}) / (t_k − t_{k−w})              (the last w steps, between touch-downs)
    E*_{k+1} = E*_k + g (E(v*) − E(v̄_k))                      (E(·): the planner's inverse speed map)

integral action on the map: at a steady gait v̄ = v*.  The target moves only once E^d has reached the last one and
the gait has had ``settle_steps`` steps at it (the speed follows the energy within about a stride; correcting
before that winds the loop up), and is rounded to ``quantum`` (each energy is planned once and cached).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    from ..planning import GaitPlanner

__all__ = ["SpeedLoop", "SpeedLoopSettings", "StrideSpeed"]


@dataclass(frozen=True)
class SpeedLoopSettings:
    """The speed loop's settings.

    Attributes:
        gain: g, the fraction of the energy error (through the map) corrected per correction.
        window_steps: w, the steps the measured speed is averaged over (2: a trot's stride, both pairs).
        settle_steps: Steps at a new target energy before the next correction.
        quantum: Target energies are rounded to this [J].
    """

    gain: float = 0.5
    window_steps: int = 2
    settle_steps: int = 2
    quantum: float = 0.05  # [J]

    def __post_init__(self) -> None:
        if not (isinstance(self.gain, (int, float)) and 0.0 < self.gain <= 1.0):
            raise ParameterError(f"SpeedLoopSettings.gain must lie in (0, 1], got {self.gain!r}")
        for name in ("window_steps", "settle_steps"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ParameterError(f"SpeedLoopSettings.{name} must be an integer >= 1, got {v!r}")
        if not (isinstance(self.quantum, (int, float)) and math.isfinite(self.quantum) and self.quantum > 0):
            raise ParameterError(f"SpeedLoopSettings.quantum must be finite and > 0 [J], got {self.quantum!r}")


class StrideSpeed:
    """The mean speed over the last ``window`` steps, from the trunk's x at each touch-down.

    Args:
        window: Steps averaged (>= 1).
        direction: +1 towards +x (the speed is ``direction`` · ẋ̄, ≥ 0 when the robot goes its way).
    """

    def __init__(self, window: int = 2, direction: int = 1) -> None:
        self.window, self.direction = int(window), int(direction)
        self._marks: deque[tuple[float, float]] = deque(maxlen=self.window + 1)

    def touchdown(self, t: float, x: float) -> float | None:
        """Record a touch-down at ``t`` [s] with the trunk at ``x`` [m]; the mean speed [m/s] once ``window``
        steps are recorded, else ``None``."""
        self._marks.append((float(t), float(x)))
        return self.speed

    @property
    def speed(self) -> float | None:
        """The mean speed of the last ``window`` steps [m/s] (``None``: fewer recorded)."""
        if len(self._marks) <= self.window:
            return None
        (t0, x0), (t1, x1) = self._marks[0], self._marks[-1]
        return self.direction * (x1 - x0) / (t1 - t0) if t1 > t0 else None

    def reset(self) -> None:
        """Forget the touch-downs (a new run, or a new direction)."""
        self._marks.clear()


class SpeedLoop:
    """Holds a commanded mean speed by correcting the target energy at touch-downs (see the module docstring).

    Args:
        planner: The gait's planner (its speed ↔ energy map and energy range).
        settings: The loop's settings.
        direction: Direction of travel (+1 towards +x).
    """

    def __init__(self, planner: GaitPlanner, settings: SpeedLoopSettings | None = None, direction: int = 1) -> None:
        self.planner = planner
        self.settings = settings if settings is not None else SpeedLoopSettings()
        self.meter = StrideSpeed(self.settings.window_steps, direction)
        #: The commanded speed [m/s] (``None``: no command, the loop only measures).
        self.commanded: float | None = None
        self._steps_at_target = 0
        self._range: tuple[float, float] | None = None  # the gait's energies and speeds, at the first command
        self._speeds = (0.0, 0.0)
        self._slopes = (0.0, 0.0)
        self._nodes: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0))

    def _ranges(self) -> tuple[float, float]:
        if self._range is None:
            E, v = self.planner.speed_table()  # the planned orbits' speeds: the map's nodes, planned once
            order = np.argsort(v)
            self._nodes = (v[order], E[order])
            lo, hi = self.planner.gait_energy_range
            self._range = (float(lo) + 1e-3, float(hi))  # E* (bisected to 1e-6 J) has no flight: 1 mJ above it
            self._speeds = (float(self._nodes[0][0]), float(self._nodes[0][-1]))
            k = max(1, min(len(v) - 1, int(np.searchsorted(E, E[0] + 1.0))))  # the end slopes over ≈ 1 J
            self._slopes = ((E[k] - E[0]) / (v[k] - v[0]),
                            (E[-1] - E[-1 - k]) / (v[-1] - v[-1 - k]))  # dE/dv [J s/m]
        return self._range

    def _energy(self, speed: float) -> float:
        """E(v), the planner's inverse speed map between its planned orbits (linear, so a tick plans nothing),
        continued beyond the gait's speed range along its end slopes (a measured speed past an end still tells
        how far the energy is off; the target itself stays clamped)."""
        self._ranges()
        (v0, v1), (vs, Es) = self._speeds, self._nodes
        if speed <= v0:
            return float(Es[0] + (speed - v0) * self._slopes[0])
        if speed >= v1:
            return float(Es[-1] + (speed - v1) * self._slopes[1])
        return float(np.interp(speed, vs, Es))

    def command(self, speed: float) -> float:
        """Hold ``speed`` [m/s] from now on; returns the open-loop target energy E(v*) [J] (the loop's start:
        a new command restarts it from the map; :meth:`follow` keeps the loop's correction).

        Raises:
            ParameterError: ``speed`` not finite and > 0.
            PlanningError: ``speed`` outside what the gait reaches (its planned range, named).
        """
        if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
            raise ParameterError(f"commanded speed must be finite and > 0 [m/s], got {speed!r}")
        E0 = self.planner.energy_for_speed(float(speed))
        self._ranges()
        self.commanded = float(speed)
        self._steps_at_target = 0
        return self._round(E0)

    def follow(self, speed: float) -> None:
        """A command that moves continuously (another robot's measured speed): the loop goes on from its target."""
        if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
            raise ParameterError(f"commanded speed must be finite and > 0 [m/s], got {speed!r}")
        self._ranges()
        self.commanded = float(speed)

    def stop(self) -> None:
        """No command: the target energy stays where it is (the loop goes on measuring)."""
        self.commanded = None

    def _round(self, energy: float) -> float:
        q = self.settings.quantum
        lo, hi = self._ranges()
        return min(max(round(energy / q) * q, lo), hi)

    def update(self, t: float, x: float, energy: float, target: float) -> float | None:
        """A touch-down at ``t`` [s], trunk at ``x`` [m], E^d = ``energy`` heading for ``target`` [J]: the new
        target energy [J], or ``None`` to keep it."""
        v = self.meter.touchdown(t, x)
        if self.commanded is None or v is None:
            return None
        if abs(energy - target) > 1e-9:  # E^d still on its way: the speed cannot tell yet
            self._steps_at_target = 0
            return None
        self._steps_at_target += 1
        if self._steps_at_target <= self.settings.settle_steps:
            return None
        new = self._round(target + self.settings.gain * (self._energy(self.commanded) - self._energy(v)))
        if abs(new - target) < 0.5 * self.settings.quantum:
            return None
        self._steps_at_target = 0
        return new
