"""The ground under the robot, estimated from where its stance feet stand (a blind robot's terrain estimate).

The paper's controller assumes level ground at z = 0: the flight energy counts the trunk's height over it, the
predicted time to touch-down falls to the planned touch-down height over it, and the swing legs clear it.  On
a step, a slope or rough ground those heights are off by the terrain's height — on a 2 cm step up a 2 cm
clearance is gone, on a 3° slope the ground is 5 cm higher one metre on.  :class:`GroundEstimate` replaces
z = 0 by the ground the stance feet measured (the controller's own kinematics, no terrain map):

* ``"flat"`` — z = 0 everywhere (the paper's assumption);
* ``"height"`` — the mean height of the last stance's feet;
* ``"plane"`` — the line through the last stance's hind and front feet, ``z_g(x) = z_0 + s (x − x_0)``, so a
  slope is followed ahead of the feet (both ends must stand at least :data:`MIN_BASE` apart along x, else the
  height only).

The estimate is updated on every stance tick (the stance feet do not move) and kept through the flight.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError

__all__ = ["GROUND_MODELS", "MIN_BASE", "GroundEstimate", "GroundModel"]

GroundModel = Literal["flat", "height", "plane"]
GROUND_MODELS: tuple[str, ...] = ("flat", "height", "plane")

#: Shortest hind-to-front distance along x of the stance feet from which a slope is estimated [m].
MIN_BASE = 0.05


class GroundEstimate:
    """Ground height z_g(x) [m] from the stance feet (see the module docstring).

    Args:
        model: ``"flat"``, ``"height"`` or ``"plane"``.
        foot_radius: ρ: a foot's centre stands ρ over the ground [m].

    Raises:
        ParameterError: an unknown model or a negative foot radius.
    """

    def __init__(self, model: GroundModel = "plane", foot_radius: float = 0.0) -> None:
        if model not in GROUND_MODELS:
            raise ParameterError(f"ground model must be one of {GROUND_MODELS}, got {model!r}")
        if not (np.isfinite(foot_radius) and foot_radius >= 0.0):
            raise ParameterError(f"foot_radius must be finite and >= 0 [m], got {foot_radius!r}")
        self.model = model
        self.foot_radius = float(foot_radius)
        self.z0 = 0.0  # [m] ground height at x0
        self.x0 = 0.0  # [m]
        self.slope = 0.0  # dz/dx

    def reset(self, z0: float = 0.0) -> None:
        """Level ground at height ``z0`` [m] (a run's start: the ground the robot starts over)."""
        self.z0, self.x0, self.slope = float(z0), 0.0, 0.0

    def update(self, feet: ArrayLike, n_hind: int) -> None:
        """Measure the ground under the stance feet.

        Args:
            feet: World (x, z) of the stance feet's centres (n, 2) [m], the hind feet first.
            n_hind: How many of them are hind feet (the rest are front feet).
        """
        if self.model == "flat":
            return
        f = np.asarray(feet, dtype=np.float64)
        if not np.all(np.isfinite(f)):  # a non-finite state: keep the last estimate
            return
        z = f[:, 1] - self.foot_radius
        if self.model == "plane" and 0 < n_hind < len(f):
            xh, zh = float(np.mean(f[:n_hind, 0])), float(np.mean(z[:n_hind]))
            xf, zf = float(np.mean(f[n_hind:, 0])), float(np.mean(z[n_hind:]))
            if abs(xf - xh) >= MIN_BASE:
                self.x0, self.z0 = 0.5 * (xh + xf), 0.5 * (zh + zf)
                self.slope = (zf - zh) / (xf - xh)
                return
        self.x0, self.z0, self.slope = float(np.mean(f[:, 0])), float(np.mean(z)), 0.0

    def height(self, x: float) -> float:
        """z_g(x) [m]."""
        return self.z0 + self.slope * (float(x) - self.x0)
