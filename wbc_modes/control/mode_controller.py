"""Double-support mode controller, eqs. (16)–(18) (paper §V-B).

The controller has two layers:

1. a **trunk wrench** in trunk coordinates x_b (the right-hand side ``H^T u_p`` of eq. 7)::

       w = u_st + u_in
       u_st = -M_b (K (x_b - X(ξ, ξ̇)) + D (ẋ_b - Ẋ(ξ, ξ̇)))        eq. (17), stabilises the mode
       u_in = γ M_b Ẋ(ξ, ξ̇) (E^d - E_st(x_b, ẋ_b))                 eq. (17), regulates the energy

   with ξ = π(x_b) = x (relative to the feet midpoint), ξ̇ = ẋ and E_st of eq. (18).  The paper prints
   u_st with a plus sign; with eq. (7)'s convention (``M_b ẍ_b = … + w``) that would *destabilise* the
   mode, so the minus sign is used (a test checks the error decays).  ``u_in`` injects power
   ``ẋ_b^T u_in ≈ γ Ẋ^T M_b Ẋ (E^d - E)``, of the sign of the energy error.

2. the **distribution** of that wrench to the legs, eq. (16): ``u_p = H_W^{+T} w``, the u_p with
   ``H^T u_p = w`` exactly that minimises ``F_u^T A F_u`` where ``F_u = J_xp^{-T} u_p`` is the
   controller's share of the GRF (eq. 8) and ``A = diag(1, 1e-3, 1, 1e-3)`` weights tangential forces
   by 1 and normal ones by 1e-3 ("minimises the tangential forces").  With ``W = J_xp^{-1} A J_xp^{-T}``
   this is ``u_p = W^{-1} H (H^T W^{-1} H)^{-1} w``.

On the mode at E^d (x_b = X, ẋ_b = Ẋ, E_st = E^d) both terms vanish, so u_p = 0 exactly: the oscillation
is passive.  The full-robot whole-body controller uses :attr:`ModeCommand.wrench` and realises it with a
torque QP instead of the pseudo-inverse.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import positive
from ..errors import EnergyOutOfRangeError, NumericalError, ParameterError
from ..modes.polynomial import PointEvaluator
from ..reduced.model import ReducedModel
from ._mode_kernel import OUT_SIZE, mode_command
from .gains import PAPER_GAINS, gain_matrix

if TYPE_CHECKING:  # pragma: no cover
    from ..modes import Eigenmanifold

__all__ = ["PAPER_GAINS", "ModeCommand", "ModeController", "weighted_distribution"]

Array = NDArray[np.float64]

class ModeCommand(NamedTuple):
    """One evaluation of the mode controller.

    Attributes:
        u_p: Leg actuation in p space [τ_h, f_h, τ_f, f_f] (4,) [N m, N, N m, N], eq. (16).
        wrench: Trunk wrench w = u_st + u_in in x_b coordinates (3,) [N, N, N m]; ``H^T u_p = w``.
        u_st: Mode-stabilising part (3,), eq. (17).
        u_in: Energy-injecting part (3,), eq. (17).
        energy: Stance energy E_st (eq. 18) [J].
        energy_target: E^d [J].
        X: Manifold configuration X(ξ, ξ̇) (3,) in the manifold frame (feet midpoint at x = 0).
        Xdot: Manifold velocity Ẋ(ξ, ξ̇) (3,).
        xi: Master variable ξ = x - x_mid [m].
        xi_dot: Its rate [m/s].
        grf_u: Controller share of the GRF, ``J_xp^{-T} u_p`` (4,) [N].
        p: Leg coordinates h(x_b, feet) = [α_h, r_h, α_f, r_f] (4,) [rad, m, rad, m], eq. (5), that the
            command was computed at (callers reuse it, e.g. for the spring forces f_k).
        H: H(x_b) = ∂h/∂x_b (4, 3), eq. (6), at the same state (callers reuse it to map p-space forces
            onto the trunk, e.g. the spring matching's H^T Δf_k).
    """

    u_p: Array
    wrench: Array
    u_st: Array
    u_in: Array
    energy: float
    energy_target: float
    X: Array
    Xdot: Array
    xi: float
    xi_dot: float
    grf_u: Array
    p: Array | None = None
    H: Array | None = None


def weighted_distribution(
    H: ArrayLike, J_xp: ArrayLike, wrench: ArrayLike, A: ArrayLike | None = None, *, A_inv: ArrayLike | None = None
) -> Array:
    """Weighted pseudo-inverse of eq. (16): ``u_p = H_W^{+T} w = W^{-1} H (H^T W^{-1} H)^{-1} w``.

    The minimiser of ``F_u^T A F_u`` (``F_u = J_xp^{-T} u_p``) subject to ``H^T u_p = w``, with
    ``W = J_xp^{-1} A J_xp^{-T}`` (so ``W^{-1} = J_xp^T A^{-1} J_xp``).

    Args:
        H: Jacobian of eq. (6) (4, 3).
        J_xp: Jacobian of eq. (8) (4, 4).
        wrench: Desired trunk wrench w (3,).
        A: GRF weight (4, 4), symmetric positive definite.
        A_inv: Its inverse, if already known (the controller computes it once); replaces ``A``.

    Raises:
        NumericalError: singular configuration (a leg of zero length or the legs aligned).
    """
    Hm = np.asarray(H, dtype=float)
    J = np.asarray(J_xp, dtype=float)
    if A_inv is None:
        if A is None:
            raise ParameterError("weighted_distribution needs A or A_inv")
        A_inv = np.linalg.inv(np.asarray(A, dtype=float))
    W_inv = J.T @ np.asarray(A_inv) @ J
    G = W_inv @ Hm  # (4, 3)
    S = Hm.T @ G  # (3, 3) = H^T W^{-1} H
    try:
        lam = np.linalg.solve(S, np.asarray(wrench, dtype=float))
    except np.linalg.LinAlgError:
        raise NumericalError(
            "H^T W^{-1} H is singular: the legs cannot produce an arbitrary trunk wrench here"
        ) from None
    return G @ lam


class ModeController:
    """Stabilises the swing mode at a desired energy during double support, eqs. (16)–(18).

    Args:
        model: The reduced model (M_b, h, H, J_xp, energy).
        manifold: The swing eigenmanifold (X, Ẋ, retraction).
        energy_target: E^d [J]; inside the manifold's energy range.
        K: Proportional gain (scalar, (3,) diagonal or (3, 3) SPD) [1/s²] (paper: 10 I).
        D: Derivative gain, same forms [1/s] (paper: diag(13, 13, 30)).
        gamma: Energy gain γ > 0 [1/(J s)] (paper: 10).
        A: GRF weight of the pseudo-inverse, (4,) diagonal or (4, 4) SPD (paper: diag(1, 1e-3, 1, 1e-3)).

    Raises:
        ParameterError: a gain with the wrong shape, not finite, or not positive definite.
        EnergyOutOfRangeError: E^d outside the manifold's energy range.
    """

    def __init__(
        self,
        model: ReducedModel,
        manifold: Eigenmanifold,
        energy_target: float,
        *,
        K: ArrayLike = PAPER_GAINS["K"],
        D: ArrayLike = PAPER_GAINS["D"],
        gamma: float = PAPER_GAINS["gamma"],
        A: ArrayLike = PAPER_GAINS["A"],
    ) -> None:
        self.model = model
        self.manifold = manifold
        self.K = gain_matrix(K, "K", 3)
        self.D = gain_matrix(D, "D", 3)
        self.A = gain_matrix(A, "A", 4)
        self._A_inv = np.linalg.inv(self.A)
        self.gamma = positive(gamma, "gamma")
        self._MK = model.M_b @ self.K
        self._MD = model.M_b @ self.D
        # float path of __call__ (eqs. 16-18 in math): A^{-1} per-leg blocks, gains as row-major floats
        Ai, Mb = self._A_inv, model.M_b
        per_leg = not np.any(Ai[:2, 2:]) and not np.any(Ai[2:, :2]) and Ai[0, 1] == Ai[1, 0] and Ai[2, 3] == Ai[3, 2]
        self._A_blocks: tuple[float, ...] | None = (
            tuple(float(Ai[i, j]) for i, j in ((0, 0), (0, 1), (1, 1), (2, 2), (2, 3), (3, 3))) if per_leg else None)
        self._fast = (per_leg and not np.any(Mb - np.diag(np.diag(Mb))) and hasattr(manifold, "state_at")
                      and type(model) is ReducedModel)  # a subclass may redefine h, H or U_k
        self._MK_f = self._MK.ravel().tolist()
        self._MD_f = self._MD.ravel().tolist()
        self._MK_a, self._MD_a = self._MK.ravel().copy(), self._MD.ravel().copy()  # the compiled path's
        self._kernel_args: tuple | None = None
        self._Mb_f = np.diag(model.M_b).tolist()
        self._default_feet_f = tuple(model.default_feet.ravel().tolist())
        self._default_feet_a = np.array(self._default_feet_f)
        self._energy_target = 0.0
        self.energy_target = energy_target

    def set_damping(self, D: ArrayLike) -> None:
        """Replace the derivative gain D of eq. (17) (same forms and checks as the constructor's), e.g. per E^d."""
        self.D = gain_matrix(D, "D", 3)
        self._MD = self.model.M_b @ self.D
        self._MD_f = self._MD.ravel().tolist()
        self._MD_a = self._MD.ravel().copy()

    def set_stiffness(self, K: ArrayLike) -> None:
        """Replace the proportional gain K of eq. (17) (same forms and checks as the constructor's)."""
        self.K = gain_matrix(K, "K", 3)
        self._MK = self.model.M_b @ self.K
        self._MK_f = self._MK.ravel().tolist()
        self._MK_a = self._MK.ravel().copy()

    @property
    def closed_form(self) -> bool:
        """Whether a call takes the compiled per-leg path (diagonal M_b, A without coupling between the legs, the
        reduced model itself): otherwise the general least-squares path, the same law."""
        return self._fast

    @property
    def energy_target(self) -> float:
        """E^d [J] (settable; validated against the manifold's range)."""
        return self._energy_target

    @energy_target.setter
    def energy_target(self, value: float) -> None:
        try:
            e = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"energy_target must be a real number [J], got {value!r}") from None
        lo, hi = self.manifold.energy_range
        if not math.isfinite(e) or not (lo - 1e-9 <= e <= hi + 1e-9):
            raise EnergyOutOfRangeError(f"energy_target {value!r} J is outside the manifold's range [{lo:.6g}, {hi:.6g}] J")
        self._energy_target = e

    @staticmethod
    def _frame(feet: ArrayLike | None, model: ReducedModel) -> tuple[Array, Array]:
        """Feet (2, 2) and the manifold frame's origin offset (feet midpoint) as an x_b offset (3,)."""
        f = model.default_feet if feet is None else np.asarray(feet, dtype=float)
        if f.shape != (2, 2):
            raise ParameterError(f"feet must be [[x_hind, z_hind], [x_front, z_front]] (2, 2), got {f.shape}")
        mid = 0.5 * (f[0] + f[1])
        return f, np.array([mid[0], mid[1], 0.0])

    def wrench(
        self,
        x_b: ArrayLike,
        xdot_b: ArrayLike,
        feet: ArrayLike | None = None,
        energy_target: float | None = None,
        *,
        p: ArrayLike | None = None,
    ) -> tuple[Array, Array, Array, float, Array, Array]:
        """The trunk wrench of eq. (17): returns ``(w, u_st, u_in, E_st, X, Xdot)``.

        Args:
            x_b: Trunk configuration [x, z, φ] (3,) in the world.
            xdot_b: Trunk velocity (3,).
            feet: Stance feet ``[[x_h, z_h], [x_f, z_f]]`` in the world (default ``(∓a, 0)``); x_b is
                expressed relative to their midpoint for the manifold (its frame).
            energy_target: Override of E^d for this call [J].
            p: Precomputed leg coordinates h(x_b, feet) (4,) (saves a recomputation).
        """
        q = np.asarray(x_b, dtype=float)
        v = np.asarray(xdot_b, dtype=float)
        f, off = self._frame(feet, self.model)
        q_rel = q - off
        e_d = self._energy_target if energy_target is None else float(energy_target)
        xi = float(self.manifold.retraction(q_rel))
        xi_dot = float(v[0])
        S = np.asarray(self.manifold.state(xi, xi_dot), dtype=float) if hasattr(self.manifold, "state") else None
        if S is not None:
            X, Xd = S[:3], S[3:]
        else:  # pragma: no cover - manifolds exposing only X / Xdot
            X = np.asarray(self.manifold.X(xi, xi_dot), dtype=float)
            Xd = np.asarray(self.manifold.Xdot(xi, xi_dot), dtype=float)
        pp = self.model.h(q_rel, f - off[:2]) if p is None else np.asarray(p, dtype=float)
        energy = float(self.model.flight_energy(q_rel, v) + self.model.potential_p(pp))  # eq. (18)
        u_st = -(self._MK @ (q_rel - X) + self._MD @ (v - Xd))
        u_in = self.gamma * (self.model.M_b @ Xd) * (e_d - energy)
        return u_st + u_in, u_st, u_in, energy, X, Xd

    def __call__(self, x_b: ArrayLike, xdot_b: ArrayLike, feet: ArrayLike | None = None,
                 energy_target: float | None = None, *, p: ArrayLike | None = None,
                 H: ArrayLike | None = None) -> ModeCommand:
        """Evaluate eqs. (16)–(18) at one double-support state; see :meth:`wrench` for the arguments.

        ``p`` = h(x_b, feet) and ``H`` = H(x_b, feet) may be passed when already computed (a simulator's
        inner loop); they must match ``x_b`` and ``feet``.  Without them, one state with a per-leg A and an
        :class:`~wbc_modes.modes.Eigenmanifold` takes the float path (:meth:`_call_floats`, the same
        equations in ``math``); singular or non-finite states take the general numpy path, which reports them.

        Raises:
            NumericalError: singular configuration (a leg of zero length or the legs aligned).
        """
        if p is None and H is None and self._fast:
            cmd = self._call_floats(x_b, xdot_b, feet, energy_target)
            if cmd is not None:
                return cmd
        q = np.asarray(x_b, dtype=float)
        f, _ = self._frame(feet, self.model)
        pp = self.model.h(q, f) if p is None else np.asarray(p, dtype=float)
        w, u_st, u_in, energy, X, Xd = self.wrench(q, xdot_b, f, energy_target, p=pp)
        Hm = self.model.H(q, f) if H is None else np.asarray(H, dtype=float)
        J = self.model.J_xp(pp)
        u_p = weighted_distribution(Hm, J, w, A_inv=self._A_inv)
        try:
            grf_u = np.linalg.solve(J.T, u_p)
        except np.linalg.LinAlgError:
            raise NumericalError(f"J_xp is singular at p = {pp.tolist()} (a leg of zero length)") from None
        return ModeCommand(
            u_p=u_p,
            wrench=w,
            u_st=u_st,
            u_in=u_in,
            energy=energy,
            energy_target=self._energy_target if energy_target is None else float(energy_target),
            X=X,
            Xdot=Xd,
            xi=float(X[0]),
            xi_dot=float(Xd[0]),
            grf_u=grf_u,
            p=pp,
            H=Hm,
        )

    def _call_floats(
        self, x_b: ArrayLike, xdot_b: ArrayLike, feet: ArrayLike | None, energy_target: float | None
    ) -> ModeCommand | None:
        """Eqs. (16)–(18) at one state in one compiled call (:func:`~wbc_modes.control._mode_kernel.mode_command`:
        h and H from one trigonometry, the per-leg blocks of W⁻¹ = J_xpᵀ A⁻¹ J_xp, S = Hᵀ W⁻¹ H by Cholesky and
        the per-leg 2x2 solves of J_xpᵀ F = u_p; equal to the general numpy path up to rounding, tested).

        Returns None where the general path must decide (shapes other than one state, non-finite or
        singular states, a manifold without a :class:`~wbc_modes.modes.polynomial.PointEvaluator`): that path
        then gives the same result or the error.
        """
        pt = getattr(self.manifold, "_point", None)
        if not isinstance(pt, PointEvaluator):
            return None
        try:  # (read only by the kernel: no copies; its finiteness check is the kernel's)
            q = np.ascontiguousarray(x_b, dtype=np.float64)
            v = np.ascontiguousarray(xdot_b, dtype=np.float64)
            if feet is None:
                fl = self._default_feet_a
            else:
                fl = np.ascontiguousarray(feet, dtype=np.float64)
                if fl.shape != (2, 2):
                    return None
                fl = fl.reshape(4)
        except (TypeError, ValueError):
            return None
        if q.shape != (3,) or v.shape != (3,):
            return None
        e_d = self._energy_target if energy_target is None else float(energy_target)
        k = self._kernel_args
        if k is None or k[0] is not pt:  # the manifold's evaluator as the kernel's arrays (once per manifold)
            prm = self.model.params
            k = self._kernel_args = (pt, np.array([prm.a, prm.m, prm.I_b, prm.g, prm.k_alpha, prm.k_r, prm.r0]),
                                     np.array(self._Mb_f), np.array(self._A_blocks), np.array(pt._th),
                                     np.array(pt._rho), np.empty(pt._inner.shape), np.empty(pt._out.shape))
        _, prm_a, mb_a, ab_a, th_a, rho_a, inner, S = k
        out = np.empty(OUT_SIZE)
        if not mode_command(q, v, fl, prm_a, self._MK_a, self._MD_a, mb_a, ab_a, self.gamma, e_d, pt._xs, pt._rs,
                            th_a, rho_a, pt._table, pt._n, pt._m, pt._master, inner, S, out):
            return None
        return ModeCommand(out[0:4], out[4:7], out[7:10], out[10:13], float(out[19]), e_d, out[13:16],
                           out[16:19], float(out[13]), float(out[16]), out[20:24], out[24:28],
                           out[28:40].reshape(4, 3))

