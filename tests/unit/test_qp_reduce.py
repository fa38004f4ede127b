"""The reduced torque QP (wbc_modes.control.qp.reduce, ``TorqueQP(reduce=True)``): exact elimination of the
equalities, same solutions as the full solve on recorded closed-loop QPs, user equalities, failure paths, and
the recorded-problem files (tests/fixtures/qp_recorded_{trot,pronk}.npz: every 8th stance QP of a 2 s run at
14 J, written by ``bench/bench_qp.py --record``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wbc_modes.control.qp import (
    EqualityConstraint,
    QPInputs,
    QPSettings,
    TorqueQP,
    TorqueQPProblem,
    default_stack,
    replay,
)
from wbc_modes.control.qp.record import load_problems, record_problems, save_problems
from wbc_modes.control.qp.reduce import EqualityElimination, elimination_kind
from wbc_modes.errors import ParameterError, QPError

FIX = Path(__file__).resolve().parents[1] / "fixtures"
GAITS = ("trot", "pronk")
M_B = np.diag([4.3, 4.3, 0.1])


def recorded(gait: str) -> list[TorqueQPProblem]:
    return load_problems(FIX / f"qp_recorded_{gait}.npz")[0]


def solve_all(problems, **kw):
    solver = TorqueQP(**kw)
    sols = [solver.solve(p) for p in problems]
    return solver, sols, np.array([np.concatenate([s.qdd, s.lam, s.tau]) for s in sols])


def generic_inputs(seed: int = 0) -> QPInputs:
    """A random planar "quadruped": 11 dofs, two stance feet (legs on joints 3-4 and 9-10)."""
    rng = np.random.default_rng(seed)
    L = rng.normal(size=(11, 11)) * 0.02
    M = L @ L.T + np.diag([4.3, 4.3, 0.1] + [3e-3] * 8)
    J = np.zeros((4, 11))
    fk = np.zeros(11)
    for i, cols in enumerate([(3, 4), (9, 10)]):
        J[2 * i:2 * i + 2, 0:2] = np.eye(2)
        J[2 * i:2 * i + 2, 2] = rng.normal(size=2) * 0.2
        B = np.array([[0.2, 0.1], [0.05, 0.15]]) + 0.03 * rng.normal(size=(2, 2))
        J[2 * i:2 * i + 2, list(cols)] = B
        fk[list(cols)] = -B.T @ np.array([0.0, 21.0])
    h = 0.1 * rng.normal(size=11)
    h[1] += 4.3 * 9.81
    return QPInputs(M, h, J, 0.1 * rng.normal(size=4), fk, np.array([3, 4, 9, 10]), np.array([3.0, 5.0, 0.2]),
                    np.full(4, 5.0), key=("HR", "FL"))


class FixedTorque(EqualityConstraint):
    """A user equality: ``τ_k = value`` [N m] (1 row)."""

    def __init__(self, k: int, value: float, name: str = "fixed_torque") -> None:
        super().__init__(name)
        self.k, self.value = k, value

    def n_rows(self, layout):
        return 1

    def rows(self, layout, inputs):
        A = np.zeros((1, layout.n))
        A[0, layout.tau()[self.k]] = 1.0
        return A, np.array([self.value])


# ---------------------------------------------------------------------------------------------- elimination
@pytest.mark.parametrize("gait", GAITS)
def test_elimination_spans_the_equalities_exactly(gait):
    """A x0 = b and A T = 0 up to rounding: any reduced y gives a dynamically consistent x (eq. 1)."""
    p = recorded(gait)[5]
    el = EqualityElimination(p)
    assert el.kind == "torques" and el.n_y == p.n_a == p.n - p.n_eq
    assert el.reduce(p)
    x0, T = el.E[:, -1], el.E[:, :-1]
    scale = np.max(np.abs(p.A)) * max(1.0, np.max(np.abs(x0)))
    assert np.max(np.abs(p.A @ x0 - p.b)) <= 1e-12 * scale
    assert np.max(np.abs(p.A @ T)) <= 1e-12 * np.max(np.abs(p.A)) * np.max(np.abs(T))
    # y = -τ: the basis' torque rows are -I, x0 is the passive motion (τ = 0)
    np.testing.assert_array_equal(T[p.layout.sl_tau], -np.eye(p.n_a))
    np.testing.assert_allclose(x0[p.layout.sl_qdd], p.qdd_passive, rtol=0, atol=1e-9 * max(1.0, np.max(np.abs(x0))))
    np.testing.assert_allclose(x0[p.layout.sl_lam], p.lam_passive, rtol=0, atol=1e-9 * max(1.0, np.max(np.abs(x0))))
    # the reduced QP is the full one restricted to x = x0 + T y
    y = np.random.default_rng(0).normal(size=el.n_y)
    x = el.expand(y)
    assert p.cost(x) - p.cost(x0) == pytest.approx(0.5 * y @ el.H @ y + el.g @ y, rel=1e-10)
    np.testing.assert_allclose(el.C @ y - el.l, p.C @ x - p.l, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("gait", GAITS)
def test_the_compiled_elimination_equals_the_numpy_maths(gait):
    """The compiled ``"torques"`` elimination against the same maths in numpy / scipy (an LU solve of
    ``A_w [W | w0] = [A_τ | b]`` and the products of the reduced QP), within 1e-12 relative, on every recorded QP."""
    import scipy.linalg

    for p in recorded(gait)[::4]:
        el = EqualityElimination(p)
        assert el.reduce(p)
        n_eq, n_y = p.n_eq, el.n_y
        sol = scipy.linalg.solve(p.A[:, :n_eq], np.column_stack([p.A[:, n_eq:], p.b]))
        E = np.zeros((p.n, n_y + 1))
        E[:n_eq] = sol
        E[n_eq:, :n_y] = -np.eye(n_y)
        HE = p.H @ E
        HE[:, -1] += p.g
        G, CE = E.T @ HE, p.C @ E
        for got, ref in ((el.E, E), (el.H, G[:n_y, :n_y]), (el.g, G[:n_y, -1]), (el.C, CE[:, :n_y]),
                         (el.l, p.l - CE[:, -1]), (el.u, p.u - CE[:, -1])):
            fin = np.isfinite(ref)
            assert np.array_equal(fin, np.isfinite(got))
            assert np.max(np.abs(got[fin] - ref[fin]), initial=0.0) <= 1e-12 * max(1.0, np.max(np.abs(ref[fin])))


def test_the_stacks_passive_solve_is_the_elimination_the_solver_takes():
    """The default stack factorises eq. (1)'s KKT matrix once a tick: its passive solution is the elimination's w0
    (against LAPACK's solve of the KKT system, 1e-12 relative), the problem carries ``[W | w0]``, and the solver's
    reduction from it equals its own elimination of the same problem (1e-12); a copy keeps the basis, a saved
    problem does not (it is derived), and a stack with a user equality leaves it ``None``."""
    import scipy.linalg

    for seed in range(5):
        inp = generic_inputs(seed)
        stack = default_stack(M_B, fz_min=0.5)
        p = stack.build(inp)
        assert p.kkt_basis is not None and p.kkt_basis.shape == (p.n_eq, p.n_a + 1)
        n_eq = p.n_eq
        kkt = np.block([[inp.M, -inp.J.T], [inp.J, np.zeros((4, 4))]])
        ref = scipy.linalg.solve(kkt, np.concatenate([inp.f_known - inp.h, -inp.Jdot_v]))
        got = np.concatenate([p.qdd_passive, p.lam_passive])
        assert np.max(np.abs(got - ref)) <= 1e-12 * np.max(np.abs(ref))
        W = scipy.linalg.solve(p.A[:, :n_eq], np.column_stack([p.A[:, n_eq:], p.b]))
        assert np.max(np.abs(p.kkt_basis - W)) <= 1e-12 * np.max(np.abs(W))
        with_basis, without = EqualityElimination(p), EqualityElimination(p)
        q = p.copy()
        assert np.array_equal(q.kkt_basis, p.kkt_basis) and q.kkt_basis is not p.kkt_basis
        q.kkt_basis = None
        assert with_basis.reduce(p) and without.reduce(q)
        for a, b in ((with_basis.E, without.E), (with_basis.H, without.H), (with_basis.g, without.g),
                     (with_basis.C, without.C), (with_basis.l, without.l), (with_basis.u, without.u)):
            assert np.max(np.abs(a - b), initial=0.0) <= 1e-12 * max(1.0, np.max(np.abs(b), initial=0.0))
    stack.add(FixedTorque(2, 0.3))
    assert stack.build(inp).kkt_basis is None


def test_a_saved_problem_leaves_its_basis_behind(tmp_path):
    p = default_stack(M_B, fz_min=0.5).build(generic_inputs(2))
    assert p.kkt_basis is not None
    loaded, _ = TorqueQPProblem.load(p.save(tmp_path / "p.npz"))
    assert loaded.kkt_basis is None and np.array_equal(loaded.A, p.A)
    seq, _ = load_problems(save_problems(tmp_path / "seq.npz", [p.copy()]))
    assert seq[0].kkt_basis is None and np.array_equal(seq[0].b, p.b)
    el = EqualityElimination(loaded)
    assert el.reduce(loaded)


@pytest.mark.parametrize("gait", GAITS)
def test_the_compiled_map_back_and_checks_equal_the_numpy_maths(gait):
    """``expand_checked`` (the solver's map back of a reduced solution with its two checks, one compiled call)
    against :meth:`EqualityElimination.expand` and the problem's own residual methods, within 1e-12 relative; a
    non-finite ``y`` is reported as such, with infinite residuals."""
    from wbc_modes.control.qp._kernels import expand_checked

    rng = np.random.default_rng(1)
    for p in recorded(gait)[::4]:
        el = EqualityElimination(p)
        assert el.reduce(p)
        y = rng.normal(size=el.n_y) * 3.0
        ref = el.expand(y).copy()
        x = np.empty(p.n)
        finite, res, viol = expand_checked(el.E, y, p.A, p.b, p.C, p.l, p.u, x)
        assert finite
        assert np.max(np.abs(x - ref)) <= 1e-12 * max(1.0, np.max(np.abs(ref)))
        assert res == pytest.approx(p.dynamics_residual(ref), rel=1e-9, abs=1e-12)
        assert viol == pytest.approx(p.inequality_violation(ref), rel=1e-12, abs=1e-12)
        y[0] = np.nan
        assert expand_checked(el.E, y, p.A, p.b, p.C, p.l, p.u, x) == (False, np.inf, np.inf)


def test_a_singular_dynamics_block_is_not_reduced():
    """An exactly singular ``A_w`` (a zero row of the contact Jacobian): ``reduce`` says so (the full solve)."""
    p = recorded("trot")[5]
    el = EqualityElimination(p)
    A = p.A.copy()
    A[-1, :] = 0.0
    import dataclasses

    assert not el.reduce(dataclasses.replace(p, A=A))


def test_kinds_follow_the_equality_shape():
    p = recorded("trot")[0]
    assert elimination_kind(p) == "torques"
    extra = p.copy()
    extra.A, extra.b = np.vstack([p.A, np.eye(p.n)[-1]]), np.append(p.b, 0.1)
    assert elimination_kind(extra) == "nullspace"
    none = p.copy()
    none.A, none.b = np.zeros((0, p.n)), np.zeros(0)
    assert elimination_kind(none) == ""
    with pytest.raises(ParameterError):
        EqualityElimination(none)


# ---------------------------------------------------------------------------------------------- same solutions
@pytest.mark.parametrize("gait", GAITS)
def test_reduced_solve_gives_the_full_solution_on_recorded_qps(gait):
    """Same status and x to 1e-6 (x in m/s², rad/s², N, N m) at eps_abs = 1e-12 for both solves.

    Why 1e-12 and not the default 1e-9: ProxQP's eps_abs bounds residuals, not the distance to the optimum; the
    distance is about eps_abs / λ_min(TᵀHT) in τ (pronk: λ_min ≈ 1.6e-3) and ‖T‖ times that in x (light leg
    joints: v̇ of ~300 rad/s² per N m).  Measured against an exact active-set solution (DAQP) at eps_abs =
    1e-9 the *full* solve is off by up to 4.9e-5 (pronk, λ [N]) and the reduced one by 4e-6, so they cannot
    agree to 1e-6 there; at 1e-12 both are within 2.4e-7 of it.
    """
    problems = recorded(gait)
    _, full, xf = solve_all(problems, eps_abs=1e-12, reduce=False)
    solver, red, xr = solve_all(problems, eps_abs=1e-12, reduce=True)
    assert [s.status for s in red] == [s.status for s in full] and all(s.ok for s in red)
    assert solver.n_reduced == len(problems)
    assert np.max(np.abs(xr - xf)) <= 1e-6


@pytest.mark.parametrize("gait", GAITS)
def test_reduced_solve_at_the_default_tolerance_passes_the_full_checks(gait):
    problems = recorded(gait)
    solver, red, _ = solve_all(problems, reduce=True)  # eps_abs = 1e-9
    assert all(s.ok and s.status == "PROXQP_SOLVED" for s in red)
    assert solver.n_inits == len({p.key for p in problems}) and solver.n_fallbacks == 0
    # checked on the full x (eq. 1 and every inequality), far inside the acceptance tolerances
    assert max(s.dyn_residual for s in red) <= 1e-9
    assert max(s.ineq_violation for s in red) <= 1e-9


def test_a_user_equality_is_eliminated_generically():
    inp = generic_inputs(1)
    stacks = [default_stack(M_B, fz_min=0.5, solver=TorqueQP(eps_abs=1e-12, reduce=r)) for r in (False, True)]
    for stack in stacks:
        stack.add(FixedTorque(2, 0.3))
    sols = [stack.solve(stack.build(inp)) for stack in stacks]
    assert all(s.ok for s in sols)
    solver = stacks[1].solver
    el = solver.elimination(stacks[1].build(inp).key)
    assert el.kind == "nullspace" and el.n_y == 3 and solver.n_reduced == 1
    assert sols[1].tau[2] == pytest.approx(0.3, abs=1e-9)
    xs = [np.concatenate([s.qdd, s.lam, s.tau]) for s in sols]
    assert np.max(np.abs(xs[1] - xs[0])) <= 1e-6


# ---------------------------------------------------------------------------------------------- failure paths
def test_infeasible_reduced_problem_falls_back_and_saves_the_full_problem(tmp_path):
    stack = default_stack(M_B, fz_min=1e4)  # a normal force no 0.01 N m torque can give
    inp = generic_inputs(7)._replace(tau_max=np.full(4, 0.01))
    prob = stack.build(inp)
    qp = TorqueQP(save_dir=tmp_path, reduce=True)
    fb = np.array([0.1, -0.2, 0.3, -0.4])
    sol = qp.solve(prob, fallback_tau=fb)
    assert not sol.ok and sol.fallback == "given" and np.array_equal(sol.tau, fb)
    assert qp.n_fallbacks == 1 and qp.n_saved == 1 and qp.held(prob.key) == (False, False)
    loaded, meta = TorqueQPProblem.load(sol.saved)
    assert loaded.n_eq == prob.n_eq == 15  # the full problem, not the reduced one
    for name in ("H", "g", "A", "b", "C", "l", "u"):
        assert np.array_equal(getattr(loaded, name), getattr(prob, name))
    assert str(meta["status"]) == sol.status
    assert not replay(sol.saved, reduce=True)[0].ok


def test_broken_tick_falls_back_to_previous_torques_then_recovers():
    stack = default_stack(M_B, fz_min=0.0)
    qp = TorqueQP(reduce=True)
    good = qp.solve(stack.build(generic_inputs(8)))
    assert good.ok
    bad = stack.build(generic_inputs(8))
    bad.b[:] = np.nan
    sol = qp.solve(bad)
    assert not sol.ok and sol.fallback == "previous" and np.array_equal(sol.tau, good.tau)
    assert sol.status == "NON_FINITE_DATA" and qp.n_cold_retries == 0  # not sent to ProxQP
    again = qp.solve(stack.build(generic_inputs(8)))
    assert again.ok and qp.n_inits == 2
    np.testing.assert_allclose(again.tau, good.tau, atol=1e-9)


def test_rank_deficient_equalities_are_solved_in_full():
    stack = default_stack(M_B, fz_min=0.0)
    prob = stack.build(generic_inputs(2)).copy()
    prob.A, prob.b = np.vstack([prob.A, prob.A[-1]]), np.append(prob.b, prob.b[-1])  # a repeated no-slip row
    qp = TorqueQP(reduce=True)
    sol = qp.solve(prob)
    assert elimination_kind(prob) == "nullspace"
    assert qp.n_reduced == 0 and qp.held(prob.key) == (True, False)  # the full ProxQP solved it
    assert sol.status != "PROXQP_NOT_RUN"


def test_settings_select_the_reduced_solver():
    assert default_stack(M_B, reduce=True).solver.reduce
    assert default_stack(M_B).solver.reduce  # the default (QPSettings.reduce)
    assert not default_stack(M_B, reduce=False).solver.reduce
    with pytest.raises(ParameterError):
        QPSettings(reduce="yes")


# ---------------------------------------------------------------------------------------------- recorded files
def test_recorded_problems_round_trip(tmp_path):
    problems, meta = load_problems(FIX / "qp_recorded_trot.npz")
    assert str(meta["gait"]) == "trot" and len({p.key for p in problems}) == 2
    path = save_problems(tmp_path / "again.npz", problems, gait="trot")
    again, _ = load_problems(path)
    assert len(again) == len(problems)
    for a, b in zip(again, problems):
        assert a.key == b.key and (a.n_v, a.n_c, a.n_a, a.mu, a.fz_min) == (b.n_v, b.n_c, b.n_a, b.mu, b.fz_min)
        for name in ("H", "g", "A", "b", "C", "l", "u", "qdd_passive", "lam_passive", "tau_max", "actuated_idx"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
    with pytest.raises(QPError):
        load_problems(tmp_path / "missing.npz")


def test_record_problems_keeps_copies_and_restores_build():
    stack = default_stack(M_B, fz_min=0.0)
    with record_problems(stack, every=2) as kept:
        for seed in range(5):
            stack.build(generic_inputs(seed))
    assert len(kept) == 3 and "build" not in vars(stack)
    assert not np.array_equal(kept[0].g, kept[1].g)  # copies, not the reused buffers
