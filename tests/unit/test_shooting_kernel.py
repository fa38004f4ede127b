"""The compiled shooting integrator (wbc_modes.modes._shooting_kernel) against independent references: its
right-hand side against ReducedModel.spring_gradient_and_stiffness, its fixed-step DOP853 against the
vectorised numpy loop it replaced and against scipy's adaptive DOP853, its sensitivities against finite
differences."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wbc_modes.modes import _shooting_kernel as kernel
from wbc_modes.modes._shooting_kernel import _deriv
from wbc_modes.modes.shooting import _tableau, integrate
from wbc_modes.params import SagittalParams
from wbc_modes.reduced.model import ReducedModel


@pytest.fixture(scope="module")
def model():
    return ReducedModel(SagittalParams.paper())


def _states(model, n, rng):
    q = model.equilibrium() + rng.uniform([-0.04, -0.02, -0.15], [0.04, 0.02, 0.15], size=(n, 3))
    return q


def test_right_hand_side_matches_the_model(model):
    rng = np.random.default_rng(0)
    q = _states(model, 50, rng)
    Y = np.concatenate([q[:, :, None], rng.normal(size=(50, 3, 3))], axis=2)
    got = kernel.deriv(model, Y)
    grad, K = model.spring_gradient_and_stiffness(q)
    minv = np.diag(model.M_b_inv)
    np.testing.assert_allclose(got[:, :, 0], -(model.gravity_force + grad) * minv, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(got[:, :, 1:], -minv[None, :, None] * (K @ Y[:, :, 1:]), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(got, _deriv(model, Y), rtol=1e-12, atol=1e-9)


def test_a_degenerate_state_gives_non_finite_numbers_not_an_exception(model):
    """A Newton step may land anywhere: the hind hip on its foot (r = 0) divides by zero, which gives inf /
    nan as in numpy (the shooting marks the orbit lost) instead of raising inside the compiled loop."""
    (fx, fz), a = model.default_feet[0], model.params.a
    Y = np.zeros((1, 3, 2))
    Y[0, :, 0] = (fx + a, fz, 0.0)  # the hind hip (at x - a) on its foot
    assert not np.all(np.isfinite(kernel.deriv(model, Y)))
    Y[0, :, 0] = np.nan
    assert np.all(np.isnan(kernel.deriv(model, Y)))


def test_the_planners_right_hand_side_matches_the_model(model):
    f = kernel.double_support_rhs(model)
    rng = np.random.default_rng(2)
    for q in _states(model, 20, rng):
        y = np.concatenate([q, rng.normal(size=3)])
        np.testing.assert_allclose(f(0.0, y), np.concatenate([y[3:], model.accel_double_support(q)]),
                                   rtol=1e-13, atol=1e-12)


def test_integration_matches_the_numpy_loop_and_records(model):
    rng = np.random.default_rng(1)
    q = _states(model, 6, rng)
    Y0 = np.concatenate([q[:, :, None], np.broadcast_to(np.eye(3), (6, 3, 3))], axis=2)
    V0 = np.zeros_like(Y0)
    t = rng.uniform(0.05, 0.2, size=6)
    Y, V, Ys, Vs = integrate(model, Y0, V0, t, 120, record=True)
    Yr, Vr, Ysr, _ = kernel.integrate_numpy(model, Y0, V0, t, 120, *_tableau()[:2], record=True)
    np.testing.assert_allclose(Y, Yr, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(V, Vr, rtol=1e-12, atol=1e-11)
    np.testing.assert_allclose(Ys, Ysr, rtol=1e-12, atol=1e-12)
    assert Ys.shape == Vs.shape == (121, 6, 3)
    np.testing.assert_array_equal(Ys[0], q)
    np.testing.assert_array_equal(Ys[-1], Y[:, :, 0])
    np.testing.assert_array_equal(Vs[-1], V[:, :, 0])
    assert integrate(model, Y0, V0, t, 10)[2] is None


def test_integration_matches_scipy_and_finite_differences(model):
    q0 = model.equilibrium() + np.array([0.03, 0.01, 0.05])
    T = 0.15
    Y0 = np.concatenate([q0[None, :, None], np.eye(3)[None]], axis=2)
    Y, V, _, _ = integrate(model, Y0, np.zeros_like(Y0), np.array([T]), 400)

    def f(_t, y):
        return np.concatenate([y[3:], model.accel_double_support(y[:3])])

    y0 = np.concatenate([q0, np.zeros(3)])
    ref = solve_ivp(f, (0.0, T), y0, method="DOP853", rtol=1e-13, atol=1e-14).y[:, -1]
    np.testing.assert_allclose(Y[0, :, 0], ref[:3], atol=1e-11)
    np.testing.assert_allclose(V[0, :, 0], ref[3:], atol=1e-10)
    eps = 1e-6  # ∂q(T)/∂q0 by central differences of the kernel's own state
    for j in range(3):
        d = np.zeros(3)
        d[j] = eps
        Yp = integrate(model, (q0 + d)[None, :, None], np.zeros((1, 3, 1)), np.array([T]), 400)[0][0, :, 0]
        Ym = integrate(model, (q0 - d)[None, :, None], np.zeros((1, 3, 1)), np.array([T]), 400)[0][0, :, 0]
        np.testing.assert_allclose(Y[0, :, 1 + j], (Yp - Ym) / (2 * eps), atol=1e-6)


def test_a_model_with_other_springs_is_integrated_on_its_own_methods(model):
    """The kernel hard-codes eq. (10): a subclass that changes the springs must not be integrated with it."""

    class Stiffer(ReducedModel):
        def spring_gradient_and_stiffness(self, x_b, feet=None):
            g, K = super().spring_gradient_and_stiffness(x_b, feet)
            return 2.0 * g, 2.0 * K

        def accel_double_support(self, x_b, u_p=None, feet=None):
            return (-self.gravity_force - 2.0 * self.spring_gradient(x_b, feet)) @ self.M_b_inv

    other = Stiffer(SagittalParams.paper())
    assert kernel.compiled_for(model) and not kernel.compiled_for(other)
    q0 = other.equilibrium() + np.array([0.01, 0.0, 0.0])
    Y0 = q0[None, :, None]
    got = integrate(other, Y0, np.zeros_like(Y0), np.array([0.05]), 100)[0]
    ref = kernel.integrate_numpy(other, Y0, np.zeros_like(Y0), np.array([0.05]), 100, *_tableau()[:2])[0]
    np.testing.assert_array_equal(got, ref)
    assert not np.allclose(got, integrate(model, Y0, np.zeros_like(Y0), np.array([0.05]), 100)[0])
    y = np.concatenate([q0, np.zeros(3)])
    np.testing.assert_allclose(kernel.double_support_rhs(other)(0.0, y)[3:], other.accel_double_support(q0))


def test_the_compiled_stance_rk4_equals_the_numpy_one(model):
    """The swing design's stance integration (eq. 7, RK4 over a planned stance: control/swing/path.py) compiled
    is the numpy right-hand side's to rounding (1e-12), ≈ 200× faster: a new energy no longer stalls the
    loop by ≈ 0.1 s at the touch-down that applies it."""
    from unittest import mock

    from wbc_modes.modes import _shooting_kernel as kernel

    y0 = np.array([0.0, 0.165, 0.01, 0.9, -0.3, 0.1])
    xs, acc = kernel.rk4_double_support(model, y0, 1e-3, 150)
    with mock.patch.object(kernel, "compiled_for", return_value=False):
        xs_np, acc_np = kernel.rk4_double_support(model, y0, 1e-3, 150)
    np.testing.assert_allclose(xs, xs_np, rtol=0, atol=1e-12)
    np.testing.assert_allclose(acc, acc_np, rtol=0, atol=1e-12)
    assert np.max(np.abs(xs[-1] - y0)) > 1e-2  # it moved
