"""The proxsuite build the torque QP runs on (wbc_modes/control/qp/backend.py): the portable one by default,
chosen at the first import, and reproducible to the last bit where the vectorised builds are not."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wbc_modes.control.qp import TorqueQP, backend
from wbc_modes.control.qp.record import load_problems
from wbc_modes.errors import ParameterError, WbcModesError

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "qp_recorded_trot.npz"

PROBE = """
import json, sys
from wbc_modes.control.qp import TorqueQP, backend
TorqueQP()
import proxsuite, qpsolvers
import numpy as np
x = qpsolvers.solve_qp(np.eye(2), np.array([1.0, -2.0]), solver="proxqp", eps_abs=1e-12)
print(json.dumps({"build": backend.build(), "qp_class": proxsuite.proxqp.dense.QP.__module__,
                  "qpsolvers_x": list(map(float, x))}))
"""


def _probe(env_value: str | None, code: str = PROBE) -> dict:
    env = {k: v for k, v in os.environ.items() if k != backend.ENV}
    if env_value is not None:
        env[backend.ENV] = env_value
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_default_is_the_portable_build_and_the_package_still_works_for_others():
    r = _probe(None)
    assert r["build"] == "proxsuite_pywrap"
    assert r["qp_class"].startswith("proxsuite.proxsuite_pywrap.")
    np.testing.assert_allclose(r["qpsolvers_x"], [-1.0, 2.0], atol=1e-9)  # qpsolvers' ProxQP through it


def test_native_is_proxsuites_own_choice():
    own = _probe(None, "import json, proxsuite; print(json.dumps({'m': proxsuite._submodule.__name__}))")["m"]
    r = _probe("native")
    assert "proxsuite." + r["build"] == own
    np.testing.assert_allclose(r["qpsolvers_x"], [-1.0, 2.0], atol=1e-9)


def test_an_unknown_choice_is_refused_by_name(monkeypatch):
    monkeypatch.setenv(backend.ENV, "avx9000")
    with pytest.raises(ParameterError, match=r"WBC_MODES_PROXSUITE .*'avx9000'") as e:
        TorqueQP()
    assert isinstance(e.value, WbcModesError)


def test_this_process_runs_the_portable_build():
    TorqueQP()
    assert backend.build() == "proxsuite_pywrap", "something imported proxsuite before the torque QP did"


def test_fresh_solves_of_one_qp_agree_to_the_last_bit_whatever_the_heap():
    """The vectorised builds gave 2 different solutions of this kind of problem in 300 (module docstring)."""
    problems, _ = load_problems(FIXTURE)
    p = problems[len(problems) // 2]
    proxsuite = backend.load()
    rng = np.random.default_rng(1)
    keep, seen = [], set()
    for _ in range(300):
        keep.append(proxsuite.proxqp.dense.QP(int(rng.integers(2, 40)), 1, 1))  # shift the heap
        keep.append(np.empty(int(rng.integers(1, 3000))))
        sol = TorqueQP().solve(p)
        assert sol.ok
        seen.add(sol.tau.tobytes())
    assert len(seen) == 1
