"""Measure the swing choices of issue 13 on today's controller and draw docs/range/fig_swing_choices.png.

Each choice changes one thing of the default swing design (``wbc_modes.control.swing.design``) and runs the trot at
10 and 14 J and the pronk at 14 J for 6 s (metrics after 2 s), the elastic robot with the rigid one in lockstep
for the default.  Writes ``docs/range/swing_choices.json`` (the summaries' numbers) and the figure.

Usage: ``.venv/bin/python docs/range/make_swing_choices.py [--workers N | --plot-only]`` (≈ 3 CPU-minutes).
"""

from __future__ import annotations

import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

HERE = Path(__file__).resolve().parent
CASES = (("trot", 10.0), ("trot", 14.0), ("pronk", 14.0))
#: name -> (SwingDesign fields, SwingSettings overrides), each one change to the default design.
CHOICES: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
    "default (lengths follow the ground, 2 cm)": ({}, {}),
    "fixed tuck / sweep lengths": ({"follow_ground": False}, {}),
    "3 cm clearance": ({"clearance": 0.03}, {}),
}
KEYS = ("fell", "max_abs_pitch_deg", "energy_rms_error_rel", "mean_speed", "planned_speed", "cost_of_transport",
        "cost_of_transport_swing", "cost_of_transport_positive_work", "cost_of_transport_electrical")


def run(choice: str, gait: str, energy: float) -> dict[str, Any]:
    from sim.scenarios import ScenarioConfig, make_scenario
    from wbc_modes.control.presets import PhysicsSwingSchedule
    from wbc_modes.control.swing.design import SwingDesign

    design, overrides = CHOICES[choice]
    sched = PhysicsSwingSchedule(gait, SwingDesign(**design), overrides=overrides)
    opts: dict[str, Any] = {"qp_save_dir": None, "controller": {"swing_schedule": sched}}
    if not design and not overrides:
        opts["baseline"] = True
    sc = make_scenario(ScenarioConfig(gait, energy=energy, duration=6.0, options=opts))
    while sc.step():
        pass
    s = sc.summary()
    out = {k: s.get(k) for k in KEYS}
    if "baseline_no_springs" in s:
        out["rigid"] = {k: s["baseline_no_springs"].get(k) for k in KEYS if k in s["baseline_no_springs"]}
    return {"choice": choice, "gait": gait, "energy": energy, **out}


def plot(rows: list[dict[str, Any]], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from sim.figures._save import save_figure

    names = list(CHOICES)

    def val(r: dict[str, Any], key: str) -> float:
        v = r.get(key)
        return float("nan") if v is None else float(v)

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    w = 0.8 / len(names)
    for k, (gait, e) in enumerate(CASES):
        for j, name in enumerate(names):
            r = next(r for r in rows if r["choice"] == name and r["gait"] == gait and r["energy"] == e)
            x = k + (j - (len(names) - 1) / 2) * w
            hatch = "xx" if r["fell"] else None
            axes[0].bar(x, val(r, "cost_of_transport"), w, color=f"C{j}", hatch=hatch, label=name if k == 0 else None)
            axes[0].bar(x, val(r, "cost_of_transport_swing"), w * 0.45, color="k", alpha=0.35)
            axes[1].bar(x, min(val(r, "max_abs_pitch_deg"), 5.0), w, color=f"C{j}", hatch=hatch)
            axes[2].bar(x, max(val(r, "mean_speed") / r["planned_speed"], 0.0), w, color=f"C{j}", hatch=hatch)
            if "rigid" in r:
                axes[0].plot([k - 0.4, k + 0.4], [r["rigid"]["cost_of_transport"]] * 2, "k--", lw=1)
    axes[0].set_ylim(0, 2.0)
    labels = [f"{g} {e:g} J" for g, e in CASES]
    for ax, lab in zip(axes, ("cost of transport (|work|; dark: swing share; dashed: rigid)", "max |φ| after 2 s [deg] (cut at 5)",
                              "speed / planned")):
        ax.set_xticks(np.arange(len(CASES)), labels)
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3, axis="y")
    axes[1].axhline(1.5, color="r", lw=0.8)
    axes[2].axhline(0.9, color="r", lw=0.8)
    axes[0].legend(fontsize=7)
    return save_figure(fig, path, "swing choices, one change each to the default design (6 s runs; hatched: fell)")


if __name__ == "__main__":
    if "--plot-only" in sys.argv:  # redraw from the committed JSON
        rows = json.loads((HERE / "swing_choices.json").read_text())
    else:
        workers = int(sys.argv[sys.argv.index("--workers") + 1]) if "--workers" in sys.argv else 2
        jobs = [(c, g, e) for c in CHOICES for g, e in CASES]
        with ProcessPoolExecutor(workers) as ex:
            rows = list(ex.map(run, *zip(*jobs)))
        (HERE / "swing_choices.json").write_text(json.dumps(rows, indent=1) + "\n")
    plot(rows, HERE / "fig_swing_choices.png")
    for r in rows:
        print(f"{r['choice']:42s} {r['gait']:5s} {r['energy']:4g}  fell={r['fell']!s:5s} CoT {r['cost_of_transport']}"
              f" (swing {r['cost_of_transport_swing']})  φ {r['max_abs_pitch_deg']:.2f}°  "
              f"v/v_p {r['mean_speed'] / r['planned_speed']:.3f}  E rms {100 * r['energy_rms_error_rel']:.1f} %")
