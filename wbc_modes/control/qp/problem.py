"""Per-tick inputs, the passive solution and the assembled problem of the torque QP (paper eq. 1).

:class:`QPInputs` collects what the controller measures each tick; :func:`solve_passive` gives the motion the
springs and gravity produce alone (``τ = 0``), which the default tasks measure the controller's effect against;
:class:`TorqueQPProblem` is the assembled QP in ProxQP's dense form (plain matrices: inspectable, savable,
replayable).
"""

from __future__ import annotations

import functools
from collections.abc import Hashable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import QPError
from ._kernels import passive_kkt_solve
from .layout import QPLayout

__all__ = ["PassiveSolution", "QPInputs", "TorqueQPProblem", "solve_passive"]

Array = NDArray[np.float64]


class QPInputs(NamedTuple):
    """What one tick of the torque QP depends on.

    Attributes:
        M: Joint-space inertia M(q) (n_v, n_v) [kg, kg m, kg m²].
        h: Nonlinear effects h(q, v) = C(q, v) v + g(q) (n_v,) [N, N m].
        J: Stacked planar contact Jacobians of the stance feet, rows (x, z) per foot (2 n_c, n_v).
        Jdot_v: J̇ v of the same feet (2 n_c,) [m/s²].
        f_known: Known generalised forces: spring torques -∂U_k/∂q, joint friction and the swing legs' motor
            torques, on their joint rows (n_v,) [N, N m].
        actuated_idx: Indices in v of the QP-controlled motor torques (n_a,).
        wrench: Desired trunk wrench w = u_st + u_in (eq. 16) [N, N, N m] (3,).
        tau_max: Torque limits of those joints [N m] (n_a,) or a scalar.
        key: Contact configuration (default: ``(n_c, tuple(actuated_idx))``); the constant blocks and the
            warm-started solver are kept per key.
        momentum: ``(arms, rate)``: the moment arms of the contact forces about the centre of mass (2 n_c,) [m]
            and a target rate of the robot's pitch angular momentum [N m]
            (:class:`~wbc_modes.control.qp.tasks.LandingMomentumTask`; None: no target this tick).
    """

    M: ArrayLike
    h: ArrayLike
    J: ArrayLike
    Jdot_v: ArrayLike
    f_known: ArrayLike
    actuated_idx: ArrayLike
    wrench: ArrayLike
    tau_max: ArrayLike
    key: Hashable = None
    momentum: tuple[ArrayLike, float] | None = None


class PassiveSolution(NamedTuple):
    """The motion without motor torques: eq. (1) with ``τ = 0`` and the stance feet fixed.

    Attributes:
        qdd: Passive accelerations v̇_p (n_v,) [m/s², rad/s²].
        lam: Passive contact forces λ_p (2 n_c,) [N].
    """

    qdd: Array
    lam: Array


def solve_passive(M: Array, h: Array, J: Array, Jdot_v: Array, f_known: Array,
                  kkt: Array | None = None, rhs: Array | None = None) -> Array:
    """Solve eq. (1) with ``τ = 0`` and no slip: ``[[M, -Jᵀ], [J, 0]] [v̇; λ] = [f_known - h; -J̇v]``.

    Args:
        M: Mass matrix, as in :class:`QPInputs`.
        h: Nonlinear effects, as in :class:`QPInputs`.
        J: Contact Jacobian, as in :class:`QPInputs`.
        Jdot_v: J̇ v, as in :class:`QPInputs`.
        f_known: Known external forces, as in :class:`QPInputs`.
        kkt: Optional preallocated KKT buffer (n_v + 2 n_c, n_v + 2 n_c).
        rhs: Optional preallocated right-hand side (n_v + 2 n_c,).

    Returns:
        ``[v̇_p; λ_p]`` (n_v + 2 n_c,); least squares when the contact Jacobian is singular.
    """
    n_v = M.shape[0]
    m = n_v + J.shape[0]
    if kkt is not None and rhs is not None:  # the loop's buffers: filled and solved in one compiled call
        try:
            return passive_kkt_solve(M, h, J, Jdot_v, f_known, kkt, rhs)
        except np.linalg.LinAlgError:  # singular contact Jacobian: least squares
            return np.linalg.lstsq(kkt, rhs, rcond=None)[0]
    if kkt is None:
        kkt = np.zeros((m, m))
    if rhs is None:
        rhs = np.zeros(m)
    kkt[:n_v, :n_v] = M
    kkt[:n_v, n_v:] = -J.T
    kkt[n_v:, :n_v] = J
    rhs[:n_v] = f_known - h
    rhs[n_v:] = -Jdot_v
    try:
        return np.linalg.solve(kkt, rhs)
    except np.linalg.LinAlgError:  # singular contact Jacobian: least squares
        return np.linalg.lstsq(kkt, rhs, rcond=None)[0]


