"""The dotted override syntax (wbc_modes/overrides.py) and the settings it reaches, property-based (hypothesis):
parsing and nesting round-trip, every bad value of every numeric setting is refused with an error that names
it, an unknown key gets its close matches, nothing is half-applied, and sweep specs are checked before a run."""

from __future__ import annotations

import json
import math
import re
from dataclasses import fields, replace

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wbc_modes.control import presets
from wbc_modes.control.qp import QPSettings
from wbc_modes.control.settings import ContactSettings, EnergySchedule, ModeGains, with_overrides
from wbc_modes.control.swing import reflexes as R
from wbc_modes.control.swing.path_settings import PathSettings
from wbc_modes.control.swing.settings import SwingSettings
from wbc_modes.errors import ParameterError, WbcModesError
from wbc_modes.overrides import merge, nest, parse_assignment, unknown_key

NAME = st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True)
JSON_SCALAR = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                        st.floats(allow_nan=False, allow_infinity=False, width=32), NAME)
SETTINGS_CLASSES = (ContactSettings, EnergySchedule, ModeGains, SwingSettings, QPSettings, PathSettings,
                    R.RoughnessMarginSettings, R.RoughLiftSettings, R.ScuffSettings, R.LateSearchSettings,
                    R.DescentSettings)
NUMERIC = [(cls, f.name) for cls in SETTINGS_CLASSES for f in fields(cls)
           if isinstance(getattr(cls(), f.name), (int, float)) and not isinstance(getattr(cls(), f.name), bool)]
TROT = presets.trot()


@given(st.lists(NAME, min_size=1, max_size=4), JSON_SCALAR)
def test_an_assignment_parses_to_its_dotted_key_and_json_value(parts, value):
    key = ".".join(parts)
    k, v = parse_assignment(f"{key}={json.dumps(value)}")
    assert k == key and v == value


@given(st.text(max_size=12).filter(lambda s: "=" not in s))
def test_an_assignment_without_equals_is_refused_by_name(text):
    with pytest.raises(ParameterError, match="KEY=VALUE"):
        parse_assignment(text)


@given(st.dictionaries(st.lists(NAME, min_size=1, max_size=3).map(tuple), JSON_SCALAR, min_size=1, max_size=6))
def test_nest_of_dotted_keys_round_trips(paths):
    # drop the paths that are a prefix of another (a value and a table at the same key cannot both exist)
    paths = {p: v for p, v in paths.items() if not any(q != p and q[:len(p)] == p for q in paths)}
    flat = {".".join(p): v for p, v in paths.items()}
    tree = nest(flat)

    def leaves(node, prefix=()):
        for k, v in node.items():
            yield from (leaves(v, (*prefix, k)) if isinstance(v, dict) and v else [((*prefix, k), v)])

    assert dict(leaves(tree)) == paths
    assert nest(tree) == tree  # nested input is kept as it is
    assert merge(tree, {}) == tree and merge({}, tree) == tree


def test_nest_refuses_a_key_through_a_value():
    with pytest.raises(ParameterError, match="'a.b' goes through 'a'"):
        nest({"a": 1, "a.b": 2})


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(NUMERIC), st.sampled_from([math.nan, "x", True, [1.0]]))
def test_every_numeric_setting_refuses_a_bad_value_by_name(where, bad):
    cls, name = where
    with pytest.raises(ParameterError) as err:
        replace(cls(), **{name: bad})
    assert name in str(err.value) and repr(bad) in str(err.value)
    assert isinstance(err.value, WbcModesError)


@given(st.sampled_from(NUMERIC), st.sampled_from([-1.0, -1e-9]))
def test_a_negative_value_is_refused_where_the_setting_is_nonnegative(where, bad):
    """Every numeric setting whose default is >= 0 and that refuses a negative value names the bound it wants."""
    cls, name = where
    if getattr(cls(), name) < 0:
        return
    try:
        replace(cls(), **{name: bad})
    except ParameterError as exc:
        msg = str(exc)
        # the field, and what it wants: a bound (>= 0, > 0, > fz_min), a range ([0, 1), (0, 1]) or the values
        assert name in msg and re.search(r"must .*([<>]=? ?[-\w]|[\[(]-?\d|\d or \d|one of)", msg), msg


@given(NAME)
def test_an_unknown_controller_key_is_named_with_its_close_matches(key):
    known = {f.name for f in fields(type(TROT))}
    groups = ("contact", "swing", "qp", "mode", "energy")
    owned = set().union(*({f.name for f in fields(type(getattr(TROT, g)))} for g in groups)) | {"qp_save_dir"}
    if key in known | owned:
        return
    with pytest.raises(ParameterError, match=f"unknown controller setting '{key}'"):
        with_overrides(TROT, {key: 1.0})


