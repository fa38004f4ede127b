"""Field checks shared by the settings dataclasses (each raises a :class:`~wbc_modes.errors.ParameterError`
naming the class, the field and the bad value)."""

from __future__ import annotations

import math

from ..errors import ParameterError


def _nonneg(obj: object, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= 0):
            raise ParameterError(f"{type(obj).__name__}.{name} must be finite and >= 0, got {v!r}")


def _positive(obj: object, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise ParameterError(f"{type(obj).__name__}.{name} must be finite and > 0, got {v!r}")


def _optional_nonneg(obj: object, *names: str) -> None:
    for name in names:
        if getattr(obj, name) is not None:
            _nonneg(obj, name)
