"""The reduced-model scenario (paper Fig. 8 and §V-C) through the Scenario contract, the runner and the CLI.

The default suite runs the full Fig. 8 case (E^d = 14 J, 6 s = 21 strides, ~5 s wall), the 10 J run
backwards, and the 10 -> 14 J switch; the longer both-directions runs are marked ``slow``.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sim.scenarios import ScenarioConfig, get_scenario, make_scenario
from sim.scenarios.base import Scenario
from wbc_modes.errors import EnergyOutOfRangeError, ParameterError, WbcModesError

REQUIRED_KEYS = {
    "scenario", "energy_target", "duration", "strides", "fell", "fall_reason", "mean_speed", "energy_error_rel",
    "max_abs_pitch_deg", "u_p_to_spring_ratio", "wall_time_s",
}

TRANSIENT = 5  # strides allowed for convergence (issue: "after at most 5 strides")


def _run(energy, duration, direction=1, **options):
    sc = make_scenario(ScenarioConfig("reduced", energy=energy, duration=duration, direction=direction,
                                      options=options))
    frames = []
    while sc.step():
        frames.append(sc.frame())
    frames.append(sc.frame())
    return sc, frames


def _check_converged(sc, energy, t_from=0.0):
    """The issue's claims after the transient: at every touch-down |E - E^d| <= 1 % E^d and |φ| <= 1e-3 rad;
    in every stance max ‖u_p‖ / ‖f_k‖ <= 5 % and (overall) decreasing."""
    sim = sc.sim
    strides = [s for s in sim.stride_metrics() if s["t"] > t_from]
    assert len(strides) > TRANSIENT + 3
    conv = strides[TRANSIENT:]
    for s in conv:
        assert s["energy_target"] == energy
        assert s["energy_error_rel"] <= 0.01, s
        assert abs(s["pitch"]) <= 1e-3, s
    ratios = np.array([s["u_p_to_spring_ratio"] for s in conv if not math.isnan(s["u_p_to_spring_ratio"])])
    assert len(ratios) >= 3 and np.all(ratios <= 0.05), ratios
    return ratios


@pytest.fixture(scope="module")
def fig8():
    return _run(14.0, 6.0)


def test_fig8_converges_and_does_not_fall(fig8):
    sc, _ = fig8
    summ = sc.summary()
    assert summ["fell"] is False and summ["fall_reason"] is None
    assert summ["strides"] >= 20
    ratios = _check_converged(sc, 14.0)
    assert ratios[-1] < 0.2 * ratios[0]  # still decreasing
    assert np.all(np.diff(ratios[:6]) < 0.0)
    # the transient is real: the first touch-down is off the target and pitched run-up
    first = sc.sim.stride_metrics()[0]
    assert first["energy_error_rel"] > 0.01
    assert summ["mean_speed"] == pytest.approx(sc.planner.speed(14.0), rel=0.05)
    assert summ["energy_error_rel"] <= 0.01
    assert summ["max_abs_pitch_deg"] <= math.degrees(1e-3)
    assert summ["u_p_to_spring_ratio"] <= 0.05


def test_fig8_frames_follow_the_channel_contract(fig8):
    sc, frames = fig8
    ch = sc.channels()
    kinds = {"scalar", "vector", "transform", "arrows", "points", "text"}
    assert all(spec.kind in kinds for spec in ch.values())
    for fr in frames[::250]:
        assert set(fr) <= set(ch)
        for path, value in fr.items():
            spec = ch[path]
            if spec.kind == "scalar":
                assert isinstance(value, float) and math.isfinite(value)
            elif spec.kind == "vector":
                assert np.shape(value) == (len(spec.names),)
            elif spec.kind == "transform":
                assert np.shape(value) == (7,) and np.linalg.norm(value[3:]) == pytest.approx(1.0)
            elif spec.kind == "arrows":
                assert np.shape(value)[1] == 6
            elif spec.kind == "points":
                assert np.shape(value)[1] == 3
            elif spec.kind == "text":
                assert value in ("flight", "single-hind", "single-front", "double", "stance")
    assert {fr["contact/phase"] for fr in frames} >= {"flight", "stance"}
    assert sc.time == pytest.approx(6.0) and sc.frame_dt == pytest.approx(2e-3)
    assert ch["scene/trunk"].every > 1


def test_summary_keys_and_json(fig8):
    sc, _ = fig8
    summ = sc.summary()
    assert REQUIRED_KEYS <= set(summ)
    assert summ["scenario"] == "reduced" and summ["energy_target"] == 14.0 and summ["duration"] == 6.0
    json.dumps(summ, allow_nan=False)


def test_energy_10_backwards():
    sc, _ = _run(10.0, 3.5, direction=-1)
    summ = sc.summary()
    assert not summ["fell"]
    _check_converged(sc, 10.0)
    assert summ["mean_speed"] > 0.0  # along the direction of travel
    assert summ["mean_speed"] == pytest.approx(sc.planner.speed(10.0), rel=0.05)
    assert sc.sim.touchdowns[-1].x_b[0] < -1.5


def test_energy_switch_10_to_14():
    sc, _ = _run(10.0, 6.0, energy_switch=[2.0, 14.0])
    summ = sc.summary()
    assert not summ["fell"] and summ["energy_target"] == 14.0
    before = [s for s in sc.sim.stride_metrics() if s["t"] < 2.0][TRANSIENT:]
    assert all(s["energy_error_rel"] <= 0.01 and s["energy_target"] == 10.0 for s in before)
    _check_converged(sc, 14.0, t_from=2.0)
    assert summ["mean_speed"] == pytest.approx(sc.planner.speed(14.0), rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("energy, direction", [(14.0, -1), (10.0, 1), (17.0, 1)])
def test_long_runs_both_directions(energy, direction):
    sc, _ = _run(energy, 10.0, direction=direction)
    summ = sc.summary()
    assert not summ["fell"] and summ["strides"] >= 30
    ratios = _check_converged(sc, energy)
    assert ratios[-1] <= ratios[0]
    assert summ["mean_speed"] == pytest.approx(sc.planner.speed(energy), rel=0.05)


def test_registry_and_options_validation():
    cls = get_scenario("reduced")
    assert issubclass(cls, Scenario) and cls.name == "reduced"
    with pytest.raises(ParameterError, match="unknown option"):
        make_scenario(ScenarioConfig("reduced", energy=14.0, duration=1.0, options={"bogus": 1}))
    with pytest.raises(ParameterError, match="energy_switch"):
        make_scenario(ScenarioConfig("reduced", energy=14.0, duration=1.0, options={"energy_switch": [1.0]}))
    with pytest.raises(EnergyOutOfRangeError):
        make_scenario(ScenarioConfig("reduced", energy=30.0, duration=1.0))
    with pytest.raises(WbcModesError):
        make_scenario(ScenarioConfig("reduced", energy=9.0, duration=1.0))  # no flight phase below ~9.2 J


def test_fall_is_reported_in_the_summary():
    sc, _ = _run(14.0, 1.0, initial_state=[0.0, 0.25, 0.0, 0.0, -5.0, 0.0], start="flight")
    summ = sc.summary()
    assert summ["fell"] is True and summ["fall_reason"] == "trunk_low"
    assert sc.time < 1.0
    json.dumps(summ, allow_nan=False)


def test_reduced_scenario_never_imports_pybullet():
    code = (
        "import sys\n"
        "from sim.scenarios import get_scenario\n"
        "get_scenario('reduced')\n"
        "import sim.scenarios.reduced, sim.hybrid, wbc_modes.planning\n"
        "assert 'pybullet' not in sys.modules, 'pybullet imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=Path(__file__).resolve().parents[2])


def test_cli_run_reduced_writes_the_json_summary(tmp_path):
    out = tmp_path / "reduced.json"
    cmd = [sys.executable, "-m", "sim.cli", "run", "reduced", "--energy", "14", "--duration", "1.5",
           "--json", str(out), "--outdir", str(tmp_path), "--no-record", "--no-progress"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=Path(__file__).resolve().parents[2], timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summ = json.loads(out.read_text())
    assert REQUIRED_KEYS <= set(summ)
    assert summ["fell"] is False and summ["strides"] >= 4 and summ["energy_target"] == 14.0


def test_planning_figures_are_written(tmp_path, saved_figures):
    """Figs 6 and 7 plot the planner's touch-down fit (eq. 15) and speed map: the exact points are the planner's
    own touch-downs at those energies, the polynomial passes within its stated error of them, the speed rises
    with the energy and the marked 10 / 14 J speeds are the planner's."""
    from sim.figures.planning import _planner, make_figures

    paths = make_figures(tmp_path, duration=1.0)
    assert [p.name for p in paths] == ["fig6_touchdown.png", "fig7_speed.png", "fig8_reduced_simulation.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    planner = _planner()
    (x_ax, z_ax, a_ax, r_ax) = saved_figures["fig6_touchdown.png"].axes
    E, x_exact = x_ax.lines[0].get_xydata().T
    for e, x in list(zip(E, x_exact))[::5]:  # an independent touch-down solve at the plotted energies
        plan = planner.touchdown(float(e), direction=+1)
        assert x == pytest.approx(100 * plan.x_b[0], abs=1e-6)  # [cm]
        assert r_ax.lines[0].get_ydata()[list(E).index(e)] == pytest.approx(100 * plan.r_atk, abs=1e-6)
    Ef, x_poly = x_ax.lines[1].get_xydata().T
    fit = planner.fit(direction=1)
    assert np.max(np.abs(np.interp(E, Ef, x_poly) - x_exact)) <= 100 * fit.max_error_x + 0.05  # [cm], interp
    speed_ax = saved_figures["fig7_speed.png"].axes[0]
    Es, v = speed_ax.lines[0].get_xydata().T
    assert np.all(np.diff(v) > 0) and np.all(np.diff(Es) > 0)
    marks = {float(ln.get_xdata()[0]): float(ln.get_ydata()[0]) for ln in speed_ax.lines[1:]}
    assert marks == {10.0: pytest.approx(planner.speed(10.0)), 14.0: pytest.approx(planner.speed(14.0))}


# ------------------------------------------------------------------ the recorded reference behaviour
_FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"


def _reference_recorder():
    import importlib.util

    spec = importlib.util.spec_from_file_location("record_hybrid_reference", _FIXTURES / "record_hybrid_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def reference():
    meta = json.loads((_FIXTURES / "hybrid_reference.json").read_text())
    with np.load(_FIXTURES / "hybrid_reference.npz") as data:
        arrays = {k: data[k] for k in data.files}
    return meta, arrays


def _event_clusters(events, t_events, tol=1e-9):
    """Events grouped by time (within ``tol`` s): per group the sorted (kind, leg, detail) and the phase after it.

    On the converged gait (|φ| ~ 1e-14 rad) both feet touch down, or arm, at the same instant to ~1e-14 s;
    which of the two events is located first is decided by rounding, so only the group is compared.
    """
    groups, cur, t_cur = [], [], None
    for e, t in zip(events, t_events):
        if cur and t - t_cur > tol:
            groups.append((sorted(x[:3] for x in cur), cur[-1][3]))
            cur = []
        if not cur:
            t_cur = t
        cur.append((e["kind"], e["leg"] or "", e["detail"], e["phase"]))
    if cur:
        groups.append((sorted(x[:3] for x in cur), cur[-1][3]))
    return groups


@pytest.mark.parametrize("case", ["fig8_14J", "switch_10_14J", "backward_10J"])
def test_simulator_reproduces_the_recorded_reference(reference, case):
    """The compiled simulator against the scipy ``solve_ivp`` one it replaced (recorded by
    tests/fixtures/record_hybrid_reference.py), 10 s per case, every 2 ms frame.

    Both run the same algorithm (DOP853 at rtol 1e-10 / atol 1e-11, the same step-size control, events
    located by Brent's method on the same interpolant), so they differ only by rounding — summation order
    in the stages, the controller's polynomial and its 3x3 solve: measured 2.4e-13 on the states and
    2.1e-14 s on the event times.  The bounds below are 10 times under the integrators' own local error
    tolerance (1e-10 relative): states 1e-9, event times 1e-9 s (the brief asks <= 1e-6 s), energies 1e-9 J,
    forces 1e-7 N (|F| up to ~1e3 N), summary and stride metrics 1e-9.  The one difference in the event
    list: in the converged gait both feet touch down (or arm) at the same instant to ~1e-14 s and which one
    is named first follows rounding, so events are compared in groups of equal time (:func:`_event_clusters`).
    """
    from sim.hybrid import PHASES, HybridSimulator

    meta, ref = reference
    rec_ref = meta["cases"][case]
    rr = _reference_recorder()
    energy, direction, duration, switches = rr.CASES[case]
    arrays, rec = rr.run_case(HybridSimulator, PHASES, energy, direction, duration, [tuple(s) for s in switches])
    np.testing.assert_array_equal(arrays["t"], ref[f"{case}/t"])
    assert len(rec["events"]) == len(rec_ref["events"])
    assert _event_clusters(rec["events"], arrays["event_t"]) == _event_clusters(rec_ref["events"], ref[f"{case}/event_t"])
    np.testing.assert_allclose(arrays["event_t"], ref[f"{case}/event_t"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(arrays["event_state"], ref[f"{case}/event_state"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(arrays["event_energy"], ref[f"{case}/event_energy"], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(arrays["phase"], ref[f"{case}/phase"])
    np.testing.assert_allclose(arrays["state"], ref[f"{case}/state"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(arrays["energy"], ref[f"{case}/energy"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(arrays["u_p"], ref[f"{case}/u_p"], rtol=0, atol=1e-7)
    np.testing.assert_allclose(arrays["grf"], ref[f"{case}/grf"], rtol=0, atol=1e-7)
    assert len(rec["stride_metrics"]) == len(rec_ref["stride_metrics"])
    for new, old in zip(rec["stride_metrics"], rec_ref["stride_metrics"]):
        for key in ("t", "energy", "energy_error_rel", "pitch", "x", "u_p_to_spring_ratio"):
            assert new[key] == pytest.approx(old[key], rel=0, abs=1e-9, nan_ok=True), key
    for key in ("strides", "fell", "converged_strides"):
        assert rec["summary"][key] == rec_ref["summary"][key]
    for key in ("mean_speed", "energy_error_rel", "max_abs_pitch_deg", "u_p_to_spring_ratio", "max_friction_ratio"):
        assert rec["summary"][key] == pytest.approx(rec_ref["summary"][key], rel=0, abs=1e-9), key


def test_the_reference_simulator_of_the_benchmark_still_loads():
    """bench/bench_reduced.py times today's simulator against the scipy-based one of
    ``record_hybrid_reference.REFERENCE_COMMIT``, loaded from git into today's package: the modules it imports
    that moved since are imported from where they are now."""
    ref = _reference_recorder()
    root = Path(__file__).resolve().parents[2]
    if subprocess.run(["git", "cat-file", "-e", f"{ref.REFERENCE_COMMIT}^{{commit}}"], cwd=root).returncode != 0:
        pytest.skip(f"this checkout has no history back to {ref.REFERENCE_COMMIT}")
    mod = ref.load_reference_module()
    assert hasattr(mod, "HybridSimulator")
