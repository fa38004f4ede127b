"""The design tool's swing check against the run: the swing the controller flies, replayed on the plan
(wbc_modes.control.swing.replay), asks the motors for the spring torques the robot's swing legs meet in PyBullet."""

from __future__ import annotations

import numpy as np
import pytest

from sim.scenarios import ScenarioConfig, make_scenario
from wbc_modes.control.swing.replay import flown_swing
from wbc_modes.robot.kinematics import leg_polar


@pytest.mark.parametrize("energy", [10.0, 14.0])
def test_the_replayed_swing_holds_the_spring_torques_of_the_run(energy: float) -> None:
    """The largest spring torque of the first diagonal pair while its legs are shortened (off the ground,
    shorter than the attack length) over the last 1.5 s of a 3 s trot, against the replay's: within 10 % and
    not below it by more than 5 % (the legs lag their targets: the run's is the smaller; measured 0.7 % at 14 J,
    9 % at 10 J where the front hip lags the most)."""
    sc = make_scenario(ScenarioConfig("trot", energy=energy, duration=3.0, options={"qp_save_dir": None}))
    ctrl = sc.ctrl
    hind, front = ctrl.desc.diagonal_pairs[0]
    idx = [ctrl.leg_index(hind), ctrl.leg_index(front)]
    cols = [2 * idx[0], 2 * idx[0] + 1, 2 * idx[1], 2 * idx[1] + 1]
    jsign = np.repeat([float(ctrl.robot.legs[n].sigma) for n in ctrl.legs], 2)  # to the swing kinematics' angles
    tau, r, on_ground = [], [], []
    for _ in range(3000):
        state = sc.world.read()
        out = ctrl.step(state)
        sc.world.apply(out.tau)
        if state.t > 1.5:
            tau.append(np.abs(out.tau_spring[cols]))
            on_ground.append(any(leg in out.stance_legs for leg in (hind, front)))
            qs = jsign * state.q[3:]
            r.append(leg_polar(qs[0::2], qs[1::2], ctrl.l1, ctrl.l2)[1][idx])
    plan = ctrl.plan
    short = ~np.array(on_ground)[:, None] & (np.array(r) < float(plan.r_atk) - 1e-3)
    run = float(np.array(tau)[np.repeat(short, 2, axis=1)].max())
    fs = flown_swing(ctrl.robot, ctrl.springs, ctrl.gaits["trot"].model, plan, ctrl.settings.swing_for(energy), "trot")
    ratio, k, j = fs.worst_shortened(float(plan.r_atk))
    replay = abs(float(fs.tau_spring[k, j]))
    assert ratio == pytest.approx(replay / 10.0)  # the paper robot's τ_max = 10 N m
    assert 0.95 * run <= replay <= 1.1 * run
