"""The Rerun recorder: a recording read back from the ``.rrd`` file equals the simulator's own log —
entity paths and values of every channel kind — after a normal run, a run whose scenario raises
mid-way, and a run interrupted mid-way (KeyboardInterrupt from the scenario's step).

``FakeScenario`` (also used by ``test_runner.py`` and ``test_cli.py``) is a test double of the
:class:`~sim.scenarios.base.Scenario` contract whose every value is a known function of the tick, so
the runner's log can be checked independently of the recorder.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sim.scenarios.base import ChannelSpec, Scenario, ScenarioConfig

FAKE_CHANNELS: dict[str, ChannelSpec] = {
    "energy/E": ChannelSpec("scalar", unit="J", group="energy"),
    "energy/E_d": ChannelSpec("scalar", unit="J", group="energy"),
    "trunk/x_b": ChannelSpec("vector", names=("x", "z", "phi"), unit="m, rad", group="trunk"),
    "control/u_p": ChannelSpec(
        "vector", names=("alpha_h", "r_h", "alpha_f", "r_f"), unit="N, Nm", group="control"
    ),
    "control/qp_status": ChannelSpec("scalar", group="control"),
    "scene/robot/trunk": ChannelSpec("transform", every=10, group="scene"),
    "scene/robot/FL_shank": ChannelSpec("transform", every=10, group="scene"),
    "scene/grf": ChannelSpec("arrows", unit="N", every=5, group="scene"),
    "scene/com": ChannelSpec("points", unit="m", every=10, group="scene"),
    "scene/feet": ChannelSpec("points", unit="m", every=10, group="scene"),  # filled every 10th frame only
    "phase": ChannelSpec("text", group="phase"),
}


def fake_values(k: int) -> dict[str, Any]:
    """The frame of tick ``k`` (pure function of k)."""
    t = (k + 1) * 1e-3
    s = math.sin(7.0 * t)
    n_contacts = (k // 50) % 3  # 0, 1 or 2 feet in contact: ragged arrows
    grf = np.array([[0.1 * j, 0.0, 0.0, 2.0 * s, 0.0, 40.0 + j + 10.0 * s] for j in range(n_contacts)])
    half = 0.5 * 0.1 * s
    frame: dict[str, Any] = {
        "energy/E": 14.0 + s,
        "energy/E_d": 14.0,
        "trunk/x_b": np.array([0.8 * t, 0.2 + 0.02 * s, 0.01 * s]),
        "control/u_p": np.array([s, -s, 2 * s, 0.5]),
        "control/qp_status": float(k % 4 == 0),
        "scene/robot/trunk": np.array(
            [0.8 * t, 0.0, 0.2 + 0.02 * s, 0.0, math.sin(half), 0.0, math.cos(half)]
        ),
        "scene/robot/FL_shank": np.array([0.8 * t + 0.1, 0.05, 0.1, 0.0, 0.0, 0.0, 1.0]),
        "scene/grf": grf.reshape(-1, 6),
        "scene/com": np.array([[0.8 * t, 0.0, 0.2 + 0.02 * s]]),
        "phase": "stance" if (k // 200) % 2 == 0 else "flight",
    }
    if k % 10 == 7:  # a scenario computing the scene only every 10th frame, at an offset
        frame["scene/feet"] = np.array([[0.8 * t + 0.16, 0.0, 0.0], [0.8 * t - 0.16, 0.0, 0.01 * s]])
    if k % 3 == 1:  # a frame may hold only a subset of the channels
        del frame["control/qp_status"]
    return frame


class FakeScenario(Scenario):
    """Test double: 1 kHz frames of known values on every channel kind.

    Options: ``fail_at`` (raise ``RuntimeError`` in that tick's step), ``interrupt_at`` (raise
    ``KeyboardInterrupt``), ``fall_at`` (stop with ``fell = True``), ``sleep`` (busy-wait seconds per step).
    """

    name = "fake"
    energy_range = (8.8, 20.0)

    def __init__(self, config: ScenarioConfig) -> None:
        super().__init__(config)
        if not (config.duration > 0):
            raise ValueError("duration")
        self.k = -1
        self.n_steps = int(round(config.duration / 1e-3))
        self.fell = False
        self.opts = dict(config.options)

    @property
    def time(self) -> float:
        return (self.k + 1) * 1e-3

    @property
    def frame_dt(self) -> float:
        return 1e-3

    def channels(self) -> dict[str, ChannelSpec]:
        return dict(FAKE_CHANNELS)

    def step(self) -> bool:
        nxt = self.k + 1
        if nxt == self.opts.get("fail_at"):
            raise RuntimeError(f"boom at tick {nxt}")
        if nxt == self.opts.get("interrupt_at"):
            raise KeyboardInterrupt
        if self.opts.get("sleep"):
            import time as _time

            end = _time.perf_counter() + float(self.opts["sleep"])
            while _time.perf_counter() < end:
                pass
        self.k = nxt
        if nxt + 1 == self.opts.get("fall_at"):
            self.fell = True
            return False
        return self.k + 1 < self.n_steps

    def frame(self) -> dict[str, Any]:
        return fake_values(self.k)

    def summary(self) -> dict[str, Any]:
        return {
            "fell": self.fell,
            "fall_reason": "test fall" if self.fell else None,
            "mean_energy": 14.0,
            "energy_d": self.config.energy,
            "steps": self.k + 1,
        }


# ----------------------------------------------------------------------------------------------- helpers
def assert_recording_matches_log(
    rrd: Path, log: Any, n_ticks: int, *, every_channel_filled: bool = True
) -> None:
    """Every channel of the runner's log (decimated as the recorder does) equals the .rrd content."""
    from sim.recording import read_rrd

    data = read_rrd(rrd)
    for path, chlog in log.items():
        if not every_channel_filled and len(chlog) == 0:
            assert "/" + path.strip("/") not in data or len(data["/" + path.strip("/")].time) == 0
            continue
        assert len(chlog) > 0, path
        if every_channel_filled:
            assert max(chlog.frames) >= n_ticks - 10
        dec = chlog.decimated()
        ep = "/" + path.strip("/")
        assert ep in data, f"{ep} missing from the recording; has {sorted(data)}"
        ent = data[ep]
        np.testing.assert_allclose(ent.time, dec.times, atol=1e-9, err_msg=ep)
        kind = chlog.spec.kind
        if kind in ("scalar", "vector"):
            np.testing.assert_allclose(ent.scalars, np.asarray(dec.values), rtol=0, atol=1e-12, err_msg=ep)
        elif kind == "transform":
            vals = np.asarray(dec.values)
            np.testing.assert_allclose(ent["translation"], vals[:, :3], atol=1e-6, err_msg=ep)
            np.testing.assert_allclose(ent["quaternion"], vals[:, 3:7], atol=1e-6, err_msg=ep)
        elif kind == "arrows":
            origins, vectors = ent["origins"], ent["vectors"]
            assert len(origins) == len(dec.values)
            for o, v, want in zip(origins, vectors, dec.values, strict=True):
                want = np.asarray(want).reshape(-1, 6)
                if len(want) == 0:
                    assert o is None or np.size(o) == 0
                    continue
                np.testing.assert_allclose(np.reshape(o, (-1, 3)), want[:, :3], atol=1e-5, err_msg=ep)
                np.testing.assert_allclose(
                    np.reshape(v, (-1, 3)), want[:, 3:], rtol=1e-5, atol=1e-4, err_msg=ep
                )
        elif kind == "points":
            pos = np.asarray(ent["positions"]).reshape(len(dec.values), -1, 3)
            np.testing.assert_allclose(
                pos, np.asarray(dec.values).reshape(len(dec.values), -1, 3), atol=1e-6, err_msg=ep
            )
        elif kind == "text":
            assert list(ent["text"]) == list(dec.values), ep


