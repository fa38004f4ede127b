"""robots/: descriptions, the generated URDF (Table II), Solo8 through the same interface (issue 4, item 1)."""

from __future__ import annotations

import dataclasses
import importlib.util
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from wbc_modes.errors import RobotDescriptionError
from wbc_modes.robot import description as robots
from wbc_modes.robot.kinematics import planar_legs

ROOT = robots.HERE


def _generator():
    spec = importlib.util.spec_from_file_location("gen_eq", ROOT / "elastic_quadruped" / "generate_urdf.py")
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def eq():
    return robots.load("elastic_quadruped")


@pytest.fixture(scope="module")
def urdf(eq):
    return ET.parse(eq.urdf).getroot()


def _link(root, name):
    for link in root.iter("link"):
        if link.get("name") == name:
            return link
    raise KeyError(name)


def _joint(root, name):
    for j in root.iter("joint"):
        if j.get("name") == name:
            return j
    raise KeyError(name)


def _xyz(el, tag="origin"):
    return np.array([float(v) for v in el.find(tag).get("xyz").split()])


def test_load_both_robots_and_unknown_name():
    assert set(robots.available()) >= {"elastic_quadruped", "solo8"}
    for name in ("elastic_quadruped", "solo8"):
        d = robots.load(name)
        assert Path(d.urdf).is_file()
        assert d.base_joints == ("base_x", "base_z", "base_pitch")
        assert len(d.joint_names) == 8
    with pytest.raises(RobotDescriptionError, match="known robots.*elastic_quadruped.*solo8"):
        robots.load("anymal")


def test_committed_urdf_is_the_generators_output(eq):
    gen = _generator()
    assert Path(eq.urdf).read_text() == gen.build_urdf(gen.load_parameters()), \
        "elastic_quadruped.urdf is stale or hand-edited: run robots/elastic_quadruped/generate_urdf.py"


def test_table_ii_masses_and_inertias(urdf):
    def inertial(name):
        el = _link(urdf, name).find("inertial")
        return float(el.find("mass").get("value")), float(el.find("inertia").get("iyy")), _xyz(el)

    assert inertial("trunk")[:2] == (1.25, 7e-3)
    total = 1.25
    for leg in robots.LEG_NAMES:
        assert inertial(f"{leg}_shoulder")[:2] == (0.636, 1.5e-3)
        m, iyy, com = inertial(f"{leg}_thigh")
        assert (m, iyy) == (0.124, 5e-4) and np.allclose(com, [0, 0, -0.06])
        m2, iyy2, com2 = inertial(f"{leg}_shank")
        assert (m2, iyy2) == (0.060, 1e-4) and np.allclose(com2, [0, 0, -0.06])
        assert inertial(f"{leg}_foot")[0] == 0.0
        total += 0.636 + 0.124 + 0.060
    assert total == pytest.approx(4.53)
    # every link has an explicit inertial (PyBullet would give 1 kg to the virtual ones otherwise)
    for link in urdf.iter("link"):
        assert link.find("inertial") is not None, link.get("name")
    for v in ("planar_world", "base_x_link", "base_z_link"):
        assert inertial(v)[0] == 0.0


def test_geometry_hips_links_and_collisions(eq, urdf):
    for leg in robots.LEG_NAMES:
        end = 1 if leg[0] == "F" else -1
        assert _xyz(_joint(urdf, f"{leg}_shoulder_fixed"))[[0, 2]] == pytest.approx([end * 0.165, 0.0])
        assert _xyz(_joint(urdf, f"{leg}_knee"))[[0, 2]] == pytest.approx([0.0, -0.12])
        assert _xyz(_joint(urdf, f"{leg}_foot_fixed"))[[0, 2]] == pytest.approx([0.0, -0.12])
        foot = _link(urdf, f"{leg}_foot").find("collision/geometry/sphere")
        assert float(foot.get("radius")) == pytest.approx(0.005)  # 1 cm diameter (Fig. 9)
        assert _link(urdf, f"{leg}_shank").find("collision/geometry/sphere") is not None  # knee collides
        for j in (f"{leg}_hip", f"{leg}_knee"):
            assert _joint(urdf, j).find("axis").get("xyz") == "0 -1 0"
    assert _link(urdf, "trunk").find("collision/geometry/box") is not None
    assert eq.foot_radius == 0.005
    # planar base: prismatic x, prismatic z, revolute pitch about -y (phi > 0 nose up)
    kinds = [(j.get("type"), j.find("axis").get("xyz")) for j in
             (_joint(urdf, n) for n in ("base_x", "base_z", "base_pitch"))]
    assert kinds == [("prismatic", "1 0 0"), ("prismatic", "0 0 1"), ("revolute", "0 -1 0")]


def test_legs_are_one_design_mirrored(eq):
    legs = planar_legs(eq)
    assert legs["FL"] == dataclasses.replace(legs["FR"], name="FL")
    assert legs["HL"] == dataclasses.replace(legs["HR"], name="HL")
    f, h = legs["FL"], legs["HL"]
    assert f.hip == pytest.approx((0.165, 0.0)) and h.hip == pytest.approx((-0.165, 0.0))
    assert f.lengths == pytest.approx((0.12, 0.12))
    assert not f.knee_forward and h.knee_forward


