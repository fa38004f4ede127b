"""The ground under the robot, estimated from where its stance feet stand (a blind robot's terrain estimate).

The paper's controller assumes level ground at z = 0: the flight energy counts the trunk's height over it, the
predicted time to touch-down falls to the planned touch-down height over it, and the swing legs clear it.  On
a step, a slope or rough ground those heights are off by the terrain's height — on a 2 cm step up a 2 cm
clearance is gone, on a 3° slope the ground is 5 cm higher one metre on.  :class:`GroundEstimate` replaces
z = 0 by the ground the stance feet measured (the controller's own kinematics, no terrain map):

* ``"flat"`` — z = 0 everywhere (the paper's assumption);
* ``"height"`` — the mean height of the last stance's feet;
* ``"plane"`` — the least-squares line ``z_g(x) = z_0 + s (x − x_0)`` through the footholds of the last two
  stances (a trot: four feet on two diagonals; a pronk: eight), so a slope is followed ahead of the feet
  (the footholds must spread at least :data:`MIN_BASE` along x, else the height only).  Two stances, not one:
  the line through one stance's two feet follows a slope as well but turns a rough ground's bumps into slopes
  (docs/guides/results.md, "Measurements behind the docstrings").

The estimate is updated on every stance tick (the stance feet do not move) and kept through the flight.

**Roughness.**  Each foothold is also compared with the ground the estimate predicted for it before its stance
began (the line fitted to the stances before); :attr:`GroundEstimate.roughness` is the RMS of these prediction
errors over the footholds of the last ``roughness_stances`` stances [m].  On level ground and on a slope the
line predicts the footholds to a fraction of a millimetre; on a step the first footholds on the new level err
by the step's height; on a random height field by about its RMS.  The swing legs clear the ground by a margin
of it (``SwingSettings.roughness_margin``).
"""

from __future__ import annotations

import math
from collections import deque
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike

from ...errors import ParameterError
from .._checks import GROUND_MODELS

if TYPE_CHECKING:  # pragma: no cover
    from .estimators import TickRecord

__all__ = ["GROUND_MODELS", "MIN_BASE", "ROUGHNESS_STANCES", "STANCES", "GroundEstimate", "GroundModel"]

GroundModel = Literal["flat", "height", "plane"]

#: Shortest spread along x of the footholds from which a slope is estimated [m].
MIN_BASE = 0.05
#: Stances whose footholds the plane is fitted to (default).
STANCES = 2
#: Stances whose footholds' prediction errors the roughness is the RMS of (default).
ROUGHNESS_STANCES = 4


