"""The pronk's landing-pitch target (wbc_modes.control.landing): the centroidal map's pitch row, the geometric turn
of a flight's swing it predicts, the stance target it gives, the QP task that takes it and the presets' wiring."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from wbc_modes.control.landing import LandingPitch, LandingPitchSettings, NoLanding
from wbc_modes.control.presets import preset
from wbc_modes.control.qp import LandingMomentumTask, QPInputs, QPLayout, TorqueQPProblem, default_stack
from wbc_modes.control.settings import with_overrides
from wbc_modes.errors import ParameterError, QPError
from wbc_modes.robot import description as robots
from wbc_modes.robot.model import RobotModel

DESC = robots.load("elastic_quadruped")
REF = Path(__file__).resolve().parents[1] / "fixtures" / "qp_reference"
INPUT_NAMES = ("M", "nle", "J", "Jdot_v", "f_known", "actuated_idx", "wrench", "tau_max")


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel(DESC)


def _state(robot: RobotModel, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = np.concatenate([[0.1, 0.22, 0.03], np.asarray(DESC.q_fix_joints()) + 0.1 * rng.normal(size=8)])
    return q, rng.normal(size=robot.nv)


def test_settings_are_validated():
    LandingPitchSettings(weight=1.0, min_horizon=0.01)
    for bad in ({"weight": 0.0}, {"weight": -1.0}, {"min_horizon": 0.0}, {"weight": float("nan")}, {"weight": True}):
        with pytest.raises(ParameterError, match="LandingPitchSettings"):
            LandingPitchSettings(**bad)


def test_centroidal_pitch_row_gives_the_angular_momentum_about_the_com(robot):
    q, v = _state(robot)
    a, L, xc, zc = robot.centroidal_pitch(q, v)
    h = pin.computeCentroidalMomentum(robot.model, robot.data, robot._q(q), robot._q(v, "v"))
    assert L == pytest.approx(-h.angular[1], abs=1e-12)  # about -y: phi > 0 nose up
    assert float(a @ v) == pytest.approx(L, abs=1e-12)
    assert a[2] > 0.0 and a[0] == pytest.approx(0.0, abs=1e-12) and a[1] == pytest.approx(0.0, abs=1e-12)
    x, z, _, _ = robot.center_of_mass(q, v)
    assert (xc, zc) == pytest.approx((x, z), abs=1e-12)


def test_the_row_predicts_the_trunk_turn_of_a_momentum_free_swing(robot):
    """With L = 0 held, moving the joints by dq turns the trunk by -a_q dq / a_phi (to first order): integrate a
    swing in small steps, each step's trunk turn from the conservation, and compare with the end-pose formula."""
    q0, _ = _state(robot, 1)
    q1 = q0.copy()
    q1[3:] += 0.2  # every joint forward
    q = q0.copy()
    n = 400
    for k in range(n):
        dq = (q1[3:] - q0[3:]) / n
        a, _, _, _ = robot.centroidal_pitch(q, np.zeros(robot.nv))
        q[2] += -float(a[3:] @ dq) / a[2]
        q[3:] += dq
    a0, _, _, _ = robot.centroidal_pitch(0.5 * (q0 + q1), np.zeros(robot.nv))
    straight = -float(a0[3:] @ (q1[3:] - q0[3:])) / a0[2]
    assert q[2] - q0[2] == pytest.approx(straight, rel=0.05)
    assert abs(straight) > 1e-3


def _landing(robot: RobotModel) -> LandingPitch:
    return LandingPitch(LandingPitchSettings(), robot, tuple(DESC.leg_names), float(DESC.foot_radius))


def test_no_target_before_a_flight_or_in_the_first_half(robot):
    lp = _landing(robot)
    q, v = _state(robot)
    pts = np.array([[-0.2, 0.005], [-0.2, 0.005], [0.2, 0.005], [0.2, 0.005]])
    p_atk = np.array([0.2, 0.19, 0.2, 0.19])
    assert lp.target(0.1, q, v, pts, 0.0, p_atk, 0.1) is None  # no flight measured
    lp.event("takeoff", 0.0)
    lp.event("touchdown", 0.06)
    assert lp.flight_time == pytest.approx(0.06)
    assert lp.target(0.1, q, v, pts, 0.2, p_atk, 0.1) is None  # the trunk behind its feet's midpoint
    assert lp.target(0.1, q, v, pts, 0.0, p_atk, 0.1) is not None
    lp.reset()
    assert lp.flight_time is None


