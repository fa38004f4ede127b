"""Rerun recorder: buffered, columnar, saved to a ``.rrd`` file, flushed on any exit.

Logging one value per :func:`rerun.log` call costs ~30–50 µs in rerun 0.41, far too much for a 1 kHz
loop with dozens of channels.  :class:`Recorder` therefore does only numpy row writes per frame into
preallocated column buffers (one per channel, with its own time column), and sends each buffer with
:func:`rerun.RecordingStream.send_columns` once it is full and when the recorder is flushed or
closed.  The recording is written to a file by a :class:`rerun.RecordingStream` — no viewer, no
network.

What each :class:`~sim.scenarios.base.ChannelSpec` kind becomes in the recording:

* ``"scalar"`` / ``"vector"`` -> :class:`rerun.Scalars` (one series per component, named after
  ``ChannelSpec.names`` and the unit through a static :class:`rerun.SeriesLines`).
* ``"transform"`` -> :class:`rerun.Transform3D` (world pose of a link) and, statically, the link's
  visual geometry: from the scenario's URDF (box, cylinder, sphere, mesh) when the link name (the
  channel's ``names[0]`` or else the last path component) is found there, a small ellipsoid otherwise.
  Transform channels must not be nested inside each other (the poses are world poses).
* a ``"vector"`` channel whose path ends in ``/q`` and whose names are joints of the scenario's URDF
  (e.g. ``"state/q"`` with names ``("base_x", "base_z", "base_pitch", "FL_hip", ...)``) additionally
  *moves the URDF's links*: batched forward kinematics (:class:`UrdfKinematics`) once per sent batch
  gives every link's world pose, logged as ``<urdf_root>/<link>`` (default ``/scene/robot/<link>``)
  every ``urdf_every``-th row, with the link's URDF visuals attached statically.
* ``"arrows"`` -> :class:`rerun.Arrows3D`; vectors with unit ``"N"`` are drawn scaled by
  ``force_scale`` [m/N] (stored statically on the entity as ``vector_scale``; :func:`read_rrd`
  undoes it).
* ``"points"`` -> :class:`rerun.Points3D`, plus a trail ``<path>/trail`` (:class:`rerun.LineStrips3D`,
  one strip per point index, sampled every ``trail_dt`` seconds) — the COM path.
* ``"text"`` -> :class:`rerun.TextLog`, logged only when the text changes.

A ``None`` value is logged as NaN (scalar, vector, transform) or as no arrows / points.

The time line is ``sim_time`` (a duration, simulated seconds).  ``ChannelSpec.every = n`` keeps a
channel's value when at least ``n`` frames have passed since its last kept one (frame indices 0, n,
2n... when the scenario fills the channel in every frame; a scenario that fills it in only every n-th
frame, at any offset, has all of them kept).  A blueprint lays out a 3-D view of the scene next
to one time-series view per ``ChannelSpec.group``.

Open a recording with ``rerun logs/NAME.rrd`` (the viewer ships with ``rerun-sdk``); read it back in
Python with :func:`read_rrd`.  ``.rrd`` files migrate only forward: they are written and read with
the pinned ``rerun-sdk==0.41.0``.
"""

from __future__ import annotations

import atexit
import math
import os
import weakref
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sim.scenarios.base import ChannelSpec
from wbc_modes.errors import ParameterError, SimulationError

__all__ = ["RERUN_VERSION", "TIMELINE", "Recorder", "RrdEntity", "check_writable", "read_rrd"]

#: Name of the simulated-time timeline in every recording.
TIMELINE = "sim_time"
#: The rerun-sdk version recordings are written with (also pinned in pyproject.toml).
RERUN_VERSION = "0.41.0"

_SCENE_KINDS = ("transform", "arrows", "points")
_KINDS = ("scalar", "vector", "transform", "arrows", "points", "text")

# Recorders still open; closed by the atexit hook so that a recording is complete on interpreter exit.
_OPEN: weakref.WeakSet[Recorder] = weakref.WeakSet()


def _close_all_open() -> None:
    for rec in list(_OPEN):
        try:
            rec.close()
        except Exception:  # noqa: BLE001 - best effort at exit
            pass


_ATEXIT_REGISTERED = False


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