def test_close_matches_are_offered():
    with pytest.raises(ParameterError, match=r"'kpp' \(did you mean 'kp'\?\)"):
        with_overrides(TROT, {"swing.kpp": 6.0})
    with pytest.raises(ParameterError, match=r"'force_treshold' \(did you mean 'force_threshold'"):
        with_overrides(TROT, {"contact.force_treshold": 6.0})
    with pytest.raises(ParameterError, match=r"'scuf' \(did you mean 'scuff'\?\)"):
        with_overrides(TROT, {"swing.scuf.factor": 2.0})
    assert "expected one of ['a', 'b']" in str(unknown_key("thing", "z", ["b", "a"]))


def test_dotted_nested_and_flat_keys_are_one_syntax():
    a = with_overrides(TROT, {"swing.kp": 6.0, "swing.scuff.factor": 2, "contact.force_threshold": 7.0})
    b = with_overrides(TROT, {"swing": {"kp": 6.0}, "swing_reflexes": {"scuff": {"factor": 2}},
                              "contact": {"force_threshold": 7.0}})
    c = with_overrides(TROT, {"kp": 6.0, "force_threshold": 7.0, "swing_reflexes.scuff.factor": 2})
    for s in (a, b, c):
        assert s.swing_for(12.0).kp == 6.0 and s.contact.force_threshold == 7.0
        assert next(r for r in s.swing_reflexes if r.name == "scuff").factor == 2
    gone = with_overrides(TROT, {"swing.scuff": None})
    assert "scuff" not in [r.name for r in gone.swing_reflexes]
    assert [r.name for r in with_overrides(gone, {"swing.scuff": True}).swing_reflexes][-1] == "scuff"


@given(st.sampled_from([("swing.kp", -1.0), ("contact.force_threshold", math.nan), ("qp.mu", 0.0),
                        ("swing.scuff.factor", -2.0), ("mode.pitch_damping_ratio", "x")]))
def test_a_bad_value_applies_nothing(bad):
    """With one bad value among good ones the call raises, returns nothing, and the settings it was given are as
    they were (frozen: the good values went nowhere)."""
    key, value = bad
    before = (repr(TROT), TROT.swing_for(12.0))
    with pytest.raises(ParameterError):
        with_overrides(TROT, {"swing.kv": 0.05, key: value, "energy.ramp_per_stride": 2.0})
    assert (repr(TROT), TROT.swing_for(12.0)) == before


# ------------------------------------------------------------------------------------------------- sweep specs
def _spec(**cond):
    return {"duration": 1.0, "seeds": [0], "scenarios": ["trot"], "energies": [10.0],
            "conditions": [{"name": "c", **cond}]}


@given(st.sampled_from([("duration", 0.0), ("duration", math.nan), ("seeds", [1.5]), ("seeds", []),
                        ("energies", ["ten"]), ("scenarios", ["trott"]), ("workers", 0), ("seeds", [True])]))
def test_a_bad_spec_value_is_named(bad):
    from sim.sweep import parse_spec

    key, value = bad
    spec = {**_spec(axes={"push.impulse_x": [1.0]}), key: value}
    with pytest.raises(ParameterError) as err:
        parse_spec(spec)
    assert key in str(err.value)


def test_a_spec_varies_controller_settings_and_is_checked_before_it_runs():
    from sim.sweep import expand, parse_spec, run_options

    ok = parse_spec(_spec(axes={"controller.swing.scuff": [True, False]},
                          fixed={"ground.terrain": "step", "ground.step_height": 0.02}))
    opts = [run_options(r["flat"]) for r in expand(ok)]
    assert [o["controller"] for o in opts] == [{"swing": {"scuff": True}}, {"swing": {"scuff": False}}]
    assert all(o["disturbances"] == {"ground": {"terrain": "step", "step_height": 0.02}} for o in opts)
    with pytest.raises(ParameterError, match=r"conditions\[0\]: unknown SwingSettings field 'kpp' .*did you mean 'kp'"):
        parse_spec(_spec(axes={"controller.swing.kpp": [1.0]}))
    with pytest.raises(ParameterError, match=r"swing.kp = -1.0\): SwingSettings.kp"):
        parse_spec(_spec(axes={"controller.swing.kp": [6.0, -1.0]}))
    with pytest.raises(ParameterError, match="not 'reduced'"):
        parse_spec({**_spec(axes={"controller.swing.kp": [6.0]}), "scenarios": ["reduced"]})


def test_the_committed_ablation_spec_removes_each_reflex_by_name():
    from pathlib import Path

    from sim.sweep import expand, load_spec, run_options

    spec = load_spec(Path(__file__).resolve().parents[2] / "docs" / "ablation_reflexes.toml")
    removed = {next(iter(run_options(r["flat"])["controller"]["swing"])) for r in expand(spec)
               if False in run_options(r["flat"])["controller"]["swing"].values()}
    assert removed == {s.name for s in R.DEFAULT_REFLEXES}  # every reflex the presets hold (not the opt-in ones)
