"""The control tick loads nothing: its compiled kernels are given their signatures (``wbc_modes._compiled``), so
numba loads them when their modules are imported, and the controller creates its QP solver when it is built.  A
lazy kernel would instead load its machine code — or compile — at its first call, inside a tick of the loop
(the first stance tick, the first flight tick), as ProxQP's import would at the first QP solve."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

#: Run in a fresh process (a worker of the suite has loaded every kernel already): a trot and a pronk, each
#: stepped through stance, flight and touch-downs of both pairs after it is built; prints what the loop loaded.
SCRIPT = """
import sys, json
import numba
from sim.scenarios import ScenarioConfig, make_scenario

def dispatchers():
    out = {}
    for name, mod in list(sys.modules.items()):
        if name.startswith("wbc_modes") and mod is not None:
            for attr, obj in vars(mod).items():
                if isinstance(obj, numba.core.registry.CPUDispatcher):
                    out[name + "." + attr] = len(obj.overloads)
    return out

report = {}
for gait in ("trot", "pronk"):
    sc = make_scenario(ScenarioConfig(gait, duration=0.8))
    modules, kernels = set(sys.modules), dispatchers()
    while sc.step():
        pass
    s = sc.summary()
    report[gait] = {"ticks": s["ticks"], "fell": s["fell"], "modules": sorted(set(sys.modules) - modules),
                    "kernels": {k: [kernels.get(k, 0), n] for k, n in dispatchers().items() if n != kernels.get(k, 0)},
                    "n_kernels": len(kernels)}
print(json.dumps(report))
"""


def test_no_tick_imports_a_module_or_loads_a_kernel():
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[2])
    report = json.loads(out.stdout.strip().splitlines()[-1])
    for gait, r in report.items():
        assert r["ticks"] == 800 and not r["fell"], gait
        assert r["n_kernels"] >= 10, gait  # the tick's kernels were imported with the controller
        assert r["modules"] == [], f"{gait}: modules imported inside the loop: {r['modules']}"
        assert r["kernels"] == {}, f"{gait}: kernels loaded or compiled inside the loop (before, after): {r['kernels']}"


def test_a_tick_kernel_refuses_other_argument_types_instead_of_compiling():
    from wbc_modes.robot.kinematics import legs_polar_compiled

    beta, r = np.empty(4), np.empty(4)
    legs_polar_compiled(np.zeros(8), np.ones(8), 0.12, 0.12, beta, r)
    np.testing.assert_allclose(r, 0.24)
    with pytest.raises(TypeError):
        legs_polar_compiled(np.zeros(8, dtype=np.float32), np.ones(8), 0.12, 0.12, beta, r)
    with pytest.raises(TypeError):
        legs_polar_compiled(np.zeros(16)[::2], np.ones(8), 0.12, 0.12, beta, r)  # not contiguous
    assert len(legs_polar_compiled.signatures) == 1
