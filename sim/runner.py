"""The run loop: build a scenario from a :class:`ScenarioConfig`, step it to the end, feed every frame
to the recorder and to the simulator's own in-memory log, and write a JSON summary — on a normal end,
on a scenario exception and on Ctrl-C alike.

Example:
    >>> from sim.runner import Runner
    >>> from sim.scenarios import ScenarioConfig
    >>> result = Runner(ScenarioConfig("reduced", energy=14.0, duration=5.0),   # doctest: +SKIP
    ...                 record="logs/reduced.rrd", json_path="logs/reduced.json").run()
    >>> result.summary["real_time_factor"]                                     # doctest: +SKIP

The JSON summary holds the scenario's own :meth:`~sim.scenarios.base.Scenario.summary` plus
``scenario``, ``config``, ``ticks``, ``sim_time_s``, ``wall_time_s``, ``setup_time_s``,
``real_time_factor`` (simulated / wall-clock time of the loop), ``recording``, ``interrupted`` and, after
a failure, ``error``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim.outputs import ChannelLog, SimLog, write_json
from sim.provenance import provenance
from sim.recording import Recorder, check_writable
from sim.scenarios import Scenario, ScenarioConfig, create, get_scenario
from wbc_modes.errors import EnergyOutOfRangeError, ParameterError, SimulationError, WbcModesError
from wbc_modes.gaits import DEFAULT_ENERGY_RANGE

__all__ = [
    "ENERGY_RANGE",
    "ChannelLog",
    "RunResult",
    "Runner",
    "SimLog",
    "build_planner",
    "resolve_config",
    "run_scenario",
    "scenario_class",
    "validate_config",
    "write_json",
]

#: Energy range of the swing eigenmanifold studied in the paper (§VI-C) [J]; a scenario class can
#: override it with an ``energy_range`` attribute (``None``: no check).
ENERGY_RANGE: tuple[float, float] = DEFAULT_ENERGY_RANGE

#: Runs expected to last longer than this [s wall-clock] show a progress bar on a TTY.
PROGRESS_DELAY_S = 2.0


# --------------------------------------------------------------------------------------- config checks
def _finite(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    return v


def scenario_class(name: str) -> type[Scenario]:
    """The registered scenario class; a registered but unimportable one is a :class:`SimulationError`.

    Raises:
        ParameterError: ``name`` is not registered.
        SimulationError: Its module cannot be imported (not written yet, or a missing dependency).
    """
    try:
        return get_scenario(name)
    except WbcModesError:
        raise
    except (ImportError, AttributeError) as exc:
        raise SimulationError(
            f"scenario {name!r} is registered but not available: {type(exc).__name__}: {exc}"
        ) from None


def validate_config(config: ScenarioConfig) -> None:
    """Check the scenario-independent fields of a config (cheap; no scenario is built).

    Raises:
        ParameterError: Unknown scenario, non-finite or non-positive duration / speed, non-finite
            energy, both energy and speed given, direction not ±1.
        EnergyOutOfRangeError: Energy outside the scenario's energy range.
    """
    if not isinstance(config.scenario, str) or not config.scenario:
        raise ParameterError(f"scenario must be a non-empty name, got {config.scenario!r}")
    duration = _finite("duration", config.duration)
    if duration <= 0.0:
        raise ParameterError(f"duration must be > 0 s, got {config.duration!r}")
    if config.direction not in (1, -1):
        raise ParameterError(f"direction must be +1 (forward) or -1 (backward), got {config.direction!r}")
    if config.energy is not None and config.speed is not None:
        raise ParameterError(
            f"give an energy or a speed, not both (energy={config.energy!r} J, speed={config.speed!r} m/s)"
        )
    if config.speed is not None:
        v = _finite("speed", config.speed)
        if v <= 0.0:
            raise ParameterError(f"speed must be > 0 m/s (the direction sets the sign), got {config.speed!r}")
    energy = _finite("energy", config.energy) if config.energy is not None else None
    cls = scenario_class(config.scenario)
    if energy is not None:
        hook = getattr(cls, "energy_range_for", None)  # robot-dependent ranges (the full-robot scenarios)
        rng = hook(config) if callable(hook) else getattr(cls, "energy_range", ENERGY_RANGE)
        if rng is not None and not (rng[0] <= energy <= rng[1]):
            raise EnergyOutOfRangeError(
                f"energy {energy:g} J is outside the range of scenario {config.scenario!r}: "
                f"expected {rng[0]:g} <= E <= {rng[1]:g} J"
            )
    if not isinstance(config.seed, (int, np.integer)):
        raise ParameterError(f"seed must be an integer, got {config.seed!r}")


def build_planner(mu: float = 1.0, energy_range: tuple[float, float] = ENERGY_RANGE) -> Any:
    """The trot planner of the paper's reduced model (Table I) from its gait library.

    Args:
        mu: Friction coefficient used for the GRF feasibility of the touch-down states (eq. 15).
        energy_range: Energies the eigenmanifold covers [J].

    Returns:
        A :class:`wbc_modes.planning.GaitPlanner` (the one :func:`wbc_modes.gaits.paper_library` holds).
    """
    from wbc_modes.gaits import paper_library

    return paper_library(float(mu), (float(energy_range[0]), float(energy_range[1]))).planner("trot")


def resolve_config(
    config: ScenarioConfig, planner_factory: Callable[..., Any] | None = None
) -> ScenarioConfig:
    """Validate a config and turn a requested speed into an energy (planner's inverse map).

    A scenario class may provide ``energy_for_speed(config, speed) -> float`` itself; otherwise the
    reduced-model planner (:func:`build_planner`, with the class's ``planner_mu``, default 1.0) is used.

    Args:
        config: What the user asked for.
        planner_factory: Replaces :func:`build_planner` (tests).

    Returns:
        A copy of ``config`` with ``energy`` set when a speed was given (``speed`` kept for the record).

    Raises:
        ParameterError: See :func:`validate_config`; also an unreachable speed.
    """
    validate_config(config)
    if config.speed is None:
        return config
    cls = scenario_class(config.scenario)
    speed = float(config.speed)
    hook = getattr(cls, "energy_for_speed", None)
    if callable(hook):
        energy = float(hook(config, speed))
    else:
        rng = getattr(cls, "energy_range", ENERGY_RANGE) or ENERGY_RANGE
        factory = planner_factory or build_planner
        planner = factory(mu=getattr(cls, "planner_mu", 1.0), energy_range=tuple(rng))
        energy = float(planner.energy_for_speed(speed))
    if not math.isfinite(energy):
        raise ParameterError(
            f"speed {speed:g} m/s maps to no finite energy; expected a speed the gait reaches"
        )
    try:
        validate_config(dataclasses.replace(config, energy=energy, speed=None))
    except EnergyOutOfRangeError as exc:
        raise EnergyOutOfRangeError(f"speed {speed:g} m/s needs {exc}") from None
    return dataclasses.replace(config, energy=energy, speed=None,
                               options={"requested_speed": speed, **config.options})


# ---------------------------------------------------------------------------------------------- runner
def _noop() -> None:
    return None


@dataclass
class RunResult:
    """Outcome of :meth:`Runner.run`.

    Attributes:
        summary: The JSON summary (also written to ``json_path`` if given).
        log: The simulator's own log (``None`` if ``keep_log=False``).
        recording: Path of the ``.rrd`` file, if recorded.
        json_path: Path of the JSON summary, if written.
    """

    summary: dict[str, Any]
    log: SimLog | None
    recording: Path | None
    json_path: Path | None


class _Progress:
    """tqdm over simulated time, updated every ~100 frames."""

    def __init__(self, total: float, enabled: bool | None, label: str) -> None:
        self.bar = None
        if enabled is False:
            return
        if enabled is None and not (hasattr(sys.stderr, "isatty") and sys.stderr.isatty()):
            return
        try:
            from tqdm import tqdm
        except ImportError:  # pragma: no cover
            return
        self.bar = tqdm(
            total=round(total, 3),
            unit="sim-s",
            desc=label,
            leave=False,
            delay=0.0 if enabled else PROGRESS_DELAY_S,
            file=sys.stderr,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} sim-s "
            "[{elapsed}<{remaining}, {rate_fmt}]",
        )
        self.shown = 0.0

    def update(self, t: float) -> None:
        if self.bar is not None:
            t = min(t, self.bar.total)
            self.bar.update(t - self.shown)
            self.shown = t

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class Runner:
    """Run one scenario to its end, recording and summarising it whatever happens.

    Args:
        scenario: A :class:`ScenarioConfig` (validated, speed turned into an energy, then built with the
            registry) or an already built :class:`Scenario`.
        record: ``.rrd`` path to record to (``None``: no recording).
        json_path: Where to write the JSON summary (``None``: not written).
        progress: ``True`` always show a progress bar, ``False`` never, ``None`` only on a TTY for runs
            lasting more than a couple of seconds.
        keep_log: Keep the simulator's own in-memory log of every channel.
        flush_every: Rows per channel buffered by the recorder before they are sent.
        recorder_options: Extra keyword arguments for :class:`~sim.recording.Recorder`.

    Raises:
        ParameterError: Bad config (before anything runs).
        OSError: ``record`` or ``json_path`` cannot be written (before anything runs).
    """

    def __init__(
        self,
        scenario: ScenarioConfig | Scenario,
        *,
        record: str | os.PathLike[str] | None = None,
        json_path: str | os.PathLike[str] | None = None,
        progress: bool | None = None,
        keep_log: bool = True,
        flush_every: int = 4096,
        recorder_options: Mapping[str, Any] | None = None,
    ) -> None:
        if isinstance(scenario, Scenario):
            self.config = scenario.config
            self._scenario: Scenario | None = scenario
        elif isinstance(scenario, ScenarioConfig):
            self.config = resolve_config(scenario)
            self._scenario = None
        else:
            raise ParameterError(
                f"scenario must be a ScenarioConfig or a Scenario, got {type(scenario).__name__}"
            )
        self.record = check_writable(record) if record is not None else None
        self.json_path = check_writable(json_path) if json_path is not None else None
        self.progress = progress
        self.keep_log = keep_log
        self.flush_every = flush_every
        self.recorder_options = dict(recorder_options or {})
        self.log: SimLog | None = None
        self.summary: dict[str, Any] = {}
        self.scenario: Scenario | None = self._scenario

    def _build(self) -> Scenario:
        if self._scenario is not None:
            return self._scenario
        cls = scenario_class(self.config.scenario)
        try:
            return create(cls, self.config)
        except WbcModesError:
            raise
        except Exception as exc:
            raise SimulationError(
                f"scenario {self.config.scenario!r} could not be set up: {type(exc).__name__}: {exc}"
            ) from exc

    def run(self) -> RunResult:
        """Step the scenario until it is over; always flush the recording and write the summary.

        Returns:
            The :class:`RunResult`.

        Raises:
            WbcModesError: The scenario raised (a non-library exception is wrapped in
                :class:`~wbc_modes.errors.SimulationError`); the summary holds ``"error"``.
            KeyboardInterrupt: Ctrl-C (or SIGTERM); the summary holds ``"interrupted": true``.
        """
        t_setup = time.perf_counter()
        scenario: Scenario | None = None
        recorder: Recorder | None = None
        progress: _Progress | None = None
        restore: Callable[[], object] = _noop
        ticks = 0
        error: BaseException | None = None
        interrupted = False
        setup_time = 0.0
        t0 = time.perf_counter()
        try:
            scenario = self._build()
            self.scenario = scenario
            channels = scenario.channels()
            log = SimLog(channels) if self.keep_log else None
            self.log = log
            if self.record is not None:
                opts = dict(self.recorder_options)
                opts.setdefault("urdf", scenario.scene_urdf())
                opts.setdefault("recording_name", f"{scenario.name or self.config.scenario}")
                opts.setdefault("properties", {"config": dataclasses.asdict(self.config)})
                recorder = Recorder(self.record, channels, flush_every=self.flush_every, **opts)
            restore = self._install_sigterm()
            progress = _Progress(
                float(self.config.duration), self.progress, scenario.name or self.config.scenario
            )
            rec_append = recorder.append if recorder is not None else None
            log_append = log.append if log is not None else None
            framed = log_append is not None or rec_append is not None
            setup_time = time.perf_counter() - t_setup
            t0 = time.perf_counter()
            more = True
            t_last = -math.inf
            while more:
                more = scenario.step()
                t = scenario.time
                if not more and t <= t_last:
                    break  # the run ended without advancing (e.g. a fall detected before the tick): no new frame
                t_last = t
                if framed:  # the frame is built only for a log or a recording that takes it
                    frame = scenario.frame()
                    if log_append is not None:
                        log_append(ticks, t, frame)
                    if rec_append is not None:
                        rec_append(ticks, t, frame)
                ticks += 1
                if ticks % 100 == 0:
                    progress.update(t)
        except KeyboardInterrupt as exc:
            interrupted = True
            error = exc
        except BaseException as exc:  # noqa: BLE001 - recorded, then re-raised below
            error = exc
        finally:
            wall = time.perf_counter() - t0
            ignore_sigint = self._ignore_sigint()  # a second Ctrl-C must not cut the flush short
            if progress is not None:
                progress.close()
            restore()
            close_error = None
            if recorder is not None:
                try:
                    recorder.close()
                except Exception as exc:  # noqa: BLE001
                    close_error = exc
            self.summary = self._summary(scenario, ticks, wall, setup_time, interrupted, error)
            if close_error is not None:
                self.summary["recording_error"] = f"{type(close_error).__name__}: {close_error}"
            try:
                if self.json_path is not None:
                    write_json(self.json_path, self.summary)
            finally:
                ignore_sigint()

        if error is not None:
            if interrupted:
                raise error
            if isinstance(error, WbcModesError):
                raise error
            if not isinstance(error, Exception):
                raise error
            raise SimulationError(self.summary["error"]) from error
        return RunResult(self.summary, log, self.record, self.json_path)

    def _summary(
        self,
        scenario: Scenario | None,
        ticks: int,
        wall: float,
        setup: float,
        interrupted: bool,
        error: BaseException | None,
    ) -> dict[str, Any]:
        own: dict[str, Any] = {}
        sim_time = 0.0
        if scenario is not None:
            try:
                own = dict(scenario.summary())
            except Exception as exc:  # noqa: BLE001
                own = {"summary_error": f"{type(exc).__name__}: {exc}"}
            try:
                sim_time = float(scenario.time)
            except Exception:  # noqa: BLE001
                sim_time = float("nan")
        out: dict[str, Any] = dict(own)
        out.update(
            scenario=self.config.scenario,
            config=dataclasses.asdict(self.config),
            ticks=ticks,
            sim_time_s=sim_time,
            wall_time_s=wall,
            setup_time_s=setup,
            real_time_factor=(sim_time / wall) if ticks and wall > 0 and math.isfinite(sim_time) else None,
            recording=str(self.record) if self.record is not None else None,
            interrupted=interrupted,
            provenance=provenance(),
        )
        if error is not None and not interrupted:
            msg = str(error).replace("\n", " ").strip()
            if isinstance(error, WbcModesError):
                out["error"] = msg
            else:
                out["error"] = (
                    f"scenario {self.config.scenario!r} raised {type(error).__name__} at "
                    f"t = {sim_time:.4g} s (tick {ticks}): {msg}"
                )
            out["error_type"] = type(error).__name__
        return out

    @staticmethod
    def _ignore_sigint() -> Callable[[], object]:
        """Ignore SIGINT until the returned function is called (main thread only)."""
        if threading.current_thread() is not threading.main_thread():
            return lambda: None
        try:
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        except (ValueError, OSError):  # pragma: no cover
            return lambda: None
        return lambda: signal.signal(signal.SIGINT, previous)

    @staticmethod
    def _install_sigterm() -> Callable[[], object]:
        """SIGTERM -> KeyboardInterrupt during the run (main thread only), so ``finally`` runs."""
        if threading.current_thread() is not threading.main_thread():
            return lambda: None
        try:
            previous = signal.getsignal(signal.SIGTERM)
        except (ValueError, AttributeError):  # pragma: no cover
            return lambda: None
        if previous not in (signal.SIG_DFL, None):
            return lambda: None

        def _handler(signum: int, frame: Any) -> None:
            raise KeyboardInterrupt(f"signal {signum}")

        signal.signal(signal.SIGTERM, _handler)
        return lambda: signal.signal(signal.SIGTERM, previous)


def run_scenario(config: ScenarioConfig, **kwargs: Any) -> RunResult:
    """Shortcut for ``Runner(config, **kwargs).run()``."""
    return Runner(config, **kwargs).run()
