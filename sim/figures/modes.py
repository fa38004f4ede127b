"""Figures 3 and 4 of the paper: the swing eigenmanifold and its trunk CoM paths with the GRF border."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from wbc_modes import Eigenmanifold, ReducedModel  # noqa: E402

__all__ = ["make_figures", "fig3_manifold", "fig4_com_paths", "feasibility_margin", "feasibility_border"]


def feasibility_margin(model: ReducedModel, states: NDArray[np.float64], mu: float = 1.0) -> NDArray[np.float64]:
    """Smallest GRF margin of both feet along a double-support trajectory (footnote 3).

    ``min_i min(F_z,i, μ F_z,i - |F_x,i|)`` with the spring-only forces of eq. (8): ≥ 0 where the
    motion is realisable with free feet (no lift-off, no slip), < 0 where it is not.
    """
    F = model.grf(states[:, :3])
    fz = F[:, [1, 3]]
    fx = F[:, [0, 2]]
    return np.min(np.minimum(fz, mu * fz - np.abs(fx)), axis=1)


def feasibility_border(model: ReducedModel, states: NDArray[np.float64], mu: float = 1.0) -> NDArray[np.float64]:
    """States (k, 6) where the margin of :func:`feasibility_margin` crosses zero, linearly interpolated."""
    g = feasibility_margin(model, states, mu)
    i = np.nonzero(np.sign(g[:-1]) != np.sign(g[1:]))[0]
    t = g[i] / (g[i] - g[i + 1])
    return states[i] + t[:, None] * (states[i + 1] - states[i])


def fig3_manifold(man: Eigenmanifold, path: Path, n_orbits: int = 8) -> Path:
    """Fig. 3: the manifold surface z = X_z(x, ẋ) (polynomial) with constant-energy orbits on it."""
    outer = man.orbits[-1].states
    theta = np.linspace(-np.pi, np.pi, 121)
    rho = np.linspace(0.0, 1.0, 40)
    x_max, v_max = np.abs(outer[:, 0]).max(), np.abs(outer[:, 3]).max()
    # a polar grid in the normalised master plane, clipped to the computed domain by the clamp itself
    TH, R = np.meshgrid(theta, rho)
    xg, vg = R * np.cos(TH) * x_max, R * np.sin(TH) * v_max
    inside = man.in_domain(xg, vg)
    z = man.X(xg, vg)[..., 1]
    z = np.where(inside, z, np.nan)
    fig = plt.figure(figsize=(7.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(xg, vg, z, color="0.8", alpha=0.55, linewidth=0, antialiased=True)
    idx = np.linspace(0, len(man.orbits) - 1, n_orbits).round().astype(int)
    for k in idx:
        o = man.orbits[k]
        ax.plot(o.states[:, 0], o.states[:, 3], o.states[:, 1], "k", lw=1.2)
        ax.text(o.states[0, 0], 0.0, o.states[0, 1], f"{o.energy:.1f} J", fontsize=7)
    ax.set_xlabel("x [m]")
    ax.set_ylabel(r"$\dot x$ [m/s]")
    ax.set_zlabel("z [m]")
    ax.set_title(
        f"Swing eigenmanifold ({man.energy_range[0]:g}–{man.energy_range[1]:g} J): polynomial degree "
        f"{man.settings.degree}, max error {1e3 * man.fit_error['z']:.2f} mm\n"
        f"max |φ| on the orbits {max(o.max_abs('phi') for o in man.orbits):.1e} rad",
        fontsize=9,
    )
    ax.view_init(elev=25, azim=-60)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def fig4_com_paths(man: Eigenmanifold, path: Path, mu: float = 1.0, n_orbits: int = 9) -> Path:
    """Fig. 4: trunk CoM paths of the autonomous orbits, snapshots, and the GRF feasibility border (μ)."""
    model = man.model
    a = model.params.a
    fig, ax = plt.subplots(figsize=(8, 4.8))
    idx = np.linspace(0, len(man.orbits) - 1, n_orbits).round().astype(int)
    cmap = plt.get_cmap("viridis")
    for j, k in enumerate(idx):
        o = man.orbits[k]
        feas = feasibility_margin(model, o.states, mu) >= 0
        c = cmap(j / max(1, n_orbits - 1))
        ax.plot(o.states[:, 0], o.states[:, 1], color=c, lw=0.8, alpha=0.5)
        zs = np.where(feas, o.states[:, 1], np.nan)
        ax.plot(o.states[:, 0], zs, color=c, lw=2.0, label=f"{o.energy:.1f} J")
    # border points over all orbits, one dotted curve per side
    pts = np.concatenate([feasibility_border(model, o.states, mu) for o in man.orbits])
    if len(pts):
        for side in (-1, 1):
            sel = pts[np.sign(pts[:, 0]) == side]
            sel = sel[np.argsort(sel[:, 1])]
            ax.plot(sel[:, 0], sel[:, 1], "k:", lw=1.5)
    # snapshots of the trunk and legs at mid-swing and at the feasibility border (highest energy)
    o = man.orbits[-1]
    snaps = [o.states[len(o.times) // 4, :3]]
    border = feasibility_border(model, o.states, mu)
    if len(border):
        snaps.append(border[np.argmax(border[:, 0]), :3])
    for x, z, phi in snaps:
        hips = np.array([[x - a * np.cos(phi), z - a * np.sin(phi)], [x + a * np.cos(phi), z + a * np.sin(phi)]])
        ax.plot(hips[:, 0], hips[:, 1], "-", color="0.4", lw=3, alpha=0.6)
        for hip, foot in zip(hips, model.default_feet):
            ax.plot([hip[0], foot[0]], [hip[1], foot[1]], "-", color="0.5", lw=1)
    ax.plot(model.default_feet[:, 0], model.default_feet[:, 1], "k^", ms=8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(f"CoM paths of swing orbits; bold: feasible GRF (μ = {mu:g}); dotted: feasibility border", fontsize=9)
    ax.axis("equal")
    ax.legend(fontsize=7, ncol=3, loc="lower center")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def make_figures(outdir: str | Path = "logs", manifold: Eigenmanifold | None = None) -> list[Path]:
    """Write Fig. 3 and Fig. 4 as PNGs into ``outdir`` and return their paths."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    if manifold is None:
        from wbc_modes.gaits import paper_library

        manifold = paper_library()["trot"].manifold
    man = manifold
    return [fig3_manifold(man, out / "fig3_eigenmanifold.png"), fig4_com_paths(man, out / "fig4_com_paths.png")]
