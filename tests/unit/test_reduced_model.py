"""ReducedModel against independent references: finite differences, energy conservation, symmetry."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wbc_modes import ParameterError, ReducedModel, SagittalParams

RNG = np.random.default_rng(7)
STATES = [np.array([0.05, 0.17, 0.1]), np.array([-0.08, 0.2, -0.3]), np.array([0.0, 0.16, 0.0])]
FEET = [None, np.array([[-0.2, 0.01], [0.13, -0.02]])]


def fd(f, q, eps=1e-6):
    return np.stack([(f(q + eps * e) - f(q - eps * e)) / (2 * eps) for e in np.eye(len(q))], axis=-1)


def test_equilibrium_matches_paper(model):
    q = model.equilibrium()
    np.testing.assert_allclose(q, [0.0, 0.1776, 0.0], atol=5e-5)
    assert np.abs(model.accel_double_support(q)).max() < 1e-12
    F = model.grf(q)
    assert F[1] + F[3] == pytest.approx(model.params.m * model.params.g, rel=1e-12)


def test_h_matches_eq5_closed_form(model):
    x, z, phi = 0.03, 0.17, 0.2
    a = model.params.a
    sxh, szh = x + a * (1 - np.cos(phi)), z - a * np.sin(phi)
    sxf, szf = x - a * (1 - np.cos(phi)), z + a * np.sin(phi)
    expected = [-np.arctan(sxh / szh), np.hypot(sxh, szh), -np.arctan(sxf / szf), np.hypot(sxf, szf)]
    np.testing.assert_allclose(model.h([x, z, phi]), expected, rtol=1e-14)


@pytest.mark.parametrize("q", STATES)
@pytest.mark.parametrize("feet", FEET)
def test_H_against_finite_differences(model, q, feet):
    np.testing.assert_allclose(model.H(q, feet), fd(lambda s: model.h(s, feet), q), atol=1e-8)


@pytest.mark.parametrize("q", STATES)
@pytest.mark.parametrize("feet", FEET)
def test_spring_gradient_and_hessian_against_finite_differences(model, q, feet):
    grad, K = model.spring_gradient_and_stiffness(q, feet)
    np.testing.assert_allclose(grad, fd(lambda s: model.potential(s, feet)[..., None], q)[0], atol=1e-7)
    np.testing.assert_allclose(K, fd(lambda s: model.spring_gradient(s, feet), q), atol=1e-6)
    np.testing.assert_allclose(K, K.T, atol=1e-12)


@pytest.mark.parametrize("p", [np.array([0.1, 0.18, -0.2, 0.2]), np.array([-0.3, 0.15, 0.25, 0.22])])
def test_J_xp_against_finite_differences(model, p):
    def s_of_p(pp):  # hip relative to foot, s = (-r sin α, r cos α) per leg
        return np.array([-pp[1] * np.sin(pp[0]), pp[1] * np.cos(pp[0]), -pp[3] * np.sin(pp[2]), pp[3] * np.cos(pp[2])])

    np.testing.assert_allclose(model.J_xp(p), fd(s_of_p, p), atol=1e-8)


@pytest.mark.parametrize("q", STATES)
def test_spring_force_is_H_transpose_f_k(model, q):
    """Eq. (7)/(8): the trunk's spring wrench is H^T f_k with f_k = -∂U/∂p."""
    f_k = model.spring_forces_p(model.h(q))
    np.testing.assert_allclose(model.spring_force_xb(q), model.H(q).T @ f_k, atol=1e-10)
    pp = model.h(q)
    np.testing.assert_allclose(f_k, -fd(lambda p: model.potential_p(p)[..., None], pp)[0], atol=1e-7)


@pytest.mark.parametrize("q", STATES)
def test_eq11_pitch_torque_is_the_pitch_row(model, q):
    assert model.spring_pitch_torque(q) == pytest.approx(model.spring_force_xb(q)[2], abs=1e-12)


def test_pitch_torque_vanishes_for_level_trunk(model):
    """§III-B: for φ = 0 (and the feet at ±a) the springs produce no pitch torque."""
    qs = np.column_stack([RNG.uniform(-0.15, 0.15, 50), RNG.uniform(0.12, 0.24, 50), np.zeros(50)])
    assert np.abs(model.spring_pitch_torque(qs)).max() < 1e-12


