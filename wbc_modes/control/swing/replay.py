"""The swing the controller flies, replayed on an energy's plan: eq. (19)'s targets over one swing and the spring
torques the motors hold there (the design tool's swing check, :mod:`wbc_modes.design.checks`).

The swing pair of the trot lifts off at the take-off state of the plan (eq. 15) and lands at its touch-down state;
in between its hips ride the trunk of the reduced model: ballistic in the two flights, the other pair's stance
(eq. 7, :func:`~wbc_modes.control.swing.path.stance_states`) in between.  At every control tick the replay asks
the controller's own :class:`~wbc_modes.control.swing.eq19.FlightController` for its targets (the same schedule —
retract after lift-off, sweep from the other pair's touch-down, attack from its take-off — with the
ground-following lengths, the rate limit and the settings of that energy's physics design), the legs at their
targets.  Eq. (19) feeds the springs' torque at the leg's angles forward (f_k = ∂U_k/∂q): that is the torque the
motors hold, and what is left of τ_max moves the leg.  The pair's springs are its closed chain's
(:class:`~wbc_modes.robot.springs.JointSprings`: a leg's spring torque depends on its partner).

The check assumes the legs follow their targets and level ground at the plan's heights (no roughness margin,
no scuff): the nominal swing, which the reflexes only lift further from the ground.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...errors import ParameterError
from ...robot.kinematics import leg_ik_scalar, leg_polar_scalar
from .eq19 import FlightController
from .path import stance_states
from .sensing import time_to_touchdown

if TYPE_CHECKING:  # pragma: no cover
    from ...gait_plan import GaitPlan
    from ...reduced.model import ReducedModel
    from ...robot.model import RobotModel
    from ...robot.springs import JointSprings
    from .settings import SwingSettings

__all__ = ["FlownSwing", "flown_swing"]

Array = NDArray[np.float64]


class FlownSwing(NamedTuple):
    """One swing of a pair as the controller flies it (see the module docstring).

    Attributes:
        t: Time since the lift-off (n,) [s].
        mode: The pair's swing mode per sample (n,): ``"retract"``, ``"sweep"`` or ``"attack"``.
        legs: The pair's leg names (hind, front).
        q: The pair's joint targets (n, 4) [hind hip, knee, front hip, knee] in the robot's joint angles [rad].
        beta, r: The pair's trunk-frame polar targets (n, 2) [rad], [m].
        tau_spring: The pair's spring torques at the targets (n, 4) [N m] (eq. 19's feed-forward, sign flipped).
        ratio: |τ_spring| / τ_max per sample and joint (n, 4).
        clearance: The feet's least clearance over the ground per sample (n,) [m] (the hips' planned heights).
    """

    t: Array
    mode: tuple[str, ...]
    legs: tuple[str, str]
    q: Array
    beta: Array
    r: Array
    tau_spring: Array
    ratio: Array
    clearance: Array

    def shortened(self, r_atk: float, tol: float = 1e-3) -> Array:
        """Per sample and joint (n, 4): the joint's leg is shorter than both its lift-off and its attack length
        (by more than ``tol`` [m], a numerical tolerance): shortened for the clearance, the swing proper (the
        lift-off and attack configurations themselves are the design's attack-configuration check)."""
        r_end = np.minimum(self.r[0], float(r_atk)) - float(tol)
        return np.repeat(self.r < r_end, 2, axis=1)

    def worst_shortened(self, r_atk: float) -> tuple[float, int, int]:
        """``(ratio, sample, joint)`` of the largest |τ_spring| / τ_max while shortened (:meth:`shortened`);
        ``(0, -1, -1)`` if the legs never shorten."""
        m = self.shortened(r_atk)
        if not np.any(m):
            return 0.0, -1, -1
        rr = np.where(m, self.ratio, -np.inf)
        k, j = np.unravel_index(int(np.argmax(rr)), rr.shape)
        return float(rr[k, j]), int(k), int(j)

    def worst(self, modes: tuple[str, ...] = ("retract", "sweep")) -> tuple[float, int, int]:
        """``(ratio, sample, joint)`` of the largest |τ_spring| / τ_max over the samples in ``modes``."""
        sel = np.array([m in modes for m in self.mode])
        if not np.any(sel):
            return 0.0, -1, -1
        rr = np.where(sel[:, None], self.ratio, -np.inf)
        k, j = np.unravel_index(int(np.argmax(rr)), rr.shape)
        return float(rr[k, j]), int(k), int(j)


def _trunk(model: ReducedModel, plan: GaitPlan, gait: str, t: Array, g: float,
           stance: tuple[Array, Array, Array] | None) -> tuple[Array, Array, Array]:
    """Trunk height, pitch and vertical rate of the reduced model at the swing's times (see the module docstring)."""
    t_fl, t_st = float(plan.t_flight), float(plan.t_stance)
    x_to, v_to = np.asarray(plan.x_b_takeoff, dtype=np.float64), np.asarray(plan.xdot_b_takeoff, dtype=np.float64)
    s = np.where(t <= t_fl, t, t - t_fl - t_st) if gait == "trot" else t  # time into flight 1 / 2
    z = x_to[1] + v_to[1] * s - 0.5 * g * s * s
    phi = x_to[2] + v_to[2] * s
    zd = v_to[1] - g * s
    if gait == "trot":
        ts, xs, _ = stance if stance is not None else stance_states(model, plan)
        st = (t > t_fl) & (t < t_fl + t_st)
        tt = t[st] - t_fl
        z[st] = np.interp(tt, ts, xs[:, 1])
        phi[st] = np.interp(tt, ts, xs[:, 2])
        zd[st] = np.interp(tt, ts, xs[:, 4])
    return z, phi, zd


def flown_swing(robot: RobotModel, springs: JointSprings, model: ReducedModel, plan: GaitPlan,
                settings: SwingSettings, gait: str = "trot", dt: float = 1e-3,
                stance: tuple[Array, Array, Array] | None = None) -> FlownSwing:
    """Replay one swing of the first diagonal pair (trot) or of a pair of the pronk (see the module docstring).

    Args:
        robot: The robot (legs, hips, q_fix, joint signs).
        springs: Its joint springs (the pair's closed chain).
        model: The gait's reduced model (its stance carries the hips in the trot).
        plan: The energy's plan (eq. 15).
        settings: The swing settings of that energy (e.g. :func:`~wbc_modes.control.swing.design.swing_settings_from_plan`).
        gait: ``"trot"`` or ``"pronk"`` (its legs swing within the flight).
        dt: The control tick [s].
        stance: ``stance_states(model, plan)`` if already computed.

    Raises:
        ParameterError: an unknown gait or a tick that is not positive.
    """
    if gait not in ("trot", "pronk"):
        raise ParameterError(f"gait must be 'trot' or 'pronk', got {gait!r}")
    if not (math.isfinite(dt) and dt > 0):
        raise ParameterError(f"dt must be finite and > 0 [s], got {dt!r}")
    desc = robot.desc
    names = list(desc.leg_names)
    is_front = [desc.legs[n].end == "front" for n in names]
    knee = [1.0 if desc.legs[n].knee_points == "backward" else -1.0 for n in names]
    jsign = np.repeat([float(robot.legs[n].sigma) for n in names], 2)
    l1, l2 = (float(x) for x in robot.legs[names[0]].lengths)
    fc = FlightController(knee, is_front, jsign * np.asarray(desc.q_fix_joints()), settings, l1=l1, l2=l2)
    hind, front = desc.diagonal_pairs[0]
    pair = [names.index(hind), names.index(front)]
    other = [i for i in range(4) if i not in pair]
    hips = [(float(robot.legs[n].hip[0]), float(robot.legs[n].hip[1])) for n in names]
    g = float(model.params.g)
    t_fl, t_st = float(plan.t_flight), float(plan.t_stance)
    T = t_st + 2.0 * t_fl if gait == "trot" else t_fl
    t = np.arange(0.0, T - 1e-12, dt)
    z, phi, zd = _trunk(model, plan, gait, t, g, stance)
    p_atk = np.asarray(plan.p_atk, dtype=np.float64)
    p_to = np.asarray(model.h(np.asarray(plan.x_b_takeoff, dtype=np.float64)), dtype=np.float64)
    q = np.empty(8)  # swing kinematics' convention
    for i in range(4):  # at lift-off: the pair at its take-off configuration, the others at attack
        a, r = (p_to[2], p_to[3]) if is_front[i] else (p_to[0], p_to[1])
        if i in other:
            a, r = (p_atk[2], p_atk[3]) if is_front[i] else (p_atk[0], p_atk[1])
        q[2 * i], q[2 * i + 1] = (float(x) for x in leg_ik_scalar(a - float(plan.x_b_takeoff[2]), r, knee[i], l1, l2))
    sched = fc.schedule
    z_td = float(plan.x_b[1])
    first = "sweep" if gait == "pronk" else "retract"
    sched.set(pair, first, 0.0)
    sched.set(other, "attack" if gait == "trot" else first, 0.0)
    modes, Q, B, R, C = [], [], [], [], []
    stage = 0
    for k, tk in enumerate(t.tolist()):
        if gait == "trot":
            if stage == 0 and tk > t_fl:  # the other pair lands: the retracted legs sweep
                sched.set(other, "stance", tk)
                sched.set(pair, "sweep", tk)
                stage = 1
            elif stage == 1 and tk >= t_fl + t_st:  # it lifts off: the swing pair is scheduled
                sched.set(other, "retract", tk)
                sched.set(pair, "attack", tk)
                stage = 2
        c, s = math.cos(phi[k]), math.sin(phi[k])
        hz = [z[k] + s * hx + c * hzz for hx, hzz in hips]  # reduced model: feet centres at z = 0
        flying = gait == "pronk" or stage != 1
        t_td = time_to_touchdown(z[k], zd[k], z_td, g) if flying else 0.0
        if gait == "pronk":
            beta_now = [leg_polar_scalar(float(q[2 * i]), float(q[2 * i + 1]), l1, l2)[0] for i in range(4)]
            ext = fc.ready_to_extend(np.array(beta_now), phi[k], zd[k], p_atk, t_td)
            if ext:
                sched.set(ext, "attack", tk)
        tg = fc.targets(q, p_atk, phi[k], t_td, tk, hip_heights=hz if settings.clearance is not None else None)
        q = tg.q_des
        modes.append(sched.mode[pair[0]])
        Q.append(np.concatenate([q[2 * pair[0]:2 * pair[0] + 2], q[2 * pair[1]:2 * pair[1] + 2]]))
        pol = [leg_polar_scalar(float(q[2 * i]), float(q[2 * i + 1]), l1, l2) for i in pair]
        B.append([b for b, _ in pol])
        R.append([r for _, r in pol])
        C.append(min(hz[i] - r * math.cos(b + phi[k]) for i, (b, r) in zip(pair, pol)))
    Q = np.array(Q)
    q_robot = np.tile(jsign * q, (len(t), 1))  # other legs: their last angles (not coupled)
    for j, i in enumerate(pair):
        q_robot[:, 2 * i:2 * i + 2] = jsign[2 * i:2 * i + 2] * Q[:, 2 * j:2 * j + 2]
    tau = np.array([springs.torques(qr) for qr in q_robot])
    cols = [2 * pair[0], 2 * pair[0] + 1, 2 * pair[1], 2 * pair[1] + 1]
    lim = np.asarray(desc.torque_limit_vector(), dtype=np.float64)[cols]
    tau_p = tau[:, cols]
    return FlownSwing(t, tuple(modes), (hind, front), q_robot[:, cols], np.array(B), np.array(R), tau_p,
                      np.abs(tau_p) / lim, np.array(C))

