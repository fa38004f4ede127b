"""Figure of a spring design (:mod:`wbc_modes.design.search`, paper §III): speed maps and constraint margins.

Left: the gait's speed against its energy (Fig. 7's map) for the design and for the reference springs (the
description's, Table I for the paper's robot), with the requested speed band and each one's operating
energies.  Right: every constraint's normalised margin (>= 0: satisfied) as bars, design next to reference.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from ._save import save_figure

if TYPE_CHECKING:  # pragma: no cover
    from wbc_modes.design import DesignEvaluation, SpringDesign

__all__ = ["plot_design"]

#: Bars are clipped to this range (pass/fail constraints report 1; an unstable design can be far below -1).
MARGIN_RANGE = (-1.0, 1.5)


def _label(ev: DesignEvaluation, name: str) -> str:
    return f"{name}: k_α={ev.k_alpha:.3g} N m/rad, k_r={ev.k_r:.4g} N/m, r0={ev.r0:.3g} m (score {ev.score:.3f})"


def plot_design(result: SpringDesign, path: str | os.PathLike[str]) -> Path:
    """Write the design figure to ``path`` (PNG) and return it.

    Args:
        result: A :class:`~wbc_modes.design.search.SpringDesign` (``design_springs(...)``).
        path: Output file; its folder is created.

    Raises:
        OSError: the file cannot be written.
    """
    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    evs = [(result.evaluation, "design", "C0")]
    if result.reference is not None:
        evs.append((result.reference, "reference", "C1"))
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 5.2), gridspec_kw={"width_ratios": [1.1, 1.0]})
    v_min, v_max = result.request["v_min"], result.request["v_max"]
    ax.axhspan(v_min, v_max, color="0.9", label=f"requested {v_min:g}-{v_max:g} m/s")
    for ev, name, col in evs:
        if ev.speed_map is None:
            continue
        ax.plot(ev.speed_map.energies, ev.speed_map.speeds, "-o", ms=3, color=col, label=_label(ev, name))
        if ev.operating_energies is not None:
            for e in ev.operating_energies:
                ax.axvline(e, color=col, ls=":", lw=1)
    ax.set_xlabel("energy E^d [J]")
    ax.set_ylabel("average speed [m/s]")
    ax.set_title(f"speed map (μ = {result.request['mu']:g}); dotted: operating energies")
    ax.set_ylim(0.0, 1.6 * v_max)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)

    names = [c.name for c in result.evaluation.constraints]
    for ev, _, _ in evs[1:]:
        names += [c.name for c in ev.constraints if c.name not in names]
    y = np.arange(len(names))
    h = 0.8 / len(evs)
    for k, (ev, name, col) in enumerate(evs):
        m = ev.margins()
        vals = np.array([m.get(n, np.nan) for n in names])
        bx.barh(y + (k - 0.5 * (len(evs) - 1)) * h, np.clip(vals, *MARGIN_RANGE), height=h, color=col, label=name)
    bx.axvline(0.0, color="k", lw=1)
    bx.set_yticks(y, names, fontsize=8)
    bx.invert_yaxis()
    bx.set_xlim(*MARGIN_RANGE)
    bx.set_xlabel("normalised margin (>= 0: satisfied; clipped)")
    bx.set_title(f"constraints (binding: {result.evaluation.binding.name})")
    bx.legend(fontsize=8)
    bx.grid(alpha=0.3, axis="x")
    return save_figure(fig, path, f"spring design for {result.request['v_min']:g}-{result.request['v_max']:g} m/s")