# --------------------------------------------------------------------------------------------- buffers
class _Column:
    """Preallocated column buffer of one channel (``capacity`` rows, then sent)."""

    __slots__ = (
        "cap",
        "data",
        "every",
        "last_text",
        "lengths",
        "m",
        "n",
        "next_frame",
        "path",
        "scale",
        "spec",
        "texts",
        "times",
        "trail",
        "trail_dt",
        "trail_last_t",
        "width",
        "on_send",
    )

    def __init__(self, path: str, spec: ChannelSpec, cap: int, force_scale: float, trail_dt: float) -> None:
        if spec.kind not in _KINDS:
            raise ParameterError(f"channel {path!r} has unknown kind {spec.kind!r}; expected one of {_KINDS}")
        if int(spec.every) < 1:
            raise ParameterError(f"channel {path!r} has every={spec.every!r}; expected an integer >= 1")
        self.path = path
        self.spec = spec
        self.every = int(spec.every)
        self.next_frame = 0
        self.cap = cap
        self.times = np.empty(cap, dtype=float)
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
        self.on_send: Any = None
        kind = spec.kind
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
        """Write one row; return ``True`` when the buffer is full and must be sent."""
        kind = self.spec.kind
        n = self.n
        if kind == "scalar" or kind == "vector" or kind == "transform":
            self.data[n] = math.nan if value is None else value
        elif kind == "text":
            s = str(value)
            if s == self.last_text:
                return False
            self.last_text = s
            self.texts.append(s)
        else:
            rows = np.asarray([] if value is None else value, dtype=float).reshape(-1, self.width)
            k = rows.shape[0]
            m = self.m
            if m + k > self.data.shape[0]:
                grown = np.empty((max(2 * self.data.shape[0], m + k), self.width), dtype=float)
                grown[:m] = self.data[:m]
                self.data = grown
            self.data[m : m + k] = rows
            self.m = m + k
            self.lengths[n] = k
            if kind == "points" and t - self.trail_last_t >= self.trail_dt:
                self.trail_last_t = t
                while len(self.trail) < k:
                    self.trail.append([])
                for j in range(k):
                    self.trail[j].append(rows[j].copy())
        self.times[n] = t
        self.n = n + 1
        return self.n >= self.cap

    # -- per batch: one send_columns -----------------------------------------------------------------
    def send(self, rec: Any, rr: Any) -> None:
        n = self.n
        if n == 0:
            return
        kind = self.spec.kind
        index = [rr.TimeColumn(TIMELINE, duration=self.times[:n].copy())]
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
            self.on_send(self.times[:n], self.data[:n])
        if kind == "points" and self.trail:
            strips = [np.asarray(s) for s in self.trail if len(s) >= 2]
            if strips:
                rec.send_columns(
                    f"{self.path}/trail",
                    indexes=[rr.TimeColumn(TIMELINE, duration=[float(self.times[n - 1])])],
                    columns=rr.LineStrips3D.columns(strips=strips).partition([len(strips)]),
                )
        self.n = 0
        self.m = 0


# ------------------------------------------------------------------------------------------ URDF visuals
def _rpy_to_quat(rpy: Iterable[float]) -> list[float]:
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = (
        math.cos(r / 2),
        math.sin(r / 2),
        math.cos(p / 2),
        math.sin(p / 2),
        math.cos(y / 2),
        math.sin(y / 2),
    )
    return [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]


def _floats(text: str | None, default: Iterable[float]) -> list[float]:
    return [float(v) for v in text.split()] if text else list(default)