def test_grf_balances_trunk_force(model):
    """Massless legs: the sum of the GRFs equals the generalised force on the trunk's translation."""
    q = np.array([0.04, 0.17, 0.05])
    u_p = np.array([0.3, -2.0, 0.1, 1.5])
    F = model.grf(q, u_p)
    wrench = model.H(q).T @ (model.spring_forces_p(model.h(q)) + u_p)
    np.testing.assert_allclose([F[0] + F[2], F[1] + F[3]], wrench[:2], atol=1e-10)


def test_linear_modes(model):
    lin = model.linearize()
    assert lin.names == ("swing", "vertical", "rotational")
    np.testing.assert_allclose(lin.eigenvectors, np.eye(3), atol=1e-12)
    p = model.params
    np.testing.assert_allclose(
        lin.frequencies ** 2,
        [p.stiffness_xx / p.m, 2 * p.k_r / p.m, 2 * p.k_r * p.a**2 / p.I_b],
        rtol=1e-6,
    )
    K_fd = fd(lambda s: model.spring_gradient(s), model.equilibrium())
    np.testing.assert_allclose(lin.stiffness, K_fd, atol=1e-6)


def _passive(model, y0, t_end, feet=None):
    def f(t, y):
        return np.concatenate([y[3:], model.accel_double_support(y[:3], feet=feet)])

    return solve_ivp(f, (0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)


@pytest.mark.parametrize("feet", FEET)
def test_passive_double_support_conserves_energy(model, feet):
    y0 = np.array([0.05, 0.19, 0.08, 0.4, -0.3, 0.5])
    sol = _passive(model, y0, 2.0, feet)
    E = model.energy(sol.y[:3].T, sol.y[3:].T, feet)
    assert np.abs(E - E[0]).max() / E[0] < 1e-10


def test_pitch_decoupling_phi_stays_zero(model):
    """§III-B: φ(0) = φ̇(0) = 0 ⇒ φ ≡ 0 for arbitrary x, z, ẋ, ż (eq. 12)."""
    y0 = np.array([0.1, 0.15, 0.0, -0.7, 0.4, 0.0])
    sol = _passive(model, y0, 3.0)
    assert np.abs(sol.y[2]).max() < 1e-13 and np.abs(sol.y[5]).max() < 1e-12
    assert np.ptp(sol.y[0]) > 0.1  # the trunk really swung


def test_flight_dynamics(model):
    np.testing.assert_allclose(model.accel_flight(), [0.0, -model.params.g, 0.0])


def test_bad_shapes_rejected(model):
    with pytest.raises(ParameterError, match=r"x_b must have shape"):
        model.h([0.0, 0.2])
    with pytest.raises(ParameterError, match=r"feet must be"):
        model.h([0.0, 0.2, 0.0], feet=[0.0, 0.0])
    with pytest.raises(ParameterError, match=r"p must have shape"):
        model.J_xp([0.1, 0.2])


def test_batch_broadcasting(model):
    qs = np.array(STATES)
    np.testing.assert_allclose(model.H(qs)[1], model.H(qs[1]))
    np.testing.assert_allclose(model.accel_double_support(qs)[2], model.accel_double_support(qs[2]))


def test_other_parameters():
    m = ReducedModel(SagittalParams(m=3.0, I_b=0.05, k_alpha=8.0, k_r=500.0, a=0.15, r0=0.2))
    assert m.equilibrium()[1] == pytest.approx(0.2 - 3.0 * 9.81 / 1000.0)


def test_float_leg_terms_equal_h_and_H(model):
    """The controller's float path (one trigonometry for eqs. 5 and 6) equals h and H on random states."""
    rng = np.random.default_rng(11)
    for _ in range(200):
        q = np.array([rng.uniform(-0.15, 0.15), rng.uniform(0.1, 0.24), rng.uniform(-0.5, 0.5)])
        feet = np.array([[-0.2, 0.0], [0.2, 0.0]]) + rng.normal(scale=0.04, size=(2, 2))
        p, H = model.leg_terms(*q.tolist(), tuple(feet.ravel().tolist()))
        np.testing.assert_allclose(p, model.h(q, feet), rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.reshape(H, (4, 3)), model.H(q, feet), rtol=0, atol=1e-12)
    with pytest.raises(ZeroDivisionError):  # a hip exactly at its foot: the caller takes the numpy path
        model.leg_terms(0.0, 0.0, 0.0, (-model.params.a, 0.0, 1.0, 0.0))