#: The problem's fields derived from its equalities: not saved (:meth:`TorqueQPProblem.save`,
#: :func:`~wbc_modes.control.qp.record.save_problems`), ``None`` when loaded.
DERIVED_FIELDS = ("kkt_basis",)


@dataclass
class TorqueQPProblem:
    """One torque QP in ProxQP's dense form: min ½xᵀHx + gᵀx s.t. Ax = b, l <= Cx <= u.

    ``x = [v̇ (n_v), λ (2 n_c), τ (n_a)]`` (:class:`~wbc_modes.control.qp.QPLayout`).  Besides the QP matrices
    it keeps the data needed to check a solution against the full dynamics, so a saved problem is
    self-contained.

    Attributes:
        H, g: Cost (n, n), (n,).
        A, b: Equalities (n_eq, n), (n_eq,); the default stack: dynamics (eq. 1) then no-slip rows.
        C, l, u: Inequalities (n_in, n), (n_in,), (n_in,); the default stack: friction cone rows (2 per foot),
            normal-force rows (1 per foot), torque-limit rows (1 per actuated joint).
        n_v: Number of generalised velocities.
        n_c: Number of stance feet (each contributes a planar force [λ_x, λ_z]).
        n_a: Number of QP-controlled motor torques.
        key: Contact configuration this problem belongs to (e.g. the tuple of stance feet).
        actuated_idx: Indices in v of the QP-controlled joints (n_a,).
        wrench: Desired trunk wrench w = u_st + u_in [N, N, N m] (3,).
        qdd_passive, lam_passive: Passive solution (τ = 0) [m/s², rad/s²], [N].
        mu: Friction coefficient of the cone (``inf`` if the stack has none).
        fz_min: Minimum normal force [N].
        tau_max: Torque limits [N m] (n_a,).
        kkt_basis: ``A_w⁻¹ [A_τ | b]`` (n_eq, n_a + 1) when the equalities are the KKT rows ``A = [A_w, A_τ]``
            (dynamics then no-slip, as the default stack builds them): ``[W | w0]``, ``w0`` the passive solution.
            The stack's by-product of the passive solve, which the solver's elimination
            (:class:`~wbc_modes.control.qp.reduce.EqualityElimination`) uses instead of eliminating again; it
            holds for ``A`` and ``b`` as built (set it to ``None`` after changing them).  Not saved: a loaded
            problem has ``None``, and the solver eliminates itself.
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
    kkt_basis: Array | None = None

    # ------------------------------------------------------------------ layout
    @functools.cached_property
    def layout(self) -> QPLayout:
        """The layout of x (built once per problem object)."""
        return QPLayout(self.n_v, self.n_c, self.n_a)

    @property
    def n(self) -> int:
        """Number of decision variables."""
        return self.n_v + 2 * self.n_c + self.n_a

    @property
    def n_eq(self) -> int:
        """Number of equality rows."""
        return self.A.shape[0]

    @property
    def n_in(self) -> int:
        """Number of inequality rows."""
        return self.C.shape[0]

    def split(self, x: ArrayLike) -> tuple[Array, Array, Array]:
        """``(v̇, λ, τ)`` views of a solution vector."""
        xx = np.asarray(x, dtype=np.float64)
        lay = self.layout
        return xx[lay.sl_qdd], xx[lay.sl_lam], xx[lay.sl_tau]

    def variable_names(self) -> list[str]:
        """Human-readable names of the decision variables, in order."""
        return self.layout.variable_names(self.actuated_idx)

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
        """Deep copy (the stack reuses its buffers every tick)."""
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
            if f.name in DERIVED_FIELDS:  # recomputed by the solver from A and b
                continue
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
        """Read a problem written by :meth:`save`; returns ``(problem, metadata)`` (the key as its repr)."""
        try:
            with np.load(Path(path), allow_pickle=False) as z:
                kw: dict[str, Any] = {}
                for f in fields(cls):
                    if f.name in DERIVED_FIELDS:
                        continue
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