class GroundEstimate:
    """Ground height z_g(x) [m] from the stance feet (see the module docstring).

    Args:
        model: ``"flat"``, ``"height"`` or ``"plane"``.
        foot_radius: ρ: a foot's centre stands ρ over the ground [m].
        stances: How many stances' footholds the plane is fitted to (this one and the ones before).
        roughness_stances: How many stances' footholds (this one and the ones before) the roughness is
            the RMS prediction error of.

    Raises:
        ParameterError: an unknown model, a negative foot radius or a stance count below 1.
    """

    def __init__(self, model: GroundModel = "plane", foot_radius: float = 0.0, stances: int = STANCES,
                 roughness_stances: int = ROUGHNESS_STANCES) -> None:
        if model not in GROUND_MODELS:
            raise ParameterError(f"ground model must be one of {GROUND_MODELS}, got {model!r}")
        if not (np.isfinite(foot_radius) and foot_radius >= 0.0):
            raise ParameterError(f"foot_radius must be finite and >= 0 [m], got {foot_radius!r}")
        if isinstance(stances, bool) or not isinstance(stances, int) or stances < 1:
            raise ParameterError(f"stances must be an integer >= 1, got {stances!r}")
        if isinstance(roughness_stances, bool) or not isinstance(roughness_stances, int) or roughness_stances < 1:
            raise ParameterError(f"roughness_stances must be an integer >= 1, got {roughness_stances!r}")
        self.model = model
        self.stances = stances
        self.foot_radius = float(foot_radius)
        self.z0 = 0.0  # [m] ground height at x0
        self.x0 = 0.0  # [m]
        self.slope = 0.0  # dz/dx
        self._cur: list[tuple[float, float]] = []  # ground points (x, z_g) of this stance [m]
        self._stance: object = None  # the stance whose feet are self._cur
        self._prev: deque[list[tuple[float, float]]] = deque(maxlen=stances - 1)  # those of the stances before
        self.roughness = 0.0  # [m] RMS prediction error of the recent footholds
        self._pred = (0.0, 0.0, 0.0)  # (x0, z0, slope) of the estimate before this stance
        self._err2 = (0.0, 0)  # sum of this stance's footholds' squared prediction errors [m^2], their count
        self._old_err2: deque[tuple[float, int]] = deque(maxlen=roughness_stances - 1)  # those of the stances before

    def reset(self, z0: float = 0.0) -> None:
        """Level ground at height ``z0`` [m] (a run's start: the ground the robot starts over)."""
        self.z0, self.x0, self.slope = float(z0), 0.0, 0.0
        self._stance = None
        self._prev.clear()
        self._cur = []
        self.roughness = 0.0
        self._pred = (0.0, self.z0, 0.0)
        self._err2 = (0.0, 0)
        self._old_err2.clear()

    #: Its name among the controller's estimators (:mod:`wbc_modes.control.estimation.estimators`).
    name = "ground"
    needs_dynamics = False

    def end_tick(self, record: TickRecord) -> None:
        """A stance tick measures the ground under the feet on the ground (:meth:`update`); flight ticks none."""
        if record.stance:
            self.update(record.foot_pos, record.phase_start)

    def update(self, feet: ArrayLike, stance: object = None) -> None:
        """Measure the ground under the stance feet (plain floats: a handful of points, every stance tick).

        Args:
            feet: World (x, z) of the stance feet's centres (n, 2) [m].
            stance: Which stance this is (e.g. the touch-down's time): feet of a new stance push the previous
                stance's back to the ones kept (``None``: every call is the same stance).
        """
        if self.model == "flat":
            return
        f = feet if isinstance(feet, np.ndarray) else np.asarray(feet, dtype=np.float64)
        if f.ndim != 2 or f.shape[1] != 2:
            return
        rho = self.foot_radius
        pts = []
        for x, z in f.tolist():
            if not (math.isfinite(x) and math.isfinite(z)):  # a non-finite state: keep the estimate
                return
            pts.append((float(x), float(z) - rho))
        if stance != self._stance:  # a new stance: its footholds are predicted by the estimate before it
            if self._stance is not None:
                if self.stances > 1:
                    self._prev.append(self._cur)
                if self._old_err2.maxlen:
                    self._old_err2.append(self._err2)
            self._pred = (self.x0, self.z0, self.slope)
        self._stance, self._cur = stance, pts
        px, pz, ps = self._pred
        self._err2 = (sum([(z - pz - ps * (x - px)) ** 2 for x, z in pts]), len(pts))
        e2, n_e = self._err2
        for old_e2, old_n in self._old_err2:
            e2 += old_e2
            n_e += old_n
        self.roughness = math.sqrt(e2 / n_e)
        # sums in one pass each (left to right, as sum() adds): the same floats as separate sums
        if self.model == "plane":
            allp = [p for old in self._prev for p in old] + pts if self._prev else pts
            sx = sz = 0.0
            lo = hi = allp[0][0]
            for x, z in allp:
                sx += x
                sz += z
                lo = min(lo, x)
                hi = max(hi, x)
            n = len(allp)
            xm, zm = sx / n, sz / n
            sxx = sxz = 0.0
            for x, z in allp:
                dx = x - xm
                sxx += dx * dx
                sxz += dx * (z - zm)
            if hi - lo >= MIN_BASE and sxx > 0.0:
                self.x0, self.z0, self.slope = xm, zm, sxz / sxx
                return
        n = len(pts)
        sx = sz = 0.0
        for x, z in pts:
            sx += x
            sz += z
        self.x0, self.z0, self.slope = sx / n, sz / n, 0.0

    def height(self, x: float) -> float:
        """z_g(x) [m]."""
        return self.z0 + self.slope * (float(x) - self.x0)

    def state(self, x: float) -> np.ndarray:
        """[z_g(x) [m], slope, roughness [m]] (what the controller logs each tick)."""
        return np.array((self.height(x), self.slope, self.roughness))
