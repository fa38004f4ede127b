"""The checker of the spring design tool (:mod:`wbc_modes.design.search`): every constraint of one design (§III–IV).

The robot fixes the reduced model's geometry (m, I_b, a and the legs' workspace, :class:`SagittalGeometry`);
the springs are free.  A design is checked by the planner of §IV on the swing eigenmanifold (eq. 13) of the
candidate's reduced model, for trotting (one diagonal pair in stance, §VI-A).  Constraints, each with a
margin in its units and a dimensionless *normalised* margin (>= 0 iff satisfied):

==================== ======================================================================== =========
name                 condition                                                                normalised
==================== ======================================================================== =========
stability_support    2 k_r r0 / (m g) >= f (radial springs carry the weight, §III-C)          ratio/f - 1
stability_swing      k_α / (m g z_eq / 2) >= f (positive swing stiffness K_xx, §III-C)        ratio/f - 1
speed_low            slowest gait speed v(E*) <= v_min (the planner's gait range, eq. 15)     /v_min
speed_high           fastest gait speed up to E_eq + cap · m g r_max >= v_max               1 or < 0
speed_monotonic      dv/dE > 0 over the operating energies (E ↔ v invertible, Fig. 7)         1 or < 0
gait_range           some orbit's turning point leaves the friction cone (gait with flight)   1 or < 0
touchdown_load       per-foot F_z at touch-down >= λ m g / 2 (feasible at μ, eq. 15)          /(1 - λ)
reach, fold          r_min <= r <= r_max at attack and in stance (:class:`LegWorkspace`)      /width
knee_clearance       the knees stay c_knee above the ground at attack and in stance            /c_knee
leg_angle            |α| within the workspace's angle range at attack and in stance           /α_lim
spring_torque        |τ_k| <= τ_max at the attack configurations, which the flight PD holds     1 - ratio
                     (eq. 19; in stance the springs carry the trunk and the motors add only the
                     mode controller's correction, so stance spring torques may exceed τ_max: Fig. 13)
retract_torque       |τ_k| <= τ_max at the retracted q_fix the flight PD holds (eq. 19)       1 - ratio
swing_torque         |τ_k| <= f_sw τ_max along the swing the controller flies, while the legs are  f_sw - ratio
                     shortened for the clearance c (eq. 19's targets replayed on the plan,
                     :func:`~wbc_modes.control.swing.replay.flown_swing`: eq. 19 holds the springs there)
pitch_decoupling     max |φ| along the swing orbits <= tol (§III-B)                           1 - ratio
==================== ======================================================================== =========

The operating energies are [E(v_min), E(v_max)] of the candidate's speed map; both walking directions are
checked (the mirror image of the +x gait).  ``accuracy="search"`` uses a coarse manifold and interpolates the
constraint quantities between its orbits; ``"full"`` the full manifold and exact plans (eq. 15).
"""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .._validate import positive
from ..errors import ConvergenceError, InfeasibleGaitError, ParameterError
from ..modes import compute_eigenmanifold
from ..params import SagittalGeometry
from ..planning import GaitPlan, GaitPlanner, grf_margin
from ..reduced.model import ReducedModel
from .types import ConstraintMargin, DesignEvaluation, DesignSettings, SpeedMap, _c

if TYPE_CHECKING:  # pragma: no cover
    from ..robot.description import RobotDescription
    from ..robot.model import RobotModel

__all__ = ["MANIFOLD_LOW_FRACTION", "ConstraintMargin", "DesignChecker", "DesignEvaluation", "DesignSettings",
           "SpeedMap"]

#: The swing manifold a design is checked on spans ``E_eq + MANIFOLD_LOW_FRACTION ΔE … E_eq + ΔE``: from just
#: above the equilibrium energy (where the mode's orbits shrink to a point) up to the design's energy budget.
MANIFOLD_LOW_FRACTION = 0.01

def _robot_model(robot: RobotModel | RobotDescription | str | os.PathLike[str]) -> RobotModel:
    from ..robot.model import RobotModel

    if isinstance(robot, RobotModel):
        return robot
    if isinstance(robot, (str, os.PathLike)):
        from ..robot import description as robots

        robot = robots.load(robot)
    return RobotModel(robot)


