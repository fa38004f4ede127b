"""Discrete side of the reduced hybrid model (paper §II-C, Fig. 2; Fig. 5 state machine): legs, phases,
the transition records, and the event functions whose zero crossings end an integration segment.

Every event function is ``value(y) - offset`` for one of a few scalar quantities of the state ``y`` (a
:class:`EventSpec`); the simulator's integrator locates its sign change in the requested direction.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["LEGS", "PHASES", "EventSpec", "HybridEvent", "Quantity", "TouchdownRecord", "event_specs"]

Array = NDArray[np.float64]

LEGS = ("hind", "front")
PHASES = ("flight", "single-hind", "single-front", "double", "stance")


class Quantity:
    """Codes of the scalar quantities an event function watches (one leg ``i`` where it applies)."""

    TRUNK_Z = 0  #: CoM height z [m]
    PITCH = 1  #: pitch φ [rad]
    FOOT_Z = 2  #: height of foot i [m] (an airborne foot at the attack configuration, eq. 15)
    HIP_VZ = 3  #: vertical velocity of hip i [m/s]
    NORMAL_FORCE = 4  #: normal GRF F_z,i of eq. (8) [N]
    LEG_LENGTH = 5  #: leg length r_i of eq. (5) [m]


class EventSpec(NamedTuple):
    """One terminal event: ``quantity(y) - offset`` crossing zero in ``direction``.

    Attributes:
        quantity: A :class:`Quantity` code.
        leg: Leg index (0 hind, 1 front) or -1.
        offset: Threshold subtracted from the quantity (its unit).
        direction: +1 (upward crossing), -1 (downward) or 0 (either).
        tag: What the simulator does at the crossing (``"fall:…"``, ``"foot-touchdown"``, ``"arm"``,
            ``"short-touchdown"``, ``"foot-liftoff:force"``, ``"foot-liftoff:stretch"``, ``"sm"``).
    """

    quantity: int
    leg: int
    offset: float
    direction: float
    tag: str


class HybridEvent(NamedTuple):
    """One discrete transition.

    Attributes:
        t: Time [s].
        kind: ``"foot-touchdown"``, ``"foot-liftoff"``, ``"arm"``, ``"stance"`` (state-machine touch-down),
            ``"takeoff"`` (state-machine take-off), ``"energy-target"``, ``"fall"``.
        leg: ``"hind"``, ``"front"`` or ``None``.
        detail: Reason (e.g. ``"force"``, ``"stretch"``, a fall reason, the new energy).
        phase: Phase after the transition.
        x_b: Trunk configuration (3,).
        xdot_b: Trunk velocity (3,).
        energy: Hybrid energy after the transition [J].
    """

    t: float
    kind: str
    leg: str | None
    detail: str
    phase: str
    x_b: Array
    xdot_b: Array
    energy: float


class TouchdownRecord(NamedTuple):
    """The first foot contact after a flight phase (one per stride).

    Attributes:
        index: Stride number (0, 1, ...).
        t: Time [s].
        x_b: Trunk configuration in the world (3,).
        xdot_b: Trunk velocity (3,).
        energy: Hybrid energy (= flight energy + U_k(p_atk)) [J].
        energy_target: E^d at that time [J].
        leg: The foot that touched first (``"both"`` if simultaneous within 1e-9 s is not resolved: the
            event that fired first is named).
    """

    index: int
    t: float
    x_b: Array
    xdot_b: Array
    energy: float
    energy_target: float
    leg: str


def event_specs(
    *,
    contact: NDArray[np.bool_],
    armed: NDArray[np.bool_],
    sm_stance: bool,
    sm_condition_holds: bool,
    z_min: float,
    pitch_max: float,
    force_threshold: float,
    attack_lengths: tuple[float | None, float | None],
    stretch_margin: float,
    r_atk: float,
    event_bias: float,
) -> list[EventSpec]:
    """The events that can end the current segment, in a fixed order (ties go to the earlier one).

    * falls: ``z < z_min``, ``|φ| > pitch_max``;
    * an airborne armed foot reaching the ground (touch-down, Fig. 2); an unarmed one clearing it
      ("arm") or its hip starting to descend ("short-touchdown");
    * in stance (mode controller on, Fig. 5 take-off): a normal force below δ_z, or a leg longer than the
      state machine's r_atk;
    * a passive contact leg lifting off: F_z = 0 or r > r_atk of the plan; in passive double support the
      state machine's touch-down condition F_z > δ_z starting (or stopping, while it holds).

    Args:
        contact: Per leg whether its foot is on the ground (2,).
        armed: Per airborne leg whether it is armed (its foot at p_atk above the ground) (2,).
        sm_stance: Both feet on the ground and the state machine in stance.
        sm_condition_holds: The state machine is counting the touch-down dwell time.
        z_min: Fall height [m].
        pitch_max: Fall pitch [rad].
        force_threshold: δ_z [N].
        attack_lengths: The state machine's r_atk per leg [m] (``None``: no stretch rule).
        stretch_margin: The state machine's stretch margin [m].
        r_atk: Attack length of the current plan [m].
        event_bias: Offset of the state-machine thresholds (module docstring of the simulator).
    """
    q = Quantity
    evs = [
        EventSpec(q.TRUNK_Z, -1, z_min, -1.0, "fall:trunk_low"),
        EventSpec(q.PITCH, -1, pitch_max, 1.0, "fall:pitch"),
        EventSpec(q.PITCH, -1, -pitch_max, -1.0, "fall:pitch"),
    ]
    b = event_bias
    dz = force_threshold
    both = bool(contact[0] and contact[1])
    for i in range(2):
        if not contact[i]:
            if armed[i]:
                evs.append(EventSpec(q.FOOT_Z, i, 0.0, -1.0, "foot-touchdown"))
            else:
                evs.append(EventSpec(q.FOOT_Z, i, 0.0, 1.0, "arm"))
                evs.append(EventSpec(q.HIP_VZ, i, 0.0, -1.0, "short-touchdown"))
            continue
        if sm_stance:
            evs.append(EventSpec(q.NORMAL_FORCE, i, dz - b, -1.0, "sm"))
            r_sm = attack_lengths[i]
            if r_sm is not None:
                evs.append(EventSpec(q.LEG_LENGTH, i, r_sm + stretch_margin + b, 1.0, "sm"))
            continue
        evs.append(EventSpec(q.NORMAL_FORCE, i, 0.0, -1.0, "foot-liftoff:force"))
        evs.append(EventSpec(q.LEG_LENGTH, i, r_atk + b, 1.0, "foot-liftoff:stretch"))
        if both:
            if sm_condition_holds:
                evs.append(EventSpec(q.NORMAL_FORCE, i, dz - b, -1.0, "sm"))
            else:
                evs.append(EventSpec(q.NORMAL_FORCE, i, dz + b, 1.0, "sm"))
    return evs
