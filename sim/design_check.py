"""The design tool's check in the simulator: a spring design trotted on the full robot, with each take-off rule.

:func:`wbc_modes.design.design_springs` checks a design on the reduced model and on the swing the controller
flies, replayed on each energy's plan.  What it cannot see is how far the full robot's trot stays on that plan:
near the gait's threshold energy E* the plan's flights are a few milliseconds, and how a stance ends then decides
the orbit the robot settles on (docs/guides/robots.md).  :func:`check_design` runs the controller itself:

* a copy of the robot's description with the designed springs (its URDF where it was; nothing in the package is
  edited), in a temporary folder;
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
(:func:`wbc_modes.control.presets.for_robot`).  Ties keep the preset's rules.
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from wbc_modes.errors import ParameterError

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

    @property
    def deviation(self) -> float:
        """``|ratio - 1|``, infinite for a fall."""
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
    """

    rows: tuple[DesignCheckRow, ...]
    takeoff_feasibility: bool
    worst: dict[bool, float]
    worst_pronk: float
    duration: float

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"duration_s": self.duration, "rows": [asdict(r) for r in self.rows],
                "worst_deviation": {"preset": self.worst[False], "feasibility": self.worst[True],
                                    "pronk": self.worst_pronk},
                "gait": {"takeoff_feasibility": self.takeoff_feasibility}}


#: The description's gait entries that belong to its own springs (the design's come from its plans, as a
#: generated variant's do) or that the check itself decides.
_SPRING_BOUND_GAIT = ("energy_range", "default_energy", "takeoff_feasibility")


def design_description(robot: str, springs: dict[str, float], folder: Path) -> Path:
    """A copy of ``robot``'s description with ``springs`` (k_alpha, k_r, r0), written into ``folder`` as
    ``description.json``: its URDF stays where it is (an absolute ``urdf``; a wrapped ``urdf_source`` is wrapped
    again in ``folder``), its gait energies and take-off choice are left out (:data:`_SPRING_BOUND_GAIT`: the
    design's energies come from its own plans), its other gait choices (swing hold, landing) kept.

    Returns:
        The copy's path (``wbc_modes.robot.description.load`` reads it).
    """
    from wbc_modes.robot import description as robots

    file = robots.description_file(robot)
    with open(file) as fh:
        d = json.load(fh)
    if "urdf" in d:
        d["urdf"] = str((file.parent / str(d["urdf"])).resolve())
    gait = {k: v for k, v in dict(d.get("gait", {})).items() if k not in _SPRING_BOUND_GAIT}
    if gait:
        d["gait"] = gait
    else:
        d.pop("gait", None)
    bad = sorted(set(springs) ^ {"k_alpha", "k_r", "r0"})
    if bad:
        raise ParameterError(f"springs need k_alpha, k_r and r0, got {sorted(springs)}")
    d["springs"] = {k: float(springs[k]) for k in ("k_alpha", "k_r", "r0")}
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / "description.json"
    out.write_text(json.dumps(d, indent=2) + "\n")
    return out


def _run(description: Path, gait: str, speed: float, duration: float, feasibility: bool) -> DesignCheckRow:
    from sim.scenarios import ScenarioConfig, make_scenario

    options: dict[str, Any] = {"qp_save_dir": None}
    if feasibility and gait == "trot":
        options["controller"] = {"contact": {"takeoff_feasibility": True}}
    sc = make_scenario(ScenarioConfig(gait, speed=speed, duration=duration, robot=str(description),
                                      options=options))
    while sc.step():
        pass
    s = sc.summary()
    ratio = float(s["mean_speed"]) / float(s["planned_speed"]) if s["planned_speed"] else math.nan
    return DesignCheckRow(gait, float(speed), bool(feasibility), float(s["energy_target"]), float(s["planned_speed"]),
                          float(s["mean_speed"]), ratio, float(s["max_abs_pitch_deg"]),
                          float(s["energy_rms_error_rel"]), bool(s["fell"]))


def check_design(robot: str, springs: dict[str, float], speeds: Sequence[float], duration: float = 6.0,
                 say: Callable[[str], object] | None = None, pronk: bool = True) -> DesignCheck:
    """Trot the design on the full robot at ``speeds`` with each take-off rule set and choose one, and pronk it
    (module docstring).

    Args:
        robot: The robot the design is for (a name or a path, as ``wbc-modes design --robot``).
        springs: The design's ``{"k_alpha", "k_r", "r0"}``.
        speeds: The speeds to run at [m/s] (``wbc-modes design --check``: the range's ends and middle).
        duration: Simulated time per run [s] (> 2: the metrics start at 2 s).
        say: A function printing one line per run (``None``: quiet).
        pronk: Also pronk at ``speeds`` (reported, not part of the choice).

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
        desc = design_description(robot, springs, Path(tmp))
        runs = [("trot", False), ("trot", True)] + ([("pronk", True)] if pronk else [])
        for gait, feasibility in runs:
            label = f"{gait} {'preset' if gait == 'pronk' or not feasibility else '+feasibility'}"
            for v in speeds:
                row = _run(desc, gait, v, duration, feasibility)
                rows.append(row)
                if say is not None:
                    say(f"  {label:<17} {v:6.3g} m/s: {row.ratio:6.3f} of the plan, max |pitch| "
                        f"{row.max_abs_pitch_deg:.2f} deg, energy RMS {100 * row.energy_rms_error_rel:.1f} %"
                        f"{', FELL' if row.fell else ''}")
    trot = [r for r in rows if r.gait == "trot"]
    worst = {f: max(r.deviation for r in trot if r.takeoff_feasibility is f) for f in (False, True)}
    pronks = [r.deviation for r in rows if r.gait == "pronk"]
    return DesignCheck(tuple(rows), worst[True] < worst[False], worst, max(pronks) if pronks else math.nan,
                       float(duration))
