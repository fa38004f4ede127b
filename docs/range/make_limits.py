"""Which limit binds along the range: docs/range.md's "Limits" table (``DesignChecker.gait_limits``).

Usage: ``.venv/bin/python docs/range/make_limits.py [--robot NAME|PATH] [--energies E ...]`` prints, per gait and
energy, the constraints of the spring-design checks on that energy's plan (eq. 15) with the robot's own springs:
the spring torque the motors hold at the attack configuration, the swing pair's along the swing the controller
flies while shortened (eq. 19's targets replayed on the plan),
the longest leg, the lowest knee and the smallest touch-down load, each against its limit, and the one with
the smallest normalised margin.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from wbc_modes.design.checks import DesignChecker
from wbc_modes.gaits import library_for
from wbc_modes.robot import description as robots  # after the path insert

ENERGIES = (9.5, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20)  # [J]
MU = 0.8  # the scenarios' planner (sim.scenarios.robot.PLANNER_MU)
COLUMNS = (("spring_torque", "attack spring torque [N m]", ".1f"), ("swing_torque", "swing pair torque [N m]", ".1f"),
           ("reach", "longest leg [m]", ".3f"), ("knee_clearance", "lowest knee [m]", ".3f"),
           ("touchdown_load", "touch-down load [N]", ".1f"))


def table(robot: str = "elastic_quadruped", energies=ENERGIES) -> str:
    """The markdown table (both gaits)."""
    desc = robots.load(robot)
    s = desc.springs
    checker = DesignChecker(desc, (0.1, 10.0), mu=MU)  # the speed range does not enter the per-energy checks
    lib = library_for(desc, MU)
    head = "| gait | E^d [J] | " + " | ".join(f"{t} (limit)" for _, t, _ in COLUMNS) + " | binds (normalised margin) |"
    lines = [head, "|" + "---|" * (len(COLUMNS) + 3)]
    for gait in ("trot", "pronk"):
        planner = lib[gait].planner
        lo, hi = planner.energy_range
        for e, cons in checker.gait_limits(planner, [e for e in energies if lo <= e <= hi],
                                           s["k_alpha"], s["k_r"], s["r0"], gait=gait):
            by = {c.name: c for c in cons}
            cells = [f"{by[n].value:{f}} ({by[n].limit:{f}})" for n, _, f in COLUMNS]
            worst = min(cons, key=lambda c: c.normalized)
            mark = "" if worst.satisfied else " **violated**"
            lines.append(f"| {gait} | {e:g} | " + " | ".join(cells) + f" | {worst.name} ({worst.normalized:+.2f}){mark} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="elastic_quadruped")
    ap.add_argument("--energies", type=float, nargs="+", default=list(ENERGIES))
    a = ap.parse_args(argv)
    print(table(a.robot, a.energies))


if __name__ == "__main__":
    main()
