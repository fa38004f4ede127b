"""Figures 6, 7 and 8 of the paper: touch-down states and attack configuration vs energy, gait speed vs
energy, and the closed-loop reduced-model simulation (matplotlib PNGs, Agg backend).

Run alone with ``python -m sim.figures.planning [OUTDIR]`` (default ``logs``); ``wbc-modes figures`` calls
:func:`make_figures` with the other figure modules.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

__all__ = ["fig6_touchdown", "fig7_speed", "fig8_simulation", "make_figures", "run_fig8"]


def _planner(mu: float = 1.0) -> Any:
    from wbc_modes.gaits import paper_library

    return paper_library(mu).planner("trot")


def fig6_touchdown(planner: Any, path: Path) -> Path:
    """Fig. 6: touch-down x_TD, z_TD (exact and polynomial, eq. 15) and the attack angle / leg length."""
    fit = planner.fit(direction=1)
    E = fit.energies
    Ef = np.linspace(E[0], E[-1], 300)
    fig, axs = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    ax = axs[0, 0]
    ax.plot(E, fit.x_td * 100, "k.", ms=4, label="exact (eq. 15)")
    ax.plot(Ef, fit.x_poly(Ef) * 100, "C0", lw=1.2, label=f"poly deg {fit.degree}, max err {fit.max_error_x * 1e3:.2g} mm")
    ax.set_ylabel(r"$x_{TD}$ [cm]")
    ax.legend(fontsize=7)
    ax = axs[0, 1]
    ax.plot(E, fit.z_td * 100, "k.", ms=4, label="exact (eq. 15)")
    ax.plot(Ef, fit.z_poly(Ef) * 100, "C0", lw=1.2, label=f"poly deg {fit.degree}, max err {fit.max_error_z * 1e3:.2g} mm")
    ax.set_ylabel(r"$z_{TD}$ [cm]")
    ax.legend(fontsize=7)
    ax = axs[1, 0]
    ax.plot(E, np.degrees(fit.alpha_atk), "C1.-", ms=3)
    ax.set_ylabel(r"$\alpha_{atk}$ [deg]")
    ax.set_xlabel(r"$E^d$ [J]")
    ax = axs[1, 1]
    ax.plot(E, fit.r_atk * 100, "C1.-", ms=3)
    ax.set_ylabel(r"$r_{atk}$ [cm]")
    ax.set_xlabel(r"$E^d$ [J]")
    lo = planner.gait_energy_range[0]
    for a in axs.ravel():
        a.grid(alpha=0.3)
        a.axvline(lo, color="0.6", ls=":", lw=1)
    fig.suptitle(
        f"Fig. 6 — touch-down state and attack configuration, direction +1, μ = {planner.mu:g} "
        f"(no flight phase below {lo:.2f} J)",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def fig7_speed(planner: Any, path: Path) -> Path:
    """Fig. 7: average forward speed of the planned gait vs energy."""
    fit = planner.fit(direction=1)
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    ax.plot(fit.energies, fit.speed, "k.-", ms=4, lw=1)
    for e in (10.0, 14.0):
        v = planner.speed(e)
        ax.plot([e], [v], "o", color="C3")
        ax.annotate(f"{e:g} J: {v:.2f} m/s", (e, v), textcoords="offset points", xytext=(6, -12), fontsize=8)
    ax.set_xlabel(r"$E^d$ [J]")
    ax.set_ylabel("average forward speed [m/s]")
    ax.set_title("Fig. 7 — gait speed vs energy (planned, reduced model)", fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def run_fig8(duration: float = 6.0, energy: float = 14.0) -> Any:
    """Run the Fig. 8 scenario (returns the :class:`~sim.scenarios.reduced.ReducedScenario` after the run)."""
    from sim.scenarios import ScenarioConfig, make_scenario

    sc = make_scenario(ScenarioConfig("reduced", energy=energy, duration=duration))
    while sc.step():
        pass
    return sc


def _draw_robot(ax: Any, q: np.ndarray, feet: np.ndarray, contact: np.ndarray, a: float, color: str) -> None:
    c, s = math.cos(q[2]), math.sin(q[2])
    hips = np.array([[q[0] - a * c, q[1] - a * s], [q[0] + a * c, q[1] + a * s]])
    ax.plot(hips[:, 0], hips[:, 1], "-", color=color, lw=2.5, solid_capstyle="round")
    for i in range(2):
        ax.plot([hips[i, 0], feet[i, 0]], [hips[i, 1], feet[i, 1]], "-" if contact[i] else ":", color=color, lw=1)


def fig8_simulation(sc: Any, path: Path) -> Path:
    """Fig. 8: CoM path with snapshots, trunk states, energy, and stance inputs u_p vs spring forces f_k."""
    H = sc.sim.history.arrays()
    t, y = H["t"], H["state"]
    a = sc.model.params.a
    e_d = H["energy_target"]
    stance = H["phase"] == "stance"
    fig = plt.figure(figsize=(11, 8))
    gs = fig.add_gridspec(4, 2, height_ratios=[1.1, 1, 1, 1])
    ax = fig.add_subplot(gs[0, :])
    tds = sc.sim.touchdowns
    t_show = tds[min(7, len(tds) - 1)].t if tds else t[-1]  # the transient and a few converged strides
    show = t <= t_show + 1e-9
    ax.plot(y[show, 0], y[show, 1], "k", lw=0.8, label="CoM")
    ax.axhline(0.0, color="0.5", lw=0.8)
    snaps = np.linspace(0, int(np.count_nonzero(show)) - 1, 16).round().astype(int)
    for k, i in enumerate(snaps):
        _draw_robot(ax, y[i, :3], H["feet"][i], H["contact"][i], a, plt.cm.viridis(k / len(snaps)))
    shown = [td for td in tds if td.t <= t_show + 1e-9]
    ax.plot([td.x_b[0] for td in shown], [td.x_b[1] for td in shown], "rv", ms=4, label="touch-downs")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.legend(fontsize=7, loc="upper right")
    summ = sc.summary()
    speed = "n/a (run too short)" if summ["mean_speed"] is None else f"{summ['mean_speed']:.3f} m/s"
    ax.set_title(
        f"Fig. 8 — reduced model, E^d = {summ['energy_target']:g} J, start z = 0.15 m, φ = 0.2 rad, ẋ = 1 m/s: "
        f"{summ['strides']} strides, speed after the transient {speed} (planned {summ['planned_speed']:.3f} m/s)",
        fontsize=9,
    )

    def shade(axis: Any) -> None:
        edges = np.diff(stance.astype(int))
        starts, ends = t[1:][edges == 1], t[1:][edges == -1]
        if stance[0]:
            starts = np.r_[t[0], starts]
        if stance[-1]:
            ends = np.r_[ends, t[-1]]
        for s0, s1 in zip(starts, ends):
            axis.axvspan(s0, s1, color="0.92", lw=0)

    ax = fig.add_subplot(gs[1, 0])
    shade(ax)
    ax.plot(t, y[:, 1], label="z [m]")
    ax.plot(t, y[:, 2], label="φ [rad]")
    ax.set_ylabel("trunk")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(gs[1, 1])
    shade(ax)
    ax.plot(t, y[:, 3], label="ẋ [m/s]")
    ax.plot(t, y[:, 4], label="ż [m/s]")
    ax.plot(t, y[:, 5], label="φ̇ [rad/s]")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(gs[2, 0])
    shade(ax)
    ax.plot(t, H["energy"], "k", lw=1, label="E")
    ax.plot(t, e_d, "r--", lw=1, label="E^d")
    ax.set_ylabel("energy [J]")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(gs[2, 1])
    m = sc.sim.stride_metrics()
    ax.semilogy([s["t"] for s in m], [max(s["energy_error_rel"], 1e-9) for s in m], "o-", ms=3, label="|E−E^d|/E^d at TD")
    ax.semilogy([s["t"] for s in m], [max(abs(s["pitch"]), 1e-12) for s in m], "s-", ms=3, label="|φ| at TD [rad]")
    ax.semilogy([s["t"] for s in m], [s["u_p_to_spring_ratio"] for s in m], "^-", ms=3, label="max ‖u_p‖/‖f_k‖ in stance")
    ax.axhline(0.01, color="0.5", ls=":", lw=0.8)
    ax.axhline(0.05, color="0.5", ls="--", lw=0.8)
    ax.legend(fontsize=7)
    ax.set_ylabel("per stride")
    up = np.where(stance[:, None], H["u_p"], np.nan)
    fk = np.where(stance[:, None], H["f_k"], np.nan)
    for col, (j, name, unit) in enumerate([(1, "radial", "N"), (0, "torsional", "N m")]):
        ax = fig.add_subplot(gs[3, col])
        shade(ax)
        ax.plot(t, fk[:, j], "C0", lw=1, label=f"f_k hind ({name})")
        ax.plot(t, fk[:, j + 2], "C0--", lw=1, label=f"f_k front ({name})")
        ax.plot(t, up[:, j], "C3", lw=1, label="u_p hind")
        ax.plot(t, up[:, j + 2], "C3--", lw=1, label="u_p front")
        ax.set_ylabel(f"stance [{unit}]")
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def make_figures(outdir: str | Path = "logs", duration: float = 6.0) -> list[Path]:
    """Write ``fig6_touchdown.png``, ``fig7_speed.png`` and ``fig8_reduced_simulation.png`` to ``outdir``.

    Args:
        outdir: Output folder (created).
        duration: Simulated time of the Fig. 8 run [s] (6 s ≈ 21 strides).
    """
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    planner = _planner()
    paths = [fig6_touchdown(planner, out / "fig6_touchdown.png"), fig7_speed(planner, out / "fig7_speed.png")]
    paths.append(fig8_simulation(run_fig8(duration), out / "fig8_reduced_simulation.png"))
    return paths


if __name__ == "__main__":  # pragma: no cover
    for p in make_figures(sys.argv[1] if len(sys.argv) > 1 else "logs"):
        print(p)
