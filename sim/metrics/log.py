"""The per-tick log of a run: preallocated columns declared once (name → ``(shape, dtype)``), one row per tick."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import DTypeLike

from wbc_modes.errors import ParameterError

__all__ = ["ColumnSpec", "TickLog"]

#: A column's per-row shape and dtype, e.g. ``((3,), np.float64)`` or ``((), bool)``.
ColumnSpec = tuple[tuple[int, ...], DTypeLike]


class TickLog:
    """Preallocated per-tick columns, one row per tick, declared once.

    Args:
        columns: Column name → ``(shape, dtype)`` of one row (``()`` for a scalar per tick).
        n: Capacity (rows).
        fill: Initial value of columns that are not 0 (e.g. ``{"qp_ok": True}``); a row that
            :meth:`append` does not give a column keeps this value.

    Raises:
        ParameterError: A bad capacity, shape or dtype, or a fill value for an unknown column.
    """

    def __init__(self, columns: Mapping[str, ColumnSpec], n: int, fill: Mapping[str, Any] | None = None) -> None:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ParameterError(f"TickLog capacity must be an integer >= 0, got {n!r}")
        if not columns:
            raise ParameterError("TickLog needs at least one column")
        self._data: dict[str, np.ndarray] = {}
        for name, spec in columns.items():
            try:
                shape, dtype = spec
                self._data[str(name)] = np.zeros((int(n), *(int(s) for s in shape)), dtype=dtype)
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"TickLog column {name!r}: bad (shape, dtype) {spec!r} ({exc})") from None
        for name, value in (fill or {}).items():
            if name not in self._data:
                raise ParameterError(f"TickLog fill for unknown column {name!r} (columns: {list(self._data)})")
            self._data[name][...] = value
        self._n = int(n)
        self._size = 0

    @property
    def names(self) -> tuple[str, ...]:
        """Column names, in declaration order."""
        return tuple(self._data)

    @property
    def capacity(self) -> int:
        """Rows preallocated."""
        return self._n

    def __len__(self) -> int:
        """Rows written so far."""
        return self._size

    def __contains__(self, name: object) -> bool:
        return name in self._data

    def append(self, **values: Any) -> int:
        """Write the next row (columns not given keep their fill value); returns its index.

        Raises:
            ParameterError: An unknown column, a value of the wrong shape, or the log is full.
        """
        k = self._size
        if k >= self._n:
            raise ParameterError(f"TickLog is full ({self._n} rows)")
        for name, value in values.items():
            col = self._data.get(name)
            if col is None:
                raise ParameterError(f"TickLog has no column {name!r} (columns: {list(self._data)})")
            try:
                col[k] = value
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"TickLog column {name!r}: cannot store {value!r} ({exc})") from None
        self._size = k + 1
        return k

    def row(self, k: int) -> dict[str, Any]:
        """Row ``k`` (< :attr:`capacity`) as column name → writable view (0-d arrays for scalar columns)."""
        if not -self._n <= k < self._n:
            raise ParameterError(f"row {k} outside the log's {self._n} rows")
        return {name: col[k, ...] for name, col in self._data.items()}

    def __getitem__(self, name: str) -> np.ndarray:
        """The rows written so far of column ``name`` (a view)."""
        return self.column(name)[:self._size]

    def column(self, name: str) -> np.ndarray:
        """The whole preallocated column ``name`` (a view; rows beyond ``len(self)`` hold the fill value)."""
        try:
            return self._data[name]
        except KeyError:
            raise ParameterError(f"TickLog has no column {name!r} (columns: {list(self._data)})") from None
