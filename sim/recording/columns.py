"""Preallocated per-channel column buffers: numpy row writes per frame, one ``send_columns`` per batch.

Logging one value per :func:`rerun.log` call costs ~30–50 µs in rerun 0.41, far too much for a 1 kHz
loop with dozens of channels.  A :class:`Column` holds ``capacity`` rows of one channel (values and
their ``sim_time``) and sends them with :meth:`rerun.RecordingStream.send_columns` when it is full and
when the recorder is flushed or closed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from sim.scenarios.base import ChannelSpec
from wbc_modes.errors import ParameterError

__all__ = ["KINDS", "SCENE_KINDS", "TIMELINE", "Column"]

#: Name of the simulated-time timeline in every recording.
TIMELINE = "sim_time"
#: Channel kinds the recorder knows.
KINDS = ("scalar", "vector", "transform", "arrows", "points", "text")
#: Channel kinds drawn in the 3-D view.
SCENE_KINDS = ("transform", "arrows", "points")


class Column:
    """Preallocated column buffer of one channel (``cap`` rows, then sent).

    Args:
        path: Entity path (``"/energy/E"``).
        spec: The channel's declaration.
        cap: Rows buffered before a send (>= 1).
        force_scale: Display scale of ``"N"``-unit arrows [m/N].
        trail_dt: Sampling period of the point trails [s].

    Attributes:
        on_send: Called with ``(times (n,), values (n, ...))`` after each send of a numeric column
            (the URDF link driver hooks the joint-state column here).

    Raises:
        ParameterError: Unknown kind, ``every < 1`` or a vector without component names.
    """

    __slots__ = (
        "cap",
        "data",
        "every",
        "last_text",
        "lengths",
        "m",
        "n",
        "next_frame",
        "on_send",
        "path",
        "scale",
        "spec",
        "texts",
        "times",
        "trail",
        "trail_dt",
        "trail_last_t",
        "width",
        "write",
    )

    def __init__(self, path: str, spec: ChannelSpec, cap: int, force_scale: float, trail_dt: float) -> None:
        if spec.kind not in KINDS:
            raise ParameterError(f"channel {path!r} has unknown kind {spec.kind!r}; expected one of {KINDS}")
        if int(spec.every) < 1:
            raise ParameterError(f"channel {path!r} has every={spec.every!r}; expected an integer >= 1")
        self.path = path
        self.spec = spec
        self.every = int(spec.every)
        self.next_frame = 0
        self.cap = cap
        self.times: list[float] = []  # list appends: cheaper per frame than numpy item writes
        self.n = 0
        self.m = 0
        self.width = 0
        self.lengths = np.empty(0, dtype=np.int64)
        self.data: np.ndarray[Any, Any] = np.empty(0)
        self.texts: list[str] = []
        self.last_text: str | None = None
        self.scale = 1.0
        self.trail: list[list[np.ndarray]] = []
        self.trail_dt = trail_dt
        self.trail_last_t = -math.inf
        self.on_send: Callable[[np.ndarray, np.ndarray], None] | None = None
        kind = spec.kind
        #: The per-frame write of this kind (:meth:`put` without its dispatch on the kind).
        self.write: Callable[[float, Any], bool] = (
            self.put_numeric if kind in ("scalar", "vector", "transform")
            else self.put_text if kind == "text" else self.put_rows
        )
        if kind == "scalar":
            self.data = np.empty(cap, dtype=float)
        elif kind == "vector":
            if not spec.names:
                raise ParameterError(
                    f"vector channel {path!r} declares no component names; expected names=(...)"
                )
            self.data = np.empty((cap, len(spec.names)), dtype=float)
        elif kind == "transform":
            self.data = np.empty((cap, 7), dtype=float)
        elif kind in ("arrows", "points"):
            self.width = 6 if kind == "arrows" else 3
            self.data = np.empty((cap * 4, self.width), dtype=float)
            self.lengths = np.empty(cap, dtype=np.int64)
            if kind == "arrows" and spec.unit.strip() == "N":
                self.scale = float(force_scale)

    # -- per frame: numpy row writes only ------------------------------------------------------------
    def put(self, t: float, value: Any) -> bool:
        """Write one row.

        Args:
            t: Simulated time [s].
            value: The channel's value (``None``: NaN, or no arrows / points).

        Returns:
            ``True`` when the buffer is full and must be sent.
        """
        kind = self.spec.kind
        if kind == "scalar" or kind == "vector" or kind == "transform":
            return self.put_numeric(t, value)
        if kind == "text":
            return self.put_text(t, value)
        return self.put_rows(t, value)

    def put_numeric(self, t: float, value: Any) -> bool:
        """:meth:`put` of a ``"scalar"``, ``"vector"`` or ``"transform"`` channel."""
        n = self.n
        self.data[n] = math.nan if value is None else value
        self.times.append(t)
        self.n = n = n + 1
        return n >= self.cap

    def put_text(self, t: float, value: Any) -> bool:
        """:meth:`put` of a ``"text"`` channel: a row only when the text changes."""
        s = str(value)
        if s == self.last_text:
            return False
        self.last_text = s
        self.texts.append(s)
        self.times.append(t)
        self.n = n = self.n + 1
        return n >= self.cap

    def put_rows(self, t: float, value: Any) -> bool:
        """:meth:`put` of an ``"arrows"`` or ``"points"`` channel (any number of rows per frame)."""
        rows = np.asarray([] if value is None else value, dtype=float).reshape(-1, self.width)
        k = rows.shape[0]
        m = self.m
        if m + k > self.data.shape[0]:
            grown = np.empty((max(2 * self.data.shape[0], m + k), self.width), dtype=float)
            grown[:m] = self.data[:m]
            self.data = grown
        self.data[m : m + k] = rows
        self.m = m + k
        n = self.n
        self.lengths[n] = k
        if self.spec.kind == "points" and t - self.trail_last_t >= self.trail_dt:
            self.trail_last_t = t
            while len(self.trail) < k:
                self.trail.append([])
            for j in range(k):
                self.trail[j].append(rows[j].copy())
        self.times.append(t)
        self.n = n = n + 1
        return n >= self.cap

    # -- per batch: one send_columns -----------------------------------------------------------------
    def send(self, rec: Any, rr: Any) -> None:
        """Send the buffered rows (if any) as one column batch and empty the buffer.

        Args:
            rec: The :class:`rerun.RecordingStream`.
            rr: The ``rerun`` module.
        """
        n = self.n
        if n == 0:
            return
        kind = self.spec.kind
        times = np.array(self.times, dtype=float)
        self.times.clear()
        index = [rr.TimeColumn(TIMELINE, duration=times)]
        if kind == "scalar" or kind == "vector":
            cols = rr.Scalars.columns(scalars=self.data[:n].copy())
        elif kind == "transform":
            d = self.data[:n]
            cols = rr.Transform3D.columns(translation=d[:, :3].copy(), quaternion=d[:, 3:7].copy())
        elif kind == "text":
            cols = rr.TextLog.columns(text=list(self.texts))
            self.texts.clear()
        else:
            d = self.data[: self.m]
            lengths = self.lengths[:n].tolist()
            if kind == "arrows":
                cols = rr.Arrows3D.columns(origins=d[:, :3].copy(), vectors=d[:, 3:6] * self.scale).partition(
                    lengths
                )
            else:
                cols = rr.Points3D.columns(positions=d.copy()).partition(lengths)
        rec.send_columns(self.path, indexes=index, columns=cols)
        if self.on_send is not None:
            self.on_send(times, self.data[:n])
        if kind == "points" and self.trail:
            strips = [np.asarray(s) for s in self.trail if len(s) >= 2]
            if strips:
                rec.send_columns(
                    f"{self.path}/trail",
                    indexes=[rr.TimeColumn(TIMELINE, duration=[float(times[-1])])],
                    columns=rr.LineStrips3D.columns(strips=strips).partition([len(strips)]),
                )
        self.n = 0
        self.m = 0
