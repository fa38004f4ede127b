"""Flight / swing control (wbc_modes.control.flight): leg kinematics, eq. (19), swing schedule."""

from __future__ import annotations

import math

import numpy as np
import pytest

import robots
from wbc_modes.control.flight import FlightController, flight_pd, late_ends, scuffs, time_to_touchdown
from wbc_modes.control.settings import SwingSettings
from wbc_modes.errors import ParameterError
from wbc_modes.robot.kinematics import leg_fk, leg_ik, leg_polar

DESC = robots.load("elastic_quadruped")
KNEE = np.array([1.0 if DESC.legs[n].knee_points == "backward" else -1.0 for n in DESC.leg_names])
FRONT = np.array([DESC.legs[n].end == "front" for n in DESC.leg_names])
Q_FIX = np.array(DESC.q_fix_joints())


def make(**kw) -> FlightController:
    return FlightController(KNEE, FRONT, Q_FIX, SwingSettings(**kw))


def test_ik_inverts_fk_on_both_knee_branches():
    rng = np.random.default_rng(0)
    beta = rng.uniform(-0.8, 0.8, 50)
    r = rng.uniform(0.08, 0.235, 50)
    for sign in (-1.0, 1.0):
        t1, t2 = leg_ik(beta, r, sign)
        assert np.all(np.sign(t2) == sign)
        b2, r2 = leg_polar(t1, t2)
        assert np.allclose(b2, beta, atol=1e-12) and np.allclose(r2, r, atol=1e-12)


def test_fk_matches_pinocchio_for_every_leg():
    import pinocchio as pin
    model = pin.buildModelFromUrdf(DESC.urdf)
    data = model.createData()
    rng = np.random.default_rng(1)
    q = np.zeros(model.nq)
    q[1], q[2] = 0.25, 0.1  # pitched trunk: FK is in the trunk frame
    q[3:] = Q_FIX + rng.normal(scale=0.2, size=8)
    pin.framesForwardKinematics(model, data, q)
    R = data.oMf[model.getFrameId(DESC.trunk_frame)].rotation
    for i, leg in enumerate(DESC.leg_names):
        hip = data.oMi[model.getJointId(DESC.legs[leg].hip)].translation
        foot = data.oMf[model.getFrameId(DESC.legs[leg].foot_frame)].translation
        rel = R.T @ (foot - hip)
        assert np.allclose(leg_fk(q[3 + 2 * i], q[4 + 2 * i]), rel[[0, 2]], atol=1e-12)


def test_q_fix_is_on_the_right_knee_branch():
    t1, t2 = leg_ik(*leg_polar(Q_FIX[0::2], Q_FIX[1::2]), KNEE)
    assert np.allclose(np.column_stack([t1, t2]).ravel(), Q_FIX, atol=1e-12)


def test_eq19_with_spring_compensation_leaves_a_pure_pd():
    rng = np.random.default_rng(2)
    q, qd, qdes, grad = (rng.normal(size=8) for _ in range(4))
    tau = flight_pd(q, qd, qdes, grad, 4.5, 0.1)
    net = tau - grad  # the springs add -∂U/∂q
    assert np.allclose(net, 4.5 * (qdes - q) - 0.1 * qd)
    # q_des is an equilibrium of motor + spring at rest
    assert np.allclose(flight_pd(qdes, np.zeros(8), qdes, grad, 4.5, 0.1) - grad, 0.0)


def test_paper_gains_are_the_defaults():
    fc = make()
    assert np.all(fc.kp == 4.5) and np.all(fc.kv == 0.1)


