"""Recovery after a push (pure functions on logged signals, unit-tested on synthetic data).

A run has *recovered* from a push at the first time t_r ≥ t_push from which, for ``hold`` seconds,

* |⟨E − E^d⟩| ≤ ``energy_tol`` E^d and
* √⟨φ²⟩ ≤ ``pitch_tol_deg``,

with ⟨·⟩ the mean over the trailing window [max(t − ``window``, t_push), t] (post-push samples only).  The
window takes out the oscillation within a stride (the nominal pronk's |E − E^d| reaches 3 % within a
stance, its |φ| 1.6°); the thresholds are those of the issue (2 % of E^d, 1.5°).

The sweep report (:func:`write_report`: markdown tables and success heat maps of :mod:`sim.sweep` rows) is
here too.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from wbc_modes.errors import ParameterError

__all__ = ["ENERGY_TOL", "HOLD", "PITCH_TOL_DEG", "WINDOW", "heatmap", "markdown", "recovery_time", "recovery_times",
           "write_report"]

ENERGY_TOL = 0.02  # fraction of E^d
PITCH_TOL_DEG = 1.5  # [deg]
WINDOW = 0.3  # [s] about one stride
HOLD = 1.0  # [s]


def recovery_time(t: ArrayLike, E: ArrayLike, E_d: ArrayLike, pitch: ArrayLike, t_push: float,
                  t_end: float | None = None, *, energy_tol: float = ENERGY_TOL,
                  pitch_tol_deg: float = PITCH_TOL_DEG, window: float = WINDOW, hold: float = HOLD) -> float | None:
    """Time [s] from ``t_push`` until the run is back within the tolerances for ``hold`` s (module docstring).

    Args:
        t: Sample times [s] (increasing). E, E_d: Energy and its target [J]. pitch: φ [rad].
        t_push: Time of the push [s]. t_end: Last time considered [s] (default: the last sample; e.g. the
            next push).
        energy_tol: Relative energy tolerance. pitch_tol_deg: Pitch tolerance [deg].
        window: Averaging window [s]. hold: How long the tolerances must hold [s].

    Returns:
        t_r − t_push [s], or None if the tolerances are not met for ``hold`` s before ``t_end``.

    Raises:
        ParameterError: Arrays of different lengths, or non-positive tolerances / window / hold.
    """
    tt, e, ed, ph = (np.asarray(a, dtype=float) for a in (t, E, E_d, pitch))
    if not (tt.shape == e.shape == ed.shape == ph.shape) or tt.ndim != 1:
        raise ParameterError(f"t, E, E_d, pitch must be 1-D of one length, got {tt.shape}, {e.shape}, "
                             f"{ed.shape}, {ph.shape}")
    for name, v in (("energy_tol", energy_tol), ("pitch_tol_deg", pitch_tol_deg), ("window", window),
                    ("hold", hold)):
        if not (math.isfinite(v) and v > 0):
            raise ParameterError(f"{name} must be > 0, got {v!r}")
    end = tt[-1] if t_end is None else float(t_end)
    sel = np.nonzero((tt >= t_push) & (tt <= end))[0]
    if sel.size == 0:
        return None
    tt, e, ed, ph = tt[sel], e[sel], ed[sel], ph[sel]
    rel = np.where(ed > 0, (e - ed) / np.where(ed > 0, ed, 1.0), np.inf)
    rel = np.where(np.isfinite(rel), rel, 1e9)
    ph2 = np.where(np.isfinite(ph), ph**2, 1e9)
    c_e = np.concatenate([[0.0], np.cumsum(rel)])
    c_p = np.concatenate([[0.0], np.cumsum(ph2)])
    k = np.arange(tt.size)
    s = np.searchsorted(tt, tt - window, side="left")
    n = k + 1 - s
    mean_e = (c_e[k + 1] - c_e[s]) / n
    rms_p = np.sqrt(np.maximum((c_p[k + 1] - c_p[s]) / n, 0.0))
    ok = (np.abs(mean_e) <= energy_tol) & (rms_p <= math.radians(pitch_tol_deg))
    # next_bad[k]: the first index >= k that is not ok (size if none)
    bad = np.where(~ok, k, tt.size)
    next_bad = np.minimum.accumulate(bad[::-1])[::-1]
    t_next = np.where(next_bad < tt.size, tt[np.minimum(next_bad, tt.size - 1)], np.inf)
    good = ok & (np.minimum(t_next, end) - tt >= hold - 1e-9) & (end - tt >= hold - 1e-9)
    idx = np.nonzero(good)[0]
    return float(tt[idx[0]] - t_push) if idx.size else None


def recovery_times(t: ArrayLike, E: ArrayLike, E_d: ArrayLike, pitch: ArrayLike, push_times: Sequence[float],
                   **kw: float) -> list[float | None]:
    """:func:`recovery_time` of each push, each one looked at until the next push (or the end)."""
    pts = sorted(float(p) for p in push_times)
    return [recovery_time(t, E, E_d, pitch, p, pts[i + 1] if i + 1 < len(pts) else None, **kw)
            for i, p in enumerate(pts)]


# ---------------------------------------------------------------------------------------------- sweep report
def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, dict):
        return ", ".join(f"{k}={_fmt(x)}" for k, x in v.items())
    return str(v)


def _groups(rows: Sequence[Mapping[str, Any]], cond: Mapping[str, Any]) -> list[tuple[tuple, list]]:
    """Rows of one condition grouped by (scenario, energy, axis values...) over the seeds, in grid order."""
    out: dict[tuple, list] = {}
    names = list(cond["axes"])
    for r in rows:
        if r.get("condition") != cond["name"]:
            continue
        key = (r["scenario"], r["energy"], *(json.dumps((r.get("axes") or {}).get(n)) for n in names))
        out.setdefault(key, []).append(r)
    return list(out.items())


#: The note of a run that did not fall but never landed in stance (it counts as a success: success = no fall).
NO_GAIT = "no fall, but no touch-down in the run (no gait)"


def _stats(rs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    n = len(rs)
    ok = sum(bool(r.get("success")) for r in rs)
    rec = [r["recovery_time_s"] for r in rs if r.get("recovery_time_s") is not None]
    pushed = [r for r in rs if r.get("success") and r.get("pushes")]
    reasons: dict[str, int] = {}
    for r in rs:
        if not r.get("success"):
            why = r.get("fall_reason") or r.get("error") or r.get("status")
            t = r.get("fall_time_s")
            key = f"{why}{f' (t = {t:.2f} s)' if isinstance(t, (int, float)) and len(rs) == 1 else ''}"
            reasons[key] = reasons.get(key, 0) + 1
        elif r.get("strides") == 0:  # a success by the bar's definition (no fall), but no gait either
            reasons[NO_GAIT] = reasons.get(NO_GAIT, 0) + 1
    return {"n": n, "ok": ok, "rate": ok / n if n else float("nan"), "rec": rec, "n_pushed": len(pushed),
            "errors": sum(r.get("status") == "error" for r in rs), "reasons": reasons}


def _extremes(cond: Mapping[str, Any], groups: list[tuple[tuple, list]], bar: float) -> list[str]:
    """Per scenario / energy and numeric axis: the values at which the bar holds in every cell (the other axes
    at any of their values) and those at which some cell misses it."""
    names = list(cond["axes"])
    lines = []
    by_se: dict[tuple, list] = {}
    for key, rs in groups:
        by_se.setdefault(key[:2], []).append((key, rs))
    for (scen, energy), items in by_se.items():
        parts = []
        for i, n in enumerate(names):
            vals = sorted({json.loads(k[2 + i]) for k, _ in items if isinstance(json.loads(k[2 + i]), (int, float))})
            if len(vals) < 2:
                continue
            # held: every cell at this value (whatever the other axes) meets the bar, as the verdict is per cell
            held = [v for v in vals if all(_stats(rs)["rate"] >= bar for k, rs in items if json.loads(k[2 + i]) == v)]
            failed = [v for v in vals if v not in held]
            parts.append(f"`{n}` held at {', '.join(_fmt(float(v)) for v in held) or 'none'}; "
                         f"missed at {', '.join(_fmt(float(v)) for v in failed) or 'none'}")
        if parts:
            lines.append(f"- {scen}{f' {energy:g} J' if energy is not None else ''}: " + "; ".join(parts))
    return lines


def heatmap_dims(cond: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> list[str] | None:
    """The dimensions of a condition's heat map (its ``heatmap``, else its varying axes / energy), ``None`` if it
    has no rows or varies along no dimension."""
    if not any(r.get("condition") == cond["name"] for r in rows):
        return None
    dims = list(cond.get("heatmap") or [n for n in cond["axes"] if len(cond["axes"][n]) > 1][:2])
    if len(dims) < 2 and len(cond["energies"]) > 1:
        dims = [*dims, "energy"]
    return dims or None


def heatmap(cond: Mapping[str, Any], rows: Sequence[Mapping[str, Any]], path: Path) -> Path | None:
    """Success rate over two dimensions of a condition (its ``heatmap``, else its varying axes / energy),
    one panel per scenario; ``None`` if the condition varies along fewer than one dimension."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rs = [r for r in rows if r.get("condition") == cond["name"]]
    dims = heatmap_dims(cond, rows)
    if dims is None:
        return None
    if len(dims) == 1:
        dims = [dims[0], "energy"]

    def val(r: Mapping[str, Any], d: str) -> Any:
        return r["energy"] if d == "energy" else (r.get("axes") or {}).get(d)

    xs = cond["energies"] if dims[0] == "energy" else cond["axes"][dims[0]]
    ys = cond["energies"] if dims[1] == "energy" else cond["axes"][dims[1]]
    scen = list(cond["scenarios"])
    fig, axs = plt.subplots(1, len(scen), figsize=(1.2 + 0.9 * len(xs) * len(scen), 1.2 + 0.6 * len(ys)),
                            squeeze=False)
    for ax, sc in zip(axs[0], scen):
        grid = np.full((len(ys), len(xs)), np.nan)
        for i, y in enumerate(ys):
            for j, x in enumerate(xs):
                sel = [r for r in rs if r["scenario"] == sc and val(r, dims[0]) == x and val(r, dims[1]) == y]
                if sel:
                    grid[i, j] = 100.0 * _stats(sel)["rate"]  # [%]
        im = ax.imshow(grid, vmin=0, vmax=100, cmap="RdYlGn", origin="lower", aspect="auto")
        for i in range(len(ys)):
            for j in range(len(xs)):
                if np.isfinite(grid[i, j]):
                    ax.text(j, i, f"{grid[i, j]:.0f}", ha="center", va="center", fontsize=8)
        ax.set_xticks(range(len(xs)), [_fmt(x) for x in xs], fontsize=7)
        ax.set_yticks(range(len(ys)), [_fmt(y) for y in ys], fontsize=7)
        ax.set_xlabel(dims[0])
        ax.set_ylabel(dims[1])
        ax.set_title(f"{sc}: success [%]", fontsize=9)
    fig.colorbar(im, ax=axs[0].tolist(), shrink=0.8, label="success [%]")
    fig.suptitle(str(cond.get("label", cond["name"])), fontsize=10, y=1.06)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def provenance_line(rows: Sequence[Mapping[str, Any]]) -> str:
    """Which code made the rows: their commits by count (``commit`` of each row, from the run's provenance),
    and how many rows were made before the rows recorded one."""
    counts: dict[str, int] = {}
    for r in rows:
        c = r.get("commit") or "not recorded"
        counts[c] = counts.get(c, 0) + 1
    parts = ", ".join(f"`{c}` ({n})" if c != "not recorded" else f"not recorded ({n}: rows older than the "
                      "provenance stamp)" for c, n in sorted(counts.items(), key=lambda kv: -kv[1]))
    return f"Rows made at commit: {parts or '-'}."


