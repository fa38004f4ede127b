"""The Python examples of the README and the guides (docs/guides/) run as written (and say what they claim)."""

import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parents[2] / "README.md"
GUIDES = README.parent / "docs" / "guides"
README_MAX_LINES = 200  # read in five minutes: the rest is in the guides


def python_blocks() -> list[str]:
    """The ``python`` blocks of the README, then of the guides."""
    pages = (README, *sorted(GUIDES.glob("*.md")))
    return [b for p in pages for b in re.findall(r"```python\n(.*?)```", p.read_text(), flags=re.S)]


def test_readme_is_short_and_links_every_guide():
    text = README.read_text()
    assert len(text.splitlines()) <= README_MAX_LINES
    for guide in sorted(GUIDES.glob("*.md")):
        assert f"(docs/guides/{guide.name})" in text, guide.name


def test_readme_has_the_two_fresh_machine_commands_first():
    text = README.read_text()
    first_block = re.search(r"```bash\n(.*?)```", text, flags=re.S).group(1).strip().splitlines()
    assert [line.split("#")[0].strip() for line in first_block] == ["make demo", "make test"]
    assert text.index("make demo") < text.index("## ")  # before any section


def test_reduced_model_example_runs(capsys):
    ns: dict = {}
    exec(python_blocks()[0], ns)
    assert np.abs(ns["cmd"].u_p).max() < 0.05  # [N] on the mode, up to the polynomial fit
    assert ns["plan"].speed == pytest.approx(1.26, abs=0.01)


def test_full_robot_example_runs():
    ns: dict = {}
    exec(python_blocks()[1], ns)
    q = ns["world"].read().q
    # "x ≈ 3.3 m": the controller ramps E^d from the start-up 10 J to the 14 J target by 1 J per stride, also
    # in this bare loop (before the controller owned its schedule only the scenario's step() did: x ≈ 1.9 m)
    assert 2.8 < q[0] < 3.8
    assert abs(q[2]) < np.radians(3)
    ns["world"].close()


def _block_with(text: str) -> str:
    return next(b for b in python_blocks() if text in b)


def test_user_defined_qp_task_example_runs_and_does_what_it_says():
    """The README's own task (under 30 lines) joins the stack by name, changes the stance torques the way it
    says (less hip torque), and leaves by name."""
    code = _block_with("class HipTorqueTask(Task)")
    task_src = code[:code.index("sc = make_scenario")]
    assert len(task_src.strip().splitlines()) < 30
    ns: dict = {}
    exec(code, ns)
    sc = ns["sc"]
    assert "hip_torque" not in sc.ctrl.qp.names and sc.ctrl.qp.names[-1] == "torque_limits"
    assert not sc.summary()["fell"] and sc.summary()["qp_fallbacks"] == 0

    # The same states through two controllers, one with the task: a penalty added to a convex QP cannot raise
    # what it penalises, so on every stance tick the hips' Σ τ² is lower or equal.  (Two closed-loop runs would
    # compare two different gaits.)  The springs' estimate is off: it reads the torques its own controller sent.
    from sim.scenarios import ScenarioConfig, make_scenario

    opts = {"qp_save_dir": None, "controller": {"spring_adaptation": 0.0}}
    a = make_scenario(ScenarioConfig("trot", energy=14.0, duration=2.0, options=opts))
    b = make_scenario(ScenarioConfig("trot", energy=14.0, duration=2.0, options=opts))
    b.ctrl.qp.add(ns["HipTorqueTask"](weight=1.0))
    step_a, pairs = a.ctrl.step, []

    def both(state):
        out_a, out_b = step_a(state), b.ctrl.step(state)
        if out_a.stance_legs and out_a.stance_legs == out_b.stance_legs:
            hips_a, hips_b = out_a.tau_stance[0::2], out_b.tau_stance[0::2]
            pairs.append((hips_a @ hips_a, hips_b @ hips_b))
        return out_a

    a.ctrl.step = both
    while a.step():
        pass
    without, with_task = np.array(pairs).T
    assert len(pairs) > 500 and np.all(with_task <= without + 1e-6)
    # measured: 2.3 % lower RMS (3 s): the trot stance QP has one redundant direction besides the wrench (the
    # internal force between the two feet), so a regulariser can only move the torques along it
    assert np.sqrt(with_task.mean() / without.mean()) < 0.99


@pytest.mark.slow  # ≈ 10 s of simulation
def test_commanded_robot_example_runs_and_says_what_it_prints(capsys):
    """The stack guide's commanded robot: the refused speed names the range, it trots, it stops to standing."""
    ns: dict = {}
    exec(_block_with("LocomotionController"), ns)
    out = capsys.readouterr().out.splitlines()
    lo, hi = ns["ctrl"].speed_range("trot")
    assert out[0].startswith("speed 0.3 m/s is outside the trot's range") and f"[{lo:.3f}, {hi:.3f}]" in out[0]
    assert out[1] == "moving trot"
    assert out[2].startswith("standing at x = ") and ns["ctrl"].state == "standing"


def test_performance_table_is_rendered_from_the_benchmark_results():
    """docs/guides/performance.md's table is the committed bench/results.json's summary."""
    import json
    import sys

    sys.path.insert(0, str(README.parents[0] / "bench"))
    from summary import KEYS, PAGE, RESULTS, collect, page_table, render

    results = json.loads(RESULTS.read_text())
    assert "summary" in results, "run `make bench` (bench/summary.py --page) after the benchmarks"
    assert page_table(PAGE.read_text()) == render(results["summary"])
    # the summary is its sections' numbers as they are now: a section re-measured without re-running
    # bench/summary.py (as happened once) leaves a stale headline
    fresh = collect(results)
    for key in (*KEYS, "tick_stage_us", "measured"):
        assert results["summary"].get(key) == fresh.get(key), key


@pytest.mark.slow  # ≥ 10 s on 2 cores: `make test-all`
def test_bring_your_own_robot_example_runs_and_says_what_it_measures(tmp_path, monkeypatch):
    """The README's user robot: generated from a parameters file into the working folder, its own speed map,
    and the numbers its comment states (10 s trot)."""
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(_block_with("generate_elastic_quadruped"), ns)
    s = ns["s"]
    assert (tmp_path / "my_robot" / "description.json").is_file()
    assert ns["energy"] == pytest.approx(9.93, abs=0.01)
    assert not s["fell"] and s["qp_fallbacks"] == 0
    assert s["mean_speed"] == pytest.approx(0.84, abs=0.01) and s["planned_speed"] == pytest.approx(0.90, abs=0.01)
    assert s["max_abs_pitch_deg"] < 0.35 and s["energy_rms_error_rel"] == pytest.approx(0.005, abs=0.001)
