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
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal, Mapping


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


@dataclass
class ScenarioConfig:
    """What the user asked for (the CLI fills it in; the Python API can too).

    Attributes:
        scenario: Scenario name, e.g. ``"reduced"``, ``"trot"``.
        energy: Desired energy E^d [J] (``None``: the scenario's default).
        speed: Desired speed [m/s]; converted to an energy through the planner's inverse map.
        duration: Simulated time [s].
        robot: Robot description name for full-robot scenarios.
        direction: Direction of motion s_x (+1 forward, -1 backward).
        seed: Random seed for anything randomised.
        options: Scenario-specific extras (e.g. ``{"energy_switch": (5.0, 14.0)}``).
    """

    scenario: str
    energy: float | None = None
    speed: float | None = None
    duration: float = 10.0
    robot: str = "elastic_quadruped"
    direction: int = 1
    seed: int = 0
    options: dict[str, Any] = field(default_factory=dict)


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
