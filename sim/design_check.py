"""The design tool's check in the simulator: a spring design trotted on the full robot, with each take-off rule.

:func:`wbc_modes.design.design_springs` checks a design on the reduced model and on the swing the controller
flies, replayed on each energy's plan.  What it cannot see is how far the full robot's trot stays on that plan:
near the gait's threshold energy E* the plan's flights are a few milliseconds, and how a stance ends then decides
the orbit the robot settles on (docs/guides/robots.md).  :func:`check_design` runs the controller itself:

* a copy of the robot's description with the designed springs and, as its gait energies, the design's (its speed
  map's, from the gait threshold E* up: the description's own belong to its own springs); its URDF where it was,
  nothing in the package edited; in a temporary folder;
* the trot at the lowest, middle and highest speed of the designed range, ``duration`` seconds each from rest,
  once with the trot preset's take-off rules (a foot unloaded, a leg stretched past r_atk) and once with the
  take-off when the passive ground forces leave the friction cone added (``ContactSettings.takeoff_feasibility``,
  eq. 15 measured on the robot: the pronk's rule);
* the pronk at the same speeds with its preset (which takes off by the feasibility rule already): reported, not
  part of the choice;
* per run the mean speed over the plan's, the largest pitch, the energy's RMS error and whether it fell.

The trot's rule set whose worst run is closest to its plan (the largest ``|v / v_plan - 1|``, a fall counting
as infinitely far) is the one to give the robot: ``gait.takeoff_feasibility`` in its description (``[gait]
takeoff_feasibility = true`` in a generated variant's parameters file), which every gait's preset then follows
(:func:`wbc_modes.control.presets.for_robot`).  Ties keep the preset's rules.  The proposed ``gait`` block holds
the energy range the check ran on too.
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wbc_modes.design.checks import MANIFOLD_LOW_FRACTION
from wbc_modes.errors import ParameterError
from wbc_modes.robot import description as robots

__all__ = ["DesignCheck", "DesignCheckRow", "check_design", "design_description"]


@dataclass(frozen=True)
class DesignCheckRow:
    """One trot of the check.

    Attributes:
        gait: ``"trot"`` or ``"pronk"``.
        speed: Commanded speed [m/s] (the planner's energy for it).
        takeoff_feasibility: The take-off when the passive forces leave the friction cone was added (the pronk's
            preset has it: always True there).
        energy: E^d of the run [J].
        planned_speed: The plan's speed at E^d [m/s].
        mean_speed: Measured mean speed after the first 2 s [m/s].
        ratio: ``mean_speed / planned_speed``.
        max_abs_pitch_deg: Largest |φ| after the first 2 s [°].
        energy_rms_error_rel: RMS of the energy error over E^d.
        fell: The run fell.
        error: Why the run was not made (a speed the copy's planner does not reach; "" for a run).
    """

    gait: str
    speed: float
    takeoff_feasibility: bool
    energy: float
    planned_speed: float
    mean_speed: float
    ratio: float
    max_abs_pitch_deg: float
    energy_rms_error_rel: float
    fell: bool
    error: str = ""

    @property
    def deviation(self) -> float:
        """``|ratio - 1|``, infinite for a fall; ``nan`` for a run not made (left out of the worst)."""
        if self.error:
            return math.nan
        return math.inf if self.fell or not math.isfinite(self.ratio) else abs(self.ratio - 1.0)


@dataclass(frozen=True)
class DesignCheck:
    """The check's runs and its choice (:func:`check_design`).

    Attributes:
        rows: Every run: the trot with the preset's rules, with the feasibility take-off, then the pronk.
        takeoff_feasibility: The choice: add the feasibility take-off (``gait.takeoff_feasibility``).
        worst: The trot's worst deviation ``|v / v_plan - 1|`` of each rule set, ``{False: preset, True:
            feasibility}``.
        worst_pronk: The pronk's worst deviation (``nan`` without pronk rows).
        duration: Simulated time per run [s].
        energy_range: The gait energies the runs' copy had [J] (``None``: the fallbacks of
            :func:`wbc_modes.gaits.gait_defaults`).
    """

    rows: tuple[DesignCheckRow, ...]
    takeoff_feasibility: bool
    worst: dict[bool, float]
    worst_pronk: float
    duration: float
    energy_range: tuple[float, float] | None = None

    @property
    def gait(self) -> dict[str, Any]:
        """The proposed ``gait`` block of the robot's description: the take-off choice and the energy range."""
        out: dict[str, Any] = {"takeoff_feasibility": self.takeoff_feasibility}
        if self.energy_range is not None:
            out["energy_range"] = [float(self.energy_range[0]), float(self.energy_range[1])]
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"duration_s": self.duration, "rows": [asdict(r) for r in self.rows],
                "worst_deviation": {"preset": self.worst[False], "feasibility": self.worst[True],
                                    "pronk": self.worst_pronk},
                "gait": self.gait}


