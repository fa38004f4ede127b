"""sim.metrics: the per-tick log and the metric functions on synthetic data with known answers, and the robot
scenario's summary against a stored fixture (``tests/fixtures/robot_summaries.json``).

Re-record the fixture (only when a summary value is meant to change) with
``.venv/bin/python tests/unit/test_metrics.py --record``.
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from sim import metrics as mx
from sim.metrics import TickLog
from wbc_modes.errors import NumericalError, ParameterError

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "robot_summaries.json"


def _as_recorded(gait: str) -> dict:
    """The controller as recorded: level ground at z = 0, no scuff reflex, the swing damping without the
    one-tick delay bound (delay_ticks = 0 lets every recorded K_v through), the fixed pitch damping, no spring
    adaptation, no late touch-down search, no flight rule, no single support, the paper's pitch stiffness and no
    landing-pitch target — all ten added to the defaults since, on purpose (measured in
    wbc_modes.control.estimation.ground, wbc_modes.control.swing.design, wbc_modes.control.estimation.spring_adapt,
    wbc_modes.control.phase.estimator,
    wbc_modes.control.landing and wbc_modes.control.presets); the fixture checks the metrics, not the
    controller."""
    from wbc_modes.control.presets import PhysicsSwingSchedule
    from wbc_modes.control.swing.design import SwingDesign

    return {"controller": {"ground": "flat", "pitch_rate_decay": None,
                           "pitch_damping_ratio": None,
                           "spring_adaptation": 0.0, "takeoff_apex_margin": None, "single_support_after": None,
                           "swing_schedule": PhysicsSwingSchedule(gait, SwingDesign(delay_ticks=0)),
                           "swing_reflexes": {"scuff": None, "late_search": None}, "landing_pitch": None}}


#: (scenario, energy [J], duration [s], options) of the fixture's runs.
FIXTURE_RUNS = {
    "trot_14J_baseline_1.5s": ("trot", 14.0, 1.5, {"baseline": True, "baseline_speed_match": False,
                                                   **_as_recorded("trot")}),
    "pronk_14J_1s": ("pronk", 14.0, 1.0, _as_recorded("pronk")),
}
#: Wall-clock entries, not compared.
TIMING = re.compile(r"wall_time_s|real_time_factor|_time_")
#: Relative agreement of the floats with the fixture.  Two runs of the same code differ by up to ≈ 1e-13 (1e-12 over
#: a 3 s pronk): the controller's floating-point results depend on memory alignment (two variants alternate
#: between processes, from ≈ tick 450 of a trot) and the closed loop amplifies that; any change of a metric's
#: formula or window moves a value by far more than 1e-9.
REL = 1e-9
NEW_KEYS = ("planned_speed", "wrench_error_rms_N", "wrench_error_rms_Nm", "wrench_bound_active_fraction",
            "controller_tick_time_median_s", "physics_step_time_median_s")


# ---------------------------------------------------------------------------------------------- TickLog
def _log(n: int = 4) -> TickLog:
    return TickLog({"t": ((), np.float64), "x": ((3,), np.float64), "ok": ((), bool), "f": ((2, 2), np.float64)},
                   n, fill={"ok": True})


def test_ticklog_preallocates_the_declared_columns():
    log = _log(5)
    assert log.names == ("t", "x", "ok", "f")
    assert log.capacity == 5 and len(log) == 0
    assert log.column("x").shape == (5, 3) and log.column("f").shape == (5, 2, 2)
    assert log.column("ok").dtype == bool and log.column("ok").all()
    assert log["t"].shape == (0,)
    assert "x" in log and "y" not in log


def test_ticklog_append_writes_one_row_and_keeps_fill_values():
    log = _log()
    assert log.append(t=0.5, x=[1.0, 2.0, 3.0]) == 0
    assert log.append(t=0.6, ok=False, f=np.ones((2, 2))) == 1
    assert len(log) == 2
    np.testing.assert_array_equal(log["t"], [0.5, 0.6])
    np.testing.assert_array_equal(log["x"], [[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(log["ok"], [True, False])
    np.testing.assert_array_equal(log["f"][0], np.zeros((2, 2)))


def test_ticklog_row_is_a_writable_view():
    log = _log()
    r = log.row(2)
    r["x"][:] = [4.0, 5.0, 6.0]
    r["t"][...] = 7.0
    np.testing.assert_array_equal(log.column("x")[2], [4.0, 5.0, 6.0])
    assert log.column("t")[2] == 7.0
    with pytest.raises(ParameterError):
        log.row(4)


@pytest.mark.parametrize("bad", [{"nope": 1.0}, {"x": [1.0, 2.0]}])
def test_ticklog_append_rejects_unknown_columns_and_bad_shapes(bad):
    log = _log()
    with pytest.raises(ParameterError):
        log.append(**bad)


def test_ticklog_append_beyond_capacity_raises():
    log = _log(1)
    log.append(t=0.0)
    with pytest.raises(ParameterError, match="full"):
        log.append(t=1.0)


@pytest.mark.parametrize("columns, n, fill", [
    ({"t": ((), np.float64)}, -1, None),
    ({}, 3, None),
    ({"t": ((-2,), np.float64)}, 3, None),
    ({"t": ((), "not a dtype")}, 3, None),
    ({"t": ((), np.float64)}, 3, {"u": 1.0}),
])
def test_ticklog_rejects_bad_declarations(columns, n, fill):
    with pytest.raises(ParameterError):
        TickLog(columns, n, fill)


# ---------------------------------------------------------------------------------------------- windows, speed
def test_metrics_window_skips_the_transient_of_long_runs_only():
    t = np.arange(0.0, 5.0, 0.5)  # ends at 4.5 >= 2 * 2
    np.testing.assert_array_equal(mx.metrics_window(t, 2.0), np.nonzero(t >= 2.0)[0])
    short = np.arange(0.0, 3.5, 0.5)
    np.testing.assert_array_equal(mx.metrics_window(short, 2.0), np.arange(short.size))
    assert mx.metrics_window(np.zeros(0), 2.0).size == 0


def test_constant_speed_trajectory_gives_that_speed():
    t = np.arange(0.0, 3.0, 1e-3)
    assert mx.mean_speed(t, 1.0 + 0.7 * t) == pytest.approx(0.7, rel=1e-12)
    assert mx.mean_speed([1.0, 1.0], [0.0, 5.0]) == 0.0


def test_speed_between_a_switch():
    t = np.arange(0.0, 6.0, 1e-3)
    x = np.where(t < 3.0, 0.5 * t, 1.5 + 1.2 * (t - 3.0))
    assert mx.speed_between(t, x, 0.0, 2.9) == pytest.approx(0.5, rel=1e-12)
    assert mx.speed_between(t, x, 3.0, 6.0) == pytest.approx(1.2, rel=1e-12)
    assert mx.speed_between(t, x, 7.0, 8.0) is None
    assert mx.speed_between(t, x, 1.0, 1.0) is None  # one row


def test_max_abs_pitch_in_degrees():
    assert mx.max_abs_pitch_deg([0.0, -0.02, 0.01]) == pytest.approx(math.degrees(0.02), rel=1e-15)


# ---------------------------------------------------------------------------------------------- energy, torques
def test_energy_errors_mean_rms_and_stance_rms():
    err = np.array([0.1, -0.1, 0.3, -0.3])
    Ed = np.full(4, 10.0)
    out = mx.energy_errors(Ed * (1 + err), Ed, [False, False, True, True])
    assert out["energy_error_rel"] == pytest.approx(0.2, rel=1e-12)
    assert out["energy_rms_error_rel"] == pytest.approx(math.sqrt(0.05), rel=1e-12)
    assert out["energy_rms_error_rel_stance"] == pytest.approx(0.3, rel=1e-12)
    assert "energy_rms_error_rel_stance" not in mx.energy_errors(Ed, Ed, np.zeros(4, bool))


def test_torque_ratios_over_the_stance_joints():
    rows = 6
    mask = np.zeros((rows, 8), bool)
    mask[:3, :4] = True  # legs 0, 1 in stance on the first three rows
    tau_m = np.where(mask, 0.5, 100.0)  # the swing joints' torques must not count
    tau_k = np.where(mask, -2.0, 100.0)
    stance = mask.any(axis=1)
    u_p = np.tile([3.0, 4.0, 0.0, 0.0], (rows, 1))  # ‖u_p‖ = 5
    f_k = np.tile([0.0, 0.0, 10.0, 0.0], (rows, 1))  # ‖f_k‖ = 10
    u_p[3:] = 100.0  # flight rows do not count
    out = mx.torque_ratios(tau_m, tau_k, mask, u_p, f_k, stance)
    assert out["stance_motor_torque_rms"] == pytest.approx(0.5, rel=1e-12)
    assert out["stance_spring_torque_rms"] == pytest.approx(2.0, rel=1e-12)
    assert out["spring_to_motor_torque_rms"] == pytest.approx(4.0, rel=1e-12)
    assert out["u_p_to_spring_ratio"] == pytest.approx(0.5, rel=1e-12)
    zero = mx.torque_ratios(np.zeros((rows, 8)), tau_k, mask, u_p, np.zeros((rows, 4)), stance)
    assert zero["spring_to_motor_torque_rms"] is None and zero["u_p_to_spring_ratio"] is None
    assert mx.torque_ratios(tau_m, tau_k, np.zeros_like(mask), u_p, f_k, stance) == {}


# ---------------------------------------------------------------------------------------------- QP, timing
def test_qp_statistics():
    ok = np.array([True, False, True, False, True])
    stance = np.array([False, True, True, True, False])
    times = np.array([9.0, 1.0, 2.0, 6.0, 9.0])
    out = mx.qp_statistics(ok, times, stance, 3, [Path("a.npz")])
    assert out == {"qp_fallbacks": 2, "qp_fallback_fraction": 0.4, "qp_solves": 3, "qp_saved_failures": ["a.npz"],
                   "qp_solve_time_mean_s": 3.0, "qp_solve_time_max_s": 6.0}
    assert "qp_solve_time_mean_s" not in mx.qp_statistics(ok, times, np.zeros(5, bool), 0)


def test_tick_timings_mean_and_medians():
    out = mx.tick_timings([1.0, 2.0, 102.0], [3.0, 1.0, 2.0, 50.0])
    assert out == {"controller_tick_time_mean_s": 35.0, "controller_tick_time_median_s": 2.0,
                   "physics_step_time_median_s": 2.5}


# ---------------------------------------------------------------------------------------------- work, CoT
def test_known_power_trace_gives_known_work_and_cost_of_transport():
    n, dt, weight = 1000, 1e-3, 50.0
    x = np.linspace(0.0, 2.0, n)  # 2 m
    power = np.where(np.arange(n) % 2 == 0, 10.0, -10.0)  # [W]: positive half the time
    abs_power = np.abs(power)
    abs_power_stance = np.full(n, 4.0)
    out = mx.motor_work(x, power, abs_power, abs_power_stance, dt, weight)
    assert out["distance_m"] == 2.0
    assert out["motor_positive_work_J"] == pytest.approx(5.0, rel=1e-12)
    assert out["motor_abs_work_J"] == pytest.approx(10.0, rel=1e-12)
    assert out["motor_abs_work_stance_J"] == pytest.approx(4.0, rel=1e-12)
    assert out["motor_abs_work_swing_J"] == pytest.approx(6.0, rel=1e-12)
    assert out["motor_abs_work_stance_J"] + out["motor_abs_work_swing_J"] == out["motor_abs_work_J"]
    assert out["motor_work_per_distance_J_per_m"] == pytest.approx(5.0, rel=1e-12)
    assert out["cost_of_transport"] == pytest.approx(0.1, rel=1e-12)
    assert out["cost_of_transport_positive_work"] == pytest.approx(0.05, rel=1e-12)
    assert out["cost_of_transport_stance"] == pytest.approx(0.04, rel=1e-12)
    assert out["cost_of_transport_swing"] == pytest.approx(0.06, rel=1e-12)
    assert out["cost_of_transport_stance"] + out["cost_of_transport_swing"] == pytest.approx(
        out["cost_of_transport"], rel=1e-14)


def test_no_cost_of_transport_without_distance():
    out = mx.motor_work(np.full(10, 0.3), np.ones(10), np.ones(10), np.zeros(10), 1e-3, 50.0)
    assert out["cost_of_transport"] is None and out["motor_work_per_distance_J_per_m"] is None
    assert "cost_of_transport_stance" not in out
    assert out["motor_abs_work_J"] == pytest.approx(0.01, rel=1e-12)


# ---------------------------------------------------------------------------------------------- events
EVENTS = [(0.1, "touchdown", ("HR", "FL")), (0.25, "takeoff", ()), (0.4, "touchdown", ("HL", "FR")),
          (0.6, "takeoff", ()), (0.7, "touchdown", ("HR", "FL"))]  # the last stance has not ended


def test_stance_durations_from_events():
    assert mx.stance_durations(EVENTS, 0.0) == pytest.approx([0.15, 0.2], rel=1e-12)
    assert mx.stance_durations(EVENTS, 0.3) == pytest.approx([0.2], rel=1e-12)
    assert mx.stance_duration_mean(EVENTS, 0.0)["stance_duration_mean_s"] == pytest.approx(0.175, rel=1e-12)
    assert mx.stance_duration_mean(EVENTS, 0.65) == {}


def test_foot_slip_in_mm():
    slips = [(0.25, 0.004), (0.6, 0.006)]
    out = mx.foot_slip(slips, 0.0)
    assert out["stance_foot_slip_mean_mm"] == pytest.approx(5.0, rel=1e-12)
    assert out["stance_foot_slip_max_mm"] == pytest.approx(6.0, rel=1e-12)
    assert mx.foot_slip(slips, 0.5)["stance_foot_slip_mean_mm"] == pytest.approx(6.0, rel=1e-12)
    assert mx.foot_slip(slips, 1.0) == {}


def test_baseline_comparison():
    elastic = {"cost_of_transport": 0.5, "cost_of_transport_stance": 0.1}
    base = {"cost_of_transport": 1.0, "cost_of_transport_stance": 0.4, "mean_speed": 0.9, "fell": False}
    out = mx.baseline_comparison(elastic, base)
    assert set(out["baseline_no_springs"]) == set(mx.BASELINE_KEYS)
    assert out["baseline_no_springs"]["mean_speed"] == 0.9 and out["baseline_no_springs"]["qp_fallbacks"] is None
    assert out["cot_ratio_baseline_to_elastic"] == 2.0
    assert out["stance_cot_ratio_baseline_to_elastic"] == 4.0
    none = mx.baseline_comparison({"cost_of_transport": None}, base)
    assert none["cot_ratio_baseline_to_elastic"] is None and none["stance_cot_ratio_baseline_to_elastic"] is None


# ---------------------------------------------------------------------------------------------- trunk wrench
def test_delivered_wrench_of_a_coupled_joint_in_closed_form():
    """One joint coupled to the trunk's x by c, no contact: Δv̇ = M⁻¹ τ, trunk x̃ = -c τ_j / (m I_j - c²)."""
    m, I, Ij, c, tau_j = 4.0, 0.1, 0.02, 0.05, 1.5
    M = np.array([[m, 0, 0, c], [0, m, 0, 0], [0, 0, I, 0], [c, 0, 0, Ij]])
    w = mx.delivered_wrench(M, np.zeros((0, 4)), [0, 0, 0, tau_j], np.diag([m, m, I]))
    np.testing.assert_allclose(w, [-m * c * tau_j / (m * Ij - c * c), 0.0, 0.0], rtol=1e-12, atol=1e-12)


