"""The composable torque QP (wbc_modes.control.qp): the default stack reproduces the hard-coded builder's
problems (tests/fixtures/qp_reference, recorded by make_reference.py), items can be added and removed, each
task and constraint contributes what its docstring says, and the constant blocks are cached per contact key.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wbc_modes.control.qp import (
    AccelerationRegularizationTask,
    ContactForceTask,
    DynamicsConstraint,
    FrictionCone,
    NormalForceLimits,
    NoSlipConstraint,
    PassiveSolution,
    QPInputs,
    QPLayout,
    QPSettings,
    QPStack,
    Task,
    TorqueLimits,
    TorqueQPProblem,
    TorqueQPWeights,
    TorqueRegularizationTask,
    TrunkWrenchTask,
    default_stack,
    replay,
    solve_passive,
)
from wbc_modes.errors import ParameterError, QPError

REF = Path(__file__).resolve().parents[1] / "fixtures" / "qp_reference"
M_B = np.diag([4.3, 4.3, 0.1])
INPUT_NAMES = ("M", "nle", "J", "Jdot_v", "f_known", "actuated_idx", "wrench", "tau_max")
DEFAULT_NAMES = ("trunk_wrench", "acceleration_regularization", "contact_force", "torque_regularization",
                 "dynamics", "no_slip", "friction_cone", "normal_force", "torque_limits")


def reference(name: str) -> tuple[TorqueQPProblem, QPStack, QPInputs]:
    """A recorded problem, a default stack with its settings and its inputs."""
    ref, meta = TorqueQPProblem.load(REF / f"{name}.npz")
    w = TorqueQPWeights(task=tuple(meta["w_task"]), force=float(meta["w_force"]),
                        force_axes=tuple(meta["w_force_axes"]), torque=float(meta["w_torque"]), qdd=float(meta["w_qdd"]))
    stack = default_stack(meta["M_b"], QPSettings(mu=float(meta["mu"]), fz_min=float(meta["fz_min"]),
                                                  fz_max=float(meta["fz_max"]), weights=w))
    key = tuple(str(k) for k in meta["key_tuple"]) if bool(meta["has_key"]) else None
    return ref, stack, QPInputs(*(meta[f"in_{k}"] for k in INPUT_NAMES), key=key)


def assert_same_problem(prob: TorqueQPProblem, ref: TorqueQPProblem) -> None:
    # rows and bounds are copies and sign changes of the inputs: exact
    for name in ("A", "b", "C", "l", "u", "actuated_idx", "wrench", "tau_max"):
        a, r = getattr(prob, name), getattr(ref, name)
        assert a.shape == r.shape and np.array_equal(a, r), name
    # through a LAPACK solve / small products: equal to 1e-12 (bit-equal on the recording machine)
    for name in ("H", "g", "qdd_passive", "lam_passive"):
        a, r = getattr(prob, name), getattr(ref, name)
        assert a.shape == r.shape, name
        np.testing.assert_allclose(a, r, rtol=0, atol=1e-12 * max(1.0, np.max(np.abs(r))), err_msg=name)
    assert (prob.n_v, prob.n_c, prob.n_a, prob.mu, prob.fz_min) == (ref.n_v, ref.n_c, ref.n_a, ref.mu, ref.fz_min)
    assert repr(prob.key) == ref.key


@pytest.mark.parametrize("name", ["trot_default", "pronk_default", "trot_custom"])
def test_default_stack_reproduces_the_hard_coded_builder(name):
    ref, stack, inp = reference(name)
    assert stack.names == DEFAULT_NAMES
    assert_same_problem(stack.build(inp), ref)


def test_second_tick_of_a_key_reproduces_the_builder_with_new_torque_limits():
    ref0, stack, inp0 = reference("pronk_default")
    ref1, _, inp1 = reference("pronk_retick")
    assert inp0.key == inp1.key and not np.array_equal(inp0.tau_max, inp1.tau_max)
    first = stack.build(inp0)
    assert_same_problem(first, ref0)
    second = stack.build(inp1)
    assert second is first  # buffers reused per key
    assert_same_problem(second, ref1)


# ---------------------------------------------------------------------------------------------- a user task
def _docstring_task() -> type:
    """The user task of the tasks module's docstring, run as written (so the documented example is tested)."""
    import textwrap

    import wbc_modes.control.qp.tasks as tasks_mod

    doc = tasks_mod.__doc__
    src = doc[doc.index("class JointAccelerationTask"):].split('"""')[0]
    ns: dict = {"Task": Task, "np": np}
    exec(textwrap.dedent(src), ns)
    return ns["JointAccelerationTask"]