def check_log_against_truth(log: Any, n_ticks: int) -> None:
    """The runner's own log holds exactly the fake's frames 0..n_ticks-1 (independent of the recorder)."""
    for path, chlog in log.items():
        want = [(k, fake_values(k)[path]) for k in range(n_ticks) if path in fake_values(k)]
        assert chlog.frames == [k for k, _ in want], path
        for (_, v), got in zip(want, chlog.values, strict=True):
            if isinstance(v, str):
                assert got == v
            else:
                np.testing.assert_array_equal(np.asarray(got), np.asarray(v, dtype=float))


def run_fake(tmp_path: Path, **options: Any) -> tuple[Any, Path, Any]:
    from sim.runner import Runner

    cfg = ScenarioConfig("fake", energy=14.0, duration=3.0, options=options)
    rrd = tmp_path / "fake.rrd"
    runner = Runner(
        FakeScenario(cfg), record=rrd, json_path=tmp_path / "fake.json", progress=False, flush_every=700
    )
    return runner, rrd, tmp_path / "fake.json"


# ------------------------------------------------------------------------------------------------- tests
def test_normal_run_recording_equals_log(tmp_path: Path) -> None:
    runner, rrd, _ = run_fake(tmp_path)
    result = runner.run()
    assert result.summary["ticks"] == 3000
    check_log_against_truth(result.log, 3000)
    assert_recording_matches_log(rrd, result.log, 3000)


