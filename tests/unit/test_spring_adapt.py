"""Spring-model adaptation (wbc_modes.control.estimation.spring_adapt): eq. (1) against the spring torques of other
constants, eq. (3) on synthetic data whose answer is known (exact recovery, the window, gating, bounds, the
prior), validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc_modes.control.estimation.spring_adapt import PARAMETERS, PRIOR, SpringEstimator
from wbc_modes.control.settings import ControllerSettings
from wbc_modes.errors import ParameterError, WbcModesError
from wbc_modes.robot import description as robots
from wbc_modes.robot.springs import JointSprings

THETA = (10.0, 650.0, 650.0 * 0.21)  # Table I: k_α, k_r, k_r r0


@pytest.fixture(scope="module")
def desc():
    return robots.load("elastic_quadruped")


def test_parameter_gradients_give_the_torques_of_other_springs(desc) -> None:
    """τ_k(q; θ + Δθ) = τ_k(q; θ) + Φ(q) Δθ exactly (eq. 1), with the torques of springs built with the other
    constants (the exact closed-chain form), at random poses; Φ θ = τ_k; the r0 column is knee-only."""
    s = JointSprings(desc)
    p = s.params
    rng = np.random.default_rng(3)
    q_fix = np.asarray(desc.q_fix_joints())
    other = JointSprings(desc, k_alpha=p.k_alpha * 1.1, k_r=p.k_r * 0.9, r0=p.r0 * 1.05)
    d_theta = np.array([0.1 * p.k_alpha, -0.1 * p.k_r, p.k_r * 0.9 * p.r0 * 1.05 - p.k_r * p.r0])
    for _ in range(10):
        q = q_fix + rng.uniform(-0.4, 0.4, 8)
        phi = s.parameter_gradients(q)
        assert phi.shape == (8, 3)
        np.testing.assert_allclose(phi @ [p.k_alpha, p.k_r, p.k_r * p.r0], s.torques(q), atol=1e-10)
        np.testing.assert_allclose(s.torques(q) + phi @ d_theta, other.torques(q), atol=1e-10)
        assert np.all(np.abs(phi[0::2, 2]) < 1e-9)  # r = |foot - hip| does not depend on the hip angle
        # the r0 column is ∂τ/∂r0 / k_r: central differences in r0
        eps = 1e-5
        fd = (JointSprings(desc, r0=p.r0 + eps).torques(q) - JointSprings(desc, r0=p.r0 - eps).torques(q)) / (2 * eps)
        np.testing.assert_allclose(p.k_r * phi[:, 2], fd, rtol=1e-6, atol=1e-6)


def _feed(est: SpringEstimator, d_theta: np.ndarray, n: int, loaded: bool = True, age: float = 1.0,
          noise: float = 0.0, seed: int = 0, cols: tuple[int, ...] = (0, 1, 2)) -> np.ndarray:
    """Feed eq. (2) with random dynamics whose only unexplained torque is Φ (Δθ − Δθ̂) on every leg, the
    regressor varying like a moving leg's; returns the estimates (n, 3)."""
    rng = np.random.default_rng(seed)
    nv, dt = 11, 1e-3
    out = []
    v = np.zeros(nv)
    for k in range(n):
        A = rng.normal(size=(nv, nv))
        M = A @ A.T + nv * np.eye(nv)
        h = rng.normal(size=nv)
        J = rng.normal(size=(4, nv))
        phi = np.zeros((8, 3))
        phi[:, 0] = rng.normal(0.0, 0.3, 8)  # angular: hips and knees
        r = rng.uniform(0.14, 0.2, 4)
        dr = np.zeros(8)
        dr[1::2] = rng.uniform(0.03, 0.08, 4)  # ∂r/∂q: knees only
        phi[:, 2] = dr
        phi[:, 1] = -np.repeat(r, 2) * dr
        forces = np.zeros((4, 2))
        forces[[0, 3]] = rng.uniform(10.0, 30.0, (2, 2)) if loaded else 0.0
        v_next = rng.normal(size=nv)
        a = (v_next - v) / dt
        unexplained = phi @ (d_theta - est.offset) + noise * rng.normal(size=8)
        tau_expected = (M @ a + h)[3:] - (J.T @ forces[[0, 3]].ravel())[3:] - unexplained
        est.record(k * dt, v, M, h, tau_expected, J, [0, 3], phi)
        out.append(est.update((k + 1) * dt, v_next, forces, age, 5.0).copy())
        v = v_next
    return np.array(out)


def test_exact_data_give_the_plants_springs_at_once() -> None:
    """Noise-free data: the weighted least squares (eq. 3) find Δθ within 50 ticks, short by the prior's pull
    (ρ / eig(R): 0.3 % here)."""
    est = SpringEstimator(THETA, 0.1, 0.005)
    d = np.array([-1.0, 65.0, -13.65])  # k_α × 0.9, k_r × 1.1, k_r r0 × 0.9
    got = _feed(est, d, 50)
    np.testing.assert_allclose(got[-1], d, rtol=1e-2)
    assert np.all(np.abs(got[-1] - d) < np.abs(got[4] - d))  # still closing in
    assert est.samples == 50
    kf, krf, r0f = est.factors
    assert (kf, krf) == pytest.approx((0.9, 1.1), rel=1e-2) and r0f == pytest.approx(0.9 / 1.1, rel=1e-2)
    est.reset()
    assert np.all(est.offset == 0.0) and est.samples == 0


