"""Take-off rules of the phase estimator (paper Fig. 5, §V-A): small objects that each look at this tick's
measurements (:class:`PhaseInputs`) and answer with the legs that trigger a take-off, or ``None``:

* :class:`ForceTakeoff` — a scheduled foot (per-end rule: the whole group) stays below δ_z for a dwell;
* :class:`StretchTakeoff` — a stance leg is longer than the planned r_atk plus a margin;
* :class:`PhaseTakeoff` — the trunk reached the planned take-off point of the mode (eq. 15, mirror of the
  touch-down state) while rising (in no preset, and no setting adds it: ``ctrl.phase.add_rule(PhaseTakeoff(m))``);
* :class:`FeasibilityTakeoff` — the passive ground forces of this tick (springs, gravity, friction; no motor)
  leave the feasible set while rising: eq. (15)'s take-off point measured on the robot.

The :class:`~wbc_modes.control.phase.estimator.PhaseEstimator` runs them (added and removed by name) on the legs on
the ground.

**A take-off needs a flight** (``ContactSettings.takeoff_apex_margin``, :func:`flight_too_low`; in the trot
preset): the swing legs are planned to land at the trunk height z_TD of the plan's touch-down (eq. 15), and a
stance that ends with the trunk's ballistic apex ``z + max(ż, 0)² / 2g`` below z_TD (minus the margin) starts a flight that
never gets there — the landing legs, still extending, do not reach the ground while the trunk falls below z_TD
onto its knees (how the 14 J trot fell on the 5 mm height field: docs/guides/results.md, "Measurements behind
the docstrings").  With the margin set the stretch rule waits for a stretched leg's foot to unload,
and the per-foot force rule needs every foot of the group unloaded (the robot is airborne then anyway).  On
level ground the apex clears z_TD by ż_TO² / 2g and the rules fire as before.  Alone it
drops the 14 J trot on a 2 cm step up (a landing whose second foot never loads); the trot preset pairs it with
single support (:mod:`wbc_modes.control.phase.estimator`; docs/robustness_notes.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from ...errors import ParameterError

__all__ = [
    "FeasibilityTakeoff",
    "ForceTakeoff",
    "PhaseInputs",
    "PhaseTakeoff",
    "StretchTakeoff",
    "TakeoffRule",
    "flight_too_low",
    "passive_margin",
]

Array = NDArray[np.float64]


class PhaseInputs(NamedTuple):
    """What the phase rules may look at in one tick (legs in the controller's order).

    Attributes:
        t: Time [s].
        fz: Normal force per foot [N] (4,) (measured or estimated).
        r: Hip-to-foot length per leg [m] (4,).
        x_b: Trunk pose [x, z, φ] (3,).
        xdot_b: Trunk twist (3,).
        feet_x: World x of every foot centre [m] (4,).
        passive_margin: Feasibility margin of this tick's passive ground forces [N] (``inf`` when not
            computed), ``min_i min(λ_z,i - f_z,min, μ λ_z,i - |λ_x,i|)``.
        r_atk: Planned attack length r_atk [m] (eq. 15).
        x_takeoff: Planned take-off x of the trunk relative to the feet's midpoint [m] (eq. 15).
        direction: Direction of travel (+1 / -1).
        z_touchdown: The trunk's planned touch-down height over the estimated ground, world z [m] (eq. 15;
            ``-inf``: not given, :func:`flight_too_low` is then never true).
    """

    t: float
    fz: Array
    r: Array
    x_b: Array
    xdot_b: Array
    feet_x: Array
    passive_margin: float
    r_atk: float
    x_takeoff: float
    direction: int
    z_touchdown: float = -math.inf


class TakeoffRule(Protocol):
    """A take-off rule: ``rule(inputs, stance_idx, t_stance) -> trigger legs (indices) or None``."""

    name: str

    def reset(self) -> None:
        """Forget the rule's state (called at every phase transition)."""

    def __call__(self, inp: PhaseInputs, stance: Sequence[int], t_stance: float) -> tuple[int, ...] | None:
        """Indices of the legs that trigger a take-off now, or ``None``.

        Args:
            inp: This tick's measurements.
            stance: Indices of the stance legs.
            t_stance: Time since the touch-down [s].
        """


def flight_too_low(inp: PhaseInputs, margin: float | None, g: float) -> bool:
    """The trunk's ballistic apex from this tick, ``z + max(ż, 0)² / 2g``, is below the planned touch-down
    height minus ``margin`` [m] (module docstring; ``margin`` None: never)."""
    if margin is None:
        return False
    zd = float(inp.xdot_b[1])
    apex = float(inp.x_b[1]) + (0.5 * zd * zd / g if zd > 0.0 else 0.0)
    return apex < inp.z_touchdown - margin