class DesignChecker:
    """The constraints of spring designs for one robot, speed range and μ, with an evaluation cache.

    Args:
        robot: A RobotModel, a RobotDescription, or a robot name / folder path (``robots.load``).
        speeds: (v_min, v_max) [m/s], 0 < v_min < v_max.
        mu: Friction coefficient of the planning (eq. 15; the paper uses 0.8 on the full robot, §VI-A).
        settings: Margins, accuracy, budget.

    Raises:
        ParameterError: bad speeds or μ.
    """

    def __init__(self, robot: RobotModel | RobotDescription | str | os.PathLike[str], speeds: tuple[float, float],
                 mu: float = 0.8, settings: DesignSettings | None = None) -> None:
        try:
            v_min, v_max = (float(v) for v in speeds)
        except (TypeError, ValueError):
            raise ParameterError(f"speeds must be (v_min, v_max) in m/s, got {speeds!r}") from None
        positive(v_min, "v_min")
        if not (math.isfinite(v_max) and v_max > v_min):
            raise ParameterError(f"speeds must satisfy 0 < v_min < v_max (finite), got {speeds!r}")
        self.v_min, self.v_max, self.mu = v_min, v_max, positive(mu, "mu")
        self.settings = settings or DesignSettings()
        self.robot = _robot_model(robot)
        self.desc = self.robot.desc
        self.geometry = SagittalGeometry.from_robot(self.robot)
        self._limits = np.array(self.desc.torque_limit_vector())  # [N m], desc.joint_names order
        self._cache: dict[tuple[float, float, float, str], DesignEvaluation] = {}
        from ..control.swing.design import SwingDesign, SwingGeometry

        self._swing_geometry = SwingGeometry.of(self.robot)  # the swing PD's leg inertia (Pinocchio)
        hold = self.settings.swing_hold or str(self.desc.gait.get("swing_hold", "attack"))  # what it flies
        self._swing_design = SwingDesign(clearance=self.settings.swing_clearance, hold=hold)

    @property
    def swing_design(self) -> Any:
        """The :class:`~wbc_modes.control.swing.design.SwingDesign` of the swing the design is checked on (the
        settings' clearance, the robot's or the settings' hold)."""
        return self._swing_design

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, k_alpha: float, k_r: float, r0: float, accuracy: str = "full") -> DesignEvaluation:
        """Every constraint of the design (k_α [N m/rad], k_r [N/m], r0 [m]), cached.

        Args:
            accuracy: ``"full"`` (final manifold, exact plans at the operating energies) or ``"search"``
                (coarse manifold, quantities interpolated between its orbits).
        """
        if accuracy not in ("full", "search"):
            raise ParameterError(f"accuracy must be 'full' or 'search', got {accuracy!r}")
        key = (round(float(k_alpha), 9), round(float(k_r), 6), round(float(r0), 9), accuracy)
        if key not in self._cache:
            self._cache[key] = self._evaluate(float(k_alpha), float(k_r), float(r0), accuracy == "full")
        return self._cache[key]

    def _evaluate(self, k_alpha: float, k_r: float, r0: float, full: bool) -> DesignEvaluation:
        S, G = self.settings, self.geometry
        sup, swing = G.stability_ratios(k_alpha, k_r, r0)
        f = S.stability_factor
        cons = [_c("stability_support", sup, f, "1", False, f, "2 k_r r0 / (m g): springs carry the weight"),
                _c("stability_swing", swing, f, "1", False, f, "k_alpha / (m g z_eq / 2): swing stiffness > 0")]
        done = lambda sm=None, op=None: DesignEvaluation(k_alpha, k_r, r0, tuple(cons), sm, op,
                                                         "full" if full else "search")
        if min(sup, swing) <= 1.0:
            return done()
        model = ReducedModel(G.params(k_alpha, k_r, r0))
        e_eq = float(model.energy(model.equilibrium(), np.zeros(3)))
        budget, cap = S.energy_budget, S.energy_cap * G.m * G.g * G.workspace.r_max
        for _ in range(3):
            d_e = min(max(budget * 0.5 * G.m * self.v_max**2, 0.5), cap)
            try:
                man = compute_eigenmanifold(model, "swing", (e_eq + MANIFOLD_LOW_FRACTION * d_e, e_eq + d_e),
                                            allow_partial=True,
                                            settings=S.final_manifold if full else S.search_manifold)
            except (ConvergenceError, ValueError) as exc:  # the continuation broke down (ValueError: see report)
                cons.append(_c("gait_range", math.inf, 0.0, "N", True, 1.0,
                               f"no swing mode computed: {' '.join(str(exc).split())[:120]}"))
                return done()
            # the search plans on the grid of its own manifold's integration; the final check at the planner's own
            grid = {} if full else {"steps_per_radian": S.search_manifold.steps_per_radian}
            planner = GaitPlanner(model, man, mu=self.mu, **grid)
            table, marg = self._table(planner, full)
            if (not table or table[-1][1].speed >= 1.05 * self.v_max or not man.continuation["complete"]
                    or d_e >= cap):
                break  # extend the range only for a gait that is too slow on a complete manifold
            budget *= 2.0
        cons.append(_c("gait_range", float(marg[-1]), 0.0, "N", True, 0.5 * G.m * G.g,
                       "GRF margin at the top orbit's turning point: < 0 for a gait with flight (eq. 15)",
                       passed=len(table) >= 2))
        if len(table) < 2:
            return done()
        rows = [(e, p.speed) for e, p in table]
        star = self._slowest(planner, marg, full)
        if star is not None and star[0] < rows[0][0]:
            rows.insert(0, star)
        smap = SpeedMap(tuple(e for e, _ in rows), tuple(v for _, v in rows))
        e_star, v_star = rows[0]
        v_top = smap.speeds[-1]
        e_top = smap.energies[-1]  # outside the speeds reached, the operating range ends at the table's ends
        e_a = e_star if self.v_min < v_star else (e_top if self.v_min > v_top else smap.energy_for(self.v_min))
        e_b = smap.energy_for(self.v_max) if self.v_max <= v_top else e_top
        if full:  # exact inverse speed map (the planner's speed(E), as GaitPlanner.energy_for_speed)
            e_a, e_b = (self._exact_energy(planner, smap, v, e) for v, e in ((self.v_min, e_a), (self.v_max, e_b)))
        cons += [_c("speed_low", v_star, self.v_min, "m/s", True, self.v_min, "slowest gait speed v(E*)"),
                 _c("speed_high", v_top, self.v_max, "m/s", False, self.v_max,
                    f"fastest gait speed computed, E <= {man.energy_range[1]:.4g} J (energy cap E_eq + "
                    f"{S.energy_cap:g} m g r_max = {e_eq + cap:.4g} J)", passed=v_top >= self.v_max)]
        inside = [i for i, e in enumerate(smap.energies) if e_a <= e <= e_b]
        lo, hi = max(0, (inside[0] if inside else 0) - 1), min(len(smap.energies), (inside[-1] if inside else 0) + 2)
        slope = np.diff(smap.speeds[lo:hi]) / np.diff(smap.energies[lo:hi])
        s_min = float(slope.min()) if len(slope) else 0.0
        cons.append(_c("speed_monotonic", s_min, 0.0, "m/s/J", False, float(np.abs(slope).max(initial=1e-9)),
                       "min dv/dE over the operating energies", passed=s_min > 0.0))
        springs = self._springs(k_alpha, k_r, r0)
        if full:
            quant = [self._exact_quantities(model, planner, float(e), springs)
                     for e in np.linspace(e_a, e_b, max(2, S.n_check))]
        else:
            quant = self._interpolated(model, table, springs, e_a, e_b)
        cons += self._gait_constraints(quant, model, r0, springs)
        phi = max(float(np.max(np.abs(o.states[:, 2]))) for o in man.orbits)
        cons.append(_c("pitch_decoupling", phi, S.phi_tol, "rad", True, S.phi_tol, "max |phi| along the orbits"))
        return done(smap, (float(e_a), float(e_b)))

    def _table(self, planner: GaitPlanner, full: bool) -> tuple[list[tuple[float, GaitPlan]], np.ndarray]:
        """(E, plan) at the manifold's orbits above the lowest gait energy (up to the first clearly faster than
        v_max), and the GRF margin (eq. 15) at every orbit's turning point [N]."""
        model, out = planner.model, []
        marg = np.array([float(grf_margin(model.grf(o.states[0, :3]), self.mu)) for o in planner.manifold.orbits])
        for o, mg in zip(planner.manifold.orbits, marg):
            if mg >= 0.0:
                continue
            try:
                out.append((o.energy, planner.touchdown(o.energy)))
            except InfeasibleGaitError:
                continue
            if out[-1][1].speed > 1.1 * self.v_max and len(out) >= 3:
                break
        return out, marg

    def _slowest(self, planner: GaitPlanner, m: np.ndarray, full: bool) -> tuple[float, float] | None:
        """(E*, v(E*)): the lowest gait energy, where the orbit's turning point reaches the friction cone (eq. 15).

        At E* the feasible arc is the whole half-orbit from one turning point (at rest) to the other, so the
        gait has no flight and ``v(E*) = 2 x_amp / (T / 2)`` (x_amp: |x| at the turning point, T: period).
        Full accuracy: E* of :attr:`GaitPlanner.gait_energy_range` and its refined orbit; search: E* and the
        orbit's amplitude and period interpolated between the manifold's orbits.  None if E* lies below the
        manifold (its lowest orbit already has a flight phase: the slowest speed is then that orbit's).
        """
        orbits = planner.manifold.orbits
        k = int(np.argmax(m < 0.0))
        if k == 0:
            return None
        if full:
            e_star = planner.gait_energy_range[0]
            o = planner.manifold.orbit(e_star)
            return e_star, 4.0 * abs(float(o.states[0, 0])) / float(o.period)
        j = slice(max(0, k - 2), min(len(orbits), k + 2))  # quadratic in E through the nearest orbits
        es = np.array([o.energy for o in orbits[j]])
        e_star = float(np.interp(0.0, [m[k], m[k - 1]], [orbits[k].energy, orbits[k - 1].energy]))
        if len(es) >= 3:
            roots = np.roots(np.polyfit(es - es.mean(), m[j], 2)) + es.mean()
            near = [float(r.real) for r in roots if abs(r.imag) < 1e-12 and es[0] <= r.real <= es[-1]]
            e_star = min(near, key=lambda r: abs(r - e_star)) if near else e_star
        amp = np.polyval(np.polyfit(es, [abs(o.states[0, 0]) for o in orbits[j]], min(2, len(es) - 1)), e_star)
        period = np.polyval(np.polyfit(es, [o.period for o in orbits[j]], min(2, len(es) - 1)), e_star)
        return e_star, 4.0 * float(amp) / float(period)

    @staticmethod
    def _exact_energy(planner: GaitPlanner, smap: SpeedMap, v: float, guess: float) -> float:
        e, s = np.asarray(smap.energies), np.asarray(smap.speeds)
        i = int(np.searchsorted(e, guess))
        if not 1 <= i < len(e) or not (s[i - 1] <= v <= s[i]):
            return guess
        lo = e[i - 1] + (1e-4 if i == 1 else 0.0)
        f = lambda x: planner.touchdown(x).speed - v
        try:
            return float(brentq(f, lo, e[i], xtol=1e-5)) if f(lo) < 0.0 < f(e[i]) else guess
        except InfeasibleGaitError:  # no plan just above E* (the feasible arc is entered with ż >= 0)
            return guess

    def gait_limits(self, planner: GaitPlanner, energies: Any, k_alpha: float, k_r: float, r0: float,
                    direction: int = 1, gait: str = "trot") -> list[tuple[float, tuple[ConstraintMargin, ...]]]:
        """The per-energy gait constraints of a design along an existing planner's gaits: which limit binds where.

        For each energy the constraints ``touchdown_load`` … ``swing_torque`` of the table above evaluated on that
        energy's plan alone (eq. 15; one walking direction), e.g. the spring torque the motors hold at its attack
        configuration.  ``planner`` may be the trot's (one pair's model) or the pronk's (both pairs in parallel):
        each diagonal pair's springs hold their own legs either way.

        Args:
            planner: The gait's planner (its reduced model integrates the stance).
            energies: E^d values [J] within the planner's range.
            k_alpha: The design's angular stiffness [N m/rad].
            k_r: The design's radial stiffness [N/m].
            r0: The design's rest length [m].
            direction: +1 / -1.
            gait: ``"trot"`` or ``"pronk"``: the gait of ``planner`` (the swing the controller flies is the gait's).

        Returns:
            ``[(E, constraints), ...]``; an energy without a feasible plan raises.

        Raises:
            InfeasibleGaitError, EnergyOutOfRangeError: from the planner.
        """
        springs = self._springs(k_alpha, k_r, r0)
        out = []
        for e in np.atleast_1d(np.asarray(energies, dtype=np.float64)):
            quant = self._quantities(planner.model, planner.touchdown(float(e), direction), springs, gait)
            out.append((float(e), tuple(self._gait_constraints([quant], planner.model, r0, springs))))
        return out

    def _springs(self, k_alpha: float, k_r: float, r0: float):  # type: ignore[no-untyped-def]
        from ..robot.springs import JointSprings

        return JointSprings(self.desc, k_alpha=k_alpha, k_r=k_r, r0=r0)

    def _exact_quantities(self, model: ReducedModel, planner: GaitPlanner, e: float, springs: Any
                          ) -> dict[str, float] | None:  # the design is for trotting (module docstring)
        try:
            return self._quantities(model, planner.touchdown(e), springs)
        except InfeasibleGaitError:
            return None

    def _quantities(self, model: ReducedModel, plan: GaitPlan, springs: Any, gait: str = "trot") -> dict[str, float]:
        """Leg lengths and angles, touch-down load and spring torques along one stance (both directions)."""
        from ..modes._shooting_kernel import double_support_rhs  # eq. (7), u_p = 0, compiled

        sol = solve_ivp(double_support_rhs(model), (0.0, plan.t_stance), np.concatenate([plan.x_b, plan.xdot_b]),
                        rtol=1e-9, atol=1e-11, t_eval=np.linspace(0.0, plan.t_stance, self.settings.n_stance))
        P = model.h(sol.y[:3].T)  # (n, 4) from touch-down (= attack configuration) to take-off
        P = np.concatenate([P, P[:, [2, 3, 0, 1]] * np.array([-1.0, 1.0, -1.0, 1.0])])  # and walking towards -x
        ws = self.geometry.workspace
        r = P[:, [1, 3]]
        Pc = P.copy()
        Pc[:, [1, 3]] = np.clip(r, ws.r_min + 1e-9, ws.r_max - 1e-9)
        ratio, worst = 0.0, (0.0, 1.0)
        n = len(P) // 2
        for sp, idx in zip(springs.pairs, springs.pair_indices):  # the attack configurations, both directions
            tau = np.abs(sp.torques_exact(sp.configuration(Pc[[0, n]])))
            rr = tau / self._limits[idx]
            j = np.unravel_index(int(np.argmax(rr)), rr.shape)
            if rr[j] > ratio:
                ratio, worst = float(rr[j]), (float(tau[j]), float(self._limits[idx][j[1]]))
        # the swing the controller flies: eq. (19)'s targets of this energy's physics design replayed on the plan
        sw_ratio, sw, r_sw, t_sw = self._flown_swing(model, plan, springs, gait)
        knee = min(self._knee_height(leg, P[:, [2 * k, 2 * k + 1]]) for k, leg in enumerate(
            (springs.pairs[0].hind, springs.pairs[0].front)))
        return {"r_max": float(r.max()), "r_min": float(r.min()), "alpha": float(np.abs(P[:, [0, 2]]).max()),
                "knee": knee,
                "fz": float(np.min(plan.grf_touchdown[1::2])), "torque_ratio": ratio, "torque": worst[0],
                "torque_limit": worst[1], "swing_ratio": sw_ratio, "swing_torque": sw[0], "swing_limit": sw[1],
                "swing_length": r_sw, "swing_time": t_sw}

    def _flown_swing(self, model: ReducedModel, plan: GaitPlan, springs: Any, gait: str = "trot"
                     ) -> tuple[float, tuple[float, float], float, float]:
        """The largest spring torque over τ_max of the swing pair while it is shortened along the flown swing
        (:func:`~wbc_modes.control.swing.replay.flown_swing`, the settings of
        :func:`~wbc_modes.control.swing.design.swing_settings_from_plan`: the controller's own code), both
        walking directions being mirror images: ``(ratio, (|τ|, τ_max), r [m], t since lift-off [s])``."""
        from ..control.swing.design import swing_settings_from_plan
        from ..control.swing.path import stance_states
        from ..control.swing.replay import flown_swing

        stance = stance_states(model, plan) if gait == "trot" else None  # the pronk swings within its flight
        st = swing_settings_from_plan(plan, model, self._swing_geometry, gait, self._swing_design, stance=stance,
                                      springs=springs)
        fs = flown_swing(self.robot, springs, model, plan, st, gait, stance=stance)
        ratio, k, j = fs.worst_shortened(float(plan.r_atk))
        if k < 0:
            return 0.0, (0.0, 1.0), math.nan, math.nan
        tau = abs(float(fs.tau_spring[k, j]))
        return ratio, (tau, tau / ratio if ratio > 0 else 1.0), float(fs.r[k, j // 2]), float(fs.t[k])

    def _knee_height(self, leg: Any, polar: np.ndarray) -> float:
        """Lowest knee height over the ground [m] of ``leg`` at world polar (α, r) (n, 2) of a foot on the ground,
        trunk level (the swing orbits do not pitch, §III-B); the foot centre is ρ above the ground."""
        a, r = polar[:, 0], np.clip(polar[:, 1], self.geometry.workspace.r_min + 1e-9, self.geometry.workspace.r_max - 1e-9)
        hip = np.asarray(leg.hip)
        foot = hip + np.stack([r * np.sin(a), -r * np.cos(a)], axis=-1)
        knee = leg.knee(leg.ik(foot))
        return float(np.min(knee[:, 1] - foot[:, 1])) + float(self.desc.foot_radius)

    def _interpolated(self, model: ReducedModel, table: list, springs: Any, e_a: float, e_b: float) -> list:
        """Search accuracy: the quantities at the orbits in [e_a, e_b], and interpolated at e_a and e_b."""
        es = np.array([e for e, _ in table])
        i0 = max(0, int(np.searchsorted(es, e_a)) - 1)
        i1 = min(len(es), int(np.searchsorted(es, e_b, side="right")) + 1)
        rows = [self._quantities(model, table[i][1], springs) for i in range(i0, i1)]
        es = es[i0:i1]
        out = [rows[i] for i in range(len(rows)) if e_a < es[i] < e_b]
        for e in (e_a, e_b):
            out.append({k: float(np.interp(e, es, [q[k] for q in rows])) for k in rows[0]})
        return out

    def _gait_constraints(self, quant: list, model: ReducedModel, r0: float, springs: Any) -> list[ConstraintMargin]:
        S, G = self.settings, self.geometry
        ws = G.workspace
        width = ws.r_max - ws.r_min
        ok = [q for q in quant if q is not None]
        w_foot = 0.5 * G.m * G.g
        lam = S.min_touchdown_load
        fz = min(q["fz"] for q in ok) if len(ok) == len(quant) else 0.0  # a missing plan: no feasible touch-down
        z_eq = model.params.z_eq
        r_hi, r_lo = max([q["r_max"] for q in ok] + [z_eq]), min([q["r_min"] for q in ok] + [z_eq])
        a_lim = min(ws.alpha_max, -ws.alpha_min)
        knee = min(q["knee"] for q in ok) if ok else -math.inf
        alpha = max(q["alpha"] for q in ok) if ok else math.inf
        tq = max(ok, key=lambda q: q["torque_ratio"]) if ok else {"torque_ratio": math.inf, "torque": math.inf,
                                                                  "torque_limit": 1.0}
        sw = max(ok, key=lambda q: q["swing_ratio"]) if ok else {"swing_torque": math.inf, "swing_limit": 1.0,
                                                                 "swing_length": math.nan, "swing_time": math.nan}
        f_sw = S.swing_torque_fraction
        tau_fix = np.abs(springs.torques(np.array(self.desc.q_fix_joints())))
        jf = int(np.argmax(tau_fix / self._limits))
        return [
            _c("touchdown_load", fz, lam * w_foot, "N", False, (1.0 - lam) * w_foot, "min per-foot F_z at touch-down"),
            _c("reach", r_hi, ws.r_max, "m", True, width, "longest leg at attack / in stance / standing"),
            _c("fold", r_lo, ws.r_min, "m", False, width, "shortest leg in stance / standing"),
            _c("leg_angle", alpha, a_lim, "rad", True, a_lim, "largest |alpha| at attack / in stance"),
            _c("knee_clearance", knee, S.knee_clearance, "m", False, max(S.knee_clearance, 1e-3),
               "lowest knee (joint centre) over the ground at attack / in stance"),
            _c("spring_torque", tq["torque"], tq["torque_limit"], "N m", True, tq["torque_limit"],
               "largest |tau_k| / tau_max at the attack configurations (held by the motors in flight)"),
            _c("retract_torque", float(tau_fix[jf]), float(self._limits[jf]), "N m", True, float(self._limits[jf]),
               "largest |tau_k| at the retracted q_fix"),
            _c("swing_torque", sw["swing_torque"], f_sw * sw["swing_limit"], "N m", True, sw["swing_limit"],
               f"largest |tau_k| of the swing pair shortened along the flown swing (eq. 19's targets, clearance "
               f"{S.swing_clearance:g} m; r = {sw['swing_length']:.3f} m at {sw['swing_time']:.3f} s after "
               f"lift-off) <= {f_sw:g} tau_max"),
        ]

    # ------------------------------------------------------------------ search