def test_delivered_wrench_with_a_contact_that_fixes_x():
    M = np.array([[4.0, 0, 0, 0.05], [0, 4.0, 0, 0], [0, 0, 0.1, 0], [0.05, 0, 0, 0.02]])
    J = np.array([[1.0, 0, 0, 0]])  # the trunk's x does not accelerate
    w = mx.delivered_wrench(M, J, [0, 0, 0, 1.5], np.diag([4.0, 4.0, 0.1]))
    np.testing.assert_allclose(w, [0.0, 0.0, 0.0], atol=1e-12)


def test_delivered_wrench_is_the_difference_of_the_motions_with_and_without_motors():
    """Against eq. (1) solved twice by the library (h, known forces and J̇v cancel in the difference)."""
    from wbc_modes.control.qp import solve_passive

    rng = np.random.default_rng(3)
    nv, nc = 11, 2
    A = rng.normal(size=(nv, nv))
    M = A @ A.T + nv * np.eye(nv)
    J = rng.normal(size=(2 * nc, nv))
    h, f_known, jdv = rng.normal(size=nv), rng.normal(size=nv), rng.normal(size=2 * nc)
    tau = np.concatenate([np.zeros(3), rng.normal(size=nv - 3)])
    M_b = np.diag([4.3, 4.3, 0.1])
    with_motors = solve_passive(M, h, J, jdv, f_known + tau)[:3]
    passive = solve_passive(M, h, J, jdv, f_known)[:3]
    np.testing.assert_allclose(mx.delivered_wrench(M, J, tau, M_b), M_b @ (with_motors - passive),
                               rtol=1e-9, atol=1e-9)


