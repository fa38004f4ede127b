"""The speed sweep's figure (bench/bench_speed_sweep.py): measured vs planned speed over E^d, per gait.

Three panels against E^d: the mean speed (dots; falls as red crosses at their planned speed) with the planner's
(dotted line) and its ±10 % band; the ratio measured / planned with the ±10 % band; max |φ| and the energy RMS
error over the same window (the issue's 1.5° trot / 2.5° pronk and 5 % lines).

    python -m sim.figures.speed_sweep bench/data/speed_sweep.json docs/range/fig_speed_sweep.png
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ._save import save_figure

__all__ = ["plot_speed_sweep"]

COLORS = {"trot": "C0", "pronk": "C1"}
PITCH_LIMIT_DEG = {"trot": 1.5, "pronk": 2.5}


def _col(rows: list[Mapping[str, Any]], key: str, scale: float = 1.0) -> np.ndarray:
    return np.array([scale * float(r[key]) if r.get(key) is not None else np.nan for r in rows])


def plot_speed_sweep(data: Mapping[str, Any], path: str | Path) -> Path:
    """Write the sweep's figure (see the module docstring) to ``path``; ``data``: the bench's JSON section."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = list(data.get("runs", []))
    tol = float(data.get("tolerance", 0.10))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.0))
    for gait in ("trot", "pronk"):
        rs = sorted((r for r in runs if r.get("gait") == gait and r.get("planned_speed") is not None),
                    key=lambda r: r["energy"])
        if not rs:
            continue
        c = COLORS[gait]
        E = _col(rs, "energy")
        vp = _col(rs, "planned_speed")
        v = _col(rs, "speed")
        fell = np.array([bool(r["fell"]) for r in rs])
        rep = (data.get("report") or {}).get(gait, {})
        mono = "monotonic" if rep.get("monotonic") else "not monotonic"
        axes[0].plot(E, vp, ":", color=c)
        axes[0].fill_between(E, (1 - tol) * vp, (1 + tol) * vp, color=c, alpha=0.12)
        axes[0].plot(E, v, "o-", ms=3, color=c, label=f"{gait} ({mono})")
        if np.any(fell):
            axes[0].plot(E[fell], vp[fell], "x", color="r", ms=7, label=f"{gait} fell")
        axes[1].plot(E, v / vp, "o-", ms=3, color=c, label=gait)
        axes[2].plot(E, _col(rs, "max_abs_pitch_deg"), "o-", ms=3, color=c, label=f"{gait} max |φ| [°]")
        axes[2].plot(E, _col(rs, "energy_rms_error_rel", 100.0), "s--", ms=3, color=c,
                     label=f"{gait} energy RMS [%]")
        axes[2].axhline(PITCH_LIMIT_DEG[gait], color=c, lw=0.8, ls="-.")
    axes[1].axhspan(1 - tol, 1 + tol, color="0.85", zorder=0)
    axes[1].axhline(1.0, color="k", lw=0.6)
    axes[2].axhline(5.0, color="k", lw=0.8, ls="-.")
    axes[0].set_ylabel("mean speed [m/s] (dotted: planner, band ±10 %)")
    axes[1].set_ylabel("measured / planned speed")
    axes[2].set_ylabel("max |φ| [°], energy RMS error [%]")
    for ax in axes:
        ax.set_xlabel("E^d [J]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[1].legend(fontsize=8)
    axes[2].legend(fontsize=7)
    title = (f"preset={data.get('preset')}, {data.get('duration_s', 0):g} s runs from rest; speed over "
             "t ≥ max(2 s, E^d reached)")
    return save_figure(fig, path, title)


if __name__ == "__main__":  # pragma: no cover - a command-line helper
    src, dst = Path(sys.argv[1]), Path(sys.argv[2])
    d = json.loads(src.read_text())
    plot_speed_sweep(d.get("speed_sweep", d), dst)
    print(dst)
