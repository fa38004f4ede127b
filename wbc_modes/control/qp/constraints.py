"""Constraints of the torque QP: equality rows ``A x = b`` and inequality rows ``l <= C x <= u`` (paper eq. 1,
§VI-A).

The default stack stacks, in this order::

    M v̇ - J_cᵀ λ - S_aᵀ τ = f_known - h(q, v)     DynamicsConstraint (eq. 1; n_v rows; h = Coriolis + gravity)
    J_c v̇                  = -J̇_c v               NoSlipConstraint (2 n_c rows; stance feet do not accelerate)
    |λ_x,i| <= μ λ_z,i                            FrictionCone (2 rows per foot, on the *total* ground force)
    f_z,min <= λ_z,i <= f_z,max                   NormalForceLimits (1 row per foot)
    -τ_max <= τ <= τ_max                          TorqueLimits (1 row per controlled joint)

A constraint writes its rows into views of the stack's preallocated matrices (:meth:`Constraint.fill`); what
is constant per contact set (``constant_matrix``, ``constant_bounds``) is written once per key.  A user
constraint only needs :meth:`Constraint.n_rows` and :meth:`Constraint.rows`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..._validate import positive
from ...errors import ParameterError, QPError
from ._kernels import fill_dynamics_rows, fill_no_slip_rows
from .layout import NO_BOUND, QPLayout, check_name
from .problem import QPInputs

__all__ = [
    "Constraint",
    "DynamicsConstraint",
    "EqualityConstraint",
    "FrictionCone",
    "InequalityConstraint",
    "NoSlipConstraint",
    "NormalForceLimits",
    "RowBlock",
    "TorqueLimits",
]

Array = NDArray[np.float64]


def _c(a: object) -> Array:
    """``a`` as the C-contiguous float64 array the compiled fills take (itself when it is one already)."""
    return np.ascontiguousarray(a, dtype=np.float64)


class RowBlock(NamedTuple):
    """Views of one constraint's rows in the stack's buffers.

    Attributes:
        matrix: Rows of A or C (m, n).
        lo: Rows of b (equality) or l (inequality) (m,).
        hi: Rows of u (m,); ``None`` for an equality.
    """

    matrix: Array
    lo: Array
    hi: Array | None


class Constraint(ABC):
    """A block of rows of the QP's equalities (``equality = True``) or inequalities.

    Subclasses implement :meth:`n_rows` and :meth:`rows`; built-ins override :meth:`fill` to write only the
    varying parts every tick.  Constraints are treated as immutable once in a stack.

    Args:
        name: Unique name in a stack.
    """

    #: Equality rows (A, b) rather than inequality rows (C, l, u).
    equality: ClassVar[bool]
    #: The matrix rows only depend on the layout / contact key (written once per key).
    constant_matrix: bool = False
    #: The bounds (b, or l and u) only depend on the layout / contact key.
    constant_bounds: bool = False

    def __init__(self, name: str) -> None:
        self.name = check_name(name, "constraint")

    @abstractmethod
    def n_rows(self, layout: QPLayout) -> int:
        """Number of rows for this layout."""

    @abstractmethod
    def rows(self, layout: QPLayout, inputs: QPInputs) -> tuple[Array, ...]:
        """The rows: ``(A, b)`` for an equality, ``(C, l, u)`` for an inequality (±NO_BOUND: no bound)."""

    def fill(self, block: RowBlock, layout: QPLayout, inputs: QPInputs, first: bool) -> None:
        """Write the rows into ``block``: everything if ``first`` (a new key), else the non-constant parts."""
        parts = self.rows(layout, inputs)
        m = self.n_rows(layout)
        want = [(m, layout.n), (m,)] + ([] if self.equality else [(m,)])
        got = [np.shape(p) for p in parts]
        if got != want:
            raise QPError(f"constraint {self.name!r}: rows() must return shapes {want}, got {got}")
        if first or not self.constant_matrix:
            block.matrix[...] = parts[0]
        if first or not self.constant_bounds:
            block.lo[...] = parts[1]
            if block.hi is not None:
                block.hi[...] = parts[2]

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"


class EqualityConstraint(Constraint):
    """Base of equality constraints ``A x = b``."""

    equality = True


class InequalityConstraint(Constraint):
    """Base of inequality constraints ``l <= C x <= u``."""

    equality = False


class _FilledRows:
    """For built-ins that write their rows with ``fill``: ``rows()`` allocates a block and lets ``fill`` write it."""

    def rows(self, layout: QPLayout, inputs: QPInputs) -> tuple[Array, ...]:
        m = self.n_rows(layout)  # type: ignore[attr-defined]
        equality = self.equality  # type: ignore[attr-defined]
        blk = RowBlock(np.zeros((m, layout.n)), np.zeros(m), None if equality else np.zeros(m))
        self.fill(blk, layout, inputs, True)  # type: ignore[attr-defined]
        return (blk.matrix, blk.lo) if equality else (blk.matrix, blk.lo, blk.hi)


class DynamicsConstraint(_FilledRows, EqualityConstraint):
    """The full rigid-body dynamics, eq. (1): ``M v̇ - J_cᵀ λ - S_aᵀ τ = f_known - h`` (n_v rows) [N, N m].

    ``-S_aᵀ`` (the controlled joints' columns) is constant per key; ``M``, ``J_c`` and the right side are
    refilled every tick.
    """

    def __init__(self, name: str = "dynamics") -> None:
        super().__init__(name)

    def n_rows(self, layout: QPLayout) -> int:
        return layout.n_v

    def fill(self, block: RowBlock, layout: QPLayout, inputs: QPInputs, first: bool) -> None:
        n_v = layout.n_v
        A = block.matrix
        if first:  # -S_aᵀ: constant
            act = np.asarray(inputs.actuated_idx, dtype=int)
            A[:, n_v:] = 0.0
            A[act, layout.tau()] = -1.0
        M, J, f, h = _c(inputs.M), _c(inputs.J), _c(inputs.f_known), _c(inputs.h)
        if M.shape != (n_v, n_v) or J.shape != (layout.n_lam, n_v) or f.shape != (n_v,) or h.shape != (n_v,):
            raise QPError(f"{self.name!r}: M {M.shape}, J {J.shape}, f_known {f.shape}, h {h.shape} do not fit "
                          f"{layout}")
        fill_dynamics_rows(A, block.lo, M, J, f, h)  # compiled


class NoSlipConstraint(_FilledRows, EqualityConstraint):
    """Stance feet do not accelerate: ``J_c v̇ = -J̇_c v`` (2 n_c rows) [m/s²]."""

    def __init__(self, name: str = "no_slip") -> None:
        super().__init__(name)

    def n_rows(self, layout: QPLayout) -> int:
        return layout.n_lam

    def fill(self, block: RowBlock, layout: QPLayout, inputs: QPInputs, first: bool) -> None:
        if first:
            block.matrix[:, layout.n_v:] = 0.0
        J, jdv = _c(inputs.J), _c(inputs.Jdot_v)
        if J.shape != (layout.n_lam, layout.n_v) or jdv.shape != (layout.n_lam,):  # the kernel reads unchecked
            raise QPError(f"{self.name!r}: J {J.shape}, J̇v {jdv.shape} do not fit {layout}")
        fill_no_slip_rows(block.matrix, block.lo, J, jdv)  # compiled


class FrictionCone(InequalityConstraint):
    """Linearised friction cone on the total ground force: ``±λ_x,i - μ λ_z,i <= 0`` (rows 2i, 2i+1) [N].

    Args:
        mu: Friction coefficient (> 0; §VI-A planning margin: 0.8).
        name: Name in the stack.
    """

    constant_matrix = True
    constant_bounds = True

    def __init__(self, mu: float = 0.8, name: str = "friction_cone") -> None:
        super().__init__(name)
        self.mu = positive(mu, "FrictionCone.mu")

    def n_rows(self, layout: QPLayout) -> int:
        return 2 * layout.n_c

    def rows(self, layout: QPLayout, inputs: QPInputs) -> tuple[Array, ...]:
        n_c = layout.n_c
        C = np.zeros((2 * n_c, layout.n))
        i = np.arange(n_c)
        jx, jz = layout.lam_x(), layout.lam_z()
        C[2 * i, jx], C[2 * i, jz] = 1.0, -self.mu  # λx - μλz <= 0
        C[2 * i + 1, jx], C[2 * i + 1, jz] = -1.0, -self.mu  # -λx - μλz <= 0
        return C, np.full(2 * n_c, -NO_BOUND), np.zeros(2 * n_c)

    def __repr__(self) -> str:
        return f"FrictionCone(mu={self.mu}, name={self.name!r})"


class NormalForceLimits(InequalityConstraint):
    """``f_z,min <= λ_z,i <= f_z,max`` for every stance foot (1 row per foot) [N].

    Args:
        fz_min: Minimum normal force [N] (≥ 0).
        fz_max: Maximum normal force [N] (> fz_min; ``inf``: none).
        name: Name in the stack.
    """

    constant_matrix = True
    constant_bounds = True

    def __init__(self, fz_min: float = 5.0, fz_max: float = np.inf, name: str = "normal_force") -> None:
        super().__init__(name)
        self.fz_min = positive(fz_min, "NormalForceLimits.fz_min [N]", allow_zero=True)
        if not fz_max > self.fz_min:
            raise ParameterError(f"fz_max must exceed fz_min = {self.fz_min} [N], got {fz_max!r}")
        self.fz_max = float(fz_max)

    def n_rows(self, layout: QPLayout) -> int:
        return layout.n_c

    def rows(self, layout: QPLayout, inputs: QPInputs) -> tuple[Array, ...]:
        n_c = layout.n_c
        C = np.zeros((n_c, layout.n))
        C[np.arange(n_c), layout.lam_z()] = 1.0
        return C, np.full(n_c, self.fz_min), np.full(n_c, min(self.fz_max, NO_BOUND))

    def __repr__(self) -> str:
        return f"NormalForceLimits(fz_min={self.fz_min}, fz_max={self.fz_max}, name={self.name!r})"


class TorqueLimits(_FilledRows, InequalityConstraint):
    """``-τ_max <= τ <= τ_max`` per controlled joint (1 row each) [N m], with ``τ_max = inputs.tau_max``.

    The matrix is constant; the bounds are taken from the inputs every tick (a new ``tau_max`` for a known
    contact set reaches the warm-started solver, which compares its bounds).
    """

    constant_matrix = True

    def __init__(self, name: str = "torque_limits") -> None:
        super().__init__(name)

    def n_rows(self, layout: QPLayout) -> int:
        return layout.n_a

    def fill(self, block: RowBlock, layout: QPLayout, inputs: QPInputs, first: bool) -> None:
        tmax = np.asarray(inputs.tau_max, dtype=np.float64)
        if tmax.shape != (layout.n_a,):
            tmax = np.broadcast_to(tmax, (layout.n_a,))
        if first:
            block.matrix[...] = 0.0
            block.matrix[np.arange(layout.n_a), layout.tau()] = 1.0
        np.negative(tmax, out=block.lo)
        block.hi[:] = tmax