JointAccelerationTask = _docstring_task()


def test_add_remove_and_names_at_run_time():
    ref, stack, inp = reference("trot_default")
    assert "torque_limits" in stack and "posture" not in stack
    assert isinstance(stack["friction_cone"], FrictionCone) and stack["friction_cone"].mu == 0.8
    # removing the torque limits removes their rows (the last n_a inequality rows)
    removed = stack.remove("torque_limits")
    assert isinstance(removed, TorqueLimits) and "torque_limits" not in stack
    p = stack.build(inp)
    assert p.n_in == ref.n_in - ref.n_a
    assert np.array_equal(p.C, ref.C[:-ref.n_a]) and np.array_equal(p.l, ref.l[:-ref.n_a])
    assert np.array_equal(p.A, ref.A) and np.array_equal(p.H, ref.H)
    # a custom task adds its weight on its joint only
    stack.add(TorqueLimits())
    base = stack.build(inp).copy()  # built here: the recording's g differs from it by rounding on another CPU
    stack.add(JointAccelerationTask(4, target=2.0, weight=0.5))
    assert stack.names == (*DEFAULT_NAMES, "joint_acc")
    p = stack.build(inp)
    dH = p.H - base.H
    assert dH[4, 4] == pytest.approx(0.5) and np.count_nonzero(dH) == 1
    dg = p.g - base.g
    assert dg[4] == pytest.approx(-1.0) and np.count_nonzero(np.abs(dg) > 1e-14) == 1
    assert np.array_equal(p.C, ref.C)


def test_duplicate_and_unknown_names_are_refused_clearly():
    stack = default_stack(M_B)
    with pytest.raises(ParameterError, match="'friction_cone'"):
        stack.add(FrictionCone(0.5))
    with pytest.raises(ParameterError, match="'posture'.*friction_cone"):
        stack.remove("posture")
    with pytest.raises(ParameterError, match="'posture'"):
        stack["posture"]  # noqa: B018
    with pytest.raises(ParameterError, match="Task and Constraint"):
        stack.add("friction_cone")  # type: ignore[arg-type]
    stack.add(FrictionCone(0.5, name="second_cone"))  # another name is fine
    assert stack.names[-1] == "second_cone"
    old = stack.replace(FrictionCone(0.3))  # same name, same place
    assert old.mu == 0.8 and stack["friction_cone"].mu == 0.3 and stack.names.index("friction_cone") == 6
    with pytest.raises(ParameterError, match="'cone'"):
        stack.replace(FrictionCone(0.3, name="cone"))


def test_bad_parameters_name_the_value():
    with pytest.raises(ParameterError, match="mu"):
        QPSettings(mu=-1.0)
    with pytest.raises(ParameterError, match="fz_max"):
        QPSettings(fz_min=10.0, fz_max=5.0)
    with pytest.raises(ParameterError, match="max_iter"):
        QPSettings(max_iter=0)
    with pytest.raises(ParameterError, match="weights"):
        QPSettings(weights=(1.0, 1.0))  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="bogus"):
        default_stack(M_B, bogus=1.0)
    with pytest.raises(ParameterError, match="M_b"):
        TrunkWrenchTask(np.eye(2))
    with pytest.raises(ParameterError, match="ContactForceTask.weight"):
        ContactForceTask(weight=-1.0)
    with pytest.raises(ParameterError, match="fz_max"):
        NormalForceLimits(5.0, 2.0)
    with pytest.raises(ParameterError, match="name"):
        TorqueLimits(name="")
    with pytest.raises(ParameterError, match="n_c"):
        QPLayout(11, -1, 4)


# ---------------------------------------------------------------------------------------------- contributions
def _context(name: str = "trot_default"):
    ref, stack, inp = reference(name)
    lay = ref.layout
    sol = solve_passive(inp.M, inp.h, inp.J, inp.Jdot_v, inp.f_known)
    passive = PassiveSolution(sol[:lay.n_v], sol[lay.n_v:])
    x = np.random.default_rng(0).normal(size=lay.n)
    return ref, stack, inp, lay, passive, x


def _fd_gradient(f, x, eps=1e-6):
    return np.array([(f(x + eps * e) - f(x - eps * e)) / (2 * eps) for e in np.eye(x.size)])


