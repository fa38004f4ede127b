"""The full-robot scenarios' options as one typed, frozen, validated object (``ScenarioConfig.options``).

:class:`RobotOptions` is what ``--option KEY=VALUE`` and ``--set KEY=VALUE`` fill in (and a sweep's grid point,
:func:`sim.sweep.run_options`); :func:`option_rows` lists its fields with type, default, unit and meaning, from
which ``wbc-modes run --help`` prints its option table, so the help cannot drift from the code.
"""

from __future__ import annotations

import json
import math
import os
import re
import typing
from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields
from typing import Any, Literal, NamedTuple

from wbc_modes.errors import ParameterError
from wbc_modes.overrides import unknown_key

__all__ = ["QP_FAILURE_DIR", "OptionRow", "RobotOptions", "option_rows"]

QP_FAILURE_DIR = "logs/qp_failures"


@dataclass(frozen=True)
class RobotOptions:
    """Options of the full-robot scenarios (``trot``, ``pronk``, ``speed-change``, ``commands``).

    Attributes:
        springs: False runs the baseline robot without springs (k = 0); the QP then also produces the wrench the
            springs would have given, so it tracks the same modal motion.
        baseline: Also run the robot without springs in lockstep and report its costs beside the elastic one's.
        baseline_speed_match: With baseline, the rigid robot holds the elastic one's measured stride speed
            (False: the same energy).
        energy_switch: (t [s], E [J]): the target energy changes to E at time t (the speed change).
        controller: Controller settings by group, field name or dotted key (with_overrides), e.g. {"swing.kp": 6}.
        preset: The controller preset variant (wbc_modes.control.presets.VARIANTS).
        qp_save_dir: Where failing QPs are saved for replay (None: not saved).
        start: "rest" at z = 0.25 m, "touchdown": 5 mm above the planned touch-down state with its velocity, or
            "stand": standing on four feet, the gait started on command (a ``commands`` run of one command).
        start_energy: E^d of the start-up [J] (None: the robot's default_energy, or the target if lower).
        ramp_per_stride: E^d moves by at most this per touch-down [J] (None: the robot's).
        requested_speed: The --speed that chose the energy [m/s] (kept for the record).
        disturbances: Pushes, model mismatch, ground, sensing and actuation, in the simulator only (sim.disturbances).
        timeline: The commands scenario's timeline, a TOML file or a list of commands (t [s], gait, speed [m/s],
            direction, stop, stand; sim.scenarios.commands); the other scenarios take none.
    """

    springs: bool = True
    baseline: bool = False
    baseline_speed_match: bool = True
    energy_switch: tuple[float, float] | None = None  # ([s], [J])
    controller: dict[str, Any] = field(default_factory=dict)
    preset: str = "default"
    qp_save_dir: str | None = QP_FAILURE_DIR
    start: Literal["rest", "touchdown", "stand"] = "rest"
    start_energy: float | None = None  # [J]
    ramp_per_stride: float | None = None  # [J]
    requested_speed: float | None = None  # [m/s]
    disturbances: dict[str, Any] | None = None
    timeline: str | list[dict[str, Any]] | None = None

    def __post_init__(self) -> None:
        for name in ("springs", "baseline", "baseline_speed_match"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(f"option {name} must be true or false, got {getattr(self, name)!r}")
        if self.energy_switch is not None:
            es = self.energy_switch
            ok = (isinstance(es, (list, tuple)) and len(es) == 2
                  and all(_real(v) and math.isfinite(v) for v in es) and es[0] >= 0 and es[1] > 0)
            if not ok:
                raise ParameterError(f"option energy_switch must be [t >= 0 s, E > 0 J], got {es!r}")
            object.__setattr__(self, "energy_switch", (float(es[0]), float(es[1])))
        if not isinstance(self.controller, Mapping):
            raise ParameterError(f"option controller must be a dict of settings, got {self.controller!r}")
        object.__setattr__(self, "controller", dict(self.controller))
        if not isinstance(self.preset, str) or not self.preset:
            raise ParameterError(f"option preset must be a variant name, got {self.preset!r}")
        if self.qp_save_dir is not None:
            if not isinstance(self.qp_save_dir, (str, os.PathLike)):
                raise ParameterError(f"option qp_save_dir must be a folder or null, got {self.qp_save_dir!r}")
            object.__setattr__(self, "qp_save_dir", os.fspath(self.qp_save_dir))
        if self.start not in ("rest", "touchdown", "stand"):
            raise ParameterError(f"option start must be 'rest', 'touchdown' or 'stand', got {self.start!r}")
        for name, unit in (("start_energy", "J"), ("ramp_per_stride", "J"), ("requested_speed", "m/s")):
            v = getattr(self, name)
            if v is not None and not (_real(v) and math.isfinite(v) and (v > 0 or name == "requested_speed")):
                bound = "finite" if name == "requested_speed" else "> 0"
                raise ParameterError(f"option {name} must be {bound} [{unit}] or null, got {v!r}")
        if self.disturbances is not None and not isinstance(self.disturbances, Mapping):
            raise ParameterError(f"option disturbances must be a dict (sim/disturbances.py), got {self.disturbances!r}")
        if isinstance(self.timeline, os.PathLike):
            object.__setattr__(self, "timeline", os.fspath(self.timeline))
        elif isinstance(self.timeline, (list, tuple)):
            object.__setattr__(self, "timeline", [dict(c) if isinstance(c, Mapping) else c for c in self.timeline])
        elif self.timeline is not None and not isinstance(self.timeline, str):
            raise ParameterError(f"option timeline must be a TOML file or a list of commands, got {self.timeline!r}")

    @classmethod
    def from_mapping(cls, options: Mapping[str, Any] | None, scenario: str = "trot") -> RobotOptions:
        """The options of ``ScenarioConfig.options``: every key a field, or an error naming it with its close
        matches."""
        opts = dict(options or {})
        names = [f.name for f in fields(cls)]
        for key in sorted(opts):
            if key not in names:
                raise unknown_key(f"option of scenario {scenario!r}", key, names)
        if opts.get("timeline") is not None and scenario != "commands":
            raise ParameterError(f"option timeline is for scenario 'commands' only, not {scenario!r}")
        return cls(**opts)


def _real(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class OptionRow(NamedTuple):
    """One option for the help: its name, type, default, unit and meaning."""

    name: str
    type: str
    default: str
    unit: str
    doc: str


def _attribute_docs(cls: type) -> dict[str, str]:
    """The ``Attributes:`` section of a Google docstring, by name (continuation lines joined)."""
    doc = (cls.__doc__ or "").split("Attributes:", 1)[-1]
    out: dict[str, str] = {}
    name = None
    for line in doc.splitlines():
        m = re.match(r"^ {8}(\w+): (.*)$", line)
        if m:
            name = m.group(1)
            out[name] = m.group(2).strip()
        elif name and line.startswith(" " * 12):
            out[name] += " " + line.strip()
    return out


def option_rows(cls: type = RobotOptions) -> list[OptionRow]:
    """Every field of ``cls`` with its type, default, unit (the ``# [unit]`` of its annotation comment, else the
    ``[unit]`` its description names) and its description."""
    docs = _attribute_docs(cls)
    hints = typing.get_type_hints(cls)
    rows = []
    for f in fields(cls):
        default = f.default if f.default is not MISSING else (f.default_factory() if f.default_factory is not MISSING
                                                             else "")
        h = hints[f.name]
        hint = h.__name__ if isinstance(h, type) else str(h).replace("typing.", "").replace("NoneType", "None")
        doc = docs.get(f.name, "")
        unit = ", ".join(re.findall(r"\[([^\]]+)\]", doc))
        rows.append(OptionRow(f.name, hint, json.dumps(default), unit, doc))  # as --option / --set take it
    return rows
