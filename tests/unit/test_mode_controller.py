"""ModeController, eqs. (16)–(18): zero on the mode, exact wrench, weighted optimality, signs, validation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import null_space

from wbc_modes.control import PAPER_GAINS, ModeController, weighted_distribution
from wbc_modes.errors import EnergyOutOfRangeError, NumericalError, ParameterError


@pytest.fixture(scope="module")
def ctl(model, swing_manifold) -> ModeController:
    return ModeController(model, swing_manifold, 14.0)


def _off_mode_states(n: int = 8, seed: int = 1) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        q = np.array([rng.uniform(-0.1, 0.1), rng.uniform(0.14, 0.2), rng.uniform(-0.1, 0.1)])
        v = rng.normal(scale=[0.8, 0.4, 0.5])
        out.append((q, v))
    return out


def test_u_p_is_exactly_zero_on_the_mode(model, swing_manifold):
    orb = swing_manifold.orbit(14.0)
    for k in (5, 40, 77, 130, 200):
        xi, xi_dot = orb.states[k, 0], orb.states[k, 3]
        q = swing_manifold.X(xi, xi_dot)
        v = swing_manifold.Xdot(xi, xi_dot)
        e_d = float(model.energy(q, v))  # the energy of this point of the (fitted) manifold
        cmd = ModeController(model, swing_manifold, e_d)(q, v)
        assert np.all(cmd.u_p == 0.0) or np.max(np.abs(cmd.u_p)) < 1e-12
        assert np.max(np.abs(cmd.wrench)) < 1e-12


def test_u_p_small_on_the_exact_orbit(model, swing_manifold, ctl):
    """On the exact orbit only the polynomial fit error of X, Ẋ remains: u_p << spring forces."""
    orb = swing_manifold.orbit(14.0)
    for y in orb.states[::20]:
        cmd = ctl(y[:3], y[3:])
        fk = model.spring_forces_p(model.h(y[:3]))
        assert cmd.energy == pytest.approx(14.0, abs=1e-8)
        assert np.linalg.norm(cmd.u_p) < 0.01 * np.linalg.norm(fk)


def test_wrench_is_realised_exactly_and_optimally(model, ctl):
    A = PAPER_GAINS["A"]
    for q, v in _off_mode_states():
        cmd = ctl(q, v)
        H = model.H(q)
        np.testing.assert_allclose(cmd.wrench, cmd.u_st + cmd.u_in, atol=1e-12)
        np.testing.assert_allclose(H.T @ cmd.u_p, cmd.wrench, atol=1e-9 * (1 + np.abs(cmd.wrench).max()))
        J = model.J_xp(model.h(q))
        np.testing.assert_allclose(cmd.grf_u, np.linalg.solve(J.T, cmd.u_p), atol=1e-9)

        def cost(u, J=J):
            F = np.linalg.solve(J.T, u)
            return float(F @ A @ F)

        n = null_space(H.T)[:, 0]  # H^T (u_p + t n) = w for every t
        c0 = cost(cmd.u_p)
        for t in (-1e-3, 1e-3, -0.1, 0.1, -10.0, 10.0):
            assert cost(cmd.u_p + t * n * np.linalg.norm(cmd.u_p)) > c0
        # and the same as an independent least-norm solve in GRF space: min F^T A F s.t. (J H)^T F = w
        G = J @ H
        Ai = np.linalg.inv(A)
        F_opt = Ai @ G @ np.linalg.solve(G.T @ Ai @ G, cmd.wrench)
        np.testing.assert_allclose(J.T @ F_opt, cmd.u_p, atol=1e-8 * (1 + np.abs(cmd.u_p).max()))


def test_controller_prefers_normal_forces(model, ctl):
    """A = diag(1, 1e-3, 1, 1e-3) makes the controller's tangential GRF share small vs an unweighted inverse."""
    ratios_w, ratios_u = [], []
    for q, v in _off_mode_states():
        cmd = ctl(q, v)
        J = model.J_xp(model.h(q))
        u_plain = weighted_distribution(model.H(q), J, cmd.wrench, np.eye(4))
        F_plain = np.linalg.solve(J.T, u_plain)
        ratios_w.append(np.linalg.norm(cmd.grf_u[0::2]))
        ratios_u.append(np.linalg.norm(F_plain[0::2]))
    assert np.all(np.array(ratios_w) <= np.array(ratios_u) + 1e-9)


def test_energy_term_injects_power_of_the_sign_of_the_error(model, swing_manifold):
    orb = swing_manifold.orbit(14.0)
    y = orb.states[30]
    for e_d in (13.0, 15.0):
        cmd = ModeController(model, swing_manifold, e_d)(y[:3], y[3:])
        assert np.sign(y[3:] @ cmd.u_in) == np.sign(e_d - cmd.energy)


