"""Whole-body controller benchmark: controller tick time, its per-stage breakdown, QP solve time, real-time factor.

Runs the 14 J trot on the full robot in PyBullet for a few simulated seconds and merges the section
``"controller"`` into bench/results.json (other sections are kept).  Two runs of the same scenario:

1. a clean run: ``ControlOutput.tick_time`` of every tick (``controller_tick_*``), nothing instrumented;
2. a profiled run: the controller's public profiling hook, ``ctrl.profile(StageClock())``
   (:mod:`wbc_modes.control.profile`) → ``tick_stage_us``, the median per stance tick of each stage [µs];
3. the C++ floor (:func:`cpp_floor`): Pinocchio's terms and ProxQP's solve of the same run's stance ticks, timed
   in this process → ``tick_over_cpp_floor`` (the stance tick's median over it).

Each of the three is measured ``--repeat`` times (default 3), alternated in rounds, and the fastest kept (the
clean run with the lowest stance median, the profiled run with the lowest total, the lowest floor):
``stance_median_us_rounds`` lists every round's.

    .venv/bin/python bench/bench_controller.py [--duration 20] [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from results_io import timed_run, update_results

#: Stages of a stance tick, in pipeline order (``other`` = the tick's remainder: step's own glue).
STAGES = ("sense", "phase", "swing", "robot_terms", "mode_controller", "stance_other", "qp_build", "qp_solve",
          "energy", "estimators", "output", "other")


def stats(x: np.ndarray) -> dict[str, float]:
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return {}
    return {"mean_us": float(x.mean() * 1e6), "median_us": float(np.median(x) * 1e6),
            "p99_us": float(np.percentile(x, 99) * 1e6), "max_us": float(x.max() * 1e6), "n": int(x.size)}


def _scenario(duration: float, energy: float):  # type: ignore[no-untyped-def]
    from sim.scenarios import ScenarioConfig, make_scenario

    return make_scenario(ScenarioConfig("trot", energy=energy, duration=duration, options={"qp_save_dir": None}))


def stage_breakdown(duration: float, energy: float) -> dict[str, Any]:
    """Profiled run (the public hook, :meth:`WholeBodyController.profile`): median per stance tick of each
    stage's time [µs] (stages: :mod:`wbc_modes.control.profile`)."""
    from wbc_modes.control.profile import StageClock

    sc = _scenario(duration, energy)
    clock = StageClock()
    sc.ctrl.profile(clock)
    while sc.step():
        pass
    sc.ctrl.profile(None)
    med = clock.medians_us(stance=True)
    return {"stance_ticks": sum(1 for st, _, _ in clock.rows if st), "median_us": {k: med.get(k, 0.0) for k in
                                                                                   (*STAGES, "total")},
            "note": "median per stance tick [us] through ctrl.profile(StageClock()): phase includes the stance "
                    "terms and passive margin when a take-off rule needs them; other = what no stage claims"}


