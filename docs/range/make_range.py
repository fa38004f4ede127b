"""Render docs/range.md's table, docs/range/fig_range.png and fig_swing_costs.png from run summaries (JSON).

Usage: ``.venv/bin/python docs/range/make_range.py RUN.json ... [--anchored RUN.json ...] [--no-figure]`` (the runs:
``wbc-modes run trot|pronk --energy E --duration 20 --option preset=default --option baseline=true --json RUN.json``);
prints the markdown table.  ``--anchored``: summaries of ``--option preset=anchored`` runs (the schedules measured
at 10 / 14 J); a second table then puts each beside the default run of the same gait and energy (max |φ|, energy
RMS, speed / planned, CoT).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from sim.figures.energy import plot_range, plot_swing_costs  # after the path insert


def _f(v, fmt):
    return "–" if v is None else format(v, fmt)


def table(rows):
    head = ("| gait | E^d [J] | fell | max abs φ [°] | energy RMS [%] | speed / planned [m/s] | ratio | "
            "CoT elastic / rigid | swing CoT elastic / rigid | electrical CoT elastic / rigid |\n"
            "|---|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for r in sorted(rows, key=lambda r: (r["gait"], r["energy_target"])):
        b = r.get("baseline_no_springs") or {}
        v, vp = r.get("mean_speed"), r.get("planned_speed")
        fell = f"yes ({r['sim_time']:.1f} s)" if r["fell"] else "no"
        lines.append(
            f"| {r['gait']} | {r['energy_target']:g} | {fell} | {_f(r.get('max_abs_pitch_deg'), '.2f')} | "
            f"{_f(100 * r['energy_rms_error_rel'] if r.get('energy_rms_error_rel') is not None else None, '.1f')} | "
            f"{_f(v, '.3f')} / {vp:.3f} | {_f(v / vp if v is not None else None, '.2f')} | "
            f"{_f(r.get('cost_of_transport'), '.2f')} / {_f(b.get('cost_of_transport'), '.2f')} | "
            f"{_f(r.get('cost_of_transport_swing'), '.2f')} / {_f(b.get('cost_of_transport_swing'), '.2f')} | "
            f"{_f(r.get('cost_of_transport_electrical'), '.1f')} / {_f(b.get('cost_of_transport_electrical'), '.1f')} |")
    return "\n".join(lines)


def compare(anchored_rows, default_rows):
    """Markdown table: each anchored-preset run beside the default run of the same gait and E^d."""
    dflt = {(r["gait"], r["energy_target"]): r for r in default_rows}
    lines = [("| gait | E^d [J] | preset | fell | max abs φ [°] | energy RMS [%] | speed / planned [m/s] | ratio | "
              "CoT elastic / rigid | swing CoT |"),
             "|---|---|---|---|---|---|---|---|---|---|"]
    for a in sorted(anchored_rows, key=lambda r: (r["gait"], r["energy_target"])):
        for name, r in (("default", dflt.get((a["gait"], a["energy_target"]))), ("anchored", a)):
            if r is None:
                continue
            b = r.get("baseline_no_springs") or {}
            v, vp = r.get("mean_speed"), r.get("planned_speed")
            fell = f"yes ({r['sim_time']:.1f} s)" if r["fell"] else "no"
            rms = r.get("energy_rms_error_rel")
            lines.append(
                f"| {r['gait']} | {r['energy_target']:g} | {name} | {fell} | {_f(r.get('max_abs_pitch_deg'), '.2f')} | "
                f"{_f(100 * rms if rms is not None else None, '.1f')} | {_f(v, '.3f')} / {vp:.3f} | "
                f"{_f(v / vp if v is not None else None, '.3f')} | {_f(r.get('cost_of_transport'), '.2f')} / "
                f"{_f(b.get('cost_of_transport'), '.2f')} | {_f(r.get('cost_of_transport_swing'), '.2f')} |")
    return "\n".join(lines)


if __name__ == "__main__":
    args = sys.argv[1:]
    figure = "--no-figure" not in args
    args = [a for a in args if a != "--no-figure"]
    anchored = []
    if "--anchored" in args:
        k = args.index("--anchored")
        args, anchored = args[:k], args[k + 1:]
    rows = [json.loads(Path(p).read_text()) for p in args]
    if figure:
        plot_range(rows, Path(__file__).resolve().parent / "fig_range.png")
        plot_swing_costs(rows, Path(__file__).resolve().parent / "fig_swing_costs.png")
    print(table(rows))
    if anchored:
        print()
        print(compare([json.loads(Path(p).read_text()) for p in anchored], rows))
