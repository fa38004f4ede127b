"""Torque-QP benchmark on recorded closed-loop QPs: the project's ProxQP solver (full and reduced) vs DAQP.

The problems are every stance tick of a 2 s trot and pronk at 14 J (bench/data/qp_recorded_{trot,pronk}.npz,
written by ``--record``; every 8th one also goes to tests/fixtures/ for tests/unit/test_qp_reduce.py).  Each
solver runs over them in the recorded order, warm-started per contact key as in the control loop:

* ``ours_full`` / ``ours_reduced`` — :class:`wbc_modes.control.qp.TorqueQP` with ``reduce=False`` / ``True``
  (the default); the time is the solution's ``solve_time`` (what the loop reports: the data check, reduction,
  ProxQP update + solve, map back and the checks of the solution on the full problem);
* ``daqp`` — ``qpsolvers.solve_qp(..., solver="daqp", primal_tol=1e-9, dual_tol=1e-12)`` on the full problem
  (equalities as equalities, ``l <= Cx <= u`` as ``G x <= h`` without the ±1e20 sides; conversion outside the
  timing); the time is the whole ``solve_qp`` call, and ``daqp_core`` is DAQP's own ``daqp.solve`` inside it;
* ``proxqp_qpsolvers`` — ``qpsolvers.solve_qp(..., solver="proxqp", eps_abs=1e-9, eps_rel=0)``, warm-started
  with the key's previous solution (``initvals``): a fresh ProxQP object per call, for reference.

The machine is shared: every solver runs ``--repeat`` times over the sequence (fresh warm-start state each
time, solvers interleaved) and each problem keeps its fastest time; medians / p99 are over the problems of
both gaits.  Solutions are compared with DAQP's (an active-set method: exact up to rounding once it stops).
Merges the section ``"qp"`` into bench/results.json.

    .venv/bin/python bench/bench_qp.py [--record] [--repeat 5]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from results_io import update_results

DATA = ROOT / "bench" / "data"
FIXTURES = ROOT / "tests" / "fixtures"
GAITS = ("trot", "pronk")
DAQP_OPTS = {"primal_tol": 1e-9, "dual_tol": 1e-12}
EPS_ABS = 1e-9  # the project's QPSettings.eps_abs


def record(duration: float = 2.0, energy: float = 14.0, fixture_every: int = 8) -> None:
    """Run the trot and the pronk, save every stance tick's QP (and every ``fixture_every``-th as a fixture)."""
    from sim.scenarios import ScenarioConfig, make_scenario
    from wbc_modes.control.qp.record import record_problems, save_problems

    for gait in GAITS:
        sc = make_scenario(ScenarioConfig(gait, energy=energy, duration=duration, options={"qp_save_dir": None}))
        with record_problems(sc.ctrl.qp) as probs:
            while sc.step():
                pass
        meta = {"gait": gait, "energy": energy, "duration": duration}
        p = save_problems(DATA / f"qp_recorded_{gait}.npz", probs, **meta)
        f = save_problems(FIXTURES / f"qp_recorded_{gait}.npz", probs[::fixture_every], every=fixture_every, **meta)
        keys = sorted({str(q.key) for q in probs})
        print(f"{gait}: {len(probs)} QPs, keys {keys} -> {p.relative_to(ROOT)} ({p.stat().st_size / 1e6:.2f} MB), "
              f"{f.relative_to(ROOT)} ({f.stat().st_size / 1e3:.0f} kB)")


def _as_qpsolvers(p):
    """``(P, q, G, h, A, b)`` of a problem; two-sided rows split, the ±NO_BOUND sides dropped."""
    from wbc_modes.control.qp import NO_BOUND

    up, lo = p.u < NO_BOUND, p.l > -NO_BOUND
    G = np.vstack([p.C[up], -p.C[lo]])
    h = np.concatenate([p.u[up], -p.l[lo]])
    return p.H, p.g, G, h, p.A, p.b


