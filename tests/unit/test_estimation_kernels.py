"""The compiled estimator maths (:mod:`wbc_modes.control.estimation._kernels`) against the numpy they replaced."""

from __future__ import annotations

import numpy as np
import pytest

from wbc_modes.control.estimation._kernels import (
    delay_sums,
    delay_sums_reference,
    spring_fit,
    spring_fit_reference,
    spring_residual,
    spring_residual_reference,
    spring_update,
)


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("stance", [True, False])
def test_spring_residual_equals_numpy(seed: int, stance: bool) -> None:
    rng = np.random.default_rng(seed)
    n, nv, k = 8, 11, 3
    m_rows, rest = rng.normal(size=(n, nv)), rng.normal(size=n)
    v, v0, dt = rng.normal(size=nv), rng.normal(size=nv), 1e-3
    jt = rng.normal(size=(n, n)) if stance else None
    forces, p, x = rng.normal(size=(4, 2)) * 30, rng.normal(size=(n, k)), rng.normal(size=k) * 0.1
    y = np.full(n, np.nan)
    spring_residual(m_rows, v, v0, dt, rest, np.zeros((0, 0)) if jt is None else jt, jt is not None,
                    forces.ravel(), p, x, y)
    ref = spring_residual_reference(m_rows, v, v0, dt, rest, jt, forces, p, x)
    assert np.allclose(y, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("k", [1, 2, 3])
@pytest.mark.parametrize("every", [True, False])
def test_spring_fit_equals_numpy(seed: int, k: int, every: bool) -> None:
    rng = np.random.default_rng(seed)
    n = 8
    y, p = rng.normal(size=n), rng.normal(size=(n, k))
    w = np.ones(n) if every else np.repeat(rng.integers(0, 2, size=n // 2), 2).astype(float)
    A = rng.normal(size=(k + 2, k))
    R0, z0 = A.T @ A, rng.normal(size=k)
    R, z, x = R0.copy(), z0.copy(), np.zeros(k)
    lo, hi = -0.05, 0.05  # tight enough that some entries are clipped
    assert spring_fit(y, p, w, every, 0.999, R, z, 1.0, lo, hi, x)
    R_ref, z_ref, x_ref = spring_fit_reference(y, p, w, 0.999, R0, z0, 1.0, lo, hi)
    assert np.allclose(R, R_ref, rtol=1e-12, atol=1e-12)
    assert np.allclose(z, z_ref, rtol=1e-12, atol=1e-12)
    assert np.allclose(x, x_ref, rtol=1e-12, atol=1e-12)
    assert np.array_equal(R, R.T)


def test_spring_fit_refuses_a_non_finite_residual_and_changes_nothing() -> None:
    y, p, w = np.array([1.0, np.nan, 0.0, 0.0]), np.ones((4, 2)), np.ones(4)
    R, z, x = np.eye(2), np.ones(2), np.full(2, 7.0)
    assert not spring_fit(y, p, w, True, 0.5, R, z, 1.0, -1.0, 1.0, x)
    assert np.array_equal(R, np.eye(2)) and np.array_equal(z, np.ones(2)) and np.array_equal(x, np.full(2, 7.0))
    # as the numpy it replaced (y W, NaN * 0 = NaN): a NaN on a row the weights drop refuses the tick too
    assert not spring_fit(y, p, np.array([1.0, 0.0, 1.0, 1.0]), False, 0.5, R, z, 1.0, -1.0, 1.0, x)
    assert np.array_equal(R, np.eye(2))


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("cols", [(0, 1, 2), (0, 2), (1,)])
def test_the_fused_spring_update_equals_its_parts(seed: int, cols: tuple[int, ...]) -> None:
    """One call of :func:`spring_update` = the rows' weights + :func:`spring_residual_reference` +
    :func:`spring_fit_reference` + the estimate they give, bit for bit against the compiled parts."""
    rng = np.random.default_rng(seed)
    n, nv, k = 8, 11, len(cols)
    m_rows, rest, v, v0 = rng.normal(size=(n, nv)), rng.normal(size=n), rng.normal(size=nv), rng.normal(size=nv)
    stance = seed % 2 == 0
    jt = rng.normal(size=(n, n)) if stance else np.zeros((0, 0))
    forces = np.abs(rng.normal(size=(4, 2))) * 30.0
    forces[rng.integers(0, 4), 1] = 0.5  # one foot unloaded, whatever its phase
    feet = np.array([0, 3] if stance else [], dtype=np.int64)
    loaded = 5.0
    p = rng.normal(size=(n, k))
    theta = np.array([2.0, 650.0, 160.0])
    x = np.zeros(3)
    x[list(cols)] = rng.normal(size=k) * 0.05
    x_sel = x[list(cols)].copy()
    A = rng.normal(size=(k + 2, k))
    R, z = A.T @ A, rng.normal(size=k)
    # the parts, as SpringEstimator.update combined them before
    use = [f <= loaded for f in forces[:, 1]]
    for i in feet:
        use[i] = not use[i]
    w_ref = np.repeat(np.array(use, dtype=float), 2)
    y_ref = np.zeros(n)
    spring_residual(m_rows, v, v0, 1e-3, rest, jt, stance, forces.ravel(), p, x_sel, y_ref)
    R_ref, z_ref, x_fit_ref = R.copy(), z.copy(), np.zeros(k)
    assert spring_fit(y_ref, p, w_ref, all(use), 0.999, R_ref, z_ref, 1.0, -0.5, 0.5, x_fit_ref)
    x_ref = x.copy()
    x_ref[list(cols)] = x_fit_ref
    # the fused call
    offset, theta_est, y, w, x_fit = np.zeros(3), np.zeros(3), np.zeros(n), np.zeros(n), np.zeros(k)
    assert spring_update(m_rows, v, v0, 1e-3, rest, jt, stance, forces.ravel(), feet, loaded, p,
                         np.array(cols, dtype=np.int64), theta, 0.999, R, z, 1.0, -0.5, 0.5, x, offset, theta_est,
                         x_sel, y, w, x_fit)
    assert np.array_equal(w, w_ref) and np.array_equal(y, y_ref)
    assert np.array_equal(R, R_ref) and np.array_equal(z, z_ref) and np.array_equal(x, x_ref)
    assert np.array_equal(x_sel, x_ref[list(cols)])
    assert np.array_equal(offset, theta * x_ref) and np.array_equal(theta_est, theta + theta * x_ref)
    # a non-finite residual: no estimate changes
    before = (x.copy(), offset.copy(), R.copy())
    v_bad = v.copy()
    v_bad[0] = np.nan
    assert not spring_update(m_rows, v_bad, v0, 1e-3, rest, jt, stance, forces.ravel(), feet, loaded, p,
                             np.array(cols, dtype=np.int64), theta, 0.999, R, z, 1.0, -0.5, 0.5, x, offset,
                             theta_est, x_sel, y, w, x_fit)
    assert np.array_equal(x, before[0]) and np.array_equal(offset, before[1]) and np.array_equal(R, before[2])


@pytest.mark.parametrize("seed", range(5))
def test_delay_sums_equal_numpy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    cmd, res = rng.normal(size=(5, 8)), rng.normal(size=8)
    w = np.repeat(rng.integers(0, 2, size=4), 2).astype(float)
    S0 = np.abs(rng.normal(size=5))
    S = S0.copy()
    assert delay_sums(cmd, res, w, 0.99, S)
    assert np.allclose(S, delay_sums_reference(cmd, res, w, 0.99, S0), rtol=1e-12, atol=1e-12)
    res[0] = np.inf
    w[0] = 1.0
    S1 = S.copy()
    assert not delay_sums(cmd, res, w, 0.99, S)
    assert np.array_equal(S, S1)


def test_the_delay_decision_equals_pythons_min_on_every_case():
    """The compiled decision against Python's ``min`` (the code it replaced): random sums, ties (the first least
    wins), a runner-up at exactly the contrast, zeros and NaN; and the history shift against numpy's."""
    from wbc_modes.control.estimation._kernels import delay_decision, delay_decision_reference, shift_in

    rng = np.random.default_rng(0)
    cases = [list(np.abs(rng.normal(size=5)) * 10.0 ** rng.integers(-3, 3, size=5)) for _ in range(300)]
    cases += [[1.0, 1.0, 5.0, 6.0, 7.0], [2.0, 1.0, 4.0, 4.0, 9.0], [0.0, 0.0, 1.0, 1.0, 1.0],
              [1.0, 0.0, 3.0, 3.0, 3.0], [float("nan"), 1.0, 5.0, 6.0, 7.0], [1.0, float("nan"), 5.0, 6.0, 0.1],
              [0.25, 1.0, 1.0, 2.0, 3.0], [0.0, 5.0, 5.0, 5.0, 5.0]]
    found = set()
    for S in cases:
        got = delay_decision(np.array(S), 4.0)
        assert got == delay_decision_reference(S, 4.0), S
        found.add(got >= 0)
    assert found == {True, False}  # both outcomes exercised
    assert delay_decision(np.array([3.0]), 4.0) == -1
    h = rng.normal(size=(5, 8))
    ref = np.concatenate([[np.arange(8.0)], h[:-1]])
    shift_in(h, np.arange(8.0))
    assert np.array_equal(h, ref)


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("feet", [(), (0, 3), (1,), (0, 1, 2, 3)])
@pytest.mark.parametrize("rho", [0.0, 0.02])
def test_spring_record_equals_numpy(seed: int, feet: tuple[int, ...], rho: float) -> None:
    from wbc_modes.control.estimation._kernels import spring_record, spring_record_reference

    rng = np.random.default_rng(seed)
    n, nv = 8, 11
    v, M, h, tau = rng.normal(size=nv), rng.normal(size=(nv, nv)), rng.normal(size=nv), rng.normal(size=n)
    J = rng.normal(size=(2 * len(feet), nv)) if feet else None
    J_wy = rng.normal(size=(len(feet), nv)) if feet else None
    grad, cols, scale = rng.normal(size=(n, 3)), [0, 2], np.array([2.0, 40.0])
    bufs = (np.full(nv, np.nan), np.full((n, nv), np.nan), np.full(n, np.nan), np.full((n, n), np.nan),
            np.full((n, 2), np.nan))
    spring_record(v, M, h, tau, np.zeros((0, 0)) if J is None else J, np.array(feet, dtype=np.int64),
                  np.zeros((0, 0)) if J_wy is None else J_wy, rho, grad, np.array(cols), scale, *bufs)
    v0, m_rows, rest, jt, p = spring_record_reference(v, M, h, tau, J, list(feet), J_wy, rho, grad, cols, scale)
    for got, ref in zip(bufs, (v0, m_rows, rest, np.zeros((n, n)) if jt is None else jt, p)):
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-14)