def test_schedule_targets_and_ground_clearance():
    fc = make(tuck_length=0.11, sweep_length=0.12)
    p_atk = np.array([0.25, 0.20, 0.25, 0.20])  # [α_h, r_h, α_f, r_f]
    q = Q_FIX.copy()
    fc.schedule.set([0, 3], "stance", 0.0)
    fc.schedule.set([1, 2], "retract", 0.0)
    tg = fc.targets(q, p_atk, phi=0.0)
    assert np.allclose(tg.q_des[[0, 1, 6, 7]], q[[0, 1, 6, 7]])  # stance legs untouched
    assert np.allclose(tg.r[[1, 2]], 0.11)
    fc.schedule.set([1, 2], "sweep", 0.1)
    tg = fc.targets(q, p_atk, phi=0.0)
    assert np.allclose(tg.r[[1, 2]], 0.12) and np.allclose(tg.beta[[1, 2]], 0.25)
    # a stance trunk at ≈ 0.17 m over the feet: swept feet stay ≥ 4 cm above the ground
    for i in (1, 2):
        foot = leg_fk(tg.q_des[2 * i], tg.q_des[2 * i + 1])
        assert 0.17 + foot[1] > 0.04
    fc.schedule.set([1, 2], "attack", 0.2)
    tg = fc.targets(q, p_atk, phi=0.05)
    assert np.allclose(tg.r[[1, 2]], 0.20)
    assert np.allclose(tg.beta[[1, 2]], 0.25 - 0.05)  # world attack angle: the pitch is subtracted


def test_leg_retraction_aims_ahead_and_converges_at_touchdown():
    fc = make(retraction_rate=3.0, retraction_max=0.3)
    p = np.array([0.2, 0.2, 0.3, 0.19])
    b0, _ = fc.attack_polar(p, 0.0, t_td=0.05)
    assert np.allclose(b0, np.where(FRONT, 0.3, 0.2) + 0.15)
    b1, r1 = fc.attack_polar(p, 0.0, t_td=0.0)
    assert np.allclose(b1, np.where(FRONT, 0.3, 0.2)) and np.allclose(r1, np.where(FRONT, 0.19, 0.2))
    b2, _ = fc.attack_polar(p, 0.0, t_td=1.0)
    assert np.allclose(b2 - b1, 0.3)  # clipped
    # travelling towards -x the attack angles are negative: "ahead" is then more negative
    bm, _ = fc.attack_polar(-p * np.array([1, 0, 1, 0]) + p * np.array([0, 1, 0, 1]), 0.0, t_td=0.05)
    assert np.allclose(bm, -(np.where(FRONT, 0.3, 0.2) + 0.15))


def test_time_to_touchdown_is_ballistic():
    t = time_to_touchdown(0.25, 0.5, 0.2)
    assert 0.25 + 0.5 * t - 0.5 * 9.81 * t**2 == pytest.approx(0.2, abs=1e-12)
    assert time_to_touchdown(0.1, -1.0, 0.2) == 0.0


def test_bad_parameters():
    with pytest.raises(ParameterError):
        make(tuck_length=0.3)
    with pytest.raises(ParameterError):
        make(kv=-0.1)
    with pytest.raises(ParameterError):
        FlightController(np.zeros(4), FRONT, Q_FIX)
    fc = make()
    with pytest.raises(ParameterError):
        fc.schedule.set([0], "fly", 0.0)


def test_velocity_feedforward_damps_the_tracking_error_of_the_rate_limited_targets():
    """q̇_d is the rate of the rate-limited targets (0 on stance legs); with the option the damping acts on
    q̇_d − q̇, without it eq. (19)'s −K_v q̇; the direction of travel mirrors the retraction angle."""
    p_atk = np.array([0.25, 0.20, 0.25, 0.20])
    for ff in (False, True):
        fc = make(kp=5.0, kv=0.2, target_rate=2.0, tuck_length=0.11, sweep_length=0.12, velocity_feedforward=ff)
        q = Q_FIX.copy()
        fc.schedule.set([0, 3], "stance", 0.0)
        fc.schedule.set([1, 2], "sweep", 0.0)
        fc.targets(q, p_atk, phi=0.0, t=0.0)
        tg = fc.targets(q, p_atk, phi=0.0, t=0.001)
        moved = tg.q_des - q
        assert np.allclose(fc.v_des, moved / 0.001) and np.all(np.abs(fc.v_des) <= 2.0 + 1e-9)
        assert np.all(fc.v_des[[0, 1, 6, 7]] == 0.0) and np.any(fc.v_des != 0.0)
        v = np.full(8, 0.3)
        tau = fc.torques(q, v, tg.q_des, np.zeros(8))
        damping = 0.2 * ((fc.v_des if ff else 0.0) - v)
        assert np.allclose(tau, 5.0 * moved + damping)
    fwd = FlightController(KNEE, FRONT, Q_FIX, SwingSettings())
    back = FlightController(KNEE, FRONT, Q_FIX, SwingSettings(), direction=-1)
    assert np.allclose(back._beta_fix_l, -np.asarray(fwd._beta_fix_l)) and np.allclose(back.beta_fix, fwd.beta_fix)
    with pytest.raises(ParameterError):
        FlightController(KNEE, FRONT, Q_FIX, SwingSettings(), direction=2)


