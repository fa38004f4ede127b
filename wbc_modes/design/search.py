"""Spring design: choose k_α, k_r, r0 of eq. (10) for a robot, a speed range and a friction coefficient (§III).

The robot fixes the reduced model's geometry (m, I_b, a and the legs' workspace,
:class:`~wbc_modes.params.SagittalGeometry`); the springs are free.  Each candidate is checked by
:class:`~wbc_modes.design.checks.DesignChecker` (stable upright equilibrium with margin, speed range covered
by the planner's gait range, touch-downs loaded inside the friction cone, attack and stance configurations in
the leg workspace, spring torques within the motors' limits, pitch decoupling; its module docstring has the
table), which gives every constraint a margin in its units and a dimensionless normalised margin.

Objective: **maximise the smallest normalised margin** (the score, >= 0 iff every constraint holds); the
optimiser sees a smooth minimum (log-sum-exp, :attr:`DesignSettings.softmin`).  Search: a coarse grid in
(ρ_α = k_α / (m g z_eq / 2), sag = (r0 - z_eq) / r_max, r0 / r_max) — so the stability ratios are ρ_α and
r0 / sag — then bounded Nelder–Mead, on coarse manifolds; the best design is re-checked at full accuracy,
next to the description's own springs (Table I for the paper's robot) by the same checker.  Evaluations are
cached in memory and the manifolds on disk (:func:`~wbc_modes.modes.compute_eigenmanifold`).

Example::

    result = design_springs("elastic_quadruped", (0.5, 1.1), mu=0.8)
    result.k_alpha, result.k_r, result.r0, result.score, result.reference.score
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import minimize

from ..errors import DesignInfeasibleError
from ..params import SagittalGeometry
from .checks import ConstraintMargin, DesignChecker, DesignEvaluation, DesignSettings, SpeedMap

if TYPE_CHECKING:  # pragma: no cover
    from ..robot.description import RobotDescription
    from ..robot.model import RobotModel

__all__ = ["ConstraintMargin", "DesignEvaluation", "DesignSettings", "SpeedMap", "SpringDesign", "SpringDesigner",
           "design_springs", "evaluate_design"]


@dataclass(frozen=True)
class SpringDesign:
    """Result of :func:`design_springs`.

    Attributes:
        k_alpha, k_r, r0: The design [N m/rad, N/m, m].
        evaluation: Its full-accuracy evaluation (constraints, margins, speed map).
        reference: The description's own springs (Table I for the paper's robot) by the same checker, or None.
        geometry: The robot's reduced-model geometry used.
        request: v_min, v_max [m/s], μ and the search budget (grid, max_evaluations, n_final): what
            ``wbc-modes design`` was asked.
        objective: What was optimised.
        n_evaluations: Objective calls of the search (grid + Nelder–Mead; repeated points are cached).
    """

    k_alpha: float
    k_r: float
    r0: float
    evaluation: DesignEvaluation
    reference: DesignEvaluation | None
    geometry: SagittalGeometry
    request: dict[str, float]
    objective: str
    n_evaluations: int

    @property
    def score(self) -> float:
        """The design's score (full accuracy)."""
        return self.evaluation.score

    def as_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return {"k_alpha": self.k_alpha, "k_r": self.k_r, "r0": self.r0, "score": self.score,
                "evaluation": self.evaluation.as_dict(),
                "reference": None if self.reference is None else self.reference.as_dict(),
                "geometry": self.geometry.as_dict(), "request": dict(self.request), "objective": self.objective,
                "n_evaluations": self.n_evaluations}


