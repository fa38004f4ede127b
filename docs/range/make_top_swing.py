"""The trot's top energies: is there a swing that reaches the attack configuration with the paper robot's springs?

Usage: ``.venv/bin/python docs/range/make_top_swing.py [--energies 19 20]`` prints docs/range.md's table "A swing
with the springs at 19–20 J": the planned swing's boundary-value problem (``wbc_modes.control.swing.path``, the
efficiency report's method: SLSQP from several starts over the pair's quintic spline paths, the leg's own
dynamics with its closed-chain springs) at each energy, as planned and with its assumptions dropped
(``sim.efficiency_report.RELAXATIONS``: the full τ_max instead of 0.8 τ_max; and all four together — the full
τ_max, the angle free to turn at touch-down, 30° of flight pitch, zero clearance), and beside it the static
spring torque of the hind hip at the attack configuration (``DesignChecker.gait_limits``).  The table names the
commit that made it.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from sim.efficiency_report import assumption_rows  # after the path insert
from sim.provenance import provenance
from wbc_modes.design.checks import DesignChecker
from wbc_modes.gaits import library_for
from wbc_modes.robot import description as robots

RELAX = ("none", "torque", "all")


def _least_margin(row: dict) -> str:
    """The best start's least torque margin [N m] of an infeasible row (its reason lists every start)."""
    found = [float(m) for m in re.findall(r"least margin torque \[N m\] (-?[0-9.e+-]+)", str(row.get("reason", "")))]
    return f"{max(found):.2f}" if found else "–"


def table(energies: list[float]) -> str:
    desc = robots.load("elastic_quadruped")
    checker = DesignChecker(desc, (0.1, 10.0), mu=0.8)
    planner = library_for(desc, 0.8)["trot"].planner
    s = desc.springs
    stamp = provenance()
    lines = [f"Computed at commit `{stamp['commit']}` ({stamp['date']}), |work| weight 1.", "",
             "| E [J] | hind hip's spring torque at the attack [N m] (τ_max) | as planned (0.8 τ_max) | full τ_max | "
             "all four dropped |", "|---|---|---|---|---|"]
    rows = assumption_rows(energies, [1.0], relaxations=list(RELAX))
    limits = dict(checker.gait_limits(planner, energies, s["k_alpha"], s["k_r"], s["r0"], gait="trot"))
    for e in energies:
        spring = next(c for c in limits[e] if c.name == "spring_torque")
        cells = []
        for name in RELAX:
            r = next(r for r in rows if r["energy"] == float(e) and r["relaxation"] == name)
            cells.append("feasible" if r["feasible"] else f"none found (least torque margin {_least_margin(r)})")
        lines.append(f"| {e:g} | {spring.value:.1f} ({spring.limit:.1f}) | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--energies", type=float, nargs="+", default=[19.0, 20.0])
    print(table(ap.parse_args(argv).energies))
    return 0


if __name__ == "__main__":
    sys.exit(main())