def test_scuff_reflex_raises_the_clearance_of_a_loaded_swing_foot_only():
    """A retracting / sweeping leg whose foot senses the ground is commanded ``clearance + scuff_clearance``:
    its length shrinks by ``scuff_clearance / cos α``; attack and stance legs, and unloaded feet, are unchanged."""
    c, extra = 0.02, 0.02
    def flight(**kw: float) -> FlightController:
        fc = make(clearance=c, **kw)
        fc.schedule.set([0], "stance", 0.0)
        fc.schedule.set([1], "retract", 0.0)
        fc.schedule.set([2], "sweep", 0.0)
        fc.schedule.set([3], "attack", 0.0)
        return fc

    fc = flight(scuff_clearance=extra)
    p_atk = np.array([0.25, 0.20, 0.25, 0.20])
    q = Q_FIX.copy()
    hips = [0.16, 0.16, 0.16, 0.16]
    free = fc.targets(q, p_atk, phi=0.0, hip_heights=hips)
    same = fc.targets(q, p_atk, phi=0.0, hip_heights=hips, scuffing=[False] * 4)
    assert np.allclose(same.q_des, free.q_des)
    hit = fc.targets(q, p_atk, phi=0.0, hip_heights=hips, scuffing=[True] * 4)
    beta_now, _ = leg_polar(q[0::2], q[1::2])  # the clearance is taken at the leg's current angle
    for i in (1, 2):
        ca = math.cos(beta_now[i])
        assert free.r[i] == pytest.approx((0.16 - c) / ca)
        assert hit.r[i] == pytest.approx((0.16 - c - extra) / ca)
    assert np.allclose(hit.q_des[[0, 1, 6, 7]], free.q_des[[0, 1, 6, 7]])  # stance and attack legs
    assert hit.r[3] == pytest.approx(0.20)
    off = flight().targets(q, p_atk, phi=0.0, hip_heights=hips, scuffing=[True] * 4)
    assert np.allclose(off.q_des, free.q_des)  # scuff_clearance = 0: no reflex
    with pytest.raises(ParameterError, match="scuff_clearance"):
        make(scuff_clearance=-0.01)


def test_a_blocked_leg_keeps_its_angle_while_it_lifts():
    """With ``scuff_hold`` (the default) a retracting / sweeping leg whose foot is blocked (a riser ahead) is
    commanded its current angle (lift, then swing on); a scuff that is not blocked, or ``scuff_hold = False``,
    keeps the retract / attack angle it was swinging to."""
    def flight(**kw: object) -> FlightController:
        fc = make(clearance=0.02, scuff_clearance=0.02, **kw)
        fc.schedule.set([0, 3], "stance", 0.0)
        fc.schedule.set([1], "retract", 0.0)
        fc.schedule.set([2], "sweep", 0.0)
        return fc

    p_atk = np.array([0.25, 0.20, 0.25, 0.20])
    q = Q_FIX.copy()
    for i, b in ((1, -0.35), (2, -0.3)):  # behind the hip, as just after lift-off
        th1, th2 = leg_ik(b, 0.18, KNEE[i])
        q[2 * i], q[2 * i + 1] = float(th1), float(th2)
    hips = [0.16] * 4
    beta_now, _ = leg_polar(q[0::2], q[1::2])
    sc, bl = [False, True, True, False], [False, True, True, False]
    hold = flight().targets(q, p_atk, phi=0.0, hip_heights=hips, scuffing=sc, blocked=bl)
    go = flight(scuff_hold=False).targets(q, p_atk, phi=0.0, hip_heights=hips, scuffing=sc, blocked=bl)
    drag = flight().targets(q, p_atk, phi=0.0, hip_heights=hips, scuffing=sc, blocked=[False] * 4)
    free = flight().targets(q, p_atk, phi=0.0, hip_heights=hips, scuffing=[False] * 4)
    np.testing.assert_allclose(drag.q_des, go.q_des)  # dragged, not blocked: lifted, swings on
    for i in (1, 2):
        assert hold.beta[i] == pytest.approx(beta_now[i])
        assert hold.r[i] == pytest.approx(go.r[i])  # the same lift either way
        assert hold.r[i] < free.r[i]
    assert go.beta[2] == pytest.approx(p_atk[2]) and free.beta[2] == pytest.approx(p_atk[2])  # front: α_f
    assert go.beta[1] == pytest.approx(free.beta[1]) and abs(go.beta[1] - beta_now[1]) > 0.05


