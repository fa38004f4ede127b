"""Steps on the full robot: the swing reflexes that carry a blind gait over a riser or down a step (PyBullet).

Each test runs the default controller and the same controller without the mechanism under test, on the same
ground, and checks that the mechanism is what makes the difference (the numbers quoted are measured).
"""

from __future__ import annotations

from typing import Any

import pytest

from sim.runner import Runner
from sim.scenarios import ScenarioConfig, make_scenario


def _run(gait: str, step_height: float, controller: dict[str, Any], energy: float = 10.0) -> dict[str, Any]:
    opts: dict[str, Any] = {"qp_save_dir": None, "controller": controller,
                            "disturbances": {"ground": {"terrain": "step", "step_height": step_height}}}
    sc = make_scenario(ScenarioConfig(gait, energy=energy, duration=4.0, options=opts))
    return Runner(sc, progress=False, keep_log=False).run().summary


@pytest.mark.slow  # ≥ 10 s on 2 cores: `make test-all`
def test_a_scuffing_foot_lifts_before_it_swings_on_over_a_riser() -> None:
    """A 2 cm step up at x = 1 m under the 10 J trot: a front foot strikes the riser (the swing passes a few mm
    over the lower ground).  The scuff reflex senses the riser's push (back, harder than level ground's friction
    could, ``ScuffSettings.blocked_ratio``) and, holding the leg's angle while it lifts (``hold``, the default), the foot
    rises over the edge: measured 0.89 of the planned speed over 4 s, max |φ| 2.8°.  Sweeping on into the riser
    while lifting (``hold = False``) wedges the foot: 0.52 of the planned speed, 9.5°.  With the paper's
    pitch stiffness (K_φφ = 10, ``pitch_damping_ratio = None``) the wedged foot is what single support
    (``single_support_after``) takes: 0.68 and 10.5° with it, 0.25 and 30.6° without (the default's critically
    damped pitch carries the trunk over it either way, 0.70 without single support).  All without the roughness
    margin, which lifts the later swings once a foothold on the step has been measured."""
    hold = _run("trot", 0.02, {"swing_reflexes": {"roughness_margin": None}})
    push = _run("trot", 0.02, {"swing_reflexes": {"scuff": {"hold": False}, "roughness_margin": None}})
    assert hold["fell"] is False and hold["mean_speed"] > 0.8 * hold["planned_speed"]
    assert push["mean_speed"] < hold["mean_speed"] - 0.1 * hold["planned_speed"]
    assert push["max_abs_pitch_deg"] > 2.0 * hold["max_abs_pitch_deg"]
    paper = {"swing_reflexes": {"scuff": {"hold": False}, "roughness_margin": None}, "pitch_damping_ratio": None}
    single = _run("trot", 0.02, paper)
    bare = _run("trot", 0.02, {**paper, "single_support_after": None})
    assert bare["mean_speed"] < 0.6 * bare["planned_speed"]
    assert single["mean_speed"] > bare["mean_speed"] + 0.2 * bare["planned_speed"]
    assert bare["max_abs_pitch_deg"] > 2.0 * single["max_abs_pitch_deg"]


def test_a_late_end_reaches_for_the_lower_ground_of_a_step_down() -> None:
    """A 2 cm step down under the 10 J pronk: the hind feet land on the upper level while the front feet are
    still in the air.  With the late-touch-down search (the ``late_search`` reflex, the default: the reach minus a
    margin, reached within one response time of the swing PD) the front legs extend and find the lower ground
    (measured: no fall, 0.92 of the planned speed);
    without it the trunk pitches onto the front knees (measured: a fall at 1.56 s)."""
    search = _run("pronk", -0.02, {})
    wait = _run("pronk", -0.02, {"swing_reflexes": {"late_search": None}})
    assert search["fell"] is False and search["mean_speed"] > 0.8 * search["planned_speed"]
    assert wait["fell"] is True and "ground" in wait["fall_reason"]


@pytest.mark.slow  # ≥ 10 s on 2 cores: `make test-all`
def test_the_roughness_margin_lifts_the_swings_once_a_foothold_errs() -> None:
    """A 2 cm step up under the 14 J trot, the fastest swing with the least clearance.  The first front foot on
    the upper level lands 2 cm above the ground line's prediction: the ground estimate's roughness (the RMS
    error of the recent footholds' predictions) jumps, and the swings clear the ground by 3 roughnesses more
    (``roughness_margin``, the default).  Measured over 4 s: 0.94 of the planned speed, max |φ| 4.7°.  The
    mechanism's own difference shows with the paper's pitch stiffness (K_φφ = 10, ``pitch_damping_ratio =
    None``): with the margin 0.94, 6.4°; without it the other diagonal's front foot strikes the riser and the
    trunk pitches over at 2.05 s (the default's critically damped pitch holds that strike: 0.89, 4.7°)."""
    margin = _run("trot", 0.02, {}, energy=14.0)
    assert margin["fell"] is False and margin["mean_speed"] > 0.8 * margin["planned_speed"]
    paper = _run("trot", 0.02, {"pitch_damping_ratio": None}, energy=14.0)
    none = _run("trot", 0.02, {"swing_reflexes": {"roughness_margin": None}, "pitch_damping_ratio": None}, energy=14.0)
    assert paper["fell"] is False and paper["mean_speed"] > 0.8 * paper["planned_speed"]
    assert none["fell"] is True and "pitch" in none["fall_reason"]


def test_a_late_end_that_found_the_ground_keeps_its_searched_length() -> None:
    """A 1 cm step up under the 10 J pronk: the front feet land on the upper level, the hind feet still above
    the lower one.  The hind end is late and its legs reach down; once a hind foot is loaded on one tick the
    search must not restart from the planned length on the next.  Measured: it crosses (0.89 of the planned
    speed over 4 s, max |φ| 2.6°); when a loaded tick reset the search the hind feet chattered at 2-9 N,
    below δ_z on two ticks of three, the group never touched down and the trunk came down on them (2.05 s)."""
    run = _run("pronk", 0.01, {})
    assert run["fell"] is False and run["mean_speed"] > 0.8 * run["planned_speed"]
