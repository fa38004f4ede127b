"""Input validation shared by the library's constructors (errors name the value and the expectation)."""

from __future__ import annotations

import math

from .errors import ParameterError


def positive(value: object, name: str, allow_zero: bool = False) -> float:
    """``value`` as a float that is finite and > 0 (>= 0 with ``allow_zero``), else :class:`ParameterError`
    (a bool is refused: ``True`` is not a friction coefficient)."""
    if isinstance(value, bool):
        raise ParameterError(f"{name} must be a real number, got {value!r}")
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        raise ParameterError(f"{name} must be finite and {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return v


def passive_axes_tuple(value: object, name: str) -> tuple[bool, bool, bool]:
    """``value`` as three bools (x, z, φ), else :class:`ParameterError` (numbers and strings are refused)."""
    try:
        items = tuple(value)  # type: ignore[arg-type]
    except TypeError:
        raise ParameterError(f"{name} must be three bools (x, z, phi), got {value!r}") from None
    if len(items) != 3 or isinstance(value, (str, bytes)) or not all(isinstance(b, bool) for b in items):
        raise ParameterError(f"{name} must be three bools (x, z, phi), got {value!r}")
    return items  # type: ignore[return-value]