def test_every_decimates_the_scene_channels(tmp_path: Path) -> None:
    """Independent of the log's own decimation: which frames each 3-D channel keeps."""
    from sim.recording import read_rrd

    runner, rrd, _ = run_fake(tmp_path)
    runner.run()
    data = read_rrd(rrd)
    np.testing.assert_allclose(
        data["/scene/robot/trunk"].time, (np.arange(0, 3000, 10) + 1) * 1e-3, atol=1e-9
    )
    np.testing.assert_allclose(data["/scene/grf"].time, (np.arange(0, 3000, 5) + 1) * 1e-3, atol=1e-9)
    # filled only at frames 7, 17, 27...: all of them are kept
    np.testing.assert_allclose(data["/scene/feet"].time, (np.arange(7, 3000, 10) + 1) * 1e-3, atol=1e-9)
    assert len(data["/energy/E"].time) == 3000
    assert list(data["/phase"]["text"]) == ["stance", "flight"] * 7 + ["stance"]


def test_scenario_raising_midway_keeps_everything_before(tmp_path: Path) -> None:
    from wbc_modes.errors import SimulationError, WbcModesError

    runner, rrd, _ = run_fake(tmp_path, fail_at=1234)
    with pytest.raises(SimulationError, match="boom at tick 1234") as info:
        runner.run()
    assert isinstance(info.value, WbcModesError)
    assert runner.summary["ticks"] == 1234
    check_log_against_truth(runner.log, 1234)
    assert_recording_matches_log(rrd, runner.log, 1234)


def test_keyboard_interrupt_midway_keeps_everything_before(tmp_path: Path) -> None:
    runner, rrd, _ = run_fake(tmp_path, interrupt_at=1501)
    with pytest.raises(KeyboardInterrupt):
        runner.run()
    assert runner.summary["interrupted"] is True
    check_log_against_truth(runner.log, 1501)
    assert_recording_matches_log(rrd, runner.log, 1501)


def test_recorder_writes_blueprint_series_names_and_force_scale(tmp_path: Path) -> None:
    import rerun.chunk as rc

    from sim.recording import Recorder, read_rrd

    path = tmp_path / "bp.rrd"
    with Recorder(path, FAKE_CHANNELS, force_scale=0.01) as rec:
        for k in range(20):
            rec.append(k, (k + 1) * 1e-3, fake_values(k))
    reader = rc.RrdReader(str(path))
    assert len(reader.recordings()) == 1
    assert len(reader.blueprints()) == 1  # the default layout travels with the file
    data = read_rrd(path)
    assert data["/trunk/x_b"].static["names"] == ["x [m, rad]", "z [m, rad]", "phi [m, rad]"]
    assert data["/control/u_p"].static["names"] == ["alpha_h [N]", "r_h [Nm]", "alpha_f [N]", "r_f [Nm]"]
    assert data["/control/qp_status"].static["names"] == ["qp_status"]
    assert data["/energy/E"].static["names"] == ["E [J]"]
    assert data["/scene/grf"].static["vector_scale"] == pytest.approx([0.01])
    assert "/scene/robot/trunk/shape" in data  # primitive shape when no URDF
    assert "/scene/com/trail" in data  # the COM path


def test_recorder_is_closed_by_context_manager_and_idempotent(tmp_path: Path) -> None:
    from sim.recording import Recorder
    from wbc_modes.errors import SimulationError

    rec = Recorder(tmp_path / "c.rrd", FAKE_CHANNELS)
    with rec:
        rec.append(0, 1e-3, fake_values(0))
    assert rec.closed
    rec.close()  # second close: no-op
    with pytest.raises(SimulationError, match="closed"):
        rec.append(1, 2e-3, fake_values(1))


