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

from collections import deque
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike

from ...errors import ParameterError
from .._checks import GROUND_MODELS
from ._kernels import ground_fit

if TYPE_CHECKING:  # pragma: no cover
    from .estimators import TickRecord

__all__ = ["GROUND_MODELS", "MIN_BASE", "ROUGHNESS_STANCES", "STANCES", "GroundEstimate", "GroundModel"]

GroundModel = Literal["flat", "height", "plane"]

#: Shortest spread along x of the footholds from which a slope is estimated [m].
MIN_BASE = 0.05
#: No ground points (an empty (0, 2) array; never written).
_NO_POINTS = np.zeros((0, 2))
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
        self._cur = np.zeros((4, 2))  # ground points (x, z_g) of this stance in its first _n_cur rows [m]
        self._n_cur = 0
        self._stance: object = None  # the stance whose feet are self._cur
        self._prev: deque[np.ndarray] = deque(maxlen=stances - 1)  # those of the stances before
        self._prev_pts = _NO_POINTS  # the same, one array (oldest first): the compiled fit's input
        self.roughness = 0.0  # [m] RMS prediction error of the recent footholds
        self._pred = (0.0, 0.0, 0.0)  # (x0, z0, slope) of the estimate before this stance
        self._err2 = (0.0, 0)  # sum of this stance's footholds' squared prediction errors [m^2], their count
        self._old_err2: deque[tuple[float, int]] = deque(maxlen=roughness_stances - 1)  # those of the stances before
        self._old_e2, self._old_n = np.zeros(0), 0  # the same as the compiled fit takes them
        self._out = np.zeros(5)

    def reset(self, z0: float = 0.0) -> None:
        """Level ground at height ``z0`` [m] (a run's start: the ground the robot starts over)."""
        self.z0, self.x0, self.slope = float(z0), 0.0, 0.0
        self._stance = None
        self._prev.clear()
        self._prev_pts, self._n_cur = _NO_POINTS, 0
        self.roughness = 0.0
        self._pred = (0.0, self.z0, 0.0)
        self._err2 = (0.0, 0)
        self._old_err2.clear()
        self._old_e2, self._old_n = np.zeros(0), 0

    #: Its name among the controller's estimators (:mod:`wbc_modes.control.estimation.estimators`).
    name = "ground"
    needs_dynamics = False

    def end_tick(self, record: TickRecord) -> None:
        """A stance tick measures the ground under the feet on the ground (:meth:`update`); flight ticks none."""
        if record.stance:
            self.update(record.foot_pos, record.phase_start)

    def update(self, feet: ArrayLike, stance: object = None) -> None:
        """Measure the ground under the stance feet (one compiled call, :func:`~wbc_modes.control.estimation.
        _kernels.ground_fit`, every stance tick; the stances' bookkeeping here, when a stance begins).

        Args:
            feet: World (x, z) of the stance feet's centres (n, 2) [m].
            stance: Which stance this is (e.g. the touch-down's time): feet of a new stance push the previous
                stance's back to the ones kept (``None``: every call is the same stance).
        """
        if self.model == "flat":
            return
        f = np.ascontiguousarray(feet, dtype=np.float64)
        if f.ndim != 2 or f.shape[1] != 2 or f.shape[0] == 0:
            return
        if stance != self._stance:  # a new stance: its footholds are predicted by the estimate before it
            if not np.isfinite(f).all():  # a non-finite state: keep the estimate (and the stances)
                return
            if self._stance is not None:
                if self.stances > 1:
                    self._prev.append(self._cur[:self._n_cur].copy())
                    self._prev_pts = np.concatenate(list(self._prev)) if self._prev else _NO_POINTS
                if self._old_err2.maxlen:
                    self._old_err2.append(self._err2)
                    self._old_e2 = np.array([e for e, _ in self._old_err2])
                    self._old_n = sum(k for _, k in self._old_err2)
            self._pred = (self.x0, self.z0, self.slope)
        px, pz, ps = self._pred
        out, n = self._out, f.shape[0]
        if n > self._cur.shape[0]:
            self._cur = np.zeros((n, 2))
        if not ground_fit(self._prev_pts, f, self.foot_radius, px, pz, ps, self._old_e2, self._old_n,
                          int(self.model == "plane"), MIN_BASE, out, self._cur):  # (this stance's points: _cur)
            return  # a non-finite foot: keep the estimate
        self._stance, self._n_cur = stance, n
        self._err2 = (float(out[3]), n)
        self.roughness = float(out[4])
        self.x0, self.z0, self.slope = float(out[0]), float(out[1]), float(out[2])

    def height(self, x: float) -> float:
        """z_g(x) [m]."""
        return self.z0 + self.slope * (float(x) - self.x0)

    def state(self, x: float) -> np.ndarray:
        """[z_g(x) [m], slope, roughness [m]] (what the controller logs each tick)."""
        return np.array((self.height(x), self.slope, self.roughness))