class ForceTakeoff:
    """A stance foot (per-end rule: every foot of the group) stays below δ_z for ``dwell`` [s].

    With ``apex_margin`` set, a per-foot rule needs every foot of the group below δ_z while the flight would
    be too low (:func:`flight_too_low`, ``g`` [m/s²]).
    """

    name = "force"

    def __init__(self, threshold: float, dwell: float, per_end: bool = False, apex_margin: float | None = None,
                 g: float = 9.81) -> None:
        self.threshold = float(threshold)
        self.dwell = float(dwell)
        self.per_end = bool(per_end)
        self.apex_margin = None if apex_margin is None else float(apex_margin)
        self.g = float(g)
        self._below_since: float | None = None

    def reset(self) -> None:
        self._below_since = None

    def __call__(self, inp: PhaseInputs, stance: Sequence[int], t_stance: float) -> tuple[int, ...] | None:
        fz = inp.fz
        f = [float(fz[i]) for i in stance]  # floats: a few feet
        per_end = self.per_end or flight_too_low(inp, self.apex_margin, self.g)
        th = self.threshold
        low = max(f) < th if per_end else any(fi < th for fi in f)
        if not low:
            self._below_since = None
            return None
        if self._below_since is None:
            self._below_since = inp.t
        if inp.t - self._below_since < self.dwell - 1e-12:
            return None
        return tuple(stance) if per_end else tuple(i for i, fi in zip(stance, f) if fi < self.threshold)


class _MarginRule:
    """A stateless rule with a margin [m]."""

    name = ""

    def __init__(self, margin: float = 0.0) -> None:
        if not math.isfinite(margin):
            raise ParameterError(f"{type(self).__name__} margin must be finite [m], got {margin!r}")
        self.margin = float(margin)

    def reset(self) -> None:
        """Nothing to forget."""


class StretchTakeoff(_MarginRule):
    """A stance leg is longer than r_atk + ``margin`` [m] (fires at once); with ``apex_margin`` set, while the
    flight would be too low (:func:`flight_too_low`, ``g`` [m/s²]) only a stretched leg whose foot is unloaded
    (below ``threshold`` [N]): one that still pushes gives the trunk the rise it lacks, one that does not is
    lifting off (held in stance it is dragged to full extension)."""

    name = "stretch"

    def __init__(self, margin: float = 0.0, apex_margin: float | None = None, g: float = 9.81,
                 threshold: float = 0.0) -> None:
        super().__init__(margin)
        self.apex_margin = None if apex_margin is None else float(apex_margin)
        self.g = float(g)
        self.threshold = float(threshold)

    def __call__(self, inp: PhaseInputs, stance: Sequence[int], t_stance: float) -> tuple[int, ...] | None:
        long = tuple(i for i in stance if inp.r[i] > inp.r_atk + self.margin)
        if long and flight_too_low(inp, self.apex_margin, self.g):
            long = tuple(i for i in long if inp.fz[i] < self.threshold)
        return long or None


class PhaseTakeoff(_MarginRule):
    """The trunk reached the planned take-off point, ``s (x - x_mid) >= s x_TO - margin``, with ż > 0."""

    name = "phase"

    def __call__(self, inp: PhaseInputs, stance: Sequence[int], t_stance: float) -> tuple[int, ...] | None:
        if inp.xdot_b[1] <= 0.0:
            return None
        fx = inp.feet_x[list(stance)]
        xi = inp.x_b[0] - 0.5 * (float(fx.min()) + float(fx.max()))
        d = inp.direction
        return tuple(stance) if d * xi >= d * inp.x_takeoff - self.margin else None


class FeasibilityTakeoff:
    """The passive ground forces left the feasible set (``passive_margin < 0``) with ż > 0, at least
    ``block`` [s] after the touch-down.

    With ``lag_ticks = 1`` (the default, as the pronk was measured) the rule acts on the margin of the previous
    stance tick, i.e. the take-off comes one tick after the forces left the set: the margin is that of the
    passive forces the previous tick's QP was built on, and one tick confirms it; 0 acts at once (a rule of
    your own through ``PhaseEstimator.add_rule``).  The rule computes nothing itself: the margin is an input of
    this tick (:class:`PhaseInputs`).
    """

    name = "feasibility"
    needs_passive = True

    def __init__(self, block: float = 0.0, lag_ticks: int = 1) -> None:
        if lag_ticks not in (0, 1):
            raise ParameterError(f"FeasibilityTakeoff.lag_ticks must be 0 or 1, got {lag_ticks!r}")
        self.block = float(block)
        self.lag_ticks = int(lag_ticks)
        self._prev = math.inf

    def reset(self) -> None:
        self._prev = math.inf

    def __call__(self, inp: PhaseInputs, stance: Sequence[int], t_stance: float) -> tuple[int, ...] | None:
        margin = self._prev if self.lag_ticks else inp.passive_margin
        self._prev = inp.passive_margin
        if inp.xdot_b[1] > 0.0 and margin < 0.0 and t_stance >= self.block - 1e-12:
            return tuple(stance)
        return None




def passive_margin(lam: Array, mu: float, fz_min: float) -> float:
    """Feasibility margin of planar contact forces ``[λ_x,1, λ_z,1, ...]`` [N] (< 0: outside the set)."""
    lx, lz = lam[0::2], lam[1::2]
    return float(np.min(np.minimum(lz - fz_min, mu * lz - np.abs(lx)))) if lam.size else math.inf