def _double_support_run(model, ctl, y0, t_end, printed_sign=False):
    """Eq. (7) with both feet pinned at (∓a, 0) under the controller; ``printed_sign`` flips u_st to the
    paper's printed ``+M_b(K e + D ė)``.  Stops early if the pitch or height leave a sane range."""

    def rhs(_t, y):
        q, v = y[:3], y[3:]
        _, u_st, u_in, *_ = ctl.wrench(q, v)
        w = (-u_st if printed_sign else u_st) + u_in
        u = weighted_distribution(model.H(q), model.J_xp(model.h(q)), w, ctl.A)
        return np.concatenate([v, model.accel_double_support(q, u)])

    def away(_t, y):
        return min(0.3 - abs(y[2]), y[1] - 0.08, 0.3 - abs(y[0]))

    away.terminal = True
    return solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-9, atol=1e-11, dense_output=True,
                     events=away)


def _errors(model, man, ys, e_d):
    out = []
    for y in ys:
        S = man.state(y[0], y[3])
        out.append((np.linalg.norm(y - S), abs(float(model.energy(y[:3], y[3:])) - e_d)))
    return np.array(out)


def test_minus_sign_stabilises_the_mode(model, swing_manifold, ctl):
    """Feet pinned: from off the mode (pitched, wrong energy) the state converges to the 14 J orbit."""
    orb = swing_manifold.orbit(14.0)
    y0 = orb.states[10].copy()
    y0[1] -= 0.01
    y0[2] = 0.05
    y0[5] = 0.3
    sol = _double_support_run(model, ctl, y0, 3.0)
    assert sol.success
    early = _errors(model, swing_manifold, [sol.sol(t) for t in np.linspace(0.0, 0.1, 5)], 14.0).max(axis=0)
    late = _errors(model, swing_manifold, [sol.sol(t) for t in np.linspace(2.5, 3.0, 20)], 14.0).max(axis=0)
    assert late[0] < 0.05 * early[0]
    assert late[1] < 0.02 * early[1] and late[1] < 0.01
    assert max(abs(sol.sol(t)[2]) for t in np.linspace(2.5, 3.0, 20)) < 1e-3


def test_paper_printed_plus_sign_does_not_stabilise(model, swing_manifold, ctl):
    """The printed u_st = +M_b(K e + D ė) pushes the state away from the mode (so the code uses minus)."""
    orb = swing_manifold.orbit(14.0)
    y0 = orb.states[10].copy()
    y0[2] = 0.02
    good = _double_support_run(model, ctl, y0, 1.0)
    bad = _double_support_run(model, ctl, y0, 1.0, printed_sign=True)
    assert good.t[-1] == pytest.approx(1.0)
    e_good = _errors(model, swing_manifold, [good.sol(good.t[-1])], 14.0)[0, 0]
    e_bad = _errors(model, swing_manifold, [bad.sol(bad.t[-1])], 14.0)[0, 0]
    e0 = _errors(model, swing_manifold, [y0], 14.0)[0, 0]
    assert e_good < e0 < e_bad


def test_translation_invariance_with_feet(model, ctl):
    q, v = _off_mode_states(1)[0]
    base = ctl(q, v)
    shift = np.array([1.3, 0.0, 0.0])
    feet = model.default_feet + np.array([1.3, 0.0])
    moved = ctl(q + shift, v, feet)
    np.testing.assert_allclose(moved.u_p, base.u_p, atol=1e-9)
    assert moved.xi == pytest.approx(base.xi)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"K": np.eye(2)}, "K"),
        ({"K": -np.eye(3)}, "K must be positive definite"),
        ({"D": [1.0, float("nan"), 1.0]}, "D must be finite"),
        ({"D": [[1, 2, 0], [0, 1, 0], [0, 0, 1]]}, "D must be symmetric"),
        ({"gamma": 0.0}, "gamma"),
        ({"gamma": float("inf")}, "gamma"),
        ({"A": [1.0, 0.0, 1.0, 1e-3]}, "A must be positive definite"),
    ],
)
def test_gain_validation_names_the_bad_value(model, swing_manifold, kw, match):
    with pytest.raises(ParameterError, match=match):
        ModeController(model, swing_manifold, 14.0, **kw)


def test_energy_target_validation(model, swing_manifold, ctl):
    with pytest.raises(EnergyOutOfRangeError, match="outside"):
        ModeController(model, swing_manifold, 50.0)
    c = ModeController(model, swing_manifold, 12.0, K=10.0, D=[13, 13, 30], gamma=10)
    c.energy_target = 14.0
    assert c.energy_target == 14.0
    with pytest.raises(EnergyOutOfRangeError):
        c.energy_target = 1.0
    np.testing.assert_allclose(c.K, PAPER_GAINS["K"])
    np.testing.assert_allclose(c.D, PAPER_GAINS["D"])


