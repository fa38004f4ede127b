"""Sequences of recorded torque QPs in one compressed ``.npz`` (benchmarks, regression tests; paper §VI-A).

:func:`record_problems` copies every problem a :class:`~wbc_modes.control.qp.QPStack` builds during a run,
:func:`save_problems` writes a sequence (grouped by contact key and shape, stacked, compressed: the constant
per-key blocks cost almost nothing), :func:`load_problems` reads it back in the recorded order — the order
matters, the solver is warm-started per key as in the control loop.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import QPError
from .problem import DERIVED_FIELDS, QPInputs, TorqueQPProblem

__all__ = ["load_problems", "record_problems", "save_problems"]

_INTS = ("n_v", "n_c", "n_a")
_SCALARS = ("mu", "fz_min")


def _group_of(p: TorqueQPProblem) -> tuple[str, int, int, int, int, int]:
    return (repr(p.key) if not isinstance(p.key, str) else p.key, p.n_v, p.n_c, p.n_a, p.n_eq, p.n_in)


def save_problems(path: str | Path, problems: Sequence[TorqueQPProblem], **meta: object) -> Path:
    """Write ``problems`` (in order) and optional metadata to a compressed ``.npz``.

    Keys are stored as their ``repr`` (as :meth:`TorqueQPProblem.save` does); a key that is already a string
    is kept as is, so a loaded set saves back unchanged.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    groups: dict[tuple[str, int, int, int, int, int], list[TorqueQPProblem]] = {}
    order = np.zeros((len(problems), 2), dtype=np.int64)
    for i, p in enumerate(problems):
        members = groups.setdefault(_group_of(p), [])
        order[i] = (list(groups).index(_group_of(p)), len(members))
        members.append(p)
    data: dict[str, Any] = {"order": order, "n_groups": np.array(len(groups))}
    array_fields = [f.name for f in fields(TorqueQPProblem) if f.name not in (*_INTS, *_SCALARS, "key",
                                                                              *DERIVED_FIELDS)]
    for k, (gk, members) in enumerate(groups.items()):
        data[f"g{k}/key"] = np.array(gk[0])
        data[f"g{k}/dims"] = np.array(gk[1:4])
        for name in _SCALARS:
            data[f"g{k}/{name}"] = np.array([getattr(p, name) for p in members], dtype=np.float64)
        for name in array_fields:
            data[f"g{k}/{name}"] = np.stack([np.asarray(getattr(p, name)) for p in members])
    for k, v in meta.items():
        data[f"meta_{k}"] = np.asarray(v)
    np.savez_compressed(path, **data)
    return path


def load_problems(path: str | Path) -> tuple[list[TorqueQPProblem], dict[str, object]]:
    """Read a sequence written by :func:`save_problems`: ``(problems in recorded order, metadata)``.

    Raises:
        QPError: The file is missing or not such a sequence.
    """
    try:
        with np.load(Path(path), allow_pickle=False) as z:
            order = z["order"]
            names = [f.name for f in fields(TorqueQPProblem) if f.name not in (*_INTS, "key", *DERIVED_FIELDS)]
            groups = []
            for k in range(int(z["n_groups"])):
                cols = {name: z[f"g{k}/{name}"] for name in names}
                groups.append((str(z[f"g{k}/key"]), [int(d) for d in z[f"g{k}/dims"]], cols))
            meta = {k[5:]: z[k][()] for k in z.files if k.startswith("meta_")}
    except (OSError, KeyError, ValueError) as exc:
        raise QPError(f"cannot load recorded torque QPs from {str(path)!r}: {exc}") from exc
    out = []
    for g, j in order:
        key, (n_v, n_c, n_a), cols = groups[int(g)]
        kw: dict[str, Any] = {name: (float(v[j]) if name in _SCALARS else
                                     np.array(v[j], dtype=int if name == "actuated_idx" else np.float64))
                              for name, v in cols.items()}
        out.append(TorqueQPProblem(n_v=n_v, n_c=n_c, n_a=n_a, key=key, **kw))
    return out, meta


@contextmanager
def record_problems(stack: Any, every: int = 1) -> Iterator[list[TorqueQPProblem]]:
    """Within the ``with`` block, keep a copy of every ``every``-th problem ``stack.build`` returns.

    Args:
        stack: A :class:`~wbc_modes.control.qp.QPStack` (its ``build`` is wrapped on the instance, then restored).
        every: Keep one problem in ``every`` (≥ 1; the solver's warm start is only representative for 1).

    Yields:
        The list the copies are appended to.
    """
    kept: list[TorqueQPProblem] = []
    build: Callable[[QPInputs], TorqueQPProblem] = stack.build
    count = [0]

    def recording_build(inputs: QPInputs) -> TorqueQPProblem:
        p = build(inputs)
        if count[0] % every == 0:
            kept.append(p.copy())
        count[0] += 1
        return p

    own = "build" in vars(stack)  # already wrapped on the instance (nested recordings)
    stack.build = recording_build
    try:
        yield kept
    finally:
        if own:
            stack.build = build
        else:
            del stack.build  # the class's method again
