"""The controller benchmark's profiled run (the controller's public hook, no monkeypatching) finds every stage and
they partition the tick (no timing asserted: the numbers are the benchmark's, ``bench/bench_controller.py``)."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))


def test_stage_breakdown_times_every_stage_through_the_public_hook():
    import bench_controller

    res = bench_controller.stage_breakdown(0.6, 14.0)
    assert res["stance_ticks"] > 50
    assert set(bench_controller.STAGES) <= set(res["median_us"])
    med = res["median_us"]
    measured = ("sense", "phase", "robot_terms", "swing", "mode_controller", "qp_build", "qp_solve", "energy",
                "estimators", "output")
    for stage in measured:  # timed on every stance tick, each a part of the tick
        assert 0.0 < med[stage] < med["total"], stage
    # the laps partition each tick (``other`` is what no stage claims): their medians add up to about the total's
    parts = sum(med[k] for k in bench_controller.STAGES)
    assert 0.7 * med["total"] < parts < 1.3 * med["total"], (parts, med["total"])
    assert med["qp_solve"] + med["qp_build"] < med["total"]


def test_the_cpp_floor_times_the_qp_in_the_form_the_loop_solves():
    """The floor's ProxQP part is the QP the controller's ProxQP solves: the reduced one by default."""
    import bench_controller

    res = bench_controller.cpp_floor(0.6, 14.0)
    assert res["stance_ticks"] > 50
    assert "(reduced: True)" in res["note"]
    assert 0.0 < res["proxqp_update_solve_median_us"] and 0.0 < res["pinocchio_terms_median_us"]
    assert res["cpp_floor_us"] == res["proxqp_update_solve_median_us"] + res["pinocchio_terms_median_us"]
