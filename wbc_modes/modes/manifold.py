"""The eigenmanifold of one nonlinear mode: its orbits, embedding X(ξ, ξ̇), Ẋ(ξ, ξ̇), file and cache.

Eq. (13): the eigenmanifold is the 2-D invariant surface ``{(X(ξ, ξ̇), Ẋ(ξ, ξ̇))}`` in the 6-D state
space, parametrised by a master variable ξ and its rate.  The master variable is the coordinate of the
linear mode the family starts from: ``x`` for the swing mode (the paper's choice, §III-C), ``z`` for the
vertical mode and ``φ`` for the rotational one; the retraction π(x_b) picks that coordinate.

X and Ẋ are least-squares polynomial fits in the normalised master plane
``(u, w) = (ξ / ξ_max, ξ̇ / ξ̇_max)`` over every sample of every computed orbit, of configurable total
degree; ``fit_error`` reports their max error against the exact orbits.  The polynomial is trusted only
on the computed domain, the region enclosed by the highest-energy orbit: a query outside it is
**clamped** — moved along the ray from the equilibrium, in the normalised master plane, onto that orbit
— so X stays bounded and continuous (``in_domain`` tells whether a point was inside).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..cache import default_cache_dir
from ..errors import EnergyOutOfRangeError, ManifoldFileError, ParameterError
from ..params import SagittalParams
from ..reduced.model import ReducedModel
from .continuation import MODES, continue_mode
from .polynomial import PointEvaluator, design, monomials
from .shooting import STATE_NAMES, BrakeSolution, Orbit, full_period, solve_brake_orbits, steps_for

__all__ = ["Eigenmanifold", "ManifoldSettings", "compute_eigenmanifold", "default_cache_dir"]

Array = NDArray[np.float64]

_FORMAT_VERSION = 2
#: Version of the numbers the computation produces, part of the cache key: bump it whenever a change moves the
#: orbits at any digit (2: the compiled shooting integrator, ``_shooting_kernel``), so that a cache written by
#: older code is not loaded.  Runs are bit-reproducible only on the same manifold: on seeds 0-99 of the 14 J
#: pronk's 5 mm height field a cache from the numpy integrator and one from the compiled kernel (orbits 1e-15
#: apart) gave 15 different outcomes, 90 and 87 of 100 without a fall (docs/robustness_notes.md).
NUMERICS_VERSION = 2
_MASTER = {"swing": 0, "vertical": 1, "rotational": 2}


@dataclass(frozen=True)
class ManifoldSettings:
    """Numerical settings of :func:`compute_eigenmanifold` (part of the cache key).

    Attributes:
        n_orbits: Orbits equally spaced in energy over ``energy_range`` (>= 2).
        n_interior: Extra orbits between the equilibrium and ``energy_range[0]`` (fit data only).
        degree: Total degree of the polynomial fit of X, Ẋ.
        steps_per_radian: Fixed integration steps per radian of the fastest linear mode, final orbits.
        coarse_steps_per_radian: The same for the continuation's coarse corrector.
        tol: Newton tolerance of the final shooting [m/s] (max-norm of the brake conditions).
        samples_per_period: Fixed steps (samples) per period of each stored orbit.
    """

    n_orbits: int = 60
    n_interior: int = 12
    degree: int = 14
    steps_per_radian: float = 8.0
    coarse_steps_per_radian: float = 4.0
    tol: float = 1e-12
    samples_per_period: int = 240

    def __post_init__(self) -> None:
        for name, low in (("n_orbits", 2), ("n_interior", 0), ("degree", 1), ("samples_per_period", 16)):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value < low:
                raise ParameterError(f"ManifoldSettings.{name} must be an integer >= {low}, got {value!r}")
        for name in ("steps_per_radian", "coarse_steps_per_radian", "tol"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ParameterError(f"ManifoldSettings.{name} must be finite and > 0, got {value!r}")


_monomials, _design = monomials, design  # the fit's design matrix (wbc_modes.modes.polynomial)


class Eigenmanifold:
    """A computed eigenmanifold (one mode of the reduced model's double-support dynamics).

    Build it with :func:`compute_eigenmanifold`; load a saved one with :meth:`load`.

    Attributes:
        model: The reduced model it belongs to.
        mode: ``"swing"``, ``"vertical"`` or ``"rotational"``.
        master: Index in x_b of the master variable ξ (0: x, 1: z, 2: φ).
        energy_range: ``(E_min, E_max)`` [J] in which :meth:`orbit` is available and ``orbits`` lie.
        orbits: The computed orbits in ``energy_range``, sorted by energy.
        interior_orbits: Orbits between the equilibrium and ``E_min`` (used for the fit only).
        fit_error: Max absolute error of the polynomial X, Ẋ against the exact orbit samples, per
            state name (``"z"``, ``"zdot"``, ...).
        settings: The numerical settings used.
        continuation: Summary of the continuation run (dict).
    """

    def __init__(
        self,
        model: ReducedModel,
        mode: str,
        energy_range: tuple[float, float],
        solution: BrakeSolution,
        orbits: list[Orbit],
        settings: ManifoldSettings,
        continuation: dict[str, Any],
        fit: tuple[Array, dict[str, float]] | None = None,
    ) -> None:
        self.model = model
        self.mode = mode
        self.master = _MASTER[mode]
        self.energy_range = (float(energy_range[0]), float(energy_range[1]))
        self.settings = settings
        self.continuation = continuation
        order = np.argsort(solution.energy)
        self._sol = BrakeSolution(
            solution.q0[order], solution.t_half[order], solution.energy[order], solution.iterations,
            solution.residual[order],
        )
        all_orbits = [orbits[i] for i in order]
        e_min = self.energy_range[0] - 1e-9
        self.orbits: list[Orbit] = [o for o in all_orbits if o.energy >= e_min]
        self.interior_orbits: list[Orbit] = [o for o in all_orbits if o.energy < e_min]
        self._all = all_orbits
        self._refined: dict[float, Orbit] = {}
        e_eq = float(model.energy(model.equilibrium(), np.zeros(3)))
        self._e_eq = e_eq
        self._guess_spline: Any = None  # the Newton guess of orbit(E): a spline in s, built on first use
        self._fit(fit)

    def _guess(self, s: Any) -> Array:
        """Initial guess [q0 (3), t_half] of the orbit at s = sqrt(E - E_eq): cubic spline through the solved
        orbits (scipy.interpolate loads on first use: a manifold loaded from the cache may never need it)."""
        if self._guess_spline is None:
            from scipy.interpolate import CubicSpline

            sol = self._sol
            knots = np.sqrt(np.maximum(sol.energy - self._e_eq, 0.0))
            self._guess_spline = CubicSpline(knots, np.column_stack([sol.q0, sol.t_half]), axis=0)
        return np.asarray(self._guess_spline(s))

    # ------------------------------------------------------------------ fit
    def _fit(self, fit: tuple[Array, dict[str, float]] | None) -> None:
        """Least-squares polynomial X, Ẋ over all orbit samples (or reuse a saved fit)."""
        m = self.master
        outer = self._all[-1].states
        self._xi_scale = float(np.max(np.abs(outer[:, m])))
        self._rate_scale = float(np.max(np.abs(outer[:, 3 + m])))
        self._powers = _monomials(self.settings.degree)
        if fit is not None:
            self._coef, self.fit_error = fit[0], dict(fit[1])
        else:
            data = np.concatenate([o.states for o in self._all], axis=0)
            A = _design(data[:, m] / self._xi_scale, data[:, 3 + m] / self._rate_scale, self._powers)
            self._coef, *_ = np.linalg.lstsq(A, data, rcond=None)
            self._coef[:, m] = 0.0
            self._coef[:, 3 + m] = 0.0
            err = np.abs(A @ self._coef - data)
            err[:, m] = err[:, 3 + m] = 0.0
            self.fit_error = {n: float(e) for n, e in zip(STATE_NAMES, err.max(axis=0))}
        # domain boundary: polar radius of the outermost orbit in the normalised plane
        uo, wo = outer[:, m] / self._xi_scale, outer[:, 3 + m] / self._rate_scale
        th, rho = np.arctan2(wo, uo), np.hypot(uo, wo)
        idx = np.argsort(th)
        th, rho = th[idx], rho[idx]
        self._bound_th = np.concatenate([th[-1:] - 2 * np.pi, th, th[:1] + 2 * np.pi])
        self._bound_rho = np.concatenate([rho[-1:], rho, rho[:1]])
        self._point = PointEvaluator(self._coef, self._powers, self._xi_scale, self._rate_scale, self._bound_th,
                                     self._bound_rho, m)

    def _normalise(self, xi: ArrayLike, xi_dot: ArrayLike) -> tuple[Array, Array, Array]:
        u = np.asarray(xi, dtype=float) / self._xi_scale
        w = np.asarray(xi_dot, dtype=float) / self._rate_scale
        u, w = np.broadcast_arrays(u, w)
        rho = np.hypot(u, w)
        rho_max = np.interp(np.arctan2(w, u), self._bound_th, self._bound_rho)
        return u, w, rho_max / np.maximum(rho, 1e-300)

    def in_domain(self, xi: ArrayLike, xi_dot: ArrayLike) -> NDArray[np.bool_]:
        """True where (ξ, ξ̇) lies inside the computed domain (the highest-energy orbit)."""
        return self._normalise(xi, xi_dot)[2] >= 1.0

    def state(self, xi: ArrayLike, xi_dot: ArrayLike) -> Array:
        """(X, Ẋ)(ξ, ξ̇) as one (..., 6) array; clamped outside the domain (module docstring)."""
        u, w, ratio = self._normalise(xi, xi_dot)
        c = np.minimum(ratio, 1.0)
        out = _design(u * c, w * c, self._powers) @ self._coef
        m = self.master
        out[..., m] = np.asarray(xi, dtype=float) * np.ones_like(u)
        out[..., 3 + m] = np.asarray(xi_dot, dtype=float) * np.ones_like(u)
        return out

    def state_at(self, xi: float, xi_dot: float) -> list[float]:
        """:meth:`state` at one finite point as six floats ``[X, Ẋ]`` (the 1 kHz controller's path; equal up to
        rounding, :class:`~wbc_modes.modes.polynomial.PointEvaluator`)."""
        return self._point(float(xi), float(xi_dot))

    def X(self, xi: ArrayLike, xi_dot: ArrayLike) -> Array:
        """Configuration on the manifold X(ξ, ξ̇) = [x, z, φ] (..., 3), eq. (13); X's master entry is ξ."""
        return self.state(xi, xi_dot)[..., :3]

    def Xdot(self, xi: ArrayLike, xi_dot: ArrayLike) -> Array:
        """Velocity on the manifold Ẋ(ξ, ξ̇) = [ẋ, ż, φ̇] (..., 3), eq. (13); Ẋ's master entry is ξ̇."""
        return self.state(xi, xi_dot)[..., 3:]

    def retraction(self, x_b: ArrayLike) -> Array:
        """The retraction π(x_b) = ξ (§III-C): the master coordinate of x_b."""
        return np.asarray(x_b, dtype=float)[..., self.master]

    # ------------------------------------------------------------------ orbits
    def orbit(self, energy: float) -> Orbit:
        """The exact orbit of energy ``energy`` [J] (Newton-refined; cached).

        Raises:
            EnergyOutOfRangeError: outside ``energy_range``.
        """
        e = float(energy)
        lo, hi = self.energy_range
        if not np.isfinite(e) or not (lo - 1e-9 <= e <= hi + 1e-9):
            raise EnergyOutOfRangeError(
                f"energy {energy!r} J is outside the {self.mode} eigenmanifold's range [{lo:.6g}, {hi:.6g}] J"
            )
        for o in self.orbits:
            if abs(o.energy - e) <= 1e-12 * max(1.0, e):
                return o
        key = round(e, 12)
        if key not in self._refined:
            g = self._guess(np.sqrt(e - self._e_eq))
            n_half = steps_for(self.model, float(g[3]), self.settings.steps_per_radian)
            sol = solve_brake_orbits(
                self.model, np.array([e]), g[None, :3], g[3:4], n_half, tol=self.settings.tol
            )
            self._refined[key] = full_period(self.model, sol, self.settings.samples_per_period)[0]
        return self._refined[key]

    @property
    def energies(self) -> Array:
        """Energies of :attr:`orbits` [J]."""
        return np.array([o.energy for o in self.orbits])

    def report(self) -> dict[str, Any]:
        """JSON-able summary: range, counts, worst residual / drift, max |φ|, fit errors, continuation."""
        orbs = self.orbits
        return {
            "mode": self.mode,
            "energy_range": list(self.energy_range),
            "n_orbits": len(orbs),
            "period_range": [min(o.period for o in orbs), max(o.period for o in orbs)],
            "max_residual": max(o.residual for o in orbs),
            "max_energy_drift": max(o.energy_drift for o in orbs),
            "max_abs_phi": max(o.max_abs("phi") for o in orbs),
            "max_abs_x": max(o.max_abs("x") for o in orbs),
            "max_floquet_modulus": max(float(np.max(np.abs(o.floquet))) for o in orbs),
            "fit_degree": self.settings.degree,
            "fit_error": self.fit_error,
            "continuation": self.continuation,
        }

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save to an ``.npz`` file holding the parameters, settings, orbits and shooting solutions."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {
            "format_version": _FORMAT_VERSION,
            "params": self.model.params.as_dict(),
            "mode": self.mode,
            "energy_range": list(self.energy_range),
            "settings": self.settings.__dict__,
            "continuation": self.continuation,
            "fit_error": self.fit_error,
        }
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp.npz")  # concurrent writers never share a tmp file
        np.savez_compressed(
            tmp,
            meta=np.array(json.dumps(meta)),
            q0=self._sol.q0,
            t_half=self._sol.t_half,
            energy=self._sol.energy,
            residual_shoot=self._sol.residual,
            states=np.stack([o.states for o in self._all]),
            times=np.stack([o.times for o in self._all]),
            period=np.array([o.period for o in self._all]),
            residual=np.array([o.residual for o in self._all]),
            drift=np.array([o.energy_drift for o in self._all]),
            floquet=np.stack([o.floquet for o in self._all]),
            fit_coef=self._coef,
        )
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str], model: ReducedModel | None = None) -> Eigenmanifold:
        """Load a saved manifold.

        Args:
            path: File written by :meth:`save`.
            model: If given, the file must have been made for ``model.params``.

        Raises:
            ManifoldFileError: unreadable file, other format version, or other parameters (the
                message lists each differing parameter with both values).
        """
        try:
            with np.load(Path(path), allow_pickle=False) as f:
                data = {k: f[k] for k in f.files}
            meta = json.loads(str(data["meta"]))
        except (OSError, ValueError, KeyError) as exc:
            raise ManifoldFileError(f"cannot read eigenmanifold file {str(path)!r}: {exc}") from exc
        if meta.get("format_version") != _FORMAT_VERSION:
            raise ManifoldFileError(
                f"eigenmanifold file {str(path)!r} has format version {meta.get('format_version')!r}, "
                f"expected {_FORMAT_VERSION}"
            )
        params = SagittalParams(**meta["params"])
        if model is not None and model.params != params:
            diff = ", ".join(
                f"{k}: file {v:g} vs model {getattr(model.params, k):g}"
                for k, v in params.as_dict().items()
                if v != getattr(model.params, k)
            )
            raise ManifoldFileError(f"eigenmanifold file {str(path)!r} was made for other parameters ({diff})")
        model = model if model is not None else ReducedModel(params)
        missing = {"energy", "period", "times", "states", "residual", "drift", "floquet", "q0", "t_half",
                   "residual_shoot", "fit_coef"} - set(data)
        if missing:
            raise ManifoldFileError(f"eigenmanifold file {str(path)!r} lacks arrays {sorted(missing)}")
        orbits = [
            Orbit(float(e), float(T), t, s, float(r), float(d), fl)
            for e, T, t, s, r, d, fl in zip(
                data["energy"], data["period"], data["times"], data["states"], data["residual"],
                data["drift"], data["floquet"],
            )
        ]
        sol = BrakeSolution(data["q0"], data["t_half"], data["energy"], 0, data["residual_shoot"])
        return cls(
            model, meta["mode"], tuple(meta["energy_range"]), sol, orbits, ManifoldSettings(**meta["settings"]),
            meta["continuation"], fit=(data["fit_coef"], meta["fit_error"]),
        )


