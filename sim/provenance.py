"""Where a result comes from: the commit of the code that made it, the machine and the time.

Every run summary carries it (``summary["provenance"]``), the sweep rows carry its commit and the reports name
the commits of their rows, so that a committed number can be traced to the code and settings that made it (the
settings themselves are the summary's ``config``).
"""

from __future__ import annotations

import functools
import os
import platform
import subprocess
from datetime import datetime, timezone
from pathlib import Path

__all__ = ["code_commit", "provenance"]

ROOT = Path(__file__).resolve().parents[1]


@functools.lru_cache(maxsize=1)
def code_commit() -> str:
    """The short commit of this checkout, ``+dirty`` if the code has uncommitted changes (docs/ and logs/ aside:
    the generated reports do not change the code); ``"unknown"`` outside a git checkout.  Computed once per
    process (a run does not change its own code)."""
    try:
        env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0"}
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                                check=True, timeout=10, env=env).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".", ":!docs", ":!logs"],
                               cwd=ROOT, capture_output=True, text=True, check=True, timeout=10, env=env).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit + ("+dirty" if dirty else "")


def provenance() -> dict[str, str]:
    """Commit (:func:`code_commit`), machine, Python and the UTC time of now."""
    return {"commit": code_commit(), "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
            "python": platform.python_version(), "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}
