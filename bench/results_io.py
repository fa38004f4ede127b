"""Merge one benchmark's section into bench/results.json without touching the other sections; each section keeps
the machine it was measured on and that machine's physics step at the time (the same-run reference)."""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).with_name("results.json")


def machine() -> dict[str, Any]:
    """What the numbers were measured on (they are only comparable within one run)."""
    return {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def physics_step_us(steps: int = 2000) -> float:
    """The machine's speed when a section is written: the median step of the paper robot's PyBullet world, zero
    torques, no springs [µs].

    Every section keeps it in ``machine.physics_step_us`` (measured by the same process, after its benchmark), so
    that figures written at other times or on other machines compare by their ratio to it: this kind of shared
    machine runs 2x slower in some hours than in others.
    """
    import numpy as np

    from sim.world import PyBulletWorld
    from wbc_modes.robot import description as robots

    with PyBulletWorld(robots.load("elastic_quadruped"), dt=1e-3, springs=None) as world:
        world.reset(world.default_q0())
        zeros = np.zeros(8)
        dt = np.empty(steps)
        for k in range(steps):
            t0 = time.perf_counter()
            world.read()
            world.apply(zeros)
            dt[k] = time.perf_counter() - t0
    return float(np.median(dt) * 1e6)


def timed_run(make: Callable[[], Any]) -> tuple[Any, float, float]:
    """``(scenario, setup [s], wall time of its run [s])``: ``make()`` built, then stepped to its end."""
    t_setup = time.perf_counter()
    sc = make()
    setup = time.perf_counter() - t_setup
    t0 = time.perf_counter()
    while sc.step():
        pass
    return sc, setup, time.perf_counter() - t0


def update_results(section: str, data: dict[str, Any], path: Path = RESULTS, reference: bool = True) -> Path:
    """Write ``data`` (plus machine info) under ``section`` of the results JSON, keeping other sections.

    Args:
        reference: Also measure the machine's physics step (:func:`physics_step_us`) into ``machine``.
    """
    info = machine()
    if reference:
        info["physics_step_us"] = physics_step_us()
    results: dict[str, Any] = {}
    if path.exists():
        try:
            results = json.loads(path.read_text())
        except json.JSONDecodeError:
            results = {}
    results[section] = {**data, "machine": info}
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, path)
    return path
