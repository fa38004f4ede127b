"""A run's start imports what the tick needs, not the planning and design tools: scipy's interpolate and optimize
(≈ 0.4 s of every process that runs a gait, a CLI run or a sweep worker) load only where they are used."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

PROGRAM = """
import sys
from sim.cli import build_parser
from sim.scenarios import ScenarioConfig, make_scenario
build_parser()  # the command line's parser (its defaults read the design settings, not the design search)
sc = make_scenario(ScenarioConfig("trot", energy=14.0, duration=0.05, options={"qp_save_dir": None}))
while sc.step():
    pass
assert sc.summary()["ticks"] == 50
print(sorted(m for m in ("scipy.interpolate", "scipy.optimize", "scipy.integrate", "matplotlib", "rerun", "dask")
             if m in sys.modules))  # (scipy.linalg is numba's: its compiled linear algebra loads it)
"""


@pytest.mark.slow  # two processes (≈ 3 s): the first plans the energy into the cache, as a user's first run does
def test_a_default_trot_runs_without_the_planning_and_design_imports():
    for _ in range(2):  # on a cold cache the first one computes the plan (scipy's splines): the second is the check
        res = subprocess.run([sys.executable, "-c", PROGRAM], cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.strip().splitlines()[-1] == "[]", res.stdout
