"""A user's own robot without editing the package: robots.load(path), a generated variant, --robot PATH (item 6)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sim.cli import main
from wbc_modes.errors import RobotDescriptionError
from wbc_modes.params import LegWorkspace, SagittalGeometry
from wbc_modes.robot import description as robots
from wbc_modes.robot.model import RobotModel
from wbc_modes.robot.springs import JointSprings

GENERATOR = robots.HERE / "elastic_quadruped" / "generate_urdf.py"

#: A 20 % heavier trunk, 2 cm longer shanks, stronger knees and its own springs.
VARIANT = """
[trunk]
mass = 1.5
[shank]
length = 0.14
[joints]
knee_effort = 12.0
[springs]
k_alpha = 11.0
k_r = 700.0
r0 = 0.23
"""


@pytest.fixture(scope="module")
def variant(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("user")
    (d / "heavy.toml").write_text(VARIANT)
    return robots.generate_elastic_quadruped(d / "heavy.toml", d / "heavy_robot")


def test_variant_loads_from_its_folder_and_file_with_the_files_numbers(variant):
    desc = robots.load(variant)
    assert desc is robots.load(str(variant / "description.json"))
    assert desc.name == "heavy_robot" and Path(desc.urdf) == variant / "heavy_robot.urdf"
    assert desc.total_mass == pytest.approx(1.5 + 4 * (0.636 + 0.124 + 0.060))
    assert dict(desc.springs) == {"k_alpha": 11.0, "k_r": 700.0, "r0": 0.23}
    assert desc.torque_limits["FL_knee"] == 12.0 and desc.torque_limits["FL_hip"] == 10.0
    rm = RobotModel(str(variant))  # a path string goes through robots.load too
    assert rm.total_mass == pytest.approx(desc.total_mass)
    for leg in rm.legs.values():
        assert leg.lengths == pytest.approx((0.12, 0.14))
    ws = LegWorkspace.from_robot(rm)
    assert ws.r_max == pytest.approx(0.26)
    assert ws.r_min == pytest.approx(np.sqrt(0.12**2 + 0.14**2 + 2 * 0.12 * 0.14 * np.cos(2.8)))
    geo = SagittalGeometry.from_robot(rm)
    assert geo.m == pytest.approx(1.5 + 4 * (0.636 + 0.124))  # paper lumping: trunk, shoulders, thighs
    springs = JointSprings(desc)
    tau = springs.torques(desc.q_fix_joints())
    assert tau.shape == (8,) and np.all(np.isfinite(tau)) and np.abs(tau).max() > 0.1


def test_variant_springs_realise_the_reduced_potential(variant):
    """In double support the pair springs give the reduced model's wrench: U_pair(q) = U_k(h(x_b))."""
    desc = robots.load(variant)
    springs = JointSprings(desc)
    sp = springs.pairs[0]
    p = np.array([0.3, 0.2, 0.3, 0.2])
    q = sp.configuration(p)
    assert sp.coordinates(q) == pytest.approx(p, abs=1e-9)
    assert float(sp.potential_exact(q)) == pytest.approx(float(springs.reduced.potential_p(p)))


def test_generator_command_line_and_bad_parameter_files(tmp_path):
    (tmp_path / "long.toml").write_text("[shank]\nlength = 0.15\n")
    out = subprocess.run([sys.executable, str(GENERATOR), "--params", str(tmp_path / "long.toml"), "--out",
                          str(tmp_path / "long")], check=False, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    desc = robots.load(tmp_path / "long")
    assert desc.name == "long" and json.loads((tmp_path / "long" / "description.json").read_text())["urdf"] == "long.urdf"
    assert RobotModel(desc).legs["HR"].lengths == pytest.approx((0.12, 0.15))
    (tmp_path / "typo.toml").write_text("[trunk]\nmas = 1.5\n")
    out = subprocess.run([sys.executable, str(GENERATOR), "--params", str(tmp_path / "typo.toml"), "--out",
                          str(tmp_path / "typo")], check=False, capture_output=True, text=True)
    assert out.returncode == 2 and "unknown key 'mas' in [trunk]" in out.stderr and "Traceback" not in out.stderr
    (tmp_path / "neg.toml").write_text("[thigh]\nlength = -0.1\n")
    with pytest.raises(RobotDescriptionError, match=r"\[thigh\] length must be > 0"):
        robots.generate_elastic_quadruped(tmp_path / "neg.toml", tmp_path / "neg")


def test_a_variants_gait_table_is_its_descriptions_gait_block(tmp_path):
    """``[gait]`` of a parameters file (e.g. ``wbc-modes design --check``'s take-off proposal) becomes the
    description's ``gait`` block, which the presets made for the robot follow; ``load`` checks its entries."""
    from wbc_modes.control.presets import preset

    (tmp_path / "g.toml").write_text("[shank]\nlength = 0.14\n[gait]\ntakeoff_feasibility = true\n")
    desc = robots.load(robots.generate_elastic_quadruped(tmp_path / "g.toml", tmp_path / "g"))
    assert desc.gait == {"takeoff_feasibility": True}
    assert preset("trot", robot=RobotModel(desc)).contact.takeoff_feasibility
    (tmp_path / "plain.toml").write_text("[shank]\nlength = 0.14\n")
    plain = robots.load(robots.generate_elastic_quadruped(tmp_path / "plain.toml", tmp_path / "plain"))
    assert not preset("trot", robot=RobotModel(plain)).contact.takeoff_feasibility  # the paper's gait block dropped
    (tmp_path / "bad.toml").write_text("[gait]\ntakeoff_feasibility = \"yes\"\n")
    with pytest.raises(RobotDescriptionError, match="takeoff_feasibility.*'yes'"):
        robots.load(robots.generate_elastic_quadruped(tmp_path / "bad.toml", tmp_path / "bad"))
    (tmp_path / "scalar.toml").write_text("gait = 3\n")
    with pytest.raises(RobotDescriptionError, match=r"\[gait\] must be a table"):
        robots.generate_elastic_quadruped(tmp_path / "scalar.toml", tmp_path / "scalar")


def test_package_names_still_load_and_bad_paths_are_named(tmp_path):
    assert robots.load("elastic_quadruped") is robots.load("elastic_quadruped")
    with pytest.raises(RobotDescriptionError, match="unknown robot 'bogus'.*known robots"):
        robots.load("bogus")
    with pytest.raises(RobotDescriptionError, match="no description file"):
        robots.load(tmp_path / "nothing_here")
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "description.json").write_text("{not json")
    with pytest.raises(RobotDescriptionError, match="cannot read robot description"):
        robots.load(tmp_path / "broken")
    (tmp_path / "nourdf").mkdir()
    (tmp_path / "nourdf" / "description.json").write_text(json.dumps({"name": "x", "urdf": "x.urdf"}))
    with pytest.raises(RobotDescriptionError, match="does not exist"):
        robots.load(tmp_path / "nourdf")


def test_cli_accepts_robot_paths_and_keeps_names(variant, capsys):
    # the run verb validates --robot before anything runs: a path is loaded, a bad path is one line
    assert main(["run", "trot", "--robot", str(variant.parent / "missing"), "--no-record"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("wbc-modes: error: robot") and "no description file" in err[0]
    assert main(["design", "--robot", "bogus", "--speeds", "0.5", "1.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown robot 'bogus'" in err[0]
    from sim.cli import _check_robot

    _check_robot(str(variant))  # no error: the path loads
    _check_robot("solo8")
