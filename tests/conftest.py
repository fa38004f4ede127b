"""Shared fixtures.  Eigenmanifolds, plans and planned swing paths are cached for the suite in its own directory,
never the user's: ``.pytest_cache/wbc_modes/<digest>``, the digest that of the code and data the cached entries
are computed from (every module of ``wbc_modes`` but the controller's — its swing path planner included — and
``robots/``).  A change there starts an empty directory, so a cached entry is always what this code computes;
a change of the controller, the simulator or the tests keeps them (a clean checkout, as ``.ci/run``'s, computes
every entry).  The controlling process makes the directory before the xdist workers start and they share it (the
caches write by atomic replace, so workers computing the same entry at once are safe).  ``WBC_MODES_TEST_CACHE``
set by the caller names another directory."""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

from wbc_modes import ReducedModel, SagittalParams, compute_eigenmanifold  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: The controller's modules whose results are cached (the planned swing's paths); its other modules are not.
_CACHED_CONTROL = ("control/swing/path.py", "control/swing/path_settings.py", "control/swing/leg_dynamics.py",
                   "control/swing/follower.py")


def _numerics_digest() -> str:
    """SHA-1 over the code and data the cached entries are computed from (see the module docstring)."""
    pkg = ROOT / "wbc_modes"
    rel = {f: f.relative_to(pkg).as_posix() for f in sorted(pkg.rglob("*.py"))}
    files = [f for f, r in rel.items() if not r.startswith("control/") or r in _CACHED_CONTROL]
    files += sorted(f for f in (ROOT / "robots").rglob("*") if f.is_file() and "__pycache__" not in f.parts)
    h = hashlib.sha1()
    for f in files:
        h.update(f.relative_to(ROOT).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


# set before any test module is imported (some load robots at import time); an xdist worker inherits the
# directory of the process that started it
_CACHE = os.environ.get("WBC_MODES_TEST_CACHE")
if not _CACHE:
    base = ROOT / ".pytest_cache" / "wbc_modes"
    digest = _numerics_digest()
    for old in base.glob("*") if base.is_dir() else ():  # an older code's entries: never read again
        if old.name != digest:
            shutil.rmtree(old, ignore_errors=True)
    (base / digest).mkdir(parents=True, exist_ok=True)
    _CACHE = os.environ["WBC_MODES_TEST_CACHE"] = str(base / digest)
os.environ["WBC_MODES_CACHE"] = _CACHE


@pytest.fixture(scope="session")
def model() -> ReducedModel:
    return ReducedModel(SagittalParams.paper())


@pytest.fixture(scope="session")
def swing_manifold(model: ReducedModel):
    """The paper's swing eigenmanifold over 8.8–20 J (Table I)."""
    return compute_eigenmanifold(model, mode="swing", energy_range=(8.8, 20.0))


@pytest.fixture
def saved_figures(monkeypatch):
    """Every matplotlib figure saved while the test runs, by file name: the figure tests check what is plotted
    (each line's data against the quantity it shows), not only that a PNG exists."""
    from pathlib import Path

    from matplotlib.figure import Figure

    saved: dict = {}
    real = Figure.savefig

    def savefig(self, fname, *args, **kwargs):
        saved[Path(fname).name] = self
        return real(self, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return saved
