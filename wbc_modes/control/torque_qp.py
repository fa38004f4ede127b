"""Torque QP on the full rigid-body dynamics: realise the mode controller's trunk wrench (paper §V-B remark,
§VI-A, eqs. 1, 8, 16).

The mode controller (eq. 16) asks for a generalised force ``w = u_st + u_in`` on the trunk coordinates
``x_b = [x, z, φ]`` *on top of* what gravity and the springs already do.  On the full robot the stance legs'
motors realise it through this QP, solved with proxsuite's dense ProxQP:

Decision variables ``x = [v̇ (n_v), λ (2 n_c), τ (n_a)]``: generalised accelerations, the planar ground
reaction forces on the robot of the stance feet ``λ = [λ_x,1, λ_z,1, λ_x,2, λ_z,2, ...]`` (world frame) and
the motor torques of the stance-leg joints (the swing legs' torques, the springs and the joint friction are
known inputs, collected in ``f_known``).

Equalities (eq. 1 and the no-slip condition)::

    M v̇ - J_cᵀ λ - S_aᵀ τ = f_known - h(q, v)          (n_v rows; h = Coriolis + gravity)
    J_c v̇                  = -J̇_c v                    (2 n_c rows; stance feet do not accelerate)

Inequalities, on the *total* ground force (springs + controller, §VI-A, μ = 0.8 from the planning margin)::

    |λ_x,i| <= μ λ_z,i,   λ_z,i >= f_z,min,   -τ_max <= τ <= τ_max

Objective.  Let ``(v̇_p, λ_p)`` be the *passive* solution (same dynamics with ``τ = 0``: what the springs and
gravity do alone).  Then::

    ½‖M_b (v̇_b - v̇_b,p) - w‖²_{W_task}                 achieve the wrench on the trunk (lumped inertia M_b)
  + ½ w_f (λ - λ_p)ᵀ A (λ - λ_p)                     the paper's A-weighting: small controller tangential forces
  + ½ w_τ ‖τ‖² + ½ w_q̈ ‖v̇‖²                          small torques, regularisation

With ``w = 0`` and a passive motion inside the friction cone the optimum is ``τ = 0`` exactly: the QP adds no
template matching, in the spirit of "u_p → 0 on the mode" (§V-B).  ``A = diag(1, 1e-3)`` per foot as in eq. (16)'s
weight ``W = J_xp⁻¹ A J_xp⁻ᵀ``.

Building is separate from solving (like pink's ``build_ik`` / ``solve_ik``): :class:`TorqueQPBuilder` fills a
:class:`TorqueQPProblem` (plain matrices, inspectable, savable); :class:`TorqueQP` solves it with one ProxQP
object per contact configuration (``init`` once, then ``update`` + warm-started ``solve``), checks every
result (solver status, dynamics residual, constraint violation) and on failure returns a documented fallback,
counts it and saves the problem to an ``.npz`` that :func:`replay` re-solves.

Fallback (in this order):
  1. ``fallback_tau`` given by the caller (or a function computing it on a failure) — the controller passes the
     paper's weighted pseudo-inverse torques ``τ_st = J_pqᵀ u_p`` (§VI-C, :func:`pseudo_inverse_torques`);
  2. otherwise the last accepted torques of the same contact configuration;
  3. otherwise zeros (passive).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import positive
from ..errors import ParameterError, QPError

__all__ = [
    "TorqueQP",
    "TorqueQPBuilder",
    "TorqueQPProblem",
    "TorqueQPSolution",
    "TorqueQPWeights",
    "build_torque_qp",
    "pseudo_inverse_torques",
    "replay",
    "solve_torque_qp",
]

Array = NDArray[np.float64]

_INF = 1e20  # proxsuite's "no bound"


@dataclass(frozen=True)
class TorqueQPWeights:
    """Objective weights of the torque QP (all >= 0).

    Attributes:
        task: Per-axis weight of the trunk-wrench error [1/N², 1/N², 1/(N m)²] for (x, z, φ).
        force: Weight of the controller part of the contact forces, w_f [1/N²].
        force_axes: The paper's A-weighting per foot (tangential, normal), eq. (16): (1, 1e-3).
        torque: Weight of the motor torques, w_τ [1/(N m)²].
        qdd: Regularisation of the accelerations, w_q̈ (keeps the Hessian positive definite).
    """

    task: tuple[float, float, float] = (1.0, 1.0, 100.0)
    force: float = 1e-2
    force_axes: tuple[float, float] = (1.0, 1e-3)
    torque: float = 1e-3
    qdd: float = 1e-8

    def __post_init__(self) -> None:
        vals = [*self.task, self.force, *self.force_axes, self.torque, self.qdd]
        if len(self.task) != 3 or len(self.force_axes) != 2:
            raise ParameterError("TorqueQPWeights.task needs 3 entries and force_axes 2")
        if not all(np.isfinite(v) and v >= 0 for v in vals):
            raise ParameterError(f"TorqueQPWeights must be finite and >= 0, got {self!r}")


@dataclass
class TorqueQPProblem:
    """One torque QP in ProxQP's dense form: min ½xᵀHx + gᵀx s.t. Ax = b, l <= Cx <= u.

    ``x = [v̇ (n_v), λ (2 n_c), τ (n_a)]`` (see the module docstring).  Besides the QP matrices it keeps the
    data needed to check a solution against the full dynamics, so a saved problem is self-contained.

    Attributes:
        H, g: Cost (n, n), (n,).
        A, b: Equalities (n_eq, n), (n_eq,): dynamics (eq. 1) then no-slip rows.
        C, l, u: Inequalities (n_in, n), (n_in,), (n_in,): friction cone rows (2 per foot), normal-force
            rows (1 per foot), torque-limit rows (1 per actuated joint).
        n_v: Number of generalised velocities.
        n_c: Number of stance feet (each contributes a planar force [λ_x, λ_z]).
        n_a: Number of QP-controlled motor torques.
        key: Contact configuration this problem belongs to (e.g. the tuple of stance feet).
        actuated_idx: Indices in v of the QP-controlled joints (n_a,).
        wrench: Desired trunk wrench w = u_st + u_in [N, N, N m] (3,).
        qdd_passive, lam_passive: Passive solution (τ = 0) [m/s², rad/s²], [N].
        mu: Friction coefficient of the cone.
        fz_min: Minimum normal force [N].
        tau_max: Torque limits [N m] (n_a,).
    """

    H: Array
    g: Array
    A: Array
    b: Array
    C: Array
    l: Array
    u: Array
    n_v: int
    n_c: int
    n_a: int
    key: Hashable = ()
    actuated_idx: Array = field(default_factory=lambda: np.zeros(0, dtype=int))
    wrench: Array = field(default_factory=lambda: np.zeros(3))
    qdd_passive: Array = field(default_factory=lambda: np.zeros(0))
    lam_passive: Array = field(default_factory=lambda: np.zeros(0))
    mu: float = 0.8
    fz_min: float = 0.0
    tau_max: Array = field(default_factory=lambda: np.zeros(0))

    # ------------------------------------------------------------------ layout
    @property
    def n(self) -> int:
        """Number of decision variables."""
        return self.n_v + 2 * self.n_c + self.n_a

    @property
    def n_eq(self) -> int:
        return self.A.shape[0]

    @property
    def n_in(self) -> int:
        return self.C.shape[0]

    @property
    def sl_qdd(self) -> slice:
        return slice(0, self.n_v)

    @property
    def sl_lam(self) -> slice:
        return slice(self.n_v, self.n_v + 2 * self.n_c)

    @property
    def sl_tau(self) -> slice:
        return slice(self.n_v + 2 * self.n_c, self.n)

    def split(self, x: ArrayLike) -> tuple[Array, Array, Array]:
        """``(v̇, λ, τ)`` views of a solution vector."""
        xx = np.asarray(x, dtype=np.float64)
        return xx[self.sl_qdd], xx[self.sl_lam], xx[self.sl_tau]

    def variable_names(self) -> list[str]:
        """Human-readable names of the decision variables, in order."""
        names = [f"qdd[{i}]" for i in range(self.n_v)]
        for i in range(self.n_c):
            names += [f"lam_x[{i}]", f"lam_z[{i}]"]
        names += [f"tau[{int(j)}]" for j in self.actuated_idx]
        return names

    # ------------------------------------------------------------------ checks
    def dynamics_residual(self, x: ArrayLike) -> float:
        """max |A x - b|: full dynamics (eq. 1) and no-slip rows [N, N m, m/s²]."""
        return float(np.max(np.abs(self.A @ np.asarray(x, dtype=np.float64) - self.b), initial=0.0))

    def inequality_violation(self, x: ArrayLike) -> float:
        """Largest violation of l <= C x <= u (0 when feasible) [N, N m]."""
        cx = self.C @ np.asarray(x, dtype=np.float64)
        return float(max(np.max(self.l - cx, initial=0.0), np.max(cx - self.u, initial=0.0), 0.0))

    def cost(self, x: ArrayLike) -> float:
        """Objective value ½xᵀHx + gᵀx."""
        xx = np.asarray(x, dtype=np.float64)
        return float(0.5 * xx @ self.H @ xx + self.g @ xx)

    def copy(self) -> TorqueQPProblem:
        """Deep copy (the builder reuses its buffers every tick)."""
        kw: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            kw[f.name] = v.copy() if isinstance(v, np.ndarray) else v
        return TorqueQPProblem(**kw)

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path, **meta: object) -> Path:
        """Write the problem (and optional scalar/array metadata, e.g. the failed status) to ``path`` (.npz)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        data: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "key":
                data["key"] = np.array(repr(v))
            else:
                data[f.name] = np.asarray(v)
        for k, v in meta.items():
            data[f"meta_{k}"] = np.asarray(v)
        np.savez(path, **data)
        return path

    @classmethod
    def load(cls, path: str | Path) -> tuple[TorqueQPProblem, dict[str, object]]:
        """Read a problem written by :meth:`save`; returns ``(problem, metadata)``."""
        try:
            with np.load(Path(path), allow_pickle=False) as z:
                kw: dict[str, Any] = {}
                for f in fields(cls):
                    v = z[f.name]
                    if f.name in ("n_v", "n_c", "n_a"):
                        kw[f.name] = int(v)
                    elif f.name in ("mu", "fz_min"):
                        kw[f.name] = float(v)
                    elif f.name == "key":
                        kw[f.name] = str(v)
                    elif f.name == "actuated_idx":
                        kw[f.name] = np.asarray(v, dtype=int)
                    else:
                        kw[f.name] = np.asarray(v, dtype=np.float64)
                meta = {k[5:]: z[k][()] for k in z.files if k.startswith("meta_")}
        except (OSError, KeyError, ValueError) as exc:
            raise QPError(f"cannot load a torque QP from {str(path)!r}: {exc}") from exc
        return cls(**kw), meta


