"""Merge one benchmark's section into bench/results.json without touching the other sections."""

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


def timed_run(make: Callable[[], Any]) -> tuple[Any, float, float]:
    """``(scenario, setup [s], wall time of its run [s])``: ``make()`` built, then stepped to its end."""
    t_setup = time.perf_counter()
    sc = make()
    setup = time.perf_counter() - t_setup
    t0 = time.perf_counter()
    while sc.step():
        pass
    return sc, setup, time.perf_counter() - t0


def update_results(section: str, data: dict[str, Any], path: Path = RESULTS) -> Path:
    """Write ``data`` (plus machine info) under ``section`` of the results JSON, keeping other sections."""
    results: dict[str, Any] = {}
    if path.exists():
        try:
            results = json.loads(path.read_text())
        except json.JSONDecodeError:
            results = {}
    results[section] = {**data, "machine": machine()}
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, path)
    return path
