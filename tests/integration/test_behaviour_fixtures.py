"""Refactors keep behaviour: closed-loop runs against the fixtures recorded on e5e38dc, before the stack refactor
(tests/fixtures/record_baseline.py).

* The 2 s trots at 10 and 14 J and the 2 s pronk at 14 J compute the same thing: every tick's q, v, motor
  torques, energy and phase agree to 1e-6 (measured: ≤ 4e-12 — the arithmetic is the same up to rounding).
  The pronk's feasibility take-off rule (eq. 15 on the robot) now reads the passive ground forces as an input of
  the phase estimator instead of the previous tick's QP internals; with its one-tick lag (the preset's
  ``feasibility_lag_ticks = 1``) it fires on the same ticks.  :func:`test_acting_at_once_is_one_tick_earlier`
  shows what the lag does.
* The runs use the presets as they were recorded (``preset=paper_anchors``): the defaults have since changed on
  purpose (the QP's minimum normal force follows the contact threshold; measured in wbc_modes.control.presets).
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
#: The settings the fixtures were recorded with: the presets as they were (f_z,min = 8 N; the defaults now take
#: the contact threshold, a deliberate change measured in wbc_modes.control.presets).
REFERENCE = {"preset": "paper_anchors"}
SUMMARY_REF = json.loads((FIX / "baseline_summaries.json").read_text())["runs"]


def _first_transition(stance: np.ndarray, n: int) -> int:
    """Index of the n-th phase change (1 = first touch-down, 2 = first take-off)."""
    return int(np.nonzero(np.diff(stance))[0][n - 1] + 1)


@pytest.mark.parametrize("key", [t[0] for t in TRAJECTORIES])
def test_trajectory_is_unchanged(key):
    _, scen, energy, dur = next(t for t in TRAJECTORIES if t[0] == key)
    got = trajectory(scen, energy, dur, REFERENCE)
    for name in ("q", "v", "tau", "energy", "stance"):
        ref = REF[f"{key}/{name}"]
        assert got[name].shape == ref.shape, name
        assert np.max(np.abs(got[name] - ref)) <= 1e-6, name


def test_acting_at_once_is_one_tick_earlier():
    """Without the lag the feasibility rule ends the first pronk stance one tick earlier, and the run is the
    same until then."""
    got = trajectory("pronk", 14.0, 0.4, {**REFERENCE, "controller": {"feasibility_lag_ticks": 0}})
    ref_st = REF["pronk_14J/stance"]
    td, to_ref = _first_transition(ref_st, 1), _first_transition(ref_st, 2)
    to_new = _first_transition(got["stance"], 2)
    assert _first_transition(got["stance"], 1) == td
    assert to_new == to_ref - 1
    for name in ("q", "v", "tau", "energy"):
        ref = REF[f"pronk_14J/{name}"]
        assert np.max(np.abs(got[name][:to_new] - ref[:to_new])) <= 1e-6, name


@pytest.mark.slow
@pytest.mark.parametrize("key", [s[0] for s in SUMMARIES])
def test_full_run_summaries_within_3_percent(key, tmp_path):
    _, scen, energy, dur = next(s for s in SUMMARIES if s[0] == key)
    path = tmp_path / "s.json"
    subprocess.run([sys.executable, "-m", "sim.cli", "run", scen, "--energy", str(energy), "--duration", str(dur),
                    "--no-record", "--no-progress", "--json", str(path), "--option", "preset=paper_anchors"],
                   check=True, capture_output=True)
    got, ref = json.loads(path.read_text()), SUMMARY_REF[key]
    assert not got["fell"] and got["qp_fallbacks"] == 0
    for name in ("mean_speed", "energy_rms_error_rel", "spring_to_motor_torque_rms"):
        assert got[name] == pytest.approx(ref[name], rel=0.03), name
    assert abs(got["max_abs_pitch_deg"] - ref["max_abs_pitch_deg"]) <= 0.1
