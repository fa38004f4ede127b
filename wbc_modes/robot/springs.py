"""Joint springs realising the reduced model's elastic potential U_k on the segmented legs (paper §VI-A).

"The spring potential is determined by writing the polar coordinates of the legs as function of q such
that U_k = U_k(q).  In general, the spring force at one joint depends nonlinearly on other joint angles -
these relationships can be well approximated with 5th to 7th degree polynomials."  (§VI-A)

Construction used here.  Each **diagonal pair** (hind leg H, front leg F: HR+FL and HL+FR) carries one
copy of U_k(p) of eq. (10).  From the pair's four joint angles ``q_pair = [q_H,hip, q_H,knee, q_F,hip,
q_F,knee]`` the forward kinematics of the two planar 2-link legs (:mod:`wbc_modes.robot.kinematics`) gives
both feet in the trunk frame; the "ground" is the line through the two feet, and the pitch that makes it
horizontal is ``φ(q) = -atan2(d_z, d_x)`` with ``d = foot_F - foot_H``.  The polar coordinates of eq. (5)
in that ground-aligned frame are

    α_j = -atan2(s_x,j, s_z,j) + φ(q),   r_j = |s_j|,   s_j = hip_j - foot_j   (trunk frame),

which is exactly eq. (5)'s ``p = h(x_b)`` for a trunk in double support with both feet on flat ground.
Hence ``U_pair(q) = U_k(p(q))`` and in double support the pair's joint torques ``τ_k = -∂U_pair/∂q`` load
the trunk with exactly the reduced model's spring wrench ``-∂U_k(h(x_b))/∂x_b`` (tested).  A per-leg
spring with α measured from the trunk instead of the ground is *not* equivalent: it adds a pitch torque
``≈ 2 k_α α`` that the reduced model does not have.

Pronking: with all four feet down both pairs act in parallel on (left/right-overlapping) legs, so the
trunk sees twice the potential, i.e. the reduced model with ``2 k_α, 2 k_r`` (see
:meth:`wbc_modes.robot.model.RobotModel.sagittal_params`, ``pairs_in_stance=2``).

The foot point is the centre of the foot sphere (the foot frame): with the sphere resting on the ground
the hips stand ``foot_radius`` higher than the reduced model's (use ``feet`` at height ``foot_radius`` in
``ReducedModel`` calls to compare exactly).

Two implementations, selectable: ``mode="exact"`` (the closed form above with its analytic gradient) and
``mode="polynomial"`` (a degree-7 polynomial potential fitted to the exact torques over the pair's
workspace, :mod:`wbc_modes.robot.spring_fit`).  Outside the fitted workspace a polynomial is meaningless,
so by default the exact torques are used there (``guard``).

Speed: the plant and the controller evaluate the exact springs of one 8-joint configuration every 1 kHz
tick.  For a single configuration :meth:`JointSprings.torques`, :meth:`JointSprings.potential` and
:meth:`JointSprings.torques_and_potential` use a fused scalar kernel (:func:`pair_spring_scalar`, ``math``
on floats: small numpy arrays cost about a microsecond per operation); batches use the vectorised
:meth:`PairSpring.torques_exact`, which is also the kernel's reference.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ParameterError
from ..params import SagittalParams
from ..reduced.model import ReducedModel
from .kinematics import PlanarLeg, pair_configuration, pair_polar, planar_legs
from .spring_fit import (
    PolynomialCoefficients,
    PolynomialFit,
    fit_pair_polynomial,
    in_workspace,
    polynomial_potential,
    polynomial_torques,
)
from .spring_kernels import (
    PairConstants,
    pair_spring_regressors,
    pair_spring_scalar,
    regressors_compiled,
    springs_compiled,
)

if TYPE_CHECKING:  # pragma: no cover
    from .description import RobotDescription

__all__ = [
    "JointSprings",
    "PairConstants",
    "PairGeometry",
    "PairSpring",
    "PlanarLeg",
    "PolynomialFit",
    "pair_spring_regressors",
    "pair_spring_scalar",
    "planar_legs",
]

Array = NDArray[np.float64]
SpringMode = Literal["exact", "polynomial"]


class PairGeometry(NamedTuple):
    """A diagonal pair's closed-chain coordinates (all arrays broadcast over leading dimensions).

    Attributes:
        p: Polar coordinates relative to the feet line [α_h, r_h, α_f, r_f] (..., 4) [rad, m, rad, m] (eq. 5).
        dp_dq: ∂p/∂q_pair (..., 4, 4); columns [hind hip, hind knee, front hip, front knee].
        phi: Trunk pitch that puts both feet at the same height (..., ) [rad].
        feet: Hind and front foot positions in the trunk frame (..., 2, 2) [m].
    """

    p: Array
    dp_dq: Array
    phi: Array
    feet: Array


class PairSpring:
    """One diagonal pair's spring: U_pair(q) = U_k(p(q)), eq. (10) composed with the closed chain, exact and as
    the polynomial of §VI-A (``fit_polynomial``, ``torques_polynomial``, ...; :mod:`wbc_modes.robot.spring_fit`).

    Args:
        hind: Hind leg kinematics.
        front: Front leg kinematics.
        model: Reduced model whose ``potential_p`` / ``spring_forces_p`` (eq. 10) are used.
    """

    def __init__(self, hind: PlanarLeg, front: PlanarLeg, model: ReducedModel) -> None:
        self.hind, self.front, self.model = hind, front, model
        self._poly: PolynomialCoefficients | None = None
        self.fit: PolynomialFit | None = None
        #: Plain-float constants of :func:`pair_spring_scalar` (legs and eq. (10)'s stiffnesses).
        self.constants = PairConstants.of(hind, front, model.params)

    # ------------------------------------------------------------------ exact
    def geometry(self, q_pair: ArrayLike) -> PairGeometry:
        """Closed-chain polar coordinates p(q) and ∂p/∂q, analytic (eq. 5 written in the joints)."""
        q = np.asarray(q_pair, dtype=float)
        if q.shape[-1:] != (4,):
            raise ParameterError(f"q_pair must be (..., 4) = [hind hip, hind knee, front hip, front knee], got {q.shape}")
        fh, Jh = self.hind.fk(q[..., 0:2])
        ff, Jf = self.front.fk(q[..., 2:4])
        sh = np.asarray(self.hind.hip) - fh
        sf = np.asarray(self.front.hip) - ff
        d = ff - fh
        beta = np.arctan2(d[..., 1], d[..., 0])
        rh = np.hypot(sh[..., 0], sh[..., 1])
        rf = np.hypot(sf[..., 0], sf[..., 1])
        p = np.stack([-np.arctan2(sh[..., 0], sh[..., 1]) - beta, rh,
                      -np.arctan2(sf[..., 0], sf[..., 1]) - beta, rf], axis=-1)
        # gradients with respect to s (of atan2(s_x, s_z)) and d (of β)
        gh = np.stack([sh[..., 1], -sh[..., 0]], axis=-1) / (rh**2)[..., None]
        gf = np.stack([sf[..., 1], -sf[..., 0]], axis=-1) / (rf**2)[..., None]
        # (the feet never coincide in practice: |d| > 0 unless both legs reach to the same point)
        b = np.stack([-d[..., 1], d[..., 0]], axis=-1) / np.maximum(np.sum(d * d, axis=-1), 1e-12)[..., None]
        vJ = lambda v, J: np.einsum("...i,...ij->...j", v, J)
        D = np.zeros(q.shape[:-1] + (4, 4))
        D[..., 0, 0:2] = vJ(gh + b, Jh)
        D[..., 0, 2:4] = -vJ(b, Jf)
        D[..., 1, 0:2] = -vJ(sh / rh[..., None], Jh)
        D[..., 2, 0:2] = vJ(b, Jh)
        D[..., 2, 2:4] = vJ(gf - b, Jf)
        D[..., 3, 2:4] = -vJ(sf / rf[..., None], Jf)
        return PairGeometry(p, D, -beta, np.stack([fh, ff], axis=-2))

    def coordinates(self, q_pair: ArrayLike) -> Array:
        """p(q) = [α_h, r_h, α_f, r_f] only (..., 4): :meth:`geometry` without the Jacobian (eq. 5;
        :func:`~wbc_modes.robot.kinematics.pair_polar`)."""
        return pair_polar(self.hind, self.front, q_pair)

    def potential_exact(self, q_pair: ArrayLike) -> Array:
        """U_k(p(q)) [J], eq. (10)."""
        return self.model.potential_p(self.coordinates(q_pair))

    def torques_exact(self, q_pair: ArrayLike) -> Array:
        """τ_k = -∂U_k(p(q))/∂q = (∂p/∂q)^T f_k(p) [N m] (..., 4), eqs. (10)-(11) by the chain rule.

        Same result as ``dp_dq^T f_k`` from :meth:`geometry`, written out component-wise (no matrices) so
        that one evaluation costs tens of microseconds in the 1 kHz simulation loop.
        """
        q = np.asarray(q_pair, dtype=float)
        if q.shape[-1:] != (4,):
            raise ParameterError(f"q_pair must be (..., 4) = [hind hip, hind knee, front hip, front knee], got {q.shape}")
        legs = []
        for leg, q1, q2 in ((self.hind, q[..., 0], q[..., 1]), (self.front, q[..., 2], q[..., 3])):
            sg = leg.sigma
            t1, t12 = sg * q1, sg * (q1 + q2)
            c1, s1, c12, s12 = np.cos(t1), np.sin(t1), np.cos(t12), np.sin(t12)
            a1x, a1z = c1 * leg.u1[0] - s1 * leg.u1[1], s1 * leg.u1[0] + c1 * leg.u1[1]
            a2x, a2z = c12 * leg.u2[0] - s12 * leg.u2[1], s12 * leg.u2[0] + c12 * leg.u2[1]
            # foot = hip + a1 + a2; s = hip - foot; J columns σ perp(a1 + a2), σ perp(a2)
            legs.append((leg.hip[0] + a1x + a2x, leg.hip[1] + a1z + a2z, -(a1x + a2x), -(a1z + a2z),
                         sg, a1x + a2x, a1z + a2z, a2x, a2z))
        fhx, fhz, shx, shz, sgh, Ah_x, Ah_z, Bh_x, Bh_z = legs[0]
        ffx, ffz, sfx, sfz, sgf, Af_x, Af_z, Bf_x, Bf_z = legs[1]
        dx, dz = ffx - fhx, ffz - fhz
        d2 = np.maximum(dx * dx + dz * dz, 1e-12)
        beta = np.arctan2(dz, dx)
        rh2, rf2 = shx * shx + shz * shz, sfx * sfx + sfz * sfz
        rh, rf = np.sqrt(rh2), np.sqrt(rf2)
        k = self.model.params
        f_ah = -k.k_alpha * (-np.arctan2(shx, shz) - beta)  # spring forces of eq. (10)-(11)
        f_af = -k.k_alpha * (-np.arctan2(sfx, sfz) - beta)
        f_rh = -k.k_r * (rh - k.r0)
        f_rf = -k.k_r * (rf - k.r0)
        bx, bz = -dz / d2, dx / d2  # ∂β/∂d
        # w = Σ f_i ∂p_i/∂foot, per foot; then τ = J^T w
        whx = f_ah * (shz / rh2 + bx) + f_af * bx - f_rh * shx / rh
        whz = f_ah * (-shx / rh2 + bz) + f_af * bz - f_rh * shz / rh
        wfx = -f_ah * bx + f_af * (sfz / rf2 - bx) - f_rf * sfx / rf
        wfz = -f_ah * bz + f_af * (-sfx / rf2 - bz) - f_rf * sfz / rf
        out = np.empty(q.shape)
        out[..., 0] = sgh * (-Ah_z * whx + Ah_x * whz)
        out[..., 1] = sgh * (-Bh_z * whx + Bh_x * whz)
        out[..., 2] = sgf * (-Af_z * wfx + Af_x * wfz)
        out[..., 3] = sgf * (-Bf_z * wfx + Bf_x * wfz)
        return out

    def torques_from_geometry(self, q_pair: ArrayLike) -> Array:
        """Reference form of :meth:`torques_exact`: ``(∂p/∂q)^T f_k(p)`` with the matrices of :meth:`geometry`."""
        g = self.geometry(q_pair)
        return np.einsum("...ij,...i->...j", g.dp_dq, self.model.spring_forces_p(g.p))

    # ------------------------------------------------------------------ inverse
    def configuration(self, p: ArrayLike) -> Array:
        """Inverse of :meth:`geometry`: the pair's joints (..., 4) [rad] for polar coordinates p (..., 4)
        (:func:`~wbc_modes.robot.kinematics.pair_configuration`)."""
        return pair_configuration(self.hind, self.front, p)

    # ------------------------------------------------------------------ polynomial (§VI-A)
    def sample_workspace(self, n: int, rng: np.random.Generator, alpha: tuple[float, float],
                         reach: tuple[float, float]) -> Array:
        """Random pair configurations (n, 4) with both legs' α (relative to the feet line) in ``alpha``
        [rad] and r in ``reach`` [m]: the stance, attack and retracted (q_fix) configurations."""
        p = np.stack([rng.uniform(*alpha, n), rng.uniform(*reach, n), rng.uniform(*alpha, n),
                      rng.uniform(*reach, n)], axis=-1)
        return self.configuration(p)

    def fit_polynomial(self, degree: int = 7, n_fit: int = 4000, n_check: int = 4000,
                       alpha: tuple[float, float] = (-0.55, 0.55), reach: tuple[float, float] | None = None,
                       seed: int = 0) -> PolynomialFit:
        """Fit and keep a polynomial potential (see :func:`~wbc_modes.robot.spring_fit.fit_pair_polynomial`)."""
        self._poly, self.fit = fit_pair_polynomial(self, degree, n_fit, n_check, alpha, reach, seed)
        return self.fit

    def in_workspace(self, q_pair: ArrayLike) -> NDArray[np.bool_]:
        """True where p(q) lies inside the fitted workspace box (α and r ranges of both legs)."""
        if self.fit is None:
            self.fit_polynomial()
        assert self.fit is not None
        return in_workspace(self.fit, self.geometry(q_pair).p)

    def torques_polynomial(self, q_pair: ArrayLike, guard: bool = True) -> Array:
        """Polynomial approximation of τ_k(q) [N m] (..., 4); fits on first use (degree 7).

        A polynomial is only valid where it was fitted: with ``guard`` (default) configurations whose
        p(q) leaves the fitted workspace box use the exact torques instead (e.g. a leg folded in a fall).
        """
        if self._poly is None:
            self.fit_polynomial()
        assert self._poly is not None
        q = np.asarray(q_pair, dtype=float)
        tau = polynomial_torques(self._poly, q)
        if guard:
            inside = self.in_workspace(q)
            if not np.all(inside):
                tau = np.where(inside[..., None], tau, self.torques_exact(q))
        return tau

    def potential_polynomial(self, q_pair: ArrayLike) -> Array:
        """Polynomial potential [J], equal to U_k(p(q)) up to an additive constant."""
        if self._poly is None:
            self.fit_polynomial()
        assert self._poly is not None
        return polynomial_potential(self._poly, np.asarray(q_pair, dtype=float))

class JointSprings:
    """The robot's joint springs: one :class:`PairSpring` per diagonal pair (§VI-A).

    Torques are in the description's joint order (``desc.joint_names``: FL hip, FL knee, ..., HR knee).

    Args:
        desc: Robot description (``robots.load(...)``).
        k_alpha: Torsional stiffness per leg [N m/rad] (default: the description's, Table I: 10).
        k_r: Radial stiffness per leg [N/m] (default: Table I: 650).
        r0: Rest length [m] (default: Table I: 0.21).
        mode: "exact" or "polynomial".
        degree: Degree of the polynomial potential (torques: degree - 1) for ``mode="polynomial"``.
        params: Full reduced-model parameters instead of ``k_alpha, k_r, r0`` (only k_α, k_r, r0 are used).
    """

    def __init__(self, desc: RobotDescription, k_alpha: float | None = None, k_r: float | None = None,
                 r0: float | None = None, mode: SpringMode = "exact", degree: int = 7,
                 params: SagittalParams | None = None) -> None:
        if mode not in ("exact", "polynomial"):
            raise ParameterError(f"spring mode must be 'exact' or 'polynomial', got {mode!r}")
        self.desc = desc
        self.mode: SpringMode = mode
        legs = planar_legs(desc)
        if params is None:
            s = desc.springs
            k_alpha = float(s["k_alpha"] if k_alpha is None else k_alpha)
            k_r = float(s["k_r"] if k_r is None else k_r)
            r0 = float(s["r0"] if r0 is None else r0)
            a = 0.5 * abs(legs[desc.diagonal_pairs[0][1]].hip[0] - legs[desc.diagonal_pairs[0][0]].hip[0])
            # only k_alpha, k_r, r0 enter U_k; m, I_b are the lumped trunk's (§VI-A) for a valid SagittalParams
            params = SagittalParams(m=desc.total_mass, I_b=0.1, k_alpha=k_alpha, k_r=k_r, a=a, r0=r0)
        self.params = params
        self.reduced = ReducedModel(params)
        names = desc.joint_names
        self.pairs: list[PairSpring] = []
        self.pair_indices: list[Array] = []
        fitted: dict[tuple[tuple, tuple], PairSpring] = {}
        for hind, front in desc.diagonal_pairs:
            sp = PairSpring(legs[hind], legs[front], self.reduced)
            key = (_shape_key(legs[hind]), _shape_key(legs[front]))
            if mode == "polynomial":
                ck = (key, params.k_alpha, params.k_r, params.r0, degree)
                if key in fitted:  # left and right pairs are identical in the plane: share the fit
                    sp._poly, sp.fit = fitted[key]._poly, fitted[key].fit
                elif ck in _FIT_CACHE:  # the same fit made earlier in this process
                    sp._poly, sp.fit = _FIT_CACHE[ck]
                    fitted[key] = sp
                else:
                    sp.fit_polynomial(degree=degree)
                    _FIT_CACHE[ck] = (sp._poly, sp.fit)
                    fitted[key] = sp
            self.pairs.append(sp)
            idx = [names.index(j) for leg in (hind, front) for j in desc.legs[leg].joints]
            self.pair_indices.append(np.array(idx))
        self._n_joints = len(names)
        keys = {(_shape_key(legs[h]), _shape_key(legs[f])) for h, f in desc.diagonal_pairs}
        self._shared = len(keys) == 1 and (mode == "exact" or all(p._poly is self.pairs[0]._poly for p in self.pairs))
        self._all_idx = np.stack(self.pair_indices)  # (n_pairs, 4)
        self._single = (self._n_joints,)
        # the compiled kernels' constants and joints per pair (spring_kernels.springs_compiled / regressors_compiled)
        self._consts = np.array([list(sp.constants) for sp in self.pairs], dtype=np.float64)
        self._idx = np.array(self.pair_indices, dtype=np.int64).reshape(len(self.pairs), 4)
        self._pair_rows: dict[tuple[int, ...], tuple[Array, Array, Array]] = {}  # pairs_potential's subsets
    @property
    def fit(self) -> PolynomialFit | None:
        """Polynomial fit report of the first pair (None in exact mode)."""
        return self.pairs[0].fit

    def torques(self, q_joints: ArrayLike) -> Array:
        """τ_k = -∂U_k(q)/∂q [N m] for the 8 joints (..., 8), summed over the diagonal pairs (eqs. 10-11, §VI-A).

        One configuration (8,) in exact mode takes the fused scalar kernel (:func:`pair_spring_scalar`).
        """
        q = np.asarray(q_joints, dtype=float)
        if q.shape == self._single and self.mode == "exact":
            fast = self._scalar(q, True)
            if fast is not None:
                return np.array(fast[0])
        if q.shape[-1:] != (self._n_joints,):
            raise ParameterError(f"q_joints must be (..., {self._n_joints}) in order {self.desc.joint_names}, "
                                 f"got shape {q.shape}")
        out = np.zeros(q.shape)
        if self._shared:  # identical pairs (left/right overlap in the plane): one batched evaluation
            sp = self.pairs[0]
            qp = q[..., self._all_idx]
            tp = sp.torques_exact(qp) if self.mode == "exact" else sp.torques_polynomial(qp)
            out[..., self._all_idx] = tp
            return out
        for sp, idx in zip(self.pairs, self.pair_indices):
            qp = q[..., idx]
            out[..., idx] = sp.torques_exact(qp) if self.mode == "exact" else sp.torques_polynomial(qp)
        return out

    def parameter_gradients(self, q_joints: ArrayLike) -> Array:
        """∂τ_k/∂θ for θ = (k_α, k_r, k_r r0) (8, 3) [N m/(N m/rad), N m/(N/m), N m/N] at one configuration.

        Eq. (10) is linear in θ (U_k = ½ k_α Σ α² + ½ k_r Σ r² − k_r r0 Σ r + const), so
        τ_k(q; θ + Δθ) = τ_k(q; θ) + (∂τ_k/∂θ) Δθ exactly, and τ_k = (∂τ_k/∂θ) θ; column 3 is ∂τ_k/∂r0 / k_r
        (:func:`pair_spring_regressors`).
        """
        q = np.asarray(q_joints, dtype=np.float64)
        if q.shape != self._single:
            raise ParameterError(f"q_joints must be ({self._n_joints},) in order {self.desc.joint_names}, "
                                 f"got shape {q.shape}")
        out = np.empty((self._n_joints, 3))
        if not regressors_compiled(q, self._consts, self._idx, out):  # compiled pair_spring_regressors
            raise ValueError(f"spring parameter gradients are not finite at q_joints={q.tolist()}")
        return out

    def potential(self, q_joints: ArrayLike) -> Array:
        """Total spring potential Σ_pairs U_k(p_pair(q)) [J] (exact; eq. 10); one configuration: scalar kernel."""
        q = np.asarray(q_joints, dtype=float)
        if q.shape == self._single:
            fast = self._scalar(q, False)
            if fast is not None:
                return np.float64(fast[1])  # type: ignore[return-value]
        total = np.zeros(q.shape[:-1])
        for sp, idx in zip(self.pairs, self.pair_indices):
            total = total + sp.potential_exact(q[..., idx])
        return total

    def pairs_potential(self, q_joints: Array, pairs: tuple[int, ...]) -> float:
        """Σ U_k (eq. 10, exact) of the pairs ``pairs`` (indices) at one configuration (8,) [J], by the compiled
        scalar kernel (:func:`~wbc_modes.robot.spring_kernels.springs_compiled` on those pairs' rows): a
        controller's per-tick stance energy.  NaN or inf where the kernel cannot evaluate it (non-finite angles, a
        foot at its hip): the caller then takes :meth:`PairSpring.potential_exact`."""
        sub = self._pair_rows.get(pairs)
        if sub is None:
            rows = list(pairs)
            sub = self._pair_rows[pairs] = (self._consts[rows].copy(), self._idx[rows].copy(),
                                            np.empty(self._n_joints))
        return float(springs_compiled(q_joints, sub[0], sub[1], False, sub[2]))

    def torques_and_potential(self, q_joints: ArrayLike) -> tuple[Array, Array]:
        """(:meth:`torques`, :meth:`potential`) in one call: one kernel pass for a single exact configuration."""
        q = np.asarray(q_joints, dtype=float)
        if q.shape == self._single and self.mode == "exact":
            fast = self._scalar(q, True)
            if fast is not None:
                return np.array(fast[0]), np.float64(fast[1])  # type: ignore[return-value]
        return self.torques(q), self.potential(q)

    def _scalar(self, q: Array, want_torques: bool) -> tuple[list[float], float] | None:
        """Torques (joint order) and potential of one configuration by :func:`pair_spring_scalar` (its compiled
        all-pairs form, :func:`~wbc_modes.robot.spring_kernels.springs_compiled`).

        None if the kernel cannot evaluate it (non-finite angles, a foot at its hip): the callers then use
        the numpy form, which gives the same nan / inf as before.
        """
        tau = np.empty(self._n_joints)
        U = springs_compiled(np.ascontiguousarray(q, dtype=np.float64), self._consts, self._idx, want_torques, tau)
        if not (math.isfinite(U) and math.isfinite(float(tau.sum()))):
            return None
        return tau, U

    def pair_geometry(self, q_joints: ArrayLike, pair: int | tuple[str, str]) -> PairGeometry:
        """Closed-chain coordinates of one pair (index, or (hind, front) names)."""
        i = self._pair_index(pair)
        return self.pairs[i].geometry(np.asarray(q_joints, dtype=float)[..., self.pair_indices[i]])

    def _pair_index(self, pair: int | tuple[str, str]) -> int:
        if isinstance(pair, int):
            if not 0 <= pair < len(self.pairs):
                raise ParameterError(f"pair index must be in [0, {len(self.pairs)}), got {pair}")
            return pair
        pairs = [tuple(p) for p in self.desc.diagonal_pairs]
        if tuple(pair) not in pairs:
            raise ParameterError(f"unknown diagonal pair {pair!r}; pairs (hind, front) are {pairs}")
        return pairs.index(tuple(pair))


#: Polynomial fits by (pair geometry, k_alpha, k_r, r0, degree): fitting takes about a second.
_FIT_CACHE: dict[tuple, tuple] = {}


def _shape_key(leg: PlanarLeg) -> tuple:
    return (leg.hip, leg.u1, leg.u2, leg.sigma, leg.knee_forward)
