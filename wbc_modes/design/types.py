"""Result and settings types of the spring design tool (:mod:`wbc_modes.design.search`, :mod:`wbc_modes.design.checks`):
settings, one constraint's margin, the speed map and a design's evaluation."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..modes import ManifoldSettings

__all__ = ["ConstraintMargin", "DesignEvaluation", "DesignSettings", "SpeedMap"]

_COARSE = ManifoldSettings(n_orbits=12, n_interior=2, degree=4)  # the planner does not use the fit


@dataclass(frozen=True)
class DesignSettings:
    """Margins, accuracy and search budget of the design tool.

    Attributes:
        swing_clearance: c, the swing legs' foot clearance [m] (the controller's, ``SwingDesign.clearance``).
        knee_clearance: c_knee, the lowest knee joint centre over the ground at attack and in stance [m] (the
            knee's collision shape plus a margin; the elastic quadruped's knee sphere is 1 cm).
        swing_torque_fraction: The swing pair's spring torque along the swing the controller flies, while its legs
            are shortened for the clearance (:func:`~wbc_modes.control.swing.replay.flown_swing`), may use at most
            this fraction of τ_max (the rest moves the leg: eq. 19's PD).
        swing_hold: The controller's swing hold (``SwingDesign.hold``: ``"attack"`` or ``"least_torque"``), which
            the flown swing the design is checked on uses (``None``: the robot's, its description's
            ``gait.swing_hold``, default ``"attack"``).
        stability_factor: f, both stability ratios must reach it (1 is the bare condition).
        min_touchdown_load: λ, per-foot F_z at touch-down as a fraction of m g / 2.
        phi_tol: Largest |φ| along the swing orbits accepted as decoupled [rad].
        energy_budget: Manifolds span E_eq .. E_eq + budget · ½ m v_max² [J] (doubled, up to twice, while the
            fastest gait computed is slower than v_max) ...
        energy_cap: ... but at most E_eq + cap · m g r_max [J] (lifting the trunk by `cap` leg lengths: the
            swing orbits beyond leave any leg's workspace, and their continuation breaks down).
        search_manifold, final_manifold: Manifold settings of the search and of the final check.
        n_check: Exactly planned energies over the operating range in the final check.
        n_stance: Samples of each stance arc.
        softmin: Temperature of the optimiser's smooth minimum of the normalised margins.
        grid: Grid points per search variable (grid³ evaluations).
        max_evaluations: Search evaluations in all (grid + Nelder–Mead).
        n_final: The best this many designs of the search are checked at full accuracy; the best of those wins.
        bounds: Search box of (ρ_α, sag / r_max, r0 / r_max).
    """

    swing_clearance: float = 0.02  # [m]
    knee_clearance: float = 0.02  # [m]
    swing_torque_fraction: float = 0.8
    swing_hold: str | None = None
    stability_factor: float = 1.5
    min_touchdown_load: float = 0.25
    phi_tol: float = 1e-6  # [rad]
    energy_budget: float = 2.5
    energy_cap: float = 3.0
    search_manifold: ManifoldSettings = _COARSE
    final_manifold: ManifoldSettings = field(default_factory=ManifoldSettings)
    n_check: int = 5
    n_stance: int = 40
    softmin: float = 0.02
    grid: int = 2
    max_evaluations: int = 24
    n_final: int = 3
    bounds: tuple[tuple[float, float], ...] = ((1.2, 6.0), (0.04, 0.35), (0.55, 1.0))


@dataclass(frozen=True)
class ConstraintMargin:
    """One constraint of a design: ``margin = limit - value`` (upper bound) or ``value - limit`` (lower bound)."""

    name: str
    value: float
    limit: float
    units: str
    margin: float
    normalized: float
    description: str

    @property
    def satisfied(self) -> bool:
        """True iff the normalised margin is >= 0."""
        return bool(self.normalized >= 0.0)


def _c(name: str, value: float, limit: float, units: str, upper: bool, scale: float, text: str,
       passed: bool | None = None) -> ConstraintMargin:
    """A constraint; ``passed`` makes it pass/fail (normalised 1 when it holds, the scaled margin otherwise)."""
    margin = (limit - value) if upper else (value - limit)
    norm = margin / scale if math.isfinite(margin) else -1.0
    if passed is not None:
        norm = 1.0 if passed else min(norm, -1e-3)
    return ConstraintMargin(name, float(value), float(limit), units, float(margin), float(norm), text)


@dataclass(frozen=True)
class SpeedMap:
    """The gait's average speed against its energy (Fig. 7), from the lowest gait energy E* upwards.

    Attributes:
        energies: E^d [J], increasing.
        speeds: Average forward speed [m/s] at those energies.
    """

    energies: tuple[float, ...]
    speeds: tuple[float, ...]

    def speed_at(self, energy: float) -> float:
        """Speed [m/s] at ``energy`` [J] (linear interpolation of the table)."""
        return float(np.interp(energy, self.energies, self.speeds))

    def energy_for(self, speed: float) -> float:
        """Energy [J] of the first table interval reaching ``speed`` [m/s] (linear); nan if never reached."""
        e, v = np.asarray(self.energies), np.asarray(self.speeds)
        k = np.nonzero(v >= speed)[0]
        if not len(k):
            return math.nan
        i = int(k[0])
        if i == 0:
            return float(e[0])
        return float(e[i - 1] + (speed - v[i - 1]) * (e[i] - e[i - 1]) / (v[i] - v[i - 1]))


@dataclass(frozen=True)
class DesignEvaluation:
    """Every constraint of one spring design (:meth:`SpringDesigner.evaluate`).

    Attributes:
        k_alpha, k_r, r0: The design [N m/rad, N/m, m].
        constraints: The constraints evaluated (the stability ones only, if there is no stable equilibrium).
        speed_map: E ↔ v table, or None.
        operating_energies: (E(v_min), E(v_max)) [J], or None.
        accuracy: ``"search"`` or ``"full"``.
    """

    k_alpha: float
    k_r: float
    r0: float
    constraints: tuple[ConstraintMargin, ...]
    speed_map: SpeedMap | None
    operating_energies: tuple[float, float] | None
    accuracy: str

    @property
    def score(self) -> float:
        """The objective: the smallest normalised margin (>= 0 iff every constraint holds)."""
        return min(c.normalized for c in self.constraints)

    @property
    def feasible(self) -> bool:
        """True iff every constraint holds."""
        return self.score >= 0.0

    @property
    def binding(self) -> ConstraintMargin:
        """The constraint with the smallest normalised margin."""
        return min(self.constraints, key=lambda c: c.normalized)

    def margins(self) -> dict[str, float]:
        """Name -> normalised margin."""
        return {c.name: c.normalized for c in self.constraints}

    def as_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        d = asdict(self)
        d.update(score=self.score, feasible=self.feasible, binding=self.binding.name)
        return d
