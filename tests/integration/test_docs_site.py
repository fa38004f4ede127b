"""The documentation site builds strictly (`make docs`: mkdocs-material, the API reference from the docstrings by
mkdocstrings): a broken link, a docstring argument that is not in its signature or a page left out of the
navigation fails the suite, and the built pages hold the API they promise."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"


def _nav_pages() -> set[str]:
    """The pages mkdocs.yml's nav names (``docs/``-relative)."""
    text = (ROOT / "mkdocs.yml").read_text()
    nav = text[text.index("\nnav:"):text.index("\nmarkdown_extensions:")]
    return set(re.findall(r"([\w/.-]+\.md)", nav))


def test_every_guide_and_reference_page_is_in_the_navigation():
    pages = {p.relative_to(DOCS).as_posix() for d in ("guides", "reference") for p in (DOCS / d).glob("*.md")}
    assert pages and pages <= _nav_pages(), pages - _nav_pages()
    home = (DOCS / "index.md").read_text()
    for guide in (DOCS / "guides").glob("*.md"):
        assert f"(guides/{guide.name})" in home, guide.name


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(out)], cwd=ROOT,
                         capture_output=True, text=True, timeout=600,
                         env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert res.returncode == 0, res.stderr[-4000:]
    return out


def test_the_site_builds_strictly_with_the_api_reference(site):
    controller = (site / "reference" / "controller" / "index.html").read_text()
    # mkdocstrings rendered the classes and their Google-style sections, not just the page's title
    assert 'id="wbc_modes.control.controller.WholeBodyController"' in controller
    assert "ControllerSettings" in controller and "Parameters:" in controller
    swing = (site / "reference" / "swing" / "index.html").read_text()
    for name in ("stage.SwingStage", "reflexes.ScuffReflex", "reflexes.LateSearch", "eq19.FlightController"):
        assert f'id="wbc_modes.control.swing.{name}"' in swing, name
    qp = (site / "reference" / "qp" / "index.html").read_text()
    assert 'id="wbc_modes.control.qp.tasks.TrunkWrenchTask"' in qp
    for guide in (DOCS / "guides").glob("*.md"):
        assert (site / "guides" / guide.stem / "index.html").is_file(), guide.name
    assert (site / "search" / "search_index.json").is_file()
