"""The contract between a scenario (what is simulated) and the runner / recorder / CLI (how it is run).

A scenario is a stepper: the runner calls :meth:`Scenario.step` until it returns ``False``, and after
every step hands :meth:`Scenario.frame` to the recorder.  Everything a scenario logs is declared up
front in :meth:`Scenario.channels`, so the recorder can preallocate columns and build a blueprint, and a
test can check that what was recorded matches what the simulator logged.

Channel kinds (``ChannelSpec.kind``) and the value a frame holds for them:

* ``"scalar"``   — a float; plotted as one time series.
* ``"vector"``   — a 1-D array of ``len(names)``; plotted as one series per name.
* ``"transform"`` — ``(7,)`` array ``[px, py, pz, qx, qy, qz, qw]``: a 3-D pose of a link or body.
* ``"arrows"``   — ``(n, 6)`` array of ``[origin(3), vector(3)]`` (e.g. contact forces at the feet).
* ``"points"``   — ``(n, 3)`` array (e.g. the CoM, foot positions); the recorder may also keep a path.
* ``"text"``     — a short string (e.g. the contact phase).

``ChannelSpec.every`` logs the channel only every n-th frame (3-D scene at a lower rate than 1 kHz).
"""

from __future__ import annotations

import abc
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np

__all__ = ["ChannelSpec", "ScenarioConfig", "Scenario", "Frame"]

ChannelKind = Literal["scalar", "vector", "transform", "arrows", "points", "text"]
Frame = Mapping[str, Any]


@dataclass(frozen=True)
class ChannelSpec:
    """One logged quantity.

    Attributes:
        kind: See the module docstring.
        names: Component names for ``"vector"`` channels (e.g. ``("x", "z", "phi")``).
        unit: Unit string for plots, e.g. ``"m"``, ``"J"``.
        every: Log every n-th frame only (>= 1).
        group: Blueprint group (e.g. ``"trunk"``, ``"energy"``, ``"forces"``, ``"scene"``).
    """

    kind: ChannelKind
    names: tuple[str, ...] = ()
    unit: str = ""
    every: int = 1
    group: str = ""


@dataclass(frozen=True)
class ScenarioConfig:
    """What the user asked for (the CLI fills it in; the Python API can too), frozen and checked at construction.

    The checks here need no scenario: types, finiteness, signs, ``energy`` or ``speed`` but not both; the
    runner's :func:`~sim.runner.validate_config` adds the scenario's own (its name, its energy range).  A changed
    config is a new one: ``dataclasses.replace(config, energy=12.0)``.

    Attributes:
        scenario: Scenario name, e.g. ``"reduced"``, ``"trot"``.
        energy: Desired energy E^d [J] (``None``: the scenario's default).
        speed: Desired speed [m/s] (> 0; the direction sets the sign); converted to an energy through the
            planner's inverse map.
        duration: Simulated time [s] (> 0).
        robot: Robot description name or path for full-robot scenarios.
        direction: Direction of motion s_x (+1 forward, -1 backward).
        seed: Random seed for anything randomised (an integer).
        options: Scenario-specific extras (e.g. ``{"energy_switch": (5.0, 14.0)}``; the full-robot scenarios':
            :class:`sim.scenarios.options.RobotOptions`); the config holds its own copy.
    """

    scenario: str
    energy: float | None = None
    speed: float | None = None
    duration: float = 10.0  # [s]
    robot: str = "elastic_quadruped"
    direction: int = 1
    seed: int = 0
    options: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        from wbc_modes.errors import ParameterError

        if not isinstance(self.scenario, str) or not self.scenario:
            raise ParameterError(f"scenario must be a non-empty name, got {self.scenario!r}")
        for name in ("energy", "speed", "duration"):
            v = getattr(self, name)
            if v is None and name != "duration":
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise ParameterError(f"{name} must be a real number, got {v!r}")
            if not math.isfinite(v):
                raise ParameterError(f"{name} must be finite, got {v!r}")
        if self.duration <= 0:
            raise ParameterError(f"duration must be > 0 s, got {self.duration!r}")
        if self.speed is not None and self.speed <= 0:
            raise ParameterError(f"speed must be > 0 m/s (the direction sets the sign), got {self.speed!r}")
        if self.energy is not None and self.speed is not None:
            raise ParameterError(f"give an energy or a speed, not both (energy={self.energy!r} J, "
                                 f"speed={self.speed!r} m/s)")
        if isinstance(self.direction, bool) or self.direction not in (1, -1):
            raise ParameterError(f"direction must be +1 (forward) or -1 (backward), got {self.direction!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise ParameterError(f"seed must be an integer, got {self.seed!r}")
        if isinstance(self.robot, os.PathLike):
            object.__setattr__(self, "robot", os.fspath(self.robot))
        if not isinstance(self.robot, str) or not self.robot:
            raise ParameterError(f"robot must be a robot name or a path, got {self.robot!r}")
        if not isinstance(self.options, Mapping):
            raise ParameterError(f"options must be a dict of scenario options, got {self.options!r}")
        object.__setattr__(self, "options", dict(self.options))


class Scenario(abc.ABC):
    """A runnable simulation that advances frame by frame (see the module docstring).

    Subclasses set :attr:`name`, validate the config in ``__init__`` (raising a
    :class:`wbc_modes.ParameterError` subclass that names the bad value) and implement the four
    abstract members.  ``step`` must never raise for a physical failure such as a fall: it records the
    fall (``summary()["fell"] = True`` with a ``fall_reason``) and returns ``False``.
    """

    name: ClassVar[str] = ""

    def __init__(self, config: ScenarioConfig) -> None:
        self.config = config

    @classmethod
    def create(cls, config: ScenarioConfig) -> Scenario:
        """The scenario that runs ``config``: ``cls(config)`` (:func:`~sim.scenarios.create`, through which
        :func:`~sim.scenarios.make_scenario` and the runner build, may run another: a gait started standing is a
        ``commands`` run)."""
        return cls(config)

    @property
    @abc.abstractmethod
    def time(self) -> float:
        """Simulated time of the current frame [s]."""

    @property
    @abc.abstractmethod
    def frame_dt(self) -> float:
        """Simulated time between two frames [s] (1e-3 for the 1 kHz robot loop)."""

    @abc.abstractmethod
    def channels(self) -> dict[str, ChannelSpec]:
        """Every entity path this scenario logs, with its kind; fixed for the whole run."""

    @abc.abstractmethod
    def step(self) -> bool:
        """Advance by one frame; ``False`` once the run is over (duration reached, or a fall).

        A call that returns ``False`` without advancing :attr:`time` produced no new frame (the runner
        then logs nothing for it).
        """

    @abc.abstractmethod
    def frame(self) -> Frame:
        """Values of the current frame, keyed by entity path (a subset of :meth:`channels`)."""

    @abc.abstractmethod
    def summary(self) -> dict[str, Any]:
        """JSON-able summary of the run so far (valid at any time, also after a fall or interrupt)."""

    def scene_urdf(self) -> str | None:
        """Path of a URDF whose links the ``"transform"`` channels move (``None``: primitive shapes)."""
        return None