def _urdf_visuals(urdf: str | os.PathLike[str]) -> dict[str, list[dict[str, Any]]]:
    """Link name -> list of visuals ``{"xyz", "quat", "kind", ...}`` parsed from a URDF file."""
    try:
        root = ET.parse(str(urdf)).getroot()
    except (OSError, ET.ParseError) as exc:
        raise SimulationError(f"cannot read the scene URDF {str(urdf)!r}: {exc}") from None
    base = Path(urdf).parent
    materials = {m.get("name"): m for m in root.findall("material")}
    out: dict[str, list[dict[str, Any]]] = {}
    for link in root.findall("link"):
        vis_list = []
        for vis in link.findall("visual"):
            origin = vis.find("origin")
            xyz = _floats(origin.get("xyz") if origin is not None else None, (0, 0, 0))
            rpy = _floats(origin.get("rpy") if origin is not None else None, (0, 0, 0))
            geom = vis.find("geometry")
            if geom is None or len(geom) == 0:
                continue
            g = geom[0]
            item: dict[str, Any] = {"xyz": xyz, "quat": _rpy_to_quat(rpy), "kind": g.tag}
            if g.tag == "box":
                item["size"] = _floats(g.get("size"), (0.05, 0.05, 0.05))
            elif g.tag == "cylinder":
                item["radius"] = float(g.get("radius", 0.01))
                item["length"] = float(g.get("length", 0.05))
            elif g.tag == "sphere":
                item["radius"] = float(g.get("radius", 0.01))
            elif g.tag == "mesh":
                fn = g.get("filename", "")
                fn = fn.split("://", 1)[-1] if "://" in fn else fn
                cand = [Path(fn), base / fn, base.parent / fn]
                hit = next((c for c in cand if c.is_file()), None)
                if hit is None:
                    continue
                item["file"] = str(hit)
                item["scale"] = _floats(g.get("scale"), (1, 1, 1))
            else:
                continue
            mat = vis.find("material")
            color = None
            if mat is not None:
                c = mat.find("color")
                if c is None and mat.get("name") in materials:
                    c = materials[mat.get("name")].find("color")
                if c is not None and c.get("rgba"):
                    color = [int(255 * min(max(v, 0.0), 1.0)) for v in _floats(c.get("rgba"), (0.6,) * 4)]
            item["color"] = color or [150, 150, 160, 255]
            vis_list.append(item)
        out[link.get("name", "")] = vis_list
    return out


def _rpy_matrix(rpy: Iterable[float]) -> np.ndarray:
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


class UrdfKinematics:
    """Batched forward kinematics of a URDF tree (fixed, revolute, continuous and prismatic joints).

    Used by :class:`Recorder` to move the URDF's links from joint states: world pose of every link for
    a batch of joint configurations, in numpy, once per batch (not per frame).

    Args:
        urdf: URDF file.

    Raises:
        SimulationError: The file cannot be read or is not a tree.
    """

    def __init__(self, urdf: str | os.PathLike[str]) -> None:
        try:
            root = ET.parse(str(urdf)).getroot()
        except (OSError, ET.ParseError) as exc:
            raise SimulationError(f"cannot read the scene URDF {str(urdf)!r}: {exc}") from None
        self.links = [lk.get("name", "") for lk in root.findall("link")]
        joints: list[dict[str, Any]] = []
        for j in root.findall("joint"):
            origin = j.find("origin")
            xyz = _floats(origin.get("xyz") if origin is not None else None, (0, 0, 0))
            rpy = _floats(origin.get("rpy") if origin is not None else None, (0, 0, 0))
            axis_el = j.find("axis")
            axis = np.array(_floats(axis_el.get("xyz") if axis_el is not None else None, (1, 0, 0)))
            norm = float(np.linalg.norm(axis))
            T = np.eye(4)
            T[:3, :3] = _rpy_matrix(rpy)
            T[:3, 3] = xyz
            parent, child = j.find("parent"), j.find("child")
            if parent is None or child is None:
                raise SimulationError(
                    f"URDF {str(urdf)!r}: joint {j.get('name')!r} lacks a parent or child link"
                )
            joints.append(
                {
                    "name": j.get("name", ""),
                    "type": j.get("type", "fixed"),
                    "parent": parent.get("link", ""),
                    "child": child.get("link", ""),
                    "origin": T,
                    "axis": axis / norm if norm > 0 else np.array([1.0, 0.0, 0.0]),
                }
            )
        children = {jd["child"] for jd in joints}
        roots = [lk for lk in self.links if lk not in children]
        if len(roots) != 1:
            raise SimulationError(f"URDF {str(urdf)!r} is not a tree with one root link: roots {roots}")
        self.root = roots[0]
        order: list[dict[str, Any]] = []
        frontier = [self.root]
        by_parent: dict[str, list[dict[str, Any]]] = {}
        for jd in joints:
            by_parent.setdefault(jd["parent"], []).append(jd)
        while frontier:
            link = frontier.pop(0)
            for jd in by_parent.get(link, []):
                order.append(jd)
                frontier.append(jd["child"])
        self.joints = order
        self.movable = tuple(
            jd["name"] for jd in order if jd["type"] in ("revolute", "continuous", "prismatic")
        )

    def link_poses(self, joint_names: Iterable[str], q: np.ndarray) -> dict[str, np.ndarray]:
        """World poses ``(n, 7)`` = ``[px, py, pz, qx, qy, qz, qw]`` of every link.

        Args:
            joint_names: Names of the columns of ``q`` (joints not named stay at 0).
            q: Joint positions ``(n, len(joint_names))`` [rad or m].
        """
        from scipy.spatial.transform import Rotation

        q = np.atleast_2d(np.asarray(q, dtype=float))
        n = q.shape[0]
        col = {name: i for i, name in enumerate(joint_names)}
        world: dict[str, np.ndarray] = {self.root: np.broadcast_to(np.eye(4), (n, 4, 4))}
        for j in self.joints:
            T = world[j["parent"]] @ j["origin"]
            i = col.get(j["name"])
            if i is not None and j["type"] in ("revolute", "continuous"):
                theta = q[:, i]
                k = j["axis"]
                K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
                s, c = np.sin(theta)[:, None, None], np.cos(theta)[:, None, None]
                M = np.zeros((n, 4, 4))
                M[:, :3, :3] = np.eye(3) + s * K + (1 - c) * (K @ K)
                M[:, 3, 3] = 1.0
                T = T @ M
            elif i is not None and j["type"] == "prismatic":
                M = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
                M[:, :3, 3] = q[:, i : i + 1] * j["axis"]
                T = T @ M
            world[j["child"]] = T
        out = {}
        for link, T in world.items():
            pose = np.empty((n, 7))
            pose[:, :3] = T[:, :3, 3]
            pose[:, 3:] = Rotation.from_matrix(T[:, :3, :3]).as_quat()
            out[link] = pose
        return out