#: The description's gait entries that belong to its own springs (the design's come from its plans, as a
#: generated variant's do) or that the check itself decides.
_SPRING_BOUND_GAIT = ("energy_range", "default_energy", "takeoff_feasibility")


def design_description(robot: str, springs: dict[str, float], folder: Path,
                       energy_top: float | None = None) -> Path:
    """A copy of ``robot``'s description with ``springs`` (k_alpha, k_r, r0), written into ``folder`` as
    ``description.json``: its URDF stays where it is (an absolute ``urdf``; a wrapped ``urdf_source`` is wrapped
    again in ``folder``), its gait energies and take-off choice are left out (:data:`_SPRING_BOUND_GAIT`: the
    design's energies come from its own plans), its other gait choices (swing hold, landing) kept.

    With ``energy_top`` [J] (the top of the design's speed map) its ``gait.energy_range`` is the swing manifold's
    range the design tool computed the gait on, ``E_eq + f ΔE … E_eq + ΔE`` with ``ΔE = energy_top - E_eq`` and
    ``f`` its :data:`~wbc_modes.design.checks.MANIFOLD_LOW_FRACTION` (:class:`wbc_modes.design.checks.DesignChecker`;
    E_eq the copy's equilibrium energy, eq. 18, the higher of its trot's and its pronk's, whose manifolds share the
    range): the copy then plans every speed of the design's map, its gait threshold E* included.  ``None``: the
    fallbacks of
    :func:`wbc_modes.gaits.gait_defaults`, which may begin above E*.

    Returns:
        The copy's path (``wbc_modes.robot.description.load`` reads it).
    """
    file = robots.description_file(robot)
    with open(file) as fh:
        d = json.load(fh)
    if "urdf" in d:
        d["urdf"] = str((file.parent / str(d["urdf"])).resolve())
    gait = {k: v for k, v in dict(d.get("gait", {})).items() if k not in _SPRING_BOUND_GAIT}
    bad = sorted(set(springs) ^ {"k_alpha", "k_r", "r0"})
    if bad:
        raise ParameterError(f"springs need k_alpha, k_r and r0, got {sorted(springs)}")
    d["springs"] = {k: float(springs[k]) for k in ("k_alpha", "k_r", "r0")}
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / "description.json"

    def write() -> None:
        if gait:
            d["gait"] = gait
        else:
            d.pop("gait", None)
        out.write_text(json.dumps(d, indent=2) + "\n")

    write()
    if energy_top is not None:  # the design tool's manifold range, from the copy's own equilibrium energy
        from wbc_modes.gaits import GaitLibrary, reduced_params
        from wbc_modes.reduced.model import ReducedModel

        lib = GaitLibrary(reduced_params(str(out)))  # (no manifold computed: its gaits' parameters only)
        e_eq = 0.0  # the higher of the gaits' equilibrium energies (the pronk's doubled springs raise it) [J]
        for g in ("trot", "pronk"):
            model = ReducedModel(lib.params_for(g))
            e_eq = max(e_eq, float(model.energy(model.equilibrium(), np.zeros(3))))
        top = float(energy_top)
        if not (math.isfinite(top) and top > e_eq):
            raise ParameterError(f"energy_top must be above the design's equilibrium energy {e_eq:.6g} J, got "
                                 f"{energy_top!r}")
        gait["energy_range"] = [e_eq + MANIFOLD_LOW_FRACTION * (top - e_eq), top]
        write()
    return out


