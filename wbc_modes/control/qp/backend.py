"""Which of proxsuite's builds the torque QP runs on: the portable one by default, for bit-reproducible runs.

proxsuite ships one extension in three builds (plain SSE2 ``proxsuite_pywrap``, ``proxsuite_pywrap_avx2``,
``proxsuite_pywrap_avx512``) and its package imports the widest the CPU supports.  The vectorised builds'
results depend on where their work arrays fall in memory: one 19-variable torque QP (15 equalities, 10
inequalities) solved by 300 fresh solvers in one process, with the heap shifted between solves, gave 2
different solutions (1e-15 apart) on the AVX-512 and on the AVX2 build, 1 on the plain build
(``tests/unit/test_qp_backend.py`` repeats this).  A closed loop is chaotic and turns the last bit into a
different run: seed 6 of the 14 J trot on the 5 mm height field (3 s) ran 4 different trajectories in 4
processes with AVX-512 and 4 bit-identical ones with the plain build, at the same wall time.  So a sweep's
row could not be reproduced by running its cell again, and an A/B comparison of two controllers compared two
samples of this noise too.

Only one build can live in a process (nanobind aborts on the second), so the choice is made once, at the
first import, by the environment variable :data:`ENV` (read by :func:`load`):

* ``portable`` (default): the plain build.  If proxsuite has none (a future layout), proxsuite's own choice.
* ``native``: proxsuite's own choice (the widest build).

If ``proxsuite`` was imported before :func:`load` runs (by the user, or by ``qpsolvers``), that module is used
as it is: :func:`build` says which build it is.  :func:`load` leaves the package as ``import proxsuite``
would (the same attributes, ``proxsuite.proxqp`` and the rest), so other users of it in the process see the
same solver.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from types import ModuleType

from ...errors import ParameterError

__all__ = ["CHOICES", "ENV", "build", "load"]

#: The environment variable that chooses the build.
ENV = "WBC_MODES_PROXSUITE"
#: Its values, and the submodule each loads (``None``: proxsuite's own choice).
CHOICES: dict[str, str | None] = {"portable": "proxsuite_pywrap", "native": None}


def _choice() -> str:
    value = os.environ.get(ENV, "portable")
    if value not in CHOICES:
        raise ParameterError(f"{ENV} must be one of {sorted(CHOICES)}, got {value!r}")
    return value


def load() -> ModuleType:
    """The ``proxsuite`` package, its build chosen by :data:`ENV` if it is not imported yet.

    Raises:
        ParameterError: :data:`ENV` holds an unknown value.
        ImportError: proxsuite is not installed.
    """
    sub_name = CHOICES[_choice()]
    loaded = sys.modules.get("proxsuite")
    if loaded is not None or sub_name is None:
        import proxsuite

        return proxsuite
    spec = importlib.util.find_spec("proxsuite")
    if spec is None or spec.loader is None:
        raise ImportError("proxsuite is not installed (pip install proxsuite)")
    # The package without running its __init__ (which imports the widest build), then the chosen build
    # as its submodule and the package's attributes forwarded to it, as proxsuite's __init__ does.
    pkg = importlib.util.module_from_spec(spec)
    sys.modules["proxsuite"] = pkg
    try:
        import numpy  # noqa: F401  (proxsuite's __init__ imports it first, for OpenMP's linkage)

        os.environ["KMP_DUPLICATE_LIB_OK"] = "True"  # as proxsuite's __init__ sets it
        sub = importlib.import_module(f"proxsuite.{sub_name}")
    except ModuleNotFoundError:  # no such build in this proxsuite: its own choice
        del sys.modules["proxsuite"]
        import proxsuite

        return proxsuite
    except BaseException:
        sys.modules.pop("proxsuite", None)
        raise

    def __getattr__(name: str) -> object:  # noqa: N807  (PEP 562)
        return getattr(sub, name)

    def __dir__() -> list[str]:  # noqa: N807
        return dir(sub)

    pkg.__dict__.update(_submodule=sub, __getattr__=__getattr__, __dir__=__dir__)
    return pkg


def build() -> str | None:
    """The loaded proxsuite build's module name (e.g. ``"proxsuite_pywrap"``), or None if not imported yet."""
    pkg = sys.modules.get("proxsuite")
    if pkg is None:
        return None
    sub = getattr(pkg, "_submodule", None)
    return sub.__name__.rpartition(".")[2] if sub is not None else None
