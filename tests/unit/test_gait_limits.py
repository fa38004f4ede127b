"""Which limit binds along the gaits' range (DesignChecker.gait_limits, issue 11 item 2): the spring torque the
motors hold at the attack configuration against finite differences of the pair potential, the trot's top energies
past the hips' torque limit, the pronk inside every limit."""

from __future__ import annotations

import numpy as np
import pytest

from wbc_modes.design.checks import DesignChecker
from wbc_modes.gaits import GaitLibrary
from wbc_modes.robot.model import RobotModel
from wbc_modes.robot.springs import JointSprings

TABLE_I = (10.0, 650.0, 0.21)  # k_α [N m/rad], k_r [N/m], r0 [m]
GAIT_CONSTRAINTS = {"touchdown_load", "reach", "fold", "leg_angle", "knee_clearance", "spring_torque",
                    "retract_torque", "swing_torque"}


@pytest.fixture(scope="module")
def setup(model):
    robot = RobotModel("elastic_quadruped")
    return DesignChecker(robot, (0.5, 1.9), mu=0.8), GaitLibrary(model.params, mu=0.8), robot


def _fd_attack_torque(robot, plan) -> float:
    """max |∂U/∂q| over both pairs at the attack configuration, by central differences of the potential."""
    springs = JointSprings(robot.desc, *TABLE_I)
    worst, h = 0.0, 1e-6
    for pair in springs.pairs:
        q = pair.configuration(plan.p_atk)
        for j in range(4):
            dq = np.zeros(4)
            dq[j] = h
            worst = max(worst, abs(float(pair.potential_exact(q + dq) - pair.potential_exact(q - dq))) / (2 * h))
    return worst


def test_attack_torque_matches_the_potential_and_binds_at_the_trots_top_energies(setup):
    checker, lib, robot = setup
    planner = lib["trot"].planner
    rows = dict(checker.gait_limits(planner, [14.0, 20.0], *TABLE_I))
    assert set(rows) == {14.0, 20.0}
    for e, cons in rows.items():
        assert {c.name for c in cons} == GAIT_CONSTRAINTS
        tq = next(c for c in cons if c.name == "spring_torque")
        assert tq.value == pytest.approx(_fd_attack_torque(robot, planner.touchdown(e)), rel=1e-6)
        assert tq.limit == 10.0  # [N m] the description's hip and knee limits
    by_name = {e: {c.name: c for c in cons} for e, cons in rows.items()}
    assert by_name[14.0]["spring_torque"].satisfied  # 8.9 N m
    assert not by_name[20.0]["spring_torque"].satisfied  # 12.6 N m: the hind hips cannot hold the attack
    # the flown swing binds first: the pair shortened and extending to the attack configuration needs more
    # than 0.8 τ_max; every violated constraint there is a torque
    assert min(by_name[20.0].values(), key=lambda c: c.normalized).name == "swing_torque"
    assert {n for n, c in by_name[20.0].items() if not c.satisfied} == {"spring_torque", "swing_torque"}


def test_the_pronk_stays_inside_every_limit_up_to_20_j(setup):
    checker, lib, _ = setup
    (e, cons), = checker.gait_limits(lib["pronk"].planner, 20.0, *TABLE_I)
    assert e == 20.0 and all(c.satisfied for c in cons), [c for c in cons if not c.satisfied]


def test_the_range_limits_table_of_the_docs():
    """``python docs/range/make_limits.py`` (the README's command; docs/range.md's table) marks the trot from 14 J
    (the flown swing's torque past 0.8 τ_max) and the pronk at 19 J."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, "docs/range/make_limits.py"], cwd=root, capture_output=True, text=True,
                         check=True, timeout=600).stdout
    rows = [r.split("|") for r in out.splitlines() if r.startswith(("| trot", "| pronk"))]
    assert len(rows) == 24  # 9.5 J and every integer energy 10-20 J, both gaits
    violated = {(r[1].strip(), float(r[2])) for r in rows if "violated" in r[-2]}
    assert violated == {("trot", e) for e in (14.0, 15.0, 16.0, 17.0, 18.0, 19.0, 20.0)} | {("pronk", 19.0)}


@pytest.mark.slow
def test_no_swing_reaches_the_attack_at_20_j_with_the_paper_springs():
    """``python docs/range/make_top_swing.py --energies 20`` (docs/range.md, issue 31's item 7): the planned swing's
    problem finds no path at 20 J as planned, with the full τ_max, or with all four assumptions dropped, and the
    hind hip's static spring torque at the attack exceeds τ_max."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, "docs/range/make_top_swing.py", "--energies", "20"], cwd=root,
                         capture_output=True, text=True, check=True, timeout=1200).stdout
    row = next(r for r in out.splitlines() if r.startswith("| 20 |")).split("|")
    spring, limit = (float(v) for v in row[2].replace("(", " ").replace(")", " ").split())
    assert spring > limit == 10.0
    assert all("none found" in cell for cell in row[3:6])
