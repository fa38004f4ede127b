"""The buffered, columnar Rerun recorder writing one ``.rrd`` file, flushed on any exit.

Per frame :meth:`Recorder.append` only writes numpy rows into the channels'
:class:`~sim.recording.columns.Column` buffers; full buffers are sent with ``send_columns``.  The file
is written by a :class:`rerun.RecordingStream` (no viewer, no network); an ``atexit`` hook closes any
recorder left open.
"""

from __future__ import annotations

import atexit
import json
import math
import os
import warnings
import weakref
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sim.scenarios.base import ChannelSpec
from wbc_modes.errors import ParameterError, SimulationError

from .blueprint import default_blueprint, series_names
from .columns import Column
from .scene import LinkDriver, UrdfScene

__all__ = ["RERUN_VERSION", "Recorder", "check_writable"]

#: The rerun-sdk version recordings are written with (also pinned in pyproject.toml).
RERUN_VERSION = "0.41.0"

# Recorders still open; closed by the atexit hook so that a recording is complete on interpreter exit.
_OPEN: weakref.WeakSet[Recorder] = weakref.WeakSet()
_ATEXIT_REGISTERED = False


def _close_all_open() -> None:
    for rec in list(_OPEN):
        try:
            rec.close()
        except Exception:  # noqa: BLE001 - best effort at exit
            pass


def _register_atexit() -> None:
    """Register the close-at-exit hook *after* rerun is imported: atexit runs hooks last-in first-out,
    so ours then runs before rerun's own shutdown hook and can still flush."""
    global _ATEXIT_REGISTERED
    if not _ATEXIT_REGISTERED:
        atexit.register(_close_all_open)
        _ATEXIT_REGISTERED = True


def check_writable(path: str | os.PathLike[str]) -> Path:
    """Make sure ``path`` can be written (creating its parent folders) before a long run starts.

    Args:
        path: File that will be written.

    Returns:
        The path as a :class:`~pathlib.Path`.

    Raises:
        OSError: The folder cannot be created or the file cannot be opened for writing; the message
            names the path.
    """
    p = Path(path)
    if p.exists() and p.is_dir():
        raise IsADirectoryError(f"cannot write {str(p)!r}: it is a directory, expected a file path")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        existed = p.exists()
        with open(p, "ab"):
            pass
        if not existed:
            p.unlink()
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise type(exc)(exc.errno, f"cannot write {str(p)!r}: {reason}") from None
    return p


def _norm(path: str) -> str:
    return "/" + str(path).strip("/")


