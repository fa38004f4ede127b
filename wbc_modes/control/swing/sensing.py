"""What the swing legs read off the sensed state each tick: the ballistic time to touch-down (eq. 9) and the ends
of a landing group that touch down late.

Inputs of :class:`~wbc_modes.control.swing.eq19.FlightController` (the pronk's extension rule) and of the late
touch-down search (:class:`~wbc_modes.control.swing.reflexes.LateSearch`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["late_ends", "time_to_touchdown"]

Array = NDArray[np.float64]


def time_to_touchdown(z: float, zdot: float, z_td: float, g: float = 9.81, t_max: float = 1.0) -> float:
    """Ballistic time until the trunk height falls to ``z_td`` [s] (flight, eq. 9; 0 if already below and falling).

    Solves ``z + ż t - ½ g t² = z_td`` for the later root; clipped to [0, t_max].
    """
    z, zdot = float(z), float(zdot)
    disc = zdot * zdot + 2.0 * g * (z - z_td)
    if disc <= 0.0:
        return 0.0 if zdot <= 0.0 else min(zdot / g, t_max)
    return min(max((zdot + math.sqrt(disc)) / g, 0.0), t_max)


def late_ends(normal_forces: Sequence[float], scheduled: Sequence[int], is_front: Sequence[bool],
              threshold: float) -> tuple[bool, bool]:
    """Which ends of the scheduled group touch down late: ``(hind, front)``.

    An end is late when none of its scheduled feet senses a normal force above ``threshold`` while some other
    scheduled foot does (the group has begun to touch down without it: the ground under it is lower than
    planned, or an early contact pitched the trunk).

    Args:
        normal_forces: Sensed normal force per leg (4,) [N].
        scheduled: Indices of the legs scheduled to touch down.
        is_front: Per leg, whether it is a front leg (4,).
        threshold: δ_z [N].
    """
    loaded = [i for i in scheduled if normal_forces[i] > threshold]
    if not loaded:
        return False, False
    out = []
    for front in (False, True):
        legs = [i for i in scheduled if bool(is_front[i]) == front]
        out.append(bool(legs) and all(normal_forces[i] <= threshold for i in legs))
    return out[0], out[1]

