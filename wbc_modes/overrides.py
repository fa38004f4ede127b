"""One dotted override syntax for every settings tree: ``swing.kp=6``, ``swing.scuff.factor=2``, ``qp.mu=0.7``.

The same keys are used by the Python API (:func:`wbc_modes.control.settings.with_overrides` takes
``{"swing.kp": 6.0}`` as well as ``{"swing": {"kp": 6.0}}``), by the command line (``wbc-modes run trot --set
controller.swing.kp=6``) and by the sweep specs (an axis ``"controller.swing.scuff" = [true, false]``):

* :func:`parse_assignment` reads one ``KEY=VALUE`` (the value as JSON if it is JSON, else the string);
* :func:`nest` turns dotted keys into nested dicts (``"a.b+c.d"`` sets both ``a.b`` and ``c.d``);
* :func:`merge` merges nested dicts (the second wins, neither is modified);
* :func:`unknown_key` is the error for a key that is not there: it names the key, the close matches and the
  keys that are.
"""

from __future__ import annotations

import difflib
import json
from collections.abc import Iterable, Mapping
from typing import Any

from .errors import ParameterError

__all__ = ["merge", "nest", "parse_assignment", "unknown_key"]


def parse_assignment(text: str) -> tuple[str, Any]:
    """``"swing.kp=6"`` → ``("swing.kp", 6)``: the value parsed as JSON if it can be, else kept as a string.

    Raises:
        ParameterError: no ``=``, or an empty key or key part (``"a..b=1"``).
    """
    if not isinstance(text, str) or "=" not in text:
        raise ParameterError(f"an override must look like KEY=VALUE (e.g. swing.kp=6), got {text!r}")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key or any(not part.strip() for part in key.replace("+", ".").split(".")):
        raise ParameterError(f"override key {key!r} of {text!r}: expected dotted names like swing.scuff.factor")
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return key, value


def nest(flat: Mapping[str, Any]) -> dict[str, Any]:
    """``{"push.impulse_x": 1.0, "push.t": 2.0}`` → ``{"push": {"impulse_x": 1.0, "t": 2.0}}``.

    Keys without a dot are kept; nested dicts among the values are merged with the dotted keys that go into
    them (the input is not modified).  A key ``"a.b+c.d"`` sets both ``a.b`` and ``c.d`` to its value (one
    sweep axis moving several settings).

    Raises:
        ParameterError: a dotted key through a value that is not a dict (``{"a": 1, "a.b": 2}``).
    """
    out: dict[str, Any] = {}
    pairs = [(k, v) for key, v in flat.items() for k in str(key).split("+")]
    for key, value in pairs:
        node = out
        *head, last = key.split(".")
        for part in head:
            nxt = node.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise ParameterError(f"dotted key {key!r} goes through {part!r}, which already has the value {nxt!r}")
            node = nxt
        if isinstance(value, Mapping) and isinstance(node.get(last), dict):
            node[last] = merge(node[last], nest(value))
        elif isinstance(value, Mapping):
            node[last] = nest(value)
        else:
            node[last] = value
    return out


def merge(base: Mapping[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``extra`` merged in, recursively for values that are dicts in both (``extra`` wins)."""
    out = dict(base)
    for k, v in extra.items():
        out[k] = merge(out[k], v) if isinstance(v, Mapping) and isinstance(out.get(k), Mapping) else v
    return out


def unknown_key(kind: str, key: str, known: Iterable[str]) -> ParameterError:
    """The error for an unknown ``key`` among ``known`` (of a ``kind``, e.g. "controller setting"): the key, its
    close matches and every known key."""
    names = sorted(set(known))
    close = difflib.get_close_matches(key, names, n=3, cutoff=0.6)
    hint = f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""
    return ParameterError(f"unknown {kind} {key!r}{hint}; expected one of {names}")
