"""The flight energy the controller reports (wbc_modes.control.estimation.flight_energy): conserved in a ballistic
flight integrated by Pinocchio while the controller swings the legs, where the trunk-based estimate is not."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from wbc_modes.control.controller import WholeBodyController
from wbc_modes.control.estimation.flight_energy import FlightEnergy
from wbc_modes.control.presets import preset
from wbc_modes.errors import ParameterError
from wbc_modes.gaits import GaitLibrary
from wbc_modes.robot import description as robots
from wbc_modes.robot.model import RobotModel
from wbc_modes.robot.springs import JointSprings

DESC = robots.load("elastic_quadruped")


@pytest.fixture(scope="module")
def parts(model):
    return RobotModel(DESC), JointSprings(DESC, mode="exact"), GaitLibrary(model.params, mu=0.8)


def _flight(parts, ticks: int = 120, sub: int = 4):
    """Closed loop in Pinocchio: the trot controller in flight (no foot force) from a tucked, spinning start; each
    1 ms tick's joint torques (motor + spring + friction, as the controller reports them) held over ``sub`` RK4
    steps of the planar robot's forward dynamics (ABA).  Returns the reported energies, the trunk-based ones
    (``½ ẋ_bᵀ M_b ẋ_b + m g (z − ρ) + U_k(p_atk)`` over the level ground at z = 0) and the joint travel."""
    robot, springs, lib = parts
    c = WholeBodyController(robot, springs, preset("trot"), lib, energy=14.0)
    M_b, m_g = c.reduced.M_b, c.stance.m_b * c.stance.g_acc
    u_atk = float(c.reduced.potential_p(c.p_atk))  # the reduced model's legs held at the attack configuration
    q = c.initial_configuration(0.6)
    rng = np.random.default_rng(3)
    v = np.concatenate([[1.2, 0.8, 0.3], rng.normal(scale=3.0, size=8)])  # legs flung away from their targets
    m, d = robot.model, robot.data

    def f(x, tau):
        qq, vv = x[:11], x[11:]
        return np.concatenate([vv, pin.aba(m, d, qq, vv, np.concatenate([np.zeros(3), tau]))])

    energies, trunk, q0 = [], [], q.copy()
    x = np.concatenate([q, v])
    h = 1e-3 / sub
    for k in range(ticks):
        out = c.step(SimpleNamespace(t=1e-3 * k, q=x[:11].copy(), v=x[11:].copy(), foot_forces=np.zeros((4, 2))))
        assert out.phase == "flight"
        energies.append(out.energy)
        vb = x[11:14]
        trunk.append(0.5 * float(vb @ M_b @ vb) + m_g * (float(x[1]) - c.foot_radius) + u_atk)
        tau = np.asarray(out.tau_total, dtype=float)
        for _ in range(sub):
            k1 = f(x, tau)
            k2 = f(x + 0.5 * h * k1, tau)
            k3 = f(x + 0.5 * h * k2, tau)
            k4 = f(x + h * k3, tau)
            x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(energies), np.array(trunk), float(np.max(np.abs(x[3:11] - q0[3:])))


def test_com_flight_energy_is_conserved_while_the_legs_swing(parts):
    e_com, e_trunk, travel = _flight(parts)
    assert travel > 0.3  # [rad] the legs really swing
    assert e_com[0] == pytest.approx(e_trunk[0], abs=1e-12)  # the first flight tick: the trunk-based value
    # no force but gravity: the robot's (and the estimate's) energy is constant to the integrator's accuracy
    # (measured: 1e-11 J of 33 J) ...
    assert np.ptp(e_com) < 1e-9 * abs(e_com[0])
    # ... while the trunk moves against the centre of mass (measured: 0.034 J, 1e-3 of E)
    assert np.ptp(e_trunk) > 1e-4 * abs(e_trunk[0])


def test_flight_energy_restarts_from_the_trunk_value_each_flight():
    fe = FlightEnergy(mass=4.0, g=10.0)
    assert fe(12.0, z_c=0.3, vx_c=1.0, vz_c=0.0) == pytest.approx(12.0)
    # 0.1 m higher, 0.5 J of kinetic energy less: the same energy
    assert fe(99.0, z_c=0.4, vx_c=0.0, vz_c=0.0) == pytest.approx(12.0 + 4.0 - 2.0)
    fe.end_flight()
    assert fe(7.0, z_c=0.4, vx_c=0.0, vz_c=0.0) == pytest.approx(7.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"mass": 0.0, "g": 9.81}, "mass > 0"),
    ({"mass": 4.0, "g": float("nan")}, "nan"),
])
def test_bad_flight_energy_parameters_are_refused(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        FlightEnergy(**kwargs)
