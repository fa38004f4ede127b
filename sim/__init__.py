"""Adapters to the outside world: PyBullet simulation, Rerun recording, figures and the CLI.

Heavy imports (pybullet, rerun, matplotlib) happen only when the matching name is used.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["PyBulletWorld"]

_LAZY = {"PyBulletWorld": "sim.world"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'sim' has no attribute {name!r}")
