"""Joint-spring benchmark: one call of ``JointSprings.torques`` on the 8-joint vector (exact mode, §VI-A).

The plant (``sim/world.py``) and the controller each evaluate the springs once per 1 kHz tick.  Measured
on realistic stance configurations (one diagonal pair on the ground at trot heights and pitches, the other
legs near q_fix; and all four feet down): the single-configuration scalar kernel against the vectorised
numpy form it replaced (the same computation the pre-kernel ``JointSprings.torques`` ran), for the
torques, the potential and both at once; plus the import + first-call time in a fresh interpreter.
Merges the section ``"springs"`` into bench/results.json (other sections are kept).

    .venv/bin/python bench/bench_springs.py [--robot elastic_quadruped] [--configs 24] [--number 400]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from results_io import update_results


def stance_configurations(robot, desc, n: int, seed: int = 0) -> list[np.ndarray]:
    """Joint vectors (8,) with one pair (or, every fourth, all four legs) resting on flat ground."""
    rng = np.random.default_rng(seed)
    r0 = float(desc.springs["r0"])
    qs = []
    for k in range(n):
        xb = np.array([rng.uniform(-0.05, 0.05), rng.uniform(0.78, 0.92) * r0, rng.uniform(-0.12, 0.12)])
        legs = None if k % 4 == 3 else list(desc.diagonal_pairs[k % 2])
        feet = None if legs is None else {
            leg: xb[0] + robot.legs[leg].hip[0] + rng.uniform(-0.04, 0.04) for leg in legs}
        q_other = np.array(desc.q_fix_joints()) + rng.uniform(-0.1, 0.1, 8)
        qs.append(robot.stance_configuration(xb, feet, legs=legs, q_other=q_other)[3:])
    return qs


def old_torques(springs, all_idx: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The pre-kernel single-configuration path: shape check, both pairs in one vectorised torques_exact."""
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (8,):
        raise ValueError(q.shape)
    out = np.zeros(q.shape)
    out[..., all_idx] = springs.pairs[0].torques_exact(q[..., all_idx])
    return out


def old_potential(springs, q: np.ndarray) -> float:
    """The pre-kernel potential: Σ_pairs U_k(p(q)) with the vectorised coordinates."""
    q = np.asarray(q, dtype=float)
    total = np.zeros(q.shape[:-1])
    for sp, idx in zip(springs.pairs, springs.pair_indices):
        total = total + sp.potential_exact(q[..., idx])
    return total


def per_call_us(fn, qs: list[np.ndarray], number: int, repeat: int = 5) -> np.ndarray:
    """Per-call times [µs]: for every configuration, ``repeat`` timings of ``number`` calls."""
    out = []
    for q in qs:
        fn(q)  # warm
        out += [t / number * 1e6 for t in timeit.repeat(lambda: fn(q), number=number, repeat=repeat)]
    return np.array(out)


def first_call_s(robot_name: str) -> dict[str, float]:
    """Import + construction + first call in a fresh interpreter [s]."""
    code = (
        "import time; t0 = time.perf_counter()\n"
        "import numpy as np\nfrom wbc_modes.robot import description as robots\n"
        "from wbc_modes.robot.springs import JointSprings\n"
        "t1 = time.perf_counter()\n"
        f"js = JointSprings(robots.load({robot_name!r}))\n"
        "t2 = time.perf_counter()\n"
        "js.torques(np.array(js.desc.q_fix_joints()))\n"
        "t3 = time.perf_counter()\n"
        "print(t1 - t0, t2 - t1, t3 - t2)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=str(Path(__file__).resolve().parents[1])).stdout.split()
    imp, build, first = (float(x) for x in out)
    return {"import_s": imp, "construct_s": build, "first_call_s": first}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--robot", default="elastic_quadruped")
    ap.add_argument("--configs", type=int, default=24, help="stance configurations")
    ap.add_argument("--number", type=int, default=400, help="calls per timing")
    args = ap.parse_args(argv)
    from wbc_modes.robot import JointSprings, RobotModel
    from wbc_modes.robot import description as robots

    desc = robots.load(args.robot)
    robot, springs = RobotModel(desc), JointSprings(desc)
    qs = stance_configurations(robot, desc, args.configs)
    all_idx = np.stack(springs.pair_indices)
    # the kernel reproduces the vectorised form (the tests check 1e-12 relative)
    err = max(float(np.abs(springs.torques(q) - old_torques(springs, all_idx, q)).max()) for q in qs)
    n_old = max(args.number // 10, 20)
    t_new = per_call_us(springs.torques, qs, args.number)
    t_old = per_call_us(lambda q: old_torques(springs, all_idx, q), qs, n_old)
    u_new = per_call_us(springs.potential, qs, args.number)
    u_old = per_call_us(lambda q: old_potential(springs, q), qs, n_old)
    both = per_call_us(springs.torques_and_potential, qs, args.number)
    data = {
        "robot": args.robot,
        "n_configurations": len(qs),
        "spring_torques_us": float(np.median(t_new)),
        "spring_torques_p90_us": float(np.percentile(t_new, 90)),
        "spring_torques_old_us": float(np.median(t_old)),
        "spring_torques_ratio_old_new": float(np.median(t_old) / np.median(t_new)),
        "spring_potential_us": float(np.median(u_new)),
        "spring_potential_old_us": float(np.median(u_old)),
        "spring_potential_ratio_old_new": float(np.median(u_old) / np.median(u_new)),
        "spring_torques_and_potential_us": float(np.median(both)),
        "max_abs_torque_difference_old_new": err,
        **first_call_s(args.robot),
        "note": "median per-call time of JointSprings.torques(q) on one (8,) stance configuration; old = the "
                "vectorised PairSpring.torques_exact path that JointSprings.torques used before the scalar kernel",
    }
    path = update_results("springs", data)
    print(f"spring torques {data['spring_torques_us']:.2f} us (old {data['spring_torques_old_us']:.1f} us, "
          f"x{data['spring_torques_ratio_old_new']:.1f}); potential {data['spring_potential_us']:.2f} us "
          f"(old {data['spring_potential_old_us']:.1f} us); both {data['spring_torques_and_potential_us']:.2f} us; "
          f"max |Δτ| {err:.2g} N m -> {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
