"""The swing legs' disturbance observer (wbc_modes.control.estimation.observer) against an independent plant."""

from __future__ import annotations

import numpy as np
import pytest

from wbc_modes.control.estimation.observer import SwingDisturbanceObserver
from wbc_modes.control.settings import SwingSettings
from wbc_modes.errors import ParameterError
from wbc_modes.robot.model import RobotModel


def test_recovers_an_unmodelled_torque_on_the_full_robot():
    """Integrate the robot's dynamics (Pinocchio, semi-implicit Euler) in free fall with the joints driven by a
    known torque plus an unknown constant one: the observer's estimate converges to the unknown torque."""
    robot = RobotModel("elastic_quadruped")
    rng = np.random.default_rng(1)
    d_true = rng.uniform(-0.3, 0.3, 8)  # [N m]
    obs = SwingDisturbanceObserver(8, 0.01, np.full(8, 3.0))
    q = np.zeros(robot.nv)
    q[1] = 0.5
    q[3:] = [-0.3, 0.8, -0.3, 0.8, 0.3, -0.8, 0.3, -0.8]
    v = np.zeros(robot.nv)
    dt = 1e-3
    for k in range(80):
        t = k * dt
        tau = 0.2 * np.sin(30 * t + np.arange(8))  # what the controller applies and expects
        est = obs.update(t, v, np.ones(8, dtype=bool))
        M, h = robot.mass_matrix(q), robot.nonlinear_effects(q, v)
        obs.record(t, v, M, h, tau)
        u = np.concatenate([np.zeros(3), tau + d_true])
        a = np.linalg.solve(M, u - h)
        v = v + dt * a
        q = q + dt * v
    assert np.allclose(est, d_true, atol=1e-3)  # 8 time constants: e^-8 of 0.3 N m, 1e-4 N m (measured 7e-5)


def test_unobserved_joints_are_reset_and_the_estimate_is_clipped():
    obs = SwingDisturbanceObserver(2, 0.001, np.array([0.5, 0.5]))
    M = np.eye(5)
    v0 = np.zeros(5)
    obs.update(0.0, v0, np.ones(2, dtype=bool))
    obs.record(0.0, v0, M, np.zeros(5), np.zeros(2))
    v1 = v0.copy()
    v1[3:] = [0.01, -0.01]  # 10 rad/s² with no torque: d = ±10 N m, clipped to ±0.5
    est = obs.update(0.001, v1, np.array([True, False]))
    assert est[0] == pytest.approx(0.5) and est[1] == 0.0
    obs.reset()
    assert np.all(obs.estimate == 0.0)


def test_bad_settings():
    with pytest.raises(ParameterError, match="time constant"):
        SwingDisturbanceObserver(8, 0.0, np.ones(8))
    with pytest.raises(ParameterError, match="limit"):
        SwingDisturbanceObserver(8, 0.01, np.ones(4))
    with pytest.raises(ParameterError, match="observer_time_constant"):
        SwingSettings(observer_time_constant=-0.01)
