"""The stance side of a tick: mode-controller wrench (eqs. 16–18) realised by the torque QP on the full robot.

For the stance group of the tick: the robot's terms (Pinocchio: M, h, contact Jacobians, J̇v of the stance
feet, hind feet first), the reduced model's view of them (feet midpoints per end, p = h(x_b), f_k), the
mode controller's wrench, the QP's inputs (known forces: springs, friction, the swing legs' motors), the
solve, and — on a failed QP — the paper's fallback τ_st = J_pqᵀ u_p (§VI-C) through each pair's closed
chain.  The energy E_st of eq. (18) over the stance feet is computed here too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..errors import NumericalError, ParameterError
from ._stance_kernel import stance_terms
from .phase.takeoff import passive_margin
from .profile import Clock, NullClock
from .qp import QPInputs, pseudo_inverse_torques, solve_passive
from .tick import StanceResult, TickState

if TYPE_CHECKING:  # pragma: no cover
    from ..robot.model import RobotDynamics, RobotModel
    from ..robot.springs import JointSprings
    from .landing import LandingTarget
    from .mode_controller import ModeController
    from .qp import QPStack

__all__ = ["StanceController", "StanceResult"]

Array = NDArray[np.float64]


def _grf_entries(legs: Sequence[int]) -> NDArray[np.intp]:
    """The entries ``[2 i, 2 i + 1]`` of each leg ``i`` in the flattened (4, 2) ground forces, in ``legs``' order."""
    return np.array([2 * i + k for i in legs for k in (0, 1)], dtype=np.intp)