def test_delivered_wrench_rejects_singular_and_misshaped_systems():
    with pytest.raises(NumericalError):
        mx.delivered_wrench(np.zeros((4, 4)), np.zeros((1, 4)), np.ones(4), np.eye(3))
    with pytest.raises(ParameterError):
        mx.delivered_wrench(np.eye(4), np.zeros((1, 3)), np.ones(4), np.eye(3))


def test_delivered_wrenches_are_the_rows_solved_one_by_one_and_nan_where_singular():
    """The stacked solve (the run summary's) equals :func:`delivered_wrench` row by row; a singular row is NaN
    and does not spoil the others (their stacked solve fails, so they are solved one by one)."""
    rng = np.random.default_rng(5)
    nv, nc, rows = 11, 2, 6
    A = rng.normal(size=(rows, nv, nv))
    M = A @ A.transpose(0, 2, 1) + nv * np.eye(nv)
    J = rng.normal(size=(rows, 2 * nc, nv))
    tau = np.concatenate([np.zeros((rows, 3)), rng.normal(size=(rows, nv - 3))], axis=1)
    M_b = np.diag([4.3, 4.3, 0.1])
    one_by_one = np.array([mx.delivered_wrench(M[i], J[i], tau[i], M_b) for i in range(rows)])
    np.testing.assert_allclose(mx.delivered_wrenches(M, J, tau, M_b), one_by_one, rtol=1e-12, atol=1e-12)
    M[2], J[2] = 0.0, 0.0  # a singular contact system in the stack
    got = mx.delivered_wrenches(M, J, tau, M_b)
    assert np.isnan(got[2]).all()
    np.testing.assert_allclose(np.delete(got, 2, axis=0), np.delete(one_by_one, 2, axis=0), rtol=1e-12, atol=1e-12)
    with pytest.raises(ParameterError, match="do not fit"):
        mx.delivered_wrenches(M, J[:, :, :3], tau, M_b)
    with pytest.raises(ParameterError, match="not stacks"):
        mx.delivered_wrenches(M[0], J[0], tau[0], M_b)


