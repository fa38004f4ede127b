"""The full-robot scenarios' typed options (sim/scenarios/options.py): defaults, validation naming the bad value,
unknown keys with their close matches, and the help generated from them."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.scenarios.options import RobotOptions, option_rows
from wbc_modes.errors import ParameterError


def test_the_defaults_and_a_frozen_copy_of_the_controller_settings():
    o = RobotOptions()
    assert (o.springs, o.baseline, o.baseline_speed_match, o.start, o.preset) == (True, False, True, "rest", "default")
    given_ = {"swing.kp": 6.0}
    o = RobotOptions.from_mapping({"controller": given_, "energy_switch": [5, 14]})
    given_["swing.kv"] = 1.0
    assert o.controller == {"swing.kp": 6.0} and o.energy_switch == (5.0, 14.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.springs = False  # type: ignore[misc]


@given(st.sampled_from([("springs", "no"), ("baseline", 1), ("energy_switch", [1.0]), ("energy_switch", [-1, 14]),
                        ("energy_switch", [1, math.nan]), ("start", "sit"), ("start_energy", -1.0),
                        ("ramp_per_stride", 0.0), ("ramp_per_stride", True), ("controller", [1]),
                        ("disturbances", "push"), ("qp_save_dir", 3), ("preset", "")]))
def test_a_bad_option_is_named_with_what_it_expects(bad):
    key, value = bad
    with pytest.raises(ParameterError) as err:
        RobotOptions.from_mapping({key: value})
    msg = str(err.value)
    assert f"option {key} must be" in msg and repr(value) in msg


def test_an_unknown_option_gets_its_close_matches():
    with pytest.raises(ParameterError, match=r"unknown option of scenario 'pronk' 'basline' \(did you mean 'baseline'"):
        RobotOptions.from_mapping({"basline": True}, "pronk")


def test_the_help_lists_every_option_with_its_type_default_and_unit(capsys):
    from sim.cli import main

    rows = {r.name: r for r in option_rows()}
    assert set(rows) == {f.name for f in dataclasses.fields(RobotOptions)}
    assert rows["springs"].type == "bool" and rows["springs"].default == "true"
    assert rows["start_energy"].unit == "J" and rows["requested_speed"].unit == "m/s"
    assert rows["energy_switch"].unit == "s, J" and rows["qp_save_dir"].default == '"logs/qp_failures"'
    assert all(r.doc for r in rows.values())
    assert main(["run", "--help"]) == 0
    out = capsys.readouterr().out
    for name, r in rows.items():
        assert f"  {name} " in out and f"default {r.default}" in out