def _units(unit: str, n: int) -> list[str]:
    """One unit per component: ``"m, m, rad"`` for 3 names, ``"N m, N"`` cycled for 4, else all of it."""
    parts = [u.strip() for u in unit.split(",")] if unit else [""]
    if len(parts) > 1 and n % len(parts) == 0:
        return [parts[i % len(parts)] for i in range(n)]
    return [unit.strip()] * n


# ---------------------------------------------------------------------------------------------- recorder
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
        urdf: Optional URDF whose link visuals are attached to the ``"transform"`` channels.
        flush_every: Rows per channel buffered before they are sent (>= 1).
        force_scale: Display scale of ``"N"``-unit arrows [m/N].
        trail_dt: Sampling period of the point trails [s].
        properties: Extra JSON-able values stored statically under ``/run`` (config, versions).
        urdf_every: Keep every n-th joint-state row for the URDF links (see the module docstring).
        urdf_root: Entity path under which the URDF-driven links are logged.

    Raises:
        ParameterError: A channel spec is invalid.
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
        flush_every: int = 1000,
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
            import warnings

            warnings.warn(
                f"rerun-sdk {rr.__version__} is installed but recordings are pinned to {RERUN_VERSION} "
                "(.rrd files migrate only forward)",
                stacklevel=2,
            )
        self._rr = rr
        self.path = check_writable(path)
        self.channels: dict[str, ChannelSpec] = {self._norm(p): s for p, s in channels.items()}
        self._cols: dict[str, _Column] = {}
        for p, spec in self.channels.items():
            self._cols[p] = _Column(p, spec, int(flush_every), force_scale, trail_dt)
        self._keymap: dict[str, _Column] = {}
        for p, c in zip(channels, self._cols.values(), strict=True):
            self._keymap[p] = c
            self._keymap[self._norm(p)] = c
        self.frames = 0
        self.closed = False
        self._kin: UrdfKinematics | None = None
        self._q_col: _Column | None = None
        self._q_rows = 0
        self._urdf_drawn: set[str] = set()
        self._urdf_every = max(1, int(urdf_every))
        self.urdf_root = self._norm(urdf_root)
        if urdf:
            self._setup_urdf_driver(urdf)
        self._rec = rr.RecordingStream(application_id)
        try:
            self._rec.save(str(self.path), default_blueprint=self.blueprint())
        except RuntimeError as exc:
            raise OSError(f"cannot write recording {str(self.path)!r}: {exc}") from None
        _OPEN.add(self)
        if recording_name:
            self._rec.send_recording_name(recording_name)
        self._log_static(urdf, properties)

    @staticmethod
    def _norm(path: str) -> str:
        return "/" + str(path).strip("/")

    def _setup_urdf_driver(self, urdf: str | os.PathLike[str]) -> None:
        """Find the joint-state channel (a vector ``.../q`` whose names are URDF joints) to move the links."""
        candidates = [
            c
            for c in self._cols.values()
            if c.spec.kind == "vector" and c.path.rsplit("/", 1)[-1] == "q" and c.spec.names
        ]
        if not candidates:
            return
        try:
            kin = UrdfKinematics(urdf)
        except SimulationError as exc:
            import warnings

            warnings.warn(f"links not moved by the joint states: {exc}", stacklevel=3)
            return
        movable = set(kin.movable)
        for col in candidates:
            if set(col.spec.names) <= movable:
                self._kin = kin
                self._q_col = col
                col.on_send = self._send_urdf_links
                return

    def _send_urdf_links(self, times: np.ndarray, q: np.ndarray) -> None:
        """Link poses from a batch of joint states, sent as one Transform3D column per link."""
        kin, col, rr = self._kin, self._q_col, self._rr
        assert kin is not None and col is not None
        idx = np.arange(self._q_rows, self._q_rows + len(times))
        self._q_rows += len(times)
        sel = idx % self._urdf_every == 0
        if not sel.any():
            return
        t = times[sel].copy()
        poses = kin.link_poses(col.spec.names, q[sel])
        for link, pose in poses.items():
            if link == kin.root or (self._urdf_drawn and link not in self._urdf_drawn):
                continue
            self._rec.send_columns(
                f"{self.urdf_root}/{link}",
                indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                columns=rr.Transform3D.columns(translation=pose[:, :3], quaternion=pose[:, 3:]),
            )

    # ----------------------------------------------------------------------------------------- layout
    def blueprint(self) -> Any:
        """The default layout: a 3-D view of the scene, one time-series view per channel group."""
        import rerun.blueprint as rrb

        scene = [p for p, s in self.channels.items() if s.kind in _SCENE_KINDS]
        if self._kin is not None:
            scene.append(self.urdf_root)
        groups: dict[str, list[str]] = {}
        texts = []
        for p, s in self.channels.items():
            if s.kind in ("scalar", "vector"):
                g = s.group or p.strip("/").split("/")[0]
                groups.setdefault(g, []).append(p)
            elif s.kind == "text":
                texts.append(p)
        series = [rrb.TimeSeriesView(name=g, contents=paths) for g, paths in groups.items()]
        left: list[Any] = []
        if scene:
            contents = []
            for p in scene:
                contents += [p, f"{p}/**"]
            left.append(rrb.Spatial3DView(name="robot", origin="/", contents=contents, line_grid=True))
        if texts:
            left.append(rrb.TextLogView(name="phase", contents=texts))
        parts: list[Any] = []
        if left:
            parts.append(rrb.Vertical(*left, row_shares=[4, 1][: len(left)]) if len(left) > 1 else left[0])
        if series:
            parts.append(rrb.Grid(*series) if len(series) > 1 else series[0])
        if not parts:
            parts = [rrb.TextLogView(name="empty", contents=[])]
        root = rrb.Horizontal(*parts) if len(parts) > 1 else parts[0]
        return rrb.Blueprint(root, rrb.TimePanel(expanded=True), collapse_panels=False)

    def _log_static(self, urdf: str | os.PathLike[str] | None, properties: Mapping[str, Any] | None) -> None:
        rr, rec = self._rr, self._rec
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        visuals = _urdf_visuals(urdf) if urdf else {}
        if self._kin is not None:
            self._urdf_drawn = {link for link, vis in visuals.items() if vis}
            for link, vis in visuals.items():
                for k, v in enumerate(vis):
                    self._log_visual(f"{self.urdf_root}/{link}/visual_{k}", v)
        for p, spec in self.channels.items():
            if spec.kind in ("scalar", "vector"):
                last = p.rsplit("/", 1)[-1]
                names = list(spec.names) if spec.kind == "vector" else [last]
                names = [
                    f"{n} [{u}]" if u else n
                    for n, u in zip(names, _units(spec.unit, len(names)), strict=True)
                ]
                rec.log(p, rr.SeriesLines(names=names), static=True)
            elif spec.kind == "transform":
                link = spec.names[0] if spec.names else p.rsplit("/", 1)[-1]
                link_vis = visuals.get(link)
                if link_vis:
                    for k, v in enumerate(link_vis):
                        self._log_visual(f"{p}/visual_{k}", v)
                else:
                    rec.log(
                        f"{p}/shape",
                        rr.Ellipsoids3D(
                            half_sizes=[[0.015, 0.015, 0.015]], colors=[[120, 120, 200]], fill_mode="solid"
                        ),
                        static=True,
                    )
                rec.log(p, rr.TransformAxes3D(0.05), static=True)
            elif spec.kind == "points":
                rec.log(f"{p}/trail", rr.LineStrips3D.from_fields(radii=[0.002]), static=True)
            elif spec.kind == "arrows":
                col = self._cols[p]
                rec.log(p, rr.AnyValues(vector_scale=col.scale, unit=spec.unit or ""), static=True)
        properties = {"rerun_sdk": rr.__version__, **dict(properties or {})}
        if properties:
            import json

            rec.log(
                "/run",
                rr.TextDocument(
                    json.dumps(dict(properties), indent=2, default=str), media_type="text/markdown"
                ),
                static=True,
            )

    def _log_visual(self, entity: str, v: Mapping[str, Any]) -> None:
        rr, rec = self._rr, self._rec
        rec.log(entity, rr.Transform3D(translation=v["xyz"], quaternion=v["quat"]), static=True)
        color = [v["color"]]
        if v["kind"] == "box":
            arch = rr.Boxes3D(sizes=[v["size"]], colors=color, fill_mode="solid")
        elif v["kind"] == "cylinder":
            arch = rr.Cylinders3D(lengths=[v["length"]], radii=[v["radius"]], colors=color, fill_mode="solid")
        elif v["kind"] == "sphere":
            r = v["radius"]
            arch = rr.Ellipsoids3D(half_sizes=[[r, r, r]], colors=color, fill_mode="solid")
        else:
            rec.log(f"{entity}/mesh", rr.Transform3D(scale=v["scale"]), static=True)
            rec.log(f"{entity}/mesh", rr.Asset3D(path=v["file"]), static=True)
            return
        rec.log(entity, arch, static=True)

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
                if col.put(t, value):
                    col.send(self._rec, self._rr)
        except KeyError:
            raise SimulationError(
                f"frame {frame_index} holds {path!r}, which is not a declared channel; "
                f"expected one of {sorted(self.channels)}"
            ) from None
        except (ValueError, TypeError) as exc:
            spec = self.channels[self._norm(str(path))]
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


