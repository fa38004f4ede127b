"""The ground estimate from the stance feet (wbc_modes.control.ground)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc_modes.control.ground import MIN_BASE, GroundEstimate
from wbc_modes.control.settings import ControllerSettings
from wbc_modes.errors import ParameterError

RHO = 0.005


def _feet_on(z_of_x, xs: list[float]) -> np.ndarray:
    """Foot centres standing on the ground z_of_x at xs (hind first), ρ above it along the normal ≈ vertical."""
    return np.array([[x, z_of_x(x) + RHO] for x in xs])


def test_flat_is_zero_whatever_the_feet():
    g = GroundEstimate("flat", RHO)
    g.update(_feet_on(lambda x: 0.02, [0.0, 0.4]))
    assert g.height(0.7) == 0.0


def test_height_is_the_mean_of_the_feet():
    g = GroundEstimate("height", RHO)
    g.update(_feet_on(lambda x: 0.02 if x > 0.3 else 0.0, [0.1, 0.5]))
    assert g.height(-3.0) == pytest.approx(0.01) and g.height(3.0) == pytest.approx(0.01)


def test_plane_recovers_a_slope_and_extrapolates_it():
    s = math.tan(math.radians(3.0))
    ground = lambda x: 0.1 + s * (x - 1.0)
    g = GroundEstimate("plane", RHO)
    g.update(_feet_on(ground, [0.8, 0.85, 1.2, 1.25]), 0.0)  # a pronk's four feet
    for x in (0.0, 1.0, 1.6):
        assert g.height(x) == pytest.approx(ground(x), abs=1e-12)
    g.update(_feet_on(ground, [1.0, 1.3]), 0.3)  # the next stance: the line through all six footholds
    assert g.slope == pytest.approx(s, abs=1e-12) and g.height(2.0) == pytest.approx(ground(2.0), abs=1e-12)
    # footholds closer than MIN_BASE along x: the height of this stance's feet only
    g.reset()
    g.update(_feet_on(ground, [1.0, 1.0 + 0.5 * MIN_BASE]), 0.0)
    assert g.slope == 0.0 and g.height(5.0) == pytest.approx(ground(1.0 + 0.25 * MIN_BASE))
    g.update(np.array([[np.nan, 0.0], [1.0, 0.0]]), 0.0)  # a non-finite state keeps the estimate
    assert g.height(1.0) == pytest.approx(ground(1.0 + 0.25 * MIN_BASE))
    g.reset()
    assert g.height(1.6) == 0.0


def test_plane_averages_the_bumps_of_two_stances():
    """Rough ground: one stance's two feet on bumps of ±5 mm make a ±1.4° slope; with the stance before (a
    trot's other diagonal, 0.14 m on) the least-squares line through the four footholds is flatter."""
    bumps = {0.0: 0.005, 0.4: -0.005, 0.14: -0.005, 0.54: 0.005}
    g = GroundEstimate("plane", RHO)
    g.update(_feet_on(lambda x: bumps[round(x, 2)], [0.0, 0.4]), 0.0)
    one = abs(g.slope)
    assert one == pytest.approx(0.01 / 0.4)
    g.update(_feet_on(lambda x: bumps[round(x, 2)], [0.14, 0.54]), 0.25)
    assert abs(g.slope) < 0.5 * one


def test_bad_settings():
    with pytest.raises(ParameterError, match="ground model"):
        GroundEstimate("terrain_map", RHO)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="foot_radius"):
        GroundEstimate("plane", -1.0)
    with pytest.raises(ParameterError, match="ControllerSettings.ground"):
        ControllerSettings(ground="bumpy")
    with pytest.raises(ParameterError, match="stances"):
        GroundEstimate("plane", RHO, 0)
    with pytest.raises(ParameterError, match="ground_stances"):
        ControllerSettings(ground_stances=1.5)  # type: ignore[arg-type]
