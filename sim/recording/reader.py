"""Reading a recording back: every entity's rows as numpy arrays, sorted by ``sim_time``.

Uses :class:`rerun.chunk.RrdReader` (rerun 0.41 has no ``rerun.dataframe``).  Rerun stores positions,
vectors and quaternions as float32, so values read back equal the logged ones to float32 precision.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .columns import TIMELINE

__all__ = ["RrdEntity", "read_rrd"]


@dataclass
class RrdEntity:
    """Everything one entity holds in a recording, rows sorted by ``sim_time``.

    Attributes:
        path: Entity path (``"/energy/E"``).
        time: Simulated times of the rows [s], shape ``(n,)``.
        components: Component name (``"scalars"``, ``"translation"``, ``"quaternion"``, ``"origins"``,
            ``"vectors"``, ``"positions"``, ``"text"``, ``"strips"``...) -> one entry per row.  Rows with a
            single instance are stacked into an array (``(n,)`` or ``(n, k)``); otherwise a list.
        static: Static components (no time), e.g. ``{"names": [...], "vector_scale": [0.005]}``.
    """

    path: str
    time: np.ndarray = field(default_factory=lambda: np.empty(0))
    components: dict[str, Any] = field(default_factory=dict)
    static: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> Any:
        return self.components[name]

    @property
    def scalars(self) -> np.ndarray:
        """``Scalars`` rows: ``(n,)`` for one component, ``(n, k)`` for k."""
        return np.asarray(self.components["scalars"], dtype=float)


def _rows(arr: Any) -> list[Any]:
    """A list-array column (one list of instances per row) -> per-row numpy arrays / strings."""
    import pyarrow as pa

    out: list[Any] = []
    for i in range(len(arr)):
        item = arr[i]
        if not item.is_valid:
            out.append(None)
            continue
        vals = item.values
        if pa.types.is_fixed_size_list(vals.type):
            width = vals.type.list_size
            out.append(
                np.asarray(vals.flatten().to_numpy(zero_copy_only=False), dtype=float).reshape(-1, width)
            )
        elif pa.types.is_string(vals.type) or pa.types.is_large_string(vals.type):
            out.append(vals.to_pylist())
        elif pa.types.is_floating(vals.type) or pa.types.is_integer(vals.type):
            out.append(np.asarray(vals.to_numpy(zero_copy_only=False)))
        else:
            out.append(vals.to_pylist())
    return out


def _stack(rows: list[Any]) -> Any:
    if rows and all(isinstance(r, np.ndarray) for r in rows) and len({r.shape for r in rows}) == 1:
        arr = np.stack(rows)
        return arr[:, 0] if arr.shape[1] == 1 else arr
    if rows and all(isinstance(r, list) and len(r) == 1 for r in rows):
        return [r[0] for r in rows]
    return rows


def read_rrd(path: str | os.PathLike[str], timeline: str = TIMELINE) -> dict[str, RrdEntity]:
    """Read a recording back into per-entity arrays (for tests and users).

    Uses :class:`rerun.chunk.RrdReader` (rerun 0.41 has no ``rerun.dataframe``); works also for a file
    without footer (a process killed before closing the recording).

    Args:
        path: ``.rrd`` file.
        timeline: Time line to index rows by.

    Returns:
        Entity path -> :class:`RrdEntity`; arrow vectors are divided by the stored ``vector_scale``, so
        they are in the scenario's units again.

    Raises:
        OSError: The file does not exist or is not a readable recording.
    """
    import warnings

    import pyarrow as pa
    import rerun.chunk as rc

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no recording at {str(p)!r}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            reader = rc.RrdReader(str(p))
            stores = reader.recordings()
            if not stores:
                raise OSError(f"{str(p)!r} holds no recording")
            chunks = list(reader.stream(store=stores[0]))
    except RuntimeError as exc:
        raise OSError(f"cannot read recording {str(p)!r}: {exc}") from None

    timed: dict[str, list[tuple[np.ndarray, dict[str, list[Any]]]]] = {}
    entities: dict[str, RrdEntity] = {}
    for ch in chunks:
        ep = str(ch.entity_path)
        ent = entities.setdefault(ep, RrdEntity(ep))
        rb = ch.to_record_batch()
        names = [n for n in rb.schema.names if not n.startswith("rerun.controls")]
        if ch.is_static or timeline not in rb.schema.names:
            for n in names:
                if n in ch.timeline_names:
                    continue
                static_rows = _rows(rb.column(n))
                key = n.split(":")[-1]
                val = static_rows[-1]
                ent.static[key] = val.tolist() if isinstance(val, np.ndarray) else val
            continue
        tcol = rb.column(timeline)
        t = np.asarray(tcol.cast(pa.int64()).to_numpy(zero_copy_only=False), dtype=float) * 1e-9
        comps = {
            n.split(":")[-1]: _rows(rb.column(n))
            for n in names
            if n != timeline and n not in ch.timeline_names
        }
        timed.setdefault(ep, []).append((t, comps))
    for ep, parts in timed.items():
        ent = entities[ep]
        t = np.concatenate([p_[0] for p_ in parts])
        order = np.argsort(t, kind="stable")
        ent.time = t[order]
        keys = sorted({k for _, c in parts for k in c})
        for k in keys:
            rows: list[Any] = []
            for tt, c in parts:
                rows.extend(c.get(k, [None] * len(tt)))
            ent.components[k] = _stack([rows[i] for i in order])
        scale = ent.static.get("vector_scale")
        if scale is not None and "vectors" in ent.components:
            s = float(np.ravel(scale)[0])
            v = ent.components["vectors"]
            ent.components["vectors"] = (
                v / s if isinstance(v, np.ndarray) else [None if r is None else r / s for r in v]
            )
    return entities
