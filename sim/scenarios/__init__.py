"""Named scenarios.  The registry maps a name to ``module:Class`` and imports lazily, so that asking
for the reduced-model scenario never imports PyBullet."""

from __future__ import annotations

import importlib

from wbc_modes.errors import ParameterError

from .base import ChannelSpec, Frame, Scenario, ScenarioConfig

__all__ = ["SCENARIOS", "get_scenario", "make_scenario", "ChannelSpec", "Frame", "Scenario", "ScenarioConfig"]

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


def make_scenario(config: ScenarioConfig) -> Scenario:
    """Build the scenario named by ``config.scenario`` (validates the config)."""
    return get_scenario(config.scenario).create(config)
