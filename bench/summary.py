"""The benchmark headline: one flat section ``"summary"`` of bench/results.json and the performance guide's table.

Every key comes from a benchmark's own section (written in the same ``make bench`` run, on the machine named in
``machine``); a missing section leaves its keys ``None``.  The performance table of docs/guides/performance.md is
rendered from this section (``python bench/summary.py --page`` rewrites it between its markers; a test checks they
agree).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from results_io import RESULTS, machine, update_results  # noqa: E402

PAGE = HERE.parent / "docs" / "guides" / "performance.md"
MARK = ("<!-- bench:start -->", "<!-- bench:end -->")

#: key -> (section, path in the section, target, unit, what).  Targets are those of the project's speed issue.
KEYS: dict[str, tuple[str, tuple[str, ...], str, str, str]] = {
    "controller_tick_stance_median_us": ("controller", ("controller_tick_stance_median_us",), "≤ 100", "µs",
                                         "controller tick, stance (median)"),
    "controller_tick_flight_median_us": ("controller", ("controller_tick_flight_median_us",), "≤ 40", "µs",
                                         "controller tick, flight (median)"),
    "controller_tick_p99_us": ("controller", ("controller_tick_p99_us",), "≤ 300", "µs", "controller tick p99"),
    "tick_over_cpp_floor": ("controller", ("tick_over_cpp_floor",), "≤ 2.5", "×",
                            "stance tick / the same run's C++ floor (Pinocchio's terms + ProxQP's solve)"),
    "physics_step_median_us": ("closed_loop", ("physics_step_median_us",), "", "µs",
                               "PyBullet step alone (zero torques)"),
    "controller_over_physics": ("closed_loop", ("controller_over_physics",), "", "×",
                                "controller tick / physics step (closed loop)"),
    "spring_torques_us": ("springs", ("spring_torques_us",), "≤ 10", "µs", "plant-side spring torques"),
    "proxqp_over_daqp": ("qp", ("proxqp_over_daqp",), "≤ 1.5", "×",
                         "our QP solve (default: the reduced QP) / DAQP on recorded QPs"),
    "proxqp_full_over_daqp": ("qp", ("proxqp_full_over_daqp",), "", "×",
                              "… the full QP (`QPSettings(reduce=False)`)"),
    "rtf_no_record": ("closed_loop", ("rtf_no_record",), "≥ 6", "×", "real-time factor, 20 s trot 14 J"),
    "rtf_record": ("closed_loop", ("rtf_record",), "≥ 5", "×", "… with a Rerun recording"),
    "recording_cpu_ratio": ("recording", ("min_cpu_rtf_ratio",), "≥ 0.7", "×",
                            "CPU-time RTF with / without a recording, the worst scenario (bench_recording.py)"),
    "wall_over_bare": ("closed_loop", ("wall_over_bare",), "≤ 2", "×", "wall time over a bare PyBullet loop"),
    "reduced_rtf": ("reduced", ("reduced_rtf",), "≥ 50", "×", "reduced hybrid model (Fig. 8), 10 s at 14 J"),
    "eigenmanifold_s": ("modes", ("swing_family_compute_s", "median"), "≤ 2", "s",
                        "swing eigenmanifold (60 orbits, median of 5)"),
    "startup_s": ("closed_loop", ("startup_s",), "≤ 1", "s", "`wbc-modes run trot` start-up, warm cache"),
    "startup_cold_cache_s": ("closed_loop", ("startup_cold_cache_s",), "", "s",
                             "… first run on a fresh machine (empty cache: manifold + plans computed)"),
}


#: Where a section keeps its same-run reference (the PyBullet step of the robot): measured in the timed run itself
#: where the benchmark has one, else by the section's process when it wrote the section (``machine``).
REFERENCE: dict[str, tuple[str, ...]] = {"controller": ("physics_step_median_us_same_run",),
                                         "closed_loop": ("physics_step_median_us",)}


def _get(d: Any, path: tuple[str, ...]) -> Any:
    for p in path:
        if not isinstance(d, dict) or p not in d:
            return None
        d = d[p]
    return d


def _status(value: Any, target: str) -> str:
    """``met`` / ``missed ×r`` for numeric targets of the form ``≤ x`` / ``≥ x`` (``""`` otherwise)."""
    if not isinstance(value, (int, float)) or not target:
        return ""
    op, _, num = target.partition(" ")
    if len(num.split()) != 1:
        return ""  # a target relative to another key (rtf_record)
    try:
        x = float(num)
    except (ValueError, IndexError):
        return ""
    if op == "≤":
        return "met" if value <= x else f"missed ×{value / x:.2g}"
    if op == "≥":
        return "met" if value >= x else f"missed ×{x / value:.2g}" if value > 0 else "missed"
    return ""


def collect(results: dict[str, Any]) -> dict[str, Any]:
    """The flat headline keys from the benchmarks' sections (plus the tick's per-stage breakdown)."""
    out: dict[str, Any] = {k: _get(results.get(sec), path) for k, (sec, path, *_rest) in KEYS.items()}
    out["tick_stage_us"] = _get(results.get("controller"), ("tick_stage_us",))
    #: the day each key's section was measured (sections are re-run one at a time, on different days)
    out["measured"] = {k: str(_get(results.get(sec), ("machine", "date")) or "")[:10] or None
                       for k, (sec, *_rest) in KEYS.items()}
    #: each key's same-run reference: its section's physics step when the section was written [µs]
    out["physics_step_us"] = {k: _get(results.get(sec), REFERENCE.get(sec, ("machine", "physics_step_us")))
                              for k, (sec, *_rest) in KEYS.items()}
    out["status"] = {k: _status(out[k], KEYS[k][2]) for k in KEYS if _status(out[k], KEYS[k][2])}
    return out


def render(summary: dict[str, Any]) -> str:
    """The performance table (markdown) for a summary section."""
    m = summary.get("machine", {})
    lines = [MARK[0], "",
             f"Measured by `make bench` on {m.get('cpus', '?')} cores, {m.get('machine', '?')}, Python "
             f"{m.get('python', '?')}, collected {m.get('date', '?')} (bench/results.json, section `summary`; each "
             "row's section on the day it gives, beside the PyBullet step of the robot that section's run measured: "
             "figures of different rows or machines compare by their ratio to it):", "",
             "| quantity | measured | target | status | on | physics step |", "|---|---|---|---|---|---|"]
    for k, (_sec, _path, target, unit, what) in KEYS.items():
        v = summary.get(k)
        val = "—" if v is None else (f"{v:.3g} {unit}" if isinstance(v, (int, float)) else str(v))
        tgt = f"{target} {unit}".strip() if target else ""
        status = (summary.get("status") or {}).get(k) or _status(v, target)
        day = (summary.get("measured") or {}).get(k) or ""
        ref = (summary.get("physics_step_us") or {}).get(k)
        ref_s = f"{ref:.0f} µs" if isinstance(ref, (int, float)) else ""
        lines.append(f"| {what} (`{k}`) | {val} | {tgt} | {status} | {day} | {ref_s} |")
    stages = summary.get("tick_stage_us") or {}
    if stages:
        parts = ", ".join(f"{k} {v:.0f}" for k, v in stages.items() if k != "total" and v)
        lines += ["", f"Stance tick by stage [µs, median]: {parts}."]
    lines += ["", MARK[1]]
    return "\n".join(lines)


def page_table(text: str) -> str | None:
    """The table currently between the markers of ``text`` (``None`` if there are none)."""
    m = re.search(re.escape(MARK[0]) + r".*?" + re.escape(MARK[1]), text, flags=re.S)
    return m.group(0) if m else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--page", action="store_true", help="also rewrite the performance guide's table")
    args = ap.parse_args()
    results = json.loads(RESULTS.read_text())
    summary = collect(results)
    update_results("summary", summary, reference=False)
    summary["machine"] = machine()
    if args.page:
        text = PAGE.read_text()
        old = page_table(text)
        if old is None:
            raise SystemExit(f"{PAGE}: no {MARK[0]} ... {MARK[1]} markers")
        results = json.loads(RESULTS.read_text())
        PAGE.write_text(text.replace(old, render(results["summary"])))
    print(json.dumps({k: v for k, v in summary.items() if k not in ("tick_stage_us", "status", "measured",
                                                                    "physics_step_us")}, indent=1))


if __name__ == "__main__":
    main()
