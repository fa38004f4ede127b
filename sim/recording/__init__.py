"""Rerun recorder: buffered, columnar, saved to a ``.rrd`` file, flushed on any exit; and its reader.

Modules:

* :mod:`~sim.recording.columns` — per-channel preallocated buffers, sent in batches with
  ``send_columns`` (per 1 kHz frame only numpy row writes: ~10 µs for ~40 channels).
* :mod:`~sim.recording.recorder` — :class:`Recorder` (the ``.rrd`` file, static data, flush / close,
  the ``atexit`` hook) and :func:`check_writable`.
* :mod:`~sim.recording.scene` — the URDF in the 3-D view: link shapes and batched link poses from
  Pinocchio (:class:`~sim.recording.scene.UrdfScene`).
* :mod:`~sim.recording.blueprint` — the layout stored with every recording.
* :mod:`~sim.recording.reader` — :func:`read_rrd`: a recording back as numpy arrays.

What each :class:`~sim.scenarios.base.ChannelSpec` kind becomes in the recording:

* ``"scalar"`` / ``"vector"`` -> :class:`rerun.Scalars` (one series per component, named after
  ``ChannelSpec.names`` and the unit through a static :class:`rerun.SeriesLines`).
* ``"transform"`` -> :class:`rerun.Transform3D` (world pose of a link) and, statically, the link's
  shapes from the scenario's URDF (box, cylinder, sphere, capsule, mesh; Pinocchio's visual model) when
  the link name (the channel's ``names[0]`` or else the last path component) has shapes there, a small
  ellipsoid otherwise.  Transform channels must not be nested inside each other (the poses are world
  poses).
* a ``"vector"`` channel whose path ends in ``/q`` and whose names are one-degree-of-freedom joints of
  the scenario's URDF (e.g. ``"state/q"`` with names ``("base_x", "base_z", "base_pitch", "FL_hip",
  ...)``) additionally *moves the URDF's links*: once per sent batch, Pinocchio's forward kinematics
  (``framesForwardKinematics``) gives the world pose of every link with shapes, logged as
  ``<urdf_root>/<link>`` (default ``/scene/robot/<link>``) every ``urdf_every``-th row, the link's
  shapes attached statically under ``<urdf_root>/<link>/visual_<k>``.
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

from .columns import TIMELINE
from .reader import RrdEntity, read_rrd
from .recorder import RERUN_VERSION, Recorder, check_writable

__all__ = ["RERUN_VERSION", "TIMELINE", "Recorder", "RrdEntity", "check_writable", "read_rrd"]
