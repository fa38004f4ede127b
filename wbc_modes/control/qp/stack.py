"""A stack of named tasks and constraints that builds the torque QP every tick (like pink / mink / TSID).

:meth:`QPStack.build` turns :class:`~wbc_modes.control.qp.QPInputs` into an inspectable
:class:`~wbc_modes.control.qp.TorqueQPProblem`; :meth:`QPStack.solve` hands it to the warm-started
:class:`~wbc_modes.control.qp.TorqueQP`.  Per contact key the buffers are allocated once and the parts the items
declare constant (Hessians, constant rows and bounds) are written once; every tick only the varying rows, the
passive solution (one KKT solve, eq. 1 with τ = 0; for the default stack's equalities the same elimination gives
the reduced QP's basis, :attr:`~wbc_modes.control.qp.TorqueQPProblem.kkt_basis`) and the varying gradients are
refilled.

Equality rows are the equality constraints' rows in stack order, inequality rows likewise; the default stack
(:func:`default_stack`) is the paper's QP (§VI-A): dynamics then no-slip rows; friction cone (2 per foot),
normal force (1 per foot), torque limits (1 per joint).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Hashable, Iterable, Iterator, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import ParameterError
from ._reduce_kernel import torque_basis
from .constraints import (
    Constraint,
    DynamicsConstraint,
    FrictionCone,
    NormalForceLimits,
    NoSlipConstraint,
    RowBlock,
    TorqueLimits,
)
from .layout import QPLayout
from .problem import PassiveSolution, QPInputs, TorqueQPProblem, solve_passive
from .settings import QPSettings, TorqueQPWeights
from .solver import TorqueQP, TorqueQPSolution
from .tasks import (
    AccelerationRegularizationTask,
    ContactForceTask,
    Task,
    TorqueRegularizationTask,
    TrunkWrenchTask,
)

__all__ = ["QPStack", "build_torque_qp", "default_stack"]

Array = NDArray[np.float64]
Item = Task | Constraint


class _KeyCache:
    """Buffers and constant blocks of one contact key."""

    __slots__ = ("layout", "prob", "H_const", "g_const", "kkt", "rhs", "blocks", "varying_rows",
                 "varying_h", "varying_g", "fresh", "kkt_rows", "basis", "lu")

    def __init__(self, layout: QPLayout, prob: TorqueQPProblem, blocks: list[tuple[Constraint, RowBlock]],
                 tasks: Sequence[Task], separate_h: bool, kkt_rows: bool) -> None:
        m = layout.n_v + layout.n_lam
        self.layout, self.prob, self.blocks = layout, prob, blocks
        self.H_const = np.zeros((layout.n, layout.n)) if separate_h else prob.H
        self.g_const = np.zeros(layout.n)
        self.kkt, self.rhs = np.zeros((m, m)), np.zeros(m)
        # the equalities are the KKT rows: the passive solve is their elimination [W | w0] (TorqueQPProblem.kkt_basis)
        self.kkt_rows = kkt_rows
        self.basis = np.zeros((m, layout.n_a + 1) if kkt_rows else (0, 0))
        self.lu = np.zeros((m, layout.n + 1) if kkt_rows else (0, 0))
        self.varying_rows = [(c, b) for c, b in blocks if not (c.constant_matrix and c.constant_bounds)]
        self.varying_h = [t for t in tasks if not t.constant_hessian]
        self.varying_g = [t for t in tasks if not t.constant_gradient]
        self.fresh = True


class QPStack:
    """Named tasks (objective terms) and constraints; builds and solves the torque QP.

    Args:
        items: Initial tasks and constraints, in order.
        solver: The solver (:class:`TorqueQP`) or a function creating it on first use (default ``TorqueQP()``).

    Raises:
        ParameterError: An item is not a :class:`Task` / :class:`Constraint`, or two share a name.
    """

    def __init__(self, items: Iterable[Item] = (),
                 solver: TorqueQP | Callable[[], TorqueQP] | None = None) -> None:
        if solver is not None and not isinstance(solver, TorqueQP) and not callable(solver):
            raise ParameterError(f"solver must be a TorqueQP or a function returning one, got {solver!r}")
        self._items: dict[str, Item] = {}
        self._solver: TorqueQP | None = solver if isinstance(solver, TorqueQP) else None
        self._solver_factory: Callable[[], TorqueQP] = solver if callable(solver) else TorqueQP
        self._cache: dict[Hashable, _KeyCache] = {}
        self._refresh()
        for item in items:
            self.add(item)

    # ------------------------------------------------------------------ composition
    def add(self, item: Item) -> QPStack:
        """Append a task or constraint (returns the stack, for chaining); invalidates the caches and solvers."""
        if not isinstance(item, (Task, Constraint)):
            raise ParameterError(f"a QPStack holds Task and Constraint objects, got {item!r}")
        if item.name in self._items:
            raise ParameterError(f"the stack already has an item named {item.name!r} "
                                 f"({self._items[item.name]!r}); names must be unique")
        self._items[item.name] = item
        self._refresh()
        return self

    def remove(self, name: str) -> Item:
        """Remove and return the item called ``name``; invalidates the caches and solvers."""
        item = self[name]
        del self._items[name]
        self._refresh()
        return item

    def replace(self, item: Item) -> Item:
        """Put ``item`` in place of the item with the same name (same position); returns the old one."""
        if not isinstance(item, (Task, Constraint)):
            raise ParameterError(f"a QPStack holds Task and Constraint objects, got {item!r}")
        old = self[item.name]
        self._items[item.name] = item
        self._refresh()
        return old

    @property
    def names(self) -> tuple[str, ...]:
        """Names of every item, in order."""
        return tuple(self._items)

    @property
    def tasks(self) -> tuple[Task, ...]:
        """The objective terms, in order."""
        return self._tasks

    @property
    def equalities(self) -> tuple[Constraint, ...]:
        """The equality constraints, in row order."""
        return self._eq

    @property
    def inequalities(self) -> tuple[Constraint, ...]:
        """The inequality constraints, in row order."""
        return self._in

    def __getitem__(self, name: str) -> Item:
        try:
            return self._items[name]
        except (KeyError, TypeError):
            raise ParameterError(f"the stack has no item named {name!r}; it has {list(self._items)}") from None

    def __contains__(self, name: object) -> bool:
        return name in self._items

    def __iter__(self) -> Iterator[Item]:
        return iter(self._items.values())

    def __len__(self) -> int:
        return len(self._items)

    def __repr__(self) -> str:
        return f"QPStack({list(self._items.values())!r})"

    def _refresh(self) -> None:
        items = list(self._items.values())
        self._tasks = tuple(i for i in items if isinstance(i, Task))
        self._eq = tuple(i for i in items if isinstance(i, Constraint) and i.equality)
        self._in = tuple(i for i in items if isinstance(i, Constraint) and not i.equality)
        cone = [c for c in self._in if isinstance(c, FrictionCone)]
        fz = [c for c in self._in if isinstance(c, NormalForceLimits)]
        self._mu = cone[0].mu if cone else float("inf")
        self._fz_min = fz[0].fz_min if fz else 0.0
        #: matrices the solver must refresh every tick (ProxQP keeps H and C per key otherwise)
        self._varying = frozenset(
            (["H"] if any(not t.constant_hessian for t in self._tasks) else [])
            + (["C"] if any(not c.constant_matrix for c in self._in) else []))
        #: the equality rows are eq. (1)'s KKT system (the default stack's dynamics then no-slip rows, exactly)
        self._kkt_rows = tuple(type(c) for c in self._eq) == (DynamicsConstraint, NoSlipConstraint)
        self.reset()

    # ------------------------------------------------------------------ solver
    @property
    def solver(self) -> TorqueQP:
        """The warm-started solver (created on first use, or by :meth:`prepare`)."""
        if self._solver is None:
            self._solver = self._solver_factory()
        return self._solver

    def prepare(self) -> QPStack:
        """Create the solver now (it loads ProxQP) rather than at the first :meth:`solve`: a controller prepares its
        stack when it is built, so that no tick of its loop loads a library.  Returns the stack, for chaining."""
        _ = self.solver
        return self

    def reset(self) -> None:
        """Forget the per-key buffers and constant blocks, and the solver's ProxQP objects and warm starts."""
        self._cache.clear()
        if self._solver is not None:
            self._solver.reset()

    def solve(self, problem: TorqueQPProblem,
              fallback_tau: ArrayLike | Callable[[], ArrayLike] | None = None) -> TorqueQPSolution:
        """Solve a problem built by :meth:`build` (see :meth:`TorqueQP.solve`)."""
        return self.solver.solve(problem, fallback_tau, varying=self._varying)

    # ------------------------------------------------------------------ building
    def row_slices(self, layout: QPLayout) -> dict[str, tuple[str, slice]]:
        """``name -> ("eq" | "in", rows)`` of every constraint for ``layout``."""
        out: dict[str, tuple[str, slice]] = {}
        for kind, group in (("eq", self._eq), ("in", self._in)):
            r = 0
            for c in group:
                m = c.n_rows(layout)
                out[c.name] = (kind, slice(r, r + m))
                r += m
        return out

    def _allocate(self, key: Hashable, layout: QPLayout, act: NDArray[np.intp], tmax: Array) -> _KeyCache:
        n = layout.n
        rows = self.row_slices(layout)
        n_eq = sum(c.n_rows(layout) for c in self._eq)
        n_in = sum(c.n_rows(layout) for c in self._in)
        prob = TorqueQPProblem(
            H=np.zeros((n, n)), g=np.zeros(n), A=np.zeros((n_eq, n)), b=np.zeros(n_eq), C=np.zeros((n_in, n)),
            l=np.zeros(n_in), u=np.zeros(n_in), n_v=layout.n_v, n_c=layout.n_c, n_a=layout.n_a, key=key,
            actuated_idx=act.copy(), wrench=np.zeros(3), qdd_passive=np.zeros(layout.n_v),
            lam_passive=np.zeros(layout.n_lam), mu=self._mu, fz_min=self._fz_min, tau_max=tmax.copy(),
        )
        blocks = []
        for c in self._eq:
            sl = rows[c.name][1]
            blocks.append((c, RowBlock(prob.A[sl], prob.b[sl], None)))
        for c in self._in:
            sl = rows[c.name][1]
            blocks.append((c, RowBlock(prob.C[sl], prob.l[sl], prob.u[sl])))
        kc = _KeyCache(layout, prob, blocks, self._tasks, separate_h="H" in self._varying,
                       kkt_rows=self._kkt_rows and layout.n_a > 0)
        self._cache[key] = kc
        return kc

    def _first_fill(self, kc: _KeyCache, passive: PassiveSolution, inp: QPInputs) -> None:
        """Write the tasks' parts that are constant per key (once per key, after its rows)."""
        lay = kc.layout
        for t in self._tasks:
            if t.constant_hessian:
                t.add_hessian(kc.H_const, lay, inp, passive)
            if t.constant_gradient:
                t.add_gradient(kc.g_const, lay, inp, passive)
        kc.fresh = False

    def build(self, inputs: QPInputs) -> TorqueQPProblem:
        """Fill the QP of one tick from ``inputs``.

        Returns:
            The problem, in buffers reused by the next call with the same key (use ``.copy()`` to keep it).

        Raises:
            ParameterError: Inconsistent input shapes.
        """
        M = np.asarray(inputs.M, dtype=np.float64)
        J = np.asarray(inputs.J, dtype=np.float64)
        n_v = M.shape[0]
        if M.shape != (n_v, n_v) or J.ndim != 2 or J.shape[1] != n_v or J.shape[0] % 2:
            raise ParameterError(f"M must be (n_v, n_v) and J (2 n_c, n_v); got M {M.shape}, J {J.shape}")
        n_c = J.shape[0] // 2
        act = np.asarray(inputs.actuated_idx, dtype=int)
        key = inputs.key
        if key is None:
            key = (n_c, tuple(int(i) for i in act))
        tmax = np.asarray(inputs.tau_max, dtype=np.float64)
        if tmax.shape != act.shape:
            tmax = np.broadcast_to(tmax, act.shape)
        h = np.asarray(inputs.h, dtype=np.float64)
        fk = np.asarray(inputs.f_known, dtype=np.float64)
        jdv = np.asarray(inputs.Jdot_v, dtype=np.float64)
        w = np.asarray(inputs.wrench, dtype=np.float64)
        inp = QPInputs(M, h, J, jdv, fk, act, w, tmax, key, inputs.momentum)
        kc = self._cache.get(key)
        if (kc is None or kc.prob.n_v != n_v or kc.prob.n_c != n_c
                or kc.prob.actuated_idx.tobytes() != act.tobytes()):  # (int arrays: equal bytes = equal entries)
            kc = self._allocate(key, QPLayout(n_v, n_c, act.size), act, np.array(tmax))
        prob, lay = kc.prob, kc.layout
        if kc.fresh:  # every row once, then only the varying ones
            for c, blk in kc.blocks:
                c.fill(blk, lay, inp, True)
        else:
            for c, blk in kc.varying_rows:
                c.fill(blk, lay, inp, False)
        # passive solution (τ = 0), once per tick, shared by the tasks: with the KKT rows, as their elimination
        # A_w [W | w0] = [A_τ | b] (w0 the passive solution), which the solver's reduction then takes as it is
        prob.kkt_basis = None
        if kc.kkt_rows and torque_basis(prob.A, prob.b, kc.lu, kc.basis):
            sol = kc.basis[:, -1]
            prob.kkt_basis = kc.basis
        else:  # another equality block, or a singular KKT matrix (least squares)
            sol = solve_passive(M, h, J, jdv, fk, kc.kkt, kc.rhs)
        prob.qdd_passive[:] = sol[:n_v]
        prob.lam_passive[:] = sol[n_v:]
        passive = PassiveSolution(prob.qdd_passive, prob.lam_passive)
        prob.wrench[:] = w
        prob.tau_max[:] = tmax
        if kc.fresh:
            self._first_fill(kc, passive, inp)
        if kc.varying_h:
            prob.H[:] = kc.H_const
            for t in kc.varying_h:
                t.add_hessian(prob.H, lay, inp, passive)
        prob.g[:] = kc.g_const
        for t in kc.varying_g:
            t.add_gradient(prob.g, lay, inp, passive)
        return prob


def default_stack(M_b: ArrayLike, settings: QPSettings | None = None, *, base_idx: Sequence[int] = (0, 1, 2),
                  solver: TorqueQP | Callable[[], TorqueQP] | None = None, **overrides: object) -> QPStack:
    """The paper's torque QP (§VI-A, eqs. 1, 16-17) as a stack; see the module docstrings of tasks/constraints.

    Args:
        M_b: Lumped trunk inertia diag(m, m, I_b) (3, 3) [kg, kg, kg m²].
        settings: Friction, normal-force limits, weights and solver settings (default :class:`QPSettings`).
        base_idx: Indices in v of the trunk coordinates (x, z, φ).
        solver: Solver to use (default: a :class:`TorqueQP` from ``settings``, created on first solve).
        **overrides: Fields of :class:`QPSettings` replacing those of ``settings`` (e.g. ``mu=0.6``).

    Returns:
        Items ``trunk_wrench``, ``acceleration_regularization``, ``contact_force``, ``torque_regularization``,
        ``dynamics``, ``no_slip``, ``friction_cone``, ``normal_force``, ``torque_limits``.
    """
    s = settings if settings is not None else QPSettings()
    if not isinstance(s, QPSettings):
        raise ParameterError(f"settings must be a QPSettings, got {s!r}")
    if overrides:
        unknown = sorted(set(overrides) - {f.name for f in dataclasses.fields(QPSettings)})
        if unknown:
            raise ParameterError(f"unknown QPSettings fields {unknown}")
        s = dataclasses.replace(s, **overrides)  # type: ignore[arg-type]
    w = s.weights
    if solver is None:
        solver = functools.partial(TorqueQP, eps_abs=s.eps_abs, max_iter=s.max_iter, accept_tol=s.accept_tol,
                                   save_dir=s.save_dir, max_saved=s.max_saved,
                                   reduce=s.reduce, warm_restart_iterations=s.warm_restart_iterations)
    return QPStack([
        TrunkWrenchTask(M_b, base_idx, w.task, passive_axes=s.passive_axes),
        AccelerationRegularizationTask(w.qdd),
        ContactForceTask(w.force, w.force_axes),
        TorqueRegularizationTask(w.torque),
        DynamicsConstraint(),
        NoSlipConstraint(),
        FrictionCone(s.mu),
        NormalForceLimits(s.fz_min, s.fz_max),
        TorqueLimits(),
    ], solver=solver)


def build_torque_qp(
    M: ArrayLike, nle: ArrayLike, J: ArrayLike, Jdot_v: ArrayLike, f_known: ArrayLike, actuated_idx: ArrayLike,
    wrench: ArrayLike, tau_max: ArrayLike, M_b: ArrayLike, *, base_idx: Sequence[int] = (0, 1, 2),
    mu: float = 0.8, fz_min: float = 5.0, fz_max: float = np.inf, weights: TorqueQPWeights | None = None,
    key: Hashable = None,
) -> TorqueQPProblem:
    """One-shot default stack (for inspection and tests); arguments as :class:`QPInputs` and :class:`QPSettings`.

    Returns:
        An owned problem.
    """
    stack = default_stack(M_b, base_idx=base_idx, mu=mu, fz_min=fz_min, fz_max=fz_max,
                          weights=weights if weights is not None else TorqueQPWeights())
    return stack.build(QPInputs(M, nle, J, Jdot_v, f_known, actuated_idx, wrench, tau_max, key)).copy()