def test_on_rough_ground_the_legs_shorten_at_the_pds_pace():
    """``free_lift`` (the controller sets it on ground rougher than ``SwingSettings.rough_lift``): a shortening
    knee target is passed at once; the hips, a lengthening knee target and ``free_lift = False`` keep the rate
    limit."""
    rate = 5.0  # [rad/s]: 5 mrad per 1 ms tick

    def run(free_lift: bool, r0: float) -> np.ndarray:
        """The swing targets' change per tick (3 ticks) of a leg swept from behind its hip at length r0."""
        fc = make(clearance=0.02, target_rate=rate)
        fc.schedule.set([0, 1, 3], "stance", 0.0)
        fc.schedule.set([2], "sweep", 0.0)
        q = Q_FIX.copy()
        q[4], q[5] = (float(x) for x in leg_ik(-0.3, r0, KNEE[2]))
        p_atk = np.array([0.25, 0.20, 0.25, 0.20])
        out = [fc.targets(q, p_atk, phi=0.0, t=1e-3 * k, hip_heights=[0.16] * 4, free_lift=free_lift).q_des
               for k in range(4)]
        return np.abs(np.diff(np.vstack([q] + out), axis=0))  # from the measured angles

    lim = rate * 1e-3 + 1e-12
    d = run(True, 0.19)  # long: the clearance length (0.16 - 0.02) / cos 0.3 is shorter
    assert d[0, 5] > 20 * lim and np.all(d[1:, 5] == 0.0)  # the knee steps to it at once...
    assert np.all(d[:, 4] <= lim) and d[-1, 4] > 0.5 * lim  # ...the hip keeps sweeping at the rate limit
    for free_lift, r0 in ((False, 0.19), (True, 0.10)):  # rate-limited: off / a leg shorter than the target
        assert np.all(run(free_lift, r0)[:, 4:6] <= lim)
    with pytest.raises(ParameterError, match="rough_lift"):
        SwingSettings(rough_lift=-0.001)
    with pytest.raises(ParameterError, match="scuff_hold must be True or False, got 1"):
        SwingSettings(scuff_hold=1)  # type: ignore[arg-type]


def test_a_foot_pushed_back_harder_than_friction_can_is_blocked():
    """Scuff: a normal force above δ_z, or blocked: pushed back (against the travel) by more than
    ``blocked_ratio`` × f_z + δ_z (a riser); a foot dragged over level ground (|f_x| ≤ μ f_z) is not blocked."""
    st = SwingSettings(clearance=0.02, scuff_clearance=0.02)
    f = np.array([[0.0, 20.0],     # loaded from below: scuffs, not blocked
                  [-20.0, 20.0],   # dragged at μ = 1: scuffs, not blocked
                  [-30.0, 2.0],    # a riser ahead: blocked (and so scuffing) with almost no normal force
                  [30.0, 2.0]])    # pushed forward: neither
    sc, bl = scuffs(f, 1, 5.0, st)
    assert sc == [True, True, True, False] and bl == [False, False, True, False]
    sc, bl = scuffs(-f * np.array([1.0, -1.0]), -1, 5.0, st)  # walking towards -x: the mirror image
    assert sc == [True, True, True, False] and bl == [False, False, True, False]
    assert scuffs(f, 1, 5.0, SwingSettings(clearance=0.02, scuff_clearance=0.02, scuff_hold=False))[1] is None
    assert scuffs(f, 1, 5.0, SwingSettings(blocked_ratio=0.5))[1] == [False, True, True, False]
    with pytest.raises(ParameterError, match="blocked_ratio"):
        SwingSettings(blocked_ratio=-1.0)