# --------------------------------------------------------------------------------------------- reading
@dataclass
class RrdEntity:
    """Everything one entity holds in a recording, rows sorted by ``sim_time``.

    Attributes:
        path: Entity path (``"/energy/E"``).
        time: Simulated times of the rows [s], shape ``(n,)``.
        components: Component name (``"scalars"``, ``"translation"``, ``"quaternion"``, ``"origins"``,
            ``"vectors"``, ``"positions"``, ``"text"``, ``"strips"``...) -> one entry per row.  Rows with a
            single instance are stacked into an array (``(n,)`` or ``(n, k)``); otherwise a list.
        static: Static components (no time), e.g. ``{"names": [...], "vector_scale": [0.005]}``.
    """

    path: str
    time: np.ndarray = field(default_factory=lambda: np.empty(0))
    components: dict[str, Any] = field(default_factory=dict)
    static: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> Any:
        return self.components[name]

    @property
    def scalars(self) -> np.ndarray:
        """``Scalars`` rows: ``(n,)`` for one component, ``(n, k)`` for k."""
        return np.asarray(self.components["scalars"], dtype=float)


def _rows(arr: Any) -> list[Any]:
    """A list-array column (one list of instances per row) -> per-row numpy arrays / strings."""
    import pyarrow as pa

    out: list[Any] = []
    for i in range(len(arr)):
        item = arr[i]
        if not item.is_valid:
            out.append(None)
            continue
        vals = item.values
        if pa.types.is_fixed_size_list(vals.type):
            width = vals.type.list_size
            out.append(
                np.asarray(vals.flatten().to_numpy(zero_copy_only=False), dtype=float).reshape(-1, width)
            )
        elif pa.types.is_string(vals.type) or pa.types.is_large_string(vals.type):
            out.append(vals.to_pylist())
        elif pa.types.is_floating(vals.type) or pa.types.is_integer(vals.type):
            out.append(np.asarray(vals.to_numpy(zero_copy_only=False)))
        else:
            out.append(vals.to_pylist())
    return out