def _ours(problems, reduce: bool):
    from wbc_modes.control.qp import TorqueQP

    solver = TorqueQP(eps_abs=EPS_ABS, reduce=reduce)
    t, x, ok = [], [], []
    for p in problems:
        s = solver.solve(p)
        t.append(s.solve_time)
        x.append(np.concatenate([s.qdd, s.lam, s.tau]))
        ok.append(s.ok)
    return np.array(t), np.array(x), bool(np.all(ok))


def _daqp(converted):
    import qpsolvers

    t, core, x = [], [], []
    for args in converted:
        problem = qpsolvers.Problem(*args)
        t0 = time.perf_counter()
        sol = qpsolvers.solve_problem(problem, solver="daqp", **DAQP_OPTS)
        t.append(time.perf_counter() - t0)
        core.append(sol.solve_time)
        x.append(sol.x if sol.found else np.full(args[0].shape[0], np.nan))
    # the one-call API the issue names (P, q, G, h, A, b -> x): its extra cost is the Problem construction
    t_api = []
    for args in converted:
        t0 = time.perf_counter()
        qpsolvers.solve_qp(*args, solver="daqp", **DAQP_OPTS)
        t_api.append(time.perf_counter() - t0)
    return np.array(t_api), np.array(core), np.array(x), np.array(t)


def _proxqp_qpsolvers(problems, converted):
    import qpsolvers

    prev: dict[object, np.ndarray] = {}
    t, x = [], []
    for p, args in zip(problems, converted):
        t0 = time.perf_counter()
        xi = qpsolvers.solve_qp(*args, solver="proxqp", initvals=prev.get(p.key), eps_abs=EPS_ABS, eps_rel=0.0,
                                backend="dense")
        t.append(time.perf_counter() - t0)
        prev[p.key] = xi
        x.append(xi)
    return np.array(t), np.array(x)


def _profile_reduced(problems) -> dict[str, float]:
    """Median µs of the reduced solve's parts: elimination, ProxQP update, ProxQP solve, map back; and DAQP's
    own solve of the same reduced QP (the solver-only cost)."""
    from ctypes import c_int

    import daqp

    from wbc_modes.control.qp import TorqueQP

    solver = TorqueQP(eps_abs=EPS_ABS, reduce=True)
    parts: dict[str, list[float]] = {"eliminate": [], "update": [], "solve": [], "map_back": [],
                                     "daqp_core_reduced": []}
    pc = time.perf_counter
    for p in problems:
        qp, el = solver.proxqp(p.key, reduced=True), solver.elimination(p.key)
        if qp is None or el is None:
            solver.solve(p)
            continue
        t0 = pc()
        el.reduce(p)
        t1 = pc()
        qp.update(H=el.H, g=el.g, C=el.C, l=el.l, u=el.u)
        t2 = pc()
        qp.solve()
        t3 = pc()
        el.expand(qp.results.x).copy()
        t4 = pc()
        H, g, C, lo, hi = (np.ascontiguousarray(a) for a in (el.H, el.g, el.C, el.l, el.u))
        sense = np.zeros(C.shape[0], dtype=c_int)
        t5 = pc()
        daqp.solve(H, g, C, hi, lo, sense, **DAQP_OPTS)
        t6 = pc()
        for k, v in zip(parts, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t6 - t5)):
            parts[k].append(v)
    return {f"reduced_{k}_median_us": float(np.median(v) * 1e6) for k, v in parts.items()}


