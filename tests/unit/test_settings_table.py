"""wbc_modes.control.settings_table and ``wbc-modes settings``: every user-facing setting, its unit and count."""

from __future__ import annotations

from dataclasses import fields

import pytest

from wbc_modes.control.presets import preset
from wbc_modes.control.settings import ControllerSettings, with_overrides
from wbc_modes.control.settings_table import format_rows, settings_rows
from wbc_modes.control.swing.reflexes import DEFAULT_REFLEXES


def test_every_field_of_every_group_is_a_row_with_its_unit_and_class_default():
    s = preset("trot")
    rows = settings_rows(s, 10.0)
    names = [r.name for r in rows]
    assert len(names) == len(set(names))
    for group in ("contact", "swing", "qp", "mode", "energy"):
        cls = type(getattr(s, group))
        assert {f"{group}.{f.name}" for f in fields(cls)} <= set(names)
    n_reflex = sum(len(fields(r)) for r in DEFAULT_REFLEXES)
    assert sum(n.startswith("reflex.") for n in names) == n_reflex
    by = {r.name: r for r in rows}
    assert by["contact.force_threshold"].unit == "N" and by["contact.force_threshold"].default == 5.0
    assert by["swing.clearance"].value == pytest.approx(0.02) and by["swing.clearance"].default is None  # from E
    assert by["swing.kp"].value == pytest.approx(s.swing_for(10.0).kp)
    assert by["reflex.late_search.length_margin"].unit == "m" and by["joint_friction"].unit == "N m s/rad"
    assert "swing_schedule" not in by and "swing_reflexes" not in by  # functions / the reflex rows themselves
    assert not any(n.startswith("swing_path.") for n in names)
    with_path = settings_rows(with_overrides(s, {"swing_path": True}), 10.0)
    assert any(r.name == "swing_path.clearance" and r.unit == "m" for r in with_path)
    bare = settings_rows(with_overrides(s, {"swing_reflexes": {"scuff": None}}), 10.0)
    assert len(bare) == len(rows) - 3
    text = format_rows(rows)
    assert text.splitlines()[-1].startswith(f"{len(rows)} settings (")
    assert "contact.force_threshold" in text
    plain = settings_rows(ControllerSettings())
    assert all(not (r.value != r.default) for r in plain if r.name.startswith(("contact.", "qp.", "energy.")))


def test_the_cli_prints_the_table_and_refuses_other_options(capsys):
    from sim.cli import main

    assert main(["settings", "pronk", "--energy", "14", "--option", 'controller={"swing_reflexes": {"scuff": null}}']) == 0
    out = capsys.readouterr().out
    assert "pronk preset 'default' for elastic_quadruped, swing settings at E^d = 14 J" in out
    assert "reflex.scuff" not in out
    assert "reflex.late_search.rate" in out and " settings (" in out.splitlines()[-1]
    assert main(["settings", "trot"]) == 0  # as the README shows it, and its reflex option as written there
    assert "reflex.scuff.hold" in capsys.readouterr().out
    assert main(["settings", "trot", "--option", 'controller={"swing_reflexes": {"scuff": null}}']) == 0
    assert "reflex.scuff" not in capsys.readouterr().out
    assert main(["settings", "trot", "--option", "seed=3"]) == 2
    assert "controller={...} only" in capsys.readouterr().err


def test_the_dotted_set_reaches_the_settings_and_names_a_misspelt_one(capsys):
    """``--set`` is the dotted syntax of the sweeps and ``with_overrides``: with or without ``controller.``, a
    reflex through the swing group, and an unknown key refused with its close match (exit 2)."""
    from sim.cli import main

    assert main(["settings", "trot", "--set", "swing.kp=6", "--set", "controller.swing.scuff.factor=2"]) == 0
    rows = {line.split()[0]: line.split()[1] for line in capsys.readouterr().out.splitlines() if line.strip()}
    assert rows["swing.kp"] == "6" and rows["reflex.scuff.factor"] == "2"
    assert main(["settings", "trot", "--set", "swing.scuff=null"]) == 0
    assert "reflex.scuff" not in capsys.readouterr().out
    assert main(["settings", "trot", "--set", "swing.kpp=6"]) == 2
    assert "'kpp' (did you mean 'kp'?)" in capsys.readouterr().err
    assert main(["settings", "trot", "--set", "swing.kp"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err


def test_run_merges_set_into_the_options_and_refuses_an_unknown_option(tmp_path, capsys):
    import json

    from sim.cli import main

    out = tmp_path / "s.json"
    args = ["run", "trot", "--duration", "0.05", "--no-record", "--no-progress", "--outdir", str(tmp_path), "--json",
            str(out)]
    assert main([*args, "--option", 'controller={"kv": 0.05}', "--set", "controller.swing.kp=6"]) == 0
    assert not json.loads(out.read_text()).get("error")
    assert main([*args, "--set", "baselin=true"]) == 2
    assert "'baselin' (did you mean 'baseline'" in capsys.readouterr().err


@pytest.mark.parametrize("energy", [10.0, 14.0, 19.0])
def test_the_default_trot_is_the_class_defaults_but_its_swing_designed_from_each_energy(energy):
    """The documented defaults are what runs: every setting of the default preset equals its class default except
    the swing's, which the physics schedule designs from each energy's plan (the class defaults are eq. (19)'s
    paper values, for settings without a schedule)."""
    differ = [r.name for r in settings_rows(preset("trot"), energy) if r.value != r.default]
    assert differ and all(n.startswith("swing.") for n in differ), differ


def test_the_cli_prints_another_robots_settings(capsys):
    """``--robot``: the preset made for that robot (its weight-scaled forces, its take-off and landing rules) and its
    swing settings from its own plans, at its default energy."""
    from sim.cli import main
    from wbc_modes.control.presets import preset
    from wbc_modes.robot.description import load
    from wbc_modes.robot.model import RobotModel

    assert main(["settings", "pronk", "--robot", "a1_planar"]) == 0
    out = capsys.readouterr().out
    assert "pronk preset 'default' for a1_planar, swing settings at E^d = 46.5 J" in out
    assert "landing_pitch.weight" in out  # the A1's description adds the landing target to its pronk
    a1 = preset("pronk", robot=RobotModel(load("a1_planar")))
    row = next(line for line in out.splitlines() if line.startswith("contact.force_threshold "))
    assert row.split()[1] == f"{a1.contact.force_threshold:g}" and a1.contact.force_threshold > 5.0
    assert main(["settings", "trot"]) == 0 and "landing_pitch" not in capsys.readouterr().out