def test_metadata_gait_groups_q_fix_and_limits(eq):
    assert eq.leg_names == ("FL", "FR", "HL", "HR")
    assert eq.joint_names == ("FL_hip", "FL_knee", "FR_hip", "FR_knee", "HL_hip", "HL_knee", "HR_hip", "HR_knee")
    assert eq.foot_frames == ("FL_foot", "FR_foot", "HL_foot", "HR_foot")
    assert eq.gaits["trot"] == (("FL", "HR"), ("FR", "HL"))
    assert eq.gaits["pronk"] == (("FL", "FR", "HL", "HR"),)
    assert {frozenset(p) for p in eq.diagonal_pairs} == {frozenset(g) for g in eq.gaits["trot"]}
    assert eq.q_fix_pair == (1.2, -1.4, -1.0, 1.6)  # §VI-B: [hind hip, hind knee, front hip, front knee]
    assert eq.q_fix["HR"] == (1.2, -1.4) and eq.q_fix["FL"] == (-1.0, 1.6)
    assert len(eq.q_fix_joints()) == 8 and eq.torque_limit_vector() == [10.0] * 8
    assert eq.leg_joint_indices(["HR", "FL"]) == [6, 7, 0, 1]
    assert eq.pair_of("FL") == ("HR", "FL")
    with pytest.raises(RobotDescriptionError, match="unknown leg 'XX'"):
        eq.check_legs(["XX"])


def test_q_fix_matches_the_knee_directions_and_retracts(eq):
    """q_fix's knee signs are those of the documented knee directions, and it lifts the feet."""
    legs = planar_legs(eq)
    for name, (hip, knee) in eq.q_fix.items():
        leg = legs[name]
        # the knee's branch: knee angle < 0 <=> knee forward (counter-clockwise positive joints)
        assert (leg.sigma * knee < 0) == leg.knee_forward
        foot, _ = leg.fk(np.array([hip, knee]))
        knee_pt = np.array(leg.hip) + np.array([np.sin(hip), -np.cos(hip)]) * 0.12
        line_x = leg.hip[0] + (foot[0] - leg.hip[0]) * (knee_pt[1] - leg.hip[1]) / (foot[1] - leg.hip[1])
        assert (knee_pt[0] > line_x) == leg.knee_forward  # knee on the documented side of hip-foot line
        # retracted: foot clearly above the standing foot height (hip-to-foot height < 0.1776 m)
        assert -foot[1] < 0.17
        # and its IK branch reproduces q_fix
        assert leg.ik(foot) == pytest.approx([hip, knee])


def test_solo8_through_the_same_interface():
    d = robots.load("solo8")
    root = ET.parse(d.urdf).getroot()
    assert _joint(root, "base_pitch").find("child").get("link") == "base_link"
    assert d.joint_names == ("FL_HFE", "FL_KFE", "FR_HFE", "FR_KFE", "HL_HFE", "HL_KFE", "HR_HFE", "HR_KFE")
    legs = planar_legs(d)
    assert legs["FL"].sigma == -1.0  # Solo's joints rotate about +y
    assert legs["FL"].hip == pytest.approx((0.19, 0.0)) and legs["FL"].lengths == pytest.approx((0.16, 0.16))
    for name, (hip, knee) in d.q_fix.items():  # same physical retraction as the elastic quadruped
        assert (legs[name].sigma * knee < 0) == legs[name].knee_forward
    # mesh paths were made absolute and exist
    meshes = [m.get("filename") for m in root.iter("mesh")]
    assert meshes and all(Path(m).is_file() for m in meshes)


def test_an_example_robot_data_robot_with_locked_joints_loads_in_the_plane():
    """``locked_joints`` (A1's hip abduction): the wrapper fixes them, so the planar model has the base and the
    eight sagittal joints; a link without an ``<inertial>`` (A1's root ``base``) gets an explicit zero one, so
    PyBullet's mass is the URDF's (it gives such a link 1 kg) and equals Pinocchio's; a joint to lock that the
    file does not have is named."""
    import json

    import pybullet as p

    from wbc_modes.robot.model import RobotModel

    fix = Path(__file__).resolve().parents[1] / "fixtures" / "a1_planar"
    desc = robots.load(str(fix))
    robot = RobotModel(desc)
    names = [robot.model.names[i] for i in range(1, robot.model.njoints)]
    assert names[:3] == ["base_x", "base_z", "base_pitch"] and len(names) == 11
    assert not any("hip_joint" in n for n in names)
    mass = sum(robot.model.inertias[i].mass for i in range(robot.model.njoints))
    assert mass == pytest.approx(desc.total_mass, abs=1e-9)
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(desc.urdf, useFixedBase=True, physicsClientId=cid)
        pb = sum(p.getDynamicsInfo(body, j, physicsClientId=cid)[0] for j in range(-1, p.getNumJoints(body, physicsClientId=cid)))
    finally:
        p.disconnect(cid)
    assert pb == pytest.approx(mass, abs=1e-9)
    assert all(robot.legs[n].lengths == pytest.approx((0.2, 0.2)) for n in desc.leg_names)
    bad = json.loads((fix / "description.json").read_text())
    bad["locked_joints"] = ["FL_hip_joint", "FL_ankle_joint"]
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "description.json").write_text(json.dumps(bad))
        with pytest.raises(robots.RobotDescriptionError, match="FL_ankle_joint"):
            robots.load(tmp)