class SpringDesigner(DesignChecker):
    """The design problem of one robot, speed range and μ: the checker plus the search (:meth:`design`).

    Constructed like :class:`~wbc_modes.design.checks.DesignChecker` (robot, speeds, μ, settings).
    """

    def from_search(self, y: np.ndarray) -> tuple[float, float, float]:
        """(k_α, k_r, r0) of the search point ``(log ρ_α, log sag/r_max, r0/r_max)``."""
        g = self.geometry
        w, r_max = g.m * g.g, g.workspace.r_max
        rho, sag, r0 = math.exp(y[0]), math.exp(y[1]) * r_max, y[2] * r_max
        return rho * 0.5 * w * (r0 - sag), w / (2.0 * sag), r0

    def _objective(self, ev: DesignEvaluation) -> float:
        """To minimise: minus the smooth minimum of the normalised margins, plus 10³ per unchecked stage.

        An evaluation stops early without a stable equilibrium (2 stages unchecked) or without a gait
        (1 stage: no workspace, torque, ... constraints), so it must rank below every fully checked design,
        however violated those are (e.g. torque limits far too low).
        """
        n = np.array([c.normalized for c in ev.constraints])
        t = self.settings.softmin
        names = {c.name for c in ev.constraints}
        stages = 0 if ev.speed_map is not None else (1 if "gait_range" in names else 2)
        return float(-(n.min() - t * math.log(np.sum(np.exp(-(n - n.min()) / t)))) + 1e3 * stages)

    def design(self, reference: bool = True) -> SpringDesign:
        """Search the springs (grid, then Nelder–Mead), check the best at full accuracy.

        Args:
            reference: Also evaluate the description's own springs (Table I for the paper robot).

        Raises:
            DesignInfeasibleError: the best design violates a constraint (named, with its margin).
        """
        S = self.settings
        lo, hi = (np.array([math.log(b[0]), math.log(b[1]), b[2]]) for b in zip(*S.bounds))
        n = max(1, int(S.grid))
        cells = [(np.arange(n) + 0.5) / n * (h - l) + l for l, h in zip(lo, hi)]
        grid = [np.array(p) for p in np.stack(np.meshgrid(*cells, indexing="ij"), -1).reshape(-1, 3)]
        count = [0]
        seen: dict[tuple[float, float, float], float] = {}  # every design the search scored

        def f(y: np.ndarray) -> float:
            count[0] += 1
            x = self.from_search(np.clip(y, lo, hi))
            seen[x] = self._objective(self.evaluate(*x, accuracy="search"))
            return seen[x]

        vals = [f(y) for y in grid]
        y0 = grid[int(np.argmin(vals))]
        budget = max(0, S.max_evaluations - len(grid))
        if budget:
            step = (hi - lo) / (2.0 * n)
            simplex = np.array([y0] + [y0 + np.eye(3)[i] * step[i] * (1 if y0[i] + step[i] <= hi[i] else -1)
                                       for i in range(3)])
            res = minimize(f, y0, method="Nelder-Mead", bounds=list(zip(lo, hi)),
                           options={"maxfev": budget, "initial_simplex": simplex, "xatol": 1e-3, "fatol": 1e-4})
            y0 = res.x if res.fun <= min(vals) else y0
        # the search's coarse manifolds can misjudge a design: the best few are re-checked at full accuracy
        best = self.from_search(np.clip(y0, lo, hi))
        ranked = [best] + [x for x in sorted(seen, key=seen.__getitem__) if x != best][:max(0, S.n_final - 1)]
        k_alpha, k_r, r0 = max(ranked, key=lambda x: self.evaluate(*x).score)
        ev = self.evaluate(k_alpha, k_r, r0)
        ref = None
        if reference:
            s = self.desc.springs
            ref = self.evaluate(float(s["k_alpha"]), float(s["k_r"]), float(s["r0"]))
        if not ev.feasible:
            b = ev.binding
            raise DesignInfeasibleError(
                f"no spring design for {self.v_min:g}-{self.v_max:g} m/s at mu = {self.mu:g} on "
                f"{self.desc.name!r}: at the best design found (k_alpha = {k_alpha:.4g} N m/rad, k_r = {k_r:.4g} "
                f"N/m, r0 = {r0:.4g} m) constraint {b.name!r} ({b.description}) binds: {b.value:.4g} vs limit "
                f"{b.limit:.4g} {b.units}, short by {-b.margin:.4g} {b.units}",
                constraint=b.name, margin=b.margin, units=b.units, evaluation=ev)
        return SpringDesign(k_alpha, k_r, r0, ev, ref, self.geometry,
                            {"v_min": self.v_min, "v_max": self.v_max, "mu": self.mu, "grid": S.grid,
                             "max_evaluations": S.max_evaluations, "n_final": S.n_final},
                            "maximise the smallest normalised constraint margin", count[0])


def evaluate_design(robot: RobotModel | RobotDescription | str | os.PathLike[str], k_alpha: float, k_r: float,
                    r0: float, speeds: tuple[float, float], mu: float = 0.8, *, settings: DesignSettings | None = None,
                    accuracy: str = "full") -> DesignEvaluation:
    """Check one spring design (k_α [N m/rad], k_r [N/m], r0 [m]) on a robot for a speed range at μ."""
    return SpringDesigner(robot, speeds, mu, settings).evaluate(k_alpha, k_r, r0, accuracy)


def design_springs(robot: RobotModel | RobotDescription | str | os.PathLike[str], speeds: tuple[float, float],
                   mu: float = 0.8, *, settings: DesignSettings | None = None, reference: bool = True) -> SpringDesign:
    """Choose k_α, k_r, r0 for a robot, a speed range (v_min, v_max) [m/s] and μ (see the module docstring).

    Raises:
        ParameterError: bad speeds or μ.
        DesignInfeasibleError: no design found meets every constraint (the binding one is named).
    """
    return SpringDesigner(robot, speeds, mu, settings).design(reference=reference)
