"""A run is a function of its configuration: the same scenario and seed in two processes give the same
trajectory to the last bit (the torque QP's portable proxsuite build, wbc_modes/control/qp/backend.py; with the
AVX-512 build 4 processes gave 4 different trajectories of this run)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from wbc_modes.control.qp import backend

RUN = """
import hashlib, json
import numpy as np
from sim.runner import Runner
from sim.scenarios import ScenarioConfig
cfg = ScenarioConfig(scenario="trot", energy=14.0, duration=0.8, seed=6,
                     options={"disturbances": {"ground": {"terrain": "heightfield", "rms": 0.005},
                                               "sensing": {"noise": "realistic"}}, "qp_save_dir": None})
r = Runner(cfg, progress=False, keep_log=True).run()
log = r.log
digest = hashlib.sha256()
for path in ("state/q", "torques/motor", "forces/fz"):
    digest.update(np.ascontiguousarray(log[path].values, dtype=np.float64).tobytes())
phases = log["phase"].values
print(json.dumps({"digest": digest.hexdigest(), "stance_ticks": sum(p.startswith("stance") for p in phases),
                  "fell": bool(r.summary["fell"])}))
"""


def _run() -> dict:
    env = {k: v for k, v in os.environ.items() if k != backend.ENV}
    out = subprocess.run([sys.executable, "-c", RUN], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_same_run_in_two_processes_is_bit_identical():
    a, b = _run(), _run()
    assert a["stance_ticks"] > 200 and not a["fell"]  # several stances on the field, sensor noise on
    assert a == b
