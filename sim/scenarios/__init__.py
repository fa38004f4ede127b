"""Named scenarios.  The registry maps a name to ``module:Class`` and imports lazily, so that asking
for the reduced-model scenario never imports PyBullet."""

from __future__ import annotations

import importlib

from wbc_modes.errors import ParameterError

from .base import ChannelSpec, Frame, Scenario, ScenarioConfig

__all__ = ["SCENARIOS", "create", "get_scenario", "make_scenario", "ChannelSpec", "Frame", "Scenario", "ScenarioConfig"]

#: name -> "module:Class"; every class is a :class:`Scenario`.
SCENARIOS: dict[str, str] = {
    "reduced": "sim.scenarios.reduced:ReducedScenario",
    "trot": "sim.scenarios.robot:TrotScenario",
    "pronk": "sim.scenarios.robot:PronkScenario",
    "speed-change": "sim.scenarios.robot:SpeedChangeScenario",
    "commands": "sim.scenarios.commands:CommandsScenario",
}


def get_scenario(name: str) -> type[Scenario]:
    """The scenario class registered under ``name``."""
    if name not in SCENARIOS:
        raise ParameterError(f"unknown scenario {name!r}; expected one of {sorted(SCENARIOS)}")
    module, cls = SCENARIOS[name].split(":")
    return getattr(importlib.import_module(module), cls)


def create(cls: type[Scenario], config: ScenarioConfig) -> Scenario:
    """The scenario that runs ``config`` with the class ``cls``: ``cls.create(config)``, or the run the options
    ask for instead — a gait started standing (``start="stand"`` on a class with ``starts_standing``) is a
    ``commands`` run (:func:`sim.scenarios.commands.standing_start`)."""
    if (config.options or {}).get("start") == "stand" and getattr(cls, "starts_standing", False):
        from .commands import standing_start

        return standing_start(cls, config)  # type: ignore[arg-type]
    return cls.create(config)


def make_scenario(config: ScenarioConfig) -> Scenario:
    """Build the scenario named by ``config.scenario`` (validates the config)."""
    return create(get_scenario(config.scenario), config)