class TorqueQPBuilder:
    """Builds :class:`TorqueQPProblem` s, reusing preallocated buffers per contact configuration.

    The parts that only depend on the contact configuration (the Hessian, the inequality matrix and
    bounds) are built once per ``key``; every tick only ``g``, ``A``, ``b`` and the passive solution
    are refilled.

    Args:
        M_b: Lumped trunk inertia diag(m, m, I_b) used to turn the wrench into an acceleration (3, 3)
            [kg, kg, kg m²] (§VI-A: ≈ diag(4.3, 4.3, 0.1)).
        base_idx: Indices in v of the trunk coordinates (x, z, φ).
        mu: Friction coefficient of the linearised cone (§VI-A planning margin: 0.8).
        fz_min: Minimum normal force of every stance foot [N] (≥ 0).
        fz_max: Maximum normal force [N] (``inf``: none).
        weights: Objective weights.
    """

    def __init__(
        self,
        M_b: ArrayLike,
        base_idx: Sequence[int] = (0, 1, 2),
        mu: float = 0.8,
        fz_min: float = 8.0,
        fz_max: float = np.inf,
        weights: TorqueQPWeights | None = None,
    ) -> None:
        Mb = np.asarray(M_b, dtype=np.float64)
        if Mb.shape != (3, 3) or not np.all(np.isfinite(Mb)):
            raise ParameterError(f"M_b must be a finite (3, 3) matrix, got shape {Mb.shape}")
        mu = positive(mu, "mu")
        fz_min = positive(fz_min, "fz_min [N]", allow_zero=True)
        if not fz_max > fz_min:
            raise ParameterError(f"fz_max must exceed fz_min = {fz_min} [N], got {fz_max!r}")
        self.M_b = Mb
        self.base_idx = np.asarray(base_idx, dtype=int)
        if self.base_idx.shape != (3,):
            raise ParameterError(f"base_idx must list 3 indices (x, z, phi), got {base_idx!r}")
        self.mu = float(mu)
        self.fz_min = float(fz_min)
        self.fz_max = float(fz_max)
        self.weights = weights if weights is not None else TorqueQPWeights()
        self._cache: dict[Hashable, TorqueQPProblem] = {}
        self._kkt: dict[Hashable, tuple[Array, Array]] = {}
        self._WM = np.diag(self.weights.task) @ Mb  # W_task M_b

    def _allocate(self, key: Hashable, n_v: int, n_c: int, actuated_idx: Array, tau_max: Array) -> TorqueQPProblem:
        n_a = actuated_idx.size
        n = n_v + 2 * n_c + n_a
        n_eq = n_v + 2 * n_c
        n_in = 3 * n_c + n_a
        w = self.weights
        H = np.zeros((n, n))
        # task: ½‖M_b v̇_b - (M_b v̇_b,p + w)‖²_W  ->  M_bᵀ W M_b on the base block
        bi = self.base_idx
        H[np.ix_(bi, bi)] += self.M_b.T @ self._WM
        H[np.arange(n_v), np.arange(n_v)] += w.qdd
        ia = np.arange(n_v, n_v + 2 * n_c)
        H[ia, ia] += w.force * np.tile(np.asarray(w.force_axes, dtype=np.float64), n_c)
        it = np.arange(n_v + 2 * n_c, n)
        H[it, it] += w.torque
        A = np.zeros((n_eq, n))
        for j, col in enumerate(actuated_idx):  # -S_aᵀ: constant
            A[int(col), n_v + 2 * n_c + j] = -1.0
        C = np.zeros((n_in, n))
        l = np.full(n_in, -_INF)
        u = np.full(n_in, _INF)
        for i in range(n_c):
            jx, jz = n_v + 2 * i, n_v + 2 * i + 1
            C[2 * i, jx], C[2 * i, jz] = 1.0, -self.mu  # λx - μλz <= 0
            C[2 * i + 1, jx], C[2 * i + 1, jz] = -1.0, -self.mu  # -λx - μλz <= 0
            u[2 * i] = u[2 * i + 1] = 0.0
            C[2 * n_c + i, jz] = 1.0
            l[2 * n_c + i] = self.fz_min
            u[2 * n_c + i] = min(self.fz_max, _INF)
        for j in range(n_a):
            C[3 * n_c + j, n_v + 2 * n_c + j] = 1.0
            l[3 * n_c + j] = -tau_max[j]
            u[3 * n_c + j] = tau_max[j]
        prob = TorqueQPProblem(
            H=H, g=np.zeros(n), A=A, b=np.zeros(n_eq), C=C, l=l, u=u, n_v=n_v, n_c=n_c, n_a=n_a, key=key,
            actuated_idx=actuated_idx.copy(), wrench=np.zeros(3), qdd_passive=np.zeros(n_v),
            lam_passive=np.zeros(2 * n_c), mu=self.mu, fz_min=self.fz_min, tau_max=tau_max.copy(),
        )
        kkt = np.zeros((n_eq, n_eq))
        self._kkt[key] = (kkt, np.zeros(n_eq))
        self._cache[key] = prob
        return prob

    def build(
        self,
        M: ArrayLike,
        nle: ArrayLike,
        J: ArrayLike,
        Jdot_v: ArrayLike,
        f_known: ArrayLike,
        actuated_idx: ArrayLike,
        wrench: ArrayLike,
        tau_max: ArrayLike,
        key: Hashable = None,
    ) -> TorqueQPProblem:
        """Fill the QP of one tick: eq. (1) dynamics and no-slip equalities, the friction cone, the trunk-wrench
        objective of eq. (16) (see the module docstring).

        Args:
            M: Joint-space inertia M(q) (n_v, n_v).
            nle: Nonlinear effects h(q, v) = C(q, v) v + g(q) (n_v,) [N, N m].
            J: Stacked planar contact Jacobians of the stance feet, rows (x, z) per foot (2 n_c, n_v).
            Jdot_v: J̇ v of the same feet (2 n_c,) [m/s²].
            f_known: Known generalised forces: spring torques -∂U_k/∂q, joint friction and the swing legs'
                motor torques, on their joint rows (n_v,) [N m].
            actuated_idx: Indices in v of the QP-controlled motor torques (n_a,).
            wrench: Desired trunk wrench w = u_st + u_in (eq. 16) [N, N, N m].
            tau_max: Torque limits of those joints [N m] (n_a,).
            key: Contact configuration (default: ``(n_c, tuple(actuated_idx))``).

        Returns:
            The problem, in buffers reused by the next call with the same ``key`` (use ``.copy()`` to keep it).
        """
        M = np.asarray(M, dtype=np.float64)
        J = np.asarray(J, dtype=np.float64)
        n_v = M.shape[0]
        if M.shape != (n_v, n_v) or J.ndim != 2 or J.shape[1] != n_v or J.shape[0] % 2:
            raise ParameterError(f"M must be (n_v, n_v) and J (2 n_c, n_v); got M {M.shape}, J {J.shape}")
        n_c = J.shape[0] // 2
        act = np.asarray(actuated_idx, dtype=int)
        if key is None:
            key = (n_c, tuple(int(i) for i in act))
        prob = self._cache.get(key)
        tmax = np.broadcast_to(np.asarray(tau_max, dtype=np.float64), act.shape)
        if prob is None or prob.n_v != n_v or prob.n_c != n_c or not np.array_equal(prob.actuated_idx, act):
            prob = self._allocate(key, n_v, n_c, act, np.array(tmax))
        elif not np.array_equal(prob.tau_max, tmax):
            prob.tau_max[:] = tmax
            prob.l[3 * n_c:] = -tmax
            prob.u[3 * n_c:] = tmax
        rhs_dyn = np.asarray(f_known, dtype=np.float64) - np.asarray(nle, dtype=np.float64)
        jdv = np.asarray(Jdot_v, dtype=np.float64)
        nl = 2 * n_c
        # equalities (eq. 1 + no slip); the -S_aᵀ block is constant
        A = prob.A
        A[:n_v, :n_v] = M
        A[:n_v, n_v:n_v + nl] = -J.T
        A[n_v:, :n_v] = J
        prob.b[:n_v] = rhs_dyn
        prob.b[n_v:] = -jdv
        # passive solution (τ = 0): [[M, -Jᵀ], [J, 0]] [v̇; λ] = [f - h; -J̇v]
        kkt, rhs = self._kkt[key]
        kkt[:n_v, :n_v] = M
        kkt[:n_v, n_v:] = -J.T
        kkt[n_v:, :n_v] = J
        rhs[:n_v] = rhs_dyn
        rhs[n_v:] = -jdv
        try:
            sol = np.linalg.solve(kkt, rhs)
        except np.linalg.LinAlgError:  # singular contact Jacobian: least squares
            sol = np.linalg.lstsq(kkt, rhs, rcond=None)[0]
        prob.qdd_passive[:] = sol[:n_v]
        prob.lam_passive[:] = sol[n_v:]
        w = np.asarray(wrench, dtype=np.float64)
        prob.wrench[:] = w
        # linear cost: task target M_b v̇_b,p + w, force target λ_p
        g = prob.g
        g[:] = 0.0
        target = self.M_b @ sol[:n_v][self.base_idx] + w
        g[self.base_idx] = -self.M_b.T @ (np.asarray(self.weights.task) * target)
        ia = slice(n_v, n_v + nl)
        g[ia] = -prob.H[ia, ia].diagonal() * prob.lam_passive
        return prob