def test_wrench_errors_rms_of_force_norm_and_moment():
    cmd = np.tile([10.0, 40.0, 0.5], (4, 1))
    dlv = cmd + np.array([[3.0, 4.0, 0.2], [-3.0, -4.0, -0.2], [0.0, 5.0, 0.2], [5.0, 0.0, -0.2]])
    out = mx.wrench_errors(dlv, cmd)
    assert out["wrench_error_rms_N"] == pytest.approx(5.0, rel=1e-12)
    assert out["wrench_error_rms_Nm"] == pytest.approx(0.2, rel=1e-12)
    with pytest.raises(ParameterError):
        mx.wrench_errors(np.zeros((0, 3)), np.zeros((0, 3)))


def test_bound_active_on_the_cone_and_the_minimum_normal_force():
    mu, fz_min = 0.8, 8.0
    grf = np.array([
        [[1.0, 20.0], [0.0, 0.0]],   # inside; the other foot is not in stance (its zeros would bind)
        [[16.0, 20.0], [0.0, 30.0]],  # |λx| = μ λz on foot 0
        [[-2.0, 30.0], [0.0, 8.0]],  # λz = f_z,min on foot 1
        [[15.9, 20.0], [0.0, 8.01]],  # close, not binding
        [[16.0, 20.0], [0.0, 30.0]],  # binds, but on a foot that is not in stance
    ])
    feet = np.array([[True, False], [True, True], [True, True], [True, True], [False, True]])
    np.testing.assert_array_equal(mx.bound_active(grf, feet, mu, fz_min), [False, True, True, False, False])
    assert mx.bound_active_fraction(grf, feet, mu, fz_min) == {"wrench_bound_active_fraction": 0.4}
    assert mx.bound_active_fraction(np.zeros((0, 2, 2)), np.zeros((0, 2), bool), mu, fz_min) == {}