def test_the_window_averages_noise() -> None:
    """With noisy residuals a longer window T_a gives a closer estimate (the error shrinks like 1/√(T_a/Δt))."""
    d = np.array([0.0, 0.0, -13.65])
    errs = []
    for T in (0.01, 0.1):
        est = SpringEstimator(THETA, T, 0.0, estimate=("k_alpha", "r0"))
        got = _feed(est, d, 600, noise=0.5, seed=1)
        errs.append(np.sqrt(np.mean((got[300:, 2] - d[2]) ** 2)))
    assert errs[1] < 0.5 * errs[0]


def test_unestimated_parameters_keep_the_models_value() -> None:
    est = SpringEstimator(THETA, 0.1, 0.0, estimate=("r0",))
    got = _feed(est, np.array([-1.0, 0.0, -13.65]), 50)
    assert np.all(got[:, :2] == 0.0) and got[-1, 2] != 0.0


def test_bounds_and_the_prior() -> None:
    est = SpringEstimator(THETA, 0.1, 0.0, bounds=(-0.2, 0.1))
    got = _feed(est, np.array([5.0, 0.0, -100.0]), 30)  # k_α × 1.5, k_r r0 × 0.27: outside the bounds
    assert got[-1, 0] == pytest.approx(0.1 * THETA[0]) and got[-1, 2] == pytest.approx(-0.2 * THETA[2])
    # a direction no tick excites keeps x = 0 (the prior), it does not wind up
    est2 = SpringEstimator(THETA, 0.1, 0.0)
    est2.record(0.0, np.zeros(11), np.eye(11), np.zeros(11), np.zeros(8), None, [], np.zeros((8, 3)))
    assert np.all(est2.update(1e-3, np.zeros(11), np.zeros((4, 2)), 1.0, 5.0) == 0.0) and PRIOR > 0


def test_young_phases_and_loaded_air_feet_are_not_used() -> None:
    d = np.array([0.0, 0.0, 13.65])
    est = SpringEstimator(THETA, 0.1, 0.005)
    assert np.all(_feed(est, d, 20, age=0.004)[-1] == 0.0) and est.samples == 0  # inside the settle time
    # stance feet that carry nothing hold an unknown force in their rows: only legs 1, 2 (in the air) count
    est2 = SpringEstimator(THETA, 0.1, 0.0, estimate=("r0",))
    got = _feed(est2, d, 20, loaded=False)
    assert est2.samples == 20 and got[-1, 2] == pytest.approx(d[2], rel=1e-3)


def test_no_previous_tick_leaves_the_estimate() -> None:
    est = SpringEstimator(THETA, 0.1, 0.0)
    assert np.all(est.update(0.0, np.zeros(11), np.zeros((4, 2)), 1.0, 5.0) == 0.0) and est.samples == 0
    _feed(est, np.array([0.0, 0.0, 5.0]), 5)
    before = est.offset.copy()
    est.reset()
    assert np.all(est.offset == 0.0) and np.any(before != 0.0)
    assert np.all(est.update(1.0, np.zeros(11), np.zeros((4, 2)), 1.0, 5.0) == 0.0) and est.samples == 0


@pytest.mark.parametrize("kw", [
    {"time_constant": 0.0}, {"time_constant": -1.0}, {"time_constant": math.nan}, {"time_constant": "0.1"},
    {"settle_time": -0.001}, {"settle_time": math.inf}, {"bounds": (0.0, 0.1)}, {"bounds": (-1.5, 0.1)},
    {"bounds": (-0.1, math.nan)}, {"theta": (10.0, -650.0, 136.5)}, {"theta": (10.0, 650.0)},
    {"estimate": ()}, {"estimate": ("k_beta",)}, {"estimate": ("r0", "r0")},
])
def test_bad_estimator_arguments_name_the_value(kw: dict) -> None:
    args = {"theta": THETA, "time_constant": 0.1, "settle_time": 0.005, **kw}
    with pytest.raises(ParameterError, match="spring adaptation") as ei:
        SpringEstimator(**args)
    assert isinstance(ei.value, WbcModesError)
    assert repr(next(iter(kw.values())))[:3] in str(ei.value)


@pytest.mark.parametrize("field", ["spring_adaptation", "spring_adaptation_settle"])
@pytest.mark.parametrize("value", [-0.1, math.nan, math.inf])
def test_bad_settings_name_the_field(field: str, value: float) -> None:
    with pytest.raises(ParameterError, match=f"ControllerSettings.{field}"):
        ControllerSettings(**{field: value})


@pytest.mark.parametrize("value", [(), ("k_beta",), "r0", ("r0", "r0")])
def test_bad_parameter_sets_name_the_value(value) -> None:
    with pytest.raises(ParameterError, match="spring_adaptation_parameters") as ei:
        ControllerSettings(spring_adaptation_parameters=value)
    assert str(PARAMETERS) in str(ei.value)
