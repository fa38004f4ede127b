"""The committed reports (sim/reports.py): each sweep report is what its generator renders from its committed data
today (so a change to the rendering, the verdicts or the embedded notes cannot leave a stale page behind), the
commits their runs record exist, and every report's state against the behaviour fixtures is computed."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from sim import reports

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("sweep", reports.SWEEP_REPORTS, ids=lambda s: Path(s.out).name)
def test_a_committed_sweep_report_is_its_rendering_today(sweep):
    texts = reports.render_sweep(sweep)
    assert texts, sweep
    for path, text in texts.items():
        assert path.read_text() == text, f"{path.relative_to(ROOT)} is stale: python -m sim.reports --render"


def test_every_committed_report_is_registered():
    """A sweep report or committed spec nobody registers would escape the rendering check."""
    specs = {p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("robustness_sweep*.toml")}
    assert specs == {s.spec for s in reports.SWEEP_REPORTS}
    for r in reports.REPORTS:
        assert (ROOT / r.page).is_file(), r.page
        assert any((ROOT / d).is_file() for d in r.data), r.name


def test_the_recorded_commits_exist_and_the_states_follow_the_behaviour_fixtures():
    b = reports.behaviour_commit()
    assert reports.is_commit(b)
    rows = {row["report"]: row for row in reports.status()}
    assert set(rows) == {r.name for r in reports.REPORTS}
    for name, row in rows.items():
        for c in row["commits"]:
            assert reports.is_commit(c.removesuffix("+dirty")), (name, c)
        assert row["state"] in ("current", "older than the behaviour", "not recorded")
        if row["state"] == "current":
            assert all(not reports.precedes(c.removesuffix("+dirty"), b) for c in row["commits"])


def test_precedes_is_strict_ancestry():
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout.strip()
    first = subprocess.run(["git", "rev-list", "--max-parents=0", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()[0]
    assert reports.precedes(first, head) and not reports.precedes(head, first) and not reports.precedes(head, head)