def test_trunk_wrench_task_gradient_by_finite_differences():
    _, _, inp, lay, passive, x = _context()
    W = np.array([1.0, 1.0, 100.0])
    task = TrunkWrenchTask(M_B, (0, 1, 2), W)

    def cost(y):  # ½‖M_b (v̇_b - v̇_b,p) - w‖²_W
        e = M_B @ (y[:3] - passive.qdd[:3]) - inp.wrench
        return 0.5 * e @ (W * e)

    H, g = task.objective(lay, inp, passive)
    np.testing.assert_allclose(H @ x + g, _fd_gradient(cost, x), rtol=1e-6, atol=1e-6)
    y = x + 0.3
    assert task.cost(y, lay, inp, passive) - task.cost(x, lay, inp, passive) == pytest.approx(cost(y) - cost(x))
    assert np.count_nonzero(H[3:]) == 0 and np.count_nonzero(g[3:]) == 0  # trunk block only


def test_trunk_wrench_task_without_an_axis_passive_motion_by_finite_differences():
    # passive_axes=(True, True, False): the pitch target is the wrench alone, M_b,φφ φ̈ = w_φ
    _, _, inp, lay, passive, x = _context("pronk_default")
    W = np.array([1.0, 1.0, 100.0])
    task = TrunkWrenchTask(M_B, (0, 1, 2), W, passive_axes=(True, True, False))
    P = np.array([1.0, 1.0, 0.0])

    def cost(y):  # ½‖M_b (v̇_b - P v̇_b,p) - w‖²_W
        e = M_B @ (y[:3] - P * passive.qdd[:3]) - inp.wrench
        return 0.5 * e @ (W * e)

    H, g = task.objective(lay, inp, passive)
    np.testing.assert_allclose(H @ x + g, _fd_gradient(cost, x), rtol=1e-6, atol=1e-6)
    assert abs(passive.qdd[2]) > 1e-3  # the recorded stance has a passive pitch acceleration to cancel
    full = TrunkWrenchTask(M_B, (0, 1, 2), W)
    H0, g0 = full.objective(lay, inp, passive)
    np.testing.assert_array_equal(H, H0)  # the Hessian is the same; only the pitch target moves
    assert g[2] - g0[2] == pytest.approx(W[2] * M_B[2, 2] ** 2 * passive.qdd[2], rel=1e-12)
    np.testing.assert_array_equal(g[:2], g0[:2])


def test_a_stack_without_the_passive_pitch_realises_the_wrench_as_the_pitch_acceleration():
    _, _, inp = reference("pronk_default")
    inp = inp._replace(wrench=np.array([0.0, 0.0, -0.5]))
    solved = {}
    for axes in ((True, True, True), (True, True, False)):
        stack = default_stack(M_B, QPSettings(fz_min=0.0, passive_axes=axes))
        sol = stack.solve(stack.build(inp))
        assert sol.ok
        solved[axes] = sol
    sol_p = solve_passive(inp.M, inp.h, inp.J, inp.Jdot_v, inp.f_known)
    # default: φ̈ ≈ φ̈_p + w_φ / I_b; without the passive pitch: φ̈ ≈ w_φ / I_b (both to the QP's trade-offs)
    a_default, a_active = solved[(True, True, True)].qdd[2], solved[(True, True, False)].qdd[2]
    assert abs(a_default - (sol_p[2] - 5.0)) < 0.05 * abs(sol_p[2] - 5.0)
    assert abs(a_active - (-5.0)) < 0.05 * 5.0


def test_passive_axes_are_validated_by_name():
    for bad in ((True, True), (1, 1, 0), "ttf", None, (True, True, np.nan)):
        with pytest.raises(ParameterError, match="passive_axes"):
            QPSettings(passive_axes=bad)  # type: ignore[arg-type]
        with pytest.raises(ParameterError, match="passive_axes"):
            TrunkWrenchTask(M_B, passive_axes=bad)  # type: ignore[arg-type]
    assert QPSettings(passive_axes=[True, True, False]).passive_axes == (True, True, False)  # a list from TOML/JSON


