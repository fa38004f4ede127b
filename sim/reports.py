"""The committed reports: what makes each, the commits its numbers come from, and whether it is current.

Reports are committed, not built on demand: their runs take hours on two cores (the full robustness grid ≈ 1 h,
the 200-seed height fields ≈ 30 min each, the range ≈ 20 min, the efficiency report ≈ 15 min), so a reader gets
the numbers without re-running them.  Two kinds of "older than the code" are told apart:

* **Rendering** (the tables, verdicts and links a report's generator writes from its data): cheap, so it is
  always current.  :func:`render_sweep` re-renders a sweep report from its committed JSON;
  ``tests/unit/test_reports.py`` fails when a committed report differs from its re-rendering.
* **Behaviour** (the runs themselves): each report names the commits its runs were made at (the sweep rows'
  ``commit``, the efficiency report's stamp, the range runs' ``provenance``).  The closed loop's behaviour is
  witnessed by the behaviour fixtures (``tests/fixtures/baseline_trajectories.npz``, re-recorded whenever the
  default behaviour changes on purpose, and naming that commit): a report made before the fixtures' commit may
  describe another behaviour.  :func:`status` lists each report's commits and whether they precede it
  (``python -m sim.reports``); ``make reports`` regenerates them all.
"""

from __future__ import annotations

import argparse
import json
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

__all__ = ["REPORTS", "SWEEP_REPORTS", "Report", "SweepReport", "behaviour_commit", "render_sweep", "run_commits",
           "status"]

ROOT = Path(__file__).resolve().parents[1]


class SweepReport(NamedTuple):
    """A committed sweep: its spec, output folder and report page (repository-relative)."""

    spec: str
    out: str
    report: str | None


#: Every committed sweep report (``wbc-modes sweep SPEC --out OUT --report REPORT``).
SWEEP_REPORTS = (
    SweepReport("docs/robustness_sweep_reduced.toml", "docs/robustness", "docs/robustness.md"),
    SweepReport("docs/robustness_sweep.toml", "docs/robustness_full", "docs/robustness_full/robustness.md"),
    SweepReport("docs/robustness_sweep_heightfield_seeds.toml", "docs/robustness_heightfield_seeds",
                "docs/robustness_heightfield_seeds/robustness.md"),
    SweepReport("docs/robustness_sweep_heightfield_100.toml", "docs/robustness_heightfield_100",
                "docs/robustness_heightfield_100/robustness.md"),
    SweepReport("docs/robustness_sweep_pronk14_heightfield.toml", "docs/robustness_pronk14_heightfield",
                "docs/robustness_pronk14_heightfield/robustness.md"),
    SweepReport("docs/robustness_sweep_pronk14_roughness.toml", "docs/robustness_pronk14_roughness",
                "docs/robustness_pronk14_roughness/robustness.md"),
    SweepReport("docs/robustness_sweep_commands.toml", "docs/robustness_commands",
                "docs/robustness_commands/robustness.md"),
)


class Report(NamedTuple):
    """A committed report: its page, the files holding its runs' data (whose stamps name the commits the runs
    were made at) and the command that regenerates it."""

    name: str
    page: str
    data: tuple[str, ...]
    make: str


_RANGE_RUNS = tuple(f"docs/range/{g}_{e}_default_20.json" for g in ("trot", "pronk")
                    for e in ("9.5", *map(str, range(10, 21))))

#: The reports whose numbers come from closed-loop runs (the benchmark's are timings: bench/results.json names
#: its machine and day per section instead).
REPORTS = (
    *(Report(Path(s.out).name, s.report or f"{s.out}/sweep.md", (f"{s.out}/sweep.json",),
             f"wbc-modes sweep {s.spec} --out {s.out}" + (f" --report {s.report}" if s.report else ""))
      for s in SWEEP_REPORTS),
    Report("efficiency", "docs/efficiency.md", ("docs/efficiency.json",), "make efficiency"),
    Report("range", "docs/range.md", _RANGE_RUNS, "make range"),
    Report("a1", "docs/guides/robots.md", ("docs/robots/a1_runs.json",), "make a1"),
)


def _git(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=30)