_LINK = re.compile(r"(\]\()([^()\s#]+)((?:#[^()\s]*)?\))")


def relinked(text: str, source_dir: Path, target_dir: Path) -> str:
    """``text`` (markdown written in ``source_dir``) with its relative links made relative to ``target_dir``.

    The notes a spec names are written next to the spec; the reports that embed them are written elsewhere
    (``outdir/sweep.md``, the ``--report`` path), where the notes' own relative links would point nowhere.
    Absolute links and URLs (``scheme:``) are kept.
    """
    def fix(m: re.Match[str]) -> str:
        link = m.group(2)
        if ":" in link or link.startswith("/"):
            return m.group(0)
        new = os.path.relpath(os.path.normpath(source_dir / link), target_dir)
        return f"{m.group(1)}{Path(new).as_posix()}{m.group(3)}"

    return _LINK.sub(fix, text)


def _scope(c: Mapping[str, Any]) -> str:
    """What a condition runs: its scenarios at their energies, a ``commands`` run on its timeline."""
    gaits = [s for s in c["scenarios"] if s != "commands"]
    parts = [f"{', '.join(gaits)} at {', '.join(_fmt(e) for e in c['energies'])} J"] if gaits else []
    if "commands" in c["scenarios"]:
        parts.append(f"commands on the timeline `{Path(str(c.get('timeline'))).name}`")
    return "; ".join(parts)


