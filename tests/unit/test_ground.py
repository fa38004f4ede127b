"""The ground estimate from the stance feet (wbc_modes.control.estimation.ground)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc_modes.control.estimation.ground import MIN_BASE, GroundEstimate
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


def test_roughness_is_the_rms_prediction_error_of_recent_footholds():
    """Each foothold against the line fitted before its stance: zero on a slope the line has found, the step's
    height for the first footholds past a step, and the RMS of the last ``roughness_stances`` stances'."""
    s = math.tan(math.radians(3.0))
    slope = lambda x: s * x
    g = GroundEstimate("plane", RHO, roughness_stances=2)
    g.update(_feet_on(slope, [0.0, 0.4]), 0)  # predicted by the level start: errors 0 and 0.4 s
    assert g.roughness == pytest.approx(math.sqrt((0.4 * s) ** 2 / 2), abs=1e-12)
    for k in range(1, 4):  # the line has the slope: later footholds are predicted exactly
        g.update(_feet_on(slope, [0.14 * k, 0.4 + 0.14 * k]), k)
    assert g.roughness == pytest.approx(0.0, abs=1e-12)
    # a 2 cm step up at x = 1 under the front foot only: one foothold of this stance errs by 2 cm
    step = lambda x: slope(x) + (0.02 if x > 1.0 else 0.0)
    g.update(_feet_on(step, [0.7, 1.1]), 4)
    assert g.roughness == pytest.approx(math.sqrt(0.02**2 / 4), rel=1e-9)  # over this stance's and the last's four
    g.update(_feet_on(step, [0.7, 1.1]), 4)  # the same stance again: not counted twice
    assert g.roughness == pytest.approx(math.sqrt(0.02**2 / 4), rel=1e-9)
    g.reset()
    assert g.roughness == 0.0


def test_roughness_of_a_random_ground_reads_its_rms():
    """Footholds on a random ground of RMS σ (independent heights): the prediction errors' RMS is σ times
    √(1 + h), h the mean leverage of the line fitted to the stances before at the new footholds
    (1/n + (x − x̄)²/S_xx, least squares' prediction variance): the line's own error, largest ahead of it."""
    rng = np.random.default_rng(0)
    sigma = 0.005
    g = GroundEstimate("plane", RHO, roughness_stances=4000)
    for k in range(4000):
        xs = [0.14 * k, 0.4 + 0.14 * k]
        g.update(np.array([[x, sigma * rng.standard_normal() + RHO] for x in xs]), k)
    fit = np.array([0.0, 0.4, 0.14, 0.54])  # the two stances before a new one, shifted to start at 0
    new = np.array([0.28, 0.68])
    h = np.mean(1.0 / fit.size + (new - fit.mean()) ** 2 / np.sum((fit - fit.mean()) ** 2))
    assert g.roughness == pytest.approx(sigma * math.sqrt(1.0 + h), rel=0.03)  # 8000 samples: ±1.6 % (2σ)
    flat = GroundEstimate("flat", RHO)
    flat.update(_feet_on(lambda x: 0.02, [0.0, 0.4]), 0)
    assert flat.roughness == 0.0  # the flat model measures nothing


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
    with pytest.raises(ParameterError, match="roughness_stances must be an integer >= 1, got 0"):
        GroundEstimate("plane", RHO, roughness_stances=0)
    with pytest.raises(ParameterError, match="ControllerSettings.roughness_stances"):
        ControllerSettings(roughness_stances=True)  # type: ignore[arg-type]


class _PythonGround:
    """The Python ``GroundEstimate.update`` the compiled fit replaced (the oracle, as it was at ed917a5)."""

    def __init__(self, model: str, foot_radius: float, stances: int = 2, roughness_stances: int = 4) -> None:
        from collections import deque

        self.model, self.stances, self.foot_radius = model, stances, foot_radius
        self.z0 = self.x0 = self.slope = self.roughness = 0.0
        self._cur: list = []
        self._stance: object = None
        self._prev: deque = deque(maxlen=stances - 1)
        self._pred = (0.0, 0.0, 0.0)
        self._err2 = (0.0, 0)
        self._old_err2: deque = deque(maxlen=roughness_stances - 1)

    def update(self, feet, stance=None) -> None:
        from wbc_modes.control.estimation.ground import MIN_BASE

        if self.model == "flat":
            return
        f = np.asarray(feet, dtype=np.float64)
        rho = self.foot_radius
        pts = []
        for x, z in f.tolist():
            if not (math.isfinite(x) and math.isfinite(z)):
                return
            pts.append((float(x), float(z) - rho))
        if stance != self._stance:
            if self._stance is not None:
                if self.stances > 1:
                    self._prev.append(self._cur)
                if self._old_err2.maxlen:
                    self._old_err2.append(self._err2)
            self._pred = (self.x0, self.z0, self.slope)
        self._stance, self._cur = stance, pts
        px, pz, ps = self._pred
        self._err2 = (sum([(z - pz - ps * (x - px)) ** 2 for x, z in pts]), len(pts))
        e2, n_e = self._err2
        for old_e2, old_n in self._old_err2:
            e2 += old_e2
            n_e += old_n
        self.roughness = math.sqrt(e2 / n_e)
        if self.model == "plane":
            allp = [p for old in self._prev for p in old] + pts if self._prev else pts
            sx = sz = 0.0
            lo = hi = allp[0][0]
            for x, z in allp:
                sx += x
                sz += z
                lo = min(lo, x)
                hi = max(hi, x)
            n = len(allp)
            xm, zm = sx / n, sz / n
            sxx = sxz = 0.0
            for x, z in allp:
                dx = x - xm
                sxx += dx * dx
                sxz += dx * (z - zm)
            if hi - lo >= MIN_BASE and sxx > 0.0:
                self.x0, self.z0, self.slope = xm, zm, sxz / sxx
                return
        n = len(pts)
        sx = sz = 0.0
        for x, z in pts:
            sx += x
            sz += z
        self.x0, self.z0, self.slope = sx / n, sz / n, 0.0


@pytest.mark.parametrize("model", ["height", "plane"])
@pytest.mark.parametrize("stances", [1, 2, 3])
def test_the_compiled_fit_equals_the_python_loop_bit_for_bit(model, stances):
    """Random walks of stances (2 or 4 feet, a few ticks each, on slopes and bumps, a foot spread below MIN_BASE,
    a non-finite foot now and then): the estimate, slope and roughness equal the Python loop's exactly."""
    rng = np.random.default_rng(stances)
    new, old = GroundEstimate(model, 0.02, stances=stances), _PythonGround(model, 0.02, stances=stances)
    x, sloped = 0.0, False
    for k in range(60):
        n = 4 if k % 7 == 0 else 2
        spread = 0.02 if k % 11 == 0 else 0.5
        xs = x + rng.uniform(0.0, spread, n)
        for tick in range(3):
            feet = np.column_stack([xs, 0.1 * xs + rng.normal(0, 0.004, n) + 0.02])
            if rng.random() < 0.05:
                feet[rng.integers(n), rng.integers(2)] = np.nan
            new.update(feet, stance=float(k))
            old.update(feet, stance=float(k))
            got = (new.x0, new.z0, new.slope, new.roughness)
            assert got == (old.x0, old.z0, old.slope, old.roughness), (k, tick)
            sloped |= new.slope != 0.0
        x += 0.3
    assert new.roughness > 0.0 and sloped == (model == "plane")  # both branches of the fit exercised
