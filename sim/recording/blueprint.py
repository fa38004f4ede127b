"""The layout stored in every recording, and the labels of its time series.

:func:`default_blueprint` lays out a 3-D view of the scene (transform, arrow and point channels and the
URDF-driven robot) above a text view of the phase, next to one time-series view per
``ChannelSpec.group``.  :func:`series_names` names each component of a scalar / vector channel with its
unit (``"x [m]"``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from sim.scenarios.base import ChannelSpec

from .columns import SCENE_KINDS

__all__ = ["default_blueprint", "series_names"]


def _units(unit: str, n: int) -> list[str]:
    """One unit per component: ``"m, m, rad"`` for 3 names, ``"N m, N"`` cycled for 4, else all of it."""
    parts = [u.strip() for u in unit.split(",")] if unit else [""]
    if len(parts) > 1 and n % len(parts) == 0:
        return [parts[i % len(parts)] for i in range(n)]
    return [unit.strip()] * n


def series_names(path: str, spec: ChannelSpec) -> list[str]:
    """Series names of a scalar / vector channel: component name and unit, ``"alpha_h [N]"``.

    Args:
        path: Entity path (a scalar is named after its last component).
        spec: The channel's declaration (``names`` and ``unit``).

    Returns:
        One name per component.
    """
    names = list(spec.names) if spec.kind == "vector" else [path.rsplit("/", 1)[-1]]
    return [f"{n} [{u}]" if u else n for n, u in zip(names, _units(spec.unit, len(names)), strict=True)]


def default_blueprint(channels: Mapping[str, ChannelSpec], robot_root: str | None = None) -> Any:
    """The default layout: a 3-D view of the scene, one time-series view per channel group.

    Args:
        channels: Entity path (normalised, ``"/a/b"``) -> declaration.
        robot_root: Entity path of the URDF-driven links, if any (added to the 3-D view).

    Returns:
        A :class:`rerun.blueprint.Blueprint`.
    """
    import rerun.blueprint as rrb

    scene = [p for p, s in channels.items() if s.kind in SCENE_KINDS]
    if robot_root is not None:
        scene.append(robot_root)
    groups: dict[str, list[str]] = {}
    texts = []
    for p, s in channels.items():
        if s.kind in ("scalar", "vector"):
            groups.setdefault(s.group or p.strip("/").split("/")[0], []).append(p)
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
        parts.append(rrb.Vertical(*left, row_shares=[4, 1]) if len(left) > 1 else left[0])
    if series:
        parts.append(rrb.Grid(*series) if len(series) > 1 else series[0])
    if not parts:
        parts = [rrb.TextLogView(name="empty", contents=[])]
    root = rrb.Horizontal(*parts) if len(parts) > 1 else parts[0]
    return rrb.Blueprint(root, rrb.TimePanel(expanded=True), collapse_panels=False)
