"""A user's own robot through the whole chain, without editing the package (issue 11, items 3, 4 and 6).

A variant of the paper's robot (a 20 % heavier trunk, 2 cm longer shanks, stronger knees) is generated from a
user's parameters file into a temporary folder; its reduced model comes from its URDF through Pinocchio and its
gait energies from the fallbacks of :func:`wbc_modes.gaits.gait_defaults` (its description has no ``gait``
block).  Default suite: the springs the design tool chose for it (``DESIGNED``, from the slow test's command)
trot from the command line.  ``-m slow``: design → regenerate → 10 s trot, all from the command line.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sim.cli import main
from wbc_modes.robot import description as robots

#: The user's parameters: the paper robot with a 1.5 kg trunk (1.25 kg), 0.14 m shanks and 12 N m knees.
VARIANT = """
[trunk]
mass = 1.5
[shank]
length = 0.14
[joints]
knee_effort = 12.0
"""

#: ``wbc-modes design --robot <variant> --speeds 0.5 1.1`` (binding: swing_torque, score 0.268).
DESIGNED = {"k_alpha": 13.0, "k_r": 1063.0, "r0": 0.1792}


def _variant(folder: Path, springs: dict[str, float] | None, gait: dict[str, bool] | None = None) -> Path:
    text = VARIANT + ("" if springs is None else "[springs]\n" + "".join(f"{k} = {v!r}\n" for k, v in springs.items()))
    text += "" if gait is None else "[gait]\n" + "".join(f"{k} = {str(v).lower()}\n" for k, v in gait.items())
    (folder / "mine.toml").write_text(text)
    return robots.generate_elastic_quadruped(folder / "mine.toml", folder / "my_robot")


def _trot(robot: Path, out: Path, duration: float, *extra: str) -> dict:
    """A trot at 0.9 m/s (the middle of the designed range) with the swing settings from physics: the
    anchored default preset holds constants measured on the paper robot at 10 / 14 J (on this robot at
    10.2 J it pitched by 18° and ran at 0.15 m/s, 10 s)."""
    assert main(["run", "trot", "--robot", str(robot), "--speed", "0.9", "--duration", str(duration),
                 "--option", "preset=physics", "--no-record", "--json", str(out), "--no-progress", *extra]) == 0
    return json.loads(out.read_text())


def _check(s: dict) -> None:
    assert not s["fell"], s["fall_reason"]
    assert s["max_abs_pitch_deg"] <= 1.5
    assert s["energy_rms_error_rel"] <= 0.05
    assert s["mean_speed"] > 0.0 and s["planned_speed"] > 0.0


def test_designed_variant_trots_from_the_command_line(tmp_path):
    robot = _variant(tmp_path, DESIGNED)
    s = _trot(robot, tmp_path / "trot.json", 6.0)
    _check(s)
    assert 0.9 <= s["mean_speed"] / s["planned_speed"] <= 1.1
    # its own reduced model: the heavier trunk is in the plan and in the speed map
    from wbc_modes.gaits import library_for, reduced_params

    p = reduced_params(str(robot))
    assert p.m == pytest.approx(1.5 + 4 * (0.636 + 0.124)) and p.k_r == DESIGNED["k_r"]
    assert s["energy_target"] == pytest.approx(library_for(str(robot)).energy_for_speed("trot", 0.9))


@pytest.mark.slow
def test_design_then_trot_a_users_robot_from_the_command_line(tmp_path):
    """The user's chain: design with the full-robot check (``--check``: the trot of the design at 0.5, 0.8 and
    1.1 m/s with each take-off rule set, and its pronk), the springs and the take-off rule it proposes into the
    parameters file, regenerate, trot at 0.9 m/s."""
    robot = _variant(tmp_path, None)
    assert main(["design", "--robot", str(robot), "--speeds", "0.5", "1.1", "--json", str(tmp_path / "d.json"),
                 "--check"]) == 0
    d = json.loads((tmp_path / "d.json").read_text())
    springs = {k: round(float(d[k]), 4) for k in ("k_alpha", "k_r", "r0")}
    check = d["check"]
    assert len(check["rows"]) == 9 and not any(r["fell"] for r in check["rows"])
    worst = check["worst_deviation"]
    assert check["gait"]["takeoff_feasibility"] == (worst["feasibility"] < worst["preset"])
    robot = _variant(tmp_path, springs, check["gait"])
    s = _trot(robot, tmp_path / "trot.json", 10.0)
    _check(s)
    assert 0.9 <= s["mean_speed"] / s["planned_speed"] <= 1.1


@pytest.mark.slow
def test_the_landing_descent_trots_the_design_of_today_at_its_plans_speed(tmp_path):
    """The design tool's springs of today for the variant plan a 10.6 ms flight at 0.9 m/s; the sweep's 2 cm
    clearance then lands the legs short, and the trot runs at 0.86 of the plan (the test above).  With the
    landing descent (``swing.descent``: the clearance falls to zero over the other pair's planned second half
    of stance) the legs reach their attack length when the plan lands them: within 10 % of the plan."""
    robot = _variant(tmp_path, None)
    assert main(["design", "--robot", str(robot), "--speeds", "0.5", "1.1", "--json", str(tmp_path / "d.json")]) == 0
    d = json.loads((tmp_path / "d.json").read_text())
    robot = _variant(tmp_path, {k: round(float(d[k]), 4) for k in ("k_alpha", "k_r", "r0")})
    s = _trot(robot, tmp_path / "trot.json", 10.0, "--set", "controller.swing.descent=true")
    _check(s)
    assert 0.9 <= s["mean_speed"] / s["planned_speed"] <= 1.1
