"""sim.metrics.energy: |work|, per-joint positive work and the electrical estimate on synthetic data with known
answers, the stance / swing / flight split, and the scenario summary's consistency with the existing work keys."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim import metrics as mx
from sim.metrics.energy import MotorConstants, energy_accounting, leg_power
from wbc_modes.errors import ParameterError

DT = 1e-3  # [s]
W = 10.0  # [N]


def _case():
    """4 rows × 4 joints (2 legs): rows 0–1 stance of leg 0, rows 2–3 flight."""
    tau = np.array([[1.0, -2.0, 0.5, 0.0]] * 4)
    P = np.array([[2.0, -1.0, 3.0, 0.0],
                  [1.0, 1.0, -4.0, 0.0],
                  [-2.0, 0.0, 1.0, 1.0],
                  [0.0, 0.0, 0.0, -1.0]])
    st = np.array([[True, True, False, False]] * 2 + [[False] * 4] * 2)
    flight = np.array([False, False, True, True])
    x = np.array([0.0, 0.1, 0.2, 1.0])
    return x, tau, P, st, flight


def test_known_split_and_costs():
    x, tau, P, st, flight = _case()
    m = MotorConstants(resistance=2.0, torque_constant=1.0)  # copper = 2 τ²
    out = energy_accounting(x, tau, P, st, flight, DT, W, m)
    assert out["motor_abs_work_flight_J"] == pytest.approx(5.0 * DT)
    assert out["motor_positive_work_joints_J"] == pytest.approx(9.0 * DT)
    assert out["motor_positive_work_stance_J"] == pytest.approx(4.0 * DT)
    assert out["motor_positive_work_swing_J"] == pytest.approx(5.0 * DT)
    assert out["motor_positive_work_flight_J"] == pytest.approx(2.0 * DT)
    # copper per row: 2 (1 + 4 + 0.25 + 0) = 10.5 W
    assert out["copper_loss_J"] == pytest.approx(4 * 10.5 * DT)
    elec = np.maximum(P + 2.0 * tau**2, 0.0)
    assert out["motor_electrical_J"] == pytest.approx(elec.sum() * DT)
    assert out["motor_electrical_stance_J"] == pytest.approx(elec[st].sum() * DT)
    assert out["motor_electrical_swing_J"] == pytest.approx(elec[~st].sum() * DT)
    assert out["motor_electrical_flight_J"] == pytest.approx(elec[2:].sum() * DT)
    assert out["cost_of_transport_electrical"] == pytest.approx(elec.sum() * DT / (W * 1.0))
    assert out["cost_of_transport_electrical_stance"] + out["cost_of_transport_electrical_swing"] == pytest.approx(
        out["cost_of_transport_electrical"])
    assert out["swing_share"] == pytest.approx(np.abs(P)[~st].sum() / np.abs(P).sum())
    assert out["motor_resistance_ohm"] == 2.0 and out["motor_torque_constant_Nm_per_A"] == 1.0


def test_no_regeneration_and_zero_torque():
    """Negative electrical power is not credited; with τ = 0 the electrical estimate is 0 whatever q̇."""
    x = np.array([0.0, 1.0])
    tau = np.array([[-1.0], [0.0]])
    P = np.array([[-100.0], [0.0]])  # braking hard: τ q̇ + R τ²/k_t² < 0
    out = energy_accounting(x, tau, P, np.zeros((2, 1), bool), np.ones(2, bool), DT, W)
    assert out["motor_electrical_J"] == 0.0
    assert out["copper_loss_J"] == pytest.approx(MotorConstants().loss_coefficient * DT)


def test_short_distance_has_no_cot():
    x, tau, P, st, flight = _case()
    out = energy_accounting(x * 0.01, tau, P, st, flight, DT, W)
    assert out["cost_of_transport_electrical"] is None and "cost_of_transport_flight" not in out


def test_bad_inputs():
    x, tau, P, st, flight = _case()
    with pytest.raises(ParameterError):
        energy_accounting(x, tau[:, :2], P, st, flight, DT, W)
    with pytest.raises(ParameterError):
        energy_accounting(x, tau, P, st, flight, 0.0, W)
    with pytest.raises(ParameterError):
        MotorConstants(resistance=0.0)
    with pytest.raises(ParameterError):
        MotorConstants(torque_constant=math.nan)


def test_leg_power_sums_the_legs_joints():
    _, tau, P, _, _ = _case()
    m = MotorConstants(resistance=2.0, torque_constant=1.0)
    mech, elec = leg_power(tau, P, m)
    np.testing.assert_allclose(mech, np.stack([P[:, 0] + P[:, 1], P[:, 2] + P[:, 3]], axis=1))
    e = np.maximum(P + 2.0 * tau**2, 0.0)
    np.testing.assert_allclose(elec, np.stack([e[:, 0] + e[:, 1], e[:, 2] + e[:, 3]], axis=1))
    with pytest.raises(ParameterError):
        leg_power(tau[:, :3], P[:, :3])


def test_baseline_comparison_carries_the_electrical_ratio():
    e = {"cost_of_transport": 1.0, "cost_of_transport_electrical": 4.0, "cost_of_transport_positive_work_joints": 0.5}
    b = {"cost_of_transport": 0.5, "cost_of_transport_electrical": 2.0, "cost_of_transport_positive_work_joints": 1.0}
    out = mx.baseline_comparison(e, b)
    assert out["electrical_cot_ratio_baseline_to_elastic"] == 0.5
    assert out["positive_cot_ratio_baseline_to_elastic"] == 2.0
    assert out["baseline_no_springs"]["cost_of_transport_electrical"] == 2.0
    assert "cost_of_transport_electrical_swing" in mx.BASELINE_KEYS


def test_scenario_summary_is_consistent_with_the_work_keys():
    """On a short trot the per-joint split reproduces the existing |work| keys and the orderings hold."""
    from sim.scenarios import ScenarioConfig, make_scenario

    sc = make_scenario(ScenarioConfig("trot", energy=10.0, duration=0.8, options={"qp_save_dir": None}))
    while sc.step():
        pass
    s = sc.summary()
    log = sc.log
    np.testing.assert_allclose(log["joint_power"].sum(axis=1), log["power"], rtol=1e-12, atol=1e-12)
    assert s["motor_positive_work_joints_J"] >= s["motor_positive_work_J"] - 1e-12  # clipping per joint ≥ of the sum
    assert s["motor_positive_work_stance_J"] + s["motor_positive_work_swing_J"] == pytest.approx(
        s["motor_positive_work_joints_J"])
    assert s["motor_electrical_J"] >= s["motor_positive_work_joints_J"]
    assert s["motor_abs_work_flight_J"] <= s["motor_abs_work_swing_J"]
    assert s["cost_of_transport_electrical"] == pytest.approx(
        s["cost_of_transport_electrical_stance"] + s["cost_of_transport_electrical_swing"])
    assert s["swing_share"] == pytest.approx(s["motor_abs_work_swing_J"] / s["motor_abs_work_J"])