def is_commit(sha: str) -> bool:
    """``sha`` names a commit of this repository."""
    return _git("cat-file", "-e", f"{sha}^{{commit}}").returncode == 0


def run_commits(report: Report) -> tuple[list[str], int]:
    """The commits a report's runs were made at, each once (``+dirty`` kept: uncommitted code), and how many of
    its runs record none (made before the runs carried their provenance).

    Read from the data, not the prose: a sweep's rows (``commit``), the efficiency JSON's ``provenance`` and
    ``bound_provenance``, a run summary's ``provenance``.
    """
    commits: list[str] = []
    missing = 0
    for rel in report.data:
        path = ROOT / rel
        if not path.is_file():
            missing += 1
            continue
        data = json.loads(path.read_text())
        if "rows" in data:
            stamps = [r.get("commit") for r in data["rows"]]
        else:
            stamps = [(data.get(k) or {}).get("commit") for k in ("provenance", "bound_provenance") if k in data]
            stamps = stamps or [None]
        for c in stamps:
            if not c:
                missing += 1
            elif c not in commits:
                commits.append(c)
    return commits, missing


def behaviour_commit() -> str:
    """The commit whose closed-loop behaviour the behaviour fixtures hold (recorded in the fixtures)."""
    return str(np.load(ROOT / "tests" / "fixtures" / "baseline_trajectories.npz")["commit"])


def precedes(a: str, b: str) -> bool:
    """Commit ``a`` is a strict ancestor of ``b``."""
    return a != b and _git("merge-base", "--is-ancestor", a, b).returncode == 0


def render_sweep(report: SweepReport) -> dict[Path, str]:
    """A committed sweep's markdown re-rendered from its committed JSON (no run): path -> text."""
    from sim.robustness import report_texts
    from sim.sweep import expand, load_spec

    spec = load_spec(ROOT / report.spec)
    saved = json.loads((ROOT / report.out / "sweep.json").read_text())
    done = {r["id"]: r for r in saved["rows"]}
    rows = [done[r["id"]] for r in expand(spec) if r["id"] in done]
    return report_texts(spec, rows, ROOT / report.out, None if report.report is None else ROOT / report.report)


def status(reports: Sequence[Report] = REPORTS) -> list[dict[str, object]]:
    """Per report: the commits its runs were made at, how many runs record none, the behaviour fixtures' commit,
    and its state: ``"current"`` (every run at or after the fixtures' commit), ``"older than the behaviour"``
    (some run before it: it may describe another behaviour) or ``"not recorded"``."""
    b = behaviour_commit()
    out = []
    for r in reports:
        commits, missing = run_commits(r)
        clean = [c.removesuffix("+dirty") for c in commits]
        if not commits:
            state = "not recorded"
        elif any(precedes(c, b) for c in clean) or missing:
            state = "older than the behaviour"
        else:
            state = "current"
        out.append({"report": r.name, "page": r.page, "commits": commits, "runs_without_commit": missing,
                    "behaviour": b, "state": state, "make": r.make})
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="The committed reports and their provenance.")
    ap.add_argument("--render", action="store_true", help="re-render the sweep reports from their JSON (no run)")
    ap.add_argument("--run", action="store_true",
                    help="re-run every sweep report's rows that older code made (resumable; hours on 2 cores)")
    args = ap.parse_args(argv)
    if args.run:
        from sim.sweep import load_spec, run_sweep

        for s in SWEEP_REPORTS:
            res = run_sweep(load_spec(ROOT / s.spec), ROOT / s.out, report=None if s.report is None else ROOT / s.report,
                            refresh=True)
            print(f"{s.out}: {res['ran']} runs made now")
    if args.render:
        for s in SWEEP_REPORTS:
            for path, text in render_sweep(s).items():
                path.write_text(text)
                print(f"rendered {path.relative_to(ROOT)}")
    rows = status()
    print(f"behaviour fixtures recorded at {rows[0]['behaviour']}")
    for row in rows:
        commits = ", ".join(row["commits"]) or "-"  # type: ignore[arg-type]
        print(f"{row['report']:<32} {row['state']:<26} runs at: {commits}; without a commit: "
              f"{row['runs_without_commit']}  (regenerate: {row['make']})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