def test_recorder_rejects_undeclared_path_and_bad_shape(tmp_path: Path) -> None:
    from sim.recording import Recorder
    from wbc_modes.errors import SimulationError

    with Recorder(tmp_path / "bad.rrd", FAKE_CHANNELS) as rec:
        with pytest.raises(SimulationError, match="not a declared channel"):
            rec.append(0, 1e-3, {"nope/x": 1.0})
        with pytest.raises(SimulationError, match="trunk/x_b"):
            rec.append(0, 1e-3, {"trunk/x_b": [1.0, 2.0]})


def test_recorder_rejects_unwritable_path(tmp_path: Path) -> None:
    from sim.recording import Recorder

    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OSError, match="cannot write"):
        Recorder(blocker / "sub" / "x.rrd", FAKE_CHANNELS)


def test_recorder_attaches_urdf_visuals_to_links(tmp_path: Path) -> None:
    from sim.recording import Recorder, read_rrd

    urdf = tmp_path / "r.urdf"
    urdf.write_text(
        """<robot name="r">
          <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
          <link name="trunk"><visual><origin xyz="0 0 0.01" rpy="0 0 0"/>
            <geometry><box size="0.33 0.1 0.05"/></geometry><material name="grey"/></visual></link>
          <joint name="knee" type="fixed"><parent link="trunk"/><child link="FL_shank"/></joint>
          <link name="FL_shank"><visual><geometry><cylinder radius="0.01" length="0.16"/></geometry></visual>
            <visual><origin xyz="0 0 -0.08"/><geometry><sphere radius="0.005"/></geometry></visual></link>
        </robot>"""
    )
    with Recorder(tmp_path / "u.rrd", FAKE_CHANNELS, urdf=urdf) as rec:
        rec.append(0, 1e-3, fake_values(0))
    data = read_rrd(tmp_path / "u.rrd")
    trunk = data["/scene/robot/trunk/visual_0"].static
    assert trunk["half_sizes"][0] == pytest.approx([0.165, 0.05, 0.025])
    assert trunk["translation"][0] == pytest.approx([0.0, 0.0, 0.01])
    assert trunk["colors"] == [0x808080FF]  # the named material's rgba 0.5 0.5 0.5 1
    shank = data["/scene/robot/FL_shank/visual_0"].static
    assert shank["radii"] == pytest.approx([0.01]) and shank["lengths"] == pytest.approx([0.16])
    foot = data["/scene/robot/FL_shank/visual_1"].static
    assert foot["half_sizes"][0] == pytest.approx([0.005] * 3)
    assert foot["translation"][0] == pytest.approx([0.0, 0.0, -0.08])
    assert "/scene/robot/FL_shank/shape" not in data  # no stand-in ellipsoid when the URDF has shapes


def test_recorder_rejects_a_urdf_pinocchio_cannot_load(tmp_path: Path) -> None:
    from sim.recording import Recorder
    from wbc_modes.errors import SimulationError

    urdf = tmp_path / "two_roots.urdf"
    urdf.write_text('<robot name="r"><link name="a"/><link name="b"/></robot>')
    with pytest.raises(SimulationError, match="two_roots.urdf"):
        Recorder(tmp_path / "x.rrd", FAKE_CHANNELS, urdf=urdf)
    with pytest.raises(SimulationError, match="no such file"):
        Recorder(tmp_path / "x.rrd", FAKE_CHANNELS, urdf=tmp_path / "missing.urdf")


PLANAR_URDF = """<robot name="planar">
  <link name="world"/>
  <joint name="base_x" type="prismatic"><parent link="world"/><child link="bx"/><axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" effort="0" velocity="10"/></joint>
  <link name="bx"/>
  <joint name="base_z" type="prismatic"><parent link="bx"/><child link="bz"/><axis xyz="0 0 1"/>
    <limit lower="-10" upper="10" effort="0" velocity="10"/></joint>
  <link name="bz"/>
  <joint name="base_pitch" type="revolute"><parent link="bz"/><child link="trunk"/>
    <axis xyz="0 -1 0"/><limit lower="-7" upper="7" effort="0" velocity="10"/></joint>
  <link name="trunk"><visual><geometry><box size="0.3 0.1 0.04"/></geometry></visual></link>
  <joint name="hip_fixed" type="fixed"><parent link="trunk"/><child link="shoulder"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/></joint>
  <link name="shoulder"/>
  <joint name="hip" type="revolute"><parent link="shoulder"/><child link="thigh"/><axis xyz="0 -1 0"/>
    <limit lower="-7" upper="7" effort="0" velocity="10"/></joint>
  <link name="thigh"><visual><origin xyz="0 0 -0.1"/>
    <geometry><cylinder radius="0.01" length="0.2"/></geometry>
    </visual></link>
  <joint name="foot_fixed" type="fixed"><parent link="thigh"/><child link="foot"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/></joint>
  <link name="foot"><visual><geometry><sphere radius="0.01"/></geometry></visual></link>
</robot>"""


