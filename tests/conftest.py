"""Shared fixtures.  The eigenmanifold is computed once per test session into a private cache directory
(so the suite never depends on, or pollutes, the user's cache)."""

from __future__ import annotations

import os

import matplotlib
import pytest

matplotlib.use("Agg")

from wbc_modes import ReducedModel, SagittalParams, compute_eigenmanifold  # noqa: E402


@pytest.fixture(scope="session", autouse=True)
def _private_cache(tmp_path_factory: pytest.TempPathFactory) -> None:
    os.environ["WBC_MODES_CACHE"] = str(tmp_path_factory.mktemp("wbc_modes_cache"))


@pytest.fixture(scope="session")
def model() -> ReducedModel:
    return ReducedModel(SagittalParams.paper())


@pytest.fixture(scope="session")
def swing_manifold(model: ReducedModel):
    """The paper's swing eigenmanifold over 8.8–20 J (Table I)."""
    return compute_eigenmanifold(model, mode="swing", energy_range=(8.8, 20.0))
