"""Disturbance configs (parsing, validation) and each mechanism acting in PyBullet; recovery time."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest

from sim.disturbances import REALISTIC_NOISE, Actuator, Disturbances, PushSchedule, Sensor, apply_mismatch
from sim.robustness import recovery_time, recovery_times
from sim.terrain import Terrain
from sim.world import PyBulletWorld, WorldConfig
from wbc_modes.errors import ParameterError, WbcModesError


# ----------------------------------------------------------------------------------------------- parsing
def test_parse_full_and_as_dict() -> None:
    d = Disturbances.from_options({
        "push": {"impulse_x": 1.5, "t": 2.0, "phase": "random"},
        "pushes": [{"impulse_z": -1.0, "t": 1.0}],
        "mismatch": {"trunk_mass": 1.2, "joint_friction": 0.0},
        "ground": {"mu": 0.5, "terrain": "step", "step_height": -0.02},
        "sensing": {"noise": "realistic", "latency_ms": 2, "torque_limit_factor": 0.8},
    })
    assert [p.t for p in d.pushes] == [1.0, 2.0]  # sorted by time
    assert d.mismatch.trunk_mass == 1.2 and d.mismatch.joint_friction == 0.0 and d.mismatch.active
    assert d.ground.step_height == -0.02 and d.sensing.noise == REALISTIC_NOISE
    assert d.sensing.latency_steps(1e-3) == 2
    out = d.as_dict()
    assert out["mismatch"] == {"trunk_mass": 1.2, "joint_friction": 0.0}
    assert out["ground"] == {"mu": 0.5, "terrain": "step", "step_height": -0.02}
    assert Disturbances.from_options(None) == Disturbances() and not Disturbances().active
    assert Disturbances().as_dict() == {}


@pytest.mark.parametrize("options, needle", [
    ({"pushes": [{"impulse_x": float("nan")}]}, "disturbances.pushes[0].impulse_x"),
    ({"push": {"impulse_x": 1.0, "t": -1.0}}, "disturbances.push.t"),
    ({"push": {"impulse_x": 1.0, "phase": 1.0}}, "disturbances.push.phase"),
    ({"push": {"impulse_x": 1.0, "phase": "sometimes"}}, "disturbances.push.phase"),
    ({"push": {"impulse": 1.0}}, "'impulse'"),
    ({"mismatch": {"trunk_mass": -0.2}}, "disturbances.mismatch.trunk_mass"),
    ({"mismatch": {"k_alpha": float("inf")}}, "disturbances.mismatch.k_alpha"),
    ({"mismatch": {"joint_friction": -1}}, "disturbances.mismatch.joint_friction"),
    ({"mismatch": {"trunk_mass": True}}, "disturbances.mismatch.trunk_mass"),
    ({"mismatch": {"leg_mass": 1.1}}, "'leg_mass'"),
    ({"ground": {"mu": 0.0}}, "disturbances.ground.mu"),
    ({"ground": {"terrain": "lava"}}, "disturbances.ground.terrain"),
    ({"ground": {"terrain": "slope"}}, "disturbances.ground.slope_deg"),
    ({"ground": {"contact_stiffness": "stiff"}}, "disturbances.ground.contact_stiffness"),
    ({"sensing": {"noise": {"joint_q": -1e-3}}}, "disturbances.sensing.noise.joint_q"),
    ({"sensing": {"noise": {"gps": 1.0}}}, "'gps'"),
    ({"sensing": {"torque_limit_factor": 0.0}}, "disturbances.sensing.torque_limit_factor"),
    ({"sensing": {"latency_ms": float("nan")}}, "disturbances.sensing.latency_ms"),
    ({"wind": 3.0}, "'wind'"),
    ([1, 2], "disturbances must be a dict"),
])
def test_bad_options_name_the_value(options: object, needle: str) -> None:
    with pytest.raises(ParameterError) as exc:
        Disturbances.from_options(options)
    assert needle in str(exc.value)
    assert isinstance(exc.value, WbcModesError)


def test_latency_must_be_whole_ticks() -> None:
    s = Disturbances.from_options({"sensing": {"latency_ms": 1.5}}).sensing
    with pytest.raises(ParameterError, match="latency_ms"):
        s.latency_steps(1e-3)


# ----------------------------------------------------------------------------------------------- mechanisms
def _momentum(w: PyBulletWorld) -> np.ndarray:
    n = pb.getNumJoints(w.body, physicsClientId=w._cid)
    states = pb.getLinkStates(w.body, list(range(n)), computeLinkVelocity=1, physicsClientId=w._cid)
    return sum(w.link_dynamics(i)[0] * np.array(s[6]) for i, s in enumerate(states))


@pytest.mark.parametrize("impulse", [(1.0, 0.0), (-2.0, 1.5)])
def test_impulse_changes_momentum(impulse: tuple[float, float]) -> None:
    """World only, robot in the air, no springs or friction: Δp = J + m g dt over the pushed step."""
    with PyBulletWorld("elastic_quadruped", springs=None, config=WorldConfig(joint_friction=0.0)) as w:
        q0 = w.default_q0()
        q0[1] = 1.0
        w.reset(q0)
        m = sum(w.link_dynamics(i)[0] for i in range(pb.getNumJoints(w.body, physicsClientId=w._cid)))
        p0 = _momentum(w)
        w.apply_impulse(impulse)
        w.apply(None)
        dp = _momentum(w) - p0
        assert dp[0] == pytest.approx(impulse[0], abs=2e-3)
        assert dp[2] == pytest.approx(impulse[1] - m * 9.81 * w.dt, abs=2e-3)
        p1 = _momentum(w)
        w.apply(None)  # the force acts over one step only: afterwards gravity alone
        assert (_momentum(w) - p1)[0] == pytest.approx(0.0, abs=1e-3)


def test_mismatch_changes_pybullet_dynamics() -> None:
    with PyBulletWorld("elastic_quadruped") as w:
        m0, i0 = w.link_dynamics("trunk")
        ms0 = w.link_dynamics("FL_shank")[0]
        mm = Disturbances.from_options({"mismatch": {"trunk_mass": 1.2, "shank_mass": 0.8}}).mismatch
        nominal = apply_mismatch(w, Disturbances().mismatch)
        heavy = apply_mismatch(w, mm)
        m1, i1 = w.link_dynamics("trunk")
        assert m1 == pytest.approx(1.2 * m0) and i1 == pytest.approx(1.2 * i0)
        assert w.link_dynamics("FR_shoulder")[0] == pytest.approx(1.2 * 0.636)
        assert w.link_dynamics("FL_shank")[0] == pytest.approx(0.8 * ms0)
        assert heavy["trunk_mass_kg"] == pytest.approx(1.2 * nominal["trunk_mass_kg"])
    with PyBulletWorld("elastic_quadruped") as w:
        nominal = apply_mismatch(w, Disturbances().mismatch)
        big = apply_mismatch(w, Disturbances.from_options({"mismatch": {"trunk_pitch_inertia": 1.5}}).mismatch)
        assert big["trunk_pitch_inertia_kgm2"] == pytest.approx(1.5 * nominal["trunk_pitch_inertia_kgm2"])
        assert w.link_dynamics("trunk")[1][1] == pytest.approx(7e-3 + 0.5 * nominal["trunk_pitch_inertia_kgm2"])


def _ray(w: PyBulletWorld, x: float) -> float:
    hit = pb.rayTest([x, 0.09, 1.0], [x, 0.09, -1.0], physicsClientId=w._cid)[0]
    assert hit[0] == w.ground
    return float(hit[3][2])


@pytest.mark.parametrize("ground", [
    {"terrain": "step", "step_height": 0.02, "x_start": 0.5},
    {"terrain": "step", "step_height": -0.01, "x_start": 0.5},
    {"terrain": "slope", "slope_deg": 3.0, "x_start": 0.5},
    {"terrain": "heightfield", "rms": 0.005, "x_start": 0.5},
])
def test_terrain_is_felt_at_its_height(ground: dict) -> None:
    g = Disturbances.from_options({"ground": ground}).ground
    tr = Terrain(g, seed=3)
    with PyBulletWorld("elastic_quadruped", terrain=tr) as w:
        assert _ray(w, 0.2) == pytest.approx(0.0, abs=1e-6)
        for x in (0.8, 1.23, 1.9):
            assert _ray(w, x) == pytest.approx(tr.height(x), abs=1e-4)
        if g.terrain == "step":
            assert _ray(w, 1.0) == pytest.approx(g.step_height, abs=1e-6)
    if g.terrain == "heightfield":
        xs = np.linspace(0.5, 40.5, 40001)  # the surface, not only the grid points
        assert np.sqrt(np.mean([tr.height(x) ** 2 for x in xs])) == pytest.approx(0.005, rel=0.01)


def test_dropped_robot_stands_on_the_step() -> None:
    """The robot dropped 1 cm onto a 2 cm platform rests its feet 2 cm higher than on the plane."""
    g = Disturbances.from_options({"ground": {"terrain": "step", "step_height": 0.02, "x_start": 0.3}}).ground
    feet = []
    for terrain, x, h in ((None, 0.0, 0.0), (Terrain(g), 1.0, 0.02)):
        with PyBulletWorld("elastic_quadruped", terrain=terrain) as w:
            q0 = w.default_q0()
            q0[0], q0[1] = x, q0[1] + h + 0.01
            w.reset(q0)
            w.apply(None, steps=400)
            st = w.read()
            assert np.all(st.contact) and not st.body_contact
            feet.append(w.robot.foot_positions(st.q, w.desc.leg_names)[:, 1])
    assert feet[1] - feet[0] == pytest.approx(np.full(4, 0.02), abs=2e-4)


def test_latency_delays_the_torque_by_n_steps() -> None:
    act = Actuator(np.full(8, 10.0), steps=3)
    taus = [np.full(8, float(k + 1)) for k in range(6)]
    out = [act(t) for t in taus]
    for k in range(3):
        assert np.all(out[k] == 0.0)
    for k in range(3, 6):
        assert np.all(out[k] == taus[k - 3])
    assert np.all(Actuator(np.full(8, 10.0), 0.5)(np.full(8, 7.0)) == 5.0)  # torque limit x 0.5
    with PyBulletWorld("elastic_quadruped") as w:  # and the world applies what the actuator returns
        act = Actuator(w._limits, steps=2)
        for tau in (np.full(8, 1.0), np.full(8, 2.0), np.full(8, 3.0)):
            w.apply(act(tau))
        assert np.all(w.read().tau_motor == 1.0)


def test_noise_has_the_configured_sigma() -> None:
    sigma = {"joint_q": 1e-3, "trunk_vel": 0.05, "foot_force": 0.5}
    sensor = Sensor(Disturbances.from_options({"sensing": {"noise": sigma}}).sensing, np.random.default_rng(0))
    with PyBulletWorld("elastic_quadruped") as w:
        st = w.read()
    q_before = st.q.copy()
    samples = [sensor(st) for _ in range(5000)]
    dq = np.array([s.q - st.q for s in samples])
    dv = np.array([s.v - st.v for s in samples])
    df = np.array([s.foot_forces - st.foot_forces for s in samples])
    assert np.std(dq[:, 3:]) == pytest.approx(1e-3, rel=0.03)
    assert np.all(dq[:, :3] == 0.0) and np.all(dv[:, 2:] == 0.0)
    assert np.std(dv[:, :2]) == pytest.approx(0.05, rel=0.03)
    assert np.std(df) == pytest.approx(0.5, rel=0.03)
    assert np.all(np.abs(np.mean(dq[:, 3:], axis=0)) < 1e-4)
    assert np.array_equal(st.q, q_before)  # the world's state is not modified


def test_push_schedule_at_time_and_at_phase() -> None:
    d = Disturbances.from_options({"pushes": [{"impulse_x": 1.0, "t": 0.5},
                                              {"impulse_z": 2.0, "t": 1.0, "phase": 0.5}]})
    ps = PushSchedule(d.pushes, np.random.default_rng(0))
    fired = {}
    for k in range(2000):
        t = k * 1e-3
        td = k in (1100, 1400, 1700)  # touch-downs every 0.3 s
        j = ps.update(t, td)
        if j is not None:
            fired[round(t, 3)] = j
    assert fired == {0.5: (1.0, 0.0), 1.55: (0.0, 2.0)}  # 1.4 s + 0.5 x (1.4 - 1.1) s
    assert ps.applied[1]["step_period_s"] == pytest.approx(0.3)


# ----------------------------------------------------------------------------------------------- recovery
def _signals(tau: float, jump: float = 0.1, t_push: float = 1.0) -> tuple[np.ndarray, ...]:
    t = np.arange(0.0, 5.0, 1e-3)
    ed = np.full_like(t, 10.0)
    err = np.where(t >= t_push, jump * np.exp(-(t - t_push) / tau), 0.0)
    pitch = np.radians(1.0) * np.sin(2 * np.pi * 3 * t)  # RMS 0.71 deg: within tolerance
    return t, ed * (1 + err), ed, pitch


def test_recovery_time_of_an_exponential_decay() -> None:
    t, e, ed, ph = _signals(tau=0.2)
    rt = recovery_time(t, e, ed, ph, 1.0, window=1e-3)
    assert rt == pytest.approx(0.2 * math.log(0.1 / 0.02), abs=2e-3)  # error 10 % -> 2 %
    # window 0.3 s of post-push samples: mean = 0.1 tau / w (e^(w/tau) - 1) e^(-s/tau) <= 2 %
    expected = 0.2 * math.log(0.1 * 0.2 / 0.3 * (math.exp(1.5) - 1) / 0.02)
    assert recovery_time(t, e, ed, ph, 1.0, window=0.3) == pytest.approx(expected, abs=2e-3)


def test_recovery_never_and_pitch_criterion() -> None:
    t, e, ed, ph = _signals(tau=10.0)
    assert recovery_time(t, e, ed, ph, 1.0) is None
    t, e, ed, _ = _signals(tau=0.05)
    pitch = np.where(t < 3.0, np.radians(4.0), 0.0)  # tilted until 3 s
    rt = recovery_time(t, e, ed, pitch, 1.0, window=0.01)
    assert rt == pytest.approx(2.0, abs=0.02)
    assert recovery_time(t, e, ed, pitch, 1.0, t_end=3.5) is None  # 0.5 s left: less than hold
    assert recovery_times(t, e, ed, pitch, [1.0, 2.0], window=0.01) == [None, pytest.approx(1.0, abs=0.02)]
    with pytest.raises(ParameterError, match="hold"):
        recovery_time(t, e, ed, pitch, 1.0, hold=0.0)