def _us(t: np.ndarray) -> tuple[float, float]:
    return float(np.median(t) * 1e6), float(np.percentile(t, 99) * 1e6)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--record", action="store_true", help="re-record the QPs first (2 s trot and pronk)")
    ap.add_argument("--repeat", type=int, default=5, help="passes over the sequence (fastest time kept)")
    ap.add_argument("--no-write", action="store_true", help="do not update bench/results.json")
    args = ap.parse_args(argv)
    from wbc_modes.control.qp.record import load_problems

    if args.record:
        record()
    times: dict[str, list[np.ndarray]] = {k: [] for k in ("ours_full", "ours_reduced", "daqp", "daqp_core",
                                                          "daqp_problem", "proxqp_qpsolvers")}
    diffs: dict[str, float] = {}
    section: dict[str, object] = {}
    all_ok = True
    for gait in GAITS:
        problems, _ = load_problems(DATA / f"qp_recorded_{gait}.npz")
        converted = [_as_qpsolvers(p) for p in problems]
        best: dict[str, np.ndarray] = {}
        sols: dict[str, np.ndarray] = {}
        for _ in range(args.repeat):
            runs = (("ours_full", _ours, (problems, False)), ("ours_reduced", _ours, (problems, True)),
                    ("daqp", _daqp, (converted,)), ("proxqp_qpsolvers", _proxqp_qpsolvers, (problems, converted)))
            for name, run, run_args in runs:
                out = run(*run_args)
                got = {name: out[0]}
                if name.startswith("ours"):
                    all_ok &= out[2]
                if name == "daqp":
                    got["daqp_core"], got["daqp_problem"] = out[1], out[3]
                sols[name] = out[2] if name == "daqp" else out[1]
                for k, v in got.items():
                    best[k] = v if k not in best else np.minimum(best[k], v)
        for k, acc in times.items():
            acc.append(best[k])
        ref = sols["daqp"]
        n_a = problems[0].n_a
        for name in ("ours_full", "ours_reduced", "proxqp_qpsolvers"):
            d = np.abs(sols[name] - ref)
            diffs[f"{gait}_{name}"] = float(np.nanmax(d))
            diffs[f"{gait}_{name}_tau"] = float(np.nanmax(d[:, -n_a:]))
        diffs[f"{gait}_reduced_vs_full"] = float(np.max(np.abs(sols["ours_reduced"] - sols["ours_full"])))
        for k in times:
            med, p99 = _us(best[k])
            section[f"{gait}_{k}_median_us"], section[f"{gait}_{k}_p99_us"] = med, p99
        section.update({f"{gait}_{k}": v for k, v in _profile_reduced(problems).items()})
        section[f"{gait}_n_problems"] = len(problems)
        section[f"{gait}_n_variables_full_reduced"] = [problems[0].n, problems[0].n - problems[0].n_eq]
    t = {k: np.concatenate(v) for k, v in times.items()}
    ours_med, ours_p99 = _us(t["ours_reduced"])
    full_med, full_p99 = _us(t["ours_full"])
    daqp_med, daqp_p99 = _us(t["daqp"])
    section.update({
        "qp_solve_median_us": ours_med,
        "qp_solve_p99_us": ours_p99,
        "qp_full_solve_median_us": full_med,
        "qp_full_solve_p99_us": full_p99,
        "daqp_solve_median_us": daqp_med,
        "daqp_solve_p99_us": daqp_p99,
        "daqp_core_median_us": _us(t["daqp_core"])[0],
        "proxqp_qpsolvers_median_us": _us(t["proxqp_qpsolvers"])[0],
        "proxqp_over_daqp": ours_med / daqp_med,
        "proxqp_full_over_daqp": full_med / daqp_med,
        "qp_solution_max_diff": max(diffs[f"{g}_ours_reduced"] for g in GAITS),
        "qp_full_solution_max_diff": max(diffs[f"{g}_ours_full"] for g in GAITS),
        "solution_diffs_vs_daqp": diffs,
        "all_ours_ok": all_ok,
        "timing": f"fastest of {args.repeat} passes per problem; ours = TorqueQPSolution.solve_time",
        "daqp_options": DAQP_OPTS,
        "eps_abs": EPS_ABS,
    })
    for k, v in section.items():
        print(f"{k:48s} {v}")
    if not args.no_write:
        update_results("qp", section)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
