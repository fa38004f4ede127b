"""Refactors keep behaviour: closed-loop runs of the default presets against the fixtures recorded on 621ec68
(tests/fixtures/record_baseline.py; the commit is in the files).

* The 2 s trots at 10 and 14 J and the 2 s pronk at 14 J compute the same thing: every tick's q, v, motor
  torques, energy and phase agree to 1e-6.  A change of the default behaviour on purpose re-records them (the
  fixtures then name the commit whose behaviour the committed reports must describe: tests/unit/test_reports.py).
* The full-length summaries (20 s trots at 10 / 14 J, 10 s pronks at 10 / 14 J) stay within 3 % (speed, energy
  RMS error, spring/motor torque ratio), max pitch within ±0.1°, no QP fallback.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

FIX = Path(__file__).resolve().parents[1] / "fixtures"
sys.path.insert(0, str(FIX))
from record_baseline import SUMMARIES, TRAJECTORIES, trajectory  # noqa: E402

REF = np.load(FIX / "baseline_trajectories.npz")
#: The settings the fixtures were recorded with: the default presets.
REFERENCE: dict = {}
SUMMARY_REF = json.loads((FIX / "baseline_summaries.json").read_text())["runs"]


@pytest.mark.parametrize("key", [t[0] for t in TRAJECTORIES])
def test_trajectory_is_unchanged(key):
    _, scen, energy, dur = next(t for t in TRAJECTORIES if t[0] == key)
    got = trajectory(scen, energy, dur, REFERENCE)
    for name in ("q", "v", "tau", "energy", "stance"):
        ref = REF[f"{key}/{name}"]
        assert got[name].shape == ref.shape, name
        assert np.max(np.abs(got[name] - ref)) <= 1e-6, name


@pytest.mark.slow
@pytest.mark.parametrize("key", [s[0] for s in SUMMARIES])
def test_full_run_summaries_within_3_percent(key, tmp_path):
    _, scen, energy, dur = next(s for s in SUMMARIES if s[0] == key)
    path = tmp_path / "s.json"
    subprocess.run([sys.executable, "-m", "sim.cli", "run", scen, "--energy", str(energy), "--duration", str(dur),
                    "--no-record", "--no-progress", "--json", str(path)],
                   check=True, capture_output=True)
    got, ref = json.loads(path.read_text()), SUMMARY_REF[key]
    assert not got["fell"] and got["qp_fallbacks"] == 0
    for name in ("mean_speed", "energy_rms_error_rel", "spring_to_motor_torque_rms"):
        assert got[name] == pytest.approx(ref[name], rel=0.03), name
    assert abs(got["max_abs_pitch_deg"] - ref["max_abs_pitch_deg"]) <= 0.1
