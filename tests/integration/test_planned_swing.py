"""The trot flying the planned swing (``swing_path``) in PyBullet: it runs, its swing legs are on their paths
with the path's motor torque, and the solved path is cached on disk."""

from __future__ import annotations

import numpy as np
import pytest

from sim.scenarios import ScenarioConfig, make_scenario


@pytest.mark.slow  # ≥ 10 s on 2 cores: `make test-all`
def test_trot_flies_the_planned_swing(tmp_path, monkeypatch):
    monkeypatch.setenv("WBC_MODES_CACHE", str(tmp_path))
    sc = make_scenario(ScenarioConfig("trot", energy=10.0, duration=1.5,
                                      options={"controller": {"swing_path": {"max_iterations": 80}}}))
    ctrl = sc.ctrl
    assert ctrl.planned is not None and ctrl.planned.path is not None
    assert list(tmp_path.glob("swing_path_*.npz"))  # the node of 10 J, solved once and kept
    on_path, err = 0, []
    for k in range(1500):
        state = sc.world.read()
        out = ctrl.step(state)
        sc.world.apply(out.tau)
        flying = ~np.isnan(ctrl.planned.liftoff)
        on_path += int(flying.any())
        if k > 500:  # after the start: the legs on their paths follow them
            joints = np.repeat(flying, 2)
            err += list(np.abs(np.asarray(out.q_des) - np.asarray(state.q)[3:])[joints])
    q = sc.world.read().q
    assert on_path > 600  # the legs swing on their paths for most of the run
    assert np.median(err) < 0.05  # [rad]: with the path's own torque the PD acts on small errors
    assert q[1] > 0.12 and abs(q[2]) < 0.15 and q[0] > 0.5  # standing, level, moving forward
    # the run's summary reports the chosen path's own cost beside the measured one (the same cached node)
    from wbc_modes.control.swing.bounds import path_bound

    sc2 = make_scenario(ScenarioConfig("trot", energy=10.0, duration=0.6,
                                       options={"controller": {"swing_path": {"max_iterations": 80}},
                                                "qp_save_dir": None}))
    while sc2.step():
        pass
    b = sc2.summary()["swing_path_bound"]
    path = sc2.ctrl.path_schedule(10.0, 1)
    w = sc2.robot.total_mass * 9.81 * sc2.ctrl.plan.stride
    assert b == path_bound(path, sc2.ctrl.plan, sc2.robot.total_mass)._asdict()
    assert b["electrical"] == path.costs["electrical"] / w and b["copper"] <= b["electrical"]
    assert b["max_torque"] <= 0.8 * 10.0 + 1e-6  # within the path's torque bound
