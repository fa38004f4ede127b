"""Compatibility shim: the torque QP lives in :mod:`wbc_modes.control.qp` (composable tasks and constraints).

Delete this module once ``controller.py`` builds its problems with :class:`~wbc_modes.control.qp.QPStack`.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from .qp import *  # noqa: F401,F403
from .qp import QPInputs, TorqueQPProblem, TorqueQPWeights, default_stack
from .qp import __all__ as _qp_all

__all__ = [*_qp_all, "TorqueQPBuilder"]


class TorqueQPBuilder:
    """The old builder interface over :func:`~wbc_modes.control.qp.default_stack` (same problems, bit for bit)."""

    def __init__(self, M_b: ArrayLike, base_idx: Sequence[int] = (0, 1, 2), mu: float = 0.8, fz_min: float = 8.0,
                 fz_max: float = np.inf, weights: TorqueQPWeights | None = None) -> None:
        self.stack = default_stack(M_b, base_idx=base_idx, mu=mu, fz_min=fz_min, fz_max=fz_max,
                                   weights=weights if weights is not None else TorqueQPWeights())

    def build(self, M: ArrayLike, nle: ArrayLike, J: ArrayLike, Jdot_v: ArrayLike, f_known: ArrayLike,
              actuated_idx: ArrayLike, wrench: ArrayLike, tau_max: ArrayLike, key: Hashable = None) -> TorqueQPProblem:
        """One tick's problem (buffers reused per key), as :meth:`QPStack.build`."""
        return self.stack.build(QPInputs(M, nle, J, Jdot_v, f_known, actuated_idx, wrench, tau_max, key))