def _stack(rows: list[Any]) -> Any:
    if rows and all(isinstance(r, np.ndarray) for r in rows) and len({r.shape for r in rows}) == 1:
        arr = np.stack(rows)
        return arr[:, 0] if arr.shape[1] == 1 else arr
    if rows and all(isinstance(r, list) and len(r) == 1 for r in rows):
        return [r[0] for r in rows]
    return rows


def read_rrd(path: str | os.PathLike[str], timeline: str = TIMELINE) -> dict[str, RrdEntity]:
    """Read a recording back into per-entity arrays (for tests and users).

    Uses :class:`rerun.chunk.RrdReader` (rerun 0.41 has no ``rerun.dataframe``); works also for a file
    without footer (a process killed before closing the recording).

    Args:
        path: ``.rrd`` file.
        timeline: Time line to index rows by.

    Returns:
        Entity path -> :class:`RrdEntity`; arrow vectors are divided by the stored ``vector_scale``, so
        they are in the scenario's units again.

    Raises:
        OSError: The file does not exist or is not a readable recording.
    """
    import warnings

    import pyarrow as pa
    import rerun.chunk as rc

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no recording at {str(p)!r}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            reader = rc.RrdReader(str(p))
            stores = reader.recordings()
            if not stores:
                raise OSError(f"{str(p)!r} holds no recording")
            chunks = list(reader.stream(store=stores[0]))
    except RuntimeError as exc:
        raise OSError(f"cannot read recording {str(p)!r}: {exc}") from None

    timed: dict[str, list[tuple[np.ndarray, dict[str, list[Any]]]]] = {}
    entities: dict[str, RrdEntity] = {}
    for ch in chunks:
        ep = str(ch.entity_path)
        ent = entities.setdefault(ep, RrdEntity(ep))
        rb = ch.to_record_batch()
        names = [n for n in rb.schema.names if not n.startswith("rerun.controls")]
        if ch.is_static or timeline not in rb.schema.names:
            for n in names:
                if n in ch.timeline_names:
                    continue
                static_rows = _rows(rb.column(n))
                key = n.split(":")[-1]
                val = static_rows[-1]
                ent.static[key] = val.tolist() if isinstance(val, np.ndarray) else val
            continue
        tcol = rb.column(timeline)
        t = np.asarray(tcol.cast(pa.int64()).to_numpy(zero_copy_only=False), dtype=float) * 1e-9
        comps = {
            n.split(":")[-1]: _rows(rb.column(n))
            for n in names
            if n != timeline and n not in ch.timeline_names
        }
        timed.setdefault(ep, []).append((t, comps))
    for ep, parts in timed.items():
        ent = entities[ep]
        t = np.concatenate([p_[0] for p_ in parts])
        order = np.argsort(t, kind="stable")
        ent.time = t[order]
        keys = sorted({k for _, c in parts for k in c})
        for k in keys:
            rows: list[Any] = []
            for tt, c in parts:
                rows.extend(c.get(k, [None] * len(tt)))
            ent.components[k] = _stack([rows[i] for i in order])
        scale = ent.static.get("vector_scale")
        if scale is not None and "vectors" in ent.components:
            s = float(np.ravel(scale)[0])
            v = ent.components["vectors"]
            ent.components["vectors"] = (
                v / s if isinstance(v, np.ndarray) else [None if r is None else r / s for r in v]
            )
    return entities
