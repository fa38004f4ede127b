"""The swing reflexes: small rules that change the swing legs' targets when the ground is not what the plan says.

Each reflex is an object with its own frozen settings (whose class defaults are the physics presets'), held by
the :class:`~wbc_modes.control.swing.stage.SwingStage` under its name and added or removed by name, like the
phase estimator's take-off rules.  Every tick each reflex reads the same :class:`ReflexInputs` and writes into
one :class:`SwingAdjustment` (in the order the stage holds them), which eq. (19)'s target schedule
(:meth:`~wbc_modes.control.swing.eq19.FlightController.targets`) then applies:

* :class:`RoughnessMargin` — the ground-following lengths clear the ground by c plus a multiple of the ground
  estimate's roughness;
* :class:`RoughLift` — on ground rougher than the foot's radius, a shortening leg is not rate-limited;
* :class:`ScuffReflex` — a swing foot that touches the ground lifts by a multiple of c while it stays loaded, and
  a blocked one keeps its angle while it lifts;
* :class:`LateSearch` — an end of the landing group whose feet find no ground while another scheduled foot does
  reaches for lower ground;
* :class:`Descent` (not in the presets) — in the other pair's stance the sweeping feet's clearance falls to zero
  over the part of the swing PD's settling the planned flight does not cover, so the landing legs reach their
  attack length when the plan lands them.

Settings come from physics: the reflexes are configured at every energy from a :class:`ReflexContext` (the
swing's clearance c, the plan's attack length, the swing PD's natural frequency, the leg's reach and the foot's
radius).  The rationale and the measurements behind each rule are in :mod:`wbc_modes.control.swing.design`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from ...errors import ParameterError
from .reflex_settings import (
    DEFAULT_REFLEXES,
    DescentSettings,
    LateSearchSettings,
    ReflexSettings,
    RoughLiftSettings,
    RoughnessMarginSettings,
    ScuffSettings,
    known_reflexes,
    reflex_settings_by_name,
    reflexes_with,
)
from .sensing import late_ends

__all__ = [
    "DEFAULT_REFLEXES",
    "Descent",
    "DescentSettings",
    "LateSearch",
    "LateSearchSettings",
    "ReflexContext",
    "ReflexInputs",
    "ReflexSettings",
    "RoughLift",
    "RoughLiftSettings",
    "RoughnessMargin",
    "RoughnessMarginSettings",
    "ScuffReflex",
    "ScuffSettings",
    "SwingAdjustment",
    "SwingReflex",
    "build_reflex",
    "known_reflexes",
    "reflex_settings_by_name",
    "reflexes_with",
]

Array = NDArray[np.float64]

class ReflexContext(NamedTuple):
    """What the reflexes are configured from at each energy (physics, not constants).

    Attributes:
        clearance: The ground-following clearance c of the swing settings [m] (``None``: fixed tuck / sweep
            lengths; the clearance reflexes then do nothing).
        r_atk: The plan's attack length [m] (eq. 15).
        omega_n: The swing PD's natural frequency on the leg, sqrt(K_p / I_leg) [rad/s].
        reach: The leg's reach l1 + l2 [m].
        reach_min: The leg's shortest length |l1 − l2| [m].
        foot_radius: ρ [m].
        decay: The rate of the swing PD's envelope on the leg, ζ ω_n = K_v / (2 I_leg) [1/s].
    """

    clearance: float | None
    r_atk: float
    omega_n: float
    reach: float
    reach_min: float
    foot_radius: float
    decay: float = math.inf


class ReflexInputs(NamedTuple):
    """What a reflex may read in one tick (legs in the controller's order).

    Attributes:
        t: Time [s].
        forces: Sensed foot forces (4, 2) ``[f_x, f_z]`` [N].
        threshold: δ_z [N].
        direction: Direction of travel (±1).
        roughness: The ground estimate's roughness [m]
        (:attr:`~wbc_modes.control.estimation.ground.GroundEstimate.roughness`).
        flying: The scheduled group (or some of it) is landing: flight, or the late legs of a single support.
        scheduled: Indices of the legs scheduled to touch down.
        is_front: Per leg, whether it is a front leg (4,).
        stance_age: Time since the stance group touched down [s] (``inf`` while flying).
        stance_time: The plan's stance time t_st [s] (eq. 15).
        flight_time: The plan's flight time t_fl [s] (eq. 15).
    """

    t: float
    forces: Array
    threshold: float
    direction: int
    roughness: float
    flying: bool
    scheduled: tuple[int, ...]
    is_front: Sequence[bool]
    stance_age: float = math.inf
    stance_time: float = math.inf
    flight_time: float = 0.0


class SwingAdjustment:
    """What the reflexes change in one tick (reused from tick to tick; :meth:`clear` starts a tick).

    Attributes:
        margin: Added to every swing foot's clearance over the ground [m].
        lift: Per leg, the clearance added while it retracts / sweeps [m] (4,).
        hold: Per leg, keep the current angle while lifting (4,).
        free_lift: Shortening knee targets are not rate-limited this tick.
        attack: The attack configuration of this tick ``[α_h, r_h, α_f, r_f]`` (flying ticks; changed in place).
    """

    __slots__ = ("attack", "free_lift", "hold", "lift", "margin")

    def __init__(self) -> None:
        self.margin = 0.0
        self.lift: Array = np.zeros(4)  # (arrays, as the compiled targets take them)
        self.hold: NDArray[np.bool_] = np.zeros(4, dtype=np.bool_)
        self.free_lift = False
        self.attack: Array = np.zeros(4)

    def clear(self, attack: Array) -> None:
        """A new tick: nothing changed yet, ``attack`` the planned (fitted) attack configuration."""
        self.margin = 0.0
        self.lift.fill(0.0)
        self.hold.fill(False)
        self.free_lift = False
        self.attack = attack


class SwingReflex(Protocol):
    """A swing reflex: a name, frozen settings, and what it does in a tick."""

    name: str

    def configure(self, ctx: ReflexContext) -> None:
        """Take this energy's physics (called whenever the swing settings change)."""

    def reset(self) -> None:
        """Forget the run's state."""

    def event(self, kind: str, complete: bool) -> None:
        """A phase transition: ``kind`` ``"touchdown"`` / ``"takeoff"``; ``complete`` False for a touch-down of
        some of the group only (single support: its late legs go on landing)."""

    def __call__(self, inp: ReflexInputs, adj: SwingAdjustment) -> None:
        """Read this tick's inputs and change ``adj``."""


class _Stateless:
    """Reflexes without a run state: nothing to forget."""

    def reset(self) -> None:
        """Nothing to forget."""

    def event(self, kind: str, complete: bool) -> None:
        """No state to end."""


# ---------------------------------------------------------------------------------------------- roughness
class RoughnessMargin(_Stateless):
    """Adds ``factor`` × roughness to every swing foot's clearance (with ground-following lengths only)."""

    name = RoughnessMarginSettings.name

    def __init__(self, settings: RoughnessMarginSettings | None = None) -> None:
        self.settings = settings if settings is not None else RoughnessMarginSettings()
        self._on = False

    def configure(self, ctx: ReflexContext) -> None:
        self._on = ctx.clearance is not None

    def __call__(self, inp: ReflexInputs, adj: SwingAdjustment) -> None:
        if self._on:
            adj.margin += self.settings.factor * inp.roughness  # [m]


class RoughLift(_Stateless):
    """Frees the shortening of the swing legs on rough ground (reads the margin the reflexes before it set:
    hold it after :class:`RoughnessMargin`)."""

    name = RoughLiftSettings.name

    def __init__(self, settings: RoughLiftSettings | None = None) -> None:
        self.settings = settings if settings is not None else RoughLiftSettings()
        self._threshold: float | None = None

    def configure(self, ctx: ReflexContext) -> None:
        self._threshold = self.settings.radii * ctx.foot_radius if ctx.clearance is not None else None

    def __call__(self, inp: ReflexInputs, adj: SwingAdjustment) -> None:
        if self._threshold is not None and adj.margin > self._threshold:
            adj.free_lift = True


# ---------------------------------------------------------------------------------------------- scuff
class ScuffReflex(_Stateless):
    """Lifts the swing feet that scuff (with ground-following lengths only)."""

    name = ScuffSettings.name

    def __init__(self, settings: ScuffSettings | None = None) -> None:
        self.settings = settings if settings is not None else ScuffSettings()
        self._lift = 0.0  # [m]

    def configure(self, ctx: ReflexContext) -> None:
        self._lift = self.settings.factor * ctx.clearance if ctx.clearance is not None else 0.0

    @property
    def lift(self) -> float:
        """The clearance a scuffing foot gains at this energy [m] (``factor`` × c; 0 without ground following)."""
        return self._lift

    def scuffs(self, forces: Array, direction: int, threshold: float) -> tuple[Array, Array]:
        """Which feet scuff, and which of them are blocked (4,) each (see :class:`ScuffSettings`)."""
        pushed = -direction * forces[:, 0] > self.settings.blocked_ratio * forces[:, 1] + threshold
        return (forces[:, 1] > threshold) | pushed, pushed

    def __call__(self, inp: ReflexInputs, adj: SwingAdjustment) -> None:
        if self._lift <= 0.0:
            return
        st, th, d = self.settings, inp.threshold, inp.direction
        ratio, hold = st.blocked_ratio, st.hold
        for i, (fx, fz) in enumerate(inp.forces.tolist()):  # :meth:`scuffs` on floats (four feet)
            blocked = -d * fx > ratio * fz + th
            if fz > th or blocked:
                adj.lift[i] += self._lift
                if hold and blocked:
                    adj.hold[i] = True


# ---------------------------------------------------------------------------------------------- late search
class LateSearch:
    """Grows the attack length of the late ends of the landing group (flying ticks only).

    From the tick an end becomes late (:func:`~wbc_modes.control.swing.sensing.late_ends`) its length grows from
    the planned (fitted) one at the search rate up to the longest, on the ticks it is late.  The searched length
    is kept until the search ends (a complete touch-down or a take-off): a foot that found the ground and is
    loaded on one tick and not on the next must not snap back to the planned length, or it chatters below δ_z
    until the trunk comes down on it (docs/guides/results.md, "Measurements behind the docstrings").
    """

    name = LateSearchSettings.name

    def __init__(self, settings: LateSearchSettings | None = None) -> None:
        self.settings = settings if settings is not None else LateSearchSettings()
        self.length = math.nan  # the longest searched length [m]
        self.rate = math.inf  # [m/s]
        self._search: list[float | None] = [None, None]  # each end's (hind, front) searched length [m]
        self._since: list[float] = [0.0, 0.0]  # when it was last grown [s]

    def configure(self, ctx: ReflexContext) -> None:
        """The longest length (reach − margin) and the rate of this energy.

        Raises:
            ParameterError: a longest length outside the leg's reach.
        """
        L = ctx.reach - self.settings.length_margin
        if not ctx.reach_min < L < ctx.reach:
            raise ParameterError(f"the late search's longest length {L} m must lie in ({ctx.reach_min}, {ctx.reach}) m "
                                 f"(LateSearchSettings.length_margin = {self.settings.length_margin})")
        self.length = L
        r = self.settings.rate
        self.rate = r if r is not None else max(L - ctx.r_atk, 1e-3) * ctx.omega_n

    def reset(self) -> None:
        """Forget the searched lengths."""
        self._search = [None, None]

    def event(self, kind: str, complete: bool) -> None:
        """A complete touch-down or a take-off ends the search (a partial one: the late legs go on searching)."""
        if kind != "touchdown" or complete:
            self._search = [None, None]

    @property
    def searched(self) -> tuple[float | None, float | None]:
        """The (hind, front) lengths searched so far [m] (``None``: that end is not searching)."""
        return self._search[0], self._search[1]

    def __call__(self, inp: ReflexInputs, adj: SwingAdjustment) -> None:
        if not inp.flying:
            return
        late = late_ends(inp.forces[:, 1].tolist(), inp.scheduled, inp.is_front, inp.threshold)
        p_fly, t, r_max, rate = adj.attack, float(inp.t), self.length, self.rate
        for e, (k, is_late) in enumerate(zip((1, 3), late)):
            r_s = self._search[e]
            if is_late:
                if r_s is None:  # the search starts from this tick's planned length
                    r_s, self._since[e] = float(p_fly[k]), t
                grown = r_s + rate * (t - self._since[e]) if math.isfinite(rate) else r_max
                r_s = max(r_s, min(grown, r_max))
                self._search[e], self._since[e] = r_s, t
            elif r_s is not None:  # not late on this tick: hold what was searched
                self._since[e] = t
            if r_s is not None:
                p_fly[k] = max(p_fly[k], r_s)


# ---------------------------------------------------------------------------------------------- the set


#: The reflex each settings class configures.
# ---------------------------------------------------------------------------------------------- descent
class Descent:
    """The landing descent (:class:`DescentSettings`): the sweeping feet's clearance falls linearly from c to
    zero over the last span T before the other pair's take-off, and rises again at the same rate in a stance that
    outlasts it,

        c(t) = c · min(1, |t_end − t| / T),     T = min(max(n / (ζ ω_n) − t_fl, 0), t_st),

    t the time since that pair's touch-down, t_end the stance's expected end: the last complete stance's measured
    duration (the plan's t_st before one ended).  Eq. (19)'s ground-following lengths, ``(z_hip − ρ − c(t)) /
    cos α``, then reach the attack length at the take-off (the hips are back at the take-off height, which is the
    touch-down's).  The swing PD closes a step to within e^(−n) of it in n / (ζ ω_n) (its envelope); the plan's
    flight gives it t_fl of that after the take-off, and T is the rest.  A flight that long needs no descent
    (T = 0); a short one (near E*) lands the legs c short otherwise: the trunk falls that much further, lands
    faster than planned and carries a vertical bounce the plan has no energy for.  The expected end is measured
    because a robot whose stances outlast the plan (a slow one, below its planned speed) would otherwise sweep with
    its feet at zero clearance from the planned take-off on; a stance that outlasts even the measured one (a gait
    switch's) sweeps them clear again.  With ground-following lengths only; the roughness margin still adds to
    c(t)."""

    name = DescentSettings.name

    def __init__(self, settings: DescentSettings | None = None) -> None:
        self.settings = settings if settings is not None else DescentSettings()
        self._c: float | None = None
        self._settle = math.inf  # [s]
        self._age = math.nan  # [s] the current stance's age at the last tick
        self._last = math.nan  # [s] the last complete stance's duration

    def configure(self, ctx: ReflexContext) -> None:
        self._c = ctx.clearance
        self._settle = self.settings.settling / ctx.decay if ctx.decay > 0 else math.inf  # [s] n / (ζ ω_n)

    def reset(self) -> None:
        """Forget the measured stance (a new run)."""
        self._age = self._last = math.nan

    def event(self, kind: str, complete: bool) -> None:
        """A take-off ends the stance: its duration is the next one's expected end."""
        if kind == "takeoff" and math.isfinite(self._age):
            self._last = self._age
        if kind == "takeoff" or (kind == "touchdown" and complete):
            self._age = math.nan

    @property
    def expected_end(self) -> float:
        """The last complete stance's duration [s] (``nan`` before one ended: the plan's is used)."""
        return self._last

    def span(self, stance_time: float, flight_time: float) -> float:
        """T [s]: the part of the PD's settling the planned flight does not cover, at most the stance."""
        return min(max(self._settle - flight_time, 0.0), stance_time)

    def __call__(self, inp: ReflexInputs, adj: SwingAdjustment) -> None:
        c = self._c
        if inp.flying or not math.isfinite(inp.stance_age):
            return
        self._age = inp.stance_age
        if c is None or not math.isfinite(inp.stance_time):
            return
        span = self.span(inp.stance_time, inp.flight_time)  # [s]
        end = self._last if math.isfinite(self._last) else inp.stance_time  # [s] the stance's expected end
        left = end - inp.stance_age  # [s] to the expected take-off
        if span > 0.0 and abs(left) < span:  # (no descent where T = 0)
            adj.margin -= c * (1.0 - abs(left) / span)  # [m]


_REFLEX_OF: dict[type, type] = {RoughnessMarginSettings: RoughnessMargin, RoughLiftSettings: RoughLift,
                                ScuffSettings: ScuffReflex, LateSearchSettings: LateSearch, DescentSettings: Descent}


def build_reflex(settings: ReflexSettings) -> SwingReflex:
    """The reflex ``settings`` configure (a new object: reflexes hold their run's state).

    Raises:
        ParameterError: not the settings of a known reflex.
    """
    cls = _REFLEX_OF.get(type(settings))
    if cls is None:
        raise ParameterError(f"not a swing reflex's settings (one of {sorted(c.__name__ for c in _REFLEX_OF)}): "
                             f"{settings!r}")
    return cls(settings)  # type: ignore[no-any-return]
