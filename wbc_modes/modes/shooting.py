"""Periodic orbits of the passive double-support dynamics by shooting (paper §III-C).

The double-support dynamics (eq. 7 with u_p = 0) is conservative, reversible and its nonlinear modes are
*brake orbits*: each orbit of a mode's eigenmanifold comes to rest twice per period, at its two turning
points (the "generator" of the eigenmanifold).  We therefore shoot from a rest state ``(q0, 0)``:

* unknowns ``u = (q0, t_h)`` — the turning point [m, m, rad] and the half period [s];
* conditions ``v(t_h; q0) = 0`` (the trajectory is at rest again after half a period) and
  ``E(q0) = E*`` (the energy parametrises the family).

By time reversibility, a trajectory at rest at ``t = 0`` and ``t = t_h`` is periodic with period
``2 t_h``, so these four equations are the periodicity condition restricted to brake orbits; the full
periodicity residual ``|y(2 t_h) - y(0)|`` is then measured on the full period, together with the
monodromy matrix (Floquet multipliers).  Newton's sensitivities come from the variational equations
``δq̈ = -M_b⁻¹ K(q) δq`` integrated alongside the state (``K`` the analytic Hessian of the potential).

Integration uses a fixed-step 8th-order Dormand–Prince scheme (DOP853 coefficients) over a batch of
orbits (compiled, :mod:`~wbc_modes.modes._shooting_kernel`), so that a whole family is refined in one
sweep.  Tests compare the orbits against scipy's adaptive DOP853 at tight tolerances.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import ConvergenceError
from ..reduced.model import ReducedModel

__all__ = ["STATE_NAMES", "BrakeSolution", "Orbit", "full_period", "integrate", "solve_brake_orbits"]

Array = NDArray[np.float64]

STATE_NAMES = ("x", "z", "phi", "xdot", "zdot", "phidot")

@functools.cache
def _tableau() -> tuple[Array, Array, int]:
    """DOP853's Butcher tableau (A, b, stages) from scipy, loaded on first use (scipy.integrate is slow to
    import, and a run that loads its manifold from the cache never integrates)."""
    from scipy.integrate._ivp import dop853_coefficients as dop

    n = dop.N_STAGES
    return np.ascontiguousarray(dop.A[:n, :n]), np.ascontiguousarray(dop.B), n


class Orbit(NamedTuple):
    """One periodic orbit of a nonlinear mode.

    Attributes:
        energy: Mechanical energy E_st (eq. 18) [J].
        period: Period T [s].
        times: Sample times from 0 to T inclusive (N,) [s].
        states: One period of states (N, 6): x, z, φ, ẋ, ż, φ̇ [m, m, rad, m/s, m/s, rad/s].
            ``states[0]`` is a turning point at rest; the other one is reached at T/2.
        residual: Relative periodicity residual ``max|y(T) - y(0)| / max|y|``.
        energy_drift: Relative energy drift along the orbit ``max|E(t) - E(0)| / E(0)``.
        floquet: Floquet multipliers (eigenvalues of the monodromy matrix) (6,), complex.
    """

    energy: float
    period: float
    times: Array
    states: Array
    residual: float
    energy_drift: float
    floquet: NDArray[np.complex128]

    @property
    def turning_point(self) -> Array:
        """The rest configuration x_b at t = 0 (3,)."""
        return self.states[0, :3]

    def max_abs(self, component: int | str) -> float:
        """max |·| of one state component along the orbit, e.g. ``orbit.max_abs("phi")``."""
        i = STATE_NAMES.index(component) if isinstance(component, str) else int(component)
        return float(np.max(np.abs(self.states[:, i])))


class BrakeSolution(NamedTuple):
    """Converged shooting unknowns for a batch of brake orbits.

    Attributes:
        q0: Turning points (B, 3).
        t_half: Half periods (B,) [s].
        energy: Target energies (B,) [J].
        iterations: Newton iterations used.
        residual: Final max-norm of the shooting conditions per orbit (B,).
    """

    q0: Array
    t_half: Array
    energy: Array
    iterations: int
    residual: Array


def integrate(
    model: ReducedModel,
    Y0: Array,
    V0: Array,
    t_end: Array,
    n_steps: int,
    record: bool = False,
) -> tuple[Array, Array, Array | None, Array | None]:
    """Integrate ``Ÿ = f(Y)`` (positions and their sensitivities) over ``[0, t_end]`` for a batch.

    Compiled (:mod:`wbc_modes.modes._shooting_kernel`, numba; one orbit at a time on plain floats): the batch
    loop in numpy spent most of a spring design search here (Python overhead on (B, 3, m)-arrays).

    Args:
        model: The reduced model (eq. 7, u_p = 0).
        Y0: Positions ``[q | δq]`` (B, 3, m): column 0 the state, the others sensitivity columns.
        V0: Velocities ``[v | δv]`` (B, 3, m).
        t_end: End time per batch element (B,) [s].
        n_steps: Number of equal steps (fixed-step DOP853, order 8).
        record: Also return the position/velocity state at every step.

    Returns:
        ``(Y, V, Ys, Vs)``: final positions/velocities and, if ``record``, the states at every step
        (n_steps + 1, B, 3) each (sensitivities are not recorded).
    """
    from ._shooting_kernel import compiled_for, integrate_batch, integrate_numpy  # numba, cached on disk

    _A, _B, _ = _tableau()
    run = integrate_batch if compiled_for(model) else integrate_numpy
    return run(model, np.asarray(Y0, dtype=float), np.asarray(V0, dtype=float),
               np.asarray(t_end, dtype=float), int(n_steps), _A, _B, record)


def steps_for(model: ReducedModel, t_end: float, steps_per_radian: float) -> int:
    """Number of fixed steps for ``t_end`` so that the fastest linear mode advances ≤ 1/steps_per_radian rad per step."""
    w_max = float(np.max(model.linearize().frequencies))
    return max(8, int(np.ceil(w_max * t_end * steps_per_radian)))


def solve_brake_orbits(model: ReducedModel, energy: Array, q0_guess: Array, t_half_guess: Array, n_steps: int,
                       tol: float = 1e-12, max_iter: int = 12, raise_on_failure: bool = True) -> BrakeSolution:
    """Newton's method on the brake-orbit shooting conditions for a batch of energies.

    Conditions (see the module docstring): ``v(t_h; q0) = 0`` and ``(E(q0) - E*) / E* = 0``.

    Args:
        model: Reduced model.
        energy: Target energies E* (B,) [J].
        q0_guess: Initial guesses of the turning points (B, 3).
        t_half_guess: Initial guesses of the half periods (B,) [s].
        n_steps: Integration steps per half period.
        tol: Convergence tolerance on the max-norm of the conditions (velocities in m/s, rad/s).
        max_iter: Newton iteration limit.
        raise_on_failure: Raise if an orbit does not converge; otherwise its ``residual`` stays above
            ``tol`` (or is ``inf``) and the caller decides (the continuation shrinks its step).

    Raises:
        ConvergenceError: if any orbit of the batch does not converge; the message names its energy.
    """
    from ._shooting_kernel import _deriv as rhs  # the numpy right-hand side, also the kernels' fallback

    E = np.atleast_1d(np.asarray(energy, dtype=float))
    q0 = np.array(q0_guess, dtype=float).reshape(-1, 3)
    th = np.array(t_half_guess, dtype=float).reshape(-1)
    B = len(E)
    eye = np.broadcast_to(np.eye(3), (B, 3, 3))
    res = np.full(B, np.inf)
    done = np.zeros(B, dtype=bool)
    alive = np.ones(B, dtype=bool)
    it = 0
    for it in range(1, max_iter + 1):
        Y0 = np.concatenate([q0[:, :, None], eye], axis=2)
        V0 = np.zeros_like(Y0)
        with np.errstate(all="ignore"):
            Y, V, _, _ = integrate(model, Y0, V0, th, n_steps)
            v_end = V[:, :, 0]
            acc_end = rhs(model, Y[:, :, :1])[:, :, 0]
            grad_E = model.gravity_force + model.spring_gradient(q0)
            e_res = (model.energy(q0, np.zeros_like(q0)) - E) / E
        F = np.concatenate([v_end, e_res[:, None]], axis=1)
        res = np.max(np.abs(F), axis=1)
        res[~np.isfinite(res) | ~alive] = np.inf
        alive &= np.isfinite(res)
        done = res < tol
        if np.all(done | ~alive):
            break
        J = np.zeros((B, 4, 4))
        J[:, :3, :3] = V[:, :, 1:]
        J[:, :3, 3] = acc_end
        J[:, 3, :3] = grad_E / E[:, None]
        J[~np.isfinite(J)] = 0.0
        J[~np.isfinite(res)] = np.eye(4)
        F[~np.isfinite(F)] = 0.0
        step = np.linalg.solve(J, -F[:, :, None])[:, :, 0]
        step[done | ~alive] = 0.0  # converged (or lost) orbits stay put
        # damp steps that would change the half period by more than 20 %
        scale = np.minimum(1.0, 0.2 * th / np.maximum(np.abs(step[:, 3]), 1e-300))
        q0 = q0 + scale[:, None] * step[:, :3]
        th = th + scale * step[:, 3]
        lost = (th <= 0) | (q0[:, 1] <= 0)
        alive &= ~lost
        th[lost], q0[lost] = 0.1, model.equilibrium()  # parked; reported as not converged
    if raise_on_failure and not np.all(done):
        worst = int(np.argmax(np.where(done, -np.inf, res)))
        raise ConvergenceError(
            f"brake-orbit shooting did not converge in {max_iter} iterations: residual {res[worst]:.3g} "
            f"> tol {tol:.1g} at E = {E[worst]:.6g} J"
        )
    return BrakeSolution(q0, th, E, it, res)


def full_period(model: ReducedModel, sol: BrakeSolution, n_steps: int) -> list[Orbit]:
    """Integrate each converged brake orbit over a full period with the monodromy matrix.

    Returns one :class:`Orbit` per batch element, with ``n_steps + 1`` samples, the periodicity residual,
    the energy drift and the Floquet multipliers.
    """
    B = len(sol.energy)
    T = 2.0 * sol.t_half
    Y0 = np.zeros((B, 3, 7))
    V0 = np.zeros((B, 3, 7))
    Y0[:, :, 0] = sol.q0
    Y0[:, :, 1:4] = np.eye(3)
    V0[:, :, 4:7] = np.eye(3)
    Y, V, Ys, Vs = integrate(model, Y0, V0, T, n_steps, record=True)
    assert Ys is not None and Vs is not None
    orbits = []
    for b in range(B):
        states = np.concatenate([Ys[:, b], Vs[:, b]], axis=1)
        scale = float(np.max(np.abs(states)))
        residual = float(np.max(np.abs(states[-1] - states[0]))) / scale
        e = model.energy(states[:, :3], states[:, 3:])
        drift = float(np.max(np.abs(e - e[0])) / abs(e[0]))
        mono = np.concatenate([Y[b, :, 1:], V[b, :, 1:]], axis=0)
        floquet = np.linalg.eigvals(mono)
        floquet = floquet[np.argsort(-np.abs(floquet))]
        orbits.append(
            Orbit(
                energy=float(sol.energy[b]),
                period=float(T[b]),
                times=np.linspace(0.0, T[b], n_steps + 1),
                states=states,
                residual=residual,
                energy_drift=drift,
                floquet=floquet,
            )
        )
    return orbits
