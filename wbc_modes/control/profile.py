"""The controller's public profiling hook: a clock its tick reports each stage's end to.

``ctrl.profile(StageClock())`` times every stage of every tick (``lap(stage)``: the time since the previous mark
goes to ``stage``; what no stage claims is ``"other"``), so a benchmark or a user measures the tick through the
API instead of wrapping the controller's methods.  The default :class:`NullClock` does nothing: a tick pays one
method call per stage (≈ 1 µs in all), not a branch on a setting.

Stages, in the order of a stance tick: ``sense`` (joints, forces, the springs' torques and their estimate's
row), ``phase`` (the contact state machine, with the stance terms and passive margin when a take-off rule needs
them), ``swing``, ``robot_terms`` (Pinocchio's M, h, J of the stance group, unless the phase computed them),
``mode_controller`` (eqs. 16–18), ``stance_other`` (f_k, the spring matching, the QP's known forces and the
result's scatter), ``qp_build``, ``qp_solve``, ``energy`` (eq. 18; in flight the flight energy, with the one
Pinocchio pass of M, h and the centre of mass), ``estimators``, ``output``.
"""

from __future__ import annotations

import time
from typing import Protocol

import numpy as np

__all__ = ["Clock", "NullClock", "StageClock"]


class Clock(Protocol):
    """What the tick reports to."""

    def start(self) -> None:
        """A tick begins."""

    def lap(self, stage: str) -> None:
        """``stage`` ended now."""

    def end(self, stance: bool) -> None:
        """The tick ended (``stance``: a stance tick)."""


class NullClock:
    """The default clock: measures nothing."""

    def start(self) -> None:
        pass

    def lap(self, stage: str) -> None:
        pass

    def end(self, stance: bool) -> None:
        pass


class StageClock:
    """Times each stage of each tick (``time.perf_counter``).

    Attributes:
        rows: Per tick: (stance tick, total [s], {stage: time [s]}) with ``"other"`` the time no stage claimed.
    """

    def __init__(self) -> None:
        self.rows: list[tuple[bool, float, dict[str, float]]] = []
        self._acc: dict[str, float] = {}
        self._t0 = self._t = 0.0

    def start(self) -> None:
        self._acc = {}
        self._t0 = self._t = time.perf_counter()

    def lap(self, stage: str) -> None:
        t = time.perf_counter()
        self._acc[stage] = self._acc.get(stage, 0.0) + (t - self._t)
        self._t = t

    def end(self, stance: bool) -> None:
        t = time.perf_counter()
        acc = self._acc
        acc["other"] = acc.get("other", 0.0) + (t - self._t)
        self.rows.append((bool(stance), t - self._t0, acc))

    def medians_us(self, stance: bool = True) -> dict[str, float]:
        """Median time [µs] of each stage over the stance (or flight) ticks, and of the whole tick (``"total"``);
        a stage absent from a tick counts 0 there."""
        rows = [(total, acc) for st, total, acc in self.rows if st == stance]
        if not rows:
            return {}
        stages = sorted({k for _, acc in rows for k in acc})
        out = {k: float(np.median([acc.get(k, 0.0) for _, acc in rows]) * 1e6) for k in stages}
        out["total"] = float(np.median([total for total, _ in rows]) * 1e6)
        return out
