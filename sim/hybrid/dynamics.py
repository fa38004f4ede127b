"""Scalar-maths leg terms of the reduced model for one state (the simulator's inner loop).

The same quantities as :meth:`ReducedModel.h`, :meth:`~ReducedModel.H`, :meth:`~ReducedModel.J_xp` and
:meth:`~ReducedModel.grf` (a test checks they agree), about 5x faster for a single state.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["grf_blocks", "leg_terms"]

Array = NDArray[np.float64]


def leg_terms(q: Array, feet: Array, a: float) -> tuple[Array, Array, Array]:
    """p = h(x_b, feet) (eq. 5), H = ∂h/∂x_b (eq. 6) and J_xp(p) (eq. 8) for one state."""
    x, z, phi = float(q[0]), float(q[1]), float(q[2])
    c, s = math.cos(phi), math.sin(phi)
    p = np.empty(4)
    H = np.zeros((4, 3))
    J = np.zeros((4, 4))
    for i, sg in enumerate((-1.0, 1.0)):
        sx = x + sg * a * c - feet[i, 0]  # [m]
        sz = z + sg * a * s - feet[i, 1]  # [m]
        r2 = sx * sx + sz * sz
        r = math.sqrt(r2)
        al = -math.atan2(sx, sz)
        dsx, dsz = -sg * a * s, sg * a * c
        da_x, da_z = -sz / r2, sx / r2
        dr_x, dr_z = sx / r, sz / r
        k = 2 * i
        p[k], p[k + 1] = al, r
        H[k, 0], H[k, 1], H[k, 2] = da_x, da_z, da_x * dsx + da_z * dsz
        H[k + 1, 0], H[k + 1, 1], H[k + 1, 2] = dr_x, dr_z, dr_x * dsx + dr_z * dsz
        ca, sa = math.cos(al), math.sin(al)
        J[k, k], J[k, k + 1] = -r * ca, -sa
        J[k + 1, k], J[k + 1, k + 1] = -r * sa, ca
    return p, H, J


def grf_blocks(J: Array, gen: Array) -> Array:
    """``J_xp^{-T} gen`` for the block-diagonal J_xp (two 2x2 blocks), eq. (8)."""
    out = np.empty(4)
    for k in (0, 2):
        a11, a12, a21, a22 = J[k, k], J[k, k + 1], J[k + 1, k], J[k + 1, k + 1]
        det = a11 * a22 - a12 * a21
        g0, g1 = gen[k], gen[k + 1]
        # solve [[a11, a21], [a12, a22]] F = g  (the transpose of the block)
        out[k] = (a22 * g0 - a21 * g1) / det
        out[k + 1] = (-a12 * g0 + a11 * g1) / det
    return out
