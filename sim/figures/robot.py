"""Figures 10, 11, 13, 14 of the paper from a full-robot run in PyBullet (Agg backend, PNGs).

* Fig. 10 — trunk pose and velocity while trotting (x, z, φ and their rates);
* Fig. 11 — mechanical energy against E^d;
* Fig. 13 — stance-leg motor torques (the mode controller's input through the QP) against the spring torques;
* Fig. 14 — ground reaction forces of the two diagonal pairs (black FL + HR, grey FR + HL).

The run is a speed change (10 J → 14 J half-way, as the paper's 0.5 → 1.1 m/s), 12 s by default.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["make_figures", "plot_run", "run_for_figures"]


def run_for_figures(duration: float = 12.0, scenario: str = "speed-change", energy: float = 10.0) -> Any:
    """Run the scenario and return it (its per-tick logs are the figures' data)."""
    from sim.scenarios import ScenarioConfig, make_scenario

    sc = make_scenario(ScenarioConfig(scenario, energy=energy, duration=duration))
    while sc.step():
        pass
    return sc


def _stance_shading(ax: Any, t: np.ndarray, stance: np.ndarray) -> None:
    """Grey bands where no leg is in stance (flight)."""
    fl = stance == 0
    if not np.any(fl):
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[0], fl.astype(int), [0]])))
    for a, b in zip(edges[0::2], edges[1::2]):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color="0.92", lw=0)


def plot_run(sc: Any, outdir: str | Path) -> list[Path]:
    """Write Figs 10, 11, 13, 14 of a finished :class:`sim.scenarios.robot.RobotScenario` run to ``outdir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    n = sc._k
    t = sc.log_t[:n]
    xb, vb = sc.log_xb[:n], sc.log_vb[:n]
    stance = sc.log_stance[:n]
    paths: list[Path] = []

    # ---- Fig. 10: trunk pose and velocity
    fig, axs = plt.subplots(3, 2, figsize=(10, 7), sharex=True)
    labels = [("x [m]", "ẋ [m/s]"), ("z [m]", "ż [m/s]"), ("φ [deg]", "φ̇ [deg/s]")]
    for i in range(3):
        scale = np.degrees(1.0) if i == 2 else 1.0
        axs[i, 0].plot(t, xb[:, i] * scale, "k", lw=0.8)
        axs[i, 1].plot(t, vb[:, i] * scale, "k", lw=0.8)
        axs[i, 0].set_ylabel(labels[i][0])
        axs[i, 1].set_ylabel(labels[i][1])
    axs[2, 0].axhline(1.5, color="r", lw=0.6, ls="--")
    axs[2, 0].axhline(-1.5, color="r", lw=0.6, ls="--")
    axs[2, 0].set_xlabel("t [s]")
    axs[2, 1].set_xlabel("t [s]")
    s = sc.summary()
    fig.suptitle(f"Fig. 10 — trunk pose and velocity ({sc.name}, max |φ| after 2 s = "
                 f"{s.get('max_abs_pitch_deg', float('nan')):.2f}°)")
    fig.tight_layout()
    p = out / "fig10_trunk.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    paths.append(p)

    # ---- Fig. 11: energy
    fig, ax = plt.subplots(figsize=(9, 3.5))
    _stance_shading(ax, t, stance)
    ax.plot(t, sc.log_E[:n], "k", lw=0.8, label="E (eq. 18)")
    ax.plot(t, sc.log_Ed[:n], "r--", lw=1.0, label="E^d")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("energy [J]")
    ax.legend(loc="lower right")
    ax.set_title(f"Fig. 11 — mechanical energy (RMS error after 2 s: {100 * s.get('energy_rms_error_rel', np.nan):.1f} %;"
                 " grey: flight)")
    fig.tight_layout()
    p = out / "fig11_energy.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    paths.append(p)

    # ---- Fig. 13: stance motor torques vs spring torques (one stance pair at a time)
    joints = sc.desc.joint_names
    mask = sc.log_stance_mask[:n]
    tm = np.where(mask, sc.log_tau_m[:n], np.nan)
    tk = np.where(mask, sc.log_tau_k[:n], np.nan)
    t0 = max(t[-1] - 1.5, 0.0)
    sel = t >= t0
    fig, axs = plt.subplots(4, 2, figsize=(10, 8), sharex=True)
    for j in range(8):
        ax = axs[j // 2, j % 2]
        ax.plot(t[sel], tk[sel, j], color="0.6", lw=1.2, label="spring")
        ax.plot(t[sel], tm[sel, j], "k", lw=0.8, label="motor (QP)")
        ax.set_ylabel(f"{joints[j]} [N m]", fontsize=8)
    axs[0, 0].legend(fontsize=8)
    axs[3, 0].set_xlabel("t [s]")
    axs[3, 1].set_xlabel("t [s]")
    fig.suptitle(f"Fig. 13 — stance torques: motors vs springs (RMS ratio spring/motor = "
                 f"{s.get('spring_to_motor_torque_rms', float('nan')):.1f})")
    fig.tight_layout()
    p = out / "fig13_torques.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    paths.append(p)

    # ---- Fig. 14: ground reaction forces of the two diagonal pairs
    legs = list(sc.desc.leg_names)
    ff = sc.log_ff[:n]
    fig, axs = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    colors = {}
    for k, pair in enumerate(sc.desc.diagonal_pairs):
        for leg in pair:
            colors[leg] = "k" if k == 0 else "0.6"
    for leg in legs:
        i = legs.index(leg)
        axs[0].plot(t[sel], ff[sel, i, 1], color=colors[leg], lw=0.8)
        axs[1].plot(t[sel], ff[sel, i, 0], color=colors[leg], lw=0.8)
    axs[0].set_ylabel("F_z [N]")
    axs[1].set_ylabel("F_x [N]")
    axs[1].set_xlabel("t [s]")
    p0, p1 = sc.desc.diagonal_pairs
    fig.suptitle(f"Fig. 14 — ground reaction forces (black {'+'.join(p0)}, grey {'+'.join(p1)})")
    fig.tight_layout()
    p = out / "fig14_grf.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    paths.append(p)
    return paths


def make_figures(outdir: str | Path, duration: float = 12.0) -> list[Path]:
    """Run the 10 → 14 J speed change on the full robot and write Figs 10, 11, 13, 14 to ``outdir``."""
    return plot_run(run_for_figures(duration), outdir)