def markdown(spec: Mapping[str, Any], rows: Sequence[Mapping[str, Any]], figures: Mapping[str, str],
             at: Path | None = None) -> str:
    """The report: the grid, per condition its bar verdict, the extremes survived and a table per group.

    Args:
        spec: The sweep spec (its ``notes``, a markdown file, are appended).
        rows: The sweep's rows.
        figures: Condition name -> figure path relative to the report.
        at: The folder the report is written to: the notes' relative links are rewritten for it (default:
            kept as written).
    """
    n_ok = sum(bool(r.get("success")) for r in rows)
    lines = [f"# {spec.get('name', 'sweep')}", ""]
    if spec.get("description"):
        lines += [str(spec["description"]).strip(), ""]
    lines += [(f"{len(rows)} runs, {n_ok} without a fall ({100 * n_ok / max(len(rows), 1):.0f} %), "
               f"{sum(r.get('status') == 'error' for r in rows)} errors.  Success = no fall in the run's duration; "
               "recovery time: from the push until |⟨E − E^d⟩| ≤ 2 % E^d and RMS φ ≤ 1.5° hold for 1 s "
               f"(windows of {WINDOW:g} s, `sim/robustness.py`)."), "",
              provenance_line(rows), "",
              "| condition | runs (within the bar) | success | bar | verdict |", "|---|---|---|---|---|"]
    for c in spec["conditions"]:
        st = _stats([r for r in rows if r.get("condition") == c["name"]])
        bv = c.get("bar_values")
        cells = [rs for key, rs in _groups(rows, c) if bv is None or json.loads(key[2]) in bv]
        st = _stats([r for rs in cells for r in rs]) if bv is not None else st
        worst = min((_stats(rs)["rate"] for rs in cells), default=float("nan"))
        bar = c.get("bar")
        verdict = "" if bar is None else ("**met**" if worst >= bar else
                                          f"**missed** (worst cell {100 * worst:.0f} % < {100 * bar:.0f} %; "
                                          f"all cells {100 * st['rate']:.0f} %)")
        scope = "" if bv is None else f" at {', '.join(_fmt(v) for v in bv)}"
        lines.append(f"| {c.get('label', c['name'])} | {st['n']} | {100 * st['rate']:.0f} % | "
                     f"{'' if bar is None else f'{100 * bar:.0f} % per cell{scope}'} | {verdict} |")
    lines.append("")
    for c in spec["conditions"]:
        groups = _groups(rows, c)
        lines += [f"## {c.get('label', c['name'])}", "",
                  (f"`{c['name']}`: {_scope(c)}, "
                   f"{c['duration']:g} s, seeds {c['seeds']}; fixed {_fmt(c['fixed']) or '-'}; "
                   f"axes {', '.join(f'`{k}` ∈ {v}' for k, v in c['axes'].items()) or '-'}."), ""]
        if c["name"] in figures:
            lines += [f"![{c['name']}]({figures[c['name']]})", ""]
        ext = _extremes(c, groups, c.get("bar") if c.get("bar") is not None else 1.0)
        if ext:
            lines += ["Values at which the bar holds (per cell):", "", *ext, ""]
        names = list(c["axes"])
        lines += ["| scenario | E [J] | " + " | ".join(names) + " | runs | success | recovery [s] median / max "
                  "| falls / errors |", "|---" * (len(names) + 6) + "|"]
        for key, rs in groups:
            s = _stats(rs)
            rec = (f"{np.median(s['rec']):.2f} / {max(s['rec']):.2f} ({len(s['rec'])}/{s['n_pushed']})"
                   if s["rec"] else ("never" if s["n_pushed"] else "-"))
            why = "; ".join(f"{k} ×{v}" if v > 1 else k for k, v in s["reasons"].items()) or "-"
            e = f"{key[1]:g}" if key[1] is not None else "timeline"  # a commands run: the timeline's speeds
            lines.append(f"| {key[0]} | {e} | " + " | ".join(_fmt(json.loads(k)) for k in key[2:]) +
                         f" | {s['n']} | {100 * s['rate']:.0f} % | {rec} | {why} |")
        lines.append("")
    notes = spec.get("notes")
    if notes and Path(notes).exists():
        text = Path(notes).read_text().strip()
        if at is not None:
            text = relinked(text, Path(notes).resolve().parent, Path(at).resolve())
        lines += [text, ""]
    return "\n".join(lines)