def build_torque_qp(
    M: ArrayLike,
    nle: ArrayLike,
    J: ArrayLike,
    Jdot_v: ArrayLike,
    f_known: ArrayLike,
    actuated_idx: ArrayLike,
    wrench: ArrayLike,
    tau_max: ArrayLike,
    M_b: ArrayLike,
    *,
    base_idx: Sequence[int] = (0, 1, 2),
    mu: float = 0.8,
    fz_min: float = 8.0,
    weights: TorqueQPWeights | None = None,
    key: Hashable = None,
) -> TorqueQPProblem:
    """One-shot :class:`TorqueQPBuilder` (for inspection and tests; the controller keeps a builder).

    Arguments as :meth:`TorqueQPBuilder.build` and the builder's constructor.  Returns an owned problem.
    """
    b = TorqueQPBuilder(M_b, base_idx=base_idx, mu=mu, fz_min=fz_min, weights=weights)
    return b.build(M, nle, J, Jdot_v, f_known, actuated_idx, wrench, tau_max, key=key).copy()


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
    Hessian and the inequalities are constant per key) and ``solve``, starting from the previous result.

    Args:
        eps_abs: ProxQP absolute tolerance.
        max_iter: ProxQP iteration limit.
        residual_tol: Accept a solution only if its dynamics residual ≤ this [N, N m].
        ineq_tol: ... and its inequality violation ≤ this [N, N m].
        save_dir: Directory for failing problems (``None``: do not save).
        max_saved: Save at most this many failing problems per solver.
        preconditioner: Let ProxQP equilibrate the problem (Ruiz).  Off by default: on these problems
            (inertias from 3e-4 to 4 kg) the equilibrated problem took ~1000× more iterations.
    """

    def __init__(
        self,
        eps_abs: float = 1e-9,
        max_iter: int = 1000,
        residual_tol: float = 1e-6,
        ineq_tol: float = 1e-6,
        save_dir: str | Path | None = None,
        max_saved: int = 20,
        preconditioner: bool = False,
    ) -> None:
        import proxsuite  # local: importing the package should not require the solver

        for name, v in (("eps_abs", eps_abs), ("residual_tol", residual_tol), ("ineq_tol", ineq_tol)):
            positive(v, f"TorqueQP.{name}")
        if int(max_iter) < 1:
            raise ParameterError(f"TorqueQP.max_iter must be >= 1, got {max_iter!r}")
        self._proxsuite = proxsuite
        self.eps_abs = float(eps_abs)
        self.max_iter = int(max_iter)
        self.residual_tol = float(residual_tol)
        self.ineq_tol = float(ineq_tol)
        self.save_dir = Path(save_dir) if save_dir is not None else None
        self.max_saved = int(max_saved)
        self.preconditioner = bool(preconditioner)
        self._qps: dict[Hashable, tuple[Any, tuple[int, int, int], Array]] = {}  # solver, dims, [l, u] it holds
        self._last_tau: dict[Hashable, Array] = {}
        #: Counters: solves, fallbacks, inits (ProxQP objects created / re-initialised), saved problems.
        self.n_solves = 0
        self.n_fallbacks = 0
        self.n_inits = 0
        self.n_saved = 0
        self.saved_paths: list[Path] = []

    def reset(self) -> None:
        """Forget every solver and warm start (counters are kept)."""
        self._qps.clear()
        self._last_tau.clear()

    def _new_qp(self, problem: TorqueQPProblem):
        ps = self._proxsuite
        qp = ps.proxqp.dense.QP(problem.n, problem.n_eq, problem.n_in)
        s = qp.settings
        s.eps_abs = self.eps_abs
        s.eps_rel = 0.0
        s.max_iter = self.max_iter
        s.initial_guess = ps.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT  # before init (proxsuite 0.8)
        s.verbose = False
        qp.init(
            problem.H, problem.g, problem.A, problem.b, problem.C, problem.l, problem.u,
            compute_preconditioner=self.preconditioner,
        )
        self.n_inits += 1
        return qp

    def solve(
        self, problem: TorqueQPProblem, fallback_tau: ArrayLike | Callable[[], ArrayLike] | None = None
    ) -> TorqueQPSolution:
        """Solve ``problem`` (warm-started per ``problem.key``) and check the result.

        Args:
            problem: Built by :class:`TorqueQPBuilder`.
            fallback_tau: Torques to use if the QP fails (the paper's pseudo-inverse; see module docstring), or a
                function computing them, called only on a failure.

        Returns:
            The solution; on failure ``ok=False`` and ``tau`` holds the fallback.
        """
        t0 = time.perf_counter()
        key = problem.key
        entry = self._qps.get(key)
        dims = (problem.n, problem.n_eq, problem.n_in)
        status = "PROXQP_NOT_RUN"
        iters = 0
        x = None
        try:
            if entry is None or entry[1] != dims:
                qp = self._new_qp(problem)
                self._qps[key] = (qp, dims, np.concatenate([problem.l, problem.u]))
            else:
                qp, _, bounds = entry
                if np.array_equal(bounds[: problem.n_in], problem.l) and np.array_equal(bounds[problem.n_in:], problem.u):
                    qp.update(g=problem.g, A=problem.A, b=problem.b)
                else:  # e.g. new torque limits for this contact set: the solver must see them
                    qp.update(g=problem.g, A=problem.A, b=problem.b, l=problem.l, u=problem.u)
                    bounds[: problem.n_in], bounds[problem.n_in:] = problem.l, problem.u
            qp.solve()
            status = qp.results.info.status.name
            iters = int(qp.results.info.iter)
            x = np.array(qp.results.x)
        except Exception as exc:  # noqa: BLE001 - a solver exception is a failed solve: the fallback handles it
            status = f"EXCEPTION: {exc}"
            self._qps.pop(key, None)
        dt = time.perf_counter() - t0
        self.n_solves += 1
        if x is not None and x.shape == (problem.n,) and np.all(np.isfinite(x)):
            res = problem.dynamics_residual(x)
            viol = problem.inequality_violation(x)
        else:
            res = viol = float("inf")
        ok = status == "PROXQP_SOLVED" and res <= self.residual_tol and viol <= self.ineq_tol
        if ok and x is not None:
            qdd, lam, tau = problem.split(x)
            tau = tau.copy()
            self._last_tau[key] = tau
            return TorqueQPSolution(tau, qdd.copy(), lam.copy(), True, "", status, res, viol, iters, dt, "")
        # ---- failure: fallback, count, save, and re-initialise this key's solver next time
        self.n_fallbacks += 1
        self._qps.pop(key, None)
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
