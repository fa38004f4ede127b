"""Attributes of a package imported on first access (PEP 562), for packages whose parts load heavy
dependencies (Pinocchio, ProxQP) that a user of the light parts should not pay for."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_attributes"]


def lazy_attributes(package: str, names: Mapping[str, str], namespace: dict[str, Any]
                    ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package`` serving ``names`` (name -> relative module) on first use.

    Args:
        package: The package's ``__name__``.
        names: Attribute name -> module relative to the package (e.g. ``".robot.model"``).
        namespace: The package's ``globals()`` (a loaded attribute is cached there).
    """

    def __getattr__(name: str) -> Any:
        if name in names:
            value = getattr(importlib.import_module(names[name], package), name)
            namespace[name] = value
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(names))

    return __getattr__, __dir__