def test_float_path_equals_the_general_path(model, swing_manifold):
    """__call__'s float path (eqs. 16–18 in math, Cholesky and per-leg 2x2 solves) equals the numpy path."""
    fast = ModeController(model, swing_manifold, 14.0)
    general = ModeController(model, swing_manifold, 14.0)
    general._fast = False
    assert fast._fast
    rng = np.random.default_rng(5)
    for q, v in _off_mode_states(200, seed=5):
        feet = np.array([[-0.2, 0.0], [0.2, 0.0]]) + rng.normal(scale=0.03, size=(2, 2))
        for f in (None, feet):
            a, b = fast(q, v, f), general(q, v, f)
            for name in a._fields:
                x, y = np.asarray(getattr(a, name), float), np.asarray(getattr(b, name), float)
                np.testing.assert_allclose(x, y, rtol=0, atol=1e-12 * (1.0 + np.abs(y).max()), err_msg=name)
    e = fast(q, v, feet, energy_target=12.0)
    assert e.energy_target == 12.0 and e.energy == pytest.approx(general(q, v, feet).energy, abs=1e-12)


def test_the_compiled_path_equals_the_general_path_outside_the_domain_too(model, swing_manifold):
    """The compiled float path equals the numpy path within 1e-12 at states beyond the manifold's domain (its
    clamp's branch) as well; a leg of zero length is left to the general path, which names it."""
    fast = ModeController(model, swing_manifold, 14.0)
    general = ModeController(model, swing_manifold, 14.0)
    general._fast = False
    rng = np.random.default_rng(8)
    n_out = 0
    for q, v in _off_mode_states(200, seed=8):
        feet = np.array([[-0.2, 0.0], [0.2, 0.0]]) + rng.normal(scale=0.03, size=(2, 2))
        v = v * rng.uniform(0.5, 3.0)
        n_out += not swing_manifold.in_domain(q[0] - 0.5 * (feet[0, 0] + feet[1, 0]), v[0])
        a, b = fast._call_floats(q, v, feet, None), general(q, v, feet)
        for name in a._fields:
            x, y = np.asarray(getattr(a, name), float), np.asarray(getattr(b, name), float)
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-12 * (1.0 + np.abs(y).max()), err_msg=name)
    assert n_out > 10
    hip = [[-model.params.a, 0.3], [model.params.a + 0.1, 0.0]]  # the hind foot exactly at its hip
    assert fast._call_floats([0.0, 0.3, 0.0], [0.1, 0.0, 0.0], hip, None) is None
    with pytest.raises(NumericalError), np.errstate(invalid="ignore", divide="ignore"):
        fast([0.0, 0.3, 0.0], [0.1, 0.0, 0.0], hip)
    # a non-finite state (the kernel's own check) is left to the general path too
    feet = [[-0.2, 0.0], [0.2, 0.0]]
    for bad in ([float("nan"), 0.3, 0.0], [0.0, float("inf"), 0.0]):
        assert fast._call_floats(bad, [0.1, 0.0, 0.0], feet, None) is None
    assert fast._call_floats([0.0, 0.3, 0.0], [0.1, float("nan"), 0.0], feet, None) is None
    assert fast._call_floats([0.0, 0.3, 0.0], [0.1, 0.0, 0.0], [[-0.2, float("nan")], [0.2, 0.0]], None) is None


def test_coupled_A_takes_the_general_path_and_stays_optimal(model, swing_manifold):
    A = np.diag([1.0, 1e-3, 1.0, 1e-3])
    A[0, 2] = A[2, 0] = 0.1  # couples the legs: no per-leg blocks
    c = ModeController(model, swing_manifold, 14.0, A=A)
    assert not c.closed_form
    q, v = _off_mode_states(1)[0]
    cmd = c(q, v)
    np.testing.assert_allclose(cmd.u_p, weighted_distribution(model.H(q), model.J_xp(model.h(q)), cmd.wrench, A),
                               atol=1e-10)
    np.testing.assert_allclose(cmd.p, model.h(q), atol=1e-15)


def test_set_damping_equals_a_controller_built_with_that_gain(model, swing_manifold):
    """set_damping (the per-energy pitch damping) changes both paths exactly like constructing with D."""
    D = np.diag([13.0, 13.0, 55.0])
    changed = ModeController(model, swing_manifold, 14.0)
    changed.set_damping(D)
    built = ModeController(model, swing_manifold, 14.0, D=D)
    for fast in (True, False):
        changed._fast = built._fast = fast
        for q, v in _off_mode_states(20, seed=7):
            a, b = changed(q, v), built(q, v)
            np.testing.assert_array_equal(a.wrench, b.wrench)
    with pytest.raises(ParameterError, match="D"):
        changed.set_damping(np.diag([13.0, 13.0, -1.0]))