def test_contact_force_task_is_the_a_weighting_around_the_passive_forces():
    _, _, inp, lay, passive, x = _context("pronk_default")
    task = ContactForceTask(weight=1e-2, axes=(1.0, 1e-3))
    A = 1e-2 * np.tile([1.0, 1e-3], lay.n_c)

    def cost(y):  # ½ w_f (λ - λ_p)ᵀ A (λ - λ_p)
        d = y[lay.sl_lam] - passive.lam
        return 0.5 * d @ (A * d)

    H, g = task.objective(lay, inp, passive)
    np.testing.assert_allclose(H @ x + g, _fd_gradient(cost, x), rtol=1e-6, atol=1e-9)
    # its minimum is the passive force
    x_p = np.zeros(lay.n)
    x_p[lay.sl_lam] = passive.lam
    np.testing.assert_allclose((H @ x_p + g)[lay.sl_lam], 0.0, atol=1e-12)


def test_regularisation_tasks_touch_their_block_only():
    _, _, inp, lay, passive, _ = _context()
    Ht = TorqueRegularizationTask(1e-3).hessian(lay, inp, passive)
    Hq = AccelerationRegularizationTask(1e-8).hessian(lay, inp, passive)
    assert np.array_equal(Ht, np.diag(np.r_[np.zeros(lay.n_v + lay.n_lam), np.full(lay.n_a, 1e-3)]))
    assert np.array_equal(Hq, np.diag(np.r_[np.full(lay.n_v, 1e-8), np.zeros(lay.n_lam + lay.n_a)]))


def test_constraint_rows_are_the_dynamics_no_slip_cone_and_limits():
    _, _, inp, lay, passive, x = _context()
    qdd, lam, tau = x[lay.sl_qdd], x[lay.sl_lam], x[lay.sl_tau]
    act = inp.actuated_idx
    # eq. (1): M v̇ - Jᵀλ - S_aᵀτ - (f - h)
    A, b = DynamicsConstraint().rows(lay, inp)
    gen = inp.f_known.copy()
    gen[act] += tau
    np.testing.assert_allclose(A @ x - b, inp.M @ qdd + inp.h - gen - inp.J.T @ lam, atol=1e-12)
    A, b = NoSlipConstraint().rows(lay, inp)
    np.testing.assert_allclose(A @ x - b, inp.J @ qdd + inp.Jdot_v, atol=1e-12)
    C, l, u = FrictionCone(0.7).rows(lay, inp)
    lx, lz = lam[0::2], lam[1::2]
    np.testing.assert_allclose(C @ x, np.ravel(np.column_stack([lx - 0.7 * lz, -lx - 0.7 * lz])), atol=1e-15)
    assert np.all(u == 0.0) and np.all(l <= -1e20)
    C, l, u = NormalForceLimits(3.0, 50.0).rows(lay, inp)
    assert np.array_equal(C @ x, lz) and np.all(l == 3.0) and np.all(u == 50.0)
    C, l, u = TorqueLimits().rows(lay, inp)
    assert np.array_equal(C @ x, tau) and np.array_equal(u, inp.tau_max) and np.array_equal(l, -inp.tau_max)
    # the passive solution satisfies both equality blocks with τ = 0
    xp = np.r_[passive.qdd, passive.lam, np.zeros(lay.n_a)]
    for con in (DynamicsConstraint(), NoSlipConstraint()):
        A, b = con.rows(lay, inp)
        assert np.max(np.abs(A @ xp - b)) < 1e-10


def test_the_compiled_fills_refuse_inputs_that_do_not_fit_the_layout():
    """The built-ins' per-tick rows and gradients are compiled loops that index without bounds checks: inputs of
    another shape than the layout's are refused by name before they run (and views of any stride are taken)."""
    _, _, inp, lay, passive, x = _context()
    with pytest.raises(QPError, match="dynamics.*do not fit"):
        DynamicsConstraint().rows(lay, inp._replace(J=inp.J[:2]))
    with pytest.raises(QPError, match="no_slip.*do not fit"):
        NoSlipConstraint().rows(lay, inp._replace(Jdot_v=inp.Jdot_v[:1]))
    with pytest.raises(QPError, match="contact_force.*do not fit"):
        ContactForceTask().gradient(lay, inp, PassiveSolution(passive.qdd, passive.lam[:2]))
    with pytest.raises(ParameterError, match="base_idx.*out of range"):
        TrunkWrenchTask(M_B, (0, 1, 40)).gradient(lay, inp, passive)
    # a Fortran-ordered M (a transposed view) fills the same rows as the C-ordered one
    A, b = DynamicsConstraint().rows(lay, inp)
    A2, b2 = DynamicsConstraint().rows(lay, inp._replace(M=np.asfortranarray(inp.M), J=inp.J[:, ::1]))
    assert np.array_equal(A, A2) and np.array_equal(b, b2)


