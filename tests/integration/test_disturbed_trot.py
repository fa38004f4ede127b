"""Disturbed full-robot runs: a pushed trot recovers; a fall, a simulation NaN and a QP failure each end the
run cleanly with its reason in the summary and the recording flushed."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sim.recording import read_rrd
from sim.runner import Runner
from sim.scenarios import ScenarioConfig
from sim.scenarios.robot import TrotScenario
from wbc_modes.errors import ParameterError, QPError


def _trot(duration: float, disturbances: dict | None = None, **kw: Any) -> TrotScenario:
    opts = {"qp_save_dir": None, **({"disturbances": disturbances} if disturbances is not None else {})}
    return TrotScenario(ScenarioConfig("trot", energy=10.0, duration=duration, options=opts, **kw))


def test_pushed_trot_recovers() -> None:
    sc = _trot(3.0, {"push": {"impulse_x": 1.0, "t": 1.5}})
    s = Runner(sc, progress=False, keep_log=False).run().summary
    assert s["fell"] is False and s["fall_reason"] is None
    assert s["disturbance"] == {"pushes": [{"impulse_x": 1.0, "impulse_z": 0.0, "t": 1.5, "phase": None}]}
    assert [p["t"] for p in s["pushes_applied"]] == [pytest.approx(1.5)]
    assert s["recovery_time_s"] is not None and 0.0 <= s["recovery_time_s"] <= 0.5
    assert s["recovery_times_s"] == [s["recovery_time_s"]]


def test_undisturbed_run_reports_no_recovery() -> None:
    s = Runner(_trot(0.2), progress=False, keep_log=False).run().summary
    assert s["disturbance"] == {} and s["recovery_time_s"] is None


def test_bad_disturbance_option_is_a_parameter_error() -> None:
    with pytest.raises(ParameterError, match=r"disturbances\.ground\.mu"):
        _trot(0.2, {"ground": {"mu": float("nan")}})


def _check_flushed(rrd: Path, js: Path, reason: str) -> dict:
    s = json.loads(js.read_text())
    assert s["fell"] is True and reason in s["fall_reason"]
    assert "error" not in s  # ended cleanly, not by an exception
    rec = read_rrd(rrd)
    t = rec["/energy/E"].time
    assert t.size == s["ticks"] and t[-1] == pytest.approx(s["sim_time_s"], abs=1e-9)
    return s


def test_a_big_push_is_a_fall_with_its_reason(tmp_path: Path) -> None:
    sc = _trot(3.0, {"push": {"impulse_x": -15.0, "t": 1.0}})
    Runner(sc, record=tmp_path / "r.rrd", json_path=tmp_path / "r.json", progress=False).run()
    s = _check_flushed(tmp_path / "r.rrd", tmp_path / "r.json", "pitch too large")
    assert 1.0 < s["sim_time_s"] < 1.5 and s["recovery_time_s"] is None


def test_simulation_nan_ends_the_run_cleanly(tmp_path: Path) -> None:
    sc = _trot(1.0)
    step = sc.ctrl.step

    def nan_after(st: Any) -> Any:  # the controller emits a NaN torque from 0.3 s on
        out = step(st)
        if st.t >= 0.3:
            out.tau[:] = np.nan
        return out

    sc.ctrl.step = nan_after  # type: ignore[method-assign]
    Runner(sc, record=tmp_path / "n.rrd", json_path=tmp_path / "n.json", progress=False).run()
    s = _check_flushed(tmp_path / "n.rrd", tmp_path / "n.json", "non-finite")
    assert s["sim_time_s"] == pytest.approx(0.301, abs=1e-3)


def test_qp_failure_ends_the_run_cleanly(tmp_path: Path) -> None:
    sc = _trot(1.0)
    step = sc.ctrl.step

    def fail_after(st: Any) -> Any:
        if st.t >= 0.2:
            raise QPError("solver returned status 'primal infeasible' (injected)")
        return step(st)

    sc.ctrl.step = fail_after  # type: ignore[method-assign]
    Runner(sc, record=tmp_path / "q.rrd", json_path=tmp_path / "q.json", progress=False).run()
    s = _check_flushed(tmp_path / "q.rrd", tmp_path / "q.json", "QPError")
    assert "primal infeasible" in s["fall_reason"] and s["sim_time_s"] == pytest.approx(0.2, abs=1.5e-3)


def test_scuff_reflex_carries_the_14J_trot_over_a_stiffer_radial_spring() -> None:
    """k_r x 1.1 on the plant only, with the model's springs (``spring_adaptation = 0``): the swing legs cannot
    shorten as far as the nominal spring compensation expects and a foot drags on the ground; with the scuff
    reflex (the default) the trot runs on, without it (the ``scuff`` reflex removed) it pitches over (measured: at
    0.87 s).  The springs' estimate (the default) holds it without the reflex too."""
    out = {}
    for name, ctrl in (("reflex", {"spring_adaptation": 0.0}),
                       ("neither", {"spring_adaptation": 0.0, "swing_reflexes": {"scuff": None}}),
                       ("estimate", {"swing_reflexes": {"scuff": None}})):
        opts: dict[str, Any] = {"qp_save_dir": None, "disturbances": {"mismatch": {"k_r": 1.1}}, "controller": ctrl}
        sc = TrotScenario(ScenarioConfig("trot", energy=14.0, duration=3.0, options=opts))
        out[name] = Runner(sc, progress=False, keep_log=False).run().summary
    assert out["reflex"]["fell"] is False and out["reflex"]["mean_speed"] > 0.9 * out["reflex"]["planned_speed"]
    assert out["neither"]["fell"] is True and "pitch" in out["neither"]["fall_reason"]
    assert out["estimate"]["fell"] is False and out["estimate"]["mean_speed"] > 0.9 * out["estimate"]["planned_speed"]


