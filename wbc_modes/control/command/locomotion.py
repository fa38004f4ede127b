"""Commanded locomotion: stand, start, change speed and gait, reverse and stop, at any tick of one run.

A :class:`LocomotionController` holds one :class:`~wbc_modes.control.controller.WholeBodyController` per gait and
direction (built when first commanded, sharing one gait library and so its plans) and the four-footed
:class:`~wbc_modes.control.command.posture.Posture`, and runs exactly one of them at each tick::

    standing ──command(gait, speed)──► starting: the hop (posture, pumped to the gait's start height) ──lift-off──►
    the gait's controller, begun in flight (the start every gait run has) ──E^d at its target──► moving
    moving ──stop() / another gait or direction──► stopping / switching: E^d ramps down to the gait's lowest energy
    (``stop_ramp_factor`` × the gait's ramp per touch-down) ──the next touch-down──► the catch (posture: the landed feet carry the
    trunk, the others are placed under their hips) ──four feet loaded, |ẋ| < settle_speed──► standing
    (and on, into the commanded gait or direction: a gait switch and a reverse go through standing)

A command takes effect at the next phase event the method allows: a speed at the gait's touch-downs (E^d ramped per
stride, held by the speed loop :mod:`wbc_modes.control.speed`); a stop, a reverse and a gait switch at the
touch-down after the ramp down; a start after ``settle_time`` standing.  A later command replaces a pending one.

Speeds.  Each gait exists between the speeds of its planner's speed map (:meth:`speed_range`: the manifold has no
gait with a flight below ``E*``, and its first orbit above it runs ≈ 0.5 m/s for the paper's robot).  ``speed=0`` is a stop; a speed between 0 and the
gait's least raises :class:`~wbc_modes.errors.CommandError` naming the range — there is no slow walk in the method.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..._validate import positive
from ...errors import CommandError, ParameterError
from ...gaits import GaitLibrary, gait_defaults, library_for
from ..controller import GAITS, WholeBodyController
from ..settings import EnergySchedule
from ..speed import SpeedLoopSettings
from .posture import Posture, PostureSettings

if TYPE_CHECKING:  # pragma: no cover
    from ...robot.model import RobotModel
    from ...robot.springs import JointSprings
    from ..settings import ControllerSettings
    from ..tick import ControlOutput, RobotState

__all__ = ["STATES", "Command", "CommandSettings", "LocomotionController"]

Array = NDArray[np.float64]

#: The states of :attr:`LocomotionController.state`.
STATES = ("standing", "starting", "moving", "switching", "stopping")
State = Literal["standing", "starting", "moving", "switching", "stopping"]


class Command(NamedTuple):
    """One command.

    Attributes:
        kind: ``"move"`` (a gait at a speed and direction) or ``"stand"`` (come to rest on four feet and stay).
        gait: ``"trot"`` or ``"pronk"`` (``None`` for a stand).
        speed: The speed to hold [m/s] (0 for a stand).
        direction: +1 towards +x, -1 towards -x.
        t: When it was given [s] (the controller's last tick).
    """

    kind: Literal["move", "stand"]
    gait: str | None
    speed: float
    direction: int
    t: float


@dataclass(frozen=True)
class CommandSettings:
    """How commands are carried out.

    Attributes:
        stop_ramp_factor: On the way to a stop E^d falls by this multiple of the gait's own ramp per stride at
            every touch-down (the gait's ramp is what a stride follows; a stop may take it faster).
        settle_time: Standing this long [s] before a start (the landing's bounce has died out).
        speed_loop: The speed loop's settings.
        posture: The posture's settings (standing, the hop, the catch).
    """

    stop_ramp_factor: float = 2.0
    settle_time: float = 0.3  # [s]
    speed_loop: SpeedLoopSettings = field(default_factory=SpeedLoopSettings)
    posture: PostureSettings = field(default_factory=PostureSettings)

    def __post_init__(self) -> None:
        positive(self.stop_ramp_factor, "CommandSettings.stop_ramp_factor")
        positive(self.settle_time, "CommandSettings.settle_time")
        if not isinstance(self.speed_loop, SpeedLoopSettings):
            raise ParameterError(f"CommandSettings.speed_loop must be SpeedLoopSettings, got {self.speed_loop!r}")
        if not isinstance(self.posture, PostureSettings):
            raise ParameterError(f"CommandSettings.posture must be PostureSettings, got {self.posture!r}")


def _default_factory(robot: RobotModel, springs: JointSprings | None, gaits: GaitLibrary,
                     settings: Mapping[str, ControllerSettings], emulate_springs: JointSprings | None
                     ) -> Callable[[str, int, float], WholeBodyController]:
    from ..presets import preset

    ramp = EnergySchedule(gait_defaults(robot).ramp_per_stride)  # the description's ramp (as its scenarios')

    def make(gait: str, direction: int, energy: float) -> WholeBodyController:
        s = settings.get(gait) or replace(preset(gait, "default", robot), energy=ramp)
        return WholeBodyController(robot, springs, s, gaits, energy=energy, direction=direction,
                                   emulate_springs=emulate_springs)

    return make


class LocomotionController:
    """A robot that takes commands: :meth:`command`, :meth:`stop`, :meth:`stand`, and :meth:`step` every tick.

    Args:
        robot: Pinocchio model of the robot.
        springs: Its joint springs (``None``: none; pass ``emulate_springs`` for the rigid baseline).
        settings: Controller settings per gait (default: each gait's preset made for the robot, with the
            description's ramp per stride).
        gaits: The gait library (default: :func:`~wbc_modes.gaits.library_for` the robot at the QP cone's μ of the
            settings, the presets' 0.8).
        command_settings: How commands are carried out.
        emulate_springs: The rigid baseline's emulated springs (:class:`WholeBodyController`).
        factory: ``factory(gait, direction, energy)`` builds a gait's controller (default: the settings above);
            the pronk's in +x is built at once (the posture runs on it).

    The robot starts standing (:meth:`standing_configuration` is its pose); without a command it stays so.
    """

    def __init__(
        self,
        robot: RobotModel,
        springs: JointSprings | None,
        settings: Mapping[str, ControllerSettings] | None = None,
        gaits: GaitLibrary | None = None,
        *,
        command_settings: CommandSettings | None = None,
        emulate_springs: JointSprings | None = None,
        factory: Callable[[str, int, float], WholeBodyController] | None = None,
    ) -> None:
        cs = command_settings if command_settings is not None else CommandSettings()
        if not isinstance(cs, CommandSettings):
            raise ParameterError(f"command_settings must be CommandSettings, got {type(cs).__name__}")
        settings = dict(settings or {})
        unknown = sorted(set(settings) - set(GAITS))
        if unknown:
            raise ParameterError(f"settings for unknown gaits {unknown}; expected keys among {list(GAITS)}")
        self.robot = robot
        self.settings = cs
        if gaits is None:  # planned at the QP cone's μ, as WholeBodyController's default library
            from ..presets import preset

            mu = (settings.get("trot") or settings.get("pronk") or preset("trot", "default", robot)).qp.mu
            gaits = library_for(robot, mu)
        self.gaits = gaits
        self.defaults = gait_defaults(robot)
        #: The hop's apex over the feet [m]: the description's start height, the rest every gait run starts from.
        self.start_height = float(self.defaults.start_height)
        self._make = factory if factory is not None else _default_factory(robot, springs, self.gaits, settings,
                                                                          emulate_springs)
        self._controllers: dict[tuple[str, int], WholeBodyController] = {}
        self._ranges: dict[str, tuple[float, float, float, float]] = {}
        #: The four-footed posture (standing, the hop, the catch), on the pronk's controller.
        self.posture = Posture(self.controller("pronk", 1), cs.posture)
        self._mode: Literal["stand", "hop", "catch", "gait"] = "stand"
        self._active: WholeBodyController | None = None
        self._goal = Command("stand", None, 0.0, 1, 0.0)
        self._last_move = self._goal  # the defaults of the next command: the last move's gait, speed, direction
        self._running: Command | None = None  # the move the active gait controller carries out
        self._winding_down = False
        self._switching = False
        self._t = 0.0
        self._t_settled: float | None = None
        self._hop_ready = False
        self._reached = False
        self._switch_next = False
        self._aimed = False  # the flight before a gait switch aimed the legs at the new gait's attack

    # ------------------------------------------------------------------ the gaits
    def controller(self, gait: str, direction: int = 1) -> WholeBodyController:
        """The whole-body controller of ``gait`` in ``direction`` (built at its first use)."""
        key = (gait, int(direction))
        c = self._controllers.get(key)
        if c is None:
            self._check_gait(gait)
            c = self._controllers[key] = self._make(gait, int(direction), self._start_energy(gait))
        return c

    def _check_gait(self, gait: object) -> str:
        if not isinstance(gait, str) or gait not in GAITS:
            raise CommandError(f"unknown gait {gait!r}; expected one of {list(GAITS)}")
        return gait

    def _range(self, gait: str) -> tuple[float, float, float, float]:
        r = self._ranges.get(gait)
        if r is None:
            planner = self.gaits[gait].planner
            (e0, e1), _ = planner.speed_map_range()  # what the planner's speed map inverts
            lo, hi = self.defaults.energy_range
            e0, e1 = max(e0, float(lo)), min(e1, float(hi))
            r = self._ranges[gait] = (e0, e1, float(planner.touchdown(e0).speed), float(planner.touchdown(e1).speed))
        return r

    def speed_range(self, gait: str) -> tuple[float, float]:
        """The speeds [m/s] ``gait`` runs at: its planner's speed map (:meth:`GaitPlanner.speed_map_range`) within the
        robot's energy range."""
        _, _, v0, v1 = self._range(self._check_gait(gait))
        return v0, v1

    def stop_energy(self, gait: str) -> float:
        """The energy a stop ramps ``gait`` down to before the catch [J]: its least."""
        return self._range(self._check_gait(gait))[0]

    def _start_energy(self, gait: str) -> float:
        """E^d of a start's first touch-down [J]: the robot's default energy (the start-up of every run)."""
        e0, e1, _, _ = self._range(gait)
        return min(max(float(self.defaults.default_energy), e0), e1)

    # ------------------------------------------------------------------ commands
    def command(self, speed: float | None = None, gait: str | None = None, direction: int | None = None) -> Command:
        """Run ``gait`` at ``speed`` [m/s] in ``direction`` (each default: the last move command's, also after a
        stop; a speed the gait does not run, or none before: the gait's start energy's).  ``speed=0`` is
        :meth:`stop`.

        Raises:
            CommandError: an unknown gait, a direction other than ±1, a speed that is NaN, negative or outside
                the gait's :meth:`speed_range` (named).
        """
        last = self._last_move
        g = self._check_gait(gait if gait is not None else (last.gait or "trot"))
        d = last.direction if direction is None else direction
        if isinstance(d, bool) or d not in (1, -1):
            raise CommandError(f"direction must be +1 or -1, got {direction!r}")
        if speed is None:  # the last move's speed if the gait runs it (a gait switch keeps the speed)
            v0, v1 = self.speed_range(g)
            speed = (last.speed if last.kind == "move" and v0 <= last.speed <= v1 else
                     float(self.gaits[g].planner.touchdown(self._start_energy(g)).speed))
        if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not math.isfinite(speed):
            raise CommandError(f"speed must be a finite number [m/s], got {speed!r}")
        if speed == 0.0:
            return self.stop()
        v0, v1 = self.speed_range(g)
        if speed < 0:
            raise CommandError(f"speed must be >= 0 [m/s] (the direction is its own argument), got {speed!r}")
        if not v0 <= speed <= v1:
            raise CommandError(f"speed {speed!r} m/s is outside the {g}'s range [{v0:.3f}, {v1:.3f}] m/s "
                               f"(0 stops; no gait of the method runs between 0 and {v0:.3f} m/s)")
        self._goal = self._last_move = Command("move", g, float(speed), int(d), self._t)
        self._prepare(self._goal)  # the controller built and the energies planned now, not at the transition
        if self._mode == "gait" and self._same_gait(self._goal):  # the running gait: a new speed, or a stop undone
            self._switching = False
            self._carry_out(self._goal)
        return self._goal

    def stop(self) -> Command:
        """Come to rest on four feet and stand (from any gait and energy)."""
        self._goal = Command("stand", None, 0.0, self._last_move.direction, self._t)
        self._prepare(self._goal)
        return self._goal

    def stand(self) -> Command:
        """Stand on four feet (from a gait: :meth:`stop`)."""
        return self.stop()

    @property
    def current_command(self) -> Command:
        """The latest command (carried out now, or pending)."""
        return self._goal

    @property
    def active(self) -> WholeBodyController | None:
        """The gait controller running now (``None`` while the posture runs: standing, the hop, the catch)."""
        return self._active if self._mode == "gait" else None

    @property
    def gait(self) -> str | None:
        """The gait running now (``None`` while standing, hopping or catching)."""
        return self._running.gait if self._mode == "gait" and self._running is not None else None

    @property
    def stage(self) -> str:
        """What runs now: ``"stand"``, ``"hop"``, ``"catch"`` or ``"gait"``."""
        return self._mode

    @property
    def state(self) -> State:
        """``standing``, ``starting``, ``moving``, ``switching`` or ``stopping``."""
        goal, mode = self._goal, self._mode
        if mode == "gait":
            if not self._same_gait(goal):
                return "stopping" if goal.kind == "stand" else "switching"
            if self._switching:
                return "switching"
            return "moving" if self._reached else "starting"
        if mode == "catch":
            return "stopping" if goal.kind == "stand" else "switching"
        if goal.kind == "stand":
            return "standing"
        return "switching" if self._switching else "starting"

    def _same_gait(self, cmd: Command) -> bool:
        r = self._running
        return cmd.kind == "move" and r is not None and cmd.gait == r.gait and cmd.direction == r.direction

    def _carry_out(self, cmd: Command) -> None:
        """The active gait controller holds ``cmd``'s speed from now on (E^d ramps there at touch-downs)."""
        ctrl = self._active
        assert ctrl is not None
        if self._winding_down or self._running is None:  # the gait's own ramp again (a stop's is steeper)
            ctrl.set_target(ctrl.energy_target, ctrl.settings.energy.ramp_per_stride)
        ctrl.track_speed(cmd.speed, self.settings.speed_loop)
        self._running = cmd
        self._winding_down = False

    # ------------------------------------------------------------------ start pose
    def standing_configuration(self) -> Array:
        """The standing pose q (11,): the springs' static equilibrium, feet under the hips, trunk at x = 0."""
        return self.posture.standing_configuration()

    # ------------------------------------------------------------------ the tick
    def step(self, state: RobotState) -> ControlOutput:
        """One tick of whatever runs now (see the module docstring), and the transitions it allows."""
        self._t = float(state.t)
        if self._mode == "gait":
            return self._step_gait(state)
        out = self.posture.step(state)
        self._after_posture(state, out)
        return out

    def _flying(self, goal: Command) -> bool:
        """``goal`` is the other gait in the same direction: switched at a touch-down, in stance."""
        r = self._running
        return goal.kind == "move" and r is not None and goal.gait != r.gait and goal.direction == r.direction

    def _new_energy(self, goal: Command) -> float:
        """The energy of ``goal``'s speed on its gait's speed map, within the gait's range [J]."""
        assert goal.gait is not None
        e0, e1, _, _ = self._range(goal.gait)
        return min(max(float(self.gaits[goal.gait].planner.energy_for_speed(goal.speed)), e0), e1)

    def _new_plan(self, goal: Command):  # noqa: ANN202 - a GaitPlan
        """The plan (eq. 15) of ``goal``'s gait at its speed, in its direction."""
        assert goal.gait is not None
        return self.gaits[goal.gait].planner.touchdown(self._new_energy(goal), goal.direction)

    def _switch(self, state: RobotState) -> None:
        """Hand over to the commanded gait in stance, at the tick after the old gait's touch-down (its legs aimed at
        the new gait's attack configuration in the flight before, :meth:`WholeBodyController.aim`): the landed feet
        on the ground, the new gait's other legs in swing, E^d the commanded speed's energy (planned when the
        command was given), then the speed loop."""
        goal = self._goal
        new = self.controller(goal.gait, goal.direction)  # type: ignore[arg-type]
        energy = self._new_energy(goal)
        new.set_target(energy, new.settings.energy.ramp_per_stride)
        new.begin_in_stance(energy, state)
        self._active = new
        self._running = None  # a new gait: its own ramp (_carry_out)
        self._winding_down = False
        self._switching = True
        self._reached = False
        self._aimed = False
        self._carry_out(goal)

    def _prepare(self, goal: Command) -> None:
        """Plan (eq. 15) now, outside the ticks, every energy carrying ``goal`` out will visit: the running gait's
        way down to its stop energy, the start's or the switch's energies, the ramp to the commanded speed's."""
        r = self._running
        active = self._active if self._mode == "gait" else None
        if active is not None and r is not None and not self._same_gait(goal) and not self._flying(goal):
            assert r.gait is not None
            ramp = EnergySchedule(self.settings.stop_ramp_factor * active.settings.energy.ramp_per_stride)
            active.prepare_energies(ramp.path(active.energy_target, self.stop_energy(r.gait)))
        if goal.kind != "move":
            return
        assert goal.gait is not None
        new = self.controller(goal.gait, goal.direction)
        q = self.settings.speed_loop.quantum
        e0, e1, _, _ = self._range(goal.gait)
        target = min(max(round(self._new_energy(goal) / q) * q, e0), e1)  # the speed loop's first target
        first = (self._new_energy(goal) if self._flying(goal) else
                 new.energy_target if self._same_gait(goal) else self._start_energy(goal.gait))
        new.prepare_energies([first, *new.settings.energy.path(first, target)])
        self._new_plan(goal)

    def _step_gait(self, state: RobotState) -> ControlOutput:
        if self._switch_next:
            self._switch_next = False
            if self._flying(self._goal):
                self._switch(state)
        ctrl = self._active
        assert ctrl is not None and self._running is not None
        gait = self._running.gait
        assert gait is not None
        goal = self._goal
        flying = self._flying(goal)
        if self._aimed and not flying:  # a switch taken back before its touch-down: the gait's own attack again
            ctrl.aim(ctrl.plan.p_atk)
            self._aimed = False
        if not self._same_gait(goal) and not flying and not self._winding_down:  # a stop, or a reverse through one
            ctrl.track_speed(None)
            ctrl.set_target(self.stop_energy(gait),
                            self.settings.stop_ramp_factor * ctrl.settings.energy.ramp_per_stride)
            self._winding_down = True
            self._switching = goal.kind == "move"
        out = ctrl.step(state)
        if flying and out.event == "takeoff":  # the flight before the switch: land at the new gait's attack
            ctrl.aim(self._new_plan(goal).p_atk)
            self._aimed = True
        if out.event == "touchdown":
            if flying and self._aimed:
                self._switch_next = True  # the other gait takes this stance over from the next tick
            elif self._winding_down and ctrl.energy_target <= self.stop_energy(gait) + 1e-9:
                self._mode = "catch"  # from the next tick: the landed feet carry the trunk
                self.posture.hold()
                self._t_settled = None
            elif not self._reached and abs(ctrl.energy_target - ctrl.target) < 1e-9:
                self._reached = True
                self._switching = False
        return out

    def _after_posture(self, state: RobotState, out: ControlOutput) -> None:
        s = self.settings
        goal = self._goal
        four = len(out.stance_legs) == 4
        if self._mode == "catch":
            if four and abs(float(state.v[0])) < s.posture.settle_speed:
                self._mode = "stand"
                self._running = None
                self._t_settled = self._t
            return
        if self._mode == "stand":
            if not four or abs(float(state.v[0])) >= s.posture.settle_speed:
                self._t_settled = None
            elif self._t_settled is None:
                self._t_settled = self._t
            if goal.kind == "move" and self._t_settled is not None and self._t - self._t_settled >= s.settle_time:
                self._mode = "hop"
                self.posture.hop(self.start_height)
                self._hop_ready = False
            return
        # the hop: hand over at the first lift-off with the start's energy
        if goal.kind == "stand":  # cancelled before lift-off: stand again
            self._mode = "stand"
            self.posture.hold()
            return
        if out.stance_legs and out.energy >= self.posture.wrench.hop_energy:
            self._hop_ready = True
        if self._hop_ready and not out.stance_legs:
            assert goal.gait is not None
            ctrl = self.controller(goal.gait, goal.direction)
            ctrl.begin(self._start_energy(goal.gait))
            self._active = ctrl
            self._mode = "gait"
            self._reached = False
            self._carry_out(goal)