def test_a_task_returning_a_wrong_shape_is_reported():
    class Broken(JointAccelerationTask):
        def gradient(self, layout, inputs, passive):
            return np.zeros(3)

    _, stack, inp = reference("trot_default")
    stack.add(Broken(4, 1.0, 1.0, name="broken"))
    with pytest.raises(QPError, match="'broken'"):
        stack.build(inp)


# ---------------------------------------------------------------------------------------------- caching, solving
def test_constant_blocks_are_cached_per_key_and_rebuilt_after_add_or_remove():
    _, stack, inp = reference("trot_default")
    p1 = stack.build(inp)
    H, C, l, u = p1.H, p1.C, p1.l, p1.u
    p2 = stack.build(inp._replace(wrench=inp.wrench + 1.0))
    assert p2 is p1 and p2.H is H and p2.C is C and p2.l is l and p2.u is u
    assert stack.solve(p2).ok and stack.solver.n_inits == 1
    stack.add(JointAccelerationTask(4, 1.0, 1.0))
    p3 = stack.build(inp)
    assert p3 is not p1 and p3.H is not H and p3.C is not C
    assert p3.H[4, 4] != H[4, 4]
    assert stack.solve(p3).ok and stack.solver.n_inits == 2  # the Hessian changed: a new ProxQP object
    stack.remove("joint_acc")
    p4 = stack.build(inp)
    assert p4.H is not p3.H and np.array_equal(p4.H, H)


def test_stack_with_a_custom_task_solves_and_satisfies_the_dynamics():
    _, _, inp = reference("trot_default")
    inp = inp._replace(wrench=np.array([2.0, 3.0, 0.1]))
    stack = default_stack(M_B, fz_min=0.0).add(JointAccelerationTask(4, target=5.0, weight=10.0))
    prob = stack.build(inp)
    sol = stack.solve(prob)
    assert sol.ok
    gen = inp.f_known.copy()
    gen[inp.actuated_idx] += sol.tau
    assert np.max(np.abs(inp.M @ sol.qdd + inp.h - gen - inp.J.T @ sol.lam)) < 1e-8
    assert np.max(np.abs(inp.J @ sol.qdd + inp.Jdot_v)) < 1e-8
    # the task pulls joint 4's acceleration towards its target
    plain = default_stack(M_B, fz_min=0.0)
    ref = plain.solve(plain.build(inp))
    assert abs(sol.qdd[4] - 5.0) < abs(ref.qdd[4] - 5.0)


def test_a_time_varying_hessian_reaches_the_warm_started_solver():
    class Scheduled(JointAccelerationTask):
        constant_hessian = False

        def hessian(self, layout, inputs, passive):
            H = super().hessian(layout, inputs, passive)
            return H * (1.0 + float(inputs.wrench[0]) ** 2)

    _, _, inp = reference("trot_default")
    stack = default_stack(M_B, fz_min=0.0).add(Scheduled(4, target=5.0, weight=1.0))
    for wx in (0.0, 3.0):
        step = inp._replace(wrench=np.array([wx, 1.0, 0.0]))
        warm = stack.solve(stack.build(step))
        fresh = default_stack(M_B, fz_min=0.0).add(Scheduled(4, target=5.0, weight=1.0))
        cold = fresh.solve(fresh.build(step))
        assert warm.ok and cold.ok
        np.testing.assert_allclose(warm.tau, cold.tau, atol=1e-7)
    assert stack.solver.n_inits == 1


def test_replay_of_a_saved_problem(tmp_path):
    _, stack, inp = reference("pronk_default")
    prob = stack.build(inp)
    sol = stack.solve(prob)
    assert sol.ok
    path = prob.save(tmp_path / "tick.npz", note="a good tick")
    again, meta = replay(path)
    assert again.ok and str(meta["note"]) == "a good tick"
    np.testing.assert_allclose(again.tau, sol.tau, atol=1e-9)
    # and a failing one, saved by the stack's solver, fails again
    failing = default_stack(M_B, fz_min=1e4, save_dir=tmp_path / "fail")
    failed = failing.solve(failing.build(inp._replace(tau_max=0.01)))
    assert not failed.ok and failed.fallback == "zero" and failing.solver.n_saved == 1
    assert Path(failed.saved).parent == tmp_path / "fail"
    replayed, meta = replay(failed.saved)
    assert not replayed.ok and str(meta["status"]) == failed.status
