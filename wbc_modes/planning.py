"""Gait planning from the swing eigenmanifold: touch-down state, attack configuration, speed (paper §IV).

Eq. (15) picks, on the modal orbit of energy E^d, the touch-down (TD) state where the ground-reaction
forces (GRF) the springs produce become feasible for both feet — ``F_z >= 0`` and ``|F_x| <= μ F_z``
— with ``ż < 0`` (the trunk lands while falling).  The legs are then held in flight at the attack
configuration ``p_atk = h(x_b,TD)`` (eq. 5), so that the next touch-down lands exactly on the mode, and
the double-support phase ends at the mirror image of the TD state (take-off, TO), where the orbit leaves
the feasible set.

Direction of travel and the paper's ``s_x``
-------------------------------------------
For Table I the swing mode's CoM path is **U-shaped**: z is highest at the turning points and lowest at
x = 0 (x measured from the midpoint of the feet).  ``ż < 0`` therefore happens on the half of the
swing that approaches x = 0, so a gait towards +x (``direction = +1``, ẋ > 0) touches down **behind**
the feet midpoint (``x_TD < 0``) and takes off in front of it (``x_TO = -x_TD > 0``).  The paper's
``s_x = sign(x_TD)`` is thus ``-direction`` for this mode; :attr:`GaitPlan.s_x` reports it.  The public
``direction`` argument always means the direction of travel (+1: towards +x).

Planning is exact: it re-integrates the Newton-refined orbit of :meth:`Eigenmanifold.orbit` over one period with
the shooting's compiled fixed-step DOP853 (:func:`~wbc_modes.modes.shooting.integrate`), brackets the boundary of
the feasible set on its steps and locates it by root finding on a single step from the bracket's start (the step
of an 8th-order scheme is as accurate inside as at its end, so the root is as exact as the grid).  Polynomial
approximations x_TD(E), z_TD(E) (Fig. 6) are fitted on the manifold's stored orbits; ``speed(E)`` (Fig. 7) and
its inverse are exact.

Feasible gaits need the turning points of the orbit to be *infeasible* (otherwise the feasible arc is
the whole orbit and "where feasibility begins" is the turning point itself: zero vertical speed, no
flight phase).  For Table I and μ = 1 this holds above E* ≈ 9.22 J; :attr:`GaitPlanner.gait_energy_range`
gives the exact bound, and planning below it raises :class:`~wbc_modes.errors.InfeasibleGaitError`.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.polynomial import Polynomial
from numpy.typing import ArrayLike, NDArray

from ._validate import positive
from .errors import EnergyOutOfRangeError, InfeasibleGaitError, ParameterError, PlanningError
from .gait_plan import GaitPlan, TouchdownFit, grf_margin
from .modes.manifold import NUMERICS_VERSION, default_cache_dir
from .reduced.model import ReducedModel

if TYPE_CHECKING:  # pragma: no cover
    from .modes import Eigenmanifold, Orbit

__all__ = ["GaitPlan", "GaitPlanner", "TouchdownFit", "grf_margin"]

Array = NDArray[np.float64]

_PLAN_FORMAT = 3  # bump when GaitPlan or the planning changes (3: the compiled fixed-step re-integration)


class GaitPlanner:
    """Plans the touch-down state and attack configuration of the modal gait, eq. (15).

    Args:
        model: The reduced model.
        manifold: Its swing eigenmanifold (``compute_eigenmanifold(model, mode="swing")``).
        mu: Friction coefficient between feet and ground (> 0, finite); the paper uses 1.0 for the reduced
            model and 0.8 as a safety margin on the full robot.
        fit_degree: Degree of the polynomial approximations x_TD(E), z_TD(E) (Fig. 6).
        steps_per_radian: Fixed DOP853 steps of the orbit's re-integration per radian of the model's fastest
            linear mode (> 0; :func:`~wbc_modes.modes.shooting.steps_for`).  The steps are also the grid that
            brackets the feasible set's boundary, so this sets the shortest feasible or infeasible arc that is
            seen (1/steps_per_radian of the fastest mode's radian); the integration error is at the orbit's own
            (Newton) accuracy from 8 steps per radian on.
        cache: Keep plans on disk next to the manifold cache (:func:`~wbc_modes.modes.manifold.default_cache_dir`,
            ``plans/``), keyed by the model, manifold, μ, tolerance, energy and direction.

    Raises:
        ParameterError: invalid μ, degree or tolerance, or a manifold of another mode.
    """

    def __init__(
        self,
        model: ReducedModel,
        manifold: Eigenmanifold,
        mu: float = 1.0,
        *,
        fit_degree: int = 5,
        steps_per_radian: float = 32.0,
        cache: bool = True,
    ) -> None:
        mu_f = positive(mu, "mu")
        if int(fit_degree) != fit_degree or not 1 <= int(fit_degree) <= 12:
            raise ParameterError(f"fit_degree must be an integer in [1, 12], got {fit_degree!r}")
        spr = positive(steps_per_radian, "steps_per_radian")
        mode = getattr(manifold, "mode", "swing")
        if mode != "swing":
            raise ParameterError(f"GaitPlanner needs the swing eigenmanifold, got mode {mode!r}")
        self.model = model
        self.manifold = manifold
        self.mu = mu_f
        self.fit_degree = int(fit_degree)
        self.steps_per_radian = spr
        self.cache = bool(cache)
        self._plans: dict[tuple[float, int], GaitPlan] = {}
        self._fits: dict[int, TouchdownFit] = {}
        self._gait_lo: float | None = None
        self._table: tuple[Array, Array] | None = None

    def __repr__(self) -> str:
        return f"GaitPlanner(mu={self.mu}, energy_range={self.energy_range})"

    # ------------------------------------------------------------------ ranges and validation
    @property
    def energy_range(self) -> tuple[float, float]:
        """The manifold's energy range [J]."""
        lo, hi = self.manifold.energy_range
        return float(lo), float(hi)

    @property
    def gait_energy_range(self) -> tuple[float, float]:
        """Energies [J] with a feasible gait with flight phase: ``(E*, E_max)``.

        ``E*`` is where the orbit's turning point reaches the friction cone's boundary (bisection on the
        exact orbits to 1e-6 J); below it the whole orbit is feasible and no flight phase exists.
        """
        if self._gait_lo is None:
            self._gait_lo = self._find_gait_threshold()
        return self._gait_lo, self.energy_range[1]

    def _check_energy(self, energy: float) -> float:
        try:
            e = float(energy)
        except (TypeError, ValueError):
            raise ParameterError(f"energy must be a real number [J], got {energy!r}") from None
        lo, hi = self.energy_range
        if not math.isfinite(e) or not (lo - 1e-9 <= e <= hi + 1e-9):
            raise EnergyOutOfRangeError(
                f"desired energy E^d = {energy!r} J is outside the eigenmanifold's range [{lo:.6g}, {hi:.6g}] J"
            )
        return min(max(e, lo), hi)

    @staticmethod
    def _check_direction(direction: int) -> int:
        if direction not in (1, -1) or isinstance(direction, bool):
            raise ParameterError(f"direction must be +1 (towards +x) or -1 (towards -x), got {direction!r}")
        return int(direction)

    # ------------------------------------------------------------------ orbit geometry
    def _period(self, orbit: Orbit) -> tuple[Array, Array]:
        """One period of the orbit from its turning point (double support, eq. 7, u_p = 0) on the fixed-step grid
        of :attr:`steps_per_radian`: times (n + 1,) [s] and states (n + 1, 6)."""
        from .modes.shooting import integrate, steps_for

        T = float(orbit.period)
        n = steps_for(self.model, T, self.steps_per_radian)
        y0 = np.asarray(orbit.states[0], dtype=float)
        _, _, Ys, Vs = integrate(self.model, y0[None, :3, None], y0[None, 3:, None], np.array([T]), n, record=True)
        assert Ys is not None and Vs is not None
        return T / n * np.arange(n + 1), np.concatenate([Ys[:, 0], Vs[:, 0]], axis=1)

    def _step(self, y: Array, tau: float) -> Array:
        """The state ``tau`` [s] after ``y`` (6,): one DOP853 step of the grid's scheme (tau ≤ one grid step)."""
        from .modes.shooting import integrate

        if tau == 0.0:
            return y.copy()
        Y, V, _, _ = integrate(self.model, y[None, :3, None], y[None, 3:, None], np.array([tau]), 1)
        return np.concatenate([Y[0, :, 0], V[0, :, 0]])

    def _crossing(self, ts: Array, Y: Array, i: int) -> tuple[float, Array]:
        """The time [s] and state where the GRF margin changes sign inside grid step ``i`` (bracketed)."""
        from scipy.optimize import brentq

        h = float(ts[1])  # the grid's step, T / n, as the integration took it: ``_step(Y[i], h)`` is ``Y[i + 1]``
        tau = brentq(lambda s: float(self._margin_of(self._step(Y[i], s))), 0.0, h, xtol=1e-14)
        return float(ts[i] + tau), self._step(Y[i], tau)

    def _margin_of(self, y: Array) -> Array:
        return grf_margin(self.model.grf(np.asarray(y)[..., :3]), self.mu)

    def _turning_margin(self, energy: float) -> float:
        orb = self.manifold.orbit(energy)
        return float(self._margin_of(orb.states[0]))

    def _find_gait_threshold(self) -> float:
        from scipy.optimize import brentq
        lo, hi = self.energy_range
        orbits = self.manifold.orbits
        margins = np.array([float(self._margin_of(o.states[0])) for o in orbits])
        if margins[-1] >= 0.0:
            raise InfeasibleGaitError(
                f"no feasible gait with flight phase for mu = {self.mu}: the turning points of every orbit up to "
                f"{hi:.6g} J satisfy the GRF constraints, so the feasible arc never begins with ż < 0"
            )
        if margins[0] < 0.0:
            return lo
        k = int(np.argmax(margins < 0.0))
        e_a, e_b = orbits[k - 1].energy, orbits[k].energy
        return float(brentq(self._turning_margin, e_a, e_b, xtol=1e-6))

    # ------------------------------------------------------------------ eq. (15)
    def touchdown(self, energy: float, direction: int = 1) -> GaitPlan:
        """The touch-down state, attack configuration and gait timing for E^d and a direction, eq. (15).

        Args:
            energy: Desired energy E^d [J], inside the manifold's range.
            direction: +1 to travel towards +x, -1 towards -x.

        Returns:
            The :class:`GaitPlan` (cached per energy and direction).

        Raises:
            EnergyOutOfRangeError: E^d outside the manifold's range.
            ParameterError: invalid direction.
            InfeasibleGaitError: no feasible arc entered with ż < 0 for this μ (e.g. E^d below
                :attr:`gait_energy_range`, where the whole orbit is feasible and there is no flight).
        """
        e = self._check_energy(energy)
        d = self._check_direction(direction)
        key = (round(e, 12), d)
        if key not in self._plans:
            self._plans[key] = self._cached_plan(e, d)
        return self._plans[key]

    def _plan_path(self, energy: float, direction: int) -> Path | None:
        """Disk-cache file of one plan (keyed by everything the plan depends on), or ``None`` if disabled."""
        if not self.cache:
            return None
        m = self.manifold
        blob = json.dumps({"v": _PLAN_FORMAT, "n": NUMERICS_VERSION, "p": self.model.params.as_dict(),
                           "r": list(m.energy_range),
                           "s": getattr(getattr(m, "settings", None), "__dict__", None), "mu": self.mu,
                           "spr": self.steps_per_radian, "e": repr(float(energy)), "d": direction}, sort_keys=True)
        key = hashlib.sha256(blob.encode()).hexdigest()[:20]
        return default_cache_dir() / "plans" / f"plan_{key}.json"

    def _cached_plan(self, energy: float, direction: int) -> GaitPlan:
        """:meth:`_plan` through the disk cache (an exact round trip: a loaded plan is the computed one to the bit)."""
        path = self._plan_path(energy, direction)
        if path is not None and path.is_file():
            try:
                raw = json.loads(path.read_text())
                return GaitPlan(**{k: (np.array(v) if isinstance(v, list) else v) for k, v in raw.items()})
            except (OSError, ValueError, TypeError):
                pass  # a damaged file: plan again and overwrite it
        plan = self._plan(energy, direction)
        if path is not None:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_suffix(f".{os.getpid()}.tmp")
                tmp.write_text(json.dumps({k: (v.tolist() if isinstance(v, np.ndarray) else v)
                                           for k, v in plan._asdict().items()}))
                os.replace(tmp, path)
            except OSError:
                pass  # a read-only cache only costs time
        return plan

    def _plan(self, energy: float, direction: int) -> GaitPlan:
        model, mu = self.model, self.mu
        orb = self.manifold.orbit(energy)
        T = float(orb.period)
        ts, Y = self._period(orb)
        n = len(ts) - 1
        marg = self._margin_of(Y)
        if np.all(marg >= 0.0):
            raise InfeasibleGaitError(
                f"E^d = {energy:.6g} J, mu = {mu}: the whole orbit satisfies the GRF constraints, so the feasible "
                "arc begins at the turning point (ż = 0, no flight phase); feasible gaits exist for E^d in "
                f"[{self.gait_energy_range[0]:.6g}, {self.energy_range[1]:.6g}] J"
            )
        if np.all(marg < 0.0):
            raise InfeasibleGaitError(
                f"E^d = {energy:.6g} J, mu = {mu}: no point of the orbit satisfies |F_x| <= mu F_z, F_z >= 0"
            )

        entry = exit_ = None
        for i in range(n):
            if marg[i] < 0.0 <= marg[i + 1]:  # the orbit enters the feasible set
                t_in, y_in = self._crossing(ts, Y, i)
                if y_in[4] < 0.0 and np.sign(y_in[3]) == direction:
                    entry = (t_in, y_in)
                    # the first exit after the entry (wrapping around the period)
                    for j in list(range(i + 1, n)) + list(range(i)):
                        if marg[j] >= 0.0 > marg[j + 1]:
                            t_out, y_out = self._crossing(ts, Y, j)
                            if t_out < t_in:
                                t_out += T
                            exit_ = (t_out, y_out)
                            break
                    break
        if entry is None or exit_ is None:
            raise InfeasibleGaitError(
                f"E^d = {energy:.6g} J, mu = {mu}, direction {direction:+d}: the orbit never enters the feasible "
                "set with ż < 0 while moving in that direction"
            )
        t_in, y_in = entry
        t_out, y_out = exit_
        x_b, xdot_b = y_in[:3].copy(), y_in[3:].copy()
        mirror = np.array([-1.0, 1.0, -1.0])  # (x, z, φ) -> (-x, z, -φ) with time reversal
        x_to = mirror * x_b
        xdot_to = -mirror * xdot_b
        symmetry_error = float(np.max(np.abs(np.concatenate([x_to, xdot_to]) - y_out)))
        g_acc = model.params.g
        t_flight = -2.0 * xdot_b[1] / g_acc
        t_stance = t_out - t_in
        stride = abs(x_to[0] - x_b[0]) + abs(xdot_b[0]) * t_flight
        speed = stride / (t_stance + t_flight)
        return GaitPlan(
            energy=float(energy),
            direction=direction,
            mu=mu,
            s_x=int(np.sign(x_b[0])),
            x_b=x_b,
            xdot_b=xdot_b,
            p_atk=model.h(x_b),
            x_b_takeoff=x_to,
            xdot_b_takeoff=xdot_to,
            grf_touchdown=model.grf(x_b),
            t_stance=float(t_stance),
            t_flight=float(t_flight),
            stride=float(stride),
            speed=float(speed),
            velocity=float(direction * speed),
            symmetry_error=symmetry_error,
        )

    # ------------------------------------------------------------------ Figs. 6–7
    def _orbit_table(self) -> tuple[Array, list[GaitPlan]]:
        lo = self.gait_energy_range[0]
        energies, plans = [], []
        for o in self.manifold.orbits:
            if o.energy < lo:
                continue
            try:
                plans.append(self.touchdown(o.energy, 1))
                energies.append(o.energy)
            except InfeasibleGaitError:
                continue
        if len(energies) < 2:
            raise InfeasibleGaitError(f"fewer than two feasible orbits in the gait range for mu = {self.mu}")
        return np.array(energies), plans

    def fit(self, direction: int = 1, n_check: int = 4) -> TouchdownFit:
        """Polynomial approximations x_TD(E), z_TD(E) over the gait range and their error (Fig. 6).

        Args:
            direction: Direction of travel of the fitted touch-down states (x_TD flips sign with it).
            n_check: Energies between the samples (midpoints of the widest gaps) where the fit is also
                checked against exact plans (each costs one orbit refinement).
        """
        d = self._check_direction(direction)
        if d not in self._fits:
            E, plans = self._orbit_table()
            x = np.array([p.x_b[0] for p in plans]) * d
            z = np.array([p.x_b[1] for p in plans])
            px = Polynomial.fit(E, x, self.fit_degree)
            pz = Polynomial.fit(E, z, self.fit_degree)
            mids = 0.5 * (E[1:] + E[:-1])
            idx = np.linspace(0, len(mids) - 1, max(0, int(n_check))).round().astype(int) if n_check > 0 else []
            check_e = np.array([mids[i] for i in idx])
            cx = [abs(px(e) - self.touchdown(e, d).x_b[0]) for e in check_e]
            cz = [abs(pz(e) - self.touchdown(e, d).x_b[1]) for e in check_e]
            self._fits[d] = TouchdownFit(
                energies=E,
                x_td=x,
                z_td=z,
                alpha_atk=np.array([p.p_atk[0] for p in plans]) * d,
                r_atk=np.array([p.r_atk for p in plans]),
                speed=np.array([p.speed for p in plans]),
                x_poly=px,
                z_poly=pz,
                degree=self.fit_degree,
                max_error_x=float(np.max(np.abs(px(E) - x))),
                max_error_z=float(np.max(np.abs(pz(E) - z))),
                check_energies=check_e,
                check_error_x=float(max(cx, default=0.0)),
                check_error_z=float(max(cz, default=0.0)),
                direction=d,
            )
        return self._fits[d]

    def x_td(self, energy: ArrayLike, direction: int = 1) -> Array:
        """Polynomial approximation of the touch-down x(E^d) [m] (Fig. 6); see :meth:`fit`."""
        return np.asarray(self.fit(direction).x_poly(np.asarray(energy, dtype=float)))

    def z_td(self, energy: ArrayLike, direction: int = 1) -> Array:
        """Polynomial approximation of the touch-down z(E^d) [m] (Fig. 6); see :meth:`fit`."""
        return np.asarray(self.fit(direction).z_poly(np.asarray(energy, dtype=float)))

    def speed(self, energy: float | Sequence[float] | Array) -> float | Array:
        """Average forward speed [m/s] of the planned gait at E^d (Fig. 7), exact (scalar or array)."""
        e = np.asarray(energy, dtype=float)
        if e.ndim == 0:
            return self.touchdown(float(e), 1).speed
        return np.array([self.touchdown(float(v), 1).speed for v in e.ravel()]).reshape(e.shape)

    def speed_table(self) -> tuple[Array, Array]:
        """``(E, v)``: the energies [J] of the manifold's orbits in the gait range and their planned speeds [m/s]
        (the nodes :meth:`energy_for_speed` inverts between; interpolating them plans nothing new)."""
        E, plans = self._orbit_table()
        return np.array(E, dtype=float), np.array([p.speed for p in plans], dtype=float)

    def speed_map_range(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """``((E_0, E_1), (v_0, v_1))``: the energies [J] and speeds [m/s] :meth:`energy_for_speed` inverts
        between (the manifold's orbits in the gait range; near E* the speed falls steeply to the flight's end)."""
        E, v = self.speed_table()
        return (float(E[0]), float(E[-1])), (float(v[0]), float(v[-1]))

    def energy_for_speed(self, speed: float) -> float:
        """Inverse of :meth:`speed`: the energy E^d [J] whose gait has average speed ``speed`` [m/s].

        Raises:
            ParameterError: ``speed`` is not a finite number > 0.
            PlanningError: ``speed`` outside the range the gait range covers, or speed not monotonic.
        """
        from scipy.optimize import brentq
        v = positive(speed, "speed [m/s] (the direction is separate)")
        E, plans = self._orbit_table()
        s = np.array([p.speed for p in plans])
        if np.any(np.diff(s) <= 0.0):
            raise PlanningError("the gait speed is not monotonic in energy on this manifold: no unique inverse")
        if not (s[0] <= v <= s[-1]):
            raise PlanningError(
                f"speed {v:.6g} m/s is outside the speeds the gait range reaches, [{s[0]:.6g}, {s[-1]:.6g}] m/s "
                f"(E^d in [{E[0]:.6g}, {E[-1]:.6g}] J)"
            )
        k = int(np.clip(np.searchsorted(s, v), 1, len(s) - 1))
        if s[k - 1] == v:
            return float(E[k - 1])
        if s[k] == v:
            return float(E[k])
        return float(brentq(lambda e: self.touchdown(e, 1).speed - v, E[k - 1], E[k], xtol=1e-6))
