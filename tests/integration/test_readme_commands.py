"""Every command the README and the guides (docs/guides/) show in their ``bash`` blocks runs as written (a README command that fails is the first
bug a new user meets: ``wbc-modes run trot --speed 0.7`` once exited 2).

Each ``wbc-modes ...`` line is run through the CLI's own entry point with its run shortened to a fraction of a
second (``--duration``), its files sent to a temporary folder and no recording; everything else — scenario,
energy or speed, options — stays as the README writes it.  ``make demo`` / ``make test`` are what CI runs, and
``wbc-modes demo`` has its own test (tests/unit/test_cli.py).  The viewer line (``rerun FILE.rrd``) needs a
screen: the test checks the file it names is one the installed viewer's version accepts (``rerun rrd verify``).
"""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from sim import cli

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
PAGES = (README, *sorted((ROOT / "docs" / "guides").glob("*.md")))  # what a user reads and copies from
SHORT = "0.3"  # [s] simulated per README command
WRITES_JSON = ("run", "plan", "design")  # the commands with a --json summary


def bash_lines(pages: tuple[Path, ...] = PAGES) -> list[str]:
    """The command lines of the pages' ``bash`` blocks (comments stripped), each once."""
    out, lang = [], None
    for page in pages:
        for line in page.read_text().splitlines():
            if line.startswith("```"):
                lang = line[3:].strip() if lang is None else None
                continue
            if lang == "bash" and line.strip():
                out.append(line.split("  #")[0].split(" # ")[0].strip())
    return list(dict.fromkeys(out))


COMMANDS = [c for c in bash_lines() if c.startswith("wbc-modes ")]


def shortened(command: str, tmp: Path) -> list[str]:
    """The README command as CLI arguments, with a short run and its outputs in ``tmp``."""
    args = shlex.split(command)[1:]
    out: list[str] = []
    i = 0
    while i < len(args):
        a = args[i]
        if a == "--duration":
            i += 2
            continue
        if a == "--json":
            out += [a, str(tmp / Path(args[i + 1]).name)]
            i += 2
            continue
        out.append(a)
        i += 1
    if out[0] == "run":
        out += ["--duration", SHORT, "--no-record", "--no-progress", "--outdir", str(tmp)]
    return out


def test_the_readme_shows_commands():
    assert len(PAGES) >= 8 and len(COMMANDS) >= 10
    readme = bash_lines((README,))
    assert readme[:2] == ["make demo", "make test"]
    assert sum(c.startswith("wbc-modes ") for c in readme) >= 4


SLOW = ("wbc-modes design ",)  # a design search (≈ 20 s; the same search is tests/unit/test_design.py's fixture)


@pytest.mark.parametrize("command", [pytest.param(c, marks=pytest.mark.slow) if c.startswith(SLOW) else c
                                     for c in COMMANDS])
def test_readme_command_runs(command, tmp_path, capsys):
    args = shortened(command, tmp_path)
    if args[0] not in WRITES_JSON:  # prints its answer
        assert cli.main(args) == 0, command
        assert capsys.readouterr().out.strip(), command
        return
    if "--json" not in args:
        args += ["--json", str(tmp_path / "summary.json")]
    assert cli.main(args) == 0, command
    summary = json.loads(next(tmp_path.glob("*.json")).read_text())
    assert not summary.get("error"), summary.get("error")
    assert not summary.get("fell"), summary.get("fall_reason")


def test_the_viewer_line_names_a_file_the_pinned_viewer_reads(tmp_path):
    viewer = [c for c in bash_lines() if c.split()[0].endswith("/rerun")]
    assert viewer == [".venv/bin/rerun logs/trot.rrd"]
    rrd = tmp_path / "trot.rrd"
    assert cli.main(["run", "trot", "--energy", "14", "--duration", SHORT, "--record", str(rrd), "--no-progress",
                     "--outdir", str(tmp_path)]) == 0
    exe = Path(sys.executable).with_name("rerun")
    res = subprocess.run([str(exe), "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
