"""Eq. (19) and its swing schedule (wbc_modes.control.swing.eq19): leg kinematics, targets, PD."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc_modes.control.settings import SwingSettings
from wbc_modes.control.swing.eq19 import FlightController, flight_pd, time_to_touchdown
from wbc_modes.control.swing.sensing import late_ends
from wbc_modes.errors import ParameterError
from wbc_modes.robot import description as robots
from wbc_modes.robot.kinematics import leg_fk, leg_ik, leg_ik_scalar, leg_polar, leg_polar_scalar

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


def test_the_rate_limited_targets_rate_and_eq19s_damping():
    """q̇_d is the rate of the rate-limited targets (0 on stance legs, at most the rate limit); eq. (19) damps
    −K_v q̇ (not the tracking error); the direction of travel mirrors the retraction angle."""
    p_atk = np.array([0.25, 0.20, 0.25, 0.20])
    fc = make(kp=5.0, kv=0.2, target_rate=2.0, tuck_length=0.11, sweep_length=0.12)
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
    assert np.allclose(tau, 5.0 * moved - 0.2 * v)
    fwd = FlightController(KNEE, FRONT, Q_FIX, SwingSettings())
    back = FlightController(KNEE, FRONT, Q_FIX, SwingSettings(), direction=-1)
    assert np.allclose(back._beta_fix_a, -fwd._beta_fix_a) and np.allclose(back.beta_fix, fwd.beta_fix)
    with pytest.raises(ParameterError):
        FlightController(KNEE, FRONT, Q_FIX, SwingSettings(), direction=2)


def test_a_lift_raises_the_clearance_of_a_retracting_or_sweeping_leg_only():
    """A retracting / sweeping leg lifted by ``lift`` (the scuff reflex's output) is commanded ``clearance + lift``:
    its length shrinks by ``lift / cos α``; attack and stance legs, and legs not lifted, are unchanged."""
    c, extra = 0.02, 0.02

    def flight() -> FlightController:
        fc = make(clearance=c)
        fc.schedule.set([0], "stance", 0.0)
        fc.schedule.set([1], "retract", 0.0)
        fc.schedule.set([2], "sweep", 0.0)
        fc.schedule.set([3], "attack", 0.0)
        return fc

    fc = flight()
    p_atk = np.array([0.25, 0.20, 0.25, 0.20])
    q = Q_FIX.copy()
    hips = [0.16, 0.16, 0.16, 0.16]
    free = fc.targets(q, p_atk, phi=0.0, hip_heights=hips)
    same = fc.targets(q, p_atk, phi=0.0, hip_heights=hips, lift=[0.0] * 4, hold=[True] * 4)
    assert np.allclose(same.q_des, free.q_des)  # a hold without a lift does nothing
    hit = fc.targets(q, p_atk, phi=0.0, hip_heights=hips, lift=[extra] * 4)
    beta_now, _ = leg_polar(q[0::2], q[1::2])  # the clearance is taken at the leg's current angle
    for i in (1, 2):
        ca = math.cos(beta_now[i])
        assert free.r[i] == pytest.approx((0.16 - c) / ca)
        assert hit.r[i] == pytest.approx((0.16 - c - extra) / ca)
    assert np.allclose(hit.q_des[[0, 1, 6, 7]], free.q_des[[0, 1, 6, 7]])  # stance and attack legs
    assert hit.r[3] == pytest.approx(0.20)
    fixed = make()  # no ground-following clearance: the fixed lengths, no lift
    fixed.schedule.set([1], "retract", 0.0)
    assert np.allclose(fixed.targets(q, p_atk, phi=0.0, lift=[extra] * 4).q_des, fixed.targets(q, p_atk, phi=0.0).q_des)


def test_a_held_leg_keeps_its_angle_while_it_lifts():
    """A lifted retracting / sweeping leg with ``hold`` (a blocked foot: a riser ahead) is commanded its current
    angle (lift, then swing on); lifted without it, it keeps the retract / attack angle it was swinging to."""
    def flight() -> FlightController:
        fc = make(clearance=0.02)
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
    lift = [0.0, 0.02, 0.02, 0.0]
    hold = flight().targets(q, p_atk, phi=0.0, hip_heights=hips, lift=lift, hold=[False, True, True, False])
    go = flight().targets(q, p_atk, phi=0.0, hip_heights=hips, lift=lift, hold=[False] * 4)
    free = flight().targets(q, p_atk, phi=0.0, hip_heights=hips)
    for i in (1, 2):
        assert hold.beta[i] == pytest.approx(beta_now[i])
        assert hold.r[i] == pytest.approx(go.r[i])  # the same lift either way
        assert hold.r[i] < free.r[i]
    assert go.beta[2] == pytest.approx(p_atk[2]) and free.beta[2] == pytest.approx(p_atk[2])  # front: α_f
    assert go.beta[1] == pytest.approx(free.beta[1]) and abs(go.beta[1] - beta_now[1]) > 0.05


def test_on_rough_ground_the_legs_shorten_at_the_pds_pace():
    """``free_lift`` (the rough-lift reflex sets it on ground rougher than a foot radius): a shortening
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



def test_a_hold_angle_replaces_the_retract_and_sweep_angles():
    """``hold_angle``: retracting and sweeping legs aim at that world angle ahead of the hip (the attack angle's
    side: mirrored walking towards -x), at the ground-following length; attack and stance legs are unchanged."""
    fc = make(clearance=0.02, hold_angle=0.3)
    fc.schedule.set([0], "stance", 0.0)
    fc.schedule.set([1], "retract", 0.0)
    fc.schedule.set([2], "sweep", 0.0)
    fc.schedule.set([3], "attack", 0.0)
    q = Q_FIX.copy()
    hips = [0.16] * 4
    for sign in (1.0, -1.0):
        p_atk = np.array([0.25 * sign, 0.20, 0.25 * sign, 0.20])
        tg = fc.targets(q, p_atk, phi=0.05, hip_heights=hips)
        assert tg.beta[1] == pytest.approx(0.3 * sign - 0.05) and tg.beta[2] == pytest.approx(0.3 * sign - 0.05)
        assert tg.beta[3] == pytest.approx(0.25 * sign - 0.05) and tg.r[3] == pytest.approx(0.20)
    fixed = make(hold_angle=0.3)  # the fixed lengths: at the sweep length
    fixed.schedule.set([1], "retract", 0.0)
    tg = fixed.targets(q, np.array([0.25, 0.2, 0.25, 0.2]), phi=0.0)
    assert tg.beta[1] == pytest.approx(0.3) and tg.r[1] == pytest.approx(fixed.settings.sweep_length)
    for bad in (-0.1, 2.0, math.nan):
        with pytest.raises(ParameterError, match="hold_angle"):
            SwingSettings(hold_angle=bad)


def _targets_python(fl, q_joints, p_atk, phi, t_td=0.0, t=None, polar=None, hip_heights=None, lift=None, hold=None,
                    free_lift=False):
    """FlightController.targets before it was compiled (its Python loop, verbatim): the test's oracle."""
    front, knee = [bool(f) for f in fl._front_a], fl._knee_a.tolist()
    beta_fix = fl._beta_fix_a.tolist()
    st = fl.settings
    q = np.asarray(q_joints, dtype=np.float64)
    ql = q.tolist()
    pa = [float(x) for x in p_atk]
    if polar is None:
        pol = [leg_polar_scalar(ql[2 * i], ql[2 * i + 1], fl.l1, fl.l2) for i in range(4)]
        bl, rl = [b for b, _ in pol], [r for _, r in pol]
    else:
        bl, rl = polar[0].tolist(), polar[1].tolist()
    ret = min(st.retraction_rate * max(t_td, 0.0), st.retraction_max)  # leg retraction (aims ahead)
    qd = list(ql)
    modes = fl.schedule.mode
    clear = st.clearance if hip_heights is not None else None
    h_ang = st.hold_angle
    r_lo = abs(fl.l1 - fl.l2) + 0.02
    for i in range(4):
        mode = modes[i]
        if mode == "stance":
            continue
        if clear is not None and mode != "attack":  # as long as the ground allows (eq. 19's targets)
            r_a = pa[3] if front[i] else pa[1]
            up = lift[i] if lift is not None else 0.0
            c_i = clear + up if up > 0.0 else clear
            r_c = (hip_heights[i] - c_i) / max(math.cos(bl[i] + phi), 0.2)
            r_clear = min(max(r_c, r_lo), r_a)
            if up > 0.0 and hold is not None and hold[i]:
                rl[i] = r_clear  # blocked (a riser, a bump): keep the angle, lift, then swing on
            elif h_ang is not None:  # retract and sweep to the hold angle (ahead, in the world frame)
                a = pa[2] if front[i] else pa[0]
                bl[i], rl[i] = (h_ang if a >= 0.0 else -h_ang) - phi, r_clear
            elif mode == "retract":
                bl[i], rl[i] = beta_fix[i], r_clear
            else:
                a = pa[2] if front[i] else pa[0]
                sgn = 1.0 if a > 0.0 else (-1.0 if a < 0.0 else 0.0)
                bl[i], rl[i] = (a + sgn * ret) - phi, r_clear
            qd[2 * i], qd[2 * i + 1] = leg_ik_scalar(bl[i], rl[i], knee[i], fl.l1, fl.l2)
            continue
        if h_ang is not None and mode != "attack":  # retract and sweep to the hold angle at the sweep length
            a = pa[2] if front[i] else pa[0]
            bl[i], rl[i] = (h_ang if a >= 0.0 else -h_ang) - phi, st.sweep_length
        elif mode == "retract":
            bl[i], rl[i] = beta_fix[i], st.tuck_length
        else:
            a, r_a = (pa[2], pa[3]) if front[i] else (pa[0], pa[1])
            sgn = 1.0 if a > 0.0 else (-1.0 if a < 0.0 else 0.0)
            bl[i] = (a + sgn * ret) - phi
            rl[i] = st.sweep_length if mode == "sweep" else r_a
        qd[2 * i], qd[2 * i + 1] = leg_ik_scalar(bl[i], rl[i], knee[i], fl.l1, fl.l2)
    if math.isfinite(st.target_rate) and t is not None:
        if fl._q_cmd is None or fl._t_last is None:
            fl._q_cmd = q.copy()
            fl._t_last = float(t)
        dt = max(float(t) - fl._t_last, 0.0)
        step = st.target_rate * dt
        fl._t_last = float(t)
        cmd = fl._q_cmd
        vd = fl.v_des
        for j in range(8):
            if modes[j // 2] == "stance":
                cmd[j] = ql[j]
                vd[j] = 0.0
            elif free_lift and j & 1 and abs(qd[j]) > abs(cmd[j]):  # a knee bending further: the leg shortens
                cmd[j] = qd[j]  # (r falls as |θ₂| grows) at the PD's pace
                vd[j] = 0.0
            else:
                dq = min(max(qd[j] - cmd[j], -step), step)
                cmd[j] += dq
                vd[j] = dq / dt if dt > 0.0 else 0.0
        qd = cmd.tolist()
    return np.array(qd), np.array(bl), np.array(rl)


@pytest.mark.parametrize("kw", [
    {},
    {"clearance": 0.02, "target_rate": 8.0},
    {"clearance": 0.02, "hold_angle": 0.3, "retraction_rate": 2.0, "retraction_max": 0.2},
    {"hold_angle": 0.25, "target_rate": 15.0},
    {"retraction_rate": 3.0},
])
@pytest.mark.parametrize("direction", [1, -1])
def test_the_compiled_targets_equal_the_python_loop(kw, direction):
    """FlightController.targets (one compiled call) = its Python loop before (the oracle above) to 1e-12 over every
    swing mode, with and without the ground-following lengths, the hold angle, lifts, holds, the rate limit."""
    from wbc_modes.control.swing.eq19 import SWING_MODES

    rng = np.random.default_rng(2 * len(kw) + (direction > 0))
    a, b = (FlightController(KNEE, FRONT, Q_FIX, SwingSettings(**kw), direction=direction) for _ in range(2))
    for k in range(60):
        modes = [str(m) for m in rng.choice([*SWING_MODES, "stance"], 4)]
        for fl in (a, b):
            fl.schedule.mode[:] = modes
        q = np.array(Q_FIX) + rng.uniform(-0.3, 0.3, 8)
        p_atk = np.array([rng.uniform(-0.4, 0.4), rng.uniform(0.15, 0.2), rng.uniform(-0.4, 0.4), rng.uniform(0.15, 0.2)])
        hips = rng.uniform(0.12, 0.2, 4) if "clearance" in kw else None
        lift = rng.choice([0.0, 0.01], 4) if k % 2 else None
        hold = rng.random(4) < 0.5 if k % 3 == 0 else None
        args = (q, p_atk, float(rng.uniform(-0.1, 0.1)), float(rng.uniform(0.0, 0.05)), 1e-3 * (k + 1))
        opts = dict(hip_heights=hips, lift=lift, hold=hold, free_lift=bool(k % 4 == 0))
        if k % 2:  # the legs' (β, r) as the controller passes them
            from wbc_modes.robot.kinematics import leg_polar

            opts["polar"] = leg_polar(q[0::2], q[1::2], a.l1, a.l2)
        got, ref = a.targets(*args, **opts), _targets_python(b, *args, **opts)
        for x, y in zip(got, ref):
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.v_des, b.v_des, rtol=0, atol=1e-9)


def test_every_legs_polar_coordinates_in_one_compiled_call_equal_the_scalar_form():
    """legs_polar_compiled (the sense stage's) = leg_polar_scalar of each leg's signed angles: β to every digit, r to
    an ulp (CPython's math.hypot is its own correctly rounded algorithm, numba's the C library's)."""
    from wbc_modes.robot.kinematics import legs_polar_compiled

    rng = np.random.default_rng(4)
    signs = np.array([1.0, -1.0, 1.0, 1.0, -1.0, -1.0, 1.0, -1.0])
    for _ in range(50):
        q = rng.uniform(-2.0, 2.0, 8)
        beta, r = np.full(4, np.nan), np.full(4, np.nan)
        legs_polar_compiled(q, signs, 0.12, 0.13, beta, r)
        ref = [leg_polar_scalar(signs[2 * i] * q[2 * i], signs[2 * i + 1] * q[2 * i + 1], 0.12, 0.13) for i in range(4)]
        np.testing.assert_array_equal(beta, [b for b, _ in ref])
        np.testing.assert_allclose(r, [x for _, x in ref], rtol=2.3e-16, atol=0)


def test_the_compiled_eq19_torques_equal_the_pd_clipped_and_masked():
    """The one-pass kernel of SwingTorques equals eq. (19) with numpy, its clip to the limits and the stance mask,
    bit for bit, on random states with torques beyond the limits and a NaN passing through."""
    from wbc_modes.control.swing._targets_kernel import eq19_torques

    rng = np.random.default_rng(3)
    for _ in range(200):
        kp, kv = rng.uniform(0, 40, 8), rng.uniform(0, 2, 8)
        q_des, q, qd, tau_k = rng.normal(0, 1, 8), rng.normal(0, 1, 8), rng.normal(0, 5, 8), rng.normal(0, 5, 8)
        lim, mask = rng.uniform(1, 20, 8), rng.integers(0, 2, 8).astype(float)
        out = np.empty(8)
        eq19_torques(kp, kv, q_des, q, qd, tau_k, lim, mask, out)
        ref = np.minimum(np.maximum(flight_pd(q, qd, q_des, -tau_k, kp, kv), -lim), lim) * mask
        assert np.array_equal(out, ref)
        assert np.any(np.abs(flight_pd(q, qd, q_des, -tau_k, kp, kv)) > lim)  # the clip is exercised
    q[2] = math.nan
    eq19_torques(kp, kv, q_des, q, qd, tau_k, lim, np.ones(8), out)
    assert math.isnan(out[2]) and np.isfinite(np.delete(out, 2)).all()
