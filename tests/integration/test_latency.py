"""Actuation latency on the full robot (PyBullet): the controller estimates the delay and designs its swing for it.

The plant applies each motor command ``latency_ms`` late (``sensing.latency_ms``); the controller is never told.
Its delay estimate (:mod:`wbc_modes.control.estimation.delay`, from the spring fit's torque residual) makes the swing
PD's damping bound the loop's (its tick plus the actuation's, ``SwingDesign.delay_ticks``).  Each test runs the
default controller and the same controller without the estimate (``delay_adaptation=False``).
"""

from __future__ import annotations

from typing import Any

from sim.runner import Runner
from sim.scenarios import ScenarioConfig, make_scenario


def _run(gait: str, energy: float, latency_ms: float, duration: float, **controller: Any) -> tuple[dict, Any]:
    opts: dict[str, Any] = {"qp_save_dir": None, "controller": controller,
                            "disturbances": {"sensing": {"latency_ms": latency_ms}}}
    sc = make_scenario(ScenarioConfig(gait, energy=energy, duration=duration, options=opts))
    return Runner(sc, progress=False, keep_log=False).run().summary, sc


def test_the_pronk_under_2ms_of_latency_lands_in_stance_with_the_delay_it_measured() -> None:
    """14 J pronk, 2 ms of actuation latency, 3 s: the estimate settles on 2 ticks within the first 15 ms (the
    drop from rest, before the first landing) and the swing is made for three ticks of loop delay: it pronks
    (measured 21 touch-downs in 3 s, as many as without latency).  Designed for one tick its knees chatter and
    it hops on one end or the other (3 touch-downs)."""
    s, sc = _run("pronk", 14.0, 2.0, 3.0)
    # the delay event redesigned the swing stage; the settings the controller was given are as they were
    assert sc.ctrl.swing.design.design.delay_ticks == 3
    assert sc.ctrl.settings.swing_schedule.design.delay_ticks == 1
    off, _ = _run("pronk", 14.0, 2.0, 3.0, delay_adaptation=False)
    assert s["actuation_delay_ticks"] == 2 and off["actuation_delay_ticks"] == 0
    assert s["fell"] is False and s["strides"] >= 15
    assert off["strides"] <= 5


def test_the_trot_holds_3ms_of_latency_with_the_delay_it_measured() -> None:
    """10 J trot, 3 ms, 2 s: with the swing made for the measured delay it trots (8 touch-downs); made for one
    tick, its swing legs chatter and the trunk comes down at its first landing (0.16 s)."""
    s, _ = _run("trot", 10.0, 3.0, 2.0)
    off, _ = _run("trot", 10.0, 3.0, 2.0, delay_adaptation=False)
    assert s["actuation_delay_ticks"] == 3 and s["fell"] is False and s["strides"] >= 5
    assert off["fell"] is True and off["sim_time"] < 0.5
