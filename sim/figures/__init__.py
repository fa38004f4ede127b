"""The paper's figures as matplotlib PNGs, collected from the figure modules.

* :mod:`sim.figures.modes` — Figs 3–4 (swing eigenmanifold, trunk trajectories on it).
* :mod:`sim.figures.planning` — Figs 6–8 (touch-down states / attack configuration, speed vs energy,
  reduced-model simulation).
* :mod:`sim.figures.robot` — Figs 10, 11, 13, 14 (full-robot trotting: trunk pose, energy, mode input vs
  springs, ground reaction forces).

Each module exposes ``make_figures(outdir) -> list[Path]``.  :func:`make_all` calls every one of them;
a module that is missing, fails to import, lacks ``make_figures`` or raises is *reported* in
:attr:`FigureReport.problems` (never silently skipped) and the others still run.

Example:
    >>> from sim.figures import make_all
    >>> report = make_all("logs")          # doctest: +SKIP
    >>> report.written, report.problems    # doctest: +SKIP
"""

from __future__ import annotations

import importlib
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["FIGURE_MODULES", "SCENARIO_FIGURES", "FigureReport", "make_all", "make_figures", "scenario_figures"]

#: The figure modules, in the paper's order.
FIGURE_MODULES: tuple[str, ...] = ("sim.figures.modes", "sim.figures.planning", "sim.figures.robot")
#: A scenario's own figures of a finished run, by scenario name: ``"module:function"``, the function
#: ``(scenario, outdir) -> list[Path]`` (``wbc-modes run`` writes them beside the summary).
SCENARIO_FIGURES: dict[str, str] = {"commands": "sim.figures.commands:plot_commands"}


def scenario_figures(name: str):  # type: ignore[no-untyped-def]
    """The figure function of the scenario ``name`` (:data:`SCENARIO_FIGURES`), or ``None`` if it has none."""
    target = SCENARIO_FIGURES.get(name)
    if target is None:
        return None
    module, fn = target.split(":")
    return getattr(importlib.import_module(module), fn)


@dataclass
class FigureReport:
    """What :func:`make_all` did.

    Attributes:
        written: PNG files written, in order.
        problems: Module name -> one-line reason it produced nothing (missing, import error, raised).
        seconds: Module name -> wall-clock time spent [s].
    """

    written: list[Path] = field(default_factory=list)
    problems: dict[str, str] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """``True`` if every module produced its figures."""
        return not self.problems


def _one_line(exc: BaseException) -> str:
    return f"{type(exc).__name__}: " + " ".join(str(exc).split())


def make_all(outdir: str | os.PathLike[str] = "logs", modules: Sequence[str] | None = None) -> FigureReport:
    """Make every paper figure into ``outdir``.

    Args:
        outdir: Output folder (created).
        modules: Figure modules to call (default: all of :data:`FIGURE_MODULES`).

    Returns:
        The :class:`FigureReport`; check :attr:`FigureReport.ok`.

    Raises:
        OSError: ``outdir`` cannot be created.
    """
    os.environ.setdefault("MPLBACKEND", "Agg")
    if modules is None:
        modules = FIGURE_MODULES
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    report = FigureReport()
    for name in modules:
        t0 = time.perf_counter()
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            missing = exc.name or "?"
            why = (
                "not written yet (module missing)" if missing == name else f"cannot import: {_one_line(exc)}"
            )
            report.problems[name] = why
            continue
        except Exception as exc:  # noqa: BLE001 - reported
            report.problems[name] = f"cannot import: {_one_line(exc)}"
            continue
        fn = getattr(mod, "make_figures", None)
        if not callable(fn):
            report.problems[name] = "has no make_figures(outdir) function"
            continue
        try:
            paths = [Path(p) for p in (fn(out) or [])]
        except Exception as exc:  # noqa: BLE001 - reported, the other modules still run
            report.problems[name] = f"make_figures failed: {_one_line(exc)}"
            continue
        finally:
            report.seconds[name] = time.perf_counter() - t0
            try:
                import matplotlib.pyplot as plt

                plt.close("all")
            except Exception:  # noqa: BLE001
                pass
        absent = [str(p) for p in paths if not p.is_file()]
        if absent:
            report.problems[name] = f"make_figures returned files that do not exist: {absent}"
        if not paths:
            report.problems[name] = "make_figures wrote no figure"
        report.written.extend(p for p in paths if p.is_file())
    return report


def make_figures(outdir: str | os.PathLike[str] = "logs") -> list[Path]:
    """All figures (the same signature as the figure modules); problems are raised, not skipped.

    Raises:
        wbc_modes.errors.SimulationError: A figure module is missing or failed (message lists which).
    """
    from wbc_modes.errors import SimulationError

    report = make_all(outdir)
    if report.problems:
        detail = "; ".join(f"{k}: {v}" for k, v in report.problems.items())
        raise SimulationError(f"{len(report.written)} figures written, but {detail}")
    return report.written
