"""Whole-body controller benchmark: controller tick time, its per-stage breakdown, QP solve time, real-time factor.

Runs the 14 J trot on the full robot in PyBullet for a few simulated seconds and merges the section
``"controller"`` into bench/results.json (other sections are kept).  Two runs of the same scenario:

1. a clean run: ``ControlOutput.tick_time`` of every tick (``controller_tick_*``), nothing instrumented;
2. an instrumented run: the controller's pipeline stages wrapped with ``perf_counter`` timers (on the
   instance, never in the library) → ``tick_stage_us``, the median per stance tick of each stage [µs].
   Each wrapper adds ≈ 0.2 µs, so the stages of run 2 sum to slightly more than run 1's tick.

    .venv/bin/python bench/bench_controller.py [--duration 5]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from results_io import update_results

#: Stages of a stance tick, in pipeline order (``other`` = the tick's remainder: step's own glue).
STAGES = ("sense", "phase", "robot_terms", "passive_margin", "swing", "mode_controller", "stance_other",
          "qp_build", "qp_solve", "energy", "output", "other")


def stats(x: np.ndarray) -> dict[str, float]:
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return {}
    return {"mean_us": float(x.mean() * 1e6), "median_us": float(np.median(x) * 1e6),
            "p99_us": float(np.percentile(x, 99) * 1e6), "max_us": float(x.max() * 1e6), "n": int(x.size)}


class _Timed:
    """A callable wrapper accumulating its own time into ``acc[name]`` (attributes delegate to the target)."""

    def __init__(self, target: Any, name: str, acc: dict[str, float]) -> None:
        self._target, self._name, self._acc = target, name, acc

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return self._target(*args, **kwargs)
        finally:
            self._acc[self._name] += time.perf_counter() - t0

    def __getattr__(self, item: str) -> Any:
        return getattr(self._target, item)


def _wrap(obj: Any, attr: str, name: str, acc: dict[str, float]) -> None:
    setattr(obj, attr, _Timed(getattr(obj, attr), name, acc))


def _scenario(duration: float, energy: float):  # type: ignore[no-untyped-def]
    from sim.scenarios import ScenarioConfig, make_scenario

    return make_scenario(ScenarioConfig("trot", energy=energy, duration=duration, options={"qp_save_dir": None}))


def stage_breakdown(duration: float, energy: float) -> dict[str, Any]:
    """Instrumented run: median per stance tick of each stage's time [µs] (see the module docstring).

    ``phase`` excludes the robot terms and passive margin when the feasibility take-off rule computes them
    inside it (the QP then reuses those terms); ``stance_other`` is the stance side minus the mode controller,
    the QP build and solve and the energy (foot midpoints, f_k, QPInputs, GRF scatter); ``other`` is the
    tick's remainder (step's own glue, the flight energy).
    """
    sc = _scenario(duration, energy)
    ctrl = sc.ctrl
    st = ctrl.stance
    acc: dict[str, float] = defaultdict(float)
    import wbc_modes.control.controller as controller_module

    for obj, attr, name in ((ctrl, "_sense", "sense"), (ctrl, "swing", "swing"),
                            (controller_module, "control_output", "output"),
                            (st, "terms", "robot_terms"), (st, "passive_margin", "passive_margin"),
                            (st, "energy", "energy"), (st.qp, "build", "qp_build"), (st.qp, "solve", "qp_solve")):
        _wrap(obj, attr, name, acc)
    st.mode = _Timed(st.mode, "mode_controller", acc)
    phase = ctrl._update_phase

    def phase_timed(tick: Any) -> Any:
        inner0 = acc["robot_terms"] + acc["passive_margin"]
        t0 = time.perf_counter()
        try:
            return phase(tick)
        finally:
            acc["phase"] += time.perf_counter() - t0 - (acc["robot_terms"] + acc["passive_margin"] - inner0)

    ctrl._update_phase = phase_timed
    stance = _Timed(st, "stance", acc)  # the stance side: a proxy whose call is timed
    ctrl.stance = stance
    step = ctrl.step
    rows: list[dict[str, float]] = []

    def step_timed(state: Any) -> Any:
        acc.clear()
        t0 = time.perf_counter()
        out = step(state)
        total = time.perf_counter() - t0
        if out.stance_legs:
            row = dict(acc)
            row["total"] = total
            rows.append(row)
        return out

    ctrl.step = step_timed
    try:
        while sc.step():
            pass
    finally:  # the module-level function is the only wrapper that outlives this scenario
        controller_module.control_output = controller_module.control_output._target
    per: dict[str, np.ndarray] = {k: np.array([r.get(k, 0.0) for r in rows])
                                  for k in ("sense", "phase", "robot_terms", "passive_margin", "swing",
                                            "mode_controller", "qp_build", "qp_solve", "energy", "output",
                                            "stance", "total")}
    per["stance_other"] = per["stance"] - per["mode_controller"] - per["qp_build"] - per["qp_solve"] - per["energy"]
    per["other"] = per["total"] - sum(per[k] for k in ("sense", "phase", "robot_terms", "passive_margin", "swing",
                                                         "stance", "output"))
    med = {k: float(np.median(per[k]) * 1e6) for k in STAGES}
    med["total"] = float(np.median(per["total"]) * 1e6)
    return {"stance_ticks": len(rows), "median_us": med,
            "note": "median per stance tick [us] of an instrumented run (~0.2 us per wrapper); phase excludes "
                    "robot_terms/passive_margin; stance_other = stance side minus mode controller, QP build/solve, "
                    "energy; other = step's glue"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--duration", type=float, default=5.0, help="simulated time per run [s]")
    ap.add_argument("--energy", type=float, default=14.0)
    ap.add_argument("--no-write", action="store_true", help="print only, do not update bench/results.json")
    args = ap.parse_args(argv)

    t_setup = time.perf_counter()
    sc = _scenario(args.duration, args.energy)
    setup = time.perf_counter() - t_setup
    t0 = time.perf_counter()
    while sc.step():
        pass
    wall = time.perf_counter() - t0
    n = sc.ticks
    tick = sc.log_tick_time[:n]
    stance = sc.log_stance[:n] > 0
    qp = sc.log_qp_time[:n][stance]
    s = sc.summary()
    stages = stage_breakdown(args.duration, args.energy)
    data = {
        "scenario": f"trot {args.energy:g} J",
        "sim_time_s": float(n * sc.dt),
        "wall_time_s": wall,
        "setup_time_s": setup,
        "real_time_factor": float(n * sc.dt / wall),
        "controller_tick": stats(tick),
        "controller_tick_stance": stats(tick[stance]),
        "controller_tick_flight": stats(tick[~stance]),
        "controller_tick_stance_median_us": float(np.median(tick[stance]) * 1e6),
        "controller_tick_flight_median_us": float(np.median(tick[~stance]) * 1e6),
        "controller_tick_p99_us": float(np.percentile(tick, 99) * 1e6),
        "tick_stage_us": stages["median_us"],
        "tick_stage_note": stages["note"],
        "qp_solve": stats(qp),
        "qp_inits": int(sc.ctrl.qp.solver.n_inits),
        "qp_solves": int(sc.ctrl.qp.solver.n_solves),
        "qp_fallbacks": int(sc.ctrl.qp.solver.n_fallbacks),
        "fell": bool(s["fell"]),
        "note": "tick = controller.step only (phase, mode controller, QP build + solve); RTF includes PyBullet",
    }
    print(f"controller tick median stance {data['controller_tick_stance_median_us']:.0f} us, flight "
          f"{data['controller_tick_flight_median_us']:.0f} us, p99 {data['controller_tick_p99_us']:.0f} us; "
          f"QP mean {data['qp_solve']['mean_us']:.0f} us; real-time factor {data['real_time_factor']:.2f}")
    print("stance tick stages (median us): " + ", ".join(f"{k} {v:.1f}" for k, v in stages["median_us"].items()))
    if not args.no_write:
        print("->", update_results("controller", data))
    return 0


if __name__ == "__main__":
    sys.exit(main())
