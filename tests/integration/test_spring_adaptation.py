"""The springs' estimate in closed loop (a PyBullet plant with other springs than the controller's model): it
finds the plant's r0 and k_α and holds the trot the model's r0 drops."""

from __future__ import annotations

from typing import Any

import pytest

from sim.runner import Runner
from sim.scenarios import ScenarioConfig
from sim.scenarios.robot import PronkScenario, TrotScenario


def _trot(duration: float, r0: float | None, **ctrl: Any) -> TrotScenario:
    opts: dict[str, Any] = {"qp_save_dir": None, "controller": ctrl}
    if r0 is not None:
        opts["disturbances"] = {"mismatch": {"r0": r0}}
    return TrotScenario(ScenarioConfig("trot", energy=14.0, duration=duration, options=opts))


@pytest.mark.parametrize("factor", [0.9, 1.1])
def test_estimate_finds_the_plants_rest_length_before_the_first_landing(factor: float) -> None:
    """The drop from rest (first touch-down at t ≈ 0.12 s) is enough for the least squares: r0 within 0.5 %."""
    sc = _trot(0.5, factor)
    assert sc.ctrl.settings.spring_adaptation > 0  # on in the default preset
    while sc.step() and not sc.n_touchdowns:
        pass
    assert 0.1 < sc.time < 0.2
    k_alpha, k_r, r0 = sc.ctrl.spring_estimate.factors
    assert r0 == pytest.approx(factor, abs=0.005)
    assert k_r == pytest.approx(1.0, abs=0.01) and k_alpha == pytest.approx(1.0, abs=0.01)
    while sc.step():
        pass
    assert sc.time == pytest.approx(0.5) and not sc.fell
    assert sc.ctrl.spring_estimate.factors[2] == pytest.approx(factor, abs=0.005)


@pytest.mark.parametrize(("name", "factor"), [("k_alpha", 0.9), ("k_r", 0.9)])
def test_estimate_finds_a_softer_spring(name: str, factor: float) -> None:
    sc = TrotScenario(ScenarioConfig("trot", energy=14.0, duration=1.0, options={
        "qp_save_dir": None, "disturbances": {"mismatch": {name: factor}}}))
    s = Runner(sc, progress=False, keep_log=False).run().summary
    assert s["fell"] is False
    est = s["spring_estimate"]
    assert est[name] == pytest.approx(factor, abs=0.02)
    assert est["r0"] == pytest.approx(1.0, abs=0.005)
    for other in {"k_alpha", "k_r"} - {name}:
        assert est[other] == pytest.approx(1.0, abs=0.02)


@pytest.mark.parametrize("scenario", [TrotScenario, PronkScenario])
def test_estimate_is_the_model_without_a_mismatch(scenario) -> None:
    """The plant is the model (PyBullet and Pinocchio agree to 1e-9): eq. (2) with the contact points' Jacobian
    explains every torque, and the estimate stays at the model's springs (with the foot centres' Jacobian the
    friction force's 5 mm lever read as k_α × 0.997)."""
    name = "trot" if scenario is TrotScenario else "pronk"
    sc = scenario(ScenarioConfig(name, energy=14.0, duration=2.0, options={"qp_save_dir": None}))
    s = Runner(sc, progress=False, keep_log=False).run().summary
    assert s["fell"] is False and sc.ctrl.spring_estimate.samples > 1000
    for k, v in s["spring_estimate"].items():
        assert v == pytest.approx(1.0, abs=1e-6), k


def test_shorter_springs_drop_the_model_and_not_the_estimate() -> None:
    """r0 × 0.9: with the model's r0 the held attack legs sit 3 cm short and the trot falls at its first landing
    (0.16 s); with the estimate it trots."""
    off = Runner(_trot(1.5, 0.9, spring_adaptation=0.0), progress=False, keep_log=False).run().summary
    assert off["fell"] is True and off["sim_time"] < 0.3 and off["spring_estimate"] is None
    on = Runner(_trot(1.5, 0.9), progress=False, keep_log=False).run().summary
    assert on["fell"] is False and on["strides"] >= 4
    assert on["spring_estimate"]["r0"] == pytest.approx(0.9, abs=0.005)


@pytest.mark.slow  # ≥ 10 s on 2 cores: `make test-all`
def test_matching_puts_the_trot_back_on_its_planned_mode() -> None:
    """r0 × 0.9 on the 10 J trot: with the estimate alone the trunk feels the plant's weaker springs and the
    trot runs slow (measured over 5 s: 0.76 of the planned speed, 5.5 % energy RMS); when the stance motors also
    make up the reduced model's spring wrench (``spring_matching``, the default) it runs as planned (0.97,
    1.2 %)."""
    out = {}
    for matching in (True, False):
        sc = TrotScenario(ScenarioConfig("trot", energy=10.0, duration=5.0, options={  # metrics from 2 s
            "qp_save_dir": None, "controller": {"spring_matching": matching},
            "disturbances": {"mismatch": {"r0": 0.9}}}))
        out[matching] = Runner(sc, progress=False, keep_log=False).run().summary
    on, off = out[True], out[False]
    assert on["fell"] is False and off["fell"] is False
    assert on["mean_speed"] == pytest.approx(on["planned_speed"], rel=0.1)
    assert off["mean_speed"] < 0.85 * off["planned_speed"]
    assert on["energy_rms_error_rel"] < 0.5 * off["energy_rms_error_rel"]
