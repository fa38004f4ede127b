"""Settings of the default torque-QP stack: objective weights and solver tolerances (§VI-A, eq. 16)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..._validate import passive_axes_tuple, positive
from ...errors import ParameterError

__all__ = ["QPSettings", "TorqueQPWeights"]


@dataclass(frozen=True)
class TorqueQPWeights:
    """Objective weights of the default torque QP (all >= 0).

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


@dataclass(frozen=True)
class QPSettings:
    """Everything :func:`~wbc_modes.control.qp.default_stack` needs besides the trunk inertia.

    Attributes:
        mu: Friction coefficient of the linearised cone (§VI-A planning margin: 0.8).
        fz_min: Minimum normal force of every stance foot [N] (≥ 0; default: the contact threshold δ_z,
            ``ContactSettings.force_threshold``: a foot counts as loaded above δ_z, and the planned touch-down lies
            where the springs' normal force rises from zero, so demanding more makes the stance motors push the
            trunk while the feet load and unload).
        fz_max: Maximum normal force [N] (``inf``: none; > fz_min).
        weights: Objective weights.
        eps_abs: ProxQP absolute tolerance (> 0).
        accept_tol: Accept a solution only if its dynamics residual (eq. 1) and its inequality violation are both
            ≤ this [N, N m] (> 0): one tolerance for the problem's equality and inequality rows.
        max_iter: ProxQP iteration limit (≥ 1).
        warm_restart_iterations: A warm-started solve that needed more iterations than this (≥ 1) is kept, and
            its contact set's solver starts cold at the next tick: ProxQP warm-started from a distant previous
            solution can carry proximal parameters that make every following warm solve slow, while a cold
            solve of the same problem takes a handful (:class:`~wbc_modes.control.qp.solver.TorqueQP`).
        save_dir: Directory for failing problems (``None``: do not save).
        max_saved: Save at most this many failing problems per solver (≥ 0).
        reduce: Solve the QP with its equalities eliminated (:mod:`~wbc_modes.control.qp.reduce`, the n_a
            torques as variables) instead of the full problem (``False``): the same optimum, reached by a smaller
            ProxQP problem (its solution lands closer to an exact active-set solver's than the full form's, both
            within ``eps_abs``); a problem that cannot be reduced at a tick is solved in full.
        passive_axes: Per trunk axis (x, z, φ), whether the mode controller's wrench acts on top of the passive
            motion (``True``, eq. 17: the springs carry the mode, the wrench corrects it) or is the trunk's whole
            acceleration target (``False``: the motors cancel the passive motion along that axis;
            :class:`~wbc_modes.control.qp.tasks.TrunkWrenchTask`).  Only for an axis the mode does not move: the
            controller refuses it for one its eigenmanifold moves along.  The pronk's ``active_pitch`` preset tracks its
            pitch so.
    """

    mu: float = 0.8
    fz_min: float = 5.0  # [N]
    fz_max: float = math.inf  # [N]
    weights: TorqueQPWeights = field(default_factory=TorqueQPWeights)
    eps_abs: float = 1e-9
    accept_tol: float = 1e-6  # [N, N m]
    max_iter: int = 1000
    warm_restart_iterations: int = 50
    save_dir: str | Path | None = None
    max_saved: int = 20
    reduce: bool = True
    passive_axes: tuple[bool, bool, bool] = (True, True, True)

    def __post_init__(self) -> None:
        object.__setattr__(self, "passive_axes", passive_axes_tuple(self.passive_axes, "QPSettings.passive_axes"))
        positive(self.mu, "QPSettings.mu")
        positive(self.fz_min, "QPSettings.fz_min [N]", allow_zero=True)
        fz_max = self.fz_max
        if isinstance(fz_max, bool) or not isinstance(fz_max, (int, float, np.floating)) or math.isnan(fz_max):
            raise ParameterError(f"QPSettings.fz_max must be a number > fz_min [N] (inf: none), got {fz_max!r}")
        if not float(self.fz_max) > float(self.fz_min):
            raise ParameterError(f"QPSettings.fz_max must be > fz_min = {self.fz_min} [N] (inf: none), got {self.fz_max!r}")
        if not isinstance(self.weights, TorqueQPWeights):
            raise ParameterError(f"QPSettings.weights must be a TorqueQPWeights, got {self.weights!r}")
        for name in ("eps_abs", "accept_tol"):
            positive(getattr(self, name), f"QPSettings.{name}")
        for name, lo in (("max_iter", 1), ("warm_restart_iterations", 1), ("max_saved", 0)):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < lo:
                raise ParameterError(f"QPSettings.{name} must be an integer >= {lo}, got {v!r}")
        if not isinstance(self.reduce, (bool, np.bool_)):
            raise ParameterError(f"QPSettings.reduce must be a bool, got {self.reduce!r}")
        if self.save_dir is not None and not isinstance(self.save_dir, (str, Path)):
            raise ParameterError(f"QPSettings.save_dir must be a path or None, got {self.save_dir!r}")