def _rot_y(a: float) -> np.ndarray:
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def test_urdf_links_are_moved_by_the_joint_states(tmp_path: Path) -> None:
    """A vector channel ``.../q`` named by URDF joints moves the URDF's links (batched forward kinematics)."""
    from sim.recording import Recorder, read_rrd

    urdf = tmp_path / "planar.urdf"
    urdf.write_text(PLANAR_URDF)
    channels = {
        "joints/q": ChannelSpec("vector", names=("base_x", "base_z", "base_pitch", "hip"), unit="m, rad")
    }
    qs = [np.array([0.01 * k, 0.2 + 0.001 * k, 0.02 * k, -0.03 * k]) for k in range(250)]
    with Recorder(tmp_path / "urdf.rrd", channels, urdf=urdf, urdf_every=10, flush_every=64) as rec:
        for k, q in enumerate(qs):
            rec.append(k, (k + 1) * 1e-3, {"joints/q": q})
    data = read_rrd(tmp_path / "urdf.rrd")
    foot, trunk = data["/scene/robot/foot"], data["/scene/robot/trunk"]
    np.testing.assert_allclose(foot.time, (np.arange(0, 250, 10) + 1) * 1e-3, atol=1e-9)
    for row, k in enumerate(range(0, 250, 10)):
        x, z, phi, qh = qs[k]
        want_trunk = np.array([x, 0.0, z])
        want_foot = (
            want_trunk + _rot_y(-phi) @ np.array([0.1, 0, 0]) + _rot_y(-(phi + qh)) @ np.array([0, 0, -0.2])
        )
        np.testing.assert_allclose(trunk["translation"][row], want_trunk, atol=1e-6)
        np.testing.assert_allclose(foot["translation"][row], want_foot, atol=1e-6)
        qx, qy, qz, qw = foot["quaternion"][row]
        assert abs(abs(qw) - math.cos((phi + qh) / 2)) < 1e-6 and abs(qx) < 1e-6 and abs(qz) < 1e-6
    assert data["/scene/robot/trunk/visual_0"].static["half_sizes"][0] == pytest.approx([0.15, 0.05, 0.02])
    assert "/scene/robot/thigh/visual_0" in data and "/scene/robot/foot/visual_0" in data
    assert len(data["/joints/q"].time) == 250


