"""Swing settings from physics: the plan of each energy and the robot's geometry (paper §VI-B, eq. 19).

Instead of constants keyed to energies, every :class:`~wbc_modes.control.settings.SwingSettings` entry follows
from the gait plan (eq. 15: touch-down state, t_stance, t_flight, speed) and the legs:

* **Hip heights.**  The reduced model's stance (eq. 7) is integrated from the planned touch-down state over
  t_stance (:func:`stance_hip_heights`); the swing legs' hips ride at these heights while the other group is in
  stance, and at ≈ the take-off height in flight.  On the full robot the trunk stands a foot radius ρ higher
  and a foot's lowest point is ``z_hip − r cos α − ρ``, so a foot clears the ground by c at
  ``r ≤ (z_red − c) / cos α`` with z_red the reduced model's hip height.
* **Lengths.**  The swing leg passes under its hip (α = 0) during the other group's stance at the lowest hip
  height: ``sweep_length = z_red,min − c``; the tuck passes under the hip in the flight after lift-off at the
  take-off height: ``tuck_length = z_TO − c`` (both at most the attack length: a leg is never commanded longer
  than it lands).  The clearance c is the one number chosen (default :data:`DEFAULT_CLEARANCE`).
* **Retraction** (ground-speed matching): a leg sweeping back at ω lands with the foot's horizontal speed
  ``ẋ − ω r cos α``; ``retraction_rate = κ ẋ_TD / (r_atk cos α_atk)`` with κ the matched fraction, and the lead
  ``retraction_max`` is what the leg covers at that rate within its response time 1/ω_n (it cannot follow a
  faster target anyway).  κ = 0.7 for the pronk, 0 for the trot (:data:`RETRACTION_MATCH`: a retracting trot
  leg lands early and short).
* **PD gains** from the leg's inertia (Pinocchio: the largest eigenvalue I_leg of the swing leg's 2 × 2
  joint-space inertia at the attack configuration) and the time the motion has, T (trot: the sweep over the
  other pair's stance, t_stance; pronk: the whole swing within the flight, t_flight): the closed-loop leg's
  natural period equals T, ``ω_n = 2π / T``, ``K_p = I_leg ω_n²``, ``K_v = 2 ζ I_leg ω_n`` (ζ = 0.7), with
  K_p at most ``τ_max / Δq`` (the torque limit over the swing's angle 2 α_atk: the PD does not saturate) and
  K_v at most :func:`damping_bound` of the leg's fastest mode (``I_min / Δt``: stable with one tick of delay);
* **Rate limit**: the targets move no faster than twice the swing's mean rate, ``2 · 2 α_atk / T`` (a smooth
  minimum-jerk swing peaks at 1.875 × its mean rate);
* **Pronk extension**: extend a leg from the sweep to the attack configuration when the predicted time to
  touch-down equals its extension time ``t_ext = π / ω_n`` (half a natural period), and only once it has
  swung to within ``extend_angle_tol`` = 0.1 α_atk of α_atk (its last tenth; short flights: the time rule holds
  from lift-off and the angle rule decides; long flights: the time rule does), with the attack length fitted
  to the hips' height plus ``attack_fit_margin`` (default 0: a margin lands the legs compressed off the plan,
  and the stance motors then carry what the springs should).
* **Following the ground** (``SwingSettings.clearance``): instead of fixed tuck / sweep lengths each swing
  leg is commanded at every tick the longest length that clears the ground by c from its hip's height
  at its current angle — the radial springs are compressed only as far and for as long as the clearance needs.
* **Scuff reflex** (:class:`~wbc_modes.control.swing.reflexes.ScuffReflex`: a lift of ``factor`` · c): the soft
  swing PD (ω_n = 2π/T) lags the ground-following target by ≈ 2ζ/ω_n, so the designed clearance shrinks when the
  hips are lowest and a plant that differs from the model drags a swing foot.  A retracting / sweeping foot that
  senses a normal force above δ_z, or that is *blocked* (pushed back by more than its normal force plus δ_z:
  more than level ground's friction, μ ≤ ``blocked_ratio`` = 1, can push; a riser pushes a foot back, not up),
  clears the ground by 2c while it stays loaded; a blocked one keeps its angle while it lifts
  (``ScuffSettings.hold``: lift, then swing on).  On the nominal gaits it acts only for a few ticks at lift-off.
* **Late touch-down search** (:class:`~wbc_modes.control.swing.reflexes.LateSearch`: longest length L = l1 + l2 −
  ``length_margin``, rate (L − r_atk) ω_n): the group touches down only once all its feet are loaded; an end
  whose feet sense nothing while another scheduled foot is down (a step down, a hollow, a trunk pitched by an
  early front contact) reaches for the ground, its attack length growing to the longest within one response
  time of the PD, and the searched length is held until the touch-down.
* **Roughness margin** (:class:`~wbc_modes.control.swing.reflexes.RoughnessMargin`, ``factor`` = 3): the ground
  estimate measures how well it predicted the recent footholds
  (:attr:`~wbc_modes.control.estimation.ground.GroundEstimate.roughness`, the RMS error over the last 4 stances'
  footholds) and the ground-following lengths clear the ground by c + 3 × that, three standard deviations of a random
  ground's heights about the line.  On level ground and on a slope it reads almost nothing.
* **Rough-ground lift** (:class:`~wbc_modes.control.swing.reflexes.RoughLift`, at one foot radius ρ): on ground
  whose roughness margin exceeds ρ — bumps the foot's own rounding no longer rides over — a *shortening* knee
  target is not rate-limited: the leg shortens at the PD's pace (a rate-limited leg strikes the faces ahead of
  it after a low take-off); the rate limit keeps acting on the hips and on extension.
* **Disturbance observer** (``SwingSettings.observer_time_constant``, :mod:`wbc_modes.control.estimation.observer`;
  opt-in, 0 here): the swing torque minus the joint torque the model does not explain; under an actuation
  delay the delayed torques look like a disturbance, so it is not the default.

The measurements that chose these rules and numbers (and the variants measured and not taken) are in the
results guide (docs/guides/results.md, "Why the swing design is what it is").

The bounds of a swing's spring and motor work (:func:`swing_spring_bound`, :func:`quasi_static_swing_work`)
are in :mod:`wbc_modes.control.swing.bounds`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ...errors import ParameterError
from .._checks import _bools
from .settings import LENGTH_MARGIN, SwingSettings

if TYPE_CHECKING:  # pragma: no cover
    from ...gait_plan import GaitPlan
    from ...reduced.model import ReducedModel
    from ...robot.model import RobotModel
    from ...robot.springs import JointSprings

__all__ = [
    "DEFAULT_CLEARANCE",
    "RETRACTION_MATCH",
    "SWING_REACH_FRACTION",
    "SwingDesign",
    "SwingGeometry",
    "clearance_length",
    "damping_bound",
    "least_torque_hold_angle",
    "stance_hip_heights",
    "swing_settings_from_plan",
]

Array = NDArray[np.float64]

#: Foot clearance of the swing legs over the ground [m] (the foot sphere's lowest point).
DEFAULT_CLEARANCE = 0.02

#: κ of each gait (ground-speed matching by leg retraction): the trot's retracting legs land early and short and
#: pitch it at the top of the range, so it does not retract; the pronk's legs swing within the flight and need it
#: (measurements: docs/guides/results.md).
RETRACTION_MATCH = {"trot": 0.0, "pronk": 0.7}


#: Hip-to-foot length of the typical swing configuration the leg inertia is taken at, over the leg's reach
#: (0.19 m of the paper robot's 0.24 m: about its attack lengths, 0.19–0.20 m at 9.5–14 J).
SWING_REACH_FRACTION = 0.19 / 0.24


@dataclass(frozen=True)
class SwingGeometry:
    """What the swing design needs of the robot.

    Attributes:
        l1, l2: Thigh and shank lengths [m].
        hip_x: Half the hip spacing a [m].
        foot_radius: ρ [m].
        leg_inertia: Largest eigenvalue of a swing leg's 2 × 2 joint-space inertia at a typical swing
            configuration [kg m²].
        tau_max: Smallest joint torque limit [N m].
        leg_inertia_min: Smallest eigenvalue of the leg's joint-space inertia at its longest swing length, the
            reach minus :data:`LENGTH_MARGIN` (the leg's fastest mode, mostly the knee; it shrinks as the leg
            stretches: on the paper's robot 3.2e-4 kg m² at 0.10 m, 2.3e-4 at 0.19 m, 1.7e-4 at 0.22 m)
            [kg m²]; ``None``: ``leg_inertia``.
    """

    l1: float  # [m]
    l2: float  # [m]
    hip_x: float  # [m]
    foot_radius: float  # [m]
    leg_inertia: float  # [kg m²]
    tau_max: float  # [N m]
    leg_inertia_min: float | None = None  # [kg m²]

    def __post_init__(self) -> None:
        if self.leg_inertia_min is None:
            object.__setattr__(self, "leg_inertia_min", self.leg_inertia)
        for name in ("l1", "l2", "hip_x", "leg_inertia", "tau_max", "leg_inertia_min"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(f"SwingGeometry.{name} must be finite and > 0, got {v!r}")
        if not (math.isfinite(self.foot_radius) and self.foot_radius >= 0):
            raise ParameterError(f"SwingGeometry.foot_radius must be >= 0, got {self.foot_radius!r}")

    @classmethod
    def of(cls, robot: RobotModel, alpha: float = 0.4, r: float | None = None) -> SwingGeometry:
        """From a Pinocchio robot model: leg inertia of the first leg at polar (α, r) (trunk level).

        ``r`` defaults to :data:`SWING_REACH_FRACTION` of the leg's reach l1 + l2 (0.19 m on the paper's robot);
        the smallest eigenvalue is taken at the reach minus :data:`LENGTH_MARGIN`.
        """
        desc = robot.desc
        leg = desc.leg_names[0]
        l1, l2 = robot.legs[leg].lengths
        if r is None:
            r = SWING_REACH_FRACTION * float(l1 + l2)
        q = np.concatenate([[0.0, 0.3, 0.0], np.array(desc.q_fix_joints(), dtype=np.float64)])
        i = list(desc.joint_names).index(desc.legs[leg].hip)
        q[3 + i:5 + i] = robot.leg_configuration(leg, alpha, r)
        M = robot.mass_matrix(q)[3 + i:5 + i, 3 + i:5 + i]
        q[3 + i:5 + i] = robot.leg_configuration(leg, alpha, float(l1 + l2) - LENGTH_MARGIN)
        M_long = robot.mass_matrix(q)[3 + i:5 + i, 3 + i:5 + i]
        lim = desc.torque_limit_vector()
        return cls(l1=float(l1), l2=float(l2), hip_x=float(robot.hip_offset), foot_radius=float(desc.foot_radius),
                   leg_inertia=float(np.linalg.eigvalsh(M)[-1]), tau_max=float(np.min(lim)),
                   leg_inertia_min=float(np.linalg.eigvalsh(M_long)[0]))


@dataclass(frozen=True)
class SwingDesign:
    """The few chosen numbers of the physics design (everything else follows from the plan).

    Attributes:
        clearance: Foot clearance c [m].
        zeta: Damping ratio of the swing PD.
        retraction_match: κ, the fraction of the touch-down speed matched by leg retraction; ``None``: the
            gait's (:data:`RETRACTION_MATCH`).
        attack_fit_margin: Pronk: each end's attack length is fitted to reach this far below the ground from
            the hips' current height (``SwingSettings.fit_attack_length``) [m].
        rate_factor: Rate limit over the swing's mean rate.
        min_length_margin: Commanded lengths stay this far above |l1 − l2| (reach) [m].
        extend_fraction: Pronk: a leg extends only in the last this fraction of its swing (within
            ``extend_fraction · α_atk`` of the attack angle; an extended leg short of α_atk strikes the ground).
        follow_ground: Retract / sweep lengths follow the ground at every tick (``SwingSettings.clearance`` = c:
            the springs are compressed only as far and as long as the clearance needs) instead of the fixed
            tuck / sweep lengths (which then remain the fallback).
        hold: Trot: the angle the retracting and sweeping legs aim at (``SwingSettings.hold_angle``):
            ``"attack"`` (q_fix's on lift-off, then the attack angle: eq. (19)'s schedule) or ``"least_torque"``
            (:func:`least_torque_hold_angle`: the angle whose static hold of the shortened pair at the lowest hip
            height of the other pair's stance costs the motors least; the leg passes under the hip in the
            flight after lift-off, where the hips are high).
        control_period: Δt of the controller's tick [s] (the damping bound below).
        delay_ticks: Ticks of delay the swing PD's damping must tolerate: K_v ≤ a_n I_min / Δt with
            a_n = 2 sin(π / (2 (2n + 1))) (n = 1: a = 1), the stability bound of explicit damping delayed by n
            ticks on the leg's fastest mode (:func:`damping_bound`).  With ``ControllerSettings.delay_adaptation``
            the controller remakes its schedule with 1 + the actuation delay it measured
            (:mod:`wbc_modes.control.estimation.delay`, ``PhysicsSwingSchedule.for_delay``): the pronk under 2 ms.
    """

    clearance: float = DEFAULT_CLEARANCE  # [m]
    zeta: float = 0.7
    retraction_match: float | None = None
    attack_fit_margin: float = 0.0  # [m]
    rate_factor: float = 2.0
    min_length_margin: float = LENGTH_MARGIN  # [m]
    extend_fraction: float = 0.1
    follow_ground: bool = True
    hold: str = "attack"
    control_period: float = 1e-3  # [s]
    delay_ticks: int = 1

    def __post_init__(self) -> None:
        for name in ("clearance", "zeta", "rate_factor", "min_length_margin", "extend_fraction"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(f"SwingDesign.{name} must be finite and > 0, got {v!r}")
        if not (isinstance(self.control_period, (int, float)) and math.isfinite(self.control_period)
                and self.control_period > 0):
            raise ParameterError(f"SwingDesign.control_period must be finite and > 0 [s], got {self.control_period!r}")
        if isinstance(self.delay_ticks, bool) or not isinstance(self.delay_ticks, int) or self.delay_ticks < 0:
            raise ParameterError(f"SwingDesign.delay_ticks must be an integer >= 0, got {self.delay_ticks!r}")
        if not (isinstance(self.attack_fit_margin, (int, float)) and math.isfinite(self.attack_fit_margin)):
            raise ParameterError(f"SwingDesign.attack_fit_margin must be finite [m], got {self.attack_fit_margin!r}")
        _bools(self, "follow_ground")
        if self.hold not in ("attack", "least_torque"):
            raise ParameterError(f"SwingDesign.hold must be 'attack' or 'least_torque', got {self.hold!r}")
        if self.retraction_match is not None and not 0.0 <= self.retraction_match <= 1.0:
            raise ParameterError(f"SwingDesign.retraction_match must lie in [0, 1], got {self.retraction_match!r}")


def stance_hip_heights(model: ReducedModel, plan: GaitPlan, n: int = 200,
                       stance: tuple[Array, Array, Array] | None = None) -> tuple[Array, Array]:
    """Reduced-model hip heights over the planned stance (eq. 7 integrated from the touch-down state, RK4:
    :func:`wbc_modes.control.swing.path.stance_states`).

    Args:
        model: The reduced model of the gait (its potential carries the trunk).
        plan: The gait plan (touch-down state, t_stance).
        n: RK4 steps over t_stance.
        stance: ``stance_states(model, plan, n)`` if already computed.

    Returns:
        ``(t, z_hips)``: times (n + 1,) [s] and hind / front hip heights (n + 1, 2) [m], feet at z = 0.
    """
    from .path import stance_states

    t, xs, _ = stance if stance is not None else stance_states(model, plan, n)
    a = model.params.a
    z, s = xs[:, 1], np.sin(xs[:, 2])
    return t, np.stack([z - a * s, z + a * s], axis=-1)


def damping_bound(inertia: float, dt: float, delay_ticks: int = 1) -> float:
    """Largest joint damping K_v [N m s/rad] that stays stable on a mode of ``inertia`` [kg m²] sampled at
    ``dt`` [s] and applied ``delay_ticks`` ticks late: a velocity error obeys e_{k+1} = e_k − a e_{k−n},
    a = K_v Δt / I, which decays iff a < 2 sin(π / (2 (2n + 1))) (n = 0: 2, n = 1: 1, n = 2: 0.618).

    The swing PD's damping is capped at one tick of delay (n = 1, the loop's own tick): a flight PD above the
    bound chatters at the torque limit under a tick of actuation latency (measurements:
    docs/guides/results.md).
    """
    n = int(delay_ticks)
    return 2.0 * math.sin(math.pi / (2.0 * (2 * n + 1))) * float(inertia) / float(dt)


def clearance_length(z_hip_red: float, alpha: float, clearance: float) -> float:
    """Longest leg whose foot clears the ground by ``clearance`` at world angle α [m]: (z − c) / cos α.

    Args:
        z_hip_red: Hip height of the reduced model (feet centres at z = 0; the full robot's minus ρ) [m].
        alpha: Leg angle from the vertical [rad].
        clearance: c [m].
    """
    return (z_hip_red - clearance) / max(math.cos(alpha), 1e-6)


def least_torque_hold_angle(z_hip: float, clearance: float, springs: JointSprings, tau_max: float,
                            r_range: tuple[float, float], alpha_max: float, n: int = 61) -> float:
    """The world-frame angle a ∈ [0, alpha_max] at which holding the swing pair (both legs at (a, r(a)),
    r(a) = (z_hip − c) / cos a within ``r_range``: the longest length that clears the ground by c) costs the
    least largest |τ_spring| / τ_max of its four joints (eq. 19 holds the springs: the motors give that torque).

    A tilted leg clears the ground at a greater length, so its radial spring is compressed less, while its
    angular spring is deflected more; the pair's closed chain couples the two legs' torques
    (:class:`~wbc_modes.robot.springs.JointSprings`).

    Args:
        z_hip: The lowest hip height over the feet-centre ground while the pair is held [m].
        clearance: c [m].
        springs: The robot's springs (its first diagonal pair holds the swing).
        tau_max: The motors' torque limit [N m].
        r_range: ``(r_lo, r_hi)`` commanded lengths [m].
        alpha_max: Largest angle considered [rad].
        n: Angles sampled over [0, alpha_max].
    """
    pair = springs.pairs[0]
    best, a_best = math.inf, 0.0
    for a in np.linspace(0.0, float(alpha_max), int(n)):
        r = float(np.clip((z_hip - clearance) / math.cos(a), r_range[0], r_range[1]))
        ratio = float(np.max(np.abs(pair.torques_exact(pair.configuration(np.array([a, r, a, r]))))) / tau_max)
        if ratio < best - 1e-12:
            best, a_best = ratio, float(a)
    return a_best


def swing_settings_from_plan(plan: GaitPlan, model: ReducedModel, geometry: SwingGeometry, gait: str = "trot",
                             design: SwingDesign | None = None,
                             stance: tuple[Array, Array, Array] | None = None,
                             springs: JointSprings | None = None) -> SwingSettings:
    """The swing settings of one energy from its plan and the robot (see the module docstring).

    Args:
        plan: Gait plan of E^d (eq. 15).
        model: Reduced model of the gait (trot: one pair's potential; pronk: the doubled one).
        geometry: The robot's legs.
        gait: ``"trot"`` or ``"pronk"``.
        design: The chosen clearance, damping and factors (default :class:`SwingDesign`).
        stance: ``stance_states(model, plan)`` if already computed (the trot's hip heights).
        springs: The robot's springs (needed by ``design.hold = "least_torque"``).

    Raises:
        ParameterError: an unknown gait, or ``hold = "least_torque"`` without springs.
    """
    d = design if design is not None else SwingDesign()
    if gait not in ("trot", "pronk"):
        raise ParameterError(f"gait must be 'trot' or 'pronk', got {gait!r}")
    c = d.clearance
    r_atk, a_atk = float(plan.r_atk), abs(float(plan.alpha_atk))
    lo = abs(geometry.l1 - geometry.l2) + d.min_length_margin
    z_to = float(plan.x_b_takeoff[1])
    hold_angle = None
    if gait == "trot":
        _, zh = stance_hip_heights(model, plan, stance=stance)
        sweep = clearance_length(float(np.min(zh)), 0.0, c)
        T = plan.t_stance
        if d.hold == "least_torque":
            if springs is None:
                raise ParameterError("SwingDesign(hold='least_torque') needs the robot's springs")
            hold_angle = least_torque_hold_angle(float(np.min(zh)), c, springs, geometry.tau_max, (lo, r_atk),
                                                 min(2.0 * a_atk, 1.2))
    else:  # all legs swing within the flight, hips at ≈ the take-off height
        sweep = clearance_length(z_to, 0.0, c)
        T = plan.t_flight
    tuck = clearance_length(z_to, 0.0, c)
    sweep = float(np.clip(sweep, lo, r_atk))
    tuck = float(np.clip(tuck, lo, r_atk))
    I = geometry.leg_inertia
    wn = 2.0 * math.pi / T
    dq = 2.0 * a_atk
    kp = min(I * wn * wn, geometry.tau_max / max(dq, 1e-3))
    wn_eff = math.sqrt(kp / I)
    kv = min(2.0 * d.zeta * I * wn_eff, damping_bound(geometry.leg_inertia_min, d.control_period, d.delay_ticks))
    kappa = RETRACTION_MATCH[gait] if d.retraction_match is None else d.retraction_match
    omega = kappa * abs(float(plan.xdot_b[0])) / (r_atk * math.cos(a_atk))
    ret_max = omega / wn_eff
    rate = d.rate_factor * dq / T
    kw: dict[str, object] = {}
    if gait == "pronk":
        kw = {"extend_lead_time": math.pi / wn_eff, "extend_angle_tol": d.extend_fraction * a_atk,
              "fit_attack_length": d.attack_fit_margin}
    return SwingSettings(kp=kp, kv=kv, tuck_length=tuck, sweep_length=sweep, retraction_rate=omega,
                         retraction_max=ret_max, target_rate=rate,
                         clearance=c if d.follow_ground else None,
                         hold_angle=hold_angle,
                         **kw)  # type: ignore[arg-type]
