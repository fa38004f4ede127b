"""Cost of recording: real-time factor of a run with the Rerun recorder vs the same run without.

Target (issue 6): the run with recording keeps >= 70 % of the real-time factor of the run without.

Scenarios measured: the real ones that are available (``trot`` on the full robot, ``reduced``), and
always a synthetic 1 kHz scenario with the full robot's channel layout (11 link transforms and foot
forces at 100 Hz, ~40 time series at 1 kHz) and a fixed per-tick workload standing in for physics +
controller (``--load-us``), plus a joint-state channel moving the elastic quadruped's URDF links
(Pinocchio forward kinematics in the recorder, once per sent batch), so the number is comparable
across machines and before the robot lands.
Each scenario is run ``--repeat`` times alternating without / with; the verdict is the median over these pairs
of each pair's CPU-time ratio (a pair's runs share that minute's machine).  CPU time of the whole process (all
threads, so rerun's encoder and writer threads are charged to the recording): on a shared machine wall-clock RTF
ratios swing with other jobs; the best-of wall-clock and CPU ratios are reported next to it.  The synthetic
load is calibrated once per process, so that every run does the same work.

Writes the ``"recording"`` section of ``bench/results.json`` (other sections untouched).

Usage::

    .venv/bin/python bench/bench_recording.py [--duration 5] [--repeat 5] [--load-us 500] \
        [--scenario trot ...]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from sim.runner import Runner
from sim.scenarios import ChannelSpec, Scenario, ScenarioConfig

TARGET_RATIO = 0.70
LINKS = (
    "trunk",
    "FL_thigh",
    "FL_shank",
    "FR_thigh",
    "FR_shank",
    "HL_thigh",
    "HL_shank",
    "HR_thigh",
    "HR_shank",
    "FL_foot",
    "HR_foot",
)
LEGS = ("FL", "FR", "HL", "HR")
URDF = HERE.parent / "robots" / "elastic_quadruped" / "elastic_quadruped.urdf"
JOINTS = ("base_x", "base_z", "base_pitch", *(f"{leg}_{j}" for leg in LEGS for j in ("hip", "knee")))


#: The synthetic load's solves per tick, by load [s]: calibrated once per process (SyntheticRobotScenario).
_N_SOLVES: dict[float, int] = {}


class SyntheticRobotScenario(Scenario):
    """1 kHz stand-in for the full-robot trot: realistic channels, fixed CPU load per tick."""

    name = "synthetic-robot"
    energy_range = None

    def __init__(self, config: ScenarioConfig) -> None:
        super().__init__(config)
        self.load_s = float(config.options.get("load_us", 500.0)) * 1e-6
        self.k = 0
        self.n = int(round(config.duration / 1e-3))
        rng = np.random.default_rng(config.seed)
        self.A = rng.standard_normal((24, 24)) + 24 * np.eye(24)
        self.b = rng.standard_normal(24)
        # Fixed work per tick (not a wall-clock wait), calibrated once per process and load, so that the runs
        # with and without recording do the same work (a calibration per run drew another count each time: the
        # machine's speed drifts, and the ratio compared different loads).
        if self.load_s not in _N_SOLVES:
            n_cal = 2000
            t0 = time.process_time()
            for _ in range(n_cal):
                np.linalg.solve(self.A, self.b)
            per_solve = max((time.process_time() - t0) / n_cal, 1e-7)
            _N_SOLVES[self.load_s] = max(0, round(self.load_s / per_solve)) if self.load_s > 0 else 0
        self.n_solves = _N_SOLVES[self.load_s]

    @property
    def time(self) -> float:
        return self.k * 1e-3

    @property
    def frame_dt(self) -> float:
        return 1e-3

    def channels(self) -> dict[str, ChannelSpec]:
        ch = {
            "energy/E": ChannelSpec("scalar", unit="J", group="energy"),
            "energy/E_d": ChannelSpec("scalar", unit="J", group="energy"),
            "trunk/x_b": ChannelSpec("vector", names=("x", "z", "phi"), unit="m, rad", group="trunk"),
            "trunk/xdot_b": ChannelSpec(
                "vector", names=("xd", "zd", "phid"), unit="m/s, rad/s", group="trunk"
            ),
            "control/u_p": ChannelSpec("vector", names=("ah", "rh", "af", "rf"), group="mode input"),
            "control/spring_p": ChannelSpec("vector", names=("ah", "rh", "af", "rf"), group="mode input"),
            "forces/grf": ChannelSpec(
                "vector", names=tuple(f"{leg}_{c}" for leg in LEGS for c in "xz"), unit="N", group="forces"
            ),
            "control/tau": ChannelSpec(
                "vector",
                names=tuple(f"{leg}_{j}" for leg in LEGS for j in ("hip", "knee")),
                unit="N m",
                group="torques",
            ),
            "control/qp_status": ChannelSpec("scalar", group="qp"),
            "control/qp_iterations": ChannelSpec("scalar", group="qp"),
            "phase": ChannelSpec("text"),
            "scene/com": ChannelSpec("points", unit="m", every=10),
            "scene/grf": ChannelSpec("arrows", unit="N", every=10),
        }
        for link in LINKS:
            ch[f"scene/links/{link}"] = ChannelSpec("transform", every=10)
        ch["state/q"] = ChannelSpec("vector", names=JOINTS, unit="m, rad", group="joints")
        return ch

    def scene_urdf(self) -> str | None:
        """The elastic quadruped's URDF: its links are moved by ``state/q`` (Pinocchio FK per sent batch)."""
        return str(URDF) if URDF.is_file() else None

    def step(self) -> bool:
        x = self.b
        for _ in range(self.n_solves):
            x = np.linalg.solve(self.A, x + self.b)
        self.k += 1
        return self.k < self.n

    def frame(self) -> dict[str, Any]:
        t = self.k * 1e-3
        s, c = math.sin(6.0 * t), math.cos(6.0 * t)
        fr: dict[str, Any] = {
            "energy/E": 14.0 + 0.1 * s,
            "energy/E_d": 14.0,
            "trunk/x_b": np.array([t, 0.2 + 0.01 * s, 0.01 * c]),
            "trunk/xdot_b": np.array([1.0, 0.06 * c, -0.06 * s]),
            "control/u_p": np.array([s, c, s, c]),
            "control/spring_p": np.array([4 * s, 4 * c, 4 * s, 4 * c]),
            "forces/grf": np.full(8, 20.0 + s),
            "control/tau": np.full(8, 0.5 * c),
            "control/qp_status": 1.0,
            "control/qp_iterations": 3.0,
            "phase": "stance" if s > 0 else "flight",
            "state/q": np.array([t, 0.2 + 0.01 * s, 0.01 * c, *([0.6 * s, -1.2 * c] * 4)]),
        }
        if self.k % 10 == 0:
            fr["scene/com"] = np.array([[t, 0.0, 0.2]])
            fr["scene/grf"] = np.array(
                [[t + 0.16, 0.1, 0.0, 2 * s, 0.0, 30.0], [t - 0.16, -0.1, 0.0, 2 * s, 0.0, 30.0]]
            )
            for j, link in enumerate(LINKS):
                fr[f"scene/links/{link}"] = np.array([t + 0.01 * j, 0.0, 0.2, 0.0, 0.01 * s, 0.0, 1.0])
        return fr

    def summary(self) -> dict[str, Any]:
        return {"fell": False}


