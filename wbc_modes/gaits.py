"""One object per gait owning its reduced model, swing eigenmanifold and planner (paper §III–IV, §VI-A).

Everything that plans a gait — the whole-body controller, the scenarios, the command line's speed → energy
map — asks a :class:`GaitLibrary` for it, so there is one friction coefficient μ, one energy range and one
reduced model per gait for all of them.

Gaits and their reduced models (§VI-A):

* ``"trot"``: one diagonal pair in stance at a time, the reduced model of the parameters as given;
* ``"pronk"``: both diagonal pairs in stance in parallel, so the trunk sees the doubled potential: the
  reduced model with ``2 k_α, 2 k_r`` (:meth:`GaitLibrary.params_for`).

Example::

    lib = GaitLibrary(SagittalParams.paper(), mu=0.8)
    trot = lib["trot"]                      # GaitModel(gait, pairs_in_stance, model, manifold, planner)
    plan = trot.planner.touchdown(14.0)     # eq. (15)
    energy = lib.energy_for_speed("trot", 0.7)
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache
from typing import TYPE_CHECKING, Any, NamedTuple

from ._validate import positive
from .errors import ParameterError
from .modes import Eigenmanifold, compute_eigenmanifold
from .params import SagittalParams
from .planning import GaitPlanner
from .reduced.model import ReducedModel

if TYPE_CHECKING:  # pragma: no cover
    from .robot.description import RobotDescription
    from .robot.model import RobotModel

__all__ = ["DEFAULT_ENERGY_RANGE", "GAIT_PAIRS", "GaitDefaults", "GaitLibrary", "GaitModel", "gait_defaults",
           "library_for", "paper_library", "reduced_params"]

#: Energies the swing eigenmanifold is computed over [J] (paper §VI-C studies 10–14 J).
DEFAULT_ENERGY_RANGE = (8.8, 20.0)

#: Diagonal pairs in stance at once, per gait (trot: one pair; pronk: both pairs in parallel).
GAIT_PAIRS = {"trot": 1, "pronk": 2}


class GaitModel(NamedTuple):
    """The reduced-model objects of one gait.

    Attributes:
        gait: ``"trot"`` or ``"pronk"``.
        pairs_in_stance: Diagonal pairs in stance together (the potential is multiplied by this).
        model: Reduced model with that potential (eqs. 5–12).
        manifold: Its swing eigenmanifold (eq. 13).
        planner: Gait planner on it (eq. 15), with the library's μ.
    """

    gait: str
    pairs_in_stance: int
    model: ReducedModel
    manifold: Eigenmanifold
    planner: GaitPlanner


class GaitLibrary:
    """Reduced model, eigenmanifold and planner of every gait, built on first use and kept.

    Args:
        params: Reduced-model parameters of one diagonal pair (Table I for the paper's robot).
        mu: Friction coefficient of the planning (eq. 15): 1.0 for the paper's reduced model, 0.8 on the full
            robot (§VI-A safety margin).  The same value is meant for the torque QP's friction cone.
        energy_range: Energies of the eigenmanifolds [J].

    Raises:
        ParameterError: a non-positive μ or a bad energy range.
    """

    def __init__(
        self,
        params: SagittalParams | None = None,
        mu: float = 0.8,
        energy_range: tuple[float, float] = DEFAULT_ENERGY_RANGE,
    ) -> None:
        self.params = params if params is not None else SagittalParams.paper()
        self.mu = positive(mu, "mu")
        lo, hi = (float(energy_range[0]), float(energy_range[1]))
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
            raise ParameterError(f"energy_range must be finite with 0 < E_min < E_max [J], got {energy_range!r}")
        self.energy_range = (lo, hi)
        self._gaits: dict[str, GaitModel] = {}

    def __repr__(self) -> str:
        return f"GaitLibrary(mu={self.mu}, energy_range={self.energy_range}, built={sorted(self._gaits)})"

    @staticmethod
    def check_gait(gait: str) -> str:
        """``gait`` if it is known, else a :class:`ParameterError` naming the known ones."""
        if gait not in GAIT_PAIRS:
            raise ParameterError(f"unknown gait {gait!r}; expected one of {sorted(GAIT_PAIRS)}")
        return gait

    def params_for(self, gait: str) -> SagittalParams:
        """Reduced-model parameters of ``gait``: the potential of its stance pairs in parallel (§VI-A)."""
        n = GAIT_PAIRS[self.check_gait(gait)]
        p = self.params
        return p if n == 1 else replace(p, k_alpha=n * p.k_alpha, k_r=n * p.k_r)

    def __getitem__(self, gait: str) -> GaitModel:
        got = self._gaits.get(gait)
        if got is None:
            model = ReducedModel(self.params_for(gait))
            man = compute_eigenmanifold(model, mode="swing", energy_range=self.energy_range)
            got = GaitModel(gait, GAIT_PAIRS[gait], model, man, GaitPlanner(model, man, mu=self.mu))
            self._gaits[gait] = got
        return got

    def planner(self, gait: str) -> GaitPlanner:
        """The planner of ``gait`` (eq. 15)."""
        return self[gait].planner

    def energy_for_speed(self, gait: str, speed: float) -> float:
        """E^d [J] whose planned ``gait`` runs at ``speed`` [m/s] (the planner's inverse speed map, Fig. 7).

        Raises:
            ParameterError: ``speed`` is not finite and > 0.
            PlanningError: the speed is outside what the gait reaches in the library's energy range.
        """
        return float(self.planner(gait).energy_for_speed(speed))


def paper_library(mu: float = 0.8, energy_range: tuple[float, float] = DEFAULT_ENERGY_RANGE) -> GaitLibrary:
    """The paper's robot (Table I) at friction μ, one instance per process, μ and energy range."""
    return _paper_library(float(mu), (float(energy_range[0]), float(energy_range[1])))


@lru_cache(maxsize=8)
def _paper_library(mu: float, energy_range: tuple[float, float]) -> GaitLibrary:
    return GaitLibrary(SagittalParams.paper(), mu=mu, energy_range=energy_range)


class GaitDefaults(NamedTuple):
    """A robot's gait energies and start (its description's ``gait`` block, else the fallbacks below).

    Attributes:
        energy_range: Energies of the swing eigenmanifolds [J]; fallback ``E_eq + (0.07, 1.33) m g r0`` (the
            paper robot's 8.8–20 J as multiples of the trunk's weight times the springs' rest length).
        default_energy: E^d of a run without an energy or speed, and the start-up ramp's first plan [J];
            fallback ``E_eq + 0.2 m g r0`` (a slow gait just above the lowest with flight; the paper robot: 9.94 J
            against its 10 J).
        ramp_per_stride: E^d's step per touch-down towards a new target [J]; fallback ``0.11 m g r0`` (the paper
            robot: 0.97 J against its 1 J).
        start_height: Trunk height of the start at rest [m]; fallback ``r0 + ρ + 4 cm`` (a leg at its rest
            length 4 cm above the ground; the paper robot: 0.255 m against its 0.25 m).
    """

    energy_range: tuple[float, float]
    default_energy: float
    ramp_per_stride: float
    start_height: float


def _description(robot: RobotModel | RobotDescription | str) -> RobotDescription:
    from .robot import description as robots

    if isinstance(robot, str):
        return robots.load(robot)
    return getattr(robot, "desc", robot)  # type: ignore[return-value]


def reduced_params(robot: RobotModel | RobotDescription | str) -> SagittalParams:
    """One diagonal pair's reduced-model parameters of a robot (eqs. 5–12): its geometry through Pinocchio
    (:meth:`SagittalParams.from_robot`, §VI-A lumping), its description's springs, and the published values of
    its ``reduced_model`` block where it has one (Table I's rounded m and I_b for the paper's robot)."""
    from .robot.model import RobotModel

    desc = _description(robot)
    model = robot if isinstance(robot, RobotModel) else RobotModel(desc)
    p = SagittalParams.from_robot(model)
    return replace(p, **{k: float(v) for k, v in desc.reduced_model.items()}) if desc.reduced_model else p


def gait_defaults(robot: RobotModel | RobotDescription | str, params: SagittalParams | None = None) -> GaitDefaults:
    """The robot's :class:`GaitDefaults`: its description's ``gait`` block, fallbacks for what it leaves out."""
    desc = _description(robot)
    p = params if params is not None else reduced_params(robot)
    g: dict[str, Any] = dict(desc.gait)
    model = ReducedModel(p)
    e_eq = float(model.energy(model.equilibrium(), [0.0, 0.0, 0.0]))
    w = p.m * p.g * p.r0  # [J]
    lo, hi = (float(v) for v in g["energy_range"]) if "energy_range" in g else (e_eq + 0.07 * w, e_eq + 1.33 * w)
    return GaitDefaults(
        energy_range=(lo, hi),
        default_energy=float(g.get("default_energy", min(max(e_eq + 0.2 * w, lo), hi))),
        ramp_per_stride=float(g.get("ramp_per_stride", 0.11 * w)),
        start_height=float(g.get("start_height", p.r0 + float(desc.foot_radius) + 0.04)),
    )


_LIBRARIES: dict[tuple[Any, ...], GaitLibrary] = {}


def library_for(robot: RobotModel | RobotDescription | str, mu: float = 0.8) -> GaitLibrary:
    """The gait library of a robot at friction μ: :func:`reduced_params` over :func:`gait_defaults`'s energies,
    one instance per process and (parameters, μ, range).  The paper's robot gets :func:`paper_library`'s."""
    params = reduced_params(robot)
    er = gait_defaults(robot, params).energy_range
    if params == SagittalParams.paper():
        return paper_library(float(mu), er)
    key = (tuple(sorted(params.as_dict().items())), float(mu), er)
    lib = _LIBRARIES.get(key)
    if lib is None:
        lib = _LIBRARIES[key] = GaitLibrary(params, mu=float(mu), energy_range=er)
    return lib
