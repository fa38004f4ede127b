"""``wbc-modes design --check`` (sim/design_check.py): the design trotted on the full robot with each take-off rule
set, and the rule it proposes for the robot's ``gait.takeoff_feasibility``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sim.cli import main
from sim.design_check import check_design, design_description
from wbc_modes.errors import ParameterError
from wbc_modes.robot import description as robots

TABLE_I = {"k_alpha": 10.0, "k_r": 650.0, "r0": 0.21}


def test_the_designs_description_is_a_copy_with_its_springs_and_without_its_spring_bound_gait(tmp_path):
    """The copy keeps the robot's URDF where it is and its own gait choices; its springs are the design's, its
    gait energies (they belong to the description's springs) and its take-off choice (the check's to make) go."""
    springs = {"k_alpha": 11.5, "k_r": 900.0, "r0": 0.17}
    path = design_description("elastic_quadruped", springs, tmp_path / "eq")
    desc, orig = robots.load(path), robots.load("elastic_quadruped")
    assert dict(desc.springs) == springs and desc.urdf == orig.urdf
    assert "energy_range" in orig.gait and not {"energy_range", "default_energy"} & set(desc.gait)
    assert {k: v for k, v in orig.gait.items() if k not in ("energy_range", "default_energy")} == dict(desc.gait)
    a1 = robots.load(design_description("a1_planar", springs, tmp_path / "a1"))  # a wrapped example-robot-data URDF
    assert robots.load("a1_planar").gait["takeoff_feasibility"] and "takeoff_feasibility" not in a1.gait
    assert a1.gait["swing_hold"] == "least_torque" and a1.gait["landing_pitch"] is True
    with pytest.raises(ParameterError, match="k_alpha, k_r and r0"):
        design_description("elastic_quadruped", {"k_alpha": 1.0}, tmp_path / "bad")
    # the design tool's manifold range as the copy's gait energies: E_eq + 0.01 ΔE … the speed map's top
    from wbc_modes.gaits import GaitLibrary, library_for, reduced_params
    from wbc_modes.reduced.model import ReducedModel

    ranged_path = design_description("elastic_quadruped", springs, tmp_path / "r", 16.0)
    lo, hi = robots.load(ranged_path).gait["energy_range"]
    lib = GaitLibrary(reduced_params(str(ranged_path)))
    models = [ReducedModel(lib.params_for(g)) for g in ("trot", "pronk")]
    e_eq = max(float(m.energy(m.equilibrium(), np.zeros(3))) for m in models)  # both gaits' manifolds share it
    assert hi == 16.0 and lo == pytest.approx(e_eq + 0.01 * (16.0 - e_eq))  # the design tool's 1 % of ΔE
    assert library_for(str(ranged_path)).planner("trot").gait_energy_range[0] > lo  # E* inside the copy's range
    with pytest.raises(ParameterError, match="energy_top must be above"):
        design_description("elastic_quadruped", springs, tmp_path / "r2", 1.0)


def test_check_arguments_are_refused_before_any_run():
    with pytest.raises(ParameterError, match="speeds > 0"):
        check_design("elastic_quadruped", TABLE_I, [])
    with pytest.raises(ParameterError, match="speeds > 0"):
        check_design("elastic_quadruped", TABLE_I, [0.5, -1.0])
    with pytest.raises(ParameterError, match="duration must be > 2 s"):
        check_design("elastic_quadruped", TABLE_I, [0.7], duration=1.0)
    assert main(["design", "--robot", "elastic_quadruped", "--speeds", "0.5", "1.1", "--check",
                 "--check-duration", "1"]) != 0  # before the design's search runs


def test_a_short_check_runs_both_rule_sets_and_chooses_the_closer_to_the_plan():
    """One speed, 2.5 s per run (the check's runs are the real controller in PyBullet: no fall, a speed near the
    plan); the choice is the rule set whose worst run is closer to its plan."""
    seen: list[str] = []
    chk = check_design("elastic_quadruped", TABLE_I, [0.7], duration=2.5, say=seen.append)
    assert [(r.gait, r.takeoff_feasibility) for r in chk.rows] == [("trot", False), ("trot", True), ("pronk", True)]
    assert len(seen) == 3
    for r in chk.rows:
        assert not r.fell and 0.5 < r.ratio < 1.5 and r.speed == 0.7
        assert r.ratio == pytest.approx(r.mean_speed / r.planned_speed)
    assert chk.worst == {f: abs(r.ratio - 1.0) for f, r in zip((False, True), chk.rows)}
    assert chk.worst_pronk == abs(chk.rows[2].ratio - 1.0)
    assert chk.takeoff_feasibility == (chk.worst[True] < chk.worst[False])
    d = json.loads(json.dumps(chk.as_dict()))
    assert d["gait"] == {"takeoff_feasibility": chk.takeoff_feasibility} and len(d["rows"]) == 3
    # a speed below the gait's slowest is reported as not run and left out of the choice
    trot_only = check_design("elastic_quadruped", TABLE_I, [0.05, 0.7], duration=2.5, pronk=False, energy_top=14.0)
    assert [(r.gait, r.speed, bool(r.error)) for r in trot_only.rows] == [
        ("trot", 0.05, True), ("trot", 0.7, False), ("trot", 0.05, True), ("trot", 0.7, False)]
    assert "outside the speeds" in trot_only.rows[0].error and np.isnan(trot_only.rows[0].deviation)
    assert trot_only.worst == {f: trot_only.rows[2 * f + 1].deviation for f in (False, True)}
    assert np.isnan(trot_only.worst_pronk)
    assert trot_only.gait == {"takeoff_feasibility": trot_only.worst[True] < trot_only.worst[False],
                              "energy_range": list(trot_only.energy_range)} and trot_only.energy_range[1] == 14.0