def _run(make: Any, record: Path | None) -> dict[str, Any]:
    scenario = make()
    cpu0 = time.process_time()  # all threads of the process: rerun's encoder / writer threads count too
    result = Runner(scenario, record=record, progress=False, keep_log=False).run()
    cpu = time.process_time() - cpu0
    return {
        "wall_time_s": result.summary["wall_time_s"],
        "real_time_factor": result.summary["real_time_factor"],
        "cpu_time_s": cpu,
        "cpu_real_time_factor": result.summary["sim_time_s"] / cpu if cpu > 0 else None,
        "ticks": result.summary["ticks"],
    }


def measure(label: str, make: Any, repeat: int, tmp: Path) -> dict[str, Any]:
    """``repeat`` alternated pairs of runs without and with recording: the verdict on the median of the pairs'
    CPU-time ratios; best-of wall and CPU times beside it."""
    without, with_rec = [], []
    rrd = tmp / f"{label}.rrd"
    for _ in range(repeat):
        without.append(_run(make, None))
        with_rec.append(_run(make, rrd))
    best_wo = min(without, key=lambda r: r["wall_time_s"])
    best_w = min(with_rec, key=lambda r: r["wall_time_s"])
    ratio = best_w["real_time_factor"] / best_wo["real_time_factor"]
    per_tick_us = (best_w["wall_time_s"] - best_wo["wall_time_s"]) / max(best_w["ticks"], 1) * 1e6
    cpu_wo = min(r["cpu_time_s"] for r in without)
    cpu_w = min(r["cpu_time_s"] for r in with_rec)
    # The verdict's ratio: the median over the alternated pairs of each pair's CPU-time ratio (a pair's two runs
    # share the machine's state of that minute; the best-of ratio, kept beside it, swings with which runs were
    # lucky: 0.62-0.82 for the reduced scenario in three runs of one hour at repeat 3).
    pair_ratios = sorted(a["cpu_time_s"] / b["cpu_time_s"] for a, b in zip(without, with_rec))
    cpu_ratio = float(np.median(pair_ratios))
    out = {
        "cpu_rtf_without_recording": min(without, key=lambda r: r["cpu_time_s"])["cpu_real_time_factor"],
        "cpu_rtf_with_recording": min(with_rec, key=lambda r: r["cpu_time_s"])["cpu_real_time_factor"],
        "cpu_rtf_ratio": cpu_ratio,
        "cpu_rtf_ratio_pairs": pair_ratios,
        "cpu_rtf_ratio_best_of": cpu_wo / cpu_w,
        "recording_cpu_us_per_tick": (cpu_w - cpu_wo) / max(best_w["ticks"], 1) * 1e6,
        "ticks": best_w["ticks"],
        "rtf_without_recording": best_wo["real_time_factor"],
        "rtf_with_recording": best_w["real_time_factor"],
        "rtf_ratio": ratio,
        "recording_overhead_us_per_tick": per_tick_us,
        "rrd_bytes": rrd.stat().st_size if rrd.exists() else None,
        "repeat": repeat,
        # Judged on CPU time (process, all threads): wall-clock ratios swing with other jobs on a
        # shared machine; the wall-clock verdict is kept next to it.
        "meets_target": bool(cpu_ratio >= TARGET_RATIO),
        "meets_target_wall": bool(ratio >= TARGET_RATIO),
    }
    print(
        f"{label:>16}: RTF {out['rtf_without_recording']:.3f} without, {out['rtf_with_recording']:.3f} with "
        f"recording -> ratio {ratio:.3f}; CPU-time ratio {cpu_ratio:.3f} (target >= {TARGET_RATIO}); "
        f"+{out['recording_cpu_us_per_tick']:.1f} us CPU/tick; {out['rrd_bytes']} B",
        flush=True,
    )
    return out