def cpp_floor(duration: float, energy: float) -> dict[str, Any]:
    """The C++ floor of a stance tick, timed in this process on the same run's stance ticks: Pinocchio's terms of
    the tick (``computeAllTerms`` + the stance feet's frame Jacobians, through its bindings) and ProxQP's
    ``update`` + warm-started ``solve`` of the same QPs (the raw proxsuite calls, as the controller's solver
    sets them up: per contact key, ``eps_abs`` 1e-9, warm start from the previous result; the reduced QP the
    loop's ProxQP solves when ``QPSettings.reduce`` is on, its elimination not counted) [µs, medians]."""
    import time

    import pinocchio as pin

    from wbc_modes.control.qp.backend import load
    from wbc_modes.control.qp.record import record_problems
    from wbc_modes.control.qp.reduce import EqualityElimination, elimination_kind

    sc = _scenario(duration, energy)
    robot, ctrl = sc.ctrl.robot, sc.ctrl
    ticks: list[tuple[np.ndarray, np.ndarray, tuple[int, ...]]] = []
    with record_problems(ctrl.qp) as problems:
        while sc.step():
            if sc.log_stance[sc.ticks - 1] > 0:
                st = sc.world.read()
                feet = tuple(robot.foot_frame_ids[f] for f in ctrl.phase.contacts)
                ticks.append((np.asarray(st.q, dtype=float).copy(), np.asarray(st.v, dtype=float).copy(), feet))
    m, d = robot.model, robot.data  # (the paper robot's joint order is Pinocchio's: q, v go in as they are)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    t_pin = []
    for q, v, feet in ticks:
        t0 = time.perf_counter()
        pin.computeAllTerms(m, d, q, v)
        pin.updateFramePlacements(m, d)
        for f in feet:
            pin.getFrameJacobian(m, d, f, lwa)
        t_pin.append(time.perf_counter() - t0)
    ps = load()
    reduce = ctrl.qp.solver.reduce
    qps: dict[Any, Any] = {}
    els: dict[Any, Any] = {}
    t_qp = []
    for p in problems:
        # the QP ProxQP solves in the loop: the reduced one (QPSettings.reduce, the default) or the full one
        el = None
        if reduce and elimination_kind(p):
            el = els.get(p.key)
            if el is None:
                el = els[p.key] = EqualityElimination(p)
            if not el.reduce(p):
                el = None
        data = (el.H, el.g, None, None, el.C, el.l, el.u) if el is not None else (p.H, p.g, p.A, p.b, p.C, p.l, p.u)
        k = (p.key, el is not None)
        qp = qps.get(k)
        if qp is None:
            n = el.n_y if el is not None else p.n
            qp = qps[k] = ps.proxqp.dense.QP(n, 0 if el is not None else p.n_eq, p.n_in)
            qp.settings.eps_abs, qp.settings.eps_rel, qp.settings.verbose = ctrl.qp.solver.eps_abs, 0.0, False
            qp.settings.initial_guess = ps.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            qp.init(*data, compute_preconditioner=False)
            qp.solve()
            continue
        t0 = time.perf_counter()
        if el is not None:
            qp.update(H=el.H, g=el.g, C=el.C, l=el.l, u=el.u)
        else:
            qp.update(g=p.g, A=p.A, b=p.b)
        qp.solve()
        t_qp.append(time.perf_counter() - t0)
    pin_us, qp_us = float(np.median(t_pin) * 1e6), float(np.median(t_qp) * 1e6)
    return {"pinocchio_terms_median_us": pin_us, "proxqp_update_solve_median_us": qp_us,
            "cpp_floor_us": pin_us + qp_us, "stance_ticks": len(ticks),
            "note": "same process, same run's stance ticks: computeAllTerms + updateFramePlacements + the stance "
                    "feet's getFrameJacobian, and proxsuite's update + solve of the recorded QPs in the form the "
                    "loop solves them (reduced: " + str(reduce) + ")"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--duration", type=float, default=20.0,
                    help="simulated time per run [s] (issue 32 sets its targets on >= 20 s of ticks)")
    ap.add_argument("--energy", type=float, default=14.0)
    ap.add_argument("--no-write", action="store_true", help="print only, do not update bench/results.json")
    ap.add_argument("--repeat", type=int, default=3,
                    help="rounds of (clean run, profiled run, C++ floor), alternated; the fastest of each is kept")
    args = ap.parse_args(argv)

    runs, breakdowns, floors = [], [], []
    for _ in range(max(1, args.repeat)):  # a shared machine's speed drifts: alternate, keep each one's fastest
        sc, setup, wall = timed_run(lambda: _scenario(args.duration, args.energy))
        n = sc.ticks
        runs.append((float(np.median(sc.log_tick_time[:n][sc.log_stance[:n] > 0])), sc, setup, wall))
        breakdowns.append(stage_breakdown(args.duration, args.energy))
        floors.append(cpp_floor(args.duration, args.energy))
    _, sc, setup, wall = min(runs, key=lambda r: r[0])
    stages = min(breakdowns, key=lambda b: b["median_us"]["total"])
    floor = min(floors, key=lambda f: f["cpp_floor_us"])
    n = sc.ticks
    tick = sc.log_tick_time[:n]
    stance = sc.log_stance[:n] > 0
    qp = sc.log_qp_time[:n][stance]
    s = sc.summary()
    data = {
        "scenario": f"trot {args.energy:g} J",
        "rounds": len(runs),
        "stance_median_us_rounds": [r[0] * 1e6 for r in runs],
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
        "cpp_floor": floor,
        "tick_over_cpp_floor": float(np.median(tick[stance]) * 1e6) / floor["cpp_floor_us"],
        # the same-run reference: PyBullet's step in the very run whose ticks are timed (its median)
        "physics_step_median_us_same_run": float(s["physics_step_time_median_s"]) * 1e6,
        "stance_tick_over_physics_step": float(np.median(tick[stance])) / float(s["physics_step_time_median_s"]),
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
    print(f"C++ floor {floor['cpp_floor_us']:.1f} us (Pinocchio {floor['pinocchio_terms_median_us']:.1f}, ProxQP "
          f"{floor['proxqp_update_solve_median_us']:.1f}); stance tick / floor {data['tick_over_cpp_floor']:.2f}")
    if not args.no_write:
        print("->", update_results("controller", data))
    return 0


if __name__ == "__main__":
    sys.exit(main())
