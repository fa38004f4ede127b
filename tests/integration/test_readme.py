"""The README's Python examples run as written (and say what they claim)."""

import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parents[2] / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_has_the_two_fresh_machine_commands_first():
    text = README.read_text()
    first_block = re.search(r"```bash\n(.*?)```", text, flags=re.S).group(1).strip().splitlines()
    assert [line.split("#")[0].strip() for line in first_block] == ["make demo", "make test"]
    assert text.index("make demo") < text.index("## ")  # before any section


def test_reduced_model_example_runs(capsys):
    ns: dict = {}
    exec(python_blocks()[0], ns)
    assert np.abs(ns["cmd"].u_p).max() < 0.05  # [N] on the mode, up to the polynomial fit
    assert ns["plan"].speed == pytest.approx(1.26, abs=0.01)


def test_full_robot_example_runs():
    ns: dict = {}
    exec(python_blocks()[1], ns)
    q = ns["world"].read().q
    assert 1.5 < q[0] < 2.5  # "x ≈ 1.9 m": the start-up from rest ramps 10 -> 14 J
    assert abs(q[2]) < np.radians(3)
    ns["world"].close()