def test_ground_estimate_carries_the_14J_trot_up_a_slope() -> None:
    """A 3° slope from x = 1 m: with the ground measured from the stance feet (the default, ``"plane"``) the
    swing legs clear the slope and the trot climbs it; assuming level ground at z = 0 (``"flat"``, the
    paper's) the rising ground eats the clearance and the trot pitches over (measured: at 1.9 s).  The logged
    estimate (``ground/estimate``) ends on the slope, and its roughness stays a fraction of a millimetre: the
    line predicts every foothold on a plane (so the swings keep their clearance, no roughness margin)."""
    out, est = {}, {}
    for ground in ("plane", "flat"):
        opts: dict[str, Any] = {"qp_save_dir": None, "controller": {"ground": ground},
                                "disturbances": {"ground": {"terrain": "slope", "slope_deg": 3.0}}}
        sc = TrotScenario(ScenarioConfig("trot", energy=14.0, duration=3.5, options=opts))
        out[ground] = Runner(sc, progress=False, keep_log=False).run().summary
        est[ground] = sc.frame()["ground/estimate"]
    assert out["plane"]["fell"] is False and out["plane"]["distance_m"] > 2.0  # well onto the slope
    assert out["flat"]["fell"] is True
    z_g, slope, roughness = est["plane"]
    assert slope == pytest.approx(np.tan(np.radians(3.0)), abs=0.003) and 0.0 <= roughness < 5e-4
    assert np.all(est["flat"] == 0.0)


@pytest.mark.slow  # an opt-in swing setting (off in every preset), two 4 s runs
def test_swing_observer_carries_the_14J_trot_over_longer_springs() -> None:
    """r0 x 1.05 on the plant only, with the model's springs (``spring_adaptation = 0``): the swing legs' springs
    push them longer than the model's; with the disturbance observer (opt-in, ``observer_time_constant`` = 10 ms)
    the trot runs on, without it it pitches over (measured: at 1.55 s)."""
    out = {}
    for t_o in (0.01, 0.0):
        opts: dict[str, Any] = {"qp_save_dir": None,
                                "controller": {"observer_time_constant": t_o, "spring_adaptation": 0.0},
                                "disturbances": {"mismatch": {"r0": 1.05}}}
        sc = TrotScenario(ScenarioConfig("trot", energy=14.0, duration=4.0, options=opts))  # metrics after 2 s
        out[t_o] = Runner(sc, progress=False, keep_log=False).run().summary
    assert out[0.01]["fell"] is False and out[0.01]["mean_speed"] > 0.9 * out[0.01]["planned_speed"]
    assert out[0.0]["fell"] is True
