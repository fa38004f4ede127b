"""sim.figures.energy on synthetic logs: the last complete stride and the PNGs written."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from sim.figures.energy import last_stride, leg_power_data, plot_leg_power, plot_range


def test_last_stride():
    st = np.array([0, 1, 1, 0, 2, 2, 0, 1, 1, 0, 2, 0, 1])
    assert last_stride(np.arange(st.size) * 1e-3, st) == (7, 12)
    with pytest.raises(ValueError):
        last_stride(np.arange(4), np.array([0, 1, 1, 0]))


def _fake(scale: float):
    n = 300
    st = np.where((np.arange(n) // 50) % 2 == 0, 1, 2).astype(np.int8)
    st[::50] = 0
    log = {"t": np.arange(n) * 1e-3, "stance": st, "tau_motor": scale * np.ones((n, 8)),
           "joint_power": scale * np.sin(np.arange(n))[:, None] * np.ones((1, 8)),
           "stance_feet": np.repeat((st == 1)[:, None], 4, axis=1)}
    return SimpleNamespace(log=log, desc=SimpleNamespace(leg_names=("FL", "FR", "HL", "HR")))


def test_leg_power_plots_each_robots_last_stride_per_leg():
    d = leg_power_data(_fake(1.0), _fake(0.5))
    a, b = last_stride(np.arange(300) * 1e-3, _fake(1.0).log["stance"])
    k = np.arange(a, b)
    for name, scale in (("elastic", 1.0), ("rigid", 0.5)):
        np.testing.assert_allclose(d[name]["t"], (k - a) * 1e-3)
        np.testing.assert_allclose(d[name]["mech"], 2 * scale * np.sin(k)[:, None] * np.ones((1, 4)))  # hip + knee
        loss = 0.3 / 0.225**2
        np.testing.assert_allclose(d[name]["elec"], np.maximum(2 * (scale * np.sin(k) + loss * scale**2), 0)[:, None]
                                   * np.ones((1, 4)))
    assert d["elastic"]["stance"].shape == (b - a, 4) and d["elastic"]["flight"].dtype == bool


def test_pngs_are_written(tmp_path):
    p = plot_leg_power(_fake(1.0), _fake(0.5), tmp_path / "lp.png")
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = [{"gait": g, "energy_target": e, "planned_speed": 0.1 * e, "mean_speed": 0.09 * e, "fell": e > 12,
             "max_abs_pitch_deg": 1.0, "energy_rms_error_rel": 0.01, "cost_of_transport": 1.0,
             "baseline_no_springs": {"cost_of_transport": 0.8}} for g in ("trot", "pronk") for e in (10.0, 12.0, 14.0)]
    q = plot_range(rows, tmp_path / "range.png")
    assert q.stat().st_size > 10_000


def test_the_cot_against_energy_figure_plots_each_run_its_baseline_and_the_bound(tmp_path):
    """Each elastic run at its energy under its swing, the eq. (19) runs' rigid baselines, the swing bound at the
    chosen clearance only (NaN where infeasible), sorted by energy; the PNG is written."""
    from sim.figures.energy import COT_MEASURES, cot_vs_energy_data, plot_cot_vs_energy

    runs = [{"run": "trot12_eq19", "robot": "elastic", "cost_of_transport": 1.0, "cost_of_transport_electrical": 8.0},
            {"run": "trot12_eq19", "robot": "rigid", "cost_of_transport": 0.7, "cost_of_transport_electrical": 3.0},
            {"run": "trot10_eq19", "robot": "elastic", "cost_of_transport": 1.2, "cost_of_transport_electrical": 8.2},
            {"run": "trot10_eq19", "robot": "rigid", "cost_of_transport": 0.74, "cost_of_transport_electrical": 3.1},
            {"run": "trot10_path", "robot": "elastic", "cost_of_transport": 1.3, "cost_of_transport_electrical": 5.7},
            {"run": "trot10_path", "robot": "rigid", "cost_of_transport": 0.75, "cost_of_transport_electrical": 3.2}]
    bound = [{"energy": 12.0, "clearance_m": 0.015, "feasible": False},
             {"energy": 10.0, "clearance_m": 0.015, "feasible": True, "cot_abs_work": 0.9, "cot_electrical": 5.5},
             {"energy": 10.0, "clearance_m": 0.005, "feasible": True, "cot_abs_work": 0.7, "cot_electrical": 4.0}]
    d = cot_vs_energy_data(runs, bound, 0.015)
    assert set(d) == {k for k, _, _ in COT_MEASURES}
    w = d["cost_of_transport"]
    np.testing.assert_array_equal(w["elastic, eq. (19)"], [[10.0, 12.0], [1.2, 1.0]])
    np.testing.assert_array_equal(w["rigid"], [[10.0, 12.0], [0.74, 0.7]])  # the eq. (19) runs' baselines
    np.testing.assert_array_equal(w["elastic, planned swing"], [[10.0], [1.3]])
    np.testing.assert_array_equal(w["swing bound"], [[10.0, 12.0], [0.9, np.nan]])
    assert d["cost_of_transport_electrical"]["swing bound"][1, 0] == 5.5
    assert d["cost_of_transport_positive_work_joints"]["elastic, eq. (19)"].size == 0  # not in the rows
    png = plot_cot_vs_energy(runs, bound, tmp_path / "cot.png", 0.015, note="commit test")
    assert png.stat().st_size > 10_000
