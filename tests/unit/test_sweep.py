"""Sweep specs (validation), expansion, execution on the local pool and on a Dask LocalCluster, resume, CLI."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sim.cli import main
from sim.sweep import expand, load_spec, nest, parse_spec, run_sweep
from wbc_modes.errors import ParameterError

BASE = {"duration": 0.3, "seeds": [0], "scenarios": ["trot"], "energies": [10.0]}
#: Two 0.3 s runs: a heavier plant trunk (runs) and a negative factor (an error row, not a lost sweep).
TINY = {**BASE, "name": "tiny", "conditions": [{"name": "mass", "axes": {"mismatch.trunk_mass": [1.1, -1.0]},
                                                 "fixed": {"sensing.latency_ms": 1.0}}]}


@pytest.mark.parametrize("spec, needle", [
    ({**TINY, "colour": "red"}, "'colour'"),
    ({k: v for k, v in TINY.items() if k != "seeds"}, "'seeds'"),
    ({**TINY, "energies": []}, "energies"),
    ({**TINY, "energies": [float("nan")]}, "nan"),
    ({**TINY, "seeds": [0.5]}, "0.5"),
    ({**TINY, "duration": -1.0}, "duration"),
    ({**TINY, "scenarios": ["walk"]}, "'walk'"),
    ({**TINY, "conditions": []}, "conditions"),
    ({**TINY, "conditions": [{"name": "a"}, {"name": "a"}]}, "unique"),
    ({**TINY, "conditions": [{"name": "a", "axes": {"push.impulse_x": 1.0}}]}, "push.impulse_x"),
    ({**TINY, "conditions": [{"name": "a", "axes": {"push..x": [1.0]}}]}, "'push..x'"),
    ({**TINY, "conditions": [{"name": "a", "heatmap": ["x", "energy"]}]}, "heatmap"),
    ({**TINY, "conditions": [{"name": "a", "bar": 1.5}]}, "bar"),
    ({**TINY, "conditions": [{"name": "a", "speed": 1.0}]}, "'speed'"),
])
def test_bad_specs_name_the_problem(spec: dict, needle: str) -> None:
    with pytest.raises(ParameterError) as exc:
        parse_spec(spec)
    assert needle in str(exc.value)


def test_malformed_files(tmp_path: Path) -> None:
    bad_toml = tmp_path / "s.toml"
    bad_toml.write_text("duration = [\n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_spec(bad_toml)
    bad_json = tmp_path / "s.json"
    bad_json.write_text("{'duration': 1}")
    with pytest.raises(ParameterError, match="not valid JSON"):
        load_spec(bad_json)
    with pytest.raises(ParameterError, match="cannot read"):
        load_spec(tmp_path / "missing.toml")


def test_toml_spec_expands_with_stable_ids(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text('duration = 1.0\nseeds = [0, 1]\nscenarios = ["trot", "pronk"]\nenergies = [10.0]\n'
                 '[[conditions]]\nname = "push"\naxes = { "push.impulse_x" = [1.0, 2.0] }\n'
                 'fixed = { "push.t" = 0.5 }\nenergies = [10, 14]\n')
    spec = load_spec(p)
    runs = expand(spec)
    assert len(runs) == 2 * 2 * 2 * 2  # scenarios x energies x impulses x seeds
    assert len({r["id"] for r in runs}) == len(runs)
    assert [r["id"] for r in expand(load_spec(p))] == [r["id"] for r in runs]
    assert nest(runs[0]["flat"]) == {"push": {"t": 0.5, "impulse_x": 1.0}}
    with pytest.raises(ParameterError, match="already has the value"):
        nest({"push": 1.0, "push.t": 2.0})


def test_a_commands_condition_runs_its_timeline_once_per_point(tmp_path: Path) -> None:
    """A timeline (relative to the spec) gives a ``commands`` run its speeds: no energy axis, the timeline in the
    run and its id; a trot of the same spec keeps the ids it had without the key."""
    (tmp_path / "tl.toml").write_text('[[command]]\nt = 0.0\ngait = "trot"\nspeed = 0.8\n')
    p = tmp_path / "s.toml"
    p.write_text('duration = 1.0\nseeds = [0]\nscenarios = ["commands", "trot"]\nenergies = [10.0, 12.0]\n'
                 'timeline = "tl.toml"\n[[conditions]]\nname = "push"\naxes = { "push.t" = [0.5, 0.8] }\n')
    runs = expand(load_spec(p))
    cmd = [r for r in runs if r["scenario"] == "commands"]
    assert len(cmd) == 2 and all(r["energy"] is None and r["timeline"] == str(tmp_path / "tl.toml") for r in cmd)
    moved = tmp_path / "elsewhere"  # the id is the timeline's contents, not where it is read from
    moved.mkdir()
    (moved / "tl.toml").write_text((tmp_path / "tl.toml").read_text())
    (moved / "s.toml").write_text(p.read_text())
    assert [r["id"] for r in expand(load_spec(moved / "s.toml")) if r["scenario"] == "commands"] == [r["id"] for r in cmd]
    trot = [r for r in runs if r["scenario"] == "trot"]
    plain = tmp_path / "plain.toml"
    plain.write_text(p.read_text().replace('"commands", ', "").replace('timeline = "tl.toml"\n', ""))
    assert [r["id"] for r in trot] == [r["id"] for r in expand(load_spec(plain))]
    (tmp_path / "bad.toml").write_text('[[command]]\nt = 0.0\ngait = "gallop"\n')
    with pytest.raises(ParameterError, match="gallop"):
        load_spec(p.write_text(p.read_text().replace("tl.toml", "bad.toml")) and p)
    with pytest.raises(ParameterError, match="needs a timeline"):
        parse_spec({**BASE, "scenarios": ["commands"], "conditions": [{"name": "a"}]})


def _core(rows: list[dict]) -> list[dict]:
    """Rows without the wall time, floats to 1e-9 (the controller's QP is not bit-reproducible run to run)."""
    return [{k: (pytest.approx(v, rel=1e-9) if isinstance(v, float) else v) for k, v in r.items()
             if k != "wall_time_s"} for r in rows]


def test_tiny_grid_local_and_dask_resume(tmp_path: Path) -> None:
    spec = parse_spec(TINY)
    local = run_sweep(spec, tmp_path / "local", workers=2, progress=False)
    rows = local["rows"]
    assert [r["status"] for r in rows] == ["ok", "error"]
    assert rows[0]["disturbance"] == {"mismatch": {"trunk_mass": 1.1}, "sensing": {"latency_ms": 1.0}}
    assert "disturbances.mismatch.trunk_mass" in rows[1]["error"] and "-1.0" in rows[1]["error"]
    assert local["markdown"].read_text().count("| trot | 10 |") == 2
    from sim.provenance import code_commit

    # the row that ran names the code that made it, the report the commits of its rows
    assert rows[0]["commit"] == code_commit() != "unknown"
    assert f"Rows made at commit: `{code_commit()}` (1), not recorded (1" in local["markdown"].read_text()
    assert [p.name for p in local["figures"]] == ["mass.png"]
    saved = json.loads(local["json"].read_text())
    assert [r["id"] for r in saved["rows"]] == [r["id"] for r in rows]

    dask = run_sweep(spec, tmp_path / "dask", dask="local", workers=2, progress=False)
    assert _core(dask["rows"]) == _core(rows)

    # resume: nothing left to run; then one row removed from the JSON is run again, the other kept
    assert run_sweep(spec, tmp_path / "local", workers=1, progress=False)["ran"] == 0
    saved["rows"] = saved["rows"][1:]
    local["json"].write_text(json.dumps(saved))
    again = run_sweep(spec, tmp_path / "local", workers=1, progress=False)
    assert again["ran"] == 1
    assert again["rows"][1] == rows[1]  # the kept row is the stored one
    assert _core(again["rows"]) == _core(rows)

    # refresh: the rows this code did not make are run again (the error row records no commit), the others kept
    saved = json.loads(local["json"].read_text())
    assert run_sweep(spec, tmp_path / "local", workers=1, progress=False, refresh=True)["ran"] == 1
    saved["rows"][0]["commit"] = "0000000"
    local["json"].write_text(json.dumps(saved))
    fresh = run_sweep(spec, tmp_path / "local", workers=1, progress=False, refresh=True)
    assert fresh["ran"] == 2 and fresh["rows"][0]["commit"] == code_commit()
    assert _core(fresh["rows"]) == _core(rows)


def _die_on_heavy_trunk(run: dict) -> dict:
    """A grid point's run that kills its worker process for the heavier trunk and returns a row otherwise."""
    import os

    if run["flat"].get("mismatch.trunk_mass") == 1.2:
        os._exit(3)
    return {"id": run["id"], "status": "ok", "success": True, "pid": os.getpid()}


def test_a_worker_that_dies_is_an_error_row_and_the_others_run(tmp_path: Path) -> None:
    """A run that kills its worker (a segfault in the simulator, say) breaks the pool: every pending run is
    retried alone in a fresh pool, so the crashing one is found and named, and the others still give rows; no
    worker is the parent (the pool's workers share no state with it)."""
    import os

    spec = parse_spec({**BASE, "name": "crash", "conditions": [
        {"name": "mass", "axes": {"mismatch.trunk_mass": [1.1, 1.2, 1.3]}}]})
    out = run_sweep(spec, tmp_path, workers=2, progress=False, run_fn=_die_on_heavy_trunk)
    rows = out["rows"]
    assert [r["status"] for r in rows] == ["ok", "error", "ok"]
    assert "worker process crashed" in rows[1]["error"]
    assert all(r["pid"] != os.getpid() for r in (rows[0], rows[2]))


def test_resume_from_a_corrupt_json_is_an_error(tmp_path: Path) -> None:
    (tmp_path / "sweep.json").write_text("[1, 2")
    with pytest.raises(ParameterError, match="cannot resume"):
        run_sweep(parse_spec(TINY), tmp_path, workers=1, progress=False)


def test_cli_sweep(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "s.json"
    spec.write_text(json.dumps({**TINY, "energies": [30.0]}))  # out of range: error rows, a finished sweep
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "1", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "sweep: 2 runs (2 run now), 0 without a fall, 2 errors" in out
    rows = json.loads((tmp_path / "o" / "sweep.json").read_text())["rows"]
    # each names its bad value: the energy out of range; the point with a bad disturbance too is refused by the
    # sweep for its disturbance, before a worker is started
    assert "30" in rows[0]["error"] and "trunk_mass" in rows[1]["error"] and "-1.0" in rows[1]["error"]
    spec.write_text(json.dumps({**TINY, "seeds": "all"}))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("wbc-modes: error:") and "'all'" in err[0]


def test_report_verdict_within_the_bar_and_extremes() -> None:
    from sim.robustness import markdown

    spec = parse_spec({**BASE, "conditions": [{"name": "lat", "axes": {"sensing.latency_ms": [1.0, 3.0]},
                                               "bar": 1.0, "bar_values": [1.0]}]})
    rows = [{"condition": "lat", "scenario": "trot", "energy": 10.0, "axes": {"sensing.latency_ms": v},
             "success": ok, "status": "ok" if ok else "fell", "fall_reason": None if ok else "pitch too large",
             "fall_time_s": None if ok else 0.9} for v, ok in ((1.0, True), (3.0, False))]
    md = markdown(spec, rows, {})
    assert "| lat | 1 | 100 % | 100 % per cell at 1 | **met** |" in md
    assert "held at 1; missed at 3" in md and "pitch too large (t = 0.90 s)" in md
    rows[0]["strides"] = 0  # no fall, but it never landed in stance: still a success, and said so
    md = markdown(spec, rows, {})
    assert "| lat | 1 | 100 % | 100 % per cell at 1 | **met** |" in md and "no touch-down in the run (no gait)" in md
    rows[0]["success"] = False
    assert "**missed** (worst cell 0 % < 100 %; all cells 0 %)" in markdown(spec, rows, {})
    with pytest.raises(ParameterError, match="bar_values"):
        parse_spec({**BASE, "conditions": [{"name": "a", "bar": 1.0, "bar_values": 1.0}]})


def test_a_value_holds_only_where_every_cell_at_it_meets_the_bar() -> None:
    """Two axes: at rms 5 mm one cell holds 4 of 4 and the other 3 of 4; pooled that is 7/8 ≥ 0.8, but the bar is
    per cell, so 5 mm is a value where it is missed (and 4 mm, 4/4 in both cells, one where it holds)."""
    from sim.robustness import markdown

    spec = parse_spec({**BASE, "seeds": [0, 1, 2, 3], "conditions": [
        {"name": "hf", "axes": {"ground.rms": [0.004, 0.005], "ground.cell": [0.02, 0.04]}, "bar": 0.8,
         "fixed": {"ground.terrain": "heightfield"}}]})

    def row(rms: float, cell: float, seed: int) -> dict:
        ok = not (rms == 0.005 and cell == 0.02 and seed == 0)  # the (5 mm, 2 cm) cell: 3 of 4
        return {"condition": "hf", "scenario": "trot", "energy": 10.0, "seed": seed, "success": ok,
                "axes": {"ground.rms": rms, "ground.cell": cell}, "status": "ok" if ok else "fell",
                "fall_reason": None if ok else "pitch too large"}

    rows = [row(rms, cell, s) for rms in (0.004, 0.005) for cell in (0.02, 0.04) for s in range(4)]
    md = markdown(spec, rows, {})
    assert "`ground.rms` held at 0.004; missed at 0.005" in md
    assert "`ground.cell` held at 0.04; missed at 0.02" in md
    assert "**missed** (worst cell 75 % < 80 %" in md


def test_the_committed_report_specs_match_their_data() -> None:
    """Each committed report spec (docs/robustness_sweep*.toml) expands to exactly the runs of its committed
    sweep JSON (same ids): a re-run of the README's / notes' commands resumes instead of re-running."""
    docs = Path(__file__).resolve().parents[2] / "docs"
    pairs = {"robustness_sweep_reduced.toml": "robustness", "robustness_sweep.toml": "robustness_full",
             "robustness_sweep_heightfield_seeds.toml": "robustness_heightfield_seeds",
             "robustness_sweep_heightfield_100.toml": "robustness_heightfield_100",
             "robustness_sweep_pronk14_heightfield.toml": "robustness_pronk14_heightfield",
             "robustness_sweep_pronk14_roughness.toml": "robustness_pronk14_roughness",
             "robustness_sweep_commands.toml": "robustness_commands"}
    assert {p.name for p in docs.glob("robustness_sweep*.toml")} == set(pairs)  # every committed spec, checked
    for spec_name, out in pairs.items():
        ids = {r["id"] for r in expand(load_spec(docs / spec_name))}
        data = json.loads((docs / out / "sweep.json").read_text())
        assert {r["id"] for r in data["rows"]} == ids, spec_name


def test_the_notes_links_follow_the_report_to_its_folder(tmp_path):
    """A spec's notes are written next to the spec (docs/); a report that embeds them elsewhere (docs/<out>/sweep.md)
    rewrites their relative links for its own folder, so that every link of the committed reports resolves (the
    docs site's strict build checks them); absolute links, URLs and the report's own figures are kept."""
    from sim.robustness import markdown, relinked

    notes = tmp_path / "notes.md"
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "robustness.md").write_text("# full\n")
    notes.write_text("See [the full grid](full/robustness.md#top), [a site](https://example.org/x.md) and "
                     "[root](/abs.md).\n")
    spec = {"name": "n", "notes": str(notes), "conditions": []}
    here = markdown(spec, [], {}, at=tmp_path)
    there = markdown(spec, [], {}, at=tmp_path / "full")
    assert "[the full grid](full/robustness.md#top)" in here
    assert "[the full grid](robustness.md#top)" in there
    assert "[a site](https://example.org/x.md)" in there and "[root](/abs.md)" in there
    assert relinked("![f](a.png)", tmp_path, tmp_path / "full") == "![f](../a.png)"
    assert markdown(spec, [], {}) == here  # without a folder: as written
