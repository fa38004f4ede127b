"""The ``commands`` scenario (sim/scenarios/commands.py): a timeline of locomotion commands on the full robot.

Fast: the timeline's checks (every bad entry named with its value, no simulation), the scenario's own refusals.
Default suite: docs/timelines/short.toml through ``wbc-modes run commands --timeline`` (the real runner): no fall,
standing at the end, every segment's keys, the recording's command channels, the figure's plotted data; a push at
a time during a commanded trot; a robot given by path.  Slow: docs/timelines/example.toml (≈ 37 s simulated).

Measured (short.toml, 11 s, ≈ 15 s wall): trot 0.8 → 0.799 m/s (settled 0.97 s after the command, from standing),
trot 1.0 → 1.008 m/s (0.47 s), pronk 1.0 → 0.984 m/s (0.52 s), stop → standing 0.39 s after it, max |φ| 1.48°.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sim.scenarios import ScenarioConfig, make_scenario
from sim.scenarios.commands import (
    DEFAULT_SETTLE,
    CommandsScenario,
    Timeline,
    TimelineError,
    commands_config,
)
from wbc_modes.errors import ParameterError

ROOT = Path(__file__).resolve().parents[2]
SHORT = ROOT / "docs" / "timelines" / "short.toml"
EXAMPLE = ROOT / "docs" / "timelines" / "example.toml"
SEGMENT_KEYS = {"t_start", "t_end", "command", "commanded_speed", "achieved_speed", "achieved_window_s",
                "settle_time_s", "max_abs_pitch_deg", "energy_rms_error_rel", "fell", "states"}


# ------------------------------------------------------------------------------------ the timeline (no sim)
def test_a_timeline_resolves_each_commands_defaults():
    tl = Timeline.parse([{"t": 0, "stand": True}, {"t": 1.0, "gait": "trot", "speed": 0.8}, {"t": 4, "speed": 1.0},
                         {"t": 6, "gait": "pronk"}, {"t": 8, "stop": True}, {"t": 10, "direction": -1},
                         {"t": 14, "speed": 0}], direction=1)
    got = [(c.t, c.kind, c.gait, c.speed, c.direction) for c in tl.commands]
    assert got == [(0.0, "stand", None, 0.0, 1), (1.0, "move", "trot", 0.8, 1), (4.0, "move", "trot", 1.0, 1),
                   (6.0, "move", "pronk", None, 1),  # another gait: its own start speed
                   (8.0, "stand", None, 0.0, 1),
                   (10.0, "move", "pronk", None, -1),  # the last move's gait and speed, reversed
                   (14.0, "stand", None, 0.0, -1)]  # speed = 0 is a stop
    assert tl.commands[2].given == {"speed": 1.0}
    assert tl.default_duration == 14.0 + DEFAULT_SETTLE


def test_the_example_files_parse_and_their_durations():
    short, example = Timeline.load(SHORT), Timeline.load(EXAMPLE)
    assert short.default_duration == 11.0  # its own duration key
    assert example.default_duration == example.end + DEFAULT_SETTLE
    assert 35.0 <= example.default_duration <= 45.0
    assert [c.kind for c in example.commands].count("stand") == 3
    assert [c.direction for c in example.commands if c.kind == "move"] == [1, 1, 1, -1]


@pytest.mark.parametrize("entries, message", [
    ([{"t": 0.0, "speeed": 0.8}], (r"#1 \(t = 0 s\): unknown key 'speeed' \(did you mean 'speed'\?\); expected one "
                                   r"of \['direction', 'gait', 'speed', 'stand', 'stop', 't'\]")),
    ([{"speed": 0.8}], r"#1: t \(its time \[s\]\) is required"),
    ([{"t": 1.0, "stand": True}, {"t": 1.0, "speed": 0.8}], r"#2 \(t = 1 s\): t must increase, got t = 1 s after t = 1 s"),
    ([{"t": 2.0, "stand": True}, {"t": 1.5, "speed": 0.8}], r"#2 \(t = 1.5 s\): t must increase"),
    ([{"t": -1.0, "stand": True}], r"#1: t must be a finite number >= 0 \[s\], got -1.0"),
    ([{"t": math.nan, "stand": True}], r"t must be a finite number >= 0 \[s\], got nan"),
    ([{"t": "1", "stand": True}], r"t must be a finite number >= 0 \[s\], got '1'"),
    ([{"t": 0.0, "stop": True, "speed": 0.8}], r"#1 \(t = 0 s\): stop takes no speed = 0.8"),
    ([{"t": 0.0, "stand": True, "gait": "trot"}], r"stand takes no gait = 'trot'"),
    ([{"t": 0.0, "stop": False}], r"stop must be true \(leave it out otherwise\), got False"),
    ([{"t": 0.0, "stop": True, "stand": True}], r"give stop or stand, not both"),
    ([{"t": 0.0, "gait": "gallop"}], r"unknown gait 'gallop'; expected one of \['trot', 'pronk'\]"),
    ([{"t": 0.0, "speed": 0.8, "direction": 2}], r"direction must be \+1 or -1, got 2"),
    ([{"t": 0.0, "speed": 0.8, "direction": True}], r"direction must be \+1 or -1, got True"),
    ([{"t": 0.0, "speed": -0.5}], r"speed must be a finite number >= 0 \[m/s\] .*got -0.5"),
    ([{"t": 0.0, "speed": math.inf}], r"speed must be a finite number >= 0 \[m/s\] .*got inf"),
    ([{"t": 0.0, "speed": 0, "gait": "trot"}], r"speed = 0 is a stop and takes no gait or direction"),
    ([{"t": 0.0}], r"#1 \(t = 0 s\): says nothing"),
    ([3.0], r"#1: must be a table"),
    ([], r"non-empty list"),
])
def test_a_bad_entry_is_named_with_its_value(entries, message):
    with pytest.raises(TimelineError, match=message) as err:
        Timeline.parse(entries, "tl.toml")
    assert isinstance(err.value, ParameterError)
    assert str(err.value).startswith("tl.toml: ")


def test_a_bad_file_is_named(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[[command]]\nt = 0.0\nstand = true\n[[command]\n")
    with pytest.raises(TimelineError, match=r"bad.toml: not a valid TOML timeline"):
        Timeline.load(bad)
    with pytest.raises(TimelineError, match=r"cannot read the timeline .*missing.toml"):
        Timeline.load(tmp_path / "missing.toml")
    top = tmp_path / "top.toml"
    top.write_text("durration = 3.0\n[[command]]\nt = 0.0\nstand = true\n")
    with pytest.raises(TimelineError, match=r"unknown top-level key 'durration' \(did you mean 'duration'"):
        Timeline.load(top)
    none = tmp_path / "none.toml"
    none.write_text("duration = 3.0\n")
    with pytest.raises(TimelineError, match=r"no \[\[command\]\] entries"):
        Timeline.load(none)
    dur = tmp_path / "dur.toml"
    dur.write_text("duration = -3.0\n[[command]]\nt = 0.0\nstand = true\n")
    with pytest.raises(TimelineError, match=r"duration must be a finite number > 0 \[s\], got -3.0"):
        Timeline.load(dur)


def test_a_speed_outside_its_gaits_range_is_named():
    tl = Timeline.parse([{"t": 0.5, "gait": "trot", "speed": 0.8}, {"t": 3.0, "gait": "pronk", "speed": 2.5}], "x")
    ranges = {"trot": (0.4, 1.8), "pronk": (0.3, 1.9)}
    with pytest.raises(TimelineError, match=r"#2 \(t = 3 s\): speed 2.5 m/s is outside the pronk's range "
                                            r"\[0.300, 1.900\] m/s"):
        tl.check_speeds(ranges.__getitem__)


def test_the_scenario_refuses_what_it_cannot_run():
    with pytest.raises(TimelineError, match="needs a timeline"):
        make_scenario(ScenarioConfig("commands"))
    with pytest.raises(ParameterError, match="takes its speeds from the timeline"):
        make_scenario(ScenarioConfig("commands", energy=12.0, options={"timeline": [{"t": 0, "stand": True}]}))
    with pytest.raises(ParameterError, match="option energy_switch does not apply to scenario 'commands'"):
        make_scenario(ScenarioConfig("commands", options={"timeline": [{"t": 0, "stand": True}],
                                                          "energy_switch": [1.0, 12.0]}))
    with pytest.raises(ParameterError, match="option timeline is for scenario 'commands' only"):
        make_scenario(ScenarioConfig("trot", options={"timeline": str(SHORT)}))


def test_the_cli_names_a_bad_timeline_before_anything_runs(tmp_path, capsys):
    from sim.cli import EXIT_USAGE, main

    bad = tmp_path / "bad.toml"
    bad.write_text("[[command]]\nt = 1.0\nstand = true\n[[command]]\nt = 0.5\ngait = \"trot\"\n")
    assert main(["run", "commands", "--timeline", str(bad), "--outdir", str(tmp_path), "--no-progress"]) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "#2 (t = 0.5 s): t must increase" in err[0]
    assert main(["run", "trot", "--timeline", str(SHORT), "--no-record", "--outdir", str(tmp_path)]) == EXIT_USAGE
    assert "--timeline is for scenario 'commands' only" in capsys.readouterr().err
    assert not (tmp_path / "commands.json").exists()


def test_a_speed_out_of_range_is_refused_when_the_robot_is_known():
    with pytest.raises(TimelineError, match=r"#2 \(t = 1 s\): speed 5 m/s is outside the trot's range"):
        make_scenario(commands_config([{"t": 0, "stand": True}, {"t": 1, "gait": "trot", "speed": 5.0}],
                                      options={"qp_save_dir": None}))


# ------------------------------------------------------------------------ the short timeline, through the CLI
@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> dict[str, Any]:
    """``wbc-modes run commands --timeline docs/timelines/short.toml``: its exit code, JSON, recording and figure
    (the figure object as saved, as the ``saved_figures`` fixture gives it)."""
    from matplotlib.figure import Figure

    from sim.cli import main

    out = tmp_path_factory.mktemp("commands")
    saved: dict[str, Any] = {}
    real = Figure.savefig

    def savefig(self, fname, *args, **kwargs):
        saved[Path(fname).name] = self
        return real(self, fname, *args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Figure, "savefig", savefig)
        code = main(["run", "commands", "--timeline", str(SHORT), "--outdir", str(out), "--no-progress",
                     "--option", "qp_save_dir=null"])
    return {"code": code, "out": out, "summary": json.loads((out / "commands.json").read_text()), "figures": saved}


def test_the_short_timeline_ends_standing_without_a_fall(short_run):
    assert short_run["code"] == 0
    s = short_run["summary"]
    assert s["fell"] is False and s["fall_reason"] is None, s["fall_reason"]
    assert s["final_state"] == "standing"
    assert s["duration"] == 11.0 and s["sim_time_s"] == pytest.approx(11.0, abs=2e-3)  # the file's duration
    assert s["ticks"] == 11000 and s["qp_fallbacks"] == 0
    assert set(s["states"]) == {"standing", "starting", "moving", "switching", "stopping"}
    assert s["max_abs_pitch_deg"] < 3.0


def test_the_short_timeline_has_one_segment_per_command(short_run):
    segs = short_run["summary"]["segments"]
    assert [g["command"] for g in segs] == [{"stand": True}, {"gait": "trot", "speed": 0.8}, {"speed": 1.0},
                                           {"gait": "pronk", "speed": 1.0}, {"stop": True}]
    for g in segs:
        assert SEGMENT_KEYS <= set(g), SEGMENT_KEYS - set(g)
        assert g["fell"] is False
    assert [g["t_start"] for g in segs] == [0.0, 0.5, 4.0, 6.5, 9.0]
    assert [g["t_end"] for g in segs] == [0.5, 4.0, 6.5, 9.0, pytest.approx(11.0, abs=2e-3)]
    assert [g["commanded_speed"] for g in segs] == [0.0, 0.8, 1.0, 1.0, 0.0]
    assert [g["achieved_window_s"] for g in segs] == [0.5, 2.0, 2.0, 2.0, pytest.approx(2.0, abs=2e-3)]
    for g in segs[1:4]:  # the moves reach their speeds, and settle there
        assert g["achieved_speed"] == pytest.approx(g["commanded_speed"], rel=0.10), g
        assert g["settle_time_s"] is not None and 0.0 < g["settle_time_s"] < 2.0, g
        assert g["energy_rms_error_rel"] is not None and g["energy_rms_error_rel"] < 0.15, g
    assert segs[0]["energy_rms_error_rel"] is None  # no gait ran
    assert segs[1]["states"][:2] == ["starting", "moving"] and "switching" in segs[3]["states"]
    stop = segs[4]
    assert stop["states"] == ["stopping", "standing"]
    assert stop["settle_time_s"] is not None and stop["settle_time_s"] < 1.5
    assert abs(stop["achieved_speed"]) < 0.2


def test_the_recording_holds_the_command_channels(short_run):
    from sim.recording import read_rrd

    s = short_run["summary"]
    rec = read_rrd(short_run["out"] / "commands.rrd")
    assert rec["/command"]["text"] == ["stand", "trot 0.80 m/s +x", "trot 1.00 m/s +x", "pronk 1.00 m/s +x", "stop"]
    assert rec["/command"].time == pytest.approx([1e-3, 0.501, 4.001, 6.501, 9.001], abs=1.5e-3)
    states = rec["/command/state"]["text"]
    assert states[0] == "standing" and states[-1] == "standing" and "moving" in states
    v_cmd = rec["/command/speed"].scalars
    assert v_cmd.size == s["ticks"]
    assert set(np.round(np.unique(v_cmd), 6)) == {0.0, 0.8, 1.0}
    achieved = rec["/command/achieved"].scalars
    xdot = rec["/trunk/xdot_b"].scalars[:, 0]
    k = np.searchsorted(rec["/trunk/xdot_b"].time, 3.5)
    assert achieved[k] == pytest.approx(np.mean(xdot[k - 499:k + 1]), abs=1e-5)  # the trailing 0.5 s mean


def test_the_figure_plots_the_speed_against_the_command(short_run):
    from sim.recording import read_rrd

    assert (short_run["out"] / "commands_speed.png").is_file()
    fig = short_run["figures"]["commands_speed.png"]
    ax, ax_state = fig.axes
    rec = read_rrd(short_run["out"] / "commands.rrd")
    raw, mean, commanded = (ax.lines[i] for i in range(3))
    assert np.asarray(raw.get_ydata()) == pytest.approx(rec["/trunk/xdot_b"].scalars[:, 0], abs=1e-5)
    assert np.asarray(mean.get_ydata()) == pytest.approx(rec["/command/achieved"].scalars, abs=1e-5)
    assert np.asarray(commanded.get_ydata()) == pytest.approx(rec["/command/speed"].scalars, abs=1e-6)
    assert np.asarray(raw.get_xdata())[0] == 0.0  # the states' times: the recording's are a tick later
    # the background bands: stand, trot, pronk, stand, in the colours the legend names
    from matplotlib.colors import to_rgb

    from sim.figures.commands import BAND_COLORS

    name = {tuple(np.round(to_rgb(c), 3)): k for k, c in BAND_COLORS.items()}
    bands = list(ax.patches)  # axvspan rectangles (the legend's patches are not the axes')
    assert [name[tuple(np.round(p.get_facecolor()[:3], 3))] for p in bands] == ["stand", "trot", "pronk", "stand"]
    extents = [(p.get_x(), p.get_x() + p.get_width()) for p in bands]
    assert extents[0][0] == 0.0 and all(a[1] == b[0] for a, b in itertools.pairwise(extents))  # contiguous
    assert 0.5 < extents[1][0] < 1.2 and 6.5 <= extents[2][0] < 7.0 and 9.0 <= extents[3][0] < 9.6
    assert extents[-1][1] == pytest.approx(11.0, abs=2e-3)
    states = np.asarray(ax_state.lines[0].get_ydata())
    assert states.size == short_run["summary"]["ticks"] and states[0] == 0 and states[-1] == 0  # standing


# --------------------------------------------------------------------- disturbances, falls, other robots
def _short(entries: list[dict[str, Any]], duration: float, **options: Any) -> CommandsScenario:
    sc = make_scenario(commands_config(entries, duration=duration, options={"qp_save_dir": None, **options}))
    assert isinstance(sc, CommandsScenario)
    return sc


TROT = [{"t": 0.0, "stand": True}, {"t": 0.2, "gait": "trot", "speed": 0.8}]


def test_a_push_at_a_time_during_a_commanded_trot():
    from sim.runner import Runner

    sc = _short(TROT, 3.5, disturbances={"push": {"impulse_x": 0.5, "t": 2.5}})
    s = Runner(sc, progress=False, keep_log=False).run().summary
    assert s["fell"] is False, s["fall_reason"]
    assert [p["t"] for p in s["pushes_applied"]] == [pytest.approx(2.5)]
    assert s["final_state"] == "moving"


def test_a_fall_ends_the_run_with_its_segment_and_everything_flushed(tmp_path):
    from sim.recording import read_rrd
    from sim.runner import Runner

    sc = _short(TROT + [{"t": 2.5, "speed": 1.0}, {"t": 5.0, "stop": True}], 6.0,
                disturbances={"push": {"impulse_x": -15.0, "t": 1.5}})
    Runner(sc, record=tmp_path / "f.rrd", json_path=tmp_path / "f.json", progress=False).run()
    s = json.loads((tmp_path / "f.json").read_text())
    assert s["fell"] is True and s["fall_reason"] and "error" not in s
    segs = s["segments"]
    assert [g["fell"] for g in segs] == [False, True, False, False]
    assert segs[1]["t_end"] == pytest.approx(s["sim_time_s"], abs=2e-3)
    assert [g["issued"] for g in segs] == [True, True, False, False] and segs[2]["achieved_speed"] is None
    assert read_rrd(tmp_path / "f.rrd")["/command"]["text"] == ["stand", "trot 0.80 m/s +x"]


def _stands_for_a_second(robot: str) -> dict[str, Any]:
    sc = make_scenario(commands_config([{"t": 0.0, "stand": True}], duration=1.0, robot=robot,
                                       options={"qp_save_dir": None}))
    q0 = sc.loco.standing_configuration()
    while sc.step():
        pass
    s = sc.summary()
    assert s["fell"] is False, s["fall_reason"]
    assert s["final_state"] == "standing" and s["segments"][0]["settle_time_s"] is not None
    q = sc.log["q"][-1]
    assert abs(q[0] - q0[0]) < 5e-3 and abs(q[1] - q0[1]) < 5e-3 and abs(q[2]) < 0.01  # where it started
    return s


def test_a_robot_given_by_path_stands():
    s = _stands_for_a_second(str(ROOT / "robots" / "elastic_quadruped"))
    assert s["robot"] == "elastic_quadruped"


def test_another_robot_stands():  # Solo8, by path
    s = _stands_for_a_second(str(ROOT / "robots" / "solo8"))
    assert s["robot"] == "solo8"


# ------------------------------------------------------------------------------------------------ slow
@pytest.mark.slow
def test_the_example_timeline_holds_every_commanded_speed(tmp_path):
    from sim.runner import Runner

    s = Runner(commands_config(EXAMPLE, options={"qp_save_dir": None}), json_path=tmp_path / "e.json",
               progress=False, keep_log=False).run().summary
    assert s["fell"] is False, s["fall_reason"]
    assert s["final_state"] == "standing" and s["qp_fallbacks"] == 0
    segs = s["segments"]
    assert len(segs) == 7 and all(g["issued"] for g in segs)
    moves = [g for g in segs if g["commanded_speed"] > 0]
    assert [(g["gait"], g["direction"], g["commanded_speed"]) for g in moves] == [
        ("trot", 1, 0.8), ("trot", 1, 1.2), ("pronk", 1, 1.0), ("trot", -1, 0.8)]
    for g in moves:
        assert g["achieved_speed"] == pytest.approx(g["commanded_speed"], rel=0.10), g
        assert g["settle_time_s"] is not None, g
    for g in segs:
        if g["command"].get("stop"):
            assert g["settle_time_s"] is not None and g["states"][-1] == "standing", g
    assert s["max_abs_pitch_deg"] < 3.0
