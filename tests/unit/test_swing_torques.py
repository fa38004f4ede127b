"""The swing legs' torque stage (wbc_modes.control.swing.torques): eq. (19) masked, limited, with its observer."""

from __future__ import annotations

import numpy as np

from wbc_modes.control.settings import SwingSettings
from wbc_modes.control.swing.eq19 import FlightController, flight_pd
from wbc_modes.control.swing.torques import SwingTorques
from wbc_modes.control.tick import TickState
from wbc_modes.robot import description as robots

DESC = robots.load("elastic_quadruped")
LEGS = tuple(DESC.leg_names)
KNEE = np.array([1.0 if DESC.legs[n].knee_points == "backward" else -1.0 for n in LEGS])
FRONT = np.array([DESC.legs[n].end == "front" for n in LEGS])
Q_FIX = np.array(DESC.q_fix_joints())
LIMITS = np.full(8, 2.0)


def _tick(rng: np.random.Generator, forces: np.ndarray | None = None) -> TickState:
    q = np.concatenate([[0.0, 0.25, 0.0], Q_FIX + rng.normal(scale=0.1, size=8)])
    v = rng.normal(scale=0.5, size=11)
    f = np.zeros((4, 2)) if forces is None else forces
    return TickState(0.1, q, v, q[3:], v[3:], f, np.zeros(4), np.full(4, 0.18), rng.normal(size=8), np.zeros(8))


def _stage(**kw: object) -> SwingTorques:
    fl = FlightController(KNEE, FRONT, Q_FIX, SwingSettings(**kw))  # type: ignore[arg-type]
    return SwingTorques(fl, LIMITS, {leg: i for i, leg in enumerate(LEGS)})


def test_eq19_on_the_swing_legs_zero_on_the_stance_legs_within_the_limits() -> None:
    rng = np.random.default_rng(0)
    st = _stage(kp=4.5, kv=0.1)
    tick = _tick(rng)
    q_des = tick.qj + rng.normal(scale=0.3, size=8)
    stance = (LEGS[0], LEGS[3])
    tau = st(tick, stance, q_des, 5.0)
    ref = np.clip(flight_pd(tick.qj, tick.vj, q_des, -tick.tau_spring, 4.5, 0.1), -LIMITS, LIMITS)
    for i, leg in enumerate(LEGS):
        j = slice(2 * i, 2 * i + 2)
        assert np.array_equal(tau[j], np.zeros(2) if leg in stance else ref[j])
    big = st(tick, (), tick.qj + 10.0, 5.0)  # a 10 rad error: every joint at its limit
    assert np.array_equal(np.abs(big), LIMITS)
    assert st.mask(stance) is st.mask(stance)  # built once per stance group


def test_the_observer_exists_only_while_its_time_constant_is_set() -> None:
    rng = np.random.default_rng(2)
    st = _stage(observer_time_constant=0.01)
    loaded = np.zeros((4, 2))
    loaded[0, 1] = 50.0  # a foot on the ground: its leg's estimate is not updated
    st(_tick(rng, loaded), (), _tick(rng).qj, 5.0)
    assert st.observer is not None and st.observer.time_constant == 0.01
    st.flight.apply(SwingSettings(observer_time_constant=0.0))
    st(_tick(rng), (), _tick(rng).qj, 5.0)
    assert st.observer is None
    st.reset()  # nothing to reset without one