# ---------------------------------------------------------------------------------------------- the robot scenario
def _run(name: str, energy: float, duration: float, options: dict):
    from sim.scenarios import ScenarioConfig, make_scenario

    sc = make_scenario(ScenarioConfig(name, energy=energy, duration=duration,
                                      options={"qp_save_dir": None, **options}))
    while sc.step():
        pass
    return sc


def _compare(ref: dict, got: dict, path: str = "") -> list[str]:
    """Keys of ``ref`` (timings excluded) whose value in ``got`` differs; floats to :data:`REL`."""
    bad = []
    for k, v in ref.items():
        if TIMING.search(k):
            continue
        if k not in got:
            bad.append(f"{path}{k}: missing")
        elif isinstance(v, dict):
            bad += _compare(v, got[k], f"{path}{k}.")
        elif isinstance(v, float) and isinstance(got[k], float):
            if got[k] != pytest.approx(v, rel=REL, abs=0.0):
                bad.append(f"{path}{k}: {got[k]!r} != {v!r}")
        elif got[k] != v or type(got[k]) is not type(v):
            bad.append(f"{path}{k}: {got[k]!r} != {v!r}")
    return bad


@pytest.fixture(scope="module")
def fixture_runs():
    return {key: _run(*args) for key, args in FIXTURE_RUNS.items()}


