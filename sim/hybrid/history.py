"""Recorded histories of the reduced hybrid simulator and the per-stride analysis of Fig. 8.

:class:`HybridHistory` keeps one row per recorded instant (the simulator adds a row at every requested
time and one before and one after every transition) in preallocated arrays that grow by doubling;
:meth:`HybridHistory.arrays` returns them trimmed.  :func:`stances` and :func:`stride_metrics` read
them together with the event list.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .events import PHASES, HybridEvent, TouchdownRecord

__all__ = ["COLUMNS", "HybridHistory", "Instant", "stances", "stride_metrics"]

Array = NDArray[np.float64]


class Instant(NamedTuple):
    """Everything about the simulator at one time.

    Attributes:
        t: Time [s].
        x_b, xdot_b: Trunk state (3,), (3,).
        phase: One of :data:`PHASES`.
        contact: Per leg (hind, front) whether its foot is on the ground (2,).
        feet: Foot positions in the world (2, 2) (airborne feet at the attack configuration).
        p: Leg coordinates [α_h, r_h, α_f, r_f] (4,).
        u_p: Mode-controller input (4,) (zero outside ``"stance"``).
        f_k: Spring forces f_k(p) of both legs (4,) (airborne legs: at p_atk, held by the actuators).
        grf: Ground reaction forces on the robot [F_x,h, F_z,h, F_x,f, F_z,f] (4,) (zero for airborne feet).
        energy: Hybrid energy [J] (simulator module docstring).
        energy_target: E^d [J].
    """

    t: float
    x_b: Array
    xdot_b: Array
    phase: str
    contact: NDArray[np.bool_]
    feet: Array
    p: Array
    u_p: Array
    f_k: Array
    grf: Array
    energy: float
    energy_target: float


#: Column slices of one history row; columns 7–31 are the output vector of
#: :func:`sim.hybrid.kernel.evaluate` (trunk acceleration, feet, p, f_k, u_p, GRF, energy), written in place.
COLUMNS = {
    "t": slice(0, 1), "state": slice(1, 7), "acc": slice(7, 10), "feet": slice(10, 14), "p": slice(14, 18),
    "f_k": slice(18, 22), "u_p": slice(22, 26), "grf": slice(26, 30), "energy": slice(30, 31), "phase": slice(31, 32),
    "contact": slice(32, 34), "energy_target": slice(34, 35),
}
#: Width of one history row.
ROW = 35


class HybridHistory:
    """Recorded histories (one row per recorded instant; events add a row before and after).

    Args:
        capacity: Initial number of rows (grows by doubling).
    """

    def __init__(self, capacity: int = 1024) -> None:
        self._buf = np.zeros((max(int(capacity), 1), ROW))
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def next_row(self) -> Array:
        """A fresh row (ROW,) to be filled in place (see :data:`COLUMNS`); it counts as recorded."""
        if self._n == len(self._buf):
            self._buf = np.concatenate([self._buf, np.zeros_like(self._buf)])
        row = self._buf[self._n]
        self._n += 1
        return row

    def last_row(self) -> Array | None:
        """The last recorded row (a view), or ``None``."""
        return self._buf[self._n - 1] if self._n else None

    def append(self, ins: Instant) -> None:
        """Record one :class:`Instant`."""
        row = self.next_row()
        row[0] = ins.t
        row[1:4], row[4:7] = ins.x_b, ins.xdot_b
        row[7:10] = np.nan  # the acceleration is not part of an Instant
        row[10:14] = np.asarray(ins.feet).ravel()
        row[14:18], row[18:22], row[22:26], row[26:30] = ins.p, ins.f_k, ins.u_p, ins.grf
        row[30], row[31] = ins.energy, PHASES.index(ins.phase)
        row[32:34] = ins.contact
        row[34] = ins.energy_target

    def __getattr__(self, name: str) -> Any:
        if name in COLUMNS:
            return self.arrays()[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def arrays(self) -> dict[str, Any]:
        """The histories as numpy arrays (``phase`` as an object array of strings)."""
        b = self._buf[: self._n]
        return {
            "t": b[:, 0].copy(),
            "state": b[:, 1:7].copy(),
            "phase": np.asarray(PHASES, dtype=object)[b[:, 31].astype(np.intp)],
            "contact": b[:, 32:34] > 0.5,
            "feet": b[:, 10:14].reshape(-1, 2, 2).copy(),
            "p": b[:, 14:18].copy(),
            "u_p": b[:, 22:26].copy(),
            "f_k": b[:, 18:22].copy(),
            "grf": b[:, 26:30].copy(),
            "energy": b[:, 30].copy(),
            "energy_target": b[:, 34].copy(),
        }


def stances(events: Sequence[HybridEvent]) -> list[tuple[float, float]]:
    """``(t_start, t_end)`` of every mode-controlled stance (state-machine touch-down to take-off)."""
    out, start = [], None
    for e in events:
        if e.kind == "stance":
            start = e.t
        elif e.kind == "takeoff" and start is not None:
            out.append((start, e.t))
            start = None
    return out


def stride_metrics(history: HybridHistory, events: Sequence[HybridEvent],
                   touchdowns: Sequence[TouchdownRecord]) -> list[dict[str, float]]:
    """Per stride (touch-down k): time, energy error, pitch and the ratio max ‖u_p‖ / ‖f_k‖ of the stance
    that follows (NaN if it has not ended)."""
    H = history.arrays()
    t = H["t"]
    stance_int = stances(events)
    out = []
    for td in touchdowns:
        nxt = [s for s in stance_int if s[0] >= td.t - 1e-12]
        ratio = float("nan")
        if nxt:
            s0, s1 = nxt[0]
            sel = (t > s0 + 1e-12) & (t < s1 - 1e-12) & (H["phase"] == "stance")
            if np.any(sel):
                ratio = float(np.max(np.linalg.norm(H["u_p"][sel], axis=1) / np.linalg.norm(H["f_k"][sel], axis=1)))
        out.append(
            {
                "t": td.t,
                "energy": td.energy,
                "energy_target": td.energy_target,
                "energy_error_rel": abs(td.energy - td.energy_target) / td.energy_target,
                "pitch": float(td.x_b[2]),
                "x": float(td.x_b[0]),
                "u_p_to_spring_ratio": ratio,
            }
        )
    return out
