"""The controller benchmark's instrumented run still finds every stage it times (no timing asserted: the
numbers are the benchmark's, ``bench/bench_controller.py``)."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))


def test_stage_breakdown_times_every_stage_and_restores_the_controller_module():
    import bench_controller

    import wbc_modes.control.controller as controller_module
    from wbc_modes.control.tick import control_output

    res = bench_controller.stage_breakdown(0.6, 14.0)
    assert res["stance_ticks"] > 50
    assert set(bench_controller.STAGES) <= set(res["median_us"])
    assert res["median_us"]["output"] > 0.0 and res["median_us"]["swing"] > 0.0
    assert controller_module.control_output is control_output
