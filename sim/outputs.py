"""The runner's outputs besides the recording: the simulator's own in-memory log of every channel
(:class:`SimLog`, :class:`ChannelLog`: dump to ``.npz``, plots) and strict JSON summaries (:func:`write_json`)."""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sim.recording import check_writable
from sim.scenarios.base import ChannelSpec
from wbc_modes.errors import SimulationError

__all__ = ["ChannelLog", "SimLog", "write_json"]


# --------------------------------------------------------------------------------------- in-memory log
@dataclass
class ChannelLog:
    """What the simulator logged on one channel: every frame that held it (``every`` not applied).

    Attributes:
        spec: The channel's spec.
        frames: Frame indices.
        times: Simulated times [s].
        values: The values (copied), one per frame.
    """

    spec: ChannelSpec
    frames: list[int] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    values: list[Any] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.frames)

    def array(self) -> np.ndarray | list[Any]:
        """Values stacked to an array (``(n,)``, ``(n, k)``...); a list for text / ragged values."""
        if self.spec.kind == "text":
            return list(self.values)
        try:
            return np.asarray(self.values, dtype=float)
        except ValueError:
            return [np.asarray(v, dtype=float) for v in self.values]

    def decimated(self) -> ChannelLog:
        """The rows a recorder keeps: ``every`` frames apart at least (see :mod:`sim.recording`); text
        only on change."""
        out = ChannelLog(self.spec)
        last = None
        next_frame = 0
        for k, t, v in zip(self.frames, self.times, self.values, strict=True):
            if k < next_frame:
                continue
            next_frame = k + self.spec.every
            if self.spec.kind == "text":
                if v == last:
                    continue
                last = v
            out.frames.append(k)
            out.times.append(t)
            out.values.append(v)
        return out


class SimLog:
    """The simulator's own per-channel log of a run (what the recording is checked against).

    Args:
        channels: Entity path -> spec, from ``Scenario.channels()``.
    """

    def __init__(self, channels: Mapping[str, ChannelSpec]) -> None:
        self.channels = dict(channels)
        self._logs = {p: ChannelLog(s) for p, s in self.channels.items()}
        self.frames = 0

    def append(self, frame_index: int, t: float, frame: Mapping[str, Any]) -> None:
        """Store a copy of every value of one frame."""
        logs = self._logs
        for path, value in frame.items():
            log = logs.get(path)
            if log is None:
                raise SimulationError(
                    f"frame {frame_index} holds {path!r}, which is not a declared channel; "
                    f"expected one of {sorted(logs)}"
                )
            log.frames.append(frame_index)
            log.times.append(t)
            log.values.append(value if isinstance(value, str) else np.array(value, dtype=float))
        self.frames += 1

    def __getitem__(self, path: str) -> ChannelLog:
        return self._logs[path]

    def __contains__(self, path: object) -> bool:
        return path in self._logs

    def __iter__(self):  # type: ignore[no-untyped-def]
        return iter(self._logs)

    def items(self):  # type: ignore[no-untyped-def]
        return self._logs.items()

    def dump(self, path: str | os.PathLike[str]) -> Path:
        """Write the log to a ``.npz`` file: ``<entity>/t``, ``<entity>/frame``, ``<entity>/value``.

        Ragged channels (arrows, points with a varying count) are stored as object arrays.
        """
        p = check_writable(path)
        arrays: dict[str, Any] = {}
        for ep, log in self._logs.items():
            key = ep.strip("/")
            arrays[f"{key}/t"] = np.asarray(log.times, dtype=float)
            arrays[f"{key}/frame"] = np.asarray(log.frames, dtype=np.int64)
            val = log.array()
            if isinstance(val, list):
                obj = np.empty(len(val), dtype=object)
                obj[:] = val
                val = obj
            arrays[f"{key}/value"] = val
        np.savez_compressed(p, **arrays)
        return p

    def plot(self, outdir: str | os.PathLike[str], prefix: str) -> list[Path]:
        """One PNG per channel group of the scalar / vector channels (``<prefix>_<group>.png``)."""
        os.environ.setdefault("MPLBACKEND", "Agg")
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        groups: dict[str, list[str]] = {}
        for ep, spec in self.channels.items():
            if spec.kind in ("scalar", "vector") and len(self._logs[ep]):
                groups.setdefault(spec.group or ep.strip("/").split("/")[0], []).append(ep)
        out = []
        outdir = Path(outdir)
        outdir.mkdir(parents=True, exist_ok=True)
        for g, paths in groups.items():
            fig, axes = plt.subplots(
                len(paths), 1, figsize=(8, 2.2 * len(paths) + 0.6), sharex=True, squeeze=False
            )
            for ax, ep in zip(axes[:, 0], paths, strict=True):
                log = self._logs[ep]
                t = np.asarray(log.times)
                y = np.asarray(log.values, dtype=float)
                names = log.spec.names if log.spec.kind == "vector" else (ep.rsplit("/", 1)[-1],)
                y = y.reshape(len(t), -1)
                for j in range(y.shape[1]):
                    ax.plot(t, y[:, j], lw=1.0, label=names[j] if j < len(names) else str(j))
                ax.set_ylabel(f"{ep.rsplit('/', 1)[-1]}" + (f" [{log.spec.unit}]" if log.spec.unit else ""))
                ax.legend(loc="upper right", fontsize=7)
                ax.grid(alpha=0.3)
            axes[-1, 0].set_xlabel("sim time [s]")
            fig.suptitle(f"{prefix}: {g}")
            fig.tight_layout()
            safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in g)
            path = outdir / f"{prefix}_{safe}.png"
            fig.savefig(path, dpi=110)
            plt.close(fig)
            out.append(path)
        return out


# ---------------------------------------------------------------------------------------------- JSON
def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return dataclasses.asdict(obj)
    if isinstance(obj, (set, tuple)):
        return list(obj)
    return repr(obj)


def _clean_floats(obj: Any) -> Any:
    """NaN / inf -> None so the file is strict JSON."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {str(k): _clean_floats(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean_floats(v) for v in obj]
    return obj


def write_json(path: str | os.PathLike[str], data: Mapping[str, Any]) -> Path:
    """Write ``data`` as strict JSON (numpy values converted, NaN -> null), atomically."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(_clean_floats(json.loads(json.dumps(dict(data), default=_jsonable))), indent=2)
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(text + "\n")
    os.replace(tmp, p)
    return p
