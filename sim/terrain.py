"""Uneven ground for :class:`sim.world.PyBulletWorld`: a step, a slope or a random height field along x.

The robot is sagittal (it moves along x in the x-z plane), so every terrain varies along x only and is
flat for x < ``x_start`` (the robot starts at x = 0).  A terrain is one static PyBullet body (the world's
``ground``, so its contact query stays one call):

* ``step``  — two boxes: the floor up to ``x_start`` with its top at z = 0, the rest at ``step_height``;
* ``slope`` — the floor, then a box tilted by ``slope_deg`` whose top starts at (``x_start``, 0);
* ``heightfield`` — ``GEOM_HEIGHTFIELD`` with one i.i.d. Gaussian height per ``cell`` along x (scaled to an
  surface RMS of exactly ``rms`` over the rough part, drawn from the run's seed), linear in between.

:meth:`Terrain.height` is the ground's height under a point (used by the fall check).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pybullet as pb

__all__ = ["Terrain"]

BACK = 20.0  # [m] floor behind the start
THICK = 1.0  # [m] thickness of the boxes
WIDTH = 2.0  # [m] extent along y


class Terrain:
    """A terrain built from a :class:`sim.disturbances.Ground` (``terrain`` other than ``"flat"``).

    Args:
        ground: The ground settings. seed: Seed of the random height field.
    """

    def __init__(self, ground: Any, seed: int = 0) -> None:
        self.ground = ground
        self.kind = str(ground.terrain)
        self.x0 = float(ground.x_start)  # [m]
        self.length = float(ground.length)  # [m]
        self._xs: np.ndarray | None = None
        self._hs: np.ndarray | None = None
        if self.kind == "heightfield":
            cell = float(ground.cell)
            n_back = math.ceil(2.0 / cell)
            n = n_back + math.ceil((self.x0 + self.length) / cell) + 1
            self._xs = -n_back * cell + cell * np.arange(n)
            rough = self._xs >= self.x0 - 1e-12
            h = np.zeros(n)
            z = np.random.default_rng(seed).standard_normal(int(rough.sum()))
            z -= z.mean()
            a, b = z[:-1], z[1:]  # the surface is linear between the grid points: its mean square is
            ms = float(np.mean((a * a + a * b + b * b) / 3.0))  # (a^2 + ab + b^2) / 3 per cell
            h[rough] = float(ground.rms) * z / math.sqrt(ms)
            self._hs = h

    def height(self, x: float) -> float:
        """Ground height [m] at x [m]."""
        if self.kind == "heightfield":
            assert self._xs is not None and self._hs is not None
            return float(np.interp(x, self._xs, self._hs))
        if x < self.x0 or self.kind == "flat":
            return 0.0
        if self.kind == "step":
            return float(self.ground.step_height)
        return (x - self.x0) * math.tan(math.radians(float(self.ground.slope_deg)))

    def build(self, cid: int) -> int:
        """Create the terrain body in the PyBullet client ``cid``; returns its body id."""
        if self.kind == "heightfield":
            return self._heightfield(cid)
        floor_len = BACK + self.x0
        half = [[floor_len / 2, WIDTH / 2, THICK / 2], [self.length / 2, WIDTH / 2, THICK / 2]]
        pos = [[self.x0 - floor_len / 2, 0.0, -THICK / 2]]
        orn = [[0.0, 0.0, 0.0, 1.0]]
        if self.kind == "step":
            pos.append([self.x0 + self.length / 2, 0.0, float(self.ground.step_height) - THICK / 2])
            orn.append([0.0, 0.0, 0.0, 1.0])
        else:  # slope: top face from (x0, 0) along (cos θ, sin θ); its normal is (-sin θ, cos θ)
            th = math.radians(float(self.ground.slope_deg))
            c, s = math.cos(th), math.sin(th)
            pos.append([self.x0 + self.length / 2 * c + THICK / 2 * s, 0.0, self.length / 2 * s - THICK / 2 * c])
            orn.append(list(pb.getQuaternionFromEuler([0.0, -th, 0.0])))
        shape = pb.createCollisionShapeArray([pb.GEOM_BOX] * 2, halfExtents=half, collisionFramePositions=pos,
                                             collisionFrameOrientations=orn, physicsClientId=cid)
        return pb.createMultiBody(0, shape, physicsClientId=cid)

    def _heightfield(self, cid: int) -> int:
        xs, hs = self._xs, self._hs
        assert xs is not None and hs is not None
        cell = float(self.ground.cell)
        cols = 3  # along y, WIDTH / 2 apart
        data = np.tile(hs, cols)  # index i + j * rows: i along x, j along y
        shape = pb.createCollisionShape(pb.GEOM_HEIGHTFIELD, meshScale=[cell, WIDTH / (cols - 1), 1.0],
                                        heightfieldData=data.tolist(), numHeightfieldRows=len(xs),
                                        numHeightfieldColumns=cols, physicsClientId=cid)
        # Bullet centres the field: its x range on the body origin, its heights on (min + max) / 2
        centre = [0.5 * (xs[0] + xs[-1]), 0.0, 0.5 * (float(hs.min()) + float(hs.max()))]
        return pb.createMultiBody(0, shape, basePosition=centre, physicsClientId=cid)