def _cache_key(params: SagittalParams, mode: str, energy_range: tuple[float, float], s: ManifoldSettings) -> str:
    blob = json.dumps(
        {"v": _FORMAT_VERSION, "n": NUMERICS_VERSION, "p": params.as_dict(), "m": mode, "r": list(energy_range),
         "s": s.__dict__},
        sort_keys=True,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def compute_eigenmanifold(
    model: ReducedModel,
    mode: str = "swing",
    energy_range: tuple[float, float] = (8.8, 20.0),
    *,
    settings: ManifoldSettings | None = None,
    cache: bool = True,
    cache_dir: str | os.PathLike[str] | None = None,
    allow_partial: bool = False,
) -> Eigenmanifold:
    """Compute (or load from the cache) the eigenmanifold of ``mode`` over ``energy_range``.

    Pipeline: continuation of brake orbits from the equilibrium (:func:`continue_mode`, coarse
    accuracy) → batch Newton refinement of ``n_orbits`` orbits equally spaced in energy plus
    ``n_interior`` below the range, at full accuracy → one full period each with the monodromy
    matrix → polynomial fit of X, Ẋ.

    Args:
        model: The reduced model.
        mode: ``"swing"`` (paper's gait mode), ``"vertical"`` (hopping in place) or ``"rotational"``.
        energy_range: ``(E_min, E_max)`` [J], above the equilibrium energy.
        settings: Numerical settings (defaults: :class:`ManifoldSettings`).
        cache: Load from / save to the cache directory (keyed by parameters, mode, range, settings).
        cache_dir: Cache directory (default :func:`default_cache_dir`).
        allow_partial: If the continuation stops before ``E_max``, return the manifold up to where it
            got (``energy_range`` shrinks, ``continuation["complete"]`` is False) instead of raising.

    Raises:
        ParameterError: unknown mode, or a range that is not finite, increasing and above E_eq.
        ConvergenceError: the continuation stopped before E_max and ``allow_partial`` is False.
    """
    from ..errors import ConvergenceError

    if mode not in MODES:
        raise ParameterError(f"unknown mode {mode!r}; expected one of {MODES}")
    settings = settings or ManifoldSettings()
    try:
        e_lo, e_hi = (float(v) for v in energy_range)
    except (TypeError, ValueError):
        raise ParameterError(f"energy_range must be (E_min, E_max) in J, got {energy_range!r}") from None
    e_eq = float(model.energy(model.equilibrium(), np.zeros(3)))
    if not (np.isfinite(e_lo) and np.isfinite(e_hi) and e_eq < e_lo < e_hi):
        raise ParameterError(
            f"energy_range must satisfy E_eq = {e_eq:.6g} J < E_min < E_max (finite), got {energy_range!r}"
        )
    path = None
    if cache:
        path = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        path = path / f"{mode}_{_cache_key(model.params, mode, (e_lo, e_hi), settings)}.npz"
        if path.exists():
            try:
                return Eigenmanifold.load(path, model)
            except ManifoldFileError:
                pass  # stale or corrupt cache entry: recompute and overwrite
    lin = model.linearize()
    w_max = float(np.max(lin.frequencies))
    t_half0 = np.pi / lin.frequencies[lin.names.index(mode)]
    n_coarse = max(8, int(np.ceil(w_max * t_half0 * settings.coarse_steps_per_radian)))
    cont = continue_mode(model, mode, e_hi, n_steps=n_coarse, tol=1e-10)
    if not cont.complete:
        if not allow_partial or cont.reached <= e_lo:
            raise ConvergenceError(
                f"continuation of the {mode} mode stopped at E = {cont.reached:.6g} J before E_max = {e_hi} J: "
                f"{cont.reason}"
            )
        e_hi = cont.reached
    s_lo = np.sqrt(e_lo - e_eq)
    energies = np.concatenate(
        [
            e_eq + (s_lo * np.arange(1, settings.n_interior + 1) / (settings.n_interior + 1)) ** 2,
            np.linspace(e_lo, e_hi, settings.n_orbits),
        ]
    )
    from scipy.interpolate import CubicSpline  # slow to import: only when a manifold is computed

    guess = CubicSpline(cont.s, np.column_stack([cont.q0, cont.t_half]), axis=0)(np.sqrt(energies - e_eq))
    n_half = max(8, int(np.ceil(w_max * float(np.max(guess[:, 3])) * settings.steps_per_radian)))
    sol = solve_brake_orbits(model, energies, guess[:, :3], guess[:, 3], n_half, tol=settings.tol)
    orbits = full_period(model, sol, settings.samples_per_period)
    summary = {
        "complete": cont.complete,
        "reached": cont.reached,
        "reason": cont.reason,
        "stages": cont.stages,
        "coarse_orbits": len(cont.s),
        "coarse_steps_per_half_period": n_coarse,
        "steps_per_half_period": n_half,
        "newton_iterations_final": int(sol.iterations),
    }
    man = Eigenmanifold(model, mode, (e_lo, e_hi), sol, orbits, settings, summary)
    if path is not None:
        man.save(path)
    return man
