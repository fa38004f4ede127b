"""The ``commands`` scenario: a timeline of locomotion commands on the full robot in PyBullet (issue 33).

The robot starts standing (:meth:`~wbc_modes.control.command.LocomotionController.standing_configuration`, at
rest) and a :class:`~wbc_modes.control.command.LocomotionController` carries out the commands of a timeline, each
issued at the first tick with t ≥ its ``t``::

    wbc-modes run commands --timeline docs/timelines/short.toml        # or python -m sim.cli run commands ...

A timeline is a TOML file of ``[[command]]`` tables (or, from Python, ``options={"timeline": [{...}, ...]}``)::

    duration = 12.0             # optional [s]; default: the last command's t + DEFAULT_SETTLE (4 s)
    description = "..."         # optional
    [[command]]
    t = 0.0                     # [s], required, strictly increasing
    stand = true
    [[command]]
    t = 1.0
    gait = "trot"               # default: the previous move's gait (trot at first)
    speed = 0.8                 # [m/s]; default: the previous move's (a gait switch keeps it where the gait runs it)
    direction = 1               # ±1; default: the previous command's (at first ScenarioConfig.direction)
    [[command]]
    t = 8.0
    stop = true                 # or stand = true (the same: come to rest on four feet), or speed = 0

The file is checked when the scenario is built (:class:`TimelineError`, naming the entry and the bad value): an
unknown key (with the allowed ones), a missing or non-increasing ``t``, ``stop`` together with a speed, a gait or
a direction, a speed outside the gait's :meth:`~wbc_modes.control.command.LocomotionController.speed_range`.
The run lasts ``ScenarioConfig.duration``; ``wbc-modes run commands`` without ``--duration`` takes the timeline's
:attr:`Timeline.default_duration` (from Python: :func:`commands_config`).

Everything else is the other full-robot scenarios' (:class:`~sim.scenarios.robot.RobotScenario`, whose world,
plant, fall check, per-tick log, channels and frame this one shares): the robot by name or path
(``ScenarioConfig.robot``), the options :class:`~sim.scenarios.options.RobotOptions` that apply to a robot
starting from standing (``springs``, ``controller`` — applied to both gaits' presets —, ``preset``,
``qp_save_dir``, ``disturbances``: a push at a time works as in a trot, ``t`` being the run's time).

Summary (:meth:`CommandsScenario.summary`): ``segments``, one per command — ``t_start``, ``t_end`` (the next
command's t, or the run's end), ``issued``, ``command`` (the keys given), ``gait``, ``direction``,
``commanded_speed`` (0 for a stop / stand), ``achieved_speed`` (mean of direction·ẋ over the segment's last
:data:`ACHIEVED_WINDOW` s, or the whole segment if shorter: ``achieved_window_s`` says which),
``settle_time_s`` (from ``t_start`` until the speed averaged over the trailing :data:`SETTLE_WINDOW` s stays
within :data:`SETTLE_TOLERANCE` of the command to the segment's end; for a stop until |ẋ| < :data:`STOP_SPEED`
with four feet loaded; ``None`` if never), ``max_abs_pitch_deg``, ``energy_rms_error_rel`` (RMS of
(E − E^d)/E^d over the segment's ticks where a gait runs; ``None`` if none), ``fell``, ``states`` (the controller
states visited, in order), ``gaits`` (the gaits that ran); and ``final_state``, ``fell``, ``fall_reason``,
``duration``, ``sim_time``, ``strides``, ``max_abs_pitch_deg``, ``wall_time_s`` and the plant's (disturbance,
pushes applied, recovery times).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, ClassVar, Literal, NamedTuple

import numpy as np
import tomllib

from wbc_modes.errors import ParameterError
from wbc_modes.overrides import unknown_key

from ..metrics import TickLog
from .base import ChannelSpec, Frame, Scenario, ScenarioConfig
from .options import RobotOptions
from .robot import PLANNER_MU, RobotScenario, tick_columns, tick_row

__all__ = [
    "ACHIEVED_WINDOW",
    "COMMAND_KEYS",
    "DEFAULT_SETTLE",
    "SETTLE_TOLERANCE",
    "SETTLE_WINDOW",
    "STAGES",
    "STOP_SPEED",
    "CommandsScenario",
    "Timeline",
    "TimelineCommand",
    "TimelineError",
    "commands_config",
    "standing_start",
]

#: The keys of a ``[[command]]`` entry.
COMMAND_KEYS = ("t", "speed", "gait", "direction", "stop", "stand")
#: The top-level keys of a timeline file.
FILE_KEYS = ("command", "duration", "description")
#: The run's default length after the last command [s]: a stop from the fastest gait has come to rest by then
#: (measured: ≈ 0.4–0.6 s from 1 m/s), and a start has reached its speed loop's target (≈ 2–3 s).
DEFAULT_SETTLE = 4.0  # [s]
#: The achieved speed is the mean over the segment's last this many seconds (the whole segment if shorter) [s].
ACHIEVED_WINDOW = 2.0  # [s]
#: The settle time's speed is averaged over this trailing window: about a stride (trot ≈ 0.3–0.4 s) [s].
SETTLE_WINDOW = 0.5  # [s]
#: Settled: the averaged speed within this fraction of the commanded one.
SETTLE_TOLERANCE = 0.10
#: Stopped: |ẋ| below this [m/s] with the four feet loaded (the posture's ``settle_speed``).
STOP_SPEED = 0.02  # [m/s]

#: The stage (``LocomotionController.stage``), state and gait columns of the per-tick log hold these indices.
STAGES = ("stand", "hop", "catch", "gait")
_GAIT_CODES = ("", "trot", "pronk")  # 0: no gait runs


class TimelineError(ParameterError):
    """A timeline that cannot be run: bad file, bad entry (named, with its index, time and value)."""


class TimelineCommand(NamedTuple):
    """One command of a :class:`Timeline`, with the defaults it inherits resolved.

    Attributes:
        index: Its place in the timeline (0-based; errors and summaries name it ``#index+1``).
        t: When it is issued [s].
        kind: ``"move"`` or ``"stand"`` (``stop = true``, ``stand = true`` or ``speed = 0``).
        gait: The gait of a move (``None`` for a stand).
        speed: The speed of a move [m/s] (``None``: the controller's default for the gait; 0 for a stand).
        direction: +1 or -1 (a stand keeps the previous command's).
        given: The entry's keys as written, without ``t``.
    """

    index: int
    t: float
    kind: Literal["move", "stand"]
    gait: str | None
    speed: float | None
    direction: int
    given: dict[str, Any]


def _is_real(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))


@dataclass(frozen=True)
class Timeline:
    """A checked timeline of commands (see the module docstring for the format).

    Attributes:
        commands: The commands, in time order.
        source: Where it came from (the file's path, or ``"<timeline>"``).
        duration: The file's own ``duration`` [s] (``None``: not given).
        description: The file's ``description``.
    """

    commands: tuple[TimelineCommand, ...]
    source: str = "<timeline>"
    duration: float | None = None  # [s]
    description: str = ""

    @property
    def end(self) -> float:
        """The last command's time [s]."""
        return self.commands[-1].t

    @property
    def default_duration(self) -> float:
        """The file's ``duration``, else the last command's t + :data:`DEFAULT_SETTLE` [s]."""
        return self.duration if self.duration is not None else self.end + DEFAULT_SETTLE

    # ------------------------------------------------------------------ reading
    @classmethod
    def load(cls, path: str | os.PathLike[str], direction: int = 1) -> Timeline:
        """Read and check a TOML timeline file (``direction``: the first command's default).

        Raises:
            TimelineError: no such file, not TOML, or a bad entry.
        """
        p = Path(path)
        try:
            text = p.read_bytes()
        except OSError as exc:
            raise TimelineError(f"cannot read the timeline {str(p)!r}: {exc.strerror or exc}") from None
        try:
            data = tomllib.loads(text.decode("utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise TimelineError(f"{p}: not a valid TOML timeline: {exc}") from None
        return cls.parse(data, str(p), direction)

    @classmethod
    def from_option(cls, value: Any, direction: int = 1) -> Timeline:
        """The timeline of the ``timeline`` option: a file path, a list of commands or a parsed file's dict."""
        if isinstance(value, Timeline):
            return value
        if isinstance(value, (str, os.PathLike)):
            return cls.load(value, direction)
        return cls.parse(value, "<timeline>", direction)

    @classmethod
    def parse(cls, data: Mapping[str, Any] | Sequence[Mapping[str, Any]], source: str = "<timeline>",
              direction: int = 1) -> Timeline:
        """Check a timeline given as a parsed file (``{"command": [...], ...}``) or as its list of commands.

        Args:
            data: The timeline.
            source: Its name in the errors.
            direction: The default direction of the first command (+1 or -1).

        Raises:
            TimelineError: The first problem found, naming the entry (``[[command]] #i (t = … s)``) and value.
        """
        from wbc_modes.control.controller import GAITS

        duration: float | None = None
        description = ""
        if isinstance(data, Mapping):
            for key in data:
                if key not in FILE_KEYS:
                    raise TimelineError(f"{source}: {unknown_key('top-level key', str(key), FILE_KEYS)}")
            if "command" not in data:
                raise TimelineError(f"{source}: no [[command]] entries (the timeline's commands)")
            entries = data["command"]
            if "duration" in data:
                duration = data["duration"]
                if not _is_real(duration) or duration <= 0:
                    raise TimelineError(f"{source}: duration must be a finite number > 0 [s], got {duration!r}")
                duration = float(duration)
            description = data.get("description", "")
            if not isinstance(description, str):
                raise TimelineError(f"{source}: description must be a string, got {description!r}")
        else:
            entries = data
        if isinstance(entries, (str, bytes)) or not isinstance(entries, Sequence) or not entries:
            raise TimelineError(f"{source}: the commands must be a non-empty list of [[command]] tables, "
                                f"got {entries!r}")
        if isinstance(direction, bool) or direction not in (1, -1):
            raise TimelineError(f"{source}: the default direction must be +1 or -1, got {direction!r}")
        commands: list[TimelineCommand] = []
        last_t = -math.inf
        gait: str | None = None  # the previous move's
        speed: float | None = None
        d = int(direction)
        for i, e in enumerate(entries):
            where = f"{source}: [[command]] #{i + 1}"
            if not isinstance(e, Mapping):
                raise TimelineError(f"{where}: must be a table of {list(COMMAND_KEYS)}, got {e!r}")
            if "t" not in e:
                raise TimelineError(f"{where}: t (its time [s]) is required; got the keys {sorted(e)}")
            t = e["t"]
            if not _is_real(t) or t < 0:
                raise TimelineError(f"{where}: t must be a finite number >= 0 [s], got {t!r}")
            t = float(t)
            where = f"{where} (t = {t:g} s)"
            for key in e:
                if key not in COMMAND_KEYS:
                    raise TimelineError(f"{where}: {unknown_key('key', str(key), COMMAND_KEYS)}")
            if t <= last_t:
                raise TimelineError(f"{where}: t must increase, got t = {t:g} s after t = {last_t:g} s")
            last_t = t
            given = {k: e[k] for k in COMMAND_KEYS if k in e and k != "t"}
            if not given:
                raise TimelineError(f"{where}: says nothing; give speed, gait, direction, stop or stand")
            for flag in ("stop", "stand"):
                if flag in e and e[flag] is not True:
                    raise TimelineError(f"{where}: {flag} must be true (leave it out otherwise), got {e[flag]!r}")
            if "stop" in e and "stand" in e:
                raise TimelineError(f"{where}: give stop or stand, not both (they are the same command)")
            if "speed" in e:
                v = e["speed"]
                if not _is_real(v) or v < 0:
                    raise TimelineError(f"{where}: speed must be a finite number >= 0 [m/s] (the direction is its "
                                        f"own key), got {v!r}")
            if "gait" in e and e["gait"] not in GAITS:
                raise TimelineError(f"{where}: unknown gait {e['gait']!r}; expected one of {list(GAITS)}")
            if "direction" in e:
                dv = e["direction"]
                if isinstance(dv, bool) or dv not in (1, -1):
                    raise TimelineError(f"{where}: direction must be +1 or -1, got {dv!r}")
            flag = "stop" if "stop" in e else "stand" if "stand" in e else None
            if flag is not None:
                others = [f"{k} = {e[k]!r}" for k in ("speed", "gait", "direction") if k in e]
                if others:
                    raise TimelineError(f"{where}: {flag} takes no {', '.join(others)} (a {flag} comes to rest on "
                                        "four feet; give the next move its own entry)")
            if flag is not None or ("speed" in e and float(e["speed"]) == 0.0):
                if flag is None and ("gait" in e or "direction" in e):
                    raise TimelineError(f"{where}: speed = 0 is a stop and takes no gait or direction")
                commands.append(TimelineCommand(i, t, "stand", None, 0.0, d, given))
                continue
            g = str(e.get("gait", gait or "trot"))
            d = int(e.get("direction", d))
            s = float(e["speed"]) if "speed" in e else (speed if g == gait else None)
            commands.append(TimelineCommand(i, t, "move", g, s, d, given))
            gait, speed = g, s
        return cls(tuple(commands), source, duration, description)

    def check_speeds(self, speed_range: Callable[[str], tuple[float, float]]) -> None:
        """Every given speed within its gait's range (``speed_range(gait) -> (v_min, v_max)`` [m/s]).

        Raises:
            TimelineError: the first speed outside, named with its entry and the range.
        """
        for c in self.commands:
            if c.kind != "move" or c.speed is None:
                continue
            assert c.gait is not None
            v0, v1 = speed_range(c.gait)
            if not v0 <= c.speed <= v1:
                raise TimelineError(
                    f"{self.source}: [[command]] #{c.index + 1} (t = {c.t:g} s): speed {c.speed:g} m/s is outside "
                    f"the {c.gait}'s range [{v0:.3f}, {v1:.3f}] m/s of this robot (speed = 0 or stop = true stops; "
                    f"no gait runs between 0 and {v0:.3f} m/s)")


def commands_config(timeline: Any, *, duration: float | None = None, **kwargs: Any) -> ScenarioConfig:
    """The :class:`ScenarioConfig` of a ``commands`` run of ``timeline`` (a file, a list of commands or a
    :class:`Timeline`); ``duration`` [s] defaults to the timeline's :attr:`Timeline.default_duration`.

    Other keyword arguments go to the config (``robot``, ``seed``, ``direction``, ``options``).
    """
    options = dict(kwargs.pop("options", {}) or {})
    tl = timeline if isinstance(timeline, Timeline) else Timeline.from_option(timeline, kwargs.get("direction", 1))
    options["timeline"] = os.fspath(timeline) if isinstance(timeline, (str, os.PathLike)) else _as_list(tl)
    return ScenarioConfig("commands", duration=float(duration if duration is not None else tl.default_duration),
                          options=options, **kwargs)


def _as_list(tl: Timeline) -> list[dict[str, Any]]:
    return [{"t": c.t, **c.given} for c in tl.commands]


def _command_label(kind: str, gait: str | None, speed: float, direction: int) -> str:
    """``"trot 0.80 m/s +x"``, or ``"stand"`` (the scenario says ``"stop"`` for a ``stop`` or ``speed = 0``)."""
    if kind != "move":
        return "stand"
    return f"{gait} {speed:.2f} m/s {'+x' if direction > 0 else '-x'}"


def _first_unique(values: Sequence[str]) -> list[str]:
    """The distinct values, in the order they first appear."""
    return list(dict.fromkeys(values))


def standing_start(gait_scenario: type[RobotScenario], config: ScenarioConfig) -> CommandsScenario:
    """A gait scenario's run with ``start="stand"``: a ``commands`` run of one command — standing, then the gait
    at the speed of the config's energy (or its speed) from t = 0 (the start's hop after the posture's settle
    time), with the same options.

    Raises:
        ParameterError: An option that has no commanded form (an energy switch, a start energy or ramp, the
            rigid baseline).
    """
    o = dict(config.options or {})
    for key in ("energy_switch", "start_energy", "ramp_per_stride", "baseline"):
        if o.get(key) not in (None, False):
            raise ParameterError(f"option {key} does not apply to start=stand (a commanded start from standing)")
    o.pop("start", None)
    for key in ("baseline", "requested_speed"):
        o.pop(key, None)
    if config.speed is not None:
        speed = float(config.speed)
    else:
        from wbc_modes.gaits import library_for

        energy = float(config.energy if config.energy is not None else gait_scenario.default_energy_for(config))
        speed = float(library_for(config.robot, PLANNER_MU)[gait_scenario.gait].planner.touchdown(energy).speed)
    o["timeline"] = [{"t": 0.0, "gait": gait_scenario.gait, "speed": speed, "direction": int(config.direction)}]
    return CommandsScenario(replace(config, scenario="commands", energy=None, speed=None, options=o))


class CommandsScenario(RobotScenario):
    """A timeline of locomotion commands on the full robot (see the module docstring).

    It shares :class:`RobotScenario`'s world, disturbed plant, fall check, per-tick log columns, channels and
    frame, but runs a :class:`~wbc_modes.control.command.LocomotionController` (one whole-body controller per gait
    and direction, and the standing posture) instead of one whole-body controller: it builds its own state
    (``desc``, ``robot``, ``plant``, ``world``, ``log``, ``_k``, ``_t``, ``_last_out``, ``_last_q``, the fall
    flags — what the shared methods read) rather than calling ``RobotScenario.__init__``.
    """

    name: ClassVar[str] = "commands"
    gait: ClassVar[str] = "trot"

    @classmethod
    def energy_for_speed(cls, config: ScenarioConfig, speed: float) -> float:
        """Refused: the timeline gives the speeds."""
        raise ParameterError("scenario 'commands' takes its speeds from the timeline, not --speed / --energy")

    def __init__(self, config: ScenarioConfig) -> None:
        Scenario.__init__(self, config)
        from sim.disturbances import Disturbances
        from sim.plant import DisturbedPlant
        from sim.world import PyBulletWorld
        from wbc_modes.control.command import STATES, LocomotionController
        from wbc_modes.control.controller import GAITS
        from wbc_modes.control.presets import preset
        from wbc_modes.control.settings import with_overrides
        from wbc_modes.gaits import gait_defaults, library_for
        from wbc_modes.robot import description as robots
        from wbc_modes.robot.model import RobotModel
        from wbc_modes.robot.springs import JointSprings

        if config.energy is not None or config.speed is not None:
            raise ParameterError("scenario 'commands' takes its speeds from the timeline, not an energy or a speed "
                                 f"(got energy={config.energy!r}, speed={config.speed!r})")
        o = RobotOptions.from_mapping(config.options, self.name)
        defaults = RobotOptions()
        for key in ("baseline", "energy_switch", "start", "start_energy", "ramp_per_stride", "requested_speed"):
            if getattr(o, key) != getattr(defaults, key):
                raise ParameterError(f"option {key} does not apply to scenario 'commands' (the robot starts standing "
                                     "and the timeline gives its speeds)")
        if o.timeline is None:
            raise TimelineError("scenario 'commands' needs a timeline: --timeline FILE.toml, or "
                                "options={'timeline': FILE or [{'t': ..., ...}, ...]}")
        self.options = o
        self.timeline = Timeline.from_option(o.timeline, int(config.direction))
        self.duration = float(config.duration)
        self.desc = robots.load(config.robot)
        self.robot = RobotModel(self.desc)
        self.gait_defaults = gait_defaults(self.robot)
        self.with_springs = o.springs
        self.preset = o.preset
        self.disturbances = Disturbances.from_options(o.disturbances)
        self.springs = JointSprings(self.desc, mode="exact") if self.with_springs else None
        self.plant = DisturbedPlant(self.disturbances, self.desc, int(config.seed))  # the simulator's side only
        self.world = PyBulletWorld(self.desc, dt=1e-3, **self.plant.world_kwargs(self.springs))
        self.plant.attach(self.world)
        over = dict(o.controller)
        if o.qp_save_dir is not None:  # one folder per run (created on the first failure only)
            run_dir = f"{self.name}_{time.strftime('%Y%m%d-%H%M%S')}_{os.getpid()}_{id(self) % 10000:04d}"
            over.setdefault("qp_save_dir", str(Path(o.qp_save_dir) / run_dir))
        else:
            over.setdefault("qp_save_dir", None)
        over.setdefault("joint_friction", self.plant.nominal_joint_friction())
        settings = {g: with_overrides(preset(g, self.preset, self.robot), over) for g in GAITS}
        emulate = None if self.with_springs else JointSprings(self.desc, mode="exact")
        #: The commanded robot: one whole-body controller per gait and direction, and the standing posture.
        self.loco = LocomotionController(self.robot, self.springs, settings, library_for(self.robot, PLANNER_MU),
                                         emulate_springs=emulate)
        self.timeline.check_speeds(self.loco.speed_range)
        self._states = tuple(STATES)
        self._posture_ctrl = self.loco.controller("pronk", 1)  # what the posture's ticks run on
        self.world.reset(self.loco.standing_configuration(), np.zeros(self.robot.nv))
        self.dt = self.world.dt
        self.n_total = round(self.duration / self.dt)
        n = self.n_total + 1
        cols = tick_columns(self.robot.nv, len(self.desc.joint_names), len(self.desc.leg_names))
        cols.update({
            "state": ((), np.int8),  # index into STATES
            "stage": ((), np.int8),  # index into STAGES
            "gait": ((), np.int8),  # 0 none, 1 trot, 2 pronk (the gait running)
            "segment": ((), np.int16),  # the timeline command in force (-1 before the first)
            "cmd_velocity": ((), np.float64),  # [m/s] the commanded velocity along x, direction · speed
        })
        self.log = TickLog(cols, n, fill={"qp_ok": True, "wrench_delivered": np.nan, "segment": -1})
        self._cum_xdot = np.zeros(n + 1)  # Σ ẋ of the rows so far (the trailing window's mean)
        self._n_window = max(1, round(SETTLE_WINDOW / self.dt))
        self._k = 0
        self._t = 0.0
        self._fell = False
        self._fall_reason = ""
        self._touchdown = False
        self.n_touchdowns = 0
        self.events: list[tuple[float, str, tuple[str, ...]]] = []
        self._next = 0  # the next timeline command to issue
        self._segment = -1
        self._issued: list[tuple[int, float, float, str | None, int]] = []  # (tick, t, speed, gait, direction)
        self._label = ""
        self._cmd_v = 0.0
        self._last_out = None
        self._last_q: np.ndarray | None = None
        self.baseline = None
        self._wall0 = time.perf_counter()
        self._wall = 0.0

    # ------------------------------------------------------------------ the loop
    def _issue(self, t: float) -> None:
        """Give the controller every timeline command due at ``t`` [s] (the first tick with t ≥ its time, to 1 ns)."""
        cmds = self.timeline.commands
        while self._next < len(cmds) and t >= cmds[self._next].t - 1e-9:
            c = cmds[self._next]
            if c.kind == "stand":
                got = self.loco.stop()
            else:
                got = self.loco.command(speed=c.speed, gait=c.gait, direction=c.direction)
            speed = float(got.speed) if got.kind == "move" else 0.0
            self._issued.append((self._k, t, speed, got.gait, c.direction))
            self._segment = self._next
            self._label = ("stop" if got.kind != "move" and "stand" not in c.given else
                           _command_label(got.kind, got.gait, speed, int(got.direction)))
            self._cmd_v = float(got.direction) * speed if got.kind == "move" else 0.0
            self._next += 1

    def step(self) -> bool:
        st = self._read()
        if st is None:
            return False
        self._issue(float(st.t))
        serving = self.loco.active or self._posture_ctrl  # the controller whose output this tick is
        out = self._control(st, self.loco.step)
        if out is None:
            return False
        physics_time = self._actuate(st, out)
        if physics_time is None:
            return False
        self._touchdown = out.event == "touchdown"
        self._log_tick(st, out, physics_time, serving)
        if out.event:
            self.events.append((st.t, out.event, tuple(out.stance_legs) if out.event == "touchdown" else ()))
            if out.event == "touchdown":
                self.n_touchdowns += 1
        return self._advance(st, out)

    def _log_tick(self, st: Any, out: Any, physics_time: float, serving: Any = None) -> None:  # type: ignore[override]
        """This tick's row of :attr:`log` (``serving``: the whole-body controller whose output ``out`` is)."""
        group = 0
        if out.stance_legs:
            groups = serving.groups if serving is not None else ()
            sg = tuple(out.stance_group)
            group = 1 + groups.index(sg) if sg in groups else 1
        loco = self.loco
        gait = loco.gait
        k = self.log.append(
            **tick_row(st, out, physics_time, group, list(self.desc.leg_names).index),
            state=self._states.index(loco.state), stage=STAGES.index(loco.stage),
            gait=_GAIT_CODES.index(gait) if gait in _GAIT_CODES else 0, segment=self._segment,
            cmd_velocity=self._cmd_v,
        )
        self._cum_xdot[k + 1] = self._cum_xdot[k] + float(st.v[0])

    # ------------------------------------------------------------------ recording
    def channels(self) -> dict[str, ChannelSpec]:
        ch = super().channels()
        ch.update({
            "command": ChannelSpec("text", group="command"),
            "command/speed": ChannelSpec("scalar", unit="m/s", group="command"),
            "command/achieved": ChannelSpec("scalar", unit="m/s", group="command"),
            "command/state": ChannelSpec("text", group="command"),
            "command/stage": ChannelSpec("text", group="command"),
        })
        return ch

    def trailing_speed(self, k: int | None = None) -> float:
        """ẋ averaged over the :data:`SETTLE_WINDOW` s up to row ``k`` (default: the last) [m/s]."""
        k = len(self.log) - 1 if k is None else k
        return float(self.trailing_speeds(k, k + 1)[0]) if k >= 0 else 0.0

    def trailing_speeds(self, k0: int = 0, k1: int | None = None) -> np.ndarray:
        """:meth:`trailing_speed` of the rows ``k0 .. k1 - 1`` (default: to the last) [m/s]."""
        k = np.arange(k0, len(self.log) if k1 is None else k1)
        a = np.maximum(0, k + 1 - self._n_window)
        return (self._cum_xdot[k + 1] - self._cum_xdot[a]) / np.maximum(1, k + 1 - a)

    def frame(self) -> Frame:
        f = dict(super().frame())
        if not f:
            return f
        loco = self.loco
        f.update({
            "command/speed": self._cmd_v,
            "command/achieved": self.trailing_speed(),
            "command/state": loco.state,
            "command/stage": loco.stage if loco.gait is None else f"gait {loco.gait}",
        })
        if self._label:
            f["command"] = self._label
        return f


    # ------------------------------------------------------------------ summary
    def summary(self) -> dict[str, Any]:
        """The run so far (the module docstring lists the keys); valid at any time, also after a fall."""
        log, n = self.log, len(self.log)
        t_end_run = float(log["t"][n - 1] + self.dt) if n else 0.0
        states = [self._states[i] for i in log["state"]] if n else []
        out: dict[str, Any] = {
            "scenario": self.name,
            "robot": self.desc.name,
            "timeline": self.timeline.source,
            "description": self.timeline.description,
            "duration": self.duration,
            "sim_time": t_end_run,
            "ticks": int(n),
            "fell": bool(self._fell),
            "fall_reason": self._fall_reason or None,
            "final_state": self.loco.state,
            "final_stage": self.loco.stage,
            "states": _first_unique(states),
            "strides": int(self.n_touchdowns),
            "max_abs_pitch_deg": float(np.degrees(np.max(np.abs(log["q"][:, 2])))) if n else None,
            "wall_time_s": float(self._wall),
            "real_time_factor": float(n * self.dt / self._wall) if self._wall > 0 else None,
            "qp_fallbacks": int(np.count_nonzero(~log["qp_ok"])) if n else 0,
            "segments": [self._segment_summary(i, t_end_run) for i in range(len(self.timeline.commands))],
        }
        out.update(self.plant.summary(log["t"], log["E"], log["E_d"], log["q"][:, 2]))
        return out

    def _segment_summary(self, i: int, t_end_run: float) -> dict[str, Any]:
        cmds = self.timeline.commands
        c = cmds[i]
        seg: dict[str, Any] = {
            "t_start": c.t,
            "t_end": None,
            "issued": i < len(self._issued),
            "command": dict(c.given),
            "gait": c.gait,
            "direction": c.direction,
            "commanded_speed": c.speed if c.kind == "move" else 0.0,
            "achieved_speed": None,
            "achieved_window_s": None,
            "settle_time_s": None,
            "max_abs_pitch_deg": None,
            "energy_rms_error_rel": None,
            "fell": False,
            "states": [],
            "gaits": [],
        }
        if not seg["issued"]:
            return seg
        k0, _t_issued, speed, gait, direction = self._issued[i]
        k1 = self._issued[i + 1][0] if i + 1 < len(self._issued) else len(self.log)
        t_end = cmds[i + 1].t if i + 1 < len(self._issued) else t_end_run
        seg.update(t_end=float(t_end), commanded_speed=speed, gait=gait, direction=direction,
                   fell=bool(self._fell and i + 1 == len(self._issued)))
        if k1 <= k0:
            return seg
        log = self.log
        rows = slice(k0, k1)
        t = log["t"][rows]
        xd = log["xdot_b"][rows, 0]
        u = direction * xd  # forward speed
        window = min(ACHIEVED_WINDOW, float(t_end - c.t))
        last = t >= t_end - window - 1e-9
        seg["achieved_speed"] = float(np.mean(u[last])) if np.any(last) else None
        seg["achieved_window_s"] = window
        if c.kind == "move":
            avg = direction * self.trailing_speeds(k0, k1)
            ok = np.abs(avg - speed) <= SETTLE_TOLERANCE * speed
        else:
            ok = (np.abs(xd) < STOP_SPEED) & np.all(log["stance_feet"][rows], axis=1)
        if ok[-1]:
            bad = np.flatnonzero(~ok)
            j = int(bad[-1]) + 1 if bad.size else 0
            seg["settle_time_s"] = float(t[j] - c.t)
        seg["max_abs_pitch_deg"] = float(np.degrees(np.max(np.abs(log["q"][rows, 2]))))
        running = log["stage"][rows] == STAGES.index("gait")
        if np.any(running):
            E, Ed = log["E"][rows][running], log["E_d"][rows][running]
            seg["energy_rms_error_rel"] = float(np.sqrt(np.mean(((E - Ed) / Ed) ** 2)))
        seg["states"] = _first_unique([self._states[s] for s in log["state"][rows]])
        seg["gaits"] = _first_unique([_GAIT_CODES[g] for g in log["gait"][rows] if g])
        return seg

