"""The project's numba decorator, and the argument types of its compiled kernels.

Every kernel is compiled with ``cache=True`` (machine code next to its module, loaded by later processes).  A
kernel of the control tick is given its signature: numba then loads it when its module is imported (a controller's
construction), not at its first call — which, lazily, is a tick of the 1 kHz loop (the first stance tick, the
first flight tick, …) that would also load the kernel's machine code.  A call with other argument types is an
error (``TypeError``: no matching definition), never a compilation inside the loop.  Helpers only called from
compiled code need no signature.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba
from numba import types as _t

__all__ = ["B", "BA1", "F", "F1", "F2", "F2A", "I", "I1", "I2", "kernel"]

#: Scalars: float64, int64, bool.
F, I, B = _t.float64, _t.int64, _t.boolean
#: C-contiguous arrays: float64 (1-D, 2-D), int64 (1-D, 2-D), bool (1-D).
F1, F2, I1, I2, BA1 = _t.float64[::1], _t.float64[:, ::1], _t.int64[::1], _t.int64[:, ::1], _t.boolean[::1]
#: A float64 matrix of any layout (Pinocchio's bindings hand out Eigen's matrices column-major, views row-major).
F2A = _t.float64[:, :]


def kernel(*signature: Any) -> Callable[[Callable[..., Any]], Any]:
    """``numba.njit`` with the project's options (cached, no fastmath, released GIL, numpy's error model:
    x / 0 is inf); with argument types, compiled (or loaded from the cache) at decoration for exactly those."""
    opts: dict[str, Any] = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}
    return numba.njit(tuple(signature), **opts) if signature else numba.njit(**opts)
