"""Trot and pronk presets of the whole-body controller.

``trot()`` and ``pronk()`` — the defaults — take their swing settings from physics: each energy's plan and the
robot's legs (:class:`PhysicsSwingSchedule`, :mod:`wbc_modes.control.swing.design`; no constant keyed to an
energy, the same rules for any robot).  ``trot_anchored()`` / ``pronk_anchored()`` keep the schedules measured on
the paper's robot at 10 J and 14 J (:func:`trot_swing`, :func:`pronk_swing`; the rationale of each number is the
measurement noted next to it).  Every preset measures the ground from its stance feet (``ControllerSettings.ground``).
:func:`preset` picks one by name and scales its forces to a robot (:func:`for_robot`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from .qp import QPSettings
from .settings import (
    PITCH_DAMPING_RATIO,
    SPRING_ADAPTATION_WINDOW,
    ContactSettings,
    ControllerSettings,
    LandingPitchSettings,
    ModeGains,
    SwingSettings,
)
from .swing.design import SwingDesign
from .swing.reflexes import DEFAULT_REFLEXES

__all__ = [
    "PAPER_WEIGHT",
    "PITCH_DAMPING_RATIO",
    "PRESETS",
    "PRONK_SHORT_FLIGHT_ENERGY",
    "SPRING_ADAPTATION_WINDOW",
    "VARIANTS",
    "PhysicsSwingSchedule",
    "for_robot",
    "preset",
    "pronk",
    "pronk_active_pitch",
    "pronk_anchored",
    "pronk_physics",
    "pronk_swing",
    "trot",
    "trot_anchored",
    "trot_physics",
    "trot_swing",
]

#: Pronk: below this E^d [J] the planned flight is too short for the long-flight swing (all four legs must swing
#: within it) and :func:`pronk_swing` uses the short-flight rules (measurements: docs/guides/results.md).
PRONK_SHORT_FLIGHT_ENERGY = 11.5  # [J]

#: The pronk's pitch-rate decay per planned stance (``ModeGains.pitch_rate_decay``): D_φφ = ln(1/ρ) / t_stance(E^d),
#: so that a pitch-rate error decays to ρ within every stance whatever its length (the paper's fixed D_φφ = 30 s⁻¹
#: leaves a few per cent after the pronk's short stances, which the passive pitch motion builds on from stride
#: to stride).  ρ = 0.01 is what the paper's D gives its 14 J trot; the trot keeps the fixed D (its longer stances
#: already decay).  Measurements: docs/guides/results.md.
PITCH_RATE_DECAY = 0.01


def trot_swing(energy: float) -> SwingSettings:
    """Trot swing settings at E^d (interpolated between 10 J and 14 J, clamped); paper PD gains: the schedule
    measured on the paper's robot (the ``anchored`` preset; the measurements: docs/guides/results.md).

    * Leg retraction grows with speed (foot speed at impact ∝ ẋ).
    * From 12 J the swing targets are rate-limited: the reaction of a fast tuck pitches the trunk in flight.
    * Tuck / sweep lengths as long as the ground allows (the swing pair's springs are compressed whenever its legs
      are short), shorter at 14 J where the trunk sits lower.
    """
    s = float(np.clip((energy - 10.0) / 4.0, 0.0, 1.0))
    return SwingSettings(
        retraction_rate=2.0 + s * 3.0,  # [rad/s]
        retraction_max=0.25,  # [rad]
        target_rate=10.0 if energy >= 12.0 - 1e-9 else math.inf,  # [rad/s]
        tuck_length=0.15 - 0.04 * s,  # [m]
        sweep_length=0.15 - 0.03 * s,  # [m]
    )


def pronk_swing(energy: float) -> SwingSettings:
    """Pronk swing settings at E^d (two regimes, split at :data:`PRONK_SHORT_FLIGHT_ENERGY`).

    All four legs swing together, so they travel from -α_atk to +α_atk within the flight itself.

    Long flights (above the threshold): the trot's lengths and retraction, a stiffer swing PD than the paper's (the
    legs must reach p_atk within the flight), targets rate-limited, short sweep until the apex, then extend.

    Short flights (below; the trunk rises < 1 mm): a fast PD that swings the legs within the flight, no retraction
    or rate limit, each leg extended once within a tolerance of its attack angle to an attack length fitted to
    the hips' height.  The measurements that chose the numbers: docs/guides/results.md.
    """
    if energy < PRONK_SHORT_FLIGHT_ENERGY:
        return SwingSettings(kp=30.0, kv=0.2, retraction_rate=0.0, retraction_max=0.25, target_rate=math.inf,
                             tuck_length=0.15, sweep_length=0.17, extend_angle_tol=0.05, fit_attack_length=0.0)
    kp = 7.0 + 3.0 * float(np.clip(energy - 12.0, 0.0, 1.0))
    return replace(trot_swing(energy), kp=kp, kv=0.1, target_rate=15.0)


def _qp_for(contact: ContactSettings) -> QPSettings:
    """The QP's bounds from the contact settings: μ = 0.8 (§VI-A margin) and a minimum normal force equal to the
    contact threshold δ_z.

    A foot counts as loaded above δ_z, and the planned touch-down lies where the springs' normal force rises
    from zero (eq. 15), so demanding more than δ_z makes the stance motors push the trunk while the feet load
    and unload (measurements: docs/guides/results.md).
    """
    return QPSettings(mu=0.8, fz_min=contact.force_threshold)


#: What the anchored presets leave out of the defaults (they were measured before these were added): no flight
#: rule, no single support, the model's springs as they are, the paper's fixed pitch stiffness, no reflexes.
_ANCHORED_CONTACT: dict[str, Any] = {"takeoff_apex_margin": None, "single_support_after": None}
_ANCHORED: dict[str, Any] = {"spring_adaptation": 0.0, "delay_adaptation": False,
                             "mode": ModeGains(pitch_damping_ratio=None)}


def trot_anchored() -> ControllerSettings:
    """The trot with the swing schedule measured at 10 / 14 J (:func:`trot_swing`): the paper's per-foot phase
    rule with the stretch rule; QP bounds from the contact threshold; none of the additions of
    :func:`trot_physics` (``_ANCHORED``)."""
    contact = ContactSettings(contact_rule="per_foot", stretch_margin=0.0, **_ANCHORED_CONTACT)
    return ControllerSettings(gait="trot", contact=contact, swing_schedule=trot_swing, qp=_qp_for(contact),
                              **_ANCHORED)


def pronk_anchored() -> ControllerSettings:
    """The pronk with the swing schedule measured at 10 / 14 J (:func:`pronk_swing`, two regimes): per-end forces,
    no stretch rule (four legs at different lengths misfire it), and the take-off when the passive ground forces
    leave the feasible set (eq. 15 on the robot); none of the additions of :func:`pronk_physics`."""
    contact = ContactSettings(contact_rule="per_end", stretch_margin=None, takeoff_feasibility=True,
                              **_ANCHORED_CONTACT)
    return ControllerSettings(gait="pronk", contact=contact, swing_schedule=pronk_swing, qp=_qp_for(contact),
                              **_ANCHORED)


class PhysicsSwingSchedule:
    """``E^d -> SwingSettings`` from the plan of each energy and the robot's geometry
    (:func:`wbc_modes.control.swing.design.swing_settings_from_plan`; no constants keyed to energies).

    The plans come from a gait library, the leg inertia from a robot's Pinocchio model: the paper robot's (at
    the QP's μ) until :meth:`bind` gives another (the controller binds its schedule to its own robot); both are
    built on the first call and the settings cached per energy.

    Args:
        gait: ``"trot"`` or ``"pronk"``.
        design: The chosen clearance, damping and factors.
        mu: Friction coefficient of the plans.
        overrides: SwingSettings fields set on top of the design (e.g. ``{"clearance": 0.02}``: C's
            clearance-following lengths).
        robot: The :class:`~wbc_modes.robot.model.RobotModel` whose legs set the gains (default: the paper's).
        gaits: The :class:`~wbc_modes.gaits.GaitLibrary` whose plans set the lengths (default: the paper's).
    """

    def __init__(self, gait: str, design: SwingDesign | None = None, mu: float = 0.8,
                 overrides: dict[str, object] | None = None, robot: object = None, gaits: object = None) -> None:
        self.gait, self.design, self.mu = gait, design if design is not None else SwingDesign(), float(mu)
        self.overrides = dict(overrides or {})
        self._cache: dict[float, SwingSettings] = {}
        self._robot, self._lib = robot, gaits
        self._geometry: object = None
        self._springs: object = None  # the robot's springs, built once (SwingDesign.hold = "least_torque")
        replace(SwingSettings(), **self.overrides)  # validate now

    def with_design(self, design: SwingDesign) -> PhysicsSwingSchedule:
        """The same schedule (robot, plans, overrides) with another design."""
        return PhysicsSwingSchedule(self.gait, design, self.mu, self.overrides, robot=self._robot, gaits=self._lib)

    def for_delay(self, ticks: int) -> PhysicsSwingSchedule:
        """The same schedule with the swing PD designed for a loop delay of ``ticks`` (``SwingDesign.delay_ticks``:
        the controller's tick plus the actuation's; the controller calls it with its delay estimate)."""
        return self.with_design(replace(self.design, delay_ticks=int(ticks)))

    def bind(self, robot: object, gaits: object) -> PhysicsSwingSchedule:
        """The same design for another robot and gait library (the whole-body controller binds its schedule to
        its own robot and library: the plans and legs the settings follow from are then that robot's)."""
        return PhysicsSwingSchedule(self.gait, self.design, self.mu, self.overrides, robot=robot, gaits=gaits)

    def __call__(self, energy: float) -> SwingSettings:
        key = round(float(energy), 9)
        if key not in self._cache:
            from ..gaits import paper_library
            from ..robot.model import RobotModel
            from .swing.design import SwingGeometry, swing_settings_from_plan

            if self._geometry is None:  # unbound: the paper's robot and library
                if self._lib is None:
                    self._lib = paper_library(self.mu)
                self._geometry = SwingGeometry.of(self._robot if self._robot is not None  # type: ignore[arg-type]
                                                  else RobotModel("elastic_quadruped"))
            gm = self._lib[self.gait]  # type: ignore[index]
            if self.design.hold == "least_torque" and self._springs is None:  # the robot's springs set the hold
                from ..robot.springs import JointSprings

                desc = getattr(self._robot, "desc", None)
                self._springs = JointSprings(desc if desc is not None else RobotModel("elastic_quadruped").desc)
            s = swing_settings_from_plan(gm.planner.touchdown(key), gm.model, self._geometry, self.gait,  # type: ignore[arg-type]
                                         self.design, springs=self._springs)
            self._cache[key] = replace(s, **self.overrides)
        return self._cache[key]

    def __repr__(self) -> str:
        robot = getattr(getattr(self._robot, "desc", None), "name", "elastic_quadruped")
        return f"PhysicsSwingSchedule({self.gait!r}, {self.design!r}, overrides={self.overrides}, robot={robot!r})"


def trot_physics(design: SwingDesign | None = None, **overrides: object) -> ControllerSettings:
    """The trot with its swing settings from physics (:class:`PhysicsSwingSchedule`, ``design`` and SwingSettings
    ``overrides``), its QP and mode settings as :func:`trot_anchored` (the paper's fixed D: see
    :data:`PITCH_RATE_DECAY`) and the springs' k_α, k_r and r0 estimated on line (:data:`SPRING_ADAPTATION_WINDOW`).

    Contact: the paper's per-foot rule with two additions for uneven ground (``ContactSettings``,
    :mod:`wbc_modes.control.phase.estimator`).  **A take-off needs a flight** (``takeoff_apex_margin`` = 0: no stance
    ends by the stretch or per-foot force rule while the trunk's ballistic apex is below the plan's touch-down height
    and a foot still pushes) and **single support** (``single_support_after`` = the take-off block, the impact's
    bounce time: a foot of the pair loaded that long alone starts the stance on it, the late leg searches and
    joins; within the block a foot that bounces off leaves the contact set).  Either alone was not enough: on the
    5 mm height field the 14 J trot held 26 of seeds 5–64 with neither, 44 with the flight rule, which dropped it
    on the +2 cm step (a landing whose second foot never loaded) and at μ = 0.4; with both 54 of 60, the step
    and μ = 0.4 held.  On level ground neither fires after the start (docs/robustness_notes.md).  Its pitch error is
    critically damped (:data:`~wbc_modes.control.settings.PITCH_DAMPING_RATIO`).  Everything but the gait, its
    phase rule, the swing schedule and the reflexes is the settings' class defaults."""
    contact = ContactSettings(contact_rule="per_foot", stretch_margin=0.0)
    return ControllerSettings(gait="trot", contact=contact, qp=_qp_for(contact),
                              swing_schedule=PhysicsSwingSchedule("trot", design, overrides=overrides),
                              swing_reflexes=DEFAULT_REFLEXES)


def pronk_physics(design: SwingDesign | None = None, **overrides: object) -> ControllerSettings:
    """The pronk with its swing settings from physics (one extension rule for short and long flights) and its
    pitch damping from the plan's stance (:data:`PITCH_RATE_DECAY`) and the springs' k_α, k_r and r0 estimated on
    line (:data:`SPRING_ADAPTATION_WINDOW`).  An end that lands and bounces off before the other end lands still
    counts for the touch-down within the impact's bounce time (``touchdown_window`` = ``takeoff_block``): on rough
    ground the ends can land one after the other without ever being loaded together, and the group's legs
    would stay in flight control, pushing.  An end loaded alone for the take-off block starts the stance on its
    feet (``single_support_after`` = ``takeoff_block``, as the trot's; the other end searches and joins): the 14 J
    pronk's front feet landing on the edge of a 2 cm step up while the hind end never reached the lower level
    were held at the attack length under the flight PD and the trunk vaulted over them; with the stance on them
    it crosses, and the 10 J pronk holds 25 of 25 seeds of the 5 mm height field (23 without; the 14 J 21 of
    25 either way).  On level ground it never fires (docs/robustness_notes.md).  No flight rule
    (``takeoff_apex_margin`` = ``None``) and the paper's pitch stiffness; the rest are the class defaults.

    On a robot whose legs' swing in flight turns its trunk (its description's ``gait.landing_pitch``,
    :func:`for_robot`) the trunk lands level (``landing_pitch``, :mod:`wbc_modes.control.landing`).  Not on the
    paper's robot: there it halves the pitch on level ground but slows the commanded pronk → trot switch
    (docs/guides/robots.md)."""
    c0 = ContactSettings()
    contact = ContactSettings(contact_rule="per_end", stretch_margin=None, takeoff_feasibility=True,
                              touchdown_window=c0.takeoff_block, takeoff_apex_margin=None,
                              single_support_after=c0.takeoff_block)
    return ControllerSettings(gait="pronk", contact=contact, qp=_qp_for(contact),
                              swing_schedule=PhysicsSwingSchedule("pronk", design, overrides=overrides),
                              swing_reflexes=DEFAULT_REFLEXES,
                              mode=ModeGains(pitch_rate_decay=PITCH_RATE_DECAY, pitch_damping_ratio=None))


def trot() -> ControllerSettings:
    """The default trot: :func:`trot_physics` with the default :class:`~wbc_modes.control.swing.design.SwingDesign`."""
    return trot_physics()


def pronk() -> ControllerSettings:
    """The default pronk: :func:`pronk_physics` with the default design."""
    return pronk_physics()


def pronk_active_pitch() -> ControllerSettings:
    """The default pronk with its pitch tracked without the passive pitch motion (``QPSettings.passive_axes`` =
    (x, z passive, φ not)) and the pitch error critically damped (:data:`PITCH_DAMPING_RATIO`; K_φφ follows the
    plan's D_φφ).

    The pronk's mode does not move in pitch (φ ≡ 0 on its eigenmanifold), so its pitch acceleration is 0 and the
    wrench of eq. (17) is the whole pitch target, I_b φ̈ = w_φ: the motors cancel the pitch moment of the springs.
    On level ground that moment is small (the full robot's legs); on uneven ground the feet stand at different
    heights, the two ends' springs are loaded unequally, and their moment is a disturbance eq. (17)'s PD sees only
    through the rate it has built.  Not the default (the measurements: docs/guides/results.md); every committed
    report is of :func:`pronk`."""
    base = pronk_physics()
    return replace(base, qp=replace(base.qp, passive_axes=(True, True, False)),
                   mode=replace(base.mode, pitch_damping_ratio=PITCH_DAMPING_RATIO))


#: Preset factories by gait name (the defaults).
PRESETS = {"trot": trot, "pronk": pronk}
#: Preset factories by gait and variant: ``"default"`` and ``"physics"`` (swing settings from physics: what
#: :data:`PRESETS` gives), ``"anchored"`` (the schedules measured at 10 / 14 J on the paper's robot); the pronk's
#: ``"active_pitch"`` (:func:`pronk_active_pitch`).
VARIANTS = {
    "trot": {"default": trot, "physics": trot_physics, "anchored": trot_anchored},
    "pronk": {"default": pronk, "physics": pronk_physics, "anchored": pronk_anchored, "active_pitch": pronk_active_pitch},
}


def preset(gait: str, variant: str = "default", robot: object = None) -> ControllerSettings:
    """The preset of ``gait`` (``"trot"`` or ``"pronk"``) in ``variant`` (see :data:`VARIANTS`), made for
    ``robot`` (a :class:`~wbc_modes.robot.model.RobotModel`; ``None``: the paper's robot) by :func:`for_robot`."""
    from ..errors import ParameterError

    if gait not in PRESETS:
        raise ParameterError(f"no preset for gait {gait!r}; expected one of {sorted(PRESETS)}")
    if variant not in VARIANTS[gait]:
        raise ParameterError(f"no preset variant {variant!r} for {gait!r}; expected one of {sorted(VARIANTS[gait])}")
    s = VARIANTS[gait][variant]()
    return s if robot is None else for_robot(s, robot)


#: The presets' force thresholds are set for the paper's robot, of this weight [N] (4.53 kg).
PAPER_WEIGHT = 4.53 * 9.81


def for_robot(settings: ControllerSettings, robot: object) -> ControllerSettings:
    """``settings`` (measured on the paper's robot) made for another robot: its swing hold (its description's
    ``gait.swing_hold``, :class:`~wbc_modes.control.swing.design.SwingDesign` ``hold``), its take-off rules
    (``gait.takeoff_feasibility``: also the take-off when the passive ground forces leave the feasible set,
    ``ContactSettings.takeoff_feasibility``, in every gait), its landing (``gait.landing_pitch``: the pronk lands
    its trunk level, ``ControllerSettings.landing_pitch``) and its weight: the contact threshold δ_z
    and the QP's normal-force bounds are forces that the presets set against the paper robot's weight
    (:data:`PAPER_WEIGHT`; δ_z = 5 N is 11 % of it), so they scale by ``m g / PAPER_WEIGHT`` (≈ 1 for the
    paper's robot: its URDF's 4.53 kg).  Times, gains in 1/s², angles and lengths stay.

    Args:
        settings: Controller settings.
        robot: A :class:`~wbc_modes.robot.model.RobotModel` (its total mass and gravity).
    """
    gait = getattr(getattr(robot, "desc", None), "gait", {})
    hold = gait.get("swing_hold")
    sched = settings.swing_schedule
    if hold is not None and isinstance(sched, PhysicsSwingSchedule) and sched.design.hold != hold:
        settings = replace(settings, swing_schedule=sched.with_design(replace(sched.design, hold=hold)))
    if gait.get("takeoff_feasibility") and not settings.contact.takeoff_feasibility:  # eq. (15) on the robot
        settings = replace(settings, contact=replace(settings.contact, takeoff_feasibility=True))
    if gait.get("landing_pitch") and settings.gait == "pronk" and settings.landing_pitch is None:  # lands level
        settings = replace(settings, landing_pitch=LandingPitchSettings())
    scale = float(robot.total_mass) * float(robot.gravity_acc) / PAPER_WEIGHT  # type: ignore[attr-defined]
    if abs(scale - 1.0) < 1e-9:
        return settings
    c, q = settings.contact, settings.qp
    fz_max = q.fz_max * scale if math.isfinite(q.fz_max) else q.fz_max
    return replace(settings, contact=replace(c, force_threshold=c.force_threshold * scale),
                   qp=replace(q, fz_min=q.fz_min * scale, fz_max=fz_max))
