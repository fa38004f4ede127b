"""Numerical continuation of a family of brake orbits in energy (paper §III-C).

The family is continued from the equilibrium along one linear mode.  The continuation parameter is
``s = sqrt(E - E_eq)`` [sqrt(J)]: near the equilibrium the orbits' amplitude grows like ``sqrt(E - E_eq)``,
so the shooting unknowns are smooth (nearly linear) in ``s`` while they have a square-root singularity
in ``E``.  Each continuation stage predicts a *batch* of orbits ahead by polynomial extrapolation in
``s`` (predictor), corrects them together with Newton's method on the shooting conditions
(corrector, :func:`~wbc_modes.modes.shooting.solve_brake_orbits`), accepts the converged prefix of the
batch, and adapts the step ``Δs``: grown after an easy stage, halved after a failed one.  A corrected
orbit far from its prediction is rejected too, which keeps the continuation on its branch.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import ParameterError
from ..reduced.model import ReducedModel
from .shooting import solve_brake_orbits

__all__ = ["MODES", "ContinuationResult", "continue_mode"]

Array = NDArray[np.float64]

MODES = ("swing", "vertical", "rotational")


class ContinuationResult(NamedTuple):
    """The coarse family found by continuation.

    Attributes:
        mode: Mode name.
        s: Continuation parameter of each orbit, sqrt(E - E_eq) (K,) [sqrt(J)].
        energy: Energies (K,) [J].
        q0: Turning points (K, 3).
        t_half: Half periods (K,) [s].
        reached: Highest energy reached [J].
        complete: True if the requested maximum energy was reached.
        reason: Why the continuation stopped.
        stages: Number of predictor-corrector stages.
    """

    mode: str
    s: Array
    energy: Array
    q0: Array
    t_half: Array
    reached: float
    complete: bool
    reason: str
    stages: int


def _extrapolate(s_known: Array, values: Array, s_new: Array, order: int = 3) -> Array:
    """Lagrange extrapolation through the last ``order + 1`` known points (values: (K, d))."""
    k = min(order + 1, len(s_known))
    xs, ys = s_known[-k:], values[-k:]
    out = np.zeros((len(s_new), values.shape[1]))
    for i in range(k):
        li = np.ones(len(s_new))
        for j in range(k):
            if j != i:
                li *= (s_new - xs[j]) / (xs[i] - xs[j])
        out += li[:, None] * ys[i]
    return out


def continue_mode(
    model: ReducedModel,
    mode: str,
    energy_max: float,
    *,
    n_steps: int,
    tol: float = 1e-10,
    s_start: float = 0.02,
    ds_initial: float = 0.15,
    ds_max: float = 0.6,
    ds_min: float = 1e-3,
    batch: int = 4,
    max_stages: int = 200,
) -> ContinuationResult:
    """Continue the family of brake orbits of ``mode`` from the equilibrium up to ``energy_max``.

    Args:
        model: Reduced model (double support, u_p = 0).
        mode: ``"swing"``, ``"vertical"`` or ``"rotational"`` (the linear mode it starts from).
        energy_max: Energy at which to stop [J].
        n_steps: Integration steps per half period for the shooting.
        tol: Newton tolerance of each corrector.
        s_start: First orbit's ``sqrt(E - E_eq)`` [sqrt(J)] (small: the linear mode is a good guess).
        ds_initial: Initial step in ``s``.
        ds_max: Largest step in ``s``.
        ds_min: Smallest step in ``s``.
        batch: Orbits predicted and corrected together per stage.
        max_stages: Stage limit.

    Returns:
        The coarse family; ``complete`` is False when the continuation stopped early (``reason`` says why).
    """
    if mode not in MODES:
        raise ParameterError(f"unknown mode {mode!r}; expected one of {MODES}")
    lin = model.linearize()
    k = lin.names.index(mode)
    v = lin.eigenvectors[:, k]
    q_eq = lin.equilibrium
    e_eq = float(model.energy(q_eq, np.zeros(3)))
    if not energy_max > e_eq:
        raise ParameterError(f"energy_max = {energy_max} J must exceed the equilibrium energy {e_eq:.6g} J")
    s_max = float(np.sqrt(energy_max - e_eq))
    stiff = float(v @ lin.stiffness @ v)

    def energy_of(s: Array) -> Array:
        return e_eq + s**2

    # first orbit from the linear mode: E - E_eq ≈ ½ (v^T K v) amp²
    s0 = min(s_start, 0.5 * s_max)
    amp = s0 * np.sqrt(2.0 / stiff)
    sol = solve_brake_orbits(
        model, energy_of(np.array([s0])), (q_eq + amp * v)[None], np.array([np.pi / lin.frequencies[k]]),
        n_steps, tol=tol,
    )
    S, Q, T = [s0], [sol.q0[0]], [sol.t_half[0]]
    ds = ds_initial
    reason = "reached the requested energy"
    stages = 1
    while S[-1] < s_max - 1e-12 and stages < max_stages:
        stages += 1
        s_new = np.minimum(S[-1] + ds * np.arange(1, batch + 1), s_max)
        s_new = np.unique(s_new)
        s_arr = np.asarray(S)
        if len(S) == 1:  # linear-mode scaling about the equilibrium
            q_pred = q_eq + np.outer(s_new / S[0], Q[0] - q_eq)
            t_pred = np.full(len(s_new), T[0])
        else:
            pred = _extrapolate(s_arr, np.column_stack([np.asarray(Q), np.asarray(T)]), s_new)
            q_pred, t_pred = pred[:, :3], pred[:, 3]
        sol = solve_brake_orbits(
            model, energy_of(s_new), q_pred, t_pred, n_steps, tol=tol, max_iter=8, raise_on_failure=False
        )
        # accept the converged prefix, rejecting corrections far from their prediction (branch jumps)
        gap = np.linalg.norm(q_pred - np.asarray(Q[-1]), axis=1)
        corr = np.linalg.norm(sol.q0 - q_pred, axis=1)
        ok = (sol.residual < tol) & (corr <= 0.5 * gap + 1e-6)
        n_ok = int(np.argmin(ok)) if not ok.all() else len(ok)
        if n_ok == 0:
            ds *= 0.5
            if ds < ds_min:
                reason = (
                    f"step fell below ds_min = {ds_min} at E = {energy_of(np.array(S[-1]))[()]:.6g} J "
                    f"(shooting residual {np.min(sol.residual):.3g}, correction {corr[0]:.3g} vs gap {gap[0]:.3g})"
                )
                break
            continue
        S.extend(s_new[:n_ok])
        Q.extend(sol.q0[:n_ok])
        T.extend(sol.t_half[:n_ok])
        if n_ok == len(s_new) and sol.iterations <= 4:
            ds = min(ds * 1.5, ds_max)
        elif n_ok < len(s_new):
            ds *= 0.7
    else:
        if S[-1] < s_max - 1e-12:
            reason = f"stage limit {max_stages} reached"
    s_all = np.asarray(S)
    return ContinuationResult(
        mode=mode,
        s=s_all,
        energy=energy_of(s_all),
        q0=np.asarray(Q),
        t_half=np.asarray(T),
        reached=float(energy_of(s_all[-1:])[0]),
        complete=bool(s_all[-1] >= s_max - 1e-9),
        reason=reason,
        stages=stages,
    )