class StanceController:
    """Mode controller + torque QP for the stance groups of one gait.

    Args:
        robot: Pinocchio model of the robot.
        groups: Stance groups (leg names).
        mode: Mode controller on the gait's reduced model (eqs. 16–18).
        qp: The torque-QP stack (tasks + constraints + warm-started ProxQP).
        tau_limits: Motor torque limits (8,) [N m].
        energy_springs: Springs whose potential enters the energy (the robot's, or the emulated ones).
        geometry: Pair geometry for the fallback's J_pq (any :class:`JointSprings` of the description).
        emulate_springs: Baseline without physical springs: their reduced-model wrench is added to the QP's.
    """

    def __init__(
        self,
        robot: RobotModel,
        groups: Sequence[tuple[str, ...]],
        mode: ModeController,
        qp: QPStack,
        tau_limits: Array,
        energy_springs: JointSprings | None,
        geometry: JointSprings,
        emulate_springs: JointSprings | None = None,
    ) -> None:
        desc = robot.desc
        self.robot = robot
        self.mode = mode
        self.reduced = mode.model
        self.qp = qp
        self.tau_limits = tau_limits
        self.energy_springs = energy_springs
        self.geometry = geometry
        self.emulate_springs = emulate_springs
        self.m_b = float(self.reduced.params.m)
        self.g_acc = float(self.reduced.params.g)
        self._legs: dict[tuple[str, ...], tuple[tuple[str, ...], int, Array, list[int], tuple[int, ...]]] = {}
        for g in groups:
            hind = tuple(l for l in g if desc.legs[l].end == "hind")
            front = tuple(l for l in g if desc.legs[l].end == "front")
            if not hind or not front or len(hind) != len(front):
                raise ParameterError(f"stance group {g} needs as many hind as front legs")
            feet = hind + front  # reduced-model order: hind legs first
            act = np.array(robot.leg_indices(list(feet)), dtype=int)
            pairs = [k for k, pr in enumerate(desc.diagonal_pairs) if set(pr) <= set(g)]
            self._legs[tuple(g)] = (feet, len(hind), act, pairs, tuple(pairs))
        self._f_known = np.zeros(robot.nv)
        self._zeros3, self._zeros43 = np.zeros(3), np.zeros((4, 3))  # (read only: the stance kernel's defaults)
        self._leg_idx = {leg: i for i, leg in enumerate(desc.leg_names)}
        # per group: motor columns in the 8 joints, the feet's entries of the (4, 2) GRF flattened
        self._group_consts = {g: (act - 3, _grf_entries([self._leg_idx[leg] for leg in feet]))
                              for g, (feet, _, act, _, _) in self._legs.items()}
        #: per (group feet, contact feet): the contacts' positions in the group's feet, their rows of J, their
        #: motor columns (generalised and in the 8 joints) and entries of the (4, 2) GRF flattened
        self._restrict: dict[tuple[tuple[str, ...], tuple[str, ...]],
                             tuple[list[int], list[int], Array, Array, NDArray[np.intp]]] = {}
        self._Mb_diag = tuple(float(m) for m in np.diag(self.reduced.M_b))
        self.n_mode_failures = 0  # stance ticks whose mode controller hit a singular leg geometry
        #: Where the stance stages report their ends (the controller's :meth:`~WholeBodyController.profile`).
        self.clock: Clock = NullClock()

    def feet_of(self, group: tuple[str, ...]) -> tuple[str, ...]:
        """The group's feet in the QP's order (hind legs first)."""
        return self._legs[group][0]

    def terms(self, tick: TickState, group: tuple[str, ...]) -> RobotDynamics:
        """Pinocchio terms (M, h, J_c, J̇_c v, foot positions) of the group's feet at this tick."""
        return self.robot.compute(tick.q, tick.v, self._legs[group][0])

    def restrict(self, dyn: RobotDynamics, contacts: tuple[str, ...]) -> RobotDynamics:
        """The group's terms ``dyn`` for the feet of ``contacts`` only (single support: the legs on the ground);
        ``dyn`` itself when every foot of it is in ``contacts``."""
        if len(contacts) == len(dyn.feet):
            return dyn
        key = (dyn.feet, tuple(f for f in dyn.feet if f in contacts))  # the contacts in the group's order
        c = self._restrict.get(key)
        if c is None:
            feet = [i for i, f in enumerate(dyn.feet) if f in contacts]
            rows = [2 * i + k for i in feet for k in (0, 1)]
            legs = [dyn.feet[i] for i in feet]
            act = np.array(self.robot.leg_indices(legs), dtype=int)
            c = self._restrict[key] = (feet, rows, act, act - 3, _grf_entries([self._leg_idx[leg] for leg in legs]))
        feet, rows = c[0], c[1]
        return dyn._replace(feet=tuple(dyn.feet[i] for i in feet), J=dyn.J[rows], Jdot_v=dyn.Jdot_v[rows],
                            foot_pos=dyn.foot_pos[feet], foot_vel=dyn.foot_vel[feet], J_wy=dyn.J_wy[feet])

    def passive_margin(self, tick: TickState, dyn: RobotDynamics, mu: float, fz_min: float) -> float:
        """Feasibility margin of this tick's passive ground forces (springs, gravity, friction; no motor) [N]."""
        f = self._f_known
        f[:3] = 0.0
        f[3:] = tick.tau_spring + tick.tau_friction
        sol = solve_passive(dyn.M, dyn.h, dyn.J, dyn.Jdot_v, f)
        return passive_margin(sol[dyn.M.shape[0]:], mu, fz_min)

    def energy(self, tick: TickState, group: tuple[str, ...], feet_z: float) -> float:
        """E_st of eq. (18): ½ ẋ_bᵀ M_b ẋ_b + m g (z - z_feet) + U_k of the group's pairs [J].

        U_k of the group's pairs (eq. 10 through the closed chain) in one call of the springs' compiled scalar
        kernel (:meth:`~wbc_modes.robot.springs.JointSprings.pairs_potential`, the closed form of
        ``potential_exact``); ``potential_exact`` where the kernel cannot evaluate it (non-finite angles, a foot
        at its hip).
        """
        v0, v1, v2 = tick.v[:3].tolist()
        m0, m1, m2 = self._Mb_diag
        e = 0.5 * (v0 * m0 * v0 + v1 * m1 * v1 + v2 * m2 * v2) + self.m_b * self.g_acc * (float(tick.q[1]) - feet_z)
        spr = self.energy_springs
        if spr is not None:
            pairs = self._legs[group][4]
            u = spr.pairs_potential(tick.qj, pairs)
            if math.isfinite(u):
                e += u
            else:  # the kernel cannot evaluate it: the closed form pair by pair
                for k in pairs:
                    e += float(spr.pairs[k].potential_exact(tick.qj[spr.pair_indices[k]]))
        return e

    def __call__(self, tick: TickState, group: tuple[str, ...], dyn: RobotDynamics, tau_swing: Array,
                 spring_mismatch: Array | None = None, contact: RobotDynamics | None = None,
                 landing: LandingTarget | None = None) -> StanceResult:
        """The stance legs' torques of one tick (mode wrench → QP → τ), with the energy.

        p = h(x_b) of eq. (5) and H(x_b) of eq. (6) are computed once, by the mode controller, and reused for f_k
        (eqs. 10–11) and the spring matching.

        Args:
            dyn: The group's terms (:meth:`terms`): its feet, landed or not, are the reduced model's.
            contact: The terms of the feet on the ground (:meth:`restrict`; None: every foot of the group): the
                QP's contacts and motors; the group's other legs are swing legs (their torques in ``tau_swing``).
            spring_mismatch: The plant's springs over the model's, relative: x = Δθ/θ for θ = (k_α, k_r, k_r r0)
                (:mod:`wbc_modes.control.estimation.spring_adapt`; None: the model's).  The motors then also supply the
                reduced model's spring wrench of the difference (u_k), so that the trunk feels the springs the
                plan was made for.
            landing: This tick's landing target (:class:`~wbc_modes.control.landing.LandingPitch`; None: none): the
                QP's momentum task gets its rate, eq. (17)'s pitch damping its rate reference.
        """
        feet_legs, nh, act, _, _ = self._legs[group]
        cols, foot_rows = self._group_consts[group]
        qp_dyn = dyn
        if contact is not None and contact is not dyn:  # single support: the QP acts through the landed feet
            qp_dyn, feet_legs = contact, contact.feet
            _, _, act, cols, foot_rows = self._restrict[(dyn.feet, contact.feet)]
        q, v = tick.q, tick.v
        fp = dyn.foot_pos.tolist()
        if nh == 1:
            (xh, zh), (xf, zf) = fp
        else:  # the mean of each end's feet (numpy's mean: sum, then divide)
            xh, zh = sum(r[0] for r in fp[:nh]) / nh, sum(r[1] for r in fp[:nh]) / nh
            xf, zf = sum(r[0] for r in fp[nh:]) / nh, sum(r[1] for r in fp[nh:]) / nh
        feet = np.array([[xh, zh], [xf, zf]])
        clock = self.clock
        try:
            cmd = self.mode(q[:3], v[:3], feet)
            wrench, u_st, u_in, u_p = cmd.wrench, cmd.u_st, cmd.u_in, cmd.u_p
            p = cmd.p if cmd.p is not None else self.reduced.h(q[:3], feet)
            H = cmd.H
        except NumericalError:  # singular leg geometry: ask nothing of the legs this tick (counted)
            self.n_mode_failures += 1
            wrench, u_st, u_in, u_p = np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(4)
            p = self.reduced.h(q[:3], feet)
            H = None  # singular: no matching either (the legs are asked nothing this tick)
        clock.lap("mode_controller")
        x = spring_mismatch
        rm = self.reduced
        k = rm.params
        u_base = self._zeros3  # the rigid baseline: the motors also provide the springs' wrench
        if self.emulate_springs is not None:
            u_base = np.ascontiguousarray(rm.spring_force_xb(q[:3], feet), dtype=np.float64)
        match = x is not None and H is not None  # the plant's springs differ: the motors make up the model's
        f_k, u_k, w = np.empty(4), np.empty(3), np.empty(3)
        stance_terms(np.ascontiguousarray(p, dtype=np.float64), rm.p_stiffness, rm.p_rest,
                     np.ascontiguousarray(H, dtype=np.float64) if match else self._zeros43, match,
                     np.ascontiguousarray(x, dtype=np.float64) if match else self._zeros3, k.k_alpha, k.k_r, k.r0,
                     u_base, np.ascontiguousarray(wrench, dtype=np.float64), tick.tau_spring, tick.tau_friction,
                     tau_swing, f_k, u_k, w, self._f_known)  # eqs. (10)-(11), Hᵀ Δf_k (eqs. 7, 11), f_known
        wrench, f = w, self._f_known
        momentum = None
        if landing is not None:  # eq. (17)'s pitch damping about the landing target's rate, not φ̇ = 0
            d_phi = self._Mb_diag[2] * float(self.mode.D[2, 2]) * landing.rate_shift
            wrench = wrench + np.array([0.0, 0.0, d_phi])
            u_st = u_st + np.array([0.0, 0.0, d_phi])
            momentum = (landing.arms, landing.ldot)
        clock.lap("stance_other")
        prob = self.qp.build(QPInputs(qp_dyn.M, qp_dyn.h, qp_dyn.J, qp_dyn.Jdot_v, f, act, wrench,
                                      self.tau_limits[cols], key=feet_legs, momentum=momentum))
        clock.lap("qp_build")
        sol = self.qp.solve(prob, fallback_tau=lambda: self._pseudo_inverse(tick.qj, u_p, group, act))
        clock.lap("qp_solve")
        tau_stance = np.zeros(8)
        tau_stance[cols] = sol.tau
        grf = np.zeros(8)
        grf[foot_rows] = sol.lam[:foot_rows.size]  # [λ_x, λ_z] of each foot on the ground into its leg's row
        grf = grf.reshape(4, 2)
        clock.lap("stance_other")
        energy = self.energy(tick, group, 0.5 * (zh + zf))
        clock.lap("energy")
        return StanceResult(tau_stance, wrench, u_st, u_in, u_p, f_k, grf,
                            sol.ok, sol.fallback, sol.solve_time, sol.iterations, energy, u_k)

    def _pseudo_inverse(self, qj: Array, u_p: Array, group: tuple[str, ...], act: Array) -> Array:
        """The QP's fallback, the paper's τ_st = J_pqᵀ u_p (§VI-C, eq. 16), clipped to the torque limits.

        Each diagonal pair in stance carries an equal share of u_p through its own closed-chain Jacobian
        J_pq = ∂p/∂q (two pairs in the pronk); computed only when a QP fails.
        """
        pairs = self._legs[group][3]
        tau8 = np.zeros(8)
        for k in pairs:
            geo = self.geometry.pair_geometry(qj, k)
            tau8[self.geometry.pair_indices[k]] += pseudo_inverse_torques(geo.dp_dq, u_p / len(pairs))
        lim = self.tau_limits[act - 3]
        return np.clip(tau8[act - 3], -lim, lim)
