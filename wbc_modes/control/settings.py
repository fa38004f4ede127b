"""Typed, frozen settings of the whole-body controller, grouped by concern and validated on construction.

Every threshold and gain of the controller lives here (like Gymnasium's configs): nothing is set on a running
controller field by field.  A schedule (the swing settings as a function of E^d) returns a *new*
:class:`SwingSettings`; :func:`dataclasses.replace` derives variants::

    from dataclasses import replace
    s = presets.trot()                                   # ControllerSettings
    s = replace(s, contact=replace(s.contact, force_threshold=8.0))

Groups:

* :class:`ContactSettings` — phase detection (Fig. 5, §V-A): thresholds, dwells and which take-off rules run;
* :class:`SwingSettings` — eq. (19) PD gains and the swing schedule's lengths, retraction and rate limits;
* ``swing_reflexes`` — the swing reflexes' settings by name (:mod:`wbc_modes.control.swing.reflexes`);
* :class:`EnergySchedule` — how E^d moves towards a new target (per stride);
* ``QPSettings`` (:mod:`wbc_modes.control.qp`) — friction cone, force and torque bounds, weights, solver;
* :class:`ControllerSettings` — all of the above plus the gait, the mode-controller gains and the joints'
  viscous friction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..overrides import merge, nest, unknown_key
from ._checks import GROUND_MODELS, SPRING_PARAMETERS, _nonneg, _positive
from .gains import PAPER_GAINS, gain_matrix
from .phase.settings import ContactSettings
from .qp.settings import QPSettings
from .swing.path_settings import PathSettings
from .swing.reflex_settings import ReflexSettings, known_reflexes, reflex_settings_by_name, reflexes_with
from .swing.settings import SwingSchedule, SwingSettings

__all__ = [
    "ContactSettings",
    "ControllerSettings",
    "EnergySchedule",
    "ModeGains",
    "GROUND_MODELS",
    "LandingPitchSettings",
    "PITCH_DAMPING_RATIO",
    "SPRING_PARAMETERS",
    "SPRING_ADAPTATION_WINDOW",
    "SwingSchedule",
    "SwingSettings",
    "bind_schedule",
    "with_overrides",
]

@dataclass(frozen=True)
class EnergySchedule:
    """How E^d follows a new target.

    Attributes:
        ramp_per_stride: E^d moves towards the target by at most this at every touch-down [J].
    """

    ramp_per_stride: float = 1.0  # [J]

    def __post_init__(self) -> None:
        _positive(self, "ramp_per_stride")

    def next_energy(self, current: float, target: float) -> float:
        """E^d after one more touch-down [J]."""
        return current + float(np.clip(target - current, -self.ramp_per_stride, self.ramp_per_stride))

    def path(self, current: float, target: float) -> list[float]:
        """Every E^d the ramp visits from ``current`` to ``target`` (``target`` last) [J]."""
        out: list[float] = []
        while abs(target - current) > 1e-12:
            current = self.next_energy(current, target)
            out.append(current)
        return out


#: The trot's pitch damping ratio (``ModeGains.pitch_damping_ratio``): K_φφ = (D_φφ / 2ζ)² next to the paper's
#: D_φφ = 30 s⁻¹, the pitch error of eq. (17) critically damped.  The paper's K = 10 is ζ = 4.7, so slow on the
#: pitch *angle* that on rough ground the trunk's pitch wandered from stride to stride; the pronk keeps K = 10.
#: Measurements: docs/guides/results.md, docs/robustness_notes.md.
PITCH_DAMPING_RATIO = 1.0

#: T_a, the window of the springs' k_α, k_r, r0 estimate (``ControllerSettings.spring_adaptation``,
#: :mod:`wbc_modes.control.estimation.spring_adapt`) [s].  A least-squares fit needs no time to converge; the
#: window is what averages the swing legs' torque errors under an actuation delay (each millimetre of r0 is
#: k_r · 1 mm of force per leg).  Measurements: docs/guides/results.md.
SPRING_ADAPTATION_WINDOW = 0.1  # [s]


@dataclass(frozen=True)
class ModeGains:
    """Gains of the mode controller, eqs. (16)–(17) (paper §VI-C: K = 10 I, D = diag(13, 13, 30), γ = 10).

    Eq. (16)'s GRF weight A (the paper's diag(1, 1e-3, 1, 1e-3)) is one with the torque QP's: the mode
    controller's pseudo-inverse weighs each foot's (tangential, normal) force by
    :attr:`TorqueQPWeights.force_axes <wbc_modes.control.qp.settings.TorqueQPWeights.force_axes>`.

    Attributes:
        K: Proportional gain: a scalar, the 3 diagonal entries, or a (3, 3) nested tuple [1/s²].
        D: Derivative gain, same forms [1/s].
        gamma: Energy-injection gain γ [1/(J s)].
        pitch_rate_decay: ρ in (0, 1), or ``None``.  With it the pitch damping follows each energy's plan:
            ``D_φφ = ln(1/ρ) / t_stance(E^d)``, so a pitch-rate error decays to ρ of itself within one planned
            stance (eq. 17's u_st = −M_b(K e + D ė) on the pitch alone), whatever the stance lasts; ``None``: D
            as given at every energy.  (ρ = 0.01 gives the paper's D_φφ = 30 on its 14 J trot: 31.3 s⁻¹.)
        pitch_damping_ratio: ζ > 0, or ``None``.  With it the pitch stiffness follows the pitch damping in force:
            ``K_φφ = (D_φφ / 2ζ)²``, so the pitch error of eq. (17) (ë = −K e − D ė on the pitch) has damping
            ratio ζ (1: critically damped, the fastest return without overshoot the damping allows); ``None``: K
            as given.  The paper's K = 10 next to D_φφ = 30 is ζ = 4.7: its pitch *angle* error decays with
            the slow root K/D = 0.33 s⁻¹ (to 96 % within a 0.13 s stance), only its rate is damped.
    """

    K: Any = (10.0, 10.0, 10.0)
    D: Any = (13.0, 13.0, 30.0)
    gamma: float = PAPER_GAINS["gamma"]
    pitch_rate_decay: float | None = None
    pitch_damping_ratio: float | None = PITCH_DAMPING_RATIO

    def __post_init__(self) -> None:
        for name, n in (("K", 3), ("D", 3)):
            m = gain_matrix(getattr(self, name), f"ModeGains.{name}", n)
            object.__setattr__(self, name, tuple(map(tuple, m.tolist())))
        _positive(self, "gamma")
        rho = self.pitch_rate_decay
        if rho is not None and (isinstance(rho, bool) or not isinstance(rho, (int, float)) or not 0.0 < rho < 1.0):
            raise ParameterError(f"ModeGains.pitch_rate_decay must be in (0, 1) or None, got {rho!r}")
        zeta = self.pitch_damping_ratio
        if zeta is not None and (isinstance(zeta, bool) or not isinstance(zeta, (int, float))
                                 or not math.isfinite(zeta) or zeta <= 0.0):
            raise ParameterError(f"ModeGains.pitch_damping_ratio must be a finite number > 0 or None, got {zeta!r}")

    def damping(self, t_stance: float) -> np.ndarray:
        """D at an energy whose planned stance lasts ``t_stance`` [s] (see ``pitch_rate_decay``) (3, 3) [1/s]."""
        D = np.array(self.D, dtype=np.float64)
        if self.pitch_rate_decay is not None:
            D[2, 2] = math.log(1.0 / self.pitch_rate_decay) / t_stance
        return D

    def stiffness(self, D: np.ndarray | None = None) -> np.ndarray:
        """K next to the damping ``D`` (default: the given D) (see ``pitch_damping_ratio``) (3, 3) [1/s²]."""
        K = np.array(self.K, dtype=np.float64)
        if self.pitch_damping_ratio is not None:
            d = float((np.array(self.D, dtype=np.float64) if D is None else np.asarray(D, dtype=np.float64))[2, 2])
            K[2, 2] = (d / (2.0 * self.pitch_damping_ratio)) ** 2
        return K

    def as_kwargs(self, force_axes: tuple[float, float] = (1.0, 1e-3)) -> dict[str, Any]:
        """Keyword arguments of :class:`~wbc_modes.control.mode_controller.ModeController`.

        Args:
            force_axes: Eq. (16)'s weight of a foot's (tangential, normal) force, the QP's
                ``TorqueQPWeights.force_axes``: A = diag(force_axes, force_axes) over the two stance feet.
        """
        return {"K": self.stiffness(), "D": np.array(self.D), "gamma": self.gamma,
                "A": np.diag(np.tile(np.asarray(force_axes, dtype=np.float64), 2))}


@dataclass(frozen=True)
class LandingPitchSettings:
    """Settings of :class:`LandingPitch` (``ControllerSettings.landing_pitch``; ``None`` there: off).

    Attributes:
        weight: Weight of the momentum-rate error in the torque QP [1/(N m)²]: ten times the trunk wrench's
            pitch row (100, ``TorqueQPWeights.task``), so that in the take-off half the landing target, not
            eq. (17)'s φ ≡ 0, sets the pitch moment (the weights measured: docs/guides/robots.md).
        min_horizon: Shortest time the remaining momentum error is spread over [s] (the stance outlasting
            its plan: the target rate stays finite).
    """

    weight: float = 1000.0  # [1/(N m)²]
    min_horizon: float = 0.02  # [s]

    def __post_init__(self) -> None:
        for name in ("weight", "min_horizon"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ParameterError(f"LandingPitchSettings.{name} must be finite and > 0, got {v!r}")


@dataclass(frozen=True)
class ControllerSettings:
    """Everything the whole-body controller is configured with (see the module docstring).

    Attributes:
        gait: ``"trot"`` or ``"pronk"``.
        contact: Phase detection.
        swing: Swing settings used when no ``swing_schedule`` is given.
        swing_schedule: ``f(E^d) -> SwingSettings``, applied whenever E^d changes (``None``: ``swing`` always).
        energy: How E^d follows a new target.
        qp: Torque-QP settings (μ of the cone, f_z,min, weights, solver tolerances, failure folder).
        mode: Mode-controller gains.
        joint_friction: Viscous joint friction b of the plant [N m s/rad] (paper 0.025), known to the QP.
        tau_limits: Motor torque limits (8,) [N m] (``None``: the robot description's).
        ground: The ground the controller measures its heights from (:mod:`wbc_modes.control.estimation.ground`):
            ``"plane"`` (the line through the last stance's hind and front feet), ``"height"`` (their mean
            height) or ``"flat"`` (z = 0, the paper's).
        ground_stances: How many stances' footholds the ``"plane"`` is fitted to (this one and the ones before).
        roughness_stances: How many stances' footholds the ground's roughness (the RMS error with which the
            estimate predicted them, :class:`~wbc_modes.control.swing.reflexes.RoughnessMargin`) is measured over.
        spring_adaptation: T_a, the window of the springs' k_α, k_r, r0 estimate [s]
            (:mod:`wbc_modes.control.estimation.spring_adapt`; 0: the model's springs are used as they are; default
            :data:`SPRING_ADAPTATION_WINDOW`).
        spring_adaptation_settle: Time after a phase change before the estimate reads a tick [s].
        delay_adaptation: With ``spring_adaptation``: estimate the actuation delay from the same residual
            (:mod:`wbc_modes.control.estimation.delay`) and, once it is confident, make the swing settings for it (a
            schedule with ``for_delay``, the physics one: the damping bound for the loop's delay, its tick plus
            the actuation's).
        delay_max_ticks: Largest actuation delay the estimate considers [ticks] (>= 1).
        delay_contrast: The estimate is confident when every other delay's mean square residual is at least this
            many times the best one's (> 1; 4: twice in RMS).
        delay_min_samples: Ticks the estimate reads before it can be confident (>= 1; 10 ms at 1 kHz, well before
            the first landing from rest).
        spring_adaptation_parameters: Which of ``"k_alpha"``, ``"k_r"``, ``"r0"`` are estimated (default all
            three; k_r's column is nearly parallel to k_r r0's while the legs have similar lengths, so the
            three-parameter fit needs the spring matching under actuation delay: docs/guides/results.md,
            "Measurements behind the docstrings").
        spring_matching: With the estimate on, the stance motors also make up the difference between the
            model's and the estimated springs' trunk wrench, so that the trunk moves on the planned mode.
        swing_path: The swing legs fly a path planned per energy with the springs
            (:mod:`wbc_modes.control.swing`; ``None``: eq. (19)'s schedule with the springs cancelled).
        swing_reflexes: The swing reflexes' settings, in the order the reflexes act (each names its reflex:
            :mod:`wbc_modes.control.swing.reflexes`; the physics presets hold
            :data:`~wbc_modes.control.swing.reflexes.DEFAULT_REFLEXES`).
        landing_pitch: The stance's second half aims the robot's angular momentum at what lands the trunk level
            after the flight's swing (:mod:`wbc_modes.control.landing`; ``None``: off).  The pronk presets'.
    """

    gait: str = "trot"
    contact: ContactSettings = field(default_factory=ContactSettings)
    swing: SwingSettings = field(default_factory=SwingSettings)
    swing_schedule: SwingSchedule | None = None
    energy: EnergySchedule = field(default_factory=EnergySchedule)
    qp: QPSettings = field(default_factory=QPSettings)
    mode: ModeGains = field(default_factory=ModeGains)
    joint_friction: float = 0.025  # [N m s/rad]
    tau_limits: tuple[float, ...] | None = None  # [N m]
    ground: str = "plane"
    ground_stances: int = 2
    roughness_stances: int = 4
    spring_adaptation: float = SPRING_ADAPTATION_WINDOW  # [s]
    spring_adaptation_settle: float = 0.005  # [s]
    spring_adaptation_parameters: tuple[str, ...] = ("k_alpha", "k_r", "r0")
    delay_adaptation: bool = True
    delay_max_ticks: int = 4  # [ticks]
    delay_contrast: float = 4.0
    delay_min_samples: int = 10  # [ticks]
    spring_matching: bool = True
    swing_path: PathSettings | None = None
    swing_reflexes: tuple[ReflexSettings, ...] = ()
    landing_pitch: LandingPitchSettings | None = None

    def __post_init__(self) -> None:
        if self.gait not in ("trot", "pronk"):
            raise ParameterError(f"ControllerSettings.gait must be 'trot' or 'pronk', got {self.gait!r}")
        for name, cls in (("contact", ContactSettings), ("swing", SwingSettings), ("energy", EnergySchedule),
                          ("qp", QPSettings), ("mode", ModeGains)):
            if not isinstance(getattr(self, name), cls):
                raise ParameterError(
                    f"ControllerSettings.{name} must be a {cls.__name__}, got {type(getattr(self, name)).__name__}"
                )
        if self.swing_schedule is not None and not callable(self.swing_schedule):
            raise ParameterError(f"ControllerSettings.swing_schedule must be callable or None, got {self.swing_schedule!r}")
        _nonneg(self, "joint_friction", "spring_adaptation", "spring_adaptation_settle")
        refl = self.swing_reflexes
        if isinstance(refl, (str, dict)) or not hasattr(refl, "__iter__"):
            raise ParameterError(f"ControllerSettings.swing_reflexes must be a tuple of reflex settings, got {refl!r}")
        refl = tuple(refl)
        names = [getattr(r, "name", None) for r in refl]
        if any(not isinstance(n, str) or n not in known_reflexes() or not isinstance(r, reflex_settings_by_name(n))
               for n, r in zip(names, refl)):
            raise ParameterError(f"ControllerSettings.swing_reflexes holds something that is not a reflex's settings "
                                 f"(one of {known_reflexes()}): {refl!r}")
        if len(set(names)) != len(names):
            raise ParameterError(f"ControllerSettings.swing_reflexes names a reflex twice: {names}")
        object.__setattr__(self, "swing_reflexes", refl)
        if self.landing_pitch is not None and not isinstance(self.landing_pitch, LandingPitchSettings):
            raise ParameterError(
                f"ControllerSettings.landing_pitch must be LandingPitchSettings or None, got {self.landing_pitch!r}")
        if self.swing_path is not None and not isinstance(self.swing_path, PathSettings):
            raise ParameterError(f"ControllerSettings.swing_path must be PathSettings or None, got {self.swing_path!r}")
        for name in ("delay_max_ticks", "delay_min_samples"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ParameterError(f"ControllerSettings.{name} must be an integer >= 1 [ticks], got {v!r}")
        if not (isinstance(self.delay_contrast, (int, float)) and math.isfinite(self.delay_contrast)
                and self.delay_contrast > 1.0):
            raise ParameterError(f"ControllerSettings.delay_contrast must be finite and > 1, got {self.delay_contrast!r}")
        if self.tau_limits is not None:
            lim = np.asarray(self.tau_limits, dtype=np.float64)
            if lim.shape != (8,) or not np.all(np.isfinite(lim)) or np.any(lim <= 0):
                raise ParameterError(f"ControllerSettings.tau_limits must be 8 positive values [N m], got {self.tau_limits!r}")
            object.__setattr__(self, "tau_limits", tuple(float(x) for x in lim))
        if self.ground not in GROUND_MODELS:
            raise ParameterError(f"ControllerSettings.ground must be one of {GROUND_MODELS}, got {self.ground!r}")
        if isinstance(self.ground_stances, bool) or not isinstance(self.ground_stances, int) or self.ground_stances < 1:
            raise ParameterError(f"ControllerSettings.ground_stances must be an integer >= 1, got {self.ground_stances!r}")
        if (isinstance(self.roughness_stances, bool) or not isinstance(self.roughness_stances, int)
                or self.roughness_stances < 1):
            raise ParameterError(
                f"ControllerSettings.roughness_stances must be an integer >= 1, got {self.roughness_stances!r}")
        est = self.spring_adaptation_parameters
        if (isinstance(est, str) or not est or any(p not in SPRING_PARAMETERS for p in est)
                or len(set(est)) != len(est)):
            raise ParameterError(f"ControllerSettings.spring_adaptation_parameters must be a non-empty subset of "
                                 f"{SPRING_PARAMETERS}, got {est!r}")
        object.__setattr__(self, "spring_adaptation_parameters", tuple(est))
        if not isinstance(self.spring_matching, bool):
            raise ParameterError(f"ControllerSettings.spring_matching must be True or False, got {self.spring_matching!r}")

    def swing_for(self, energy: float) -> SwingSettings:
        """The swing settings at E^d = ``energy`` [J] (the schedule's, or the fixed ones)."""
        if self.swing_schedule is None:
            return self.swing
        s = self.swing_schedule(float(energy))
        if not isinstance(s, SwingSettings):
            raise ParameterError(f"swing_schedule({energy!r}) must return SwingSettings, got {type(s).__name__}")
        return s


def _field_names(cls: type) -> set[str]:
    return {f.name for f in fields(cls)}


def with_overrides(settings: ControllerSettings, overrides: dict[str, Any]) -> ControllerSettings:
    """A copy of ``settings`` with some values changed, by group or by field name, nested or dotted.

    Keys: a group (``"contact"``, ``"swing"``, ``"qp"``, ``"mode"``, ``"energy"``) with a dict of its fields;
    ``"swing_reflexes"`` with a dict by reflex name (``None`` / ``False`` removes it, ``True`` adds it, a dict
    changes some of its fields: :func:`~wbc_modes.control.swing.reflexes.reflexes_with`) or a tuple of settings;
    a field of one of those groups (``force_threshold``, ``kp``, ``mu``, ``K``, ``ramp_per_stride``, ...);
    ``fz_min``/``mu``/``save_dir``/... of the QP (``qp_save_dir`` too); a top-level field (``joint_friction``,
    ``tau_limits``, ``swing_schedule`` — ``None`` switches the schedule off).  Swing fields
    apply on top of the schedule: the overridden values hold at every energy.

    Every key may be dotted (:mod:`wbc_modes.overrides`, the syntax of ``--set`` and of the sweep specs):
    ``{"swing.kp": 6.0}`` is ``{"swing": {"kp": 6.0}}``, and a reflex is reached through the swing group too,
    ``{"swing.scuff.factor": 2}`` (= ``{"swing_reflexes": {"scuff": {"factor": 2}}}``), ``{"swing.scuff": None}``
    removes it.

    Raises:
        ParameterError: an unknown key (named, with its close matches and the known ones) or a value a group's
            validation refuses; nothing is applied then.
    """
    groups: dict[str, type] = {"contact": ContactSettings, "swing": SwingSettings, "qp": QPSettings,
                               "mode": ModeGains, "energy": EnergySchedule}
    overrides = nest(dict(overrides))
    swing_group = overrides.get("swing")
    if isinstance(swing_group, dict):  # swing.<reflex>: the swing's reflexes by name
        reflexes = {k: swing_group[k] for k in swing_group if k in known_reflexes()}
        if reflexes:
            overrides["swing"] = {k: v for k, v in swing_group.items() if k not in reflexes}
            given = overrides.get("swing_reflexes") or {}
            if not isinstance(given, dict):
                raise ParameterError("swing reflexes given both as a tuple (swing_reflexes) and by name (swing.<name>)")
            overrides["swing_reflexes"] = merge(reflexes, given)
            if not overrides["swing"]:
                del overrides["swing"]
    per_group: dict[str, dict[str, Any]] = {g: {} for g in groups}
    top: dict[str, Any] = {}
    top_fields = _field_names(ControllerSettings) - set(groups)
    for key, value in overrides.items():
        if key in groups:
            if not isinstance(value, dict):
                raise ParameterError(f"override {key!r} must be a dict of {groups[key].__name__} fields, got {value!r}")
            per_group[key].update(value)
            continue
        name = "save_dir" if key == "qp_save_dir" else key
        owners = [g for g, cls in groups.items() if name in _field_names(cls)]
        if key == "swing_path" and isinstance(value, (dict, bool)):  # {field: value} or true: the default path
            value = (PathSettings(**value) if isinstance(value, dict) else PathSettings()) if value is not False else None
        if key == "landing_pitch" and isinstance(value, (dict, bool)):  # {field: value} on top, true: the default
            base_lp = settings.landing_pitch if settings.landing_pitch is not None else LandingPitchSettings()
            value = (replace(base_lp, **value) if isinstance(value, dict) else LandingPitchSettings()) \
                if value is not False else None
        if key == "swing_reflexes" and isinstance(value, dict):  # by name, on top of the settings' reflexes
            value = reflexes_with(settings.swing_reflexes, value)
        if key in top_fields:
            top[key] = value
        elif owners:
            per_group[owners[0]][name] = value
        else:
            known = top_fields | set(groups) | set().union(*(_field_names(c) for c in groups.values()))
            raise unknown_key("controller setting", key, known)
    new: dict[str, Any] = dict(top)
    for g, vals in per_group.items():
        if vals:
            for k in vals:
                if k not in _field_names(groups[g]):
                    extra = set(known_reflexes()) if g == "swing" else set()
                    raise unknown_key(f"{groups[g].__name__} field", k, _field_names(groups[g]) | extra)
            new[g] = replace(getattr(settings, g), **vals)
    out = replace(settings, **new)
    swing_over = per_group["swing"]
    base = out.swing_schedule
    if swing_over and base is not None:
        out = replace(out, swing_schedule=_Overridden(base, swing_over))
    return out


class _Overridden:
    """A swing schedule with some fields held fixed (see :func:`with_overrides`)."""

    def __init__(self, base: SwingSchedule, values: dict[str, Any]) -> None:
        self.base, self.values = base, dict(values)
        replace(SwingSettings(), **self.values)  # validate now

    def __call__(self, energy: float) -> SwingSettings:
        return replace(self.base(energy), **self.values)

    def bind(self, robot: Any, gaits: Any) -> _Overridden:
        """The same overrides on the base schedule bound to a robot (see :func:`bind_schedule`)."""
        return _Overridden(bind_schedule(self.base, robot, gaits), self.values)

    def __repr__(self) -> str:
        return f"{getattr(self.base, '__name__', self.base)!r} with {self.values}"


def bind_schedule(schedule: SwingSchedule | None, robot: Any, gaits: Any) -> SwingSchedule | None:
    """``schedule`` made for a robot: a schedule with a ``bind(robot, gaits)`` method (the physics one, whose
    settings follow from the robot's plans and legs) returns its bound copy; any other schedule is returned as is.

    Args:
        schedule: A swing schedule or None.
        robot: The controller's :class:`~wbc_modes.robot.model.RobotModel`.
        gaits: The controller's :class:`~wbc_modes.gaits.GaitLibrary`.
    """
    bind = getattr(schedule, "bind", None)
    return bind(robot, gaits) if callable(bind) else schedule
