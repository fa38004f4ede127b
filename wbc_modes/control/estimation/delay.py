"""The loop's actuation delay, estimated on line from the legs' torque balance.

The spring estimator's residual (:mod:`wbc_modes.control.estimation.spring_adapt`, eq. 2) is the joint torque that acted
minus the one the controller expected, ``e_k = τ_applied,k-1 − τ_expected,k-1``.  The expected torque holds the
motor torque commanded at tick k−1; a plant that applies its commands d ticks late applied the one of tick
k−1−d instead, so

    r_k(d) = e_k + τ_cmd,k-1 − τ_cmd,k-1-d                                                                  (1)

is the springs' and the sensors' error alone at the true d, and carries the commands' change over d ticks at
any other.  The estimate is the d of the smallest exponentially weighted mean square of r(d) over the rows the
spring fit uses (legs in the air and unloaded, or in stance and loaded), among d = 0 … ``max_ticks``::

    S_d ← λ S_d + Σ_rows r_k(d)²,     d̂ = argmin_d S_d,     λ = 1 − Δt / T                                   (2)

and it is *confident* once the runner-up's S is larger by a factor (``contrast``): the true delay's residual
stands out within the first 0.1 s, before the first landing (docs/guides/results.md, "Measurements behind the
docstrings").

No back-flow: it reads the sensed state (through the spring estimator's residual) and the controller's own
previous commands.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...errors import ParameterError
from ._kernels import delay_decision, delay_sums, shift_in

__all__ = ["DelayEstimator"]

Array = NDArray[np.float64]


class DelayEstimator:
    """Eqs. (1)–(2) of the module docstring: the actuation delay in ticks.

    Args:
        n_joints: Joints of the residual (the legs' joints, two per leg).
        time_constant: T of eq. (2) [s] (> 0).
        max_ticks: Largest delay considered [ticks] (>= 1).
        contrast: The estimate is confident when every other d's S is at least this many times the best one's
            (> 1).
        min_samples: Ticks of eq. (2) before the estimate can be confident (>= 1).

    Raises:
        ParameterError: a non-positive time constant, ``max_ticks`` < 1, ``contrast`` <= 1, ``min_samples`` < 1.
    """

    def __init__(self, n_joints: int, time_constant: float, max_ticks: int = 4, contrast: float = 4.0,
                 min_samples: int = 10) -> None:
        if not (isinstance(time_constant, (int, float)) and math.isfinite(time_constant) and time_constant > 0):
            raise ParameterError(f"delay estimate time constant must be finite and > 0 [s], got {time_constant!r}")
        if isinstance(max_ticks, bool) or not isinstance(max_ticks, int) or max_ticks < 1:
            raise ParameterError(f"delay estimate max_ticks must be an integer >= 1, got {max_ticks!r}")
        if not (isinstance(contrast, (int, float)) and math.isfinite(contrast) and contrast > 1.0):
            raise ParameterError(f"delay estimate contrast must be finite and > 1, got {contrast!r}")
        if isinstance(min_samples, bool) or not isinstance(min_samples, int) or min_samples < 1:
            raise ParameterError(f"delay estimate min_samples must be an integer >= 1, got {min_samples!r}")
        self.time_constant = float(time_constant)
        self.max_ticks = int(max_ticks)
        self.contrast = float(contrast)
        self.min_samples = int(min_samples)
        self._cmd = np.zeros((self.max_ticks + 1, int(n_joints)))  # row j: the command of tick k−1−j
        self._n_cmd = 0
        self._S = np.zeros(self.max_ticks + 1)
        self._estimate: int | None = None
        #: Ticks that entered eq. (2) since the last reset.
        self.samples = 0

    def reset(self) -> None:
        """Forget the commands and the sums (a new run)."""
        self._cmd[:] = 0.0
        self._n_cmd = 0
        self._S[:] = 0.0
        self.samples = 0
        self._estimate = None

    def command(self, tau_motor: Array) -> None:
        """Keep this tick's commanded motor torque (n_joints,) [N m] (the newest of the history)."""
        tau = np.ascontiguousarray(tau_motor, dtype=np.float64)
        if tau.shape != self._cmd.shape[1:]:  # (the kernel reads unchecked)
            raise ParameterError(f"tau_motor must have shape {self._cmd.shape[1:]}, got {tau.shape}")
        shift_in(self._cmd, tau)  # compiled: the history one tick older, this tick's first
        self._n_cmd += 1

    def update(self, residual: Array, weights: Array, dt: float) -> None:
        """Eq. (2) with this tick's residual of the spring fit (eq. 2 there) and its row weights (0 / 1).

        ``residual`` belongs to the command kept last (tick k−1); call it before :meth:`command` of tick k.
        """
        if self._n_cmd <= self.max_ticks or not weights.any():  # not yet a full history, or no row to read
            return
        if not delay_sums(self._cmd, residual, weights, max(1.0 - float(dt) / self.time_constant, 0.0), self._S):
            return  # eqs. (1)-(2), compiled
        self.samples += 1
        d = delay_decision(self._S, self.contrast) if self.samples >= self.min_samples else -1  # compiled
        self._estimate = d if d >= 0 else None

    @property
    def mean_squares(self) -> Array:
        """S_d of eq. (2) for d = 0 … max_ticks [(N m)²] (a copy)."""
        return self._S.copy()

    @property
    def estimate(self) -> int | None:
        """d̂ [ticks] when confident (see the class), else None (decided at each :meth:`update`)."""
        return self._estimate