def test_late_ends_of_a_touching_down_group():
    """An end is late when another scheduled foot is loaded and none of its own is."""
    front = [True, True, False, False]  # FL FR HL HR
    trot = (1, 2)  # FR + HL
    assert late_ends([0.0, 0.0, 0.0, 0.0], trot, front, 5.0) == (False, False)  # nobody down yet
    assert late_ends([0.0, 30.0, 0.0, 0.0], trot, front, 5.0) == (True, False)  # FR down early: HL late
    assert late_ends([0.0, 0.0, 30.0, 0.0], trot, front, 5.0) == (False, True)
    assert late_ends([0.0, 30.0, 30.0, 0.0], trot, front, 5.0) == (False, False)  # both down
    assert late_ends([40.0, 0.0, 0.0, 0.0], trot, front, 5.0) == (False, False)  # an unscheduled foot
    assert late_ends([0.0, 5.0, 0.0, 0.0], trot, front, 5.0) == (False, False)  # at δ_z: not loaded
    pronk = (0, 1, 2, 3)
    assert late_ends([0.0, 0.0, 20.0, 0.0], pronk, front, 5.0) == (False, True)  # a hind foot down: front late
    assert late_ends([20.0, 0.0, 20.0, 0.0], pronk, front, 5.0) == (False, False)


def test_a_late_end_reaches_for_the_ground_at_the_search_rate():
    fc = make(search_length=0.22, search_rate=0.5)
    p = np.array([0.3, 0.19, 0.3, 0.19])
    assert np.allclose(fc.reach_for_ground(p.copy(), (False, False), 1.0), p)
    out = fc.reach_for_ground(p.copy(), (True, False), 1.0)  # the hind end becomes late at t = 1 s
    assert out[1] == pytest.approx(0.19) and out[3] == pytest.approx(0.19)
    assert fc.reach_for_ground(p.copy(), (True, False), 1.02)[1] == pytest.approx(0.19 + 0.5 * 0.02)
    assert fc.reach_for_ground(p.copy(), (True, True), 1.2)[1] == pytest.approx(0.22)  # capped at the reach
    assert fc.reach_for_ground(p.copy(), (True, True), 1.22)[3] == pytest.approx(0.19 + 0.5 * 0.02)
    fc.end_search()  # a touch-down: the next search starts afresh
    assert fc.reach_for_ground(p.copy(), (True, False), 2.0)[1] == pytest.approx(0.19)
    assert fc.reach_for_ground(p.copy(), (True, False), 2.01)[1] == pytest.approx(0.195)
    # its foot loaded on one tick (not late): the searched length is held, not dropped to the plan's
    assert fc.reach_for_ground(p.copy(), (False, False), 2.02)[1] == pytest.approx(0.195)
    assert fc.reach_for_ground(p.copy(), (False, False), 2.05)[1] == pytest.approx(0.195)
    # late again: it grows on from there, over the late ticks only
    assert fc.reach_for_ground(p.copy(), (True, False), 2.06)[1] == pytest.approx(0.195 + 0.5 * 0.01)
    assert fc.reach_for_ground(np.array([0.3, 0.21, 0.3, 0.19]), (False, False), 2.07)[1] == pytest.approx(0.21)
    jump = make(search_length=0.22)  # search_rate = inf: at once
    assert jump.reach_for_ground(p.copy(), (False, True), 0.0)[3] == pytest.approx(0.22)
    with pytest.raises(ParameterError, match="search_rate"):
        SwingSettings(search_rate=0.0)


def test_search_length_is_checked_against_the_reach():
    assert make(search_length=0.22).settings.search_length == 0.22
    for bad in (0.3, 0.0):
        with pytest.raises(ParameterError, match="search_length"):
            make(search_length=bad)
    with pytest.raises(ParameterError, match="search_length"):
        SwingSettings(search_length=-0.1)