class Recorder:
    """Buffered, columnar Rerun recorder writing one ``.rrd`` file.

    Per frame (:meth:`append`) only numpy row writes happen; columns go to rerun in batches of
    ``flush_every`` rows per channel and at :meth:`flush` / :meth:`close`.  Use as a context manager;
    an ``atexit`` hook also closes any recorder left open, so the file is complete on any exit the
    interpreter survives (normal end, exception, Ctrl-C).

    Example:
        >>> with Recorder("logs/demo.rrd", scenario.channels()) as rec:   # doctest: +SKIP
        ...     while scenario.step():
        ...         rec.append(k, scenario.time, scenario.frame())

    Args:
        path: Output ``.rrd`` file (parent folders are created).
        channels: Entity path -> :class:`ChannelSpec`, as returned by ``Scenario.channels()``.
        application_id: Rerun application id.
        recording_name: Human-readable recording name shown in the viewer.
        urdf: Optional URDF: its link shapes are attached to the ``"transform"`` channels, and its links
            are moved by a joint-state channel (see :mod:`sim.recording`).
        flush_every: Rows per channel buffered before they are sent (>= 1).
        force_scale: Display scale of ``"N"``-unit arrows [m/N].
        trail_dt: Sampling period of the point trails [s].
        properties: Extra JSON-able values stored statically under ``/run`` (config, versions).
        urdf_every: Keep every n-th joint-state row for the URDF links.
        urdf_root: Entity path under which the URDF-driven links are logged.

    Raises:
        ParameterError: A channel spec is invalid.
        SimulationError: The URDF cannot be loaded.
        OSError: The file cannot be written.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        channels: Mapping[str, ChannelSpec],
        *,
        application_id: str = "wbc_modes",
        recording_name: str | None = None,
        urdf: str | os.PathLike[str] | None = None,
        flush_every: int = 4096,
        force_scale: float = 0.005,
        trail_dt: float = 0.01,
        properties: Mapping[str, Any] | None = None,
        urdf_every: int = 10,
        urdf_root: str = "scene/robot",
    ) -> None:
        import rerun as rr

        _register_atexit()
        if int(flush_every) < 1:
            raise ParameterError(f"flush_every must be an integer >= 1, got {flush_every!r}")
        if not (math.isfinite(force_scale) and force_scale > 0):
            raise ParameterError(f"force_scale must be finite and > 0 [m/N], got {force_scale!r}")
        if rr.__version__ != RERUN_VERSION:
            warnings.warn(
                f"rerun-sdk {rr.__version__} is installed but recordings are pinned to {RERUN_VERSION} "
                "(.rrd files migrate only forward)",
                stacklevel=2,
            )
        self._rr = rr
        self.path = check_writable(path)
        self.channels: dict[str, ChannelSpec] = {_norm(p): s for p, s in channels.items()}
        self._cols = {
            p: Column(p, s, int(flush_every), force_scale, trail_dt) for p, s in self.channels.items()
        }
        self._keymap: dict[str, Column] = {}
        for p, c in zip(channels, self._cols.values(), strict=True):
            self._keymap[p] = c
            self._keymap[_norm(p)] = c
        self.frames = 0
        self.closed = False
        self.urdf_root = _norm(urdf_root)
        self._scene = UrdfScene(urdf) if urdf else None
        q_col = self._joint_state_column()
        self._robot_root = self.urdf_root if q_col is not None else None
        self._rec = rr.RecordingStream(application_id)
        try:
            self._rec.save(str(self.path), default_blueprint=self.blueprint())
        except RuntimeError as exc:
            raise OSError(f"cannot write recording {str(self.path)!r}: {exc}") from None
        _OPEN.add(self)
        if recording_name:
            self._rec.send_recording_name(recording_name)
        self._log_static(properties)
        if q_col is not None and self._scene is not None:
            driver = LinkDriver(self._scene, q_col.spec.names, self._rec, rr, self.urdf_root, urdf_every)
            q_col.on_send = driver

    def _joint_state_column(self) -> Column | None:
        """The channel moving the URDF's links: a vector ``.../q`` whose names are joints of the URDF."""
        if self._scene is None:
            return None
        movable = set(self._scene.movable)
        for col in self._cols.values():
            spec = col.spec
            if spec.kind == "vector" and col.path.rsplit("/", 1)[-1] == "q" and set(spec.names) <= movable:
                return col
        return None

    def blueprint(self) -> Any:
        """The default layout (:func:`~sim.recording.blueprint.default_blueprint`) of this recording."""
        return default_blueprint(self.channels, self._robot_root)

    def _log_static(self, properties: Mapping[str, Any] | None) -> None:
        """Coordinates, series names, link shapes of the transform channels, arrow scales, run properties."""
        rr, rec = self._rr, self._rec
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for p, spec in self.channels.items():
            if spec.kind in ("scalar", "vector"):
                rec.log(p, rr.SeriesLines(names=series_names(p, spec)), static=True)
            elif spec.kind == "transform":
                link = spec.names[0] if spec.names else p.rsplit("/", 1)[-1]
                if self._scene is None or not self._scene.log_visuals(rec, rr, p, link):
                    shape = rr.Ellipsoids3D(
                        half_sizes=[[0.015, 0.015, 0.015]], colors=[[120, 120, 200]], fill_mode="solid"
                    )
                    rec.log(f"{p}/shape", shape, static=True)
                rec.log(p, rr.TransformAxes3D(0.05), static=True)
            elif spec.kind == "points":
                rec.log(f"{p}/trail", rr.LineStrips3D.from_fields(radii=[0.002]), static=True)
            elif spec.kind == "arrows":
                scale = self._cols[p].scale
                rec.log(p, rr.AnyValues(vector_scale=scale, unit=spec.unit or ""), static=True)
        properties = {"rerun_sdk": rr.__version__, **dict(properties or {})}
        text = json.dumps(properties, indent=2, default=str)
        rec.log("/run", rr.TextDocument(text, media_type="text/markdown"), static=True)

    # ----------------------------------------------------------------------------------------- logging
    def append(self, frame_index: int, t: float, frame: Mapping[str, Any]) -> None:
        """Buffer one frame (only numpy row writes; a full channel buffer is sent).

        Args:
            frame_index: Index of the frame in the run (0, 1, ...); ``ChannelSpec.every`` counts these.
            t: Simulated time [s].
            frame: Values keyed by entity path (a subset of the channels).

        Raises:
            SimulationError: A value has the wrong shape or a path was not declared in the channels.
        """
        if self.closed:
            raise SimulationError(
                f"recorder for {str(self.path)!r} is closed; cannot append frame {frame_index}"
            )
        keymap = self._keymap
        path = None
        try:
            for path, value in frame.items():
                col = keymap[path]
                if frame_index < col.next_frame:
                    continue
                col.next_frame = frame_index + col.every
                if col.write(t, value):
                    col.send(self._rec, self._rr)
        except KeyError:
            raise SimulationError(
                f"frame {frame_index} holds {path!r}, which is not a declared channel; "
                f"expected one of {sorted(self.channels)}"
            ) from None
        except (ValueError, TypeError) as exc:
            spec = self.channels[_norm(str(path))]
            raise SimulationError(
                f"frame {frame_index}: bad value for {spec.kind} channel {path!r}: {exc}"
            ) from None
        self.frames += 1

    def flush(self) -> None:
        """Send every buffered row and wait until it is written to the file."""
        if self.closed:
            return
        for col in self._cols.values():
            col.send(self._rec, self._rr)
        self._rec.flush()

    def close(self) -> None:
        """Flush and close the file (idempotent; safe to call from ``finally`` and at exit)."""
        if self.closed:
            return
        try:
            self.flush()
        finally:
            self.closed = True
            _OPEN.discard(self)
            try:
                self._rec.disconnect()
            except Exception:  # noqa: BLE001
                pass

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - last resort
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass
