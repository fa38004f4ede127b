"""Solving the torque QP with proxsuite's dense ProxQP: warm-started per contact set, checked, with a fallback.

:class:`TorqueQP` solves :class:`~wbc_modes.control.qp.TorqueQPProblem` s with one ProxQP object per contact
configuration (``init`` once, then ``update`` + warm-started ``solve``), checks every result (solver status,
dynamics residual of eq. 1, constraint violation) and on failure returns a documented fallback, counts it and
saves the problem to an ``.npz`` that :func:`replay` re-solves.

With ``reduce=True`` (the default) the equalities are eliminated first (:mod:`~wbc_modes.control.qp.reduce`):
ProxQP solves the small inequality-only QP in ``y`` (the default stack: the n_a torques instead of
n_v + 2 n_c + n_a variables with n_v + 2 n_c equalities) and ``x = x0 + T y`` is mapped back.  Everything else
is unchanged: the checks run on the full ``x`` against the full problem, failures save the full problem, the same
tolerances apply (to the reduced QP's residuals).

Fallback (in this order):
  1. ``fallback_tau`` given by the caller (or a function computing it on a failure) — the controller passes the
     paper's weighted pseudo-inverse torques ``τ_st = J_pqᵀ u_p`` (§VI-C, :func:`pseudo_inverse_torques`);
  2. otherwise the last accepted torques of the same contact configuration;
  3. otherwise zeros (passive).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Collection, Hashable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._validate import positive
from ...errors import ParameterError
from ._kernels import expand_checked, finite_problem, solution_residuals
from .problem import TorqueQPProblem
from .reduce import EqualityElimination, elimination_kind

__all__ = ["TorqueQP", "TorqueQPSolution", "pseudo_inverse_torques", "replay", "solve_torque_qp"]

Array = NDArray[np.float64]


class TorqueQPSolution(NamedTuple):
    """Result of one torque-QP solve (always usable: on failure it holds the fallback torques).

    Attributes:
        tau: Motor torques of the QP-controlled joints [N m] (n_a,).
        qdd: Generalised accelerations of the QP solution (passive ones on fallback) (n_v,).
        lam: Contact forces on the robot [N] (2 n_c,) (passive ones on fallback).
        ok: The QP solution passed every check.
        fallback: Which fallback was used: "" (none), "given", "previous" or "zero".
        status: ProxQP status name.
        dyn_residual: max |A x - b| of the QP solution [N, N m].
        ineq_violation: Largest inequality violation of the QP solution [N, N m].
        iterations: ProxQP iterations.
        solve_time: Wall time of update + solve [s].
        saved: Path of the saved failing problem ("" if none).
    """

    tau: Array
    qdd: Array
    lam: Array
    ok: bool
    fallback: str
    status: str
    dyn_residual: float
    ineq_violation: float
    iterations: int
    solve_time: float
    saved: str


class TorqueQP:
    """Solves :class:`TorqueQPProblem` s with proxsuite's dense ProxQP, one warm-started solver per contact set.

    For each new ``problem.key`` a ``proxqp.dense.QP`` is created, its settings (tolerances and
    ``WARM_START_WITH_PREVIOUS_RESULT``) set *before* ``init`` (changing them between ``init`` and the first
    ``solve`` crashes proxsuite 0.8), and ``init`` called once; later ticks call ``update(g, A, b)`` (the
    Hessian and the inequality matrix are constant per key unless ``varying`` says otherwise) and ``solve``,
    starting from the previous result.

    Args:
        eps_abs: ProxQP absolute tolerance.
        max_iter: ProxQP iteration limit.
        accept_tol: Accept a solution only if its dynamics residual (eq. 1) and its inequality violation are
            both ≤ this [N, N m].
        save_dir: Directory for failing problems (``None``: do not save).
        max_saved: Save at most this many failing problems per solver.
        preconditioner: Let ProxQP equilibrate the problem (Ruiz).  Off by default: on these problems
            (inertias from 3e-4 to 4 kg) the equilibrated problem took ~1000× more iterations.
        reduce: Eliminate the equalities and solve the reduced QP (module docstring); problems without
            equalities, or whose equalities are rank-deficient at a tick, are solved in full.
        warm_restart_iterations: A warm-started solve that needed more iterations than this is kept and its
            key's solver starts cold at the next tick (:attr:`n_warm_restarts` counts them): a warm start from a
            distant previous solution can leave ProxQP's proximal parameters where every following warm solve
            takes hundreds of iterations, while the same problem solved cold takes a handful.
    """

    def __init__(
        self,
        eps_abs: float = 1e-9,
        max_iter: int = 1000,
        accept_tol: float = 1e-6,
        save_dir: str | Path | None = None,
        max_saved: int = 20,
        preconditioner: bool = False,
        reduce: bool = True,
        warm_restart_iterations: int = 50,
    ) -> None:
        from .backend import load  # local: importing the package should not require the solver

        proxsuite = load()  # the portable build by default: bit-reproducible runs (backend.py)

        for name, v in (("eps_abs", eps_abs), ("accept_tol", accept_tol)):
            positive(v, f"TorqueQP.{name}")
        for name, v in (("max_iter", max_iter), ("warm_restart_iterations", warm_restart_iterations)):
            if isinstance(v, bool) or int(v) < 1:
                raise ParameterError(f"TorqueQP.{name} must be an integer >= 1, got {v!r}")
        self._proxsuite = proxsuite
        self.eps_abs = float(eps_abs)
        self.max_iter = int(max_iter)
        self.accept_tol = float(accept_tol)
        self.save_dir = Path(save_dir) if save_dir is not None else None
        self.max_saved = int(max_saved)
        self.preconditioner = bool(preconditioner)
        self.reduce = bool(reduce)
        self.warm_restart_iterations = int(warm_restart_iterations)
        if self.reduce:  # its compiled elimination, loaded now rather than at the first reduced solve (a tick)
            from . import _reduce_kernel  # noqa: F401
        self._qps: dict[Hashable, tuple[Any, tuple[int, int, int], bytes]] = {}  # solver, dims, the l, u it holds
        self._reduced: dict[Hashable, tuple[Any, EqualityElimination]] = {}  # reduced solver, its workspace
        self._last_tau: dict[Hashable, Array] = {}
        #: Counters: solves, fallbacks, inits (ProxQP objects created / re-initialised), saved problems, and
        #: solves done on the reduced QP.
        self.n_reduced = 0
        self.n_solves = 0
        self.n_fallbacks = 0
        self.n_cold_retries = 0  # failed warm solves solved again from a fresh solver
        self.n_warm_restarts = 0  # slow warm solves after which the key's solver started cold
        self.n_other_form = 0  # failed solves solved in the other form (reduced for full, full for reduced)
        self.n_inits = 0
        self.n_saved = 0
        self.saved_paths: list[Path] = []

    def held(self, key: Hashable) -> tuple[bool, bool]:
        """Whether this solver holds a warm ProxQP for ``key`` in the full and in the reduced form."""
        return key in self._qps, key in self._reduced

    def elimination(self, key: Hashable) -> EqualityElimination | None:
        """The reduced form's workspace of ``key`` (its last reduction), ``None`` if it holds none."""
        entry = self._reduced.get(key)
        return None if entry is None else entry[1]

    def proxqp(self, key: Hashable, reduced: bool = False) -> Any:
        """The warm ProxQP object this solver holds for ``key`` in that form (``None``: none), to inspect or to
        time its ``update`` and ``solve`` apart (``bench/bench_qp.py``)."""
        entry = (self._reduced if reduced else self._qps).get(key)
        return None if entry is None else entry[0]

    def reset(self) -> None:
        """Forget every solver and warm start (counters are kept)."""
        self._qps.clear()
        self._reduced.clear()
        self._last_tau.clear()

    def _forget(self, key: Hashable) -> None:
        """Drop the key's solvers (re-initialised on its next solve)."""
        self._qps.pop(key, None)
        self._reduced.pop(key, None)

    def _configured(self, n: int, n_eq: int, n_in: int) -> Any:
        """A ProxQP dense QP with this solver's settings (set before ``init``: proxsuite 0.8)."""
        ps = self._proxsuite
        qp = ps.proxqp.dense.QP(n, n_eq, n_in)
        s = qp.settings
        s.eps_abs = self.eps_abs
        s.eps_rel = 0.0
        s.max_iter = self.max_iter
        s.initial_guess = ps.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        s.verbose = False
        self.n_inits += 1
        return qp

    def _new_qp(self, problem: TorqueQPProblem) -> Any:
        qp = self._configured(problem.n, problem.n_eq, problem.n_in)
        qp.init(
            problem.H, problem.g, problem.A, problem.b, problem.C, problem.l, problem.u,
            compute_preconditioner=self.preconditioner,
        )
        return qp

    def _solve_full(self, problem: TorqueQPProblem, varying: Collection[str]) -> Any:
        """Update (or create) the key's full ProxQP and solve; returns the solver."""
        key = problem.key
        entry = self._qps.get(key)
        dims = (problem.n, problem.n_eq, problem.n_in)
        bounds = problem.l.tobytes() + problem.u.tobytes()  # the bounds the solver holds, bit for bit
        if entry is None or entry[1] != dims:
            qp = self._new_qp(problem)
            self._qps[key] = (qp, dims, bounds)
        else:
            qp, _, held = entry
            extra: dict[str, Array] = {}
            if varying:
                if "H" in varying:
                    extra["H"] = problem.H
                if "C" in varying:
                    extra["C"] = problem.C
            if bounds == held:  # (shapes fixed per key)
                qp.update(g=problem.g, A=problem.A, b=problem.b, **extra)
            else:  # e.g. new torque limits for this contact set: the solver must see them
                qp.update(g=problem.g, A=problem.A, b=problem.b, l=problem.l, u=problem.u, **extra)
                self._qps[key] = (qp, dims, bounds)
        qp.solve()
        return qp

    def _solve_reduced(self, problem: TorqueQPProblem) -> tuple[Any, EqualityElimination] | None:
        """Eliminate the equalities, update (or create) the key's reduced ProxQP and solve.

        Returns:
            ``(solver, workspace)``, or ``None`` if this problem cannot be reduced (then solve it in full).
        """
        key = problem.key
        entry = self._reduced.get(key)
        dims = (problem.n, problem.n_eq, problem.n_in)
        if entry is not None and entry[1].dims == dims:
            qp, el = entry
            if not el.reduce(problem):
                return None
            qp.update(H=el.H, g=el.g, C=el.C, l=el.l, u=el.u)
        else:
            if not elimination_kind(problem):
                return None
            el = EqualityElimination(problem)
            if not el.reduce(problem):
                return None
            qp = self._configured(el.n_y, 0, problem.n_in)
            qp.init(el.H, el.g, None, None, el.C, el.l, el.u, compute_preconditioner=self.preconditioner)
            self._reduced[key] = (qp, el)
        qp.solve()
        return qp, el

    def _attempt(self, problem: TorqueQPProblem, varying: Collection[str],
                 reduce: bool | None = None) -> tuple[Array | None, str, int, float, float]:
        """One ProxQP solve (warm if this key has a solver) and its checks on the full problem:
        ``(x or None, status name, iterations, dynamics residual, inequality violation)`` (residuals ``inf``
        without a finite ``x``).  A reduced solve's ``x`` is its workspace's buffer (valid until the key's next
        reduction: copy what is kept).

        ``reduce``: the form to solve (default: this solver's).
        """
        try:
            red = self._solve_reduced(problem) if (self.reduce if reduce is None else reduce) else None
            if red is not None:
                qp, el = red
                res_ = qp.results
                x = el.x
                finite, res, viol = expand_checked(el.E, res_.x, problem.A, problem.b, problem.C, problem.l,
                                                   problem.u, x)  # x = x0 + T y and both checks, compiled
                self.n_reduced += 1
            else:
                qp = self._solve_full(problem, varying)
                res_ = qp.results
                x = np.array(res_.x)
                finite = x.shape == (problem.n,) and bool(np.isfinite(x.sum()))
                res, viol = (solution_residuals(problem.A, problem.b, problem.C, problem.l, problem.u, x)
                             if finite else (math.inf, math.inf))
            info = res_.info
            return (x if finite else None), info.status.name, int(info.iter), res, viol
        except Exception as exc:  # noqa: BLE001 - a solver exception is a failed solve: the fallback handles it
            self._forget(problem.key)
            return None, f"EXCEPTION: {exc}", 0, math.inf, math.inf

    def _accepted(self, x: Array | None, status: str, res: float, viol: float) -> bool:
        """The solution passes: ProxQP solved it and its residuals on the full problem are within ``accept_tol``."""
        return x is not None and status == "PROXQP_SOLVED" and res <= self.accept_tol and viol <= self.accept_tol

    def solve(
        self,
        problem: TorqueQPProblem,
        fallback_tau: ArrayLike | Callable[[], ArrayLike] | None = None,
        *,
        varying: Collection[str] = (),
    ) -> TorqueQPSolution:
        """Solve ``problem`` (warm-started per ``problem.key``) and check the result.

        Args:
            problem: Built by :meth:`QPStack.build` (or loaded).
            fallback_tau: Torques to use if the QP fails (the paper's pseudo-inverse; see module docstring), or a
                function computing them, called only on a failure.
            varying: Which of ``"H"``, ``"C"`` change from tick to tick for one key (the solver then passes
                them to ``update``; by default they are taken as constant per key, as the default stack's are).
                ``g``, ``A``, ``b`` are always updated and ``l``, ``u`` whenever they changed.  (The reduced QP
                depends on every matrix: it is always updated in full.)

        Returns:
            The solution; on failure ``ok=False`` and ``tau`` holds the fallback.  A warm-started solve that
            fails its checks is tried once more from a fresh (cold) solver before falling back
            (:attr:`n_cold_retries` counts them): ProxQP warm-started from a distant previous solution can
            report a feasible problem as primal infeasible.  A solve that still fails is tried in the
            other form (the reduced QP for the full one, the full for the reduced; :attr:`n_other_form`
            counts the ones it solved): ProxQP's path on a hard problem depends on rounding, and on random
            problems with a binding torque limit 3–4 of 200 failed in the full form with every proxsuite
            build, which ones depending on the build, 0–1 in the reduced form, none in both.
        """
        t0 = time.perf_counter()
        key = problem.key
        warm = key in (self._reduced if self.reduce else self._qps)
        if not _finite(problem):  # a broken tick: ProxQP would iterate on NaN to its limit (seconds), then fail
            x, status, iters, res, viol, ok = None, NON_FINITE, 0, float("inf"), float("inf"), False
            warm = False
        else:
            x, status, iters, res, viol = self._attempt(problem, varying)
            ok = self._accepted(x, status, res, viol)
        if not ok and warm:  # a warm start can mislead ProxQP (e.g. "primal infeasible"): once more, cold
            self._forget(key)
            self.n_cold_retries += 1
            x, status, iters, res, viol = self._attempt(problem, varying)
            ok = self._accepted(x, status, res, viol)
        if not ok and status != NON_FINITE and (self.reduce or elimination_kind(problem)):  # its other form, cold
            self._forget(key)
            x2, status2, iters2, res2, viol2 = self._attempt(problem, varying, reduce=not self.reduce)
            ok2 = self._accepted(x2, status2, res2, viol2)
            self._forget(key)  # next tick starts cold in this solver's own form
            if ok2:
                self.n_other_form += 1
                x, status, iters, res, viol, ok = x2, status2, iters + iters2, res2, viol2, ok2
        dt = time.perf_counter() - t0
        self.n_solves += 1
        if ok and x is not None:
            if warm and iters > self.warm_restart_iterations:  # a slow warm start: the next tick starts cold
                self._forget(key)
                self.n_warm_restarts += 1
            n_v, n_w = problem.n_v, problem.n_v + 2 * problem.n_c  # x = [v̇, λ, τ]
            tau = x[n_w:].copy()
            self._last_tau[key] = tau
            return TorqueQPSolution(tau, x[:n_v].copy(), x[n_v:n_w].copy(), True, "", status, res, viol, iters, dt,
                                    "")
        # ---- failure: fallback, count, save, and re-initialise this key's solver next time
        self.n_fallbacks += 1
        self._forget(key)
        if callable(fallback_tau):
            fallback_tau = fallback_tau()
        if fallback_tau is not None:
            tau, which = np.array(fallback_tau, dtype=np.float64).reshape(problem.n_a), "given"
        elif key in self._last_tau:
            tau, which = self._last_tau[key].copy(), "previous"
        else:
            tau, which = np.zeros(problem.n_a), "zero"
        saved = ""
        if self.save_dir is not None and self.n_saved < self.max_saved:
            path = self.save_dir / f"torque_qp_fail_{self.n_fallbacks:05d}.npz"
            problem.save(path, status=status, dyn_residual=res, ineq_violation=viol)
            self.n_saved += 1
            self.saved_paths.append(path)
            saved = str(path)
        return TorqueQPSolution(
            tau, problem.qdd_passive.copy(), problem.lam_passive.copy(), False, which, status, res, viol, iters,
            dt, saved,
        )


def solve_torque_qp(problem: TorqueQPProblem, **kwargs: object) -> TorqueQPSolution:
    """Solve one problem with a fresh :class:`TorqueQP` (keyword arguments go to its constructor)."""
    return TorqueQP(**kwargs).solve(problem)  # type: ignore[arg-type]


#: The status of a problem with NaN / inf in its data: not sent to ProxQP (see :meth:`TorqueQP.solve`).
NON_FINITE = "NON_FINITE_DATA"


def _finite(problem: TorqueQPProblem) -> bool:
    """No NaN / inf in the problem's data (infinite bounds allowed): one compiled pass over its arrays."""
    return bool(finite_problem(problem.H, problem.g, problem.A, problem.b, problem.C, problem.l, problem.u))


def replay(path: str | Path, **kwargs: object) -> tuple[TorqueQPSolution, dict[str, object]]:
    """Re-solve a problem saved by :class:`TorqueQP` (cold, with a fresh solver).

    Args:
        path: The ``.npz`` file.
        **kwargs: :class:`TorqueQP` settings (e.g. a looser ``eps_abs`` to investigate).

    Returns:
        ``(solution, metadata)`` where the metadata holds the status and residuals recorded at failure time.
    """
    problem, meta = TorqueQPProblem.load(path)
    kwargs.setdefault("save_dir", None)
    return TorqueQP(**kwargs).solve(problem), meta  # type: ignore[arg-type]


def pseudo_inverse_torques(dp_dq: ArrayLike, u_p: ArrayLike) -> Array:
    """The paper's stance torques τ_st = J_pqᵀ u_p (§VI-C), with ṗ = J_pq q̇_st.

    ``J_pq = ∂p/∂q`` is the closed-chain Jacobian of a diagonal pair's leg coordinates p = [α_h, r_h, α_f, r_f]
    (relative to the ground through both feet, :meth:`wbc_modes.JointSprings.pair_geometry`).  On the motions
    the contact admits (feet fixed) these torques give the trunk exactly the reduced model's wrench Hᵀ u_p
    (eq. 7); a test checks it by finite differences on the robot.

    Args:
        dp_dq: J_pq (4, n_a) over the pair's joints [hind hip, hind knee, front hip, front knee].
        u_p: Reduced-model leg actuation (4,) [N m, N, N m, N] (eq. 16).

    Returns:
        Motor torques (n_a,) [N m].
    """
    return np.asarray(dp_dq, dtype=np.float64).T @ np.asarray(u_p, dtype=np.float64)