def report_texts(spec: Mapping[str, Any], rows: Sequence[Mapping[str, Any]], outdir: Path,
                 report: Path | None = None) -> dict[Path, str]:
    """The markdown files :func:`write_report` writes, by path: ``outdir/sweep.md`` and ``report`` if given (its
    figure links relative to it).  Pure: a committed report can be re-rendered from its JSON and compared."""
    names = {c["name"]: f"{c['name']}.png" for c in spec["conditions"] if heatmap_dims(c, rows) is not None}
    out = {outdir / "sweep.md": markdown(spec, rows, names, at=outdir) + "\n"}
    if report is not None:
        rel = {k: Path(os.path.relpath(outdir / v, report.parent)).as_posix() for k, v in names.items()}
        out[report] = markdown(spec, rows, rel, at=report.parent) + "\n"
    return out


def write_report(spec: Mapping[str, Any], rows: Sequence[Mapping[str, Any]], outdir: Path,
                 report: Path | None = None) -> dict[str, Any]:
    """Heat maps ``outdir/<condition>.png`` and the markdown ``outdir/sweep.md`` (and ``report`` if given,
    with figure paths relative to it): :func:`report_texts`."""
    figs: dict[str, Path] = {}
    for c in spec["conditions"]:
        p = heatmap(c, rows, outdir / f"{c['name']}.png")
        if p is not None:
            figs[c["name"]] = p
    texts = report_texts(spec, rows, outdir, report)
    for path, text in texts.items():
        path.write_text(text)
    out: dict[str, Any] = {"markdown": outdir / "sweep.md", "figures": list(figs.values())}
    if report is not None:
        out["report"] = report
    return out
