"""The planar A1 (robots/a1_planar, issue 31's fallback robot) trotting and pronking for 20 s at 0.45, 0.55 and
0.65 m/s: docs/robots/a1_runs.json, each row with its summary's provenance (commit, machine) and that commit
(``commit``, read by :mod:`sim.reports`).

Each gait and speed runs twice: at the planner's energy for the speed (what ``wbc-modes run trot --robot a1_planar
--speed v`` does) and with the speed loop holding the speed (``WholeBodyController.track_speed``: E^d corrected
at touch-downs by the measured speed).  The rows give the mean speed beside the plan's speed at the energy the
run ended at, the largest pitch and the energy RMS error (issue 31 item 6's bars: within 15 % of the plan,
≤ 2.5°, ≤ 5 %).

Usage: ``make a1`` or ``.venv/bin/python docs/robots/make_a1_runs.py [--workers N]`` (≈ 12 CPU-minutes).
"""

from __future__ import annotations

import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

HERE = Path(__file__).resolve().parent
SPEEDS = (0.45, 0.55, 0.65)  # [m/s]
DURATION = 20.0  # [s]


def run(gait: str, speed: float, loop: bool) -> dict[str, Any]:
    """One 20 s run of ``gait`` at ``speed`` [m/s], with or without the speed loop."""
    from sim.provenance import provenance
    from sim.scenarios import ScenarioConfig, make_scenario
    from sim.scenarios.robot import PLANNER_MU
    from wbc_modes.gaits import library_for

    energy = library_for("a1_planar", PLANNER_MU).energy_for_speed(gait, speed)  # what --speed does
    sc = make_scenario(ScenarioConfig(gait, energy=energy, duration=DURATION, robot="a1_planar",
                                      options={"qp_save_dir": None, "requested_speed": speed}))
    if loop:
        sc.ctrl.track_speed(speed)
    while sc.step():
        pass
    s = sc.summary()
    e_end = float(sc.log["E_d"][-1])
    prov = provenance()  # the code, machine and date of this run
    return {"gait": gait, "speed": speed, "speed_loop": loop, "energy_end": e_end, "commit": prov["commit"],
            "provenance": prov,
            "planned_speed_end": float(sc.ctrl.planner.speed(e_end)),
            **{k: s.get(k) for k in ("fell", "fall_reason", "mean_speed", "max_abs_pitch_deg", "energy_rms_error_rel",
                                     "strides", "cost_of_transport")}}


def table(rows: list[dict[str, Any]]) -> str:
    """The rows as a markdown table."""
    out = ["| gait | commanded [m/s] | speed loop | fell | mean speed [m/s] | plan at the final E^d [m/s] (ratio) "
           "| E^d [J] | max \\|φ\\| [°] | energy RMS |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['gait']} | {r['speed']:.2f} | {'yes' if r['speed_loop'] else 'no'} | {r['fell']} | "
                   f"{r['mean_speed']:.3f} | {r['planned_speed_end']:.3f} ({r['mean_speed'] / r['planned_speed_end']:.2f}) | "
                   f"{r['energy_end']:.2f} | {r['max_abs_pitch_deg']:.2f} | {100 * r['energy_rms_error_rel']:.1f} % |")
    return "\n".join(out)


def main() -> None:
    workers = int(sys.argv[sys.argv.index("--workers") + 1]) if "--workers" in sys.argv else 2
    jobs = [(g, v, loop) for loop in (False, True) for g in ("trot", "pronk") for v in SPEEDS]
    with ProcessPoolExecutor(workers) as ex:
        rows = list(ex.map(run, *zip(*jobs)))
    (HERE / "a1_runs.json").write_text(json.dumps({"rows": rows}, indent=1) + "\n")
    print(table(rows))


if __name__ == "__main__":
    main()
