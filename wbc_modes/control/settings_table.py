"""Every user-facing setting of a controller configuration, with its type, value, class default and unit.

:func:`settings_rows` flattens a :class:`~wbc_modes.control.settings.ControllerSettings` into one row per field:
the groups (``contact.*``, ``swing.*``, ``qp.*``, ``mode.*``, ``energy.*``), the top-level fields, the planned
swing's (``swing_path.*``, when set), the landing target's (``landing_pitch.*``, when set) and each swing reflex's (``reflex.<name>.*``).  The swing settings of a
schedule are those of one energy (the schedule is what the controller applies).  Units come from the fields'
``# [unit]`` comments in the source (the project's convention).  ``wbc-modes settings`` prints the table.
"""

from __future__ import annotations

import inspect
import re
from dataclasses import MISSING, fields, is_dataclass
from functools import lru_cache
from typing import Any, NamedTuple

from .settings import ControllerSettings

__all__ = ["SettingRow", "format_rows", "settings_rows"]

_GROUPS = ("contact", "swing", "qp", "mode", "energy")
#: Top-level fields that are not settings a user sets by value (the schedule is a function, the groups are rows).
_NOT_VALUES = {"swing_schedule", "swing_reflexes", "swing_path", "landing_pitch", *_GROUPS}


class SettingRow(NamedTuple):
    """One setting.

    Attributes:
        name: Dotted name (``"contact.force_threshold"``, ``"reflex.scuff.hold"``).
        type: Its annotation as written.
        value: Its value in the settings listed.
        default: Its class default (``None`` if it has none).
        unit: The unit of its ``# [unit]`` source comment (``""``: none).
    """

    name: str
    type: str
    value: Any
    default: Any
    unit: str


@lru_cache(maxsize=None)
def _units(cls: type) -> dict[str, str]:
    """``field -> unit`` from the ``name: type = default  # [unit]`` lines of a dataclass's source."""
    try:
        src = inspect.getsource(cls)
    except (OSError, TypeError):
        return {}
    out = {}
    for m in re.finditer(r"^\s+(\w+)\s*:[^=\n]*=[^\n#]*#\s*\[([^\]]+)\]", src, flags=re.M):
        out[m.group(1)] = m.group(2)
    return out


def _rows(prefix: str, obj: Any, skip: set[str] = frozenset()) -> list[SettingRow]:  # type: ignore[assignment]
    cls = type(obj)
    units = _units(cls)
    try:
        base = cls()  # the class defaults as the class itself normalises them (e.g. gains as matrices)
    except Exception:  # noqa: BLE001 - a class with required fields: its declared defaults
        base = None
    out = []
    for f in fields(cls):
        if f.name in skip:
            continue
        if base is not None:
            default = getattr(base, f.name)
        elif f.default is not MISSING:
            default = f.default
        elif f.default_factory is not MISSING:  # type: ignore[misc]
            default = f.default_factory()  # type: ignore[misc]
        else:
            default = None
        out.append(SettingRow(f"{prefix}{f.name}", str(f.type), getattr(obj, f.name), default, units.get(f.name, "")))
    return out


def settings_rows(settings: ControllerSettings, energy: float | None = None) -> list[SettingRow]:
    """The user-facing settings of ``settings`` (see the module docstring).

    Args:
        settings: The configuration.
        energy: E^d [J] whose swing settings the schedule gives (``None``: the fixed ``swing`` group; a schedule
            then lists its settings at no energy, i.e. the fixed ones).
    """
    out = _rows("", settings, skip=_NOT_VALUES)
    for g in _GROUPS:
        obj = settings.swing_for(energy) if (g == "swing" and energy is not None) else getattr(settings, g)
        out += _rows(f"{g}.", obj)
    if settings.swing_path is not None:
        out += _rows("swing_path.", settings.swing_path)
    if settings.landing_pitch is not None:
        out += _rows("landing_pitch.", settings.landing_pitch)
    for r in settings.swing_reflexes:
        if is_dataclass(r):
            out += _rows(f"reflex.{r.name}.", r)
    return out


def format_rows(rows: list[SettingRow]) -> str:
    """A plain-text table of ``rows`` and their count (values differing from the class default marked ``*``)."""
    w = max((len(r.name) for r in rows), default=4)
    lines = [f"{'setting':<{w}}  {'value':<24} {'default':<24} unit  type"]
    for r in rows:
        mark = "*" if _differs(r.value, r.default) else " "
        lines.append(f"{r.name:<{w}}  {_short(r.value):<24}{mark}{_short(r.default):<24} {r.unit or '-':<5} {r.type}")
    lines.append(f"{len(rows)} settings ({sum(_differs(r.value, r.default) for r in rows)} differ from the class "
                 "defaults, marked *)")
    return "\n".join(lines)


def _differs(a: Any, b: Any) -> bool:
    try:
        return bool(a != b)
    except (TypeError, ValueError):  # arrays
        import numpy as np

        return not np.array_equal(np.asarray(a), np.asarray(b))


def _short(v: Any) -> str:
    s = repr(v) if not isinstance(v, float) else f"{v:.6g}"
    return s if len(s) <= 23 else s[:20] + "..."
