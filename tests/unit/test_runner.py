"""The run loop: JSON summary on a normal end, a scenario exception, Ctrl-C, a fall and a setup failure;
config validation and speed -> energy; the in-memory log, its dump and plots; the progress bar."""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from test_recording import FAKE_CHANNELS, FakeScenario, check_log_against_truth

from sim.runner import Runner, SimLog, resolve_config, validate_config, write_json
from sim.scenarios import SCENARIOS, ScenarioConfig
from wbc_modes.errors import (
    EnergyOutOfRangeError,
    ParameterError,
    PlanningError,
    SimulationError,
    WbcModesError,
)


@pytest.fixture
def fake_registered(monkeypatch: pytest.MonkeyPatch) -> str:
    monkeypatch.setitem(SCENARIOS, "fake", "test_recording:FakeScenario")
    return "fake"


def _cfg(**kw: Any) -> ScenarioConfig:
    options = kw.pop("options", {})
    base = dict(scenario="fake", energy=14.0, duration=0.5)
    base.update(kw)
    return ScenarioConfig(**base, options=options)


def test_summary_of_a_normal_run(tmp_path: Path, fake_registered: str) -> None:
    js = tmp_path / "out" / "s.json"
    result = Runner(_cfg(), json_path=js, progress=False).run()
    data = json.loads(js.read_text())
    assert data == result.summary
    assert data["ticks"] == 500
    assert data["sim_time_s"] == pytest.approx(0.5)
    assert data["wall_time_s"] > 0
    assert data["real_time_factor"] == pytest.approx(0.5 / data["wall_time_s"])
    assert data["interrupted"] is False and "error" not in data
    assert data["steps"] == 500 and data["fell"] is False  # the scenario's own summary is merged in
    assert data["config"]["energy"] == 14.0 and data["recording"] is None
    check_log_against_truth(result.log, 500)


def test_scenario_exception_writes_error_and_reraises_as_library_error(tmp_path: Path) -> None:
    js = tmp_path / "s.json"
    runner = Runner(FakeScenario(_cfg(options={"fail_at": 77})), json_path=js, progress=False)
    with pytest.raises(SimulationError) as info:
        runner.run()
    assert isinstance(info.value, WbcModesError)
    assert isinstance(info.value.__cause__, RuntimeError)
    data = json.loads(js.read_text())
    assert data["ticks"] == 77
    assert (
        "RuntimeError" in data["error"] and "boom at tick 77" in data["error"] and "tick 77" in data["error"]
    )
    assert data["interrupted"] is False


def test_library_error_from_scenario_is_reraised_unchanged(tmp_path: Path) -> None:
    class Failing(FakeScenario):
        def step(self) -> bool:
            if self.k >= 9:
                raise PlanningError("no gait at E = 99 J; expected 8.8 <= E <= 20")
            return super().step()

    js = tmp_path / "s.json"
    with pytest.raises(PlanningError, match="no gait"):
        Runner(Failing(_cfg()), json_path=js, progress=False).run()
    assert json.loads(js.read_text())["error"].startswith("no gait")


def test_keyboard_interrupt_writes_interrupted(tmp_path: Path) -> None:
    js = tmp_path / "s.json"
    runner = Runner(FakeScenario(_cfg(options={"interrupt_at": 120})), json_path=js, progress=False)
    with pytest.raises(KeyboardInterrupt):
        runner.run()
    data = json.loads(js.read_text())
    assert data["interrupted"] is True and data["ticks"] == 120 and "error" not in data
    check_log_against_truth(runner.log, 120)


def test_a_fall_is_a_normal_end(tmp_path: Path) -> None:
    result = Runner(FakeScenario(_cfg(options={"fall_at": 50})), progress=False).run()
    assert result.summary["fell"] is True and result.summary["ticks"] == 50
    assert result.summary["fall_reason"] == "test fall"


