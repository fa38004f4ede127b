"""Physics bounds of a swing's work (the energy figures' references, :mod:`sim.figures.energy`).

:func:`swing_spring_bound` is the physics bound of the swing's spring work: the energy the swing pair's
radial springs must take to shorten the legs from their take-off length to the shortest length the clearance
needs (:func:`~wbc_modes.control.swing.design.clearance_length` at α = 0), per stride, and its
cost-of-transport equivalent; :func:`quasi_static_swing_work` is the motors' |work| of a swing that holds the
angular springs at every angle; :func:`path_bound` is the cost of the swing the planned-swing controller chose
(:mod:`wbc_modes.control.swing.path`, the least cost within its path family and constraints), as a cost of
transport beside a run's measured one.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .design import DEFAULT_CLEARANCE, clearance_length, stance_hip_heights

if TYPE_CHECKING:  # pragma: no cover
    from ...gait_plan import GaitPlan
    from ...reduced.model import ReducedModel
    from .follower import SolvedPath

__all__ = ["PathBound", "SwingBound", "path_bound", "quasi_static_swing_work", "swing_spring_bound"]


class SwingBound(NamedTuple):
    """The least radial spring energy the swing pair must take to clear the ground (per stride).

    Attributes:
        r_takeoff: Leg length at take-off [m] (the planned attack length; mirror state).
        r_min: Shortest length the clearance needs: the lowest hip height over the other pair's stance minus c [m].
        energy_per_stride: ΔU_k of the pair, both legs shortened from r_takeoff to r_min [J] (one pair swings per
            stride of the trot; both pairs, i.e. twice, in the pronk's flight).
        cot: Its cost-of-transport equivalent ΔU / (m_total g · stride).
        cot_abs: The |work| equivalent if the motors also absorb the spring's return (2 ΔU).
    """

    r_takeoff: float
    r_min: float
    energy_per_stride: float
    cot: float
    cot_abs: float


def swing_spring_bound(model: ReducedModel, plan: GaitPlan, k_r: float, r0: float, total_mass: float,
                       clearance: float = DEFAULT_CLEARANCE, pairs: int = 1, g: float = 9.81) -> SwingBound:
    """The physics bound of the swing's spring work (see :class:`SwingBound`).

    Args:
        model: Reduced model of the gait (hip heights over the stance).
        plan: Gait plan of the energy.
        k_r: Radial stiffness of one leg of a pair [N/m]; r0 its rest length [m].
        total_mass: The robot's mass [kg].
        clearance: Foot clearance c [m].
        pairs: Swinging pairs per stride (trot 1; pronk 2, the flight's swing of all four legs).
        g: Gravity [m/s²].
    """
    _, zh = stance_hip_heights(model, plan)
    z_min = float(np.min(zh)) if pairs == 1 else float(plan.x_b_takeoff[1])
    r_to = float(plan.r_atk)
    r_min = min(r_to, clearance_length(z_min, 0.0, clearance))
    dU = pairs * 2 * 0.5 * k_r * ((r0 - r_min) ** 2 - (r0 - r_to) ** 2)
    w = total_mass * g * plan.stride
    return SwingBound(r_to, r_min, float(dU), float(dU / w), float(2 * dU / w))


def quasi_static_swing_work(plan: GaitPlan, k_alpha: float, total_mass: float, pairs: int = 1,
                            g: float = 9.81) -> tuple[float, float]:
    """Motor |work| of a swing that moves the angular springs quasi-statically, per stride, and its CoT.

    A leg swung from −α_atk to +α_atk with eq. (19)'s spring cancellation (the motor holds the spring at every
    angle) first absorbs the spring's ½ k_α α_atk² on the way to α = 0, then puts it back in on the way out:
    |work| = k_α α_atk² per leg and swing.  With the radial term of :func:`swing_spring_bound` it is what a swing
    costs that does not let the springs move the leg (the leg's own inertia swings it in π √(I / k_α) ≈ 44 ms on
    the paper's robot: faster, in flight, the legs' reaction would pitch the trunk by ≈ 2 I_leg · 2 α_atk / I_b).

    Args:
        plan: Gait plan of the energy (α_atk, stride).
        k_alpha: Angular stiffness of one leg [N m/rad].
        total_mass: The robot's mass [kg].
        pairs: Swinging pairs per stride (trot 1, pronk 2).
        g: Gravity [m/s²].

    Returns:
        (work per stride [J], its CoT equivalent work / (m g stride)).
    """
    a = abs(float(plan.alpha_atk))
    w = pairs * 2 * k_alpha * a * a
    return float(w), float(w / (total_mass * g * plan.stride))


class PathBound(NamedTuple):
    """The chosen planned swing's costs as costs of transport (per swing of a pair over the plan's stride, the
    stride in which one pair swings; the run's ``cost_of_transport_swing`` … compare with them).

    Attributes:
        electrical: ∫ max(u θ̇ + R u²/k_t², 0) dt / (m g stride).
        abs_work: ∫ |u θ̇| dt / (m g stride).
        positive_work: ∫ max(u θ̇, 0) dt per joint / (m g stride).
        copper: ∫ R u²/k_t² dt / (m g stride): the electrical part no spring can save.
        max_torque: The path's largest motor torque [N m].
    """

    electrical: float
    abs_work: float
    positive_work: float
    copper: float
    max_torque: float


def path_bound(path: SolvedPath, plan: GaitPlan, total_mass: float, g: float = 9.81) -> PathBound:
    """The cost of transport of a solved swing path (:class:`~wbc_modes.control.swing.follower.SolvedPath`) at
    ``plan``'s stride (see :class:`PathBound`).

    Args:
        path: The path the controller flies at that energy (``ctrl.path_schedule(E, direction)``).
        plan: The energy's plan (its stride) [m].
        total_mass: The robot's mass [kg].
        g: Gravity [m/s²].
    """
    w = float(total_mass) * g * float(plan.stride)
    c = path.costs
    return PathBound(float(c["electrical"]) / w, float(c["abs_work"]) / w, float(c["positive_work"]) / w,
                     float(c["copper"]) / w, float(c["max_torque"]))
