"""Nonlinear modes: shooting, continuation and the eigenmanifold, checked against independent references."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wbc_modes import (
    ConvergenceError,
    Eigenmanifold,
    EnergyOutOfRangeError,
    ManifoldFileError,
    ParameterError,
    ReducedModel,
    SagittalParams,
    compute_eigenmanifold,
)
from wbc_modes.modes import continuation as continuation_module
from wbc_modes.modes import manifold as manifold_module


def _integrate_exact(model, y0, t_end, n_eval=None):
    def f(t, y):
        return np.concatenate([y[3:], model.accel_double_support(y[:3])])

    t_eval = None if n_eval is None else np.linspace(0, t_end, n_eval)
    return solve_ivp(f, (0, t_end), y0, method="DOP853", rtol=1e-13, atol=1e-14, t_eval=t_eval)


# ---------------------------------------------------------------- swing mode
def test_swing_family_covers_range_with_50_orbits(swing_manifold):
    man = swing_manifold
    E = man.energies
    assert len(man.orbits) >= 50
    assert E.min() <= 8.8 + 1e-9 and E.max() >= 20.0 - 1e-9
    assert man.energy_range == (8.8, 20.0)
    assert np.all(np.diff(E) > 0)


def test_swing_orbits_periodic_and_energy_conserving(swing_manifold):
    for o in swing_manifold.orbits:
        assert o.residual <= 1e-9, o.energy
        assert o.energy_drift <= 1e-9, o.energy
        e = swing_manifold.model.energy(o.states[0, :3], o.states[0, 3:])
        assert e == pytest.approx(o.energy, rel=1e-12)


def test_swing_orbits_have_no_pitch(swing_manifold):
    """§III-B/C: the swing mode does not excite the trunk rotation — computed in 3-DoF, not assumed."""
    for o in swing_manifold.orbits:
        assert o.max_abs("phi") < 1e-12 and o.max_abs("phidot") < 1e-11
        assert o.max_abs("x") > 0.05  # a real swing


def test_swing_orbit_closes_under_independent_integrator(model, swing_manifold):
    for E in (8.8, 14.0, 20.0):
        o = swing_manifold.orbit(E)
        sol = _integrate_exact(model, o.states[0], o.period, n_eval=len(o.times))
        y = sol.y.T
        scale = np.abs(o.states).max()
        assert np.abs(y[-1] - y[0]).max() / scale < 1e-9
        assert np.abs(y - o.states).max() / scale < 1e-9


def test_swing_floquet_multipliers(swing_manifold):
    for o in swing_manifold.orbits:
        assert o.floquet.shape == (6,)
        # a conservative autonomous system: a trivial pair at +1 and a symplectic spectrum
        assert np.min(np.abs(o.floquet - 1.0)) < 1e-5
        np.testing.assert_allclose(np.prod(o.floquet).real, 1.0, atol=1e-6)


def test_orbit_refined_to_exact_energy(model, swing_manifold):
    o = swing_manifold.orbit(14.123)
    assert o.energy == 14.123
    E = model.energy(o.states[:, :3], o.states[:, 3:])
    np.testing.assert_allclose(E, 14.123, rtol=1e-10)
    assert o.residual < 1e-9
    lo = max(x for x in swing_manifold.orbits if x.energy < 14.123)
    hi = min(x for x in swing_manifold.orbits if x.energy > 14.123)
    assert lo.period <= o.period <= hi.period or hi.period <= o.period <= lo.period
    assert swing_manifold.orbit(14.123) is o  # cached


@pytest.mark.parametrize("E", [8.0, 20.5, float("nan")])
def test_orbit_outside_range_raises(swing_manifold, E):
    with pytest.raises(EnergyOutOfRangeError, match="outside the swing eigenmanifold's range"):
        swing_manifold.orbit(E)


# ---------------------------------------------------------------- embedding
def test_embedding_matches_orbits_within_reported_fit_error(swing_manifold):
    man = swing_manifold
    for o in man.orbits[::5]:
        st = man.state(o.states[:, 0], o.states[:, 3])
        err = np.abs(st - o.states).max(axis=0)
        for i, name in enumerate(("x", "z", "phi", "xdot", "zdot", "phidot")):
            assert err[i] <= man.fit_error[name] + 1e-15
    assert man.fit_error["x"] == 0.0 and man.fit_error["xdot"] == 0.0  # master variable is the identity
    assert man.fit_error["z"] < 2e-4 and man.fit_error["zdot"] < 5e-3
    assert man.fit_error["phi"] < 1e-12


def test_X_and_Xdot_shapes_and_master_identity(swing_manifold):
    X = swing_manifold.X(0.05, 0.7)
    Xd = swing_manifold.Xdot(0.05, 0.7)
    assert X.shape == (3,) and Xd.shape == (3,)
    assert X[0] == 0.05 and Xd[0] == 0.7
    xs = np.linspace(-0.1, 0.1, 7)
    assert swing_manifold.X(xs, np.zeros(7)).shape == (7, 3)
    assert swing_manifold.retraction(np.array([0.03, 0.17, 0.0])) == 0.03


def test_X_clamps_outside_domain(swing_manifold):
    man = swing_manifold
    outer = man.orbits[-1].states
    k = int(np.argmax(outer[:, 0]))
    x_max = outer[k, 0]
    assert man.in_domain(0.5 * x_max, 0.0) and not man.in_domain(1.5 * x_max, 0.0)
    far = man.X(3.0 * x_max, 0.0)
    edge = man.X(x_max, 0.0)
    assert np.all(np.isfinite(far))
    np.testing.assert_allclose(far[1:], edge[1:], atol=1e-6)  # clamped onto the outermost orbit
    assert far[0] == 3.0 * x_max  # the master coordinate itself is never changed


# ---------------------------------------------------------------- vertical mode
def test_vertical_mode_matches_analytic_dynamics(model):
    """§III-C: x ≡ φ ≡ 0 and z̈ = -g - 2 k_r (z - r0) / m: harmonic, period 2π sqrt(m / 2k_r)."""
    man = compute_eigenmanifold(model, mode="vertical", energy_range=(8.8, 20.0))
    p = model.params
    w = np.sqrt(2 * p.k_r / p.m)
    for o in man.orbits[::6]:
        assert o.period == pytest.approx(2 * np.pi / w, rel=1e-10)
        z0 = o.states[0, 1]
        z_analytic = p.z_eq + (z0 - p.z_eq) * np.cos(w * o.times)
        np.testing.assert_allclose(o.states[:, 1], z_analytic, atol=1e-10)
        assert o.max_abs("x") == 0.0 and o.max_abs("phi") == 0.0
        # energy of the analytic oscillation: m g z_eq + U(z_eq) + ½ (2 k_r) A²
        e_eq = model.energy(model.equilibrium(), np.zeros(3))
        assert o.energy == pytest.approx(e_eq + p.k_r * (z0 - p.z_eq) ** 2, rel=1e-10)


# ---------------------------------------------------------------- rotational mode
def test_rotational_mode_as_far_as_continuation_goes(model):
    man = compute_eigenmanifold(model, mode="rotational", energy_range=(8.8, 20.0), allow_partial=True)
    rep = man.report()
    assert rep["n_orbits"] >= 2
    for o in man.orbits:
        assert o.residual < 1e-9 and o.energy_drift < 1e-9
        # pitch-dominated, with a small coupled x motion (x and φ are both odd under the mirror symmetry)
        assert o.max_abs("phi") > 10 * o.max_abs("x") > 0
    # what we found: the family continues to 20 J but loses stability (a Floquet multiplier leaves
    # the unit circle) — a parametric resonance with the vertical mode, ω_φ ≈ 18.8 vs ω_z ≈ 17.4 rad/s
    assert rep["continuation"]["complete"]
    assert rep["max_floquet_modulus"] > 1.01


# ---------------------------------------------------------------- files and cache
def test_save_load_round_trip(tmp_path, model, swing_manifold):
    path = swing_manifold.save(tmp_path / "swing.npz")
    back = Eigenmanifold.load(path, model)
    assert back.energy_range == swing_manifold.energy_range
    assert len(back.orbits) == len(swing_manifold.orbits)
    np.testing.assert_array_equal(back.orbits[7].states, swing_manifold.orbits[7].states)
    np.testing.assert_allclose(back.X(0.05, 0.3), swing_manifold.X(0.05, 0.3), rtol=1e-12)
    assert back.fit_error == swing_manifold.fit_error
    assert Eigenmanifold.load(path).model.params == model.params  # parameters travel with the file


def test_load_refuses_other_parameters(tmp_path, swing_manifold):
    path = swing_manifold.save(tmp_path / "swing.npz")
    other = ReducedModel(SagittalParams(m=4.3, I_b=0.1, k_alpha=12.0, k_r=650.0, a=0.165, r0=0.21))
    with pytest.raises(ManifoldFileError, match=r"other parameters \(k_alpha: file 10 vs model 12\)"):
        Eigenmanifold.load(path, other)


def test_load_rejects_garbage(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a file")
    with pytest.raises(ManifoldFileError, match="cannot read eigenmanifold file"):
        Eigenmanifold.load(bad)


def test_cache_loads_instead_of_recomputing(tmp_path, model, monkeypatch):
    first = compute_eigenmanifold(model, "swing", (9.0, 12.0), cache_dir=tmp_path)
    assert len(list(tmp_path.glob("swing_*.npz"))) == 1

    def fail(*a, **k):
        raise AssertionError("recomputed instead of loading the cache")

    monkeypatch.setattr(manifold_module, "continue_mode", fail)
    second = compute_eigenmanifold(model, "swing", (9.0, 12.0), cache_dir=tmp_path)
    np.testing.assert_array_equal(second.orbits[3].states, first.orbits[3].states)
    with pytest.raises(AssertionError, match="recomputed"):  # other range: not in the cache
        compute_eigenmanifold(model, "swing", (9.0, 13.0), cache_dir=tmp_path)
    monkeypatch.setattr(manifold_module, "NUMERICS_VERSION", manifold_module.NUMERICS_VERSION + 1)
    with pytest.raises(AssertionError, match="recomputed"):  # a cache written by code of other numerics: not loaded
        compute_eigenmanifold(model, "swing", (9.0, 12.0), cache_dir=tmp_path)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"mode": "wobble"}, "unknown mode 'wobble'"),
        ({"energy_range": (8.0, 20.0)}, "E_eq = 8.17"),
        ({"energy_range": (12.0, 10.0)}, "E_min < E_max"),
        ({"energy_range": (9.0, float("inf"))}, "finite"),
    ],
)
def test_bad_arguments(model, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        compute_eigenmanifold(model, **kwargs, cache=False)


def test_incomplete_continuation_raises_unless_partial(model, monkeypatch):
    real = continuation_module.continue_mode

    def stop_early(*args, **kwargs):
        return real(*args, **kwargs, max_stages=2)

    monkeypatch.setattr(manifold_module, "continue_mode", stop_early)
    with pytest.raises(ConvergenceError, match="stopped at E = .* before E_max = 20.0 J: stage limit 2"):
        compute_eigenmanifold(model, "swing", (8.3, 20.0), cache=False)
    man = compute_eigenmanifold(model, "swing", (8.3, 20.0), cache=False, allow_partial=True)
    assert man.energy_range[1] < 20.0 and not man.continuation["complete"]


def test_point_evaluator_equals_state_inside_and_outside_the_domain(swing_manifold):
    """The 1 kHz path (clamp in math, two small products) equals the batch polynomial to rounding."""
    man = swing_manifold
    rng = np.random.default_rng(3)
    xi = rng.uniform(-1.6, 1.6, 400) * man._xi_scale
    rate = rng.uniform(-1.6, 1.6, 400) * man._rate_scale
    ref = man.state(xi, rate)
    got = np.array([man.state_at(a, b) for a, b in zip(xi, rate)])
    # the compiled evaluation equals the numpy one it replaced
    np.testing.assert_allclose(got, [man._point.reference(a, b) for a, b in zip(xi, rate)], rtol=1e-12, atol=1e-13)
    inside = man.in_domain(xi, rate)
    assert 50 < inside.sum() < 350  # both branches of the clamp are exercised
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    for th in man._bound_th[1:4]:  # exactly on boundary knots (np.interp's end and knot rules)
        u, w = np.cos(th) * 2.0, np.sin(th) * 2.0
        np.testing.assert_allclose(man.state_at(u * man._xi_scale, w * man._rate_scale),
                                   man.state(u * man._xi_scale, w * man._rate_scale), rtol=0, atol=1e-12)