def _run(description: Path, gait: str, speed: float, duration: float, feasibility: bool) -> DesignCheckRow:
    from sim.scenarios import ScenarioConfig, make_scenario
    from wbc_modes.errors import PlanningError

    options: dict[str, Any] = {"qp_save_dir": None}
    if feasibility and gait == "trot":
        options["controller"] = {"contact": {"takeoff_feasibility": True}}
    try:
        sc = make_scenario(ScenarioConfig(gait, speed=speed, duration=duration, robot=str(description),
                                          options=options))
    except PlanningError as exc:  # the run's planner does not reach this speed (e.g. just below its v(E*))
        nan = math.nan
        return DesignCheckRow(gait, float(speed), bool(feasibility), nan, nan, nan, nan, nan, nan, False,
                              " ".join(str(exc).split()))
    while sc.step():
        pass
    s = sc.summary()
    ratio = float(s["mean_speed"]) / float(s["planned_speed"]) if s["planned_speed"] else math.nan
    return DesignCheckRow(gait, float(speed), bool(feasibility), float(s["energy_target"]), float(s["planned_speed"]),
                          float(s["mean_speed"]), ratio, float(s["max_abs_pitch_deg"]),
                          float(s["energy_rms_error_rel"]), bool(s["fell"]))


def check_design(robot: str, springs: dict[str, float], speeds: Sequence[float], duration: float = 6.0,
                 say: Callable[[str], object] | None = None, pronk: bool = True,
                 energy_top: float | None = None) -> DesignCheck:
    """Trot the design on the full robot at ``speeds`` with each take-off rule set and choose one, and pronk it
    (module docstring).

    Args:
        robot: The robot the design is for (a name or a path, as ``wbc-modes design --robot``).
        springs: The design's ``{"k_alpha", "k_r", "r0"}``.
        speeds: The speeds to run at [m/s] (``wbc-modes design --check``: the range's ends and middle).
        duration: Simulated time per run [s] (> 2: the metrics start at 2 s).
        say: A function printing one line per run (``None``: quiet).
        pronk: Also pronk at ``speeds`` (reported, not part of the choice).
        energy_top: The top of the design's speed map [J] (:func:`design_description`: the copy's gait energies
            are then the design's manifold range; ``None``: the fallbacks, which may not reach every speed).

    Raises:
        ParameterError: no speed, a speed <= 0 or a duration <= 2 s.
    """
    speeds = [float(v) for v in speeds]
    if not speeds or not all(math.isfinite(v) and v > 0.0 for v in speeds):
        raise ParameterError(f"check_design needs speeds > 0 [m/s], got {speeds!r}")
    if not (math.isfinite(duration) and duration > 2.0):
        raise ParameterError(f"check_design's duration must be > 2 s (its metrics start at 2 s), got {duration!r}")
    rows: list[DesignCheckRow] = []
    with tempfile.TemporaryDirectory(prefix="wbc_design_check_") as tmp:
        desc = design_description(robot, springs, Path(tmp), energy_top)
        er_list = robots.load(desc).gait.get("energy_range")  # the copy's (None: the fallbacks)
        runs = [("trot", False), ("trot", True)] + ([("pronk", True)] if pronk else [])
        for gait, feasibility in runs:
            label = f"{gait} {'preset' if gait == 'pronk' or not feasibility else '+feasibility'}"
            for v in speeds:
                row = _run(desc, gait, v, duration, feasibility)
                rows.append(row)
                if say is not None and row.error:
                    say(f"  {label:<17} {v:6.3g} m/s: not run ({row.error})")
                elif say is not None:
                    say(f"  {label:<17} {v:6.3g} m/s: {row.ratio:6.3f} of the plan, max |pitch| "
                        f"{row.max_abs_pitch_deg:.2f} deg, energy RMS {100 * row.energy_rms_error_rel:.1f} %"
                        f"{', FELL' if row.fell else ''}")
    trot = [r for r in rows if r.gait == "trot" and not r.error]
    worst = {f: max((r.deviation for r in trot if r.takeoff_feasibility is f), default=math.nan) for f in (False, True)}
    if not trot:
        raise ParameterError(f"check_design: the copy's planner reaches none of the speeds {speeds} m/s: "
                             f"{rows[0].error}")
    pronks = [r.deviation for r in rows if r.gait == "pronk" and not r.error]
    er = None if er_list is None else (float(er_list[0]), float(er_list[1]))
    return DesignCheck(tuple(rows), worst[True] < worst[False], worst, max(pronks) if pronks else math.nan,
                       float(duration), er)