def test_setup_failure_is_a_simulation_error_with_summary(
    tmp_path: Path, fake_registered: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken_init(self: FakeScenario, config: ScenarioConfig) -> None:
        raise ValueError("no URDF")

    monkeypatch.setattr(FakeScenario, "__init__", broken_init)
    js = tmp_path / "s.json"
    with pytest.raises(SimulationError, match="could not be set up: ValueError: no URDF"):
        Runner(_cfg(), json_path=js, progress=False).run()
    assert "no URDF" in json.loads(js.read_text())["error"]


@pytest.mark.parametrize(
    "kw, exc, match",
    [
        (dict(scenario="nope"), ParameterError, "unknown scenario 'nope'"),
        (dict(energy=float("nan")), ParameterError, "energy must be finite, got nan"),
        (dict(energy=float("inf")), ParameterError, "energy must be finite"),
        (dict(energy=3.0), EnergyOutOfRangeError, r"energy 3 J is outside .* 8.8 <= E <= 20 J"),
        (dict(energy=None, speed=float("nan")), ParameterError, "speed must be finite"),
        (dict(energy=None, speed=-1.0), ParameterError, "speed must be > 0"),
        (dict(speed=1.0), ParameterError, "not both"),
        (dict(duration=0.0), ParameterError, "duration must be > 0 s, got 0.0"),
        (dict(duration=float("nan")), ParameterError, "duration must be finite"),
        (dict(direction=0), ParameterError, "direction must be"),
    ],
)
def test_validate_config_names_the_bad_value(fake_registered: str, kw: dict, exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        validate_config(_cfg(**kw))


def test_unimportable_scenario_is_a_library_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(SCENARIOS, "ghost", "sim.scenarios.does_not_exist:Ghost")
    with pytest.raises(SimulationError, match="registered but not available"):
        validate_config(ScenarioConfig("ghost"))


def test_speed_goes_through_the_planner_inverse_map(fake_registered: str) -> None:
    calls = {}

    class Planner:
        def energy_for_speed(self, v: float) -> float:
            calls["v"] = v
            return 10.0 + 4.0 * v

    def factory(mu: float, energy_range: tuple[float, float]) -> Planner:
        calls["mu"] = mu
        return Planner()

    asked = _cfg(energy=None, speed=1.0)
    cfg = resolve_config(asked, planner_factory=factory)
    assert cfg.energy == pytest.approx(14.0) and calls == {"v": 1.0, "mu": 1.0}
    assert cfg.options["requested_speed"] == 1.0 and cfg.speed is None  # the speed is kept as an option
    assert "requested_speed" not in asked.options  # the user's config is not changed
    with pytest.raises(EnergyOutOfRangeError, match="speed 5 m/s needs energy 30 J"):
        resolve_config(_cfg(energy=None, speed=5.0), planner_factory=factory)


def test_scenario_hook_for_speed_is_preferred(fake_registered: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(FakeScenario, "energy_for_speed", staticmethod(lambda config, v: 12.5), raising=False)
    assert resolve_config(_cfg(energy=None, speed=0.7)).energy == 12.5


def test_unwritable_paths_fail_before_running(tmp_path: Path, fake_registered: str) -> None:
    blocker = tmp_path / "f"
    blocker.write_text("")
    with pytest.raises(OSError, match="cannot write"):
        Runner(_cfg(), json_path=blocker / "s.json")
    with pytest.raises(OSError, match="cannot write"):
        Runner(_cfg(), record=blocker / "r.rrd")


def test_log_dump_and_plots(tmp_path: Path) -> None:
    result = Runner(FakeScenario(_cfg(duration=0.3)), progress=False).run()
    npz = result.log.dump(tmp_path / "log.npz")
    with np.load(npz, allow_pickle=True) as z:
        np.testing.assert_allclose(z["energy/E/value"], result.log["energy/E"].array())
        assert z["trunk/x_b/value"].shape == (300, 3)
        assert z["scene/grf/value"].dtype == object  # ragged
    pngs = result.log.plot(tmp_path, "fake")
    assert {p.name for p in pngs} == {"fake_energy.png", "fake_trunk.png", "fake_control.png"}
    assert all(p.stat().st_size > 1000 for p in pngs)


def test_sim_log_rejects_undeclared_path() -> None:
    log = SimLog(FAKE_CHANNELS)
    with pytest.raises(SimulationError, match="not a declared channel"):
        log.append(0, 0.0, {"bogus": 1.0})


def test_progress_bar_when_asked(capsys: pytest.CaptureFixture[str]) -> None:
    Runner(FakeScenario(_cfg(duration=0.5)), progress=True).run()
    assert "sim-s" in capsys.readouterr().err


def test_no_progress_bar_off_a_tty(capsys: pytest.CaptureFixture[str]) -> None:
    Runner(FakeScenario(_cfg(duration=0.5)), progress=None).run()
    assert "sim-s" not in capsys.readouterr().err


def test_write_json_is_strict(tmp_path: Path) -> None:
    p = write_json(
        tmp_path / "a.json", {"x": np.float64(1.5), "nan": math.nan, "arr": np.arange(3), "p": tmp_path}
    )
    text = p.read_text()
    assert "NaN" not in text
    assert json.loads(text) == {"x": 1.5, "nan": None, "arr": [0, 1, 2], "p": str(tmp_path)}


@pytest.mark.parametrize("name, duration", [("reduced", 1.0), ("trot", 0.3)])
def test_real_scenario_recording_equals_its_log(name: str, duration: float, tmp_path: Path) -> None:
    """The same read-back check on the real scenarios."""
    from test_recording import assert_recording_matches_log

    rrd = tmp_path / f"{name}.rrd"
    result = Runner(ScenarioConfig(name, duration=duration), record=rrd, progress=False).run()
    assert result.summary["ticks"] > 0
    assert result.summary["real_time_factor"] > 0
    ticks = result.summary["ticks"]
    assert_recording_matches_log(rrd, result.log, ticks, every_channel_filled=False)
    if name == "reduced":  # the scene is built only on the frames its channels keep: one in ``scene_every``
        from sim.recording import read_rrd

        every = result.log.channels["scene/trunk"].every
        assert result.log["scene/trunk"].frames == list(range(0, ticks, every))
        assert len(read_rrd(rrd)["/scene/hips"].time) == len(range(0, ticks, every))
    if name == "trot":  # the robot in 3-D: URDF links moved by the joint states, forces at the feet, CoM
        from sim.recording import read_rrd

        entities = read_rrd(rrd)
        for link in ("trunk", "FL_thigh", "HR_shank"):
            assert f"/scene/robot/{link}" in entities, sorted(entities)
        assert "/scene/grf" in entities and "/scene/com/trail" in entities


def test_a_fall_detected_before_the_tick_logs_no_extra_frame(tmp_path: Path) -> None:
    """Like the robot scenarios: ``step()`` sees the fall and returns False without advancing time."""
    from test_recording import FakeScenario

    class FallsBeforeTick(FakeScenario):
        def step(self) -> bool:
            if self.k + 1 == 30:  # the fall is seen in the state read at the start of tick 30
                self.fell = True
                return False
            return super().step()

    result = Runner(FallsBeforeTick(_cfg()), progress=False).run()
    assert result.summary["fell"] is True
    assert result.summary["ticks"] == 30  # frames 0..29, the last one not repeated
    assert result.log.frames == 30


def test_a_scenario_config_is_frozen_owns_its_options_and_is_checked_at_construction() -> None:
    import dataclasses

    from sim.scenarios import ScenarioConfig

    opts = {"controller": {"kp": 6.0}}
    cfg = ScenarioConfig("trot", energy=12.0, options=opts)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.energy = 14.0  # type: ignore[misc]
    opts["springs"] = False
    assert cfg.options == {"controller": {"kp": 6.0}}  # its own copy
    assert dataclasses.replace(cfg, energy=14.0).energy == 14.0 and cfg.energy == 12.0
    assert ScenarioConfig("trot", robot=Path("robots/solo8")).robot == "robots/solo8"
    for kw, needle in (({"energy": "12"}, "energy must be a real number, got '12'"),
                       ({"duration": 0.0}, "duration must be > 0 s, got 0.0"),
                       ({"direction": 2}, "direction must be +1 (forward) or -1 (backward), got 2"),
                       ({"seed": 1.5}, "seed must be an integer, got 1.5"),
                       ({"energy": 12.0, "speed": 1.0}, "give an energy or a speed, not both"),
                       ({"options": [("a", 1)]}, "options must be a dict")):
        with pytest.raises(ParameterError, match=re.escape(needle)):
            ScenarioConfig("trot", **kw)


def test_a_gait_scenario_built_from_a_speed_runs_that_speeds_energy() -> None:
    """``make_scenario`` with a speed (no runner in between) plans the same energy the runner's
    :func:`resolve_config` gives, and keeps the speed for the record."""
    from sim.scenarios import make_scenario

    cfg = ScenarioConfig("trot", speed=0.8, duration=0.01, options={"qp_save_dir": None})
    sc = make_scenario(cfg)
    assert sc.energy == pytest.approx(resolve_config(cfg).energy, rel=1e-12)
    assert sc.requested_speed == 0.8 and sc.summary()["requested_speed"] == 0.8
