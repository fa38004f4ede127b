"""Landing the trunk level after a pronk's flight: the take-off angular momentum that cancels the swing's reaction.

In flight the whole robot's angular momentum about its centre of mass, L, is conserved.  The swing legs move
from their take-off pose to the attack pose, and the trunk turns against them by the *geometric* angle
``G = -∫ a_q · dq / a_φ`` (``a`` the pitch row of the centroidal momentum map,
:meth:`~wbc_modes.robot.model.RobotModel.centroidal_pitch`; ``a_φ`` the robot's pitch inertia about its centre
of mass).  A stance that ends with L = 0 lands with ``φ_TD = φ_TO + G``: where the legs are a sizeable part of
the robot's inertia (the planar A1's), that lands the pronk nose-down, its front feet first, and the hind end's
late search strikes the ground hard, braking the robot and pitching it further (the measurements:
docs/guides/robots.md, "The A1 pronk's pitch").

:class:`LandingPitch` asks the stance for the momentum that lands the trunk level,
``L* = a_φ (−G − φ) / T_fl``, with G from the legs' current joint angles to the attack pose (the straight line
in joint space: the end poses give the flown path's angle to 0.05°) and T_fl the last flight's measured
duration (not the plan's: a torque-limited swing can need a longer flight than the plan has).  In the stance's
second half (the trunk past its feet's midpoint; the first half recovers the touch-down's impulse) it gives

* the torque QP a target rate ``L̇* = (L* − L) / τ`` over the stance time left τ (the plan's stance minus the
  time since touch-down, at least ``min_horizon``), on the contact forces (``L̇ = Σ (x_i − x_c) λ_z,i −
  (z_i − z_c) λ_x,i``; gravity has no moment about the centre of mass):
  :class:`~wbc_modes.control.qp.tasks.LandingMomentumTask`;
* eq. (17) a pitch-rate reference consistent with it, ``φ̇ + (L* − L) / a_φ``: the mode controller's pitch
  damping would otherwise resist the rotation the target asks for.

No flight measured yet (the run's first stance): no target.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ParameterError
from .qp.tasks import LandingMomentumTask
from .settings import LandingPitchSettings

if TYPE_CHECKING:  # pragma: no cover
    from ..robot.model import RobotDynamics, RobotModel
    from .tick import TickState

__all__ = ["LandingPitch", "LandingPitchSettings", "LandingTarget", "NoLanding", "landing_target"]

Array = NDArray[np.float64]


class LandingTarget(NamedTuple):
    """One stance tick's landing target.

    Attributes:
        arms: Moment arms of the QP's contact forces about the centre of mass (2 n_c,), ``L̇ = arms · λ``
            (λ = [λ_x,1, λ_z,1, ...], the QP's feet) [m].
        ldot: Target rate L̇* [N m].
        rate_shift: The pitch-rate reference of eq. (17) minus the measured rate, ``(L* − L) / a_φ`` [rad/s].
        momentum: The target L* [kg m²/s] (logged).
    """

    arms: Array
    ldot: float
    rate_shift: float
    momentum: float


class LandingPitch:
    """The stance's angular-momentum target that lands the trunk level (see the module docstring).

    Args:
        settings: Its settings.
        robot: The robot's Pinocchio model (centroidal map, attack poses).
        legs: The controller's leg order (the joint pairs of ``q[3:]``).
        foot_radius: ρ [m]: the contact points lie ρ below the foot centres.
        direction: Direction of travel (+1 towards +x).
    """

    #: Its name among the controller's parts.
    name = "landing_pitch"

    def __init__(self, settings: LandingPitchSettings, robot: RobotModel, legs: tuple[str, ...],
                 foot_radius: float, direction: int = 1) -> None:
        if not isinstance(settings, LandingPitchSettings):
            raise ParameterError(f"settings must be LandingPitchSettings, got {type(settings).__name__}")
        self.settings = settings
        self.robot = robot
        self.legs = tuple(legs)
        self.foot_radius = float(foot_radius)
        self.direction = int(direction)
        names = list(robot.desc.joint_names)
        self._cols = [names.index(robot.desc.legs[leg].hip) for leg in self.legs]  # each leg's hip in q[3:]
        self._is_front = [robot.desc.legs[leg].end == "front" for leg in self.legs]
        self._attack_key: tuple[float, ...] | None = None
        self._attack_q = np.zeros(len(names))
        self.reset()

    def reset(self) -> None:
        """A new run: no flight measured."""
        self.flight_time: float | None = None
        self._t_takeoff: float | None = None
        self._t_touchdown: float | None = None

    def event(self, kind: str, t: float) -> None:
        """A take-off or touch-down at ``t`` [s]: a touch-down measures the flight that ends."""
        if kind == "takeoff":
            self._t_takeoff = float(t)
        elif kind == "touchdown":
            if self._t_takeoff is not None and t > self._t_takeoff:
                self.flight_time = float(t) - self._t_takeoff
            self._t_takeoff = None
            self._t_touchdown = float(t)

    def attack_joints(self, p_atk: ArrayLike) -> Array:
        """The joint angles of every leg at the attack configuration p_atk = (α_h, r_h, α_f, r_f), the trunk
        level (eq. 19's q_atk), in ``q[3:]``'s order (the description's joints)."""
        p = tuple(float(x) for x in np.asarray(p_atk, dtype=np.float64))
        if p != self._attack_key:
            out = np.zeros(len(self.robot.desc.joint_names))
            for leg, front, j in zip(self.legs, self._is_front, self._cols):
                a, r = (p[2], p[3]) if front else (p[0], p[1])
                out[j:j + 2] = self.robot.leg_configuration(leg, a, r)
            self._attack_key, self._attack_q = p, out
        return self._attack_q

    def qp_tasks(self) -> list[LandingMomentumTask]:
        """The torque-QP task this target sets (added to the controller's stack by name, ``landing_momentum``)."""
        return [LandingMomentumTask(self.settings.weight)]

    def stance_target(self, tick: TickState, contact: RobotDynamics, group: RobotDynamics, p_atk: ArrayLike,
                      t_stance: float) -> LandingTarget | None:
        """:meth:`target` of a stance tick: the QP's feet ``contact``, the group's feet ``group`` (their midpoint)."""
        return self.target(tick.t, tick.q, tick.v, contact.foot_pos, float(np.mean(group.foot_pos[:, 0])), p_atk,
                           t_stance)

    def target(self, t: float, q: ArrayLike, v: ArrayLike, contact_points: ArrayLike, feet_x_mid: float,
               p_atk: ArrayLike, t_stance: float) -> LandingTarget | None:
        """This stance tick's target, or ``None`` (the stance's first half, or no flight measured yet).

        Args:
            t: Time [s].
            q, v: Generalised positions and velocities (nv,).
            contact_points: World (x, z) of the QP's feet centres (n_c, 2), in its order [m].
            feet_x_mid: World x of the stance group's feet midpoint [m].
            p_atk: Attack configuration the swing aims at (eq. 15).
            t_stance: The plan's stance duration [s].
        """
        qq = np.asarray(q, dtype=np.float64)
        if self.flight_time is None or (qq[0] - feet_x_mid) * self.direction <= 0.0:
            return None
        a, L, x_c, z_c = self.robot.centroidal_pitch(qq, v)
        a_phi = float(a[2])
        if not a_phi > 0.0:
            return None
        q_atk = self.attack_joints(p_atk)
        G = -float(a[3:] @ (q_atk - qq[3:])) / a_phi  # the trunk's turn in the flight to the attack pose
        L_star = a_phi * (-G - float(qq[2])) / self.flight_time
        elapsed = t - self._t_touchdown if self._t_touchdown is not None else 0.0
        horizon = max(float(t_stance) - elapsed, self.settings.min_horizon)
        pts = np.asarray(contact_points, dtype=np.float64)
        arms = np.empty(2 * len(pts))
        arms[0::2] = -(pts[:, 1] - self.foot_radius - z_c)  # λ_x at the contact point, ρ below the centre
        arms[1::2] = pts[:, 0] - x_c  # λ_z
        return LandingTarget(arms, (L_star - L) / horizon, (L_star - L) / a_phi, L_star)


class NoLanding:
    """No landing target (``ControllerSettings.landing_pitch = None``): the stance as eq. (17) and the QP make it."""

    name = "none"

    def reset(self) -> None:
        """Nothing to forget."""

    def event(self, kind: str, t: float) -> None:
        """Nothing to measure."""

    def qp_tasks(self) -> list[LandingMomentumTask]:
        """No task."""
        return []

    def stance_target(self, tick: TickState, contact: RobotDynamics, group: RobotDynamics, p_atk: ArrayLike,
                      t_stance: float) -> None:
        """No target."""
        return None


def landing_target(settings: LandingPitchSettings | None, robot: RobotModel, legs: tuple[str, ...],
                   foot_radius: float, direction: int = 1) -> LandingPitch | NoLanding:
    """The landing target ``settings`` configure (:class:`NoLanding` for ``None``)."""
    if settings is None:
        return NoLanding()
    return LandingPitch(settings, robot, legs, foot_radius, direction)