def test_target_is_the_momentum_that_cancels_the_swing_turn(robot):
    lp = _landing(robot)
    lp.event("takeoff", 0.0)
    lp.event("touchdown", 0.05)
    q, v = _state(robot, 2)
    pts = np.array([[-0.2, 0.01], [-0.19, 0.01], [0.21, 0.01], [0.2, 0.01]])
    p_atk = np.array([0.25, 0.19, 0.25, 0.19])
    t_stance = 0.09
    tg = lp.target(0.05 + 0.06, q, v, pts, 0.0, p_atk, t_stance)
    a, L, xc, zc = robot.centroidal_pitch(q, v)
    q_atk = lp.attack_joints(p_atk)
    G = -float(a[3:] @ (q_atk - q[3:])) / a[2]
    L_star = a[2] * (-G - q[2]) / 0.05
    assert tg.momentum == pytest.approx(L_star)
    assert tg.ldot == pytest.approx((L_star - L) / (t_stance - 0.06))
    assert tg.rate_shift == pytest.approx((L_star - L) / a[2])
    rho = float(DESC.foot_radius)
    np.testing.assert_allclose(tg.arms[0::2], -(pts[:, 1] - rho - zc))
    np.testing.assert_allclose(tg.arms[1::2], pts[:, 0] - xc)
    # past its plan the stance spreads the error over min_horizon
    late = lp.target(0.05 + 0.2, q, v, pts, 0.0, p_atk, t_stance)
    assert late.ldot == pytest.approx((L_star - L) / LandingPitchSettings().min_horizon)
    # the attack joints put each leg at its attack configuration
    for leg in DESC.leg_names:
        i = list(DESC.joint_names).index(DESC.legs[leg].hip)
        k = 2 if DESC.legs[leg].end == "front" else 0
        np.testing.assert_allclose(q_atk[i:i + 2], robot.leg_configuration(leg, p_atk[k], p_atk[k + 1]))


def _inputs(name: str = "trot_default") -> QPInputs:
    _, meta = TorqueQPProblem.load(REF / f"{name}.npz")
    return QPInputs(*(meta[f"in_{k}"] for k in INPUT_NAMES))


def test_momentum_task_is_the_squared_rate_error_on_the_contact_forces():
    inp = _inputs()
    n_v, n_c, n_a = inp.M.shape[0], inp.J.shape[0] // 2, len(inp.actuated_idx)
    lay = QPLayout(n_v, n_c, n_a)
    task = LandingMomentumTask(10.0)
    assert not task.constant_hessian
    assert np.all(task.hessian(lay, inp, None) == 0.0) and np.all(task.gradient(lay, inp, None) == 0.0)
    arms = np.arange(1.0, 2 * n_c + 1)
    with_m = inp._replace(momentum=(arms, 3.0))
    H, g = task.hessian(lay, with_m, None), task.gradient(lay, with_m, None)
    sl = lay.sl_lam
    np.testing.assert_allclose(H[sl, sl], 10.0 * np.outer(arms, arms))
    np.testing.assert_allclose(g[sl], -10.0 * 3.0 * arms)
    H[sl, sl] = 0.0
    g[sl] = 0.0
    assert not H.any() and not g.any()
    with pytest.raises(QPError, match="momentum arms"):
        task.hessian(lay, inp._replace(momentum=(arms[:-1], 1.0)), None)


def test_the_task_moves_the_contact_moment_towards_its_target():
    inp = _inputs()
    n_c = inp.J.shape[0] // 2
    arms = np.tile([0.2, 0.15], n_c) * np.repeat([1.0, -1.0], n_c)
    plain = default_stack(np.diag([4.3, 4.3, 0.1]), fz_min=0.0)
    ref = plain.solve(plain.build(inp))
    target = float(arms @ ref.lam) + 2.0
    stack = default_stack(np.diag([4.3, 4.3, 0.1]), fz_min=0.0).add(LandingMomentumTask(1000.0))
    sol = stack.solve(stack.build(inp._replace(momentum=(arms, target))))
    assert sol.ok
    assert abs(float(arms @ sol.lam) - target) < 0.5 * abs(float(arms @ ref.lam) - target)


def test_the_robots_description_says_where_the_pronk_lands_level(robot):
    """``gait.landing_pitch`` (the planar A1's) adds the target to its pronk (not its trot); the paper robot's
    presets hold none; an override adds it, changes a field or removes it."""
    from wbc_modes.control.controller import WholeBodyController
    from wbc_modes.robot.model import RobotModel
    from wbc_modes.robot.springs import JointSprings

    a1 = RobotModel(robots.load("a1_planar"))
    assert preset("pronk", robot=a1).landing_pitch == LandingPitchSettings()
    assert preset("trot", robot=a1).landing_pitch is None
    assert preset("pronk").landing_pitch is None and preset("trot").landing_pitch is None
    springs = JointSprings(DESC)
    on = with_overrides(preset("pronk"), {"landing_pitch": True})
    c = WholeBodyController(robot, springs, on, energy=10.0)
    assert isinstance(c.landing, LandingPitch) and "landing_momentum" in c.qp.names
    t = WholeBodyController(robot, springs, preset("pronk"), energy=10.0)
    assert isinstance(t.landing, NoLanding) and "landing_momentum" not in t.qp.names
    assert with_overrides(on, {"landing_pitch": None}).landing_pitch is None
    assert with_overrides(preset("trot"), {"landing_pitch": True}).landing_pitch == LandingPitchSettings()
    assert with_overrides(on, {"landing_pitch": {"weight": 300.0}}).landing_pitch.weight == 300.0
    light = with_overrides(on, {"landing_pitch.weight": 300.0})
    both = with_overrides(light, {"landing_pitch.min_horizon": 0.03}).landing_pitch  # a field on top of the others
    assert (both.weight, both.min_horizon) == (300.0, 0.03)
