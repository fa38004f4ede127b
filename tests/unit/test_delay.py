"""DelayEstimator (wbc_modes.control.estimation.delay): the actuation delay from a torque residual, on synthetic
data."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc_modes.control.estimation.delay import DelayEstimator
from wbc_modes.errors import ParameterError

DT = 1e-3


def _drive(est: DelayEstimator, delay: int, noise: float, ticks: int, seed: int = 0, weights=None) -> list:
    """Commands of a swinging leg (smooth, 8 joints); the plant applies them ``delay`` ticks late, and the
    residual of eq. (1) is what acted minus what was commanded, plus white noise [N m]."""
    rng = np.random.default_rng(seed)
    t = DT * np.arange(ticks + 10)
    cmds = np.stack([np.sin(2 * np.pi * (5 + j) * t + j) for j in range(8)], axis=1)  # ±1 N m, 5-12 Hz
    w = np.ones(8) if weights is None else np.asarray(weights, float)
    out = []
    for k in range(1, ticks):
        applied = cmds[max(k - 1 - delay, 0)]
        est.update(applied - cmds[k - 1] + noise * rng.standard_normal(8), w, DT)  # tick k: the residual of k−1
        est.command(cmds[k])
        out.append(est.estimate)
    return out


@pytest.mark.parametrize("delay", [0, 1, 2, 3])
def test_the_estimate_finds_the_delay_and_stays_there(delay):
    est = DelayEstimator(8, 0.1)
    got = _drive(est, delay, noise=0.01, ticks=300)
    first = next(k for k, d in enumerate(got) if d is not None)
    assert first <= est.max_ticks + est.min_samples + 1  # confident as soon as it may be
    assert set(got[first:]) == {delay}
    S = est.mean_squares
    assert int(np.argmin(S)) == delay and np.delete(S, delay).min() > 10 * S[delay]


def test_noise_larger_than_the_commands_change_leaves_it_unsure():
    """The commands change by ≈ 0.03-0.08 N m per tick: with 1 N m of residual noise no d stands out."""
    est = DelayEstimator(8, 0.1)
    assert all(d is None for d in _drive(est, 2, noise=1.0, ticks=300))


def test_rows_with_weight_zero_are_not_read():
    est = DelayEstimator(8, 0.1)
    _drive(est, 2, noise=0.0, ticks=100, weights=[0.0] * 8)
    assert est.estimate is None and np.all(est.mean_squares == 0.0)


def test_reset_forgets_and_a_short_history_reads_nothing():
    est = DelayEstimator(8, 0.1, max_ticks=3)
    _drive(est, 1, noise=0.0, ticks=100)
    assert est.estimate == 1
    est.reset()
    assert est.samples == 0 and est.estimate is None
    est.update(np.ones(8), np.ones(8), DT)  # no command kept yet: nothing to compare with
    assert est.samples == 0


def test_a_command_of_the_wrong_length_is_refused_by_its_shape():
    est = DelayEstimator(8, 0.1)
    est.command(list(range(8)))  # any sequence of 8 torques
    with pytest.raises(ParameterError, match=r"tau_motor must have shape \(8,\), got \(7,\)"):
        est.command(np.zeros(7))


@pytest.mark.parametrize("kw, match", [
    ({"time_constant": 0.0}, "time constant"), ({"time_constant": math.nan}, "time constant"),
    ({"max_ticks": 0}, "max_ticks"), ({"max_ticks": 2.5}, "max_ticks"), ({"contrast": 1.0}, "contrast"),
    ({"min_samples": 0}, "min_samples"),
])
def test_bad_settings_are_refused_by_name(kw, match):
    args = {"n_joints": 8, "time_constant": 0.1, **kw}
    with pytest.raises(ParameterError, match=match):
        DelayEstimator(**args)
