"""Objective terms of the torque QP: each task adds ``½xᵀH_t x + g_tᵀx`` to the cost (paper §VI-A, eq. 16).

The default stack (:func:`~wbc_modes.control.qp.default_stack`) sums, with ``(v̇_p, λ_p)`` the passive solution
(:class:`~wbc_modes.control.qp.PassiveSolution`: what the springs and gravity do alone)::

    ½‖M_b (v̇_b - v̇_b,p) - w‖²_W          TrunkWrenchTask: achieve the wrench on the trunk (lumped inertia M_b)
  + ½ w_f (λ - λ_p)ᵀ A (λ - λ_p)        ContactForceTask: the paper's A-weighting (eq. 16)
  + ½ w_τ ‖τ‖² + ½ w_q̈ ‖v̇‖²             TorqueRegularizationTask, AccelerationRegularizationTask

With ``w = 0`` and a passive motion inside the friction cone the optimum is ``τ = 0`` exactly (§V-B).

A user task subclasses :class:`Task` and implements :meth:`Task.hessian` and :meth:`Task.gradient`; e.g. a
joint-acceleration target ``½ k (v̇_j - a)²``::

    class JointAccelerationTask(Task):
        constant_hessian = True  # H depends on the layout only: built once per contact set

        def __init__(self, joint: int, target: float, weight: float, name: str = "joint_acc") -> None:
            super().__init__(name)
            self.joint, self.target, self.weight = joint, target, weight

        def hessian(self, layout, inputs, passive):
            H = np.zeros((layout.n, layout.n))
            H[self.joint, self.joint] = self.weight
            return H

        def gradient(self, layout, inputs, passive):
            g = np.zeros(layout.n)
            g[self.joint] = -self.weight * self.target
            return g
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._validate import passive_axes_tuple, positive
from ...errors import ParameterError, QPError
from ._kernels import add_diagonal_gradient, add_trunk_wrench_gradient
from .layout import QPLayout, check_name
from .problem import PassiveSolution, QPInputs

__all__ = [
    "AccelerationRegularizationTask",
    "ContactForceTask",
    "LandingMomentumTask",
    "Task",
    "TorqueRegularizationTask",
    "TrunkWrenchTask",
]

Array = NDArray[np.float64]


class Task(ABC):
    """One quadratic objective term ``½xᵀH x + gᵀx`` over ``x = [v̇, λ, τ]``.

    Subclasses implement :meth:`hessian` and :meth:`gradient` (full-size arrays of the layout).  The stack
    caches what is constant per contact set: with ``constant_hessian`` (default) :meth:`hessian` is called
    once per key, with ``constant_gradient`` :meth:`gradient` too; the rest is called every tick.  Tasks are
    treated as immutable once in a stack (replace one with :meth:`QPStack.replace` to change it).

    Args:
        name: Unique name in a stack.
    """

    #: H depends only on the layout / contact key (built once per key and cached).
    constant_hessian: bool = True
    #: g depends only on the layout / contact key.
    constant_gradient: bool = False

    def __init__(self, name: str) -> None:
        self.name = check_name(name, "task")

    @abstractmethod
    def hessian(self, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> Array:
        """This task's H (n, n), symmetric positive semi-definite."""

    @abstractmethod
    def gradient(self, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> Array:
        """This task's g (n,)."""

    def objective(self, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> tuple[Array, Array]:
        """``(H, g)`` of this task."""
        return self.hessian(layout, inputs, passive), self.gradient(layout, inputs, passive)

    def cost(self, x: ArrayLike, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> float:
        """``½xᵀHx + gᵀx`` of this task (its cost up to a constant)."""
        H, g = self.objective(layout, inputs, passive)
        xx = np.asarray(x, dtype=np.float64)
        return float(0.5 * xx @ H @ xx + g @ xx)

    def add_hessian(self, H: Array, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> None:
        """``H += this task's Hessian`` (override to write only the task's block)."""
        Ht = np.asarray(self.hessian(layout, inputs, passive), dtype=np.float64)
        if Ht.shape != H.shape:
            raise QPError(f"task {self.name!r}: hessian() must return shape {H.shape}, got {Ht.shape}")
        H += Ht

    def add_gradient(self, g: Array, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> None:
        """``g += this task's gradient`` (override to write only the task's block)."""
        gt = np.asarray(self.gradient(layout, inputs, passive), dtype=np.float64)
        if gt.shape != g.shape:
            raise QPError(f"task {self.name!r}: gradient() must return shape {g.shape}, got {gt.shape}")
        g += gt

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"


def _weight(value: object, name: str) -> float:
    return positive(value, name, allow_zero=True)


class _GradientByAdd(Task):
    """Tasks that write their gradient in place (:meth:`add_gradient`); :meth:`gradient` wraps it."""

    def gradient(self, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> Array:
        g = np.zeros(layout.n)
        self.add_gradient(g, layout, inputs, passive)
        return g


class TrunkWrenchTask(_GradientByAdd):
    """``½‖M_b (v̇_b - P v̇_b,p) - w‖²_W``: give the trunk the mode controller's wrench (eqs. 16-17).

    The wrench ``w = u_st + u_in`` acts *on top of* the passive motion, through the lumped trunk inertia:
    ``H_bb = M_bᵀ W M_b``, ``g_b = -M_bᵀ W (M_b P v̇_b,p + w)`` on the trunk coordinates ``b = (x, z, φ)``, with
    ``P = diag(passive_axes)``.  On an axis left out of ``passive_axes`` the wrench is the trunk's whole
    acceleration target, ``M_b v̇_b = w``: the motors cancel what the springs and gravity would do along it.  That
    is for an axis the mode does not move (the swing modes' pitch, φ ≡ 0 on the manifold: the mode's acceleration
    there is 0), where the passive motion is a disturbance — on uneven ground, feet at different heights load
    the two ends' springs unequally and their pitch moment is not the mode's (see
    :class:`~wbc_modes.control.qp.settings.QPSettings`).

    Args:
        M_b: Lumped trunk inertia diag(m, m, I_b) (3, 3) [kg, kg, kg m²] (§VI-A: ≈ diag(4.3, 4.3, 0.1)).
        base_idx: Indices in v of the trunk coordinates (x, z, φ).
        weights: Per-axis weights W [1/N², 1/N², 1/(N m)²].
        name: Name in the stack.
        passive_axes: Per trunk axis (x, z, φ), whether the wrench acts on top of the passive motion.
    """

    def __init__(self, M_b: ArrayLike, base_idx: Sequence[int] = (0, 1, 2),
                 weights: Sequence[float] = (1.0, 1.0, 100.0), name: str = "trunk_wrench",
                 passive_axes: Sequence[bool] = (True, True, True)) -> None:
        super().__init__(name)
        self.passive_axes = passive_axes_tuple(passive_axes, "TrunkWrenchTask.passive_axes")
        self._passive = np.array(self.passive_axes, dtype=np.float64)  # P's diagonal
        Mb = np.ascontiguousarray(M_b, dtype=np.float64)
        if Mb.shape != (3, 3) or not np.all(np.isfinite(Mb)):
            raise ParameterError(f"M_b must be a finite (3, 3) matrix, got shape {Mb.shape}")
        bi = np.ascontiguousarray(base_idx, dtype=np.int64)
        if bi.shape != (3,):
            raise ParameterError(f"base_idx must list 3 indices (x, z, phi), got {base_idx!r}")
        if len(weights) != 3:
            raise ParameterError(f"TrunkWrenchTask.weights needs 3 entries (x, z, phi), got {weights!r}")
        self.M_b = Mb
        self.base_idx = bi
        self._base_range = (int(bi.min()), int(bi.max()))
        self.weights = np.array([_weight(w, "TrunkWrenchTask.weights") for w in weights])
        self._MtWM = Mb.T @ (np.diag(self.weights) @ Mb)  # M_bᵀ W M_b

    def hessian(self, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> Array:
        if np.any(self.base_idx >= layout.n_v) or np.any(self.base_idx < 0):
            raise ParameterError(f"base_idx {self.base_idx.tolist()} out of range for n_v = {layout.n_v}")
        H = np.zeros((layout.n, layout.n))
        H[np.ix_(self.base_idx, self.base_idx)] += self._MtWM
        return H


    def add_gradient(self, g: Array, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> None:
        if self._base_range[1] >= passive.qdd.shape[0] or self._base_range[0] < 0:  # the kernel reads unchecked
            raise ParameterError(f"base_idx {self.base_idx.tolist()} out of range for n_v = {passive.qdd.shape[0]}")
        # g_b += -M_bᵀ W (M_b P v̇_b,p + w), one compiled call
        add_trunk_wrench_gradient(g, self.base_idx, passive.qdd, self.M_b, self._passive, self.weights,
                                  np.ascontiguousarray(inputs.wrench, dtype=np.float64))


class LandingMomentumTask(_GradientByAdd):
    """``½ w (aᵀλ − L̇*)²``: the contact forces' moment about the centre of mass at a target rate of the robot's
    pitch angular momentum (``QPInputs.momentum = (a, L̇*)``; a tick without it adds nothing).

    Gravity has no moment about the centre of mass, so ``L̇ = Σ (x_i − x_c) λ_z,i − (z_i − z_c) λ_x,i`` = ``aᵀλ``:
    the one lever on the momentum a flight keeps.  The pronk's landing target
    (:class:`~wbc_modes.control.landing.LandingPitch`) sets it in the stance's second half.

    Args:
        weight: w [1/(N m)²].
        name: Name in the stack.
    """

    constant_hessian = False

    def __init__(self, weight: float = 1000.0, name: str = "landing_momentum") -> None:
        super().__init__(name)
        self.weight = _weight(weight, "LandingMomentumTask.weight")

    def _target(self, layout: QPLayout, inputs: QPInputs) -> tuple[Array, float] | None:
        m = inputs.momentum
        if m is None or self.weight == 0.0:
            return None
        arms = np.asarray(m[0], dtype=np.float64)
        if arms.shape != (layout.n_lam,):
            raise QPError(f"task {self.name!r}: momentum arms must have shape ({layout.n_lam},), got {arms.shape}")
        return arms, float(m[1])

    def hessian(self, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> Array:
        H = np.zeros((layout.n, layout.n))
        self.add_hessian(H, layout, inputs, passive)
        return H

    def add_hessian(self, H: Array, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> None:
        tg = self._target(layout, inputs)
        if tg is not None:
            sl = layout.sl_lam
            H[sl, sl] += self.weight * np.outer(tg[0], tg[0])

    def add_gradient(self, g: Array, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> None:
        tg = self._target(layout, inputs)
        if tg is not None:
            g[layout.sl_lam] += -self.weight * tg[1] * tg[0]


class ContactForceTask(_GradientByAdd):
    """``½ w_f (λ - λ_p)ᵀ A (λ - λ_p)``: small controller contact forces, the paper's A-weighting (eq. 16).

    ``A = diag(a_t, a_n)`` per foot, as in eq. (16)'s weight ``W = J_xp⁻¹ A J_xp⁻ᵀ``: tangential controller
    forces cost more than normal ones.

    Args:
        weight: w_f [1/N²].
        axes: (a_t, a_n), default (1, 1e-3).
        name: Name in the stack.
    """

    def __init__(self, weight: float = 1e-2, axes: Sequence[float] = (1.0, 1e-3),
                 name: str = "contact_force") -> None:
        super().__init__(name)
        if len(axes) != 2:
            raise ParameterError(f"ContactForceTask.axes needs 2 entries (tangential, normal), got {axes!r}")
        self.weight = _weight(weight, "ContactForceTask.weight")
        self.axes = np.array([_weight(a, "ContactForceTask.axes") for a in axes])
        self._diag: dict[int, Array] = {}  # n_c -> w_f A along λ

    def diagonal(self, n_c: int) -> Array:
        """``w_f A`` along λ (2 n_c,) [1/N²]."""
        d = self._diag.get(n_c)
        if d is None:
            d = self._diag[n_c] = self.weight * np.tile(self.axes, n_c)
        return d

    def hessian(self, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> Array:
        H = np.zeros((layout.n, layout.n))
        ia = np.arange(layout.n_v, layout.n_v + layout.n_lam)
        H[ia, ia] += self.diagonal(layout.n_c)
        return H


    def add_gradient(self, g: Array, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> None:
        d = self.diagonal(layout.n_c)
        if passive.lam.shape != d.shape or g.shape != (layout.n,):  # the kernel reads and writes unchecked
            raise QPError(f"task {self.name!r}: λ_p {passive.lam.shape} and g {g.shape} do not fit {layout}")
        add_diagonal_gradient(g, layout.n_v, d, passive.lam)  # g_λ += -w_f A λ_p


class _DiagonalRegularization(Task):
    """``½ w ‖x_block‖²`` on one block of x (constant H, zero g)."""

    constant_gradient = True
    _block = "qdd"

    def __init__(self, weight: float, name: str) -> None:
        super().__init__(name)
        self.weight = _weight(weight, f"{type(self).__name__}.weight")

    def hessian(self, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> Array:
        H = np.zeros((layout.n, layout.n))
        sl = layout.sl_qdd if self._block == "qdd" else layout.sl_tau
        i = np.arange(sl.start, sl.stop)
        H[i, i] += self.weight
        return H

    def gradient(self, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> Array:
        return np.zeros(layout.n)

    def add_gradient(self, g: Array, layout: QPLayout, inputs: QPInputs, passive: PassiveSolution) -> None:
        return None


class TorqueRegularizationTask(_DiagonalRegularization):
    """``½ w_τ ‖τ‖²``: small motor torques.

    Args:
        weight: w_τ [1/(N m)²].
        name: Name in the stack.
    """

    _block = "tau"

    def __init__(self, weight: float = 1e-3, name: str = "torque_regularization") -> None:
        super().__init__(weight, name)


class AccelerationRegularizationTask(_DiagonalRegularization):
    """``½ w_q̈ ‖v̇‖²``: regularisation that keeps the Hessian positive definite.

    Args:
        weight: w_q̈.
        name: Name in the stack.
    """

    _block = "qdd"

    def __init__(self, weight: float = 1e-8, name: str = "acceleration_regularization") -> None:
        super().__init__(weight, name)
