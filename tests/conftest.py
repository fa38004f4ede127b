"""Shared fixtures.  Eigenmanifolds and plans are computed once per test run into a private cache directory (so
the suite never depends on, or pollutes, the user's cache), shared by the run's xdist workers: the controlling
process makes it before the workers start and removes it at its exit (the caches write by atomic replace, so
workers computing the same entry at once are safe)."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

import matplotlib
import pytest

matplotlib.use("Agg")

from wbc_modes import ReducedModel, SagittalParams, compute_eigenmanifold  # noqa: E402

# set before any test module is imported (some load robots at import time); an xdist worker inherits the
# directory of the process that started it, which removes it at exit
_CACHE = os.environ.get("WBC_MODES_TEST_CACHE") if os.environ.get("PYTEST_XDIST_WORKER") else None
if not _CACHE:
    _CACHE = os.environ["WBC_MODES_TEST_CACHE"] = tempfile.mkdtemp(prefix="wbc_modes_test_cache_")
    atexit.register(shutil.rmtree, _CACHE, ignore_errors=True)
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
