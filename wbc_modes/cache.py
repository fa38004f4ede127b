"""The project's one cache folder (manifolds, plans, wrapped URDFs): ``$WBC_MODES_CACHE`` if set, else
``~/.cache/wbc_modes``.  A leaf module (it imports nothing of the project), so that the robot descriptions
(``robots``) can use it without importing the library's modelling."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["default_cache_dir"]


def default_cache_dir() -> Path:
    """``$WBC_MODES_CACHE`` if set, else ``~/.cache/wbc_modes``."""
    env = os.environ.get("WBC_MODES_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "wbc_modes"