def test_recorder_left_open_is_closed_at_exit(tmp_path: Path) -> None:
    """A recorder never closed by its user is flushed and finalised by the atexit hook."""
    import subprocess
    import sys
    import textwrap

    from sim.recording import read_rrd

    path = tmp_path / "atexit.rrd"
    code = textwrap.dedent(f"""
        from sim.recording import Recorder
        from sim.scenarios.base import ChannelSpec
        rec = Recorder({str(path)!r}, {{"energy/E": ChannelSpec("scalar", unit="J")}}, flush_every=1000)
        for k in range(123):
            rec.append(k, (k + 1) * 1e-3, {{"energy/E": float(k)}})
        # no close(): 123 rows are still in the buffer when the interpreter exits
    """)
    repo = Path(__file__).resolve().parents[2]
    proc = subprocess.run([sys.executable, "-c", code], cwd=repo, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    data = read_rrd(path)
    np.testing.assert_array_equal(data["/energy/E"].scalars, np.arange(123.0))


def _f32_tol(x: np.ndarray) -> np.ndarray:
    """1e-9 beyond the float32 rounding a .rrd applies (rerun stores translations and quaternions as f32)."""
    return 1e-9 + np.spacing(np.abs(np.asarray(x)).astype(np.float32)).astype(float)


def _canonical(quat: np.ndarray) -> np.ndarray:
    """Quaternions ``[..., 4]`` (x, y, z, w) with w >= 0 (q and -q are the same rotation)."""
    return np.where(quat[..., 3:4] < 0, -quat, quat)


def test_robot_link_poses_equal_pinocchio_and_pybullet(tmp_path: Path) -> None:
    """The link transforms read back from the .rrd are the world poses of the links at the recorded q:
    Pinocchio's frame placements (to the float32 the file stores) and PyBullet's link frames (PyBullet
    computes them in float32 itself: ~1e-8 m from Pinocchio here, hence 1e-7)."""
    import pinocchio as pin
    import pybullet as pb

    from sim.recording import Recorder, read_rrd
    from sim.recording.scene import UrdfScene
    from sim.world import PyBulletWorld
    from wbc_modes.robot import description as robots

    desc = robots.load("elastic_quadruped")
    names = tuple(desc.all_joint_names)
    rng = np.random.default_rng(3)
    base = np.array([0.3, 0.25, 0.2, 0.4, -0.9, -0.3, 0.7, 0.5, -1.1, 0.1, 0.6])
    qs = base + rng.uniform(-0.4, 0.4, size=(9, len(names)))
    channels = {"state/q": ChannelSpec("vector", names=names, unit="m, m, rad")}
    with Recorder(tmp_path / "robot.rrd", channels, urdf=desc.urdf, urdf_every=1, flush_every=4) as rec:
        for k, q in enumerate(qs):
            rec.append(k, (k + 1) * 1e-3, {"state/q": q})
    data = read_rrd(tmp_path / "robot.rrd")

    model = pin.buildModelFromUrdf(desc.urdf)
    pdata = model.createData()
    links = [f.name for f in model.frames if f.type == pin.FrameType.BODY and f.name != "planar_world"]
    drawn = [link for link in links if f"/scene/robot/{link}" in data]
    # every link with a visual in the URDF is drawn: trunk, and per leg shoulder, thigh, shank, foot
    assert len(drawn) == 17 and "trunk" in drawn and "HR_foot" in drawn
    want = {link: np.empty((len(qs), 7)) for link in drawn}
    for k, q in enumerate(qs):
        qp = np.zeros(model.nq)
        for name, v in zip(names, q, strict=True):
            qp[model.joints[model.getJointId(name)].idx_q] = v
        pin.framesForwardKinematics(model, pdata, qp)
        for link in drawn:
            M = pdata.oMf[model.getFrameId(link)]
            want[link][k] = np.r_[M.translation, pin.Quaternion(M.rotation).coeffs()]

    with PyBulletWorld(desc, springs=None) as world:
        cid = world._cid
        index = {
            pb.getJointInfo(world.body, i, physicsClientId=cid)[12].decode(): i
            for i in range(pb.getNumJoints(world.body, physicsClientId=cid))
        }
        bullet = {link: np.empty((len(qs), 7)) for link in drawn}
        for k, q in enumerate(qs):
            world.reset(q)
            for link in drawn:
                s = pb.getLinkState(
                    world.body, index[link], computeForwardKinematics=True, physicsClientId=cid
                )
                bullet[link][k] = np.r_[s[4], s[5]]

    scene = UrdfScene(desc.urdf)
    poses = scene.link_poses(names, qs)  # the recorder's float64 poses, before storage
    for link in drawn:
        ent = data[f"/scene/robot/{link}"]
        np.testing.assert_allclose(ent.time, (np.arange(len(qs)) + 1) * 1e-3, atol=1e-9)
        got = np.c_[ent["translation"], _canonical(ent["quaternion"])]
        ref = np.c_[want[link][:, :3], _canonical(want[link][:, 3:])]
        assert np.all(np.abs(got - ref) <= _f32_tol(ref)), link
        ours = poses[:, scene.links.index(link)]
        np.testing.assert_allclose(
            np.c_[ours[:, :3], _canonical(ours[:, 3:])], ref, rtol=0, atol=1e-12, err_msg=link
        )
        pyb = np.c_[bullet[link][:, :3], _canonical(bullet[link][:, 3:])]
        np.testing.assert_allclose(got, pyb, rtol=0, atol=1e-7, err_msg=link)
        np.testing.assert_allclose(ref, pyb, rtol=0, atol=1e-7, err_msg=link)