def recorder_cost(duration: float, tmp: Path) -> dict[str, float]:
    """Recorder cost alone [us per frame] on prebuilt synthetic frames (less noisy than RTF ratios)."""
    from sim.recording import Recorder

    sc = SyntheticRobotScenario(ScenarioConfig("synthetic-robot", duration=duration, options={"load_us": 0}))
    frames = []
    while True:
        more = sc.step()
        frames.append((sc.k, sc.time, sc.frame()))
        if not more:
            break
    out = {}
    for label, urdf in (("no_urdf", None), ("urdf_links_from_q", sc.scene_urdf())):
        best = math.inf
        for _ in range(3):
            with Recorder(tmp / "cost.rrd", sc.channels(), urdf=urdf) as rec:
                t0 = time.perf_counter()
                for k, t, fr in frames:
                    rec.append(k, t, fr)
                rec.flush()
                best = min(best, time.perf_counter() - t0)
        out[f"us_per_frame_{label}"] = best / len(frames) * 1e6
    print(f"{'recorder alone':>16}: " + ", ".join(f"{k} {v:.1f}" for k, v in out.items()), flush=True)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run (default 5)")
    ap.add_argument("--repeat", type=int, default=5, help="alternated pairs of runs per scenario (default 5)")
    ap.add_argument("--load-us", type=float, default=500.0, help="synthetic per-tick workload [us]")
    ap.add_argument(
        "--scenario",
        action="append",
        default=None,
        help="real scenarios to try (default: trot, reduced; skipped if not available)",
    )
    ap.add_argument("--no-write", action="store_true", help="do not update bench/results.json")
    args = ap.parse_args(argv)

    results: dict[str, Any] = {
        "target_ratio": TARGET_RATIO,
        "duration_s": args.duration,
        "scenarios": {},
        "skipped": {},
    }
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        synth_cfg = ScenarioConfig(
            "synthetic-robot", duration=args.duration, options={"load_us": args.load_us}
        )
        results["scenarios"]["synthetic-robot"] = measure(
            "synthetic-robot", lambda: SyntheticRobotScenario(synth_cfg), args.repeat, tmp
        )
        results["scenarios"]["synthetic-robot"]["load_us_per_tick"] = args.load_us
        results["recorder_alone"] = recorder_cost(min(args.duration, 3.0), tmp)
        from sim.runner import resolve_config
        from sim.scenarios import make_scenario

        for name in args.scenario or ["trot", "reduced"]:
            try:
                cfg = resolve_config(ScenarioConfig(name, duration=args.duration))
                make_scenario(cfg)
            except Exception as exc:  # noqa: BLE001 - reported in the results
                results["skipped"][name] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
                print(f"{name:>16}: skipped ({results['skipped'][name]})", flush=True)
                continue
            results["scenarios"][name] = measure(name, lambda cfg=cfg: make_scenario(cfg), args.repeat, tmp)
    results["meets_target"] = all(r["meets_target"] for r in results["scenarios"].values())
    worst = min(results["scenarios"], key=lambda k: results["scenarios"][k]["cpu_rtf_ratio"])
    results["min_cpu_rtf_ratio"] = results["scenarios"][worst]["cpu_rtf_ratio"]  # the headline (bench/summary.py)
    results["min_cpu_rtf_ratio_scenario"] = worst
    if not args.no_write:
        from results_io import update_results

        print(f"results: {update_results('recording', results)}")
    return 0  # a missed target is a result (meets_target, the summary's status), as in every other benchmark


if __name__ == "__main__":
    sys.exit(main())
