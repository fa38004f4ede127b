"""What the swing legs read off the sensed state each tick: the ballistic time to touch-down (eq. 9), the ends
of a landing group that touch down late, and the swing feet that scuff the ground.

Inputs of :class:`~wbc_modes.control.flight.FlightController` (its extension rule, the late touch-down search
and the scuff reflex, ``SwingSettings.search_length`` / ``scuff_clearance``); re-exported by
:mod:`wbc_modes.control.flight`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover
    from .swing_settings import SwingSettings

__all__ = ["late_ends", "scuffs", "time_to_touchdown"]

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


def scuffs(forces: Array, direction: int, threshold: float,
           settings: SwingSettings) -> tuple[list[bool], list[bool] | None]:
    """Which swing feet scuff, and which of them are blocked (the scuff reflex's inputs, per leg).

    A foot scuffs when its normal force exceeds δ_z or when it is *blocked*: pushed back (against the direction
    of travel) by more than ``blocked_ratio`` times its normal force plus δ_z, which level ground's friction
    cannot do (a riser pushes a foot back, not up).

    Args:
        forces: Sensed foot forces (4, 2) [f_x, f_z] [N].
        direction: Direction of travel (±1).
        threshold: δ_z [N].
        settings: The swing settings (``blocked_ratio``, ``scuff_hold``).

    Returns:
        ``(scuffing, blocked)``; ``blocked`` is ``None`` without ``scuff_hold``.
    """
    pushed = -direction * forces[:, 0] > settings.blocked_ratio * forces[:, 1] + threshold
    return ((forces[:, 1] > threshold) | pushed).tolist(), (pushed.tolist() if settings.scuff_hold else None)
