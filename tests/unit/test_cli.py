"""``wbc-modes``: exit codes and single-line errors on bad input, a run writing its recording and
summary, Ctrl-C (a real SIGINT to a subprocess) leaving a complete recording, the figures command
reporting missing modules, and the plan table."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(HERE))

from sim import cli
from sim.scenarios import SCENARIOS


@pytest.fixture
def fake_registered(monkeypatch: pytest.MonkeyPatch) -> str:
    monkeypatch.setitem(SCENARIOS, "fake", "test_recording:FakeScenario")
    return "fake"


def run_main(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = cli.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_error_line(err: str, *needles: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("wbc-modes: error: "), err
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], (n, lines[0])


# --------------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "argv, needles",
    [
        (["run", "nope"], ["unknown scenario 'nope'", "reduced"]),
        (["run", "fake", "--energy", "nan"], ["energy must be finite, got nan"]),
        (["run", "fake", "--energy", "inf"], ["energy must be finite"]),
        (["run", "fake", "--energy", "3"], ["energy 3 J is outside", "8.8 <= E <= 20 J"]),
        (["run", "fake", "--energy", "abc"], ["--energy", "'abc'"]),
        (["run", "fake", "--speed", "nan"], ["speed must be finite"]),
        (["run", "fake", "--speed", "-0.5"], ["speed must be > 0"]),
        (["run", "fake", "--energy", "14", "--speed", "1"], ["not allowed with"]),
        (["run", "fake", "--duration", "-1"], ["duration must be > 0 s, got -1.0"]),
        (["run", "fake", "--direction", "2"], ["direction must be 1"]),
        (["run", "fake", "--robot", "bogus"], ["unknown robot 'bogus'", "elastic_quadruped"]),
        (["run", "fake", "--option", "novalue"], ["KEY=VALUE"]),
        (["bogus"], ["invalid choice: 'bogus'"]),
        (["run"], ["required: scenario"]),
        (["figures", "--only", "modes,bogus"], ["unknown figure group", "bogus"]),
        (["plan", "--energies", "25"], ["energy 25 J is outside"]),
        (["plan", "--num", "0"], ["--num must be >= 1"]),
    ],
)
def test_bad_input_is_one_line_exit_2(
    argv: list[str],
    needles: list[str],
    fake_registered: str,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
) -> None:
    code, out, err = run_main(
        argv + (["--outdir", str(tmp_path)] if argv[:1] == ["run"] and len(argv) > 1 else []), capsys
    )
    assert code == 2, (code, err)
    assert_one_error_line(err, *needles)
    assert not list(tmp_path.glob("*.rrd")), "nothing may run on bad input"


@pytest.mark.parametrize("flag", ["--record", "--json", "--dump-log"])
def test_unwritable_paths_fail_before_running(
    flag: str, fake_registered: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    bad = blocker / "sub" / "x.out"
    code, out, err = run_main(
        ["run", "fake", "--energy", "14", "--duration", "0.05", "--outdir", str(tmp_path), flag, str(bad)],
        capsys,
    )
    assert code == 2
    assert_one_error_line(err, "cannot write", str(bad))
    assert "real_time_factor" not in out  # nothing ran


def test_unavailable_scenario_module_is_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(SCENARIOS, "ghost", "sim.scenarios.does_not_exist:Ghost")
    code, _, err = run_main(["run", "ghost", "--no-record"], capsys)
    assert code == 2
    assert_one_error_line(err, "scenario 'ghost' is registered but not available")


def test_subprocess_entry_point_bad_input() -> None:
    """Through a real process: exit code 2, one line on stderr, no traceback."""
    for argv, needle in (
        (["run", "nope"], "unknown scenario 'nope'"),
        (["run", "reduced", "--energy", "nan"], "energy must be finite, got nan"),
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "sim.cli", *argv], cwd=REPO, capture_output=True, text=True, timeout=120
        )
        assert proc.returncode == 2, proc.stderr
        assert_one_error_line(proc.stderr, needle)


def test_help_and_version(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_main(["--help"], capsys)
    assert code == 0 and "wbc-modes run SCENARIO" in out
    code, out, _ = run_main(["--version"], capsys)
    assert code == 0 and "rerun-sdk 0.41.0" in out


# -------------------------------------------------------------------------------------------------- runs
def test_run_records_summarises_and_plots(
    fake_registered: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from sim.recording import read_rrd

    code, out, err = run_main(
        [
            "run",
            "fake",
            "--energy",
            "14",
            "--duration",
            "0.4",
            "--outdir",
            str(tmp_path),
            "--plots",
            "--dump-log",
            str(tmp_path / "log.npz"),
            "--option",
            "sleep=0",
        ],
        capsys,
    )
    assert code == 0, err
    summary = json.loads((tmp_path / "fake.json").read_text())
    assert summary["ticks"] == 400 and summary["real_time_factor"] > 0
    assert summary["recording"] == str(tmp_path / "fake.rrd")
    data = read_rrd(tmp_path / "fake.rrd")
    assert len(data["/energy/E"].time) == 400
    for key in ("real_time_factor", "ticks", "wall_time_s", "summary"):
        assert key in out
    assert (tmp_path / "fake_energy.png").is_file() and (tmp_path / "log.npz").is_file()


def test_run_no_record(fake_registered: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_main(
        [
            "run",
            "fake",
            "--duration",
            "0.1",
            "--no-record",
            "--outdir",
            str(tmp_path),
            "--json",
            str(tmp_path / "s.json"),
        ],
        capsys,
    )
    assert code == 0, err
    assert not list(tmp_path.glob("*.rrd"))
    assert json.loads((tmp_path / "s.json").read_text())["recording"] is None


def test_run_with_speed_uses_the_inverse_map(
    fake_registered: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from test_recording import FakeScenario

    monkeypatch.setattr(
        FakeScenario, "energy_for_speed", staticmethod(lambda config, v: 10.0 + 4.0 * v), raising=False
    )
    code, out, err = run_main(
        ["run", "fake", "--speed", "1.0", "--duration", "0.05", "--no-record", "--outdir", str(tmp_path)],
        capsys,
    )
    assert code == 0, err
    assert "speed 1 m/s -> energy 14 J" in out
    assert json.loads((tmp_path / "fake.json").read_text())["config"]["energy"] == pytest.approx(14.0)


def test_scenario_failing_midway(
    fake_registered: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from sim.recording import read_rrd

    code, out, err = run_main(
        ["run", "fake", "--duration", "1", "--outdir", str(tmp_path), "--option", "fail_at=345"], capsys
    )
    assert code == 2
    assert_one_error_line(err, "RuntimeError", "boom at tick 345")
    assert json.loads((tmp_path / "fake.json").read_text())["ticks"] == 345
    assert len(read_rrd(tmp_path / "fake.rrd")["/energy/E"].time) == 345
    assert "error" in out  # the summary table is still printed


def _spawn_fake_run(tmp_path: Path, duration: float) -> subprocess.Popen[str]:
    # the child handles SIGINT like a foreground run even when the suite runs in the background (a shell
    # without job control starts background commands with SIGINT ignored, and children inherit that)
    code = textwrap.dedent(f"""
        import signal, sys
        signal.signal(signal.SIGINT, signal.default_int_handler)
        sys.path.insert(0, {str(HERE)!r})
        from sim.scenarios import SCENARIOS
        SCENARIOS["fake"] = "test_recording:FakeScenario"
        from sim.cli import main
        sys.exit(main(["run", "fake", "--duration", "{duration}", "--outdir", {str(tmp_path)!r},
                       "--option", "sleep=0.0002", "--no-progress"]))
    """)
    return subprocess.Popen(
        [sys.executable, "-c", code], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_leaves_a_complete_recording(sig: int, tmp_path: Path) -> None:
    from sim.recording import read_rrd

    proc = _spawn_fake_run(tmp_path, duration=120.0)
    rrd = tmp_path / "fake.rrd"
    deadline = time.monotonic() + 60
    while not (rrd.exists() and rrd.stat().st_size > 20_000) and time.monotonic() < deadline:
        time.sleep(0.1)  # wait until the loop runs and a first batch is written
    time.sleep(0.3)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, (out, err)
    assert "Traceback" not in err and "interrupted" in err
    summary = json.loads((tmp_path / "fake.json").read_text())
    assert summary["interrupted"] is True
    ticks = summary["ticks"]
    assert 0 < ticks < 120_000
    data = read_rrd(rrd)
    # Everything up to the interrupt is in the file (the last tick may or may not have been logged).
    assert len(data["/energy/E"].time) in (ticks, ticks + 1)
    assert abs(data["/energy/E"].time[-1] - ticks * 1e-3) <= 1.5e-3


# ------------------------------------------------------------------------------------------------ figures
def _write_module(root: Path, name: str, body: str) -> None:
    (root / f"{name}.py").write_text(textwrap.dedent(body))


def test_figures_reports_missing_modules(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import sim.figures as figs

    mods = tmp_path / "mods"
    mods.mkdir()
    _write_module(
        mods,
        "wbcfig_ok",
        """
        from pathlib import Path
        import matplotlib.pyplot as plt
        def make_figures(outdir):
            fig = plt.figure(); plt.plot([0, 1], [0, 1]); p = Path(outdir) / "fig_ok.png"
            fig.savefig(p); return [p]
    """,
    )
    _write_module(
        mods,
        "wbcfig_raises",
        """
        def make_figures(outdir):
            raise RuntimeError("no data")
    """,
    )
    monkeypatch.syspath_prepend(str(mods))
    monkeypatch.setattr(figs, "FIGURE_MODULES", ("wbcfig_ok", "wbcfig_missing", "wbcfig_raises"))
    out_dir = tmp_path / "logs"
    code, out, err = run_main(["figures", "--outdir", str(out_dir)], capsys)
    assert code == 1
    assert f"figure: {out_dir / 'fig_ok.png'}" in out
    assert "wbcfig_missing: not written yet (module missing)" in err
    assert "wbcfig_raises: make_figures failed: RuntimeError: no data" in err
    report = figs.make_all(out_dir, modules=("wbcfig_ok",))
    assert report.ok and report.written == [out_dir / "fig_ok.png"]
    with pytest.raises(Exception, match="wbcfig_missing"):
        figs.make_figures(out_dir)


def test_demo_is_the_fast_trot_on_the_full_robot() -> None:
    assert cli.DEMO == {"scenario": "trot", "energy": 14.0, "duration": 20.0}


def test_demo_runs_records_and_makes_figures(
    fake_registered: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import sim.figures as figs

    monkeypatch.setattr(cli, "DEMO", {"scenario": "fake", "energy": 14.0, "duration": 1.0})
    monkeypatch.setattr(figs, "FIGURE_MODULES", ())
    code, out, err = run_main(["demo", "--outdir", str(tmp_path), "--duration", "0.2"], capsys)
    assert code == 0, err
    assert f"rerun {tmp_path / 'fake.rrd'}" in out
    from sim.recording import read_rrd

    # the recording the demo names holds the run it summarised: one frame per tick, on the sim_time timeline
    summary = json.loads((tmp_path / "fake.json").read_text())
    energy = read_rrd(tmp_path / "fake.rrd")["/energy/E"]
    assert summary["ticks"] > 0 and len(energy.time) == summary["ticks"]
    assert energy.time[-1] == pytest.approx(summary["sim_time_s"], abs=2e-3)


# --------------------------------------------------------------------------------------------------- plan
def test_plan_prints_the_gait_table(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import types

    import sim.runner
    from wbc_modes.errors import PlanningError

    class Planner:
        gait_energy_range = (9.0, 20.0)

        def touchdown(self, energy: float, direction: int = 1) -> Any:
            if energy < 9.0:
                raise PlanningError(f"no flight phase at E^d = {energy} J; gaits exist for E^d in [9, 20] J")
            return types.SimpleNamespace(
                x_b=[-0.05 * direction, 0.17, 0.0],
                xdot_b=[0.1 * energy, -0.2, 0.0],
                p_atk=[0.1, 0.2, 0.1, 0.2],
                speed=0.1 * energy,
                t_stance=0.2,
                t_flight=0.05,
            )

    monkeypatch.setattr(sim.runner, "build_planner", lambda mu=1.0, energy_range=None: Planner())
    js = tmp_path / "plan.json"
    code, out, err = run_main(["plan", "--energies", "10", "14", "--json", str(js)], capsys)
    assert code == 0, err
    assert "E [J]" in out and "v [m/s]" in out and "14.000" in out
    rows = json.loads(js.read_text())["rows"]
    assert [r["E"] for r in rows] == [10.0, 14.0] and rows[1]["speed"] == pytest.approx(1.4)
    # one energy without a gait: its row says why, the others are printed
    code, out, err = run_main(["plan", "--energies", "8.9", "14"], capsys)
    assert code == 0 and "8.900  no gait: no flight phase at E^d = 8.9 J" in out and "14.000" in out
    # default energies: spread over the planner's gait range
    code, out, err = run_main(["plan", "--num", "3"], capsys)
    assert code == 0 and " 9.000 " in out and "14.500" in out and "20.000" in out


def test_run_trot_with_speed_plans_with_the_controllers_gait_library(tmp_path):
    """Regression: ``wbc-modes run trot --speed 0.7`` (as the README shows it) exited 2 with "unknown options
    ['requested_speed']", and its speed → energy map used μ = 1.0 and the single-pair model while the
    controller plans with μ = 0.8 (0.7 m/s → 10.08 J instead of 9.94 J)."""
    from wbc_modes.gaits import paper_library

    out = tmp_path / "trot.json"
    rc = cli.main(["run", "trot", "--speed", "0.7", "--duration", "0.05", "--no-record", "--no-progress",
               "--outdir", str(tmp_path), "--json", str(out)])
    assert rc == 0
    s = json.loads(out.read_text())
    expected = paper_library(0.8).energy_for_speed("trot", 0.7)
    assert s["energy_target"] == pytest.approx(expected, abs=1e-9)
    assert s["energy_target"] == pytest.approx(9.94, abs=0.005)  # not the μ = 1.0 map's 10.08 J
    assert s["requested_speed"] == 0.7
    assert paper_library(0.8).planner("trot").speed(s["energy_target"]) == pytest.approx(0.7, abs=1e-6)


def test_a_run_summary_names_the_code_and_settings_that_made_it(tmp_path):
    """``provenance``: the checkout's commit (as git gives it, ``+dirty`` for uncommitted code), machine, time;
    ``config``: the scenario and every option, as merged from ``--option`` and ``--set``."""
    from sim.cli import main

    out = tmp_path / "s.json"
    assert main(["run", "trot", "--duration", "0.05", "--no-record", "--no-progress", "--outdir", str(tmp_path),
                 "--json", str(out), "--option", 'controller={"kv": 0.05}', "--set", "controller.swing.kp=6"]) == 0
    s = json.loads(out.read_text())
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=Path(__file__).resolve().parents[2],
                          capture_output=True, text=True, check=True).stdout.strip()
    assert s["provenance"]["commit"].removesuffix("+dirty") == head
    assert {"machine", "python", "date"} <= set(s["provenance"])
    assert s["config"]["options"] == {"controller": {"kv": 0.05, "swing": {"kp": 6}}}
