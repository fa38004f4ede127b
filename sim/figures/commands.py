"""The figure of a ``commands`` run (:mod:`sim.scenarios.commands`): speed against the commanded speed.

``commands_speed.png``, two panels over time:

* the trunk's forward velocity ẋ (thin grey), ẋ averaged over the trailing stride-length window
  (:data:`~sim.scenarios.commands.SETTLE_WINDOW`, black) and the commanded velocity direction · speed (red,
  stepped), on coloured background bands of what runs: the trot, the pronk, or the standing posture (standing,
  the hop that starts a gait and the catch that ends one);
* the controller's state (standing, starting, moving, switching, stopping) as a step line.

``wbc-modes run commands --timeline FILE`` writes it into the run's output folder (``--outdir``, default
``logs/``) beside ``commands.json`` and ``commands.rrd``; :func:`make_figures` runs the short timeline for it.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ._save import save_figure

__all__ = ["BAND_COLORS", "FIGURE_NAME", "bands", "make_figures", "plot_commands"]

FIGURE_NAME = "commands_speed.png"
#: Background colour of what runs: a gait, or the four-footed posture ("stand": standing, the hop, the catch).
BAND_COLORS = {"trot": "#cfe2f3", "pronk": "#fce5cd", "stand": "#e6e6e6"}


def bands(t: np.ndarray, labels: list[str], t_end: float) -> list[tuple[float, float, str]]:
    """The runs of equal ``labels`` as (t_from, t_to, label) [s] (the last one ends at ``t_end``)."""
    out: list[tuple[float, float, str]] = []
    for k, lab in enumerate(labels):
        if out and out[-1][2] == lab:
            continue
        if out:
            out[-1] = (out[-1][0], float(t[k]), out[-1][2])
        out.append((float(t[k]), t_end, lab))
    return out


def plot_commands(sc: Any, outdir: str | os.PathLike[str]) -> list[Path]:
    """Write :data:`FIGURE_NAME` of a :class:`~sim.scenarios.commands.CommandsScenario` run (finished, fallen or
    interrupted: the rows so far) into ``outdir``; returns its path in a list (none if no tick ran)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    from sim.scenarios.commands import SETTLE_WINDOW, STAGES
    from wbc_modes.control.command import STATES

    log = sc.log
    n = len(log)
    if n == 0:
        return []
    t = log["t"]
    xd = log["xdot_b"][:, 0]
    codes = ("", "trot", "pronk")
    labels = [codes[g] if s == STAGES.index("gait") and g else "stand" for s, g in zip(log["stage"], log["gait"])]
    t_end = float(t[-1] + sc.dt)
    fig, (ax, ax_s) = plt.subplots(2, 1, figsize=(11, 5.5), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    for a, b, lab in bands(t, labels, t_end):
        ax.axvspan(a, b, color=BAND_COLORS[lab], lw=0, zorder=0)
    ax.plot(t, xd, color="0.65", lw=0.5, label="ẋ")
    ax.plot(t, sc.trailing_speeds(), "k", lw=1.2, label=f"ẋ over {SETTLE_WINDOW:g} s")
    ax.step(t, log["cmd_velocity"], "r", lw=1.4, where="post", label="commanded")
    ax.axhline(0.0, color="0.3", lw=0.5)
    ax.set_ylabel("velocity along x [m/s]")
    lines = ax.get_legend_handles_labels()[0]
    patches = [Patch(color=c, label=k) for k, c in BAND_COLORS.items() if k in set(labels)]
    ax.legend(handles=lines + patches, loc="upper left", fontsize=8, ncol=2)
    states = list(STATES)
    ax_s.step(t, log["state"], "k", lw=1.0, where="post")
    ax_s.set_yticks(range(len(states)), states, fontsize=7)
    ax_s.set_ylim(-0.5, len(states) - 0.5)
    ax_s.set_xlabel("t [s]")
    ax_s.set_xlim(0.0, t_end)
    s = sc.summary()
    title = (f"{sc.timeline.source}: {s['final_state']} at {s['sim_time']:.1f} s"
             f"{', fell: ' + str(s['fall_reason']) if s['fell'] else ''} (max |φ| = {s['max_abs_pitch_deg']:.2f}°)")
    return [save_figure(fig, Path(outdir) / FIGURE_NAME, title=title)]


def make_figures(outdir: str | os.PathLike[str] = "logs", timeline: str | os.PathLike[str] | None = None
                 ) -> list[Path]:
    """Run ``timeline`` (default: the repository's ``docs/timelines/short.toml``) and write its figure."""
    from sim.scenarios import make_scenario
    from sim.scenarios.commands import commands_config

    if timeline is None:
        timeline = Path(__file__).resolve().parents[2] / "docs" / "timelines" / "short.toml"
    sc = make_scenario(commands_config(timeline))
    while sc.step():
        pass
    return plot_commands(sc, outdir)
