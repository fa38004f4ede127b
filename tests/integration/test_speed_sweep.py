"""The speed curve of the default preset (issue 11 item 1, the short-run test; the full 0.25 J sweep over
9.5–20 J is bench/bench_speed_sweep.py, its figure docs/range/fig_speed_sweep.png).

Per gait, neighbouring energies 0.25 J apart, each a run from rest with ``preset=default`` (the physics-derived
swing settings, commit f2036e0): the start-up ramp (10 J → E^d, 1 J per touch-down) has finished before the
metrics window (t ≥ 2 s) opens, and the mean speed over the window must increase strictly with E^d and lie
within 10 % of the planner's.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from sim.scenarios import ScenarioConfig, make_scenario
from sim.scenarios.robot_summary import TRANSIENT

#: E^d [J] per case (0.25 J apart) and the run length [s] (window TRANSIENT–DURATION).  Measured at commit f2036e0,
#: speed / planned: these 4.5 s runs trot 1.059–1.061 at 14–14.5 J; the full sweep (bench/data/speed_sweep.json,
#: 6 s runs) is monotonic for both gaits and the trot stays within 10 % everywhere (0.943 at 9.5 J – 1.087 at 20 J).
#: The pronk at 10–10.5 J, 0.891 / 0.889 / 0.889 of the planner's up to 8bbe863 (out of the band; the sweep:
#: 0.888–0.898 at 9.75–11.75 J), runs at 0.965 / 0.958 / 0.950 since the swing damping bound (4d7d876), and
#: its 14–14.5 J at 0.95–0.96.
ENERGIES = {"trot": (14.0, 14.25, 14.5), "pronk": (14.0, 14.25, 14.5), "pronk_low": (10.0, 10.25, 10.5)}
DURATION = 4.5  # the summary measures from TRANSIENT only if the run lasts at least 2 TRANSIENT
TOLERANCE = 0.10  # the issue's: |v / v_planned − 1| ≤ 10 %


def run(gait: str, energy: float) -> dict:
    sc = make_scenario(ScenarioConfig(gait, energy=energy, duration=DURATION,
                                      options={"preset": "default", "qp_save_dir": None}))
    while sc.step():
        pass
    s = sc.summary()
    Ed, t = sc.log["E_d"], sc.log["t"]
    reached = np.nonzero(Ed >= energy - 1e-9)[0]
    s["t_reach"] = float(t[reached[0]]) if reached.size else None
    return s


@pytest.fixture(scope="module", params=sorted(ENERGIES))
def sweep(request) -> tuple[str, list[dict]]:
    case = request.param
    return case, [run(case.split("_")[0], e) for e in ENERGIES[case]]


@pytest.mark.slow  # ≥ 10 s on 2 cores: `make test-all`
def test_speed_increases_with_energy_and_follows_the_planner(sweep):
    gait, runs = sweep
    for s in runs:
        assert not s["fell"], (gait, s["energy_target"], s["fall_reason"])
        assert s["t_reach"] is not None and s["t_reach"] < TRANSIENT, (gait, s["energy_target"], s["t_reach"])
        assert s["metrics_from_s"] >= TRANSIENT
    v = [s["mean_speed"] for s in runs]
    vp = [s["planned_speed"] for s in runs]
    assert all(b > a for a, b in itertools.pairwise(vp))  # the planner's curve itself rises
    assert all(b > a for a, b in itertools.pairwise(v)), (gait, list(zip(ENERGIES[gait], v)))
    for s in runs:
        ratio = s["mean_speed"] / s["planned_speed"]
        assert abs(ratio - 1.0) <= TOLERANCE, (gait, s["energy_target"], ratio)
