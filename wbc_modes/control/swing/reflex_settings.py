"""The swing reflexes' settings: one small frozen dataclass per reflex, named, with the physics presets' values as
its class defaults (:data:`DEFAULT_REFLEXES`), and the edits by name the overrides use (:func:`reflexes_with`).

The reflexes themselves (what each does with this tick's inputs) are in :mod:`wbc_modes.control.swing.reflexes`,
which builds one from its settings (:func:`~wbc_modes.control.swing.reflexes.build_reflex`): settings never import
the code they configure.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import ClassVar

from ...errors import ParameterError
from .._checks import _bools, _nonneg, _positive
from .settings import LENGTH_MARGIN

__all__ = [
    "DEFAULT_REFLEXES",
    "DescentSettings",
    "LateSearchSettings",
    "ReflexSettings",
    "RoughLiftSettings",
    "RoughnessMarginSettings",
    "ScuffSettings",
    "known_reflexes",
    "reflex_settings_by_name",
    "reflexes_with",
]


@dataclass(frozen=True)
class RoughnessMarginSettings:
    """The roughness margin: the swings clear the ground by c plus ``factor`` × the ground estimate's roughness.

    Attributes:
        factor: Multiple of the roughness (the RMS error with which the estimate predicted the recent footholds);
            3: three standard deviations of a random ground's heights about the estimated line.
    """

    name: ClassVar[str] = "roughness_margin"
    factor: float = 3.0

    def __post_init__(self) -> None:
        _nonneg(self, "factor")


@dataclass(frozen=True)
class RoughLiftSettings:
    """Rough-ground lift: on ground whose roughness margin exceeds ``radii`` × the foot's radius ρ (bumps the
    foot's rounding no longer rides over), a shortening knee target is not rate-limited.

    Attributes:
        radii: The threshold in foot radii.
    """

    name: ClassVar[str] = "rough_lift"
    radii: float = 1.0

    def __post_init__(self) -> None:
        _nonneg(self, "radii")


@dataclass(frozen=True)
class ScuffSettings:
    """The scuff reflex: a retracting / sweeping foot that touches the ground clears it by (1 + ``factor``) c
    while it stays loaded.

    A scuff is a normal force above δ_z or a foot *blocked*: pushed back (against the direction of travel) by
    more than ``blocked_ratio`` times its normal force plus δ_z, more than the friction of level ground can push
    (a riser pushes a foot back, not up).

    Attributes:
        factor: The lift in clearances c.
        hold: A blocked foot keeps its current angle while it lifts (lift, then swing on), instead of sweeping
            on into the obstacle; a foot dragged over level ground is lifted but swings on.
        blocked_ratio: μ of the level ground the blocked rule allows for.
    """

    name: ClassVar[str] = "scuff"
    factor: float = 1.0
    hold: bool = True
    blocked_ratio: float = 1.0

    def __post_init__(self) -> None:
        _nonneg(self, "factor", "blocked_ratio")
        _bools(self, "hold")


@dataclass(frozen=True)
class LateSearchSettings:
    """The late touch-down search: an end of the landing group whose feet sense no ground force while another
    scheduled foot does reaches for lower ground, its attack length growing to the reach minus
    ``length_margin``.

    Attributes:
        length_margin: The longest searched length is the leg's reach minus this [m].
        rate: How fast a late end's length grows [m/s] (``None``: from the attack length to the longest within
            one response time of the swing PD, (L − r_atk) ω_n; ``inf``: at once).
    """

    name: ClassVar[str] = "late_search"
    length_margin: float = LENGTH_MARGIN  # [m]
    rate: float | None = None  # [m/s]

    def __post_init__(self) -> None:
        _positive(self, "length_margin")
        r = self.rate
        if r is not None and (isinstance(r, bool) or not (isinstance(r, (int, float)) and r > 0 and not math.isnan(r))):
            raise ParameterError(f"LateSearchSettings.rate must be > 0 [m/s] (inf: at once) or None, got {r!r}")


@dataclass(frozen=True)
class DescentSettings:
    """The landing descent (not in the presets; added by name): in the other pair's stance the sweeping feet's
    ground clearance c falls linearly to zero over the part of the swing PD's settling the planned flight does not
    cover, so that eq. (19)'s ground-following lengths reach the attack length when the plan lands the legs, not
    c short of it (:class:`~wbc_modes.control.swing.reflexes.Descent`).

    Attributes:
        settling: The PD's settling time in its envelope's time constants 1 / (ζ ω_n): 3, within e^(−3) = 5 % of
            a step.
    """

    name: ClassVar[str] = "descent"
    settling: float = 3.0

    def __post_init__(self) -> None:
        _positive(self, "settling")


ReflexSettings = RoughnessMarginSettings | RoughLiftSettings | ScuffSettings | LateSearchSettings | DescentSettings

#: The reflexes of the physics presets, in the order they act (the roughness margin before the lift that reads it).
DEFAULT_REFLEXES: tuple[ReflexSettings, ...] = (RoughnessMarginSettings(), RoughLiftSettings(), ScuffSettings(),
                                                LateSearchSettings())

_BY_NAME: dict[str, type] = {cls.name: cls for cls in (RoughnessMarginSettings, RoughLiftSettings, ScuffSettings,
                                                       LateSearchSettings, DescentSettings)}


def known_reflexes() -> tuple[str, ...]:
    """The names of the swing reflexes :func:`reflexes_with` and the overrides know (``"swing.<name>"``)."""
    return tuple(_BY_NAME)


def reflex_settings_by_name(name: str) -> type:
    """The settings class of the reflex called ``name``.

    Raises:
        ParameterError: an unknown name (the known ones named).
    """
    cls = _BY_NAME.get(name)
    if cls is None:
        raise ParameterError(f"unknown swing reflex {name!r}; expected one of {sorted(_BY_NAME)}")
    return cls


def reflexes_with(base: Sequence[ReflexSettings], changes: dict[str, object]) -> tuple[ReflexSettings, ...]:
    """``base`` with reflexes changed by name: ``None`` / ``False`` removes one, ``True`` adds it with its class
    defaults (if absent), a dict replaces some of its fields (adding it with the others' defaults if absent), a
    settings object replaces it.  New reflexes act after the existing ones.

    Raises:
        ParameterError: an unknown name or field.
    """
    out = {s.name: s for s in base}
    for name, change in changes.items():
        cls = reflex_settings_by_name(name)
        if change is None or change is False:
            out.pop(name, None)
        elif change is True:
            out.setdefault(name, cls())
        elif isinstance(change, dict):
            known = {f.name for f in fields(cls)}
            unknown = sorted(set(change) - known)
            if unknown:
                raise ParameterError(f"unknown {cls.__name__} fields {unknown}; expected some of {sorted(known)}")
            cur = out.get(name, cls())
            out[name] = cls(**{**{f.name: getattr(cur, f.name) for f in fields(cls)}, **change})
        elif isinstance(change, cls):
            out[name] = change
        else:
            raise ParameterError(f"swing reflex {name!r}: expected None, a bool, a dict of {cls.__name__} fields or "
                                 f"a {cls.__name__}, got {change!r}")
    return tuple(out.values())