@pytest.mark.parametrize("key", list(FIXTURE_RUNS))
def test_summary_matches_the_stored_fixture(fixture_runs, key):
    """Every stored key (timings excluded) has its stored value: the metrics refactor kept the numbers.

    Floats agree to :data:`REL` (the refactor itself was checked bit for bit: the former ``summary()`` applied to
    the new log gives the same dict; the margin is the runs' own rounding scatter).
    """
    ref = json.loads(FIXTURE.read_text())["runs"][key]
    got = fixture_runs[key].summary()
    assert _compare(ref, got) == []


def test_new_summary_keys(fixture_runs):
    for key, sc in fixture_runs.items():
        s = sc.summary()
        for k in NEW_KEYS:
            assert isinstance(s[k], float) and math.isfinite(s[k]), (key, k)
        assert s["planned_speed"] == sc.ctrl.planner.speed(sc.energy)
        assert 0.0 <= s["wrench_bound_active_fraction"] <= 1.0
        assert s["wrench_error_rms_N"] >= 0.0 and s["wrench_error_rms_Nm"] >= 0.0
        assert s == sc.summary()  # the lazily computed delivered wrenches are not recomputed differently
        if sc.baseline is not None:  # the baseline's mean speed over the elastic robot's
            assert s["baseline_speed_ratio"] == pytest.approx(s["baseline_no_springs"]["mean_speed"] / s["mean_speed"])


def test_summary_before_the_first_tick_has_the_run_keys_only():
    from sim.scenarios import ScenarioConfig, make_scenario

    sc = make_scenario(ScenarioConfig("trot", energy=12.0, duration=0.5, options={"qp_save_dir": None}))
    s = sc.summary()
    assert s["ticks"] == 0 and s["sim_time"] == 0.0 and s["planned_speed"] == sc.ctrl.planner.speed(12.0)
    assert "mean_speed" not in s and "wrench_error_rms_N" not in s


def test_log_keeps_its_former_attribute_names(fixture_runs):
    sc = fixture_runs["pronk_14J_1s"]
    n = sc.ticks
    assert len(sc.log) == n
    np.testing.assert_array_equal(sc.log_xb[:n], sc.log["q"][:, :3])
    np.testing.assert_array_equal(sc.log_Ed[:n], sc.log["E_d"])
    np.testing.assert_array_equal(sc.log_stance_mask[:n], sc.log["stance_joints"])
    assert sc.log_t.shape == (sc.log.capacity,)


def test_delivered_wrench_is_the_qp_solutions():
    """On every stance tick whose QP solved, the scenario's delivered wrench is M_b (v̇_b − v̇_b,p) of the QP's
    own solution (captured from the solver), to the QP's dynamics tolerance."""
    from sim.scenarios import ScenarioConfig, make_scenario

    sc = make_scenario(ScenarioConfig("trot", energy=14.0, duration=0.6, options={"qp_save_dir": None}))
    solve, seen = sc.ctrl.qp.solve, []

    def capture(prob, **kw):
        sol = solve(prob, **kw)
        seen.append((sol.ok, sc.ctrl.reduced.M_b @ (sol.qdd[:3] - prob.qdd_passive[:3])))
        return sol

    sc.ctrl.qp.solve = capture
    while sc.step():
        pass
    stance = sc.log["stance"] > 0
    delivered = sc.metrics.delivered_wrenches()[stance]
    assert len(seen) == stance.sum() > 100
    ok = np.array([s[0] for s in seen])
    assert ok.all()
    # measured ≤ 2e-8 N at QP dynamics residuals ≤ 1e-9; the QP accepts residuals up to 1e-6 (x ≈ 20 here)
    np.testing.assert_allclose(delivered, np.array([s[1] for s in seen]), rtol=0, atol=1e-4)
    assert np.all(np.isnan(sc.log["wrench_delivered"][~stance]))


def _record() -> None:
    runs = {}
    for key, args in FIXTURE_RUNS.items():
        runs[key] = _run(*args).summary()
    FIXTURE.write_text(json.dumps({"recorded_by": "tests/unit/test_metrics.py --record", "runs": runs}, indent=1)
                       + "\n")


if __name__ == "__main__":
    if "--record" in sys.argv:
        _record()
