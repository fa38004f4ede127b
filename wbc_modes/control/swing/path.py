"""The swing planned with the springs: a minimum-cost path of the swing legs, per energy (paper §VI-B).

Eq. (19) holds the swing legs against their springs (``f_k`` cancels them); this module instead plans the swing
as a boundary-value problem on the leg's own dynamics (:mod:`~wbc_modes.control.swing.leg_dynamics`), so that the
motors add only what the springs do not:

* **Timeline** (from the plan of E^d, eq. 15).  A trot pair swings from its take-off to its next touch-down,
  T = t_st + 2 t_fl: a flight, the other pair's stance, a flight; a pronk's legs swing within the flight,
  T = t_fl.  The hips ride at the reduced model's trunk height (φ ≡ 0 on the mode): ballistic from the
  take-off state in flight, eq. (7) from the touch-down state in stance (:func:`stance_states`); the legs feel
  the field a = g⃗ − ẍ_trunk (zero in flight).
* **Boundary values.**  At take-off the leg leaves the ground with the polar state of the stance leg,
  (p, ṗ) = (h(x_TO), ∂h/∂x_b ẋ_TO) (eq. 5); at touch-down it is at the attack configuration p_atk at rest
  relative to the trunk (the trot's touch-down of eq. 15), reached ``hold_fraction`` of the last flight early and
  held (a touch-down earlier than planned then meets a leg at rest, not one still swinging near the ground).
* **Path.**  (β, r)(t) are quintic B-splines; one polar path serves the hind and the front leg of a pair, so the
  pair's feet line stays parallel to the trunk (α = β); the springs' torques are the pair's closed-chain ones
  (:class:`~wbc_modes.robot.springs.JointSprings`: through the feet line a leg's spring torque depends on its
  partner's angles, so the hind hip carries more of the pair's angular torque than the front one).
* **Cost** (per swing, both legs of the pair, each joint): the electrical energy of the motors
  ∫ max(u θ̇ + R u² / k_t², 0) dt (mechanical power plus copper losses, no regeneration) plus ``abs_work_weight``
  times their |work| ∫ |u θ̇| dt, the two measures of the energy accounting (``sim.metrics.energy``), with the
  kinks smoothed over ``smoothing`` [W]; plus, in the other pair's stance, the stance hips' least copper loss
  for the legs' reaction moment R_φ on the trunk, ∫ R R_φ² / (2 k_t²) dt (the stance motors must cancel it to keep
  the trunk on its mode: a swing that rides its springs by swinging fast under a loaded trunk costs there).
* **Constraints.**  The foot clears the ground, z_hip(t) − r cos β ≥ c (the foot sphere's centre over the
  feet-centre ground of the reduced model) in the other pair's stance, and in the first and last flight by what
  the ballistic trunk gives a foot at rest in it, min(c, z_hip(t) − z_hip(t_TO)); |u| ≤ ``torque_fraction`` τ_max; the reach; and in each flight the
  trunk's pitch from the legs' reaction, I_b φ̈ = −Σ (τ_hip,net + x_hip F_z) (the joint's net torque and the hip
  force's moment; in a trot flight the lifting pair at path time s and the landing pair at T − t_fl + s),
  stays within ``pitch_max`` (an unplanned pendulum swing of the lifting legs turns the trunk by degrees).

The problem is built and inspected apart from solving it (:class:`SwingProblem`, :meth:`SwingProblem.solve`,
:meth:`SwingProblem.violations`), solved by SLSQP from several starts (a uniform swing, the pendulum in the first
flight, the angular spring's own swing over an odd number of its half periods, and the nearest solved energy's
path) with the gradients of the pointwise terms chained through the spline, and its best feasible path is
returned with its costs (:class:`SwingPath`): within the spline family and the constraints, the least cost a
swing can have — the bound the controller's flown swing is measured against.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...errors import ParameterError
from .leg_dynamics import LegDynamics
from .path_settings import PathSettings

if TYPE_CHECKING:  # pragma: no cover
    from ...gait_plan import GaitPlan
    from ...reduced.model import ReducedModel

__all__ = ["PathCosts", "PathSettings", "SwingPath", "SwingProblem", "SwingTimeline", "stance_states",
           "swing_timeline"]

Array = NDArray[np.float64]


def stance_states(model: ReducedModel, plan: GaitPlan, n: int = 200) -> tuple[Array, Array, Array]:
    """The reduced model's stance from the planned touch-down state (eq. 7, u_p = 0, RK4 over t_stance).

    Returns:
        ``(t, x, xdd)``: times (n + 1,) [s], states [x, z, φ, ẋ, ż, φ̇] (n + 1, 6) and accelerations (n + 1, 3).
    """
    from ...modes._shooting_kernel import rk4_double_support  # compiled (numba, cached on disk)

    dt = plan.t_stance / n
    xs, acc = rk4_double_support(model, np.concatenate([plan.x_b, plan.xdot_b]), dt, n)
    return np.linspace(0.0, plan.t_stance, n + 1), xs, acc


class SwingTimeline(NamedTuple):
    """The trunk under a swing, on the path's grid.

    Attributes:
        t: Path time since the take-off (N,) [s].
        z_hip: Hip height over the feet-centre ground (reduced model) (N,) [m].
        field: g⃗ − ẍ_trunk in the trunk frame (N, 2) [m/s²] (zero in flight).
        flight: Whether the trunk is ballistic at each sample (N,).
        flights: ``(start, end)`` of each flight [s].
        pairs: Swinging pairs whose reaction turns the trunk in a flight (trot 1 per flight end, pronk 2).
    """

    t: Array
    z_hip: Array
    field: Array
    flight: Array
    flights: tuple[tuple[float, float], ...]
    pairs: int


def swing_timeline(model: ReducedModel, plan: GaitPlan, gait: str, rate: float) -> SwingTimeline:
    """The trunk under a swing of ``gait`` (see the module docstring), sampled at ``rate`` [1/s]."""
    g = float(model.params.g)
    t_fl, t_st = float(plan.t_flight), float(plan.t_stance)
    z_to, zd_to = float(plan.x_b_takeoff[1]), float(plan.xdot_b_takeoff[1])
    if gait == "trot":
        T = t_st + 2 * t_fl
    elif gait == "pronk":
        T = t_fl
    else:
        raise ParameterError(f"gait must be 'trot' or 'pronk', got {gait!r}")
    n = max(int(math.ceil(T * rate)), 40)
    t = np.linspace(0.0, T, n + 1)
    z = np.empty_like(t)
    a = np.zeros((t.size, 2))
    fl = np.ones(t.size, dtype=bool)
    if gait == "trot":
        ts, xs, acc = stance_states(model, plan)
        in_st = (t > t_fl) & (t < t_fl + t_st)
        s1 = np.where(t <= t_fl, t, t - t_fl - t_st)  # time into flight 1 / flight 2
        z[:] = z_to + zd_to * s1 - 0.5 * g * s1 * s1
        tt = t[in_st] - t_fl
        a_ = model.params.a
        zh = np.minimum(xs[:, 1] - a_ * np.sin(xs[:, 2]), xs[:, 1] + a_ * np.sin(xs[:, 2]))
        z[in_st] = np.interp(tt, ts, zh)
        a[in_st, 0] = -np.interp(tt, ts, acc[:, 0])
        a[in_st, 1] = -g - np.interp(tt, ts, acc[:, 1])
        fl[in_st] = False
        flights = ((0.0, t_fl), (t_fl + t_st, T))
        pairs = 1
    else:
        z[:] = z_to + zd_to * t - 0.5 * g * t * t
        flights = ((0.0, T),)
        pairs = 2
    return SwingTimeline(t, z, a, fl, flights, pairs)


class PathCosts(NamedTuple):
    """A swing's motor costs per swing of one pair (both legs, every joint) [J].

    Attributes:
        electrical: ∫ max(u θ̇ + R u²/k_t², 0) dt.
        abs_work: ∫ |u θ̇| dt.
        positive_work: ∫ max(u θ̇, 0) dt per joint.
        copper: ∫ R u²/k_t² dt.
        max_torque: max |u| [N m].
        max_pitch: Largest trunk pitch the legs' reaction causes in a flight [rad].
        min_clearance: Least foot clearance over the ground [m].
        compensation: The stance motors' copper loss for the legs' reaction moment in the other pair's stance,
            ∫ R/k_t² · R_φ²/2 dt (the two stance hips share the moment R_φ: the least loss that cancels it) [J]
            (not in ``electrical``: the energy accounting counts it in stance).
    """

    electrical: float
    abs_work: float
    positive_work: float
    copper: float
    max_torque: float
    max_pitch: float
    min_clearance: float
    compensation: float = 0.0


def _basis(knots: Array, k: int, n_c: int, t: Array) -> tuple[Array, Array, Array]:
    from scipy.interpolate import BSpline  # slow to import: only when a path is planned

    spl = BSpline(knots, np.eye(n_c), k, extrapolate=False)
    out = []
    for d in range(3):
        s = spl if d == 0 else spl.derivative(d)
        B = s(t)
        B[np.isnan(B)] = 0.0
        out.append(B)
    return out[0], out[1], out[2]


@dataclass
class SwingProblem:
    """The swing's boundary-value problem of one energy, built and inspectable before it is solved.

    Attributes:
        legs: The swinging pair's legs (hind, front) as :class:`LegDynamics`.
        hips_x: The legs' hip positions along the trunk [m] (their reaction's moment arm).
        timeline: The trunk under the swing.
        p0, pd0: Polar state (β, r) and its rate at take-off.
        p1, pd1: At touch-down.
        clearance: c [m].
        tau_max: Motor torque limit of the path [N m] (``torque_fraction`` × the joints' limit).
        pitch_inertia: The trunk's pitch inertia I_b without the legs [kg m²].
        pair_springs: The pair's spring torques (N, 4) of its joints [hind hip, hind knee, front hip, front knee]
            (N, 4) (the robot's closed-chain potential; ``None``: each leg's own eq. 10).
        settings: The path settings.
    """

    legs: tuple[LegDynamics, ...]
    hips_x: tuple[float, ...]
    timeline: SwingTimeline
    p0: Array
    pd0: Array
    p1: Array
    pd1: Array
    clearance: float
    tau_max: float
    pitch_inertia: float
    settings: PathSettings = field(default_factory=PathSettings)
    pair_springs: Callable[[Array], Array] | None = None

    def __post_init__(self) -> None:
        s = self.settings
        self.T = float(self.timeline.t[-1])
        self.n_c = s.control_points
        k = 5
        inner = np.linspace(0.0, self.T, self.n_c - k + 1)
        self.knots = np.concatenate([[0.0] * k, inner, [self.T] * k])
        self.B0, self.B1, self.B2 = _basis(self.knots, k, self.n_c, self.timeline.t)
        self.dt = np.gradient(self.timeline.t)
        self.loss = s.resistance / s.torque_constant**2  # [W/(N m)²]
        l1, l2 = self.legs[0].l1, self.legs[0].l2
        self.r_lo, self.r_hi = abs(l1 - l2) + s.length_margin, l1 + l2 - s.length_margin
        # flight windows: indices of each flight and the path samples whose reaction acts in it
        tl = self.timeline
        # boundary values fixed in the coefficients: c₀ = p, c₁ = p + ṗ h / k at each end (clamped spline)
        h = self.knots[k + 1] - self.knots[k]
        last_flight = self.timeline.flights[-1][1] - self.timeline.flights[-1][0]
        # a spline is constant on a knot interval whose k + 1 coefficients are equal
        j = int(math.floor(s.hold_fraction * last_flight / h))  # whole knot intervals within the last flight
        self.n_hold = k - 2 + j if j > 0 else 0
        self._fixed = {}
        for j in range(2):
            off = j * self.n_c
            self._fixed[off] = self.p0[j]
            self._fixed[off + 1] = self.p0[j] + self.pd0[j] * h / k
            self._fixed[off + self.n_c - 1] = self.p1[j]
            if not (s.free_arrival and j == 0):  # the angle's rate at the touch-down is free (free_arrival)
                self._fixed[off + self.n_c - 2] = self.p1[j] - self.pd1[j] * h / k
            for m in range(self.n_hold):  # the attack configuration held over the last knot intervals
                self._fixed[off + self.n_c - 3 - m] = self.p1[j]
        self._free = np.array([i for i in range(2 * self.n_c) if i not in self._fixed])
        self._fixed_idx = np.array(list(self._fixed))
        self._fixed_val = np.array(list(self._fixed.values()))
        # the clearance asked for: c, less in the first and last flight, where the trunk carries the foot off and
        # onto the ground (ballistic: a foot at rest in the trunk clears the ground by z_hip(t) − z_hip(t_TO))
        tl = self.timeline
        self.required_clearance = np.full(tl.t.size, float(self.clearance))
        for (a, b), z_end in ((tl.flights[0], tl.z_hip[0]), (tl.flights[-1], tl.z_hip[-1])):
            m = (tl.t >= a - 1e-12) & (tl.t <= b + 1e-12)
            self.required_clearance[m] = np.minimum(self.required_clearance[m], np.maximum(tl.z_hip[m] - z_end, 0.0))
        self._flight_idx = []
        for (a, b) in tl.flights:
            self._flight_idx.append(np.nonzero((tl.t >= a - 1e-12) & (tl.t <= b + 1e-12))[0])
        n = tl.t.size  # the flight pitch is linear in the reaction moments: its matrix, once
        self._pitch_matrix = np.stack([self._pitch(e) for e in np.eye(n)], axis=1)
        self._lin_key: bytes | None = None
        self._lin: dict[str, Array] = {}

    # ------------------------------------------------------------------ evaluation
    def coefficients(self, x: Array) -> Array:
        """All spline coefficients (β then r) from the free ones ``x`` (the boundary values fix four per coordinate)."""
        c = np.empty(2 * self.n_c)
        c[self._free] = x
        c[self._fixed_idx] = self._fixed_val
        return c

    def free(self, c: Array) -> Array:
        """The free coefficients of ``c``."""
        return np.asarray(c, dtype=np.float64)[self._free]

    def polar(self, c: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
        cb, cr = c[:self.n_c], c[self.n_c:]
        return (self.B0 @ cb, self.B0 @ cr, self.B1 @ cb, self.B1 @ cr, self.B2 @ cb, self.B2 @ cr)

    def evaluate(self, c: Array) -> dict[str, object]:
        """Everything of the path with coefficients ``c``: joints, torques, power, clearance, pitch."""
        b, r, bd, rd, bdd, rdd = self.polar(c)
        l1, l2 = self.legs[0].l1, self.legs[0].l2
        rr = np.clip(r, abs(l1 - l2) + 1e-3, l1 + l2 - 1e-3)  # the IK's domain while the solver explores
        tl = self.timeline
        joints, torques, power, react = [], [], [], np.zeros(tl.t.size)
        jps = [leg.joints_from_polar(b, rr, bd, rd, bdd, rdd) for leg in self.legs]
        springs: list[Array | None] = [None] * len(self.legs)
        if self.pair_springs is not None:
            tau = self.pair_springs(np.concatenate([jps[0].q, jps[1].q], axis=1))
            springs = [tau[:, 0:2], tau[:, 2:4]]
        for leg, hx, jp, sp in zip(self.legs, self.hips_x, jps, springs):
            idy = leg.inverse_dynamics(jp, tl.field, sp)
            F = leg.hip_force(jp, tl.field)
            react += -idy.net[:, 0] - hx * F[:, 1]
            joints.append(jp)
            torques.append(idy)
            power.append(idy.motor * jp.qd)
        pitch = self._pitch(react)
        clear = tl.z_hip - r * np.cos(b)
        return {"beta": b, "r": r, "beta_d": bd, "r_d": rd, "joints": joints, "torques": torques,
                "power": power, "pitch": pitch, "clearance": clear, "reaction": react}

    def _pitch(self, react: Array) -> Array:
        """Trunk pitch within each flight from the reaction torques of both pairs (zero outside) (N,)."""
        tl = self.timeline
        out = np.zeros(tl.t.size)
        t = tl.t
        for (a, b), idx in zip(tl.flights, self._flight_idx):
            s = t[idx] - a
            if tl.pairs == 2:  # pronk: both pairs swing the same path
                tot = 2.0 * react[idx]
            else:  # trot: the lifting pair (path time s) and the landing pair (T − t_fl + s)
                d = b - a
                tot = np.interp(s, t, react) + np.interp(self.T - d + s, t, react)
            acc = tot / self.pitch_inertia  # the reaction is the torque on the trunk
            rate = np.concatenate([[0.0], np.cumsum(0.5 * (acc[1:] + acc[:-1]) * np.diff(s))])
            ang = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(s))])
            out[idx] = ang
        return out

    # ------------------------------------------------------------------ pointwise terms and their derivatives
    def _pointwise(self, X: Array) -> tuple[Array, Array, Array]:
        """Per sample, from X = (β, r, β̇, ṙ, β̈, r̈) (6, N): the objective's density [W] (smoothed electrical
        power + weight × |power| of every joint, and the stance hips' compensation), the motor torques (N, 4)
        (hind hip, hind knee, front hip, front knee) [N m] and the reaction moment on the trunk (N,) [N m]."""
        b, r, bd, rd, bdd, rdd = X
        l1, l2 = self.legs[0].l1, self.legs[0].l2
        rr = np.clip(r, abs(l1 - l2) + 1e-3, l1 + l2 - 1e-3)  # the IK's domain while the solver explores
        tl = self.timeline
        jps = [leg.joints_from_polar(b, rr, bd, rd, bdd, rdd) for leg in self.legs]
        springs: list[Array | None] = [None] * len(self.legs)
        if self.pair_springs is not None:
            tau = self.pair_springs(np.concatenate([jps[0].q, jps[1].q], axis=1))
            springs = [tau[:, 0:2], tau[:, 2:4]]
        st = self.settings
        eps2 = st.smoothing**2
        dens = np.zeros(b.shape[0])
        react = np.zeros(b.shape[0])
        U = []
        for leg, hx, jp, sp in zip(self.legs, self.hips_x, jps, springs):
            idy = leg.inverse_dynamics(jp, tl.field, sp)
            F = leg.hip_force(jp, tl.field)
            react += -idy.net[:, 0] - hx * F[:, 1]
            u = idy.motor
            P = u * jp.qd
            x = P + self.loss * u * u
            dens += np.sum(0.5 * (x + np.sqrt(x * x + eps2)) + st.abs_work_weight * np.sqrt(P * P + eps2), axis=1)
            U.append(u)
        dens += np.where(tl.flight, 0.0, 0.5 * self.loss * react**2)
        return dens, np.concatenate(U, axis=1), react

    _STEPS = np.array([1e-6, 1e-7, 1e-5, 1e-6, 1e-4, 1e-5])  # FD steps of (β, r, β̇, ṙ, β̈, r̈)

    def _linearise(self, x: Array) -> dict[str, Array]:
        """The pointwise terms at the free coefficients ``x`` and their derivatives by each polar input
        (forward differences, one per input: 7 evaluations of the pointwise terms, whatever the coefficients)."""
        key = x.tobytes()
        if self._lin_key == key and "d" in self._lin:
            return self._lin
        X, f0 = self._values(x)
        d = []
        for j, h in enumerate(self._STEPS):
            Xh = X.copy()
            Xh[j] += h
            fj = self._pointwise(Xh)
            d.append(tuple((a - b) / h for a, b in zip(fj, f0)))
        self._lin_key, self._lin = key, {"X": X, "f": f0, "d": d}
        return self._lin

    def _values(self, x: Array) -> tuple[Array, tuple[Array, Array, Array]]:
        """The polar inputs and the pointwise terms at ``x`` (kept for the derivatives at the same point)."""
        key = x.tobytes()
        if self._lin_key == key:
            return self._lin["X"], self._lin["f"]
        X = np.stack(self.polar(self.coefficients(x)))
        f0 = self._pointwise(X)
        self._lin_key, self._lin = key, {"X": X, "f": f0}
        return X, f0

    def _chain(self, per_input: list[Array]) -> Array:
        """∂(·)/∂x of a pointwise quantity from its derivatives by the six polar inputs (each (N,) or (N, m))."""
        Bs = (self.B0, self.B0, self.B1, self.B1, self.B2, self.B2)
        J = np.zeros(per_input[0].shape[1:] + (self.timeline.t.size, 2 * self.n_c)) if per_input[0].ndim > 1 else \
            np.zeros((self.timeline.t.size, 2 * self.n_c))
        for j, (D, B) in enumerate(zip(per_input, Bs)):
            cols = slice(0, self.n_c) if j % 2 == 0 else slice(self.n_c, 2 * self.n_c)
            if D.ndim == 1:
                J[:, cols] += D[:, None] * B
            else:
                J[..., cols] += np.moveaxis(D, 1, 0)[:, :, None] * B[None]
        return J[..., self._free]

    def objective_free(self, x: Array) -> float:
        """:meth:`objective` of the free coefficients."""
        return float(np.sum(self._values(x)[1][0] * self.dt))

    def objective_gradient(self, x: Array) -> Array:
        """∂ objective / ∂x (the free coefficients)."""
        lin = self._linearise(x)
        return self._chain([d[0] * self.dt for d in lin["d"]]).sum(axis=0)

    def inequalities_free(self, x: Array) -> Array:
        """:meth:`inequalities` of the free coefficients."""
        return self.inequalities(self.coefficients(x))

    def inequality_jacobian(self, x: Array) -> Array:
        """∂ inequalities / ∂x, row for row as :meth:`inequalities`."""
        lin = self._linearise(x)
        b, r = lin["X"][0], lin["X"][1]
        Z = [np.zeros_like(b)] * 4
        rows = [self._chain([r * np.sin(b) / 0.01, -np.cos(b) / 0.01, *Z])]  # clearance: z − r cos β
        dr = self._chain([np.zeros_like(b), np.ones_like(b) / 0.01, *Z])
        rows += [dr, -dr]
        dU = self._chain([d[1] for d in lin["d"]])  # (4, N, n_free)
        for leg in range(2):
            for k in (2 * leg, 2 * leg + 1):
                rows += [-dU[k] / self.tau_max, dU[k] / self.tau_max]
        dR = self._chain([d[2] for d in lin["d"]])  # (N, n_free)
        dphi = self._pitch_matrix @ dR
        pm = self.settings.pitch_max
        for idx in self._flight_idx:
            rows += [-dphi[idx] / pm, dphi[idx] / pm]
        return np.concatenate(rows, axis=0)

    def costs(self, c: Array) -> PathCosts:
        """The path's costs (unsmoothed)."""
        ev = self.evaluate(c)
        el = ab = pos = cu = 0.0
        tmax = 0.0
        for idy, P in zip(ev["torques"], ev["power"]):  # type: ignore[call-overload]
            u = idy.motor
            cop = self.loss * u * u
            w = self.dt[:, None]
            el += float(np.sum(np.maximum(P + cop, 0.0) * w))
            ab += float(np.sum(np.abs(P) * w))
            pos += float(np.sum(np.maximum(P, 0.0) * w))
            cu += float(np.sum(cop * w))
            tmax = max(tmax, float(np.max(np.abs(u))))
        return PathCosts(el, ab, pos, cu, tmax, float(np.max(np.abs(ev["pitch"]))),  # type: ignore[arg-type]
                         float(np.min(ev["clearance"])), self._compensation(ev["reaction"]))  # type: ignore[arg-type]

    def _compensation(self, react: Array) -> float:
        """∫ over the other pair's stance of the stance hips' least copper loss for the reaction moment [J]."""
        st = ~self.timeline.flight
        return float(np.sum(0.5 * self.loss * react[st] ** 2 * self.dt[st]))

    def objective(self, c: Array) -> float:
        """Smoothed electrical energy + ``abs_work_weight`` × smoothed |work| [J]."""
        s = self.settings
        ev = self.evaluate(c)
        eps2 = s.smoothing**2
        J = 0.0
        for idy, P in zip(ev["torques"], ev["power"]):  # type: ignore[call-overload]
            u = idy.motor
            x = P + self.loss * u * u
            el = 0.5 * (x + np.sqrt(x * x + eps2))
            ab = np.sqrt(P * P + eps2)
            J += float(np.sum((el + s.abs_work_weight * ab) * self.dt[:, None]))
        return J + self._compensation(ev["reaction"])  # type: ignore[arg-type]

    def inequalities(self, c: Array) -> Array:
        """≥ 0 where the path is feasible: clearance, torque, reach, flight pitch (scaled to O(1))."""
        ev = self.evaluate(c)
        r = ev["r"]
        g = [(ev["clearance"] - self.required_clearance) / 0.01, (r - self.r_lo) / 0.01, (self.r_hi - r) / 0.01]  # type: ignore[operator]
        for idy in ev["torques"]:  # type: ignore[union-attr]
            u = idy.motor
            g += [(self.tau_max - u[:, 0]) / self.tau_max, (self.tau_max + u[:, 0]) / self.tau_max,
                  (self.tau_max - u[:, 1]) / self.tau_max, (self.tau_max + u[:, 1]) / self.tau_max]
        pm = self.settings.pitch_max
        ph = ev["pitch"]
        for idx in self._flight_idx:
            g += [(pm - ph[idx]) / pm, (pm + ph[idx]) / pm]  # type: ignore[index]
        return np.concatenate(g)

    def violations(self, c: Array) -> dict[str, float]:
        """The least margin of each constraint group at ``c`` (negative: violated), in its own unit."""
        ev = self.evaluate(c)
        r = ev["r"]
        out = {"clearance [m]": float(np.min(ev["clearance"] - self.required_clearance)),  # type: ignore[operator]
               "reach low [m]": float(np.min(r - self.r_lo)), "reach high [m]": float(np.min(self.r_hi - r))}  # type: ignore[operator]
        out["torque [N m]"] = float(min(self.tau_max - np.max(np.abs(t.motor)) for t in ev["torques"]))  # type: ignore[union-attr]
        out["flight pitch [rad]"] = float(self.settings.pitch_max - np.max(np.abs(ev["pitch"])))  # type: ignore[arg-type]
        return out

    def equalities(self, c: Array) -> Array:
        """Boundary values (β, r, β̇, ṙ at both ends)."""
        cb, cr = c[:self.n_c], c[self.n_c:]
        B0, B1 = self.B0, self.B1
        return np.array([B0[0] @ cb - self.p0[0], B0[0] @ cr - self.p0[1],
                         (B1[0] @ cb - self.pd0[0]) * 0.05, (B1[0] @ cr - self.pd0[1]) * 0.05,
                         B0[-1] @ cb - self.p1[0], B0[-1] @ cr - self.p1[1],
                         (B1[-1] @ cb - self.pd1[0]) * 0.05, (B1[-1] @ cr - self.pd1[1]) * 0.05])

    # ------------------------------------------------------------------ starts and solve
    def fit(self, beta: Array, r: Array) -> Array:
        """Spline coefficients nearest to a sampled polar path (least squares on the grid)."""
        cb, *_ = np.linalg.lstsq(self.B0, beta, rcond=None)
        cr, *_ = np.linalg.lstsq(self.B0, r, rcond=None)
        c = np.concatenate([cb, cr])
        c[self._fixed_idx] = self._fixed_val
        return c

    def fit_coefficients(self, c: Array) -> Array:
        """Another energy's coefficients (normalised time: the same knots relative to T) with this problem's
        boundary values (the continuation's start)."""
        out = np.array(c, dtype=np.float64)
        out[self._fixed_idx] = self._fixed_val
        return out

    def starts(self) -> dict[str, Array]:
        """Initial guesses: a uniform swing, the pendulum in the first flight, the angular spring's own swing."""
        tl = self.timeline
        t, T = tl.t, self.T
        b0, b1 = float(self.p0[0]), float(self.p1[0])
        z_min = tl.z_hip - self.clearance - 0.005

        def r_clear(beta: Array) -> Array:
            return np.clip(np.minimum(z_min / np.maximum(np.cos(beta), 0.2), self.p1[1]), self.r_lo + 1e-3,
                           self.r_hi - 1e-3)

        out = {}
        w = 0.5 - 0.5 * np.cos(math.pi * t / T)
        b = b0 + (b1 - b0) * w
        out["uniform"] = self.fit(b, r_clear(b))
        t_fl = tl.flights[0][1] - tl.flights[0][0]
        w = 0.5 - 0.5 * np.cos(math.pi * np.clip(t / t_fl, 0.0, 1.0))  # the pendulum in the first flight, held
        b = b0 + (b1 - b0) * w
        out["early"] = self.fit(b, r_clear(b))
        # the angular spring's own swing: an odd number of its half periods over T (−A → +A at no cost)
        leg = self.legs[0]
        jp = leg.joints_from_polar(np.array([b1]), np.array([float(self.p1[1])]), *np.zeros((4, 1)))
        inertia = float(leg.p[0] + 2 * (leg.p[1] * math.cos(jp.q[0, 1]) - leg.p[2] * math.sin(jp.q[0, 1])))
        half = math.pi * math.sqrt(inertia / max(leg.k_alpha, 1e-9))  # [s]
        n = max(1, int(round(T / half)))
        for m in sorted({n - 1 if n % 2 == 0 else n}):
            if m >= 1:
                b = 0.5 * (b0 + b1) - 0.5 * (b1 - b0) * np.cos(math.pi * m * t / T)
                out[f"resonant{m}"] = self.fit(b, r_clear(b))
        return out

    def solve(self, starts: dict[str, Array] | None = None) -> SwingPath:
        """The best feasible path from the starts (SLSQP).

        Raises:
            ParameterError: no start converged to a feasible path (the constraints cannot all hold).
        """
        st = self.starts() if starts is None else starts
        best: tuple[float, str, Array] | None = None
        from scipy.optimize import minimize  # slow to import: only when a path is solved

        tried = []
        # scaled variables: angles in rad, lengths in dm (both O(1)); the objective in units of a start's
        scale = np.where(self._free < self.n_c, 1.0, 0.1)

        def co(x: Array) -> Array:
            return self.coefficients(x * scale)

        for name, c0 in st.items():
            j0 = max(abs(self.objective(c0)), 1e-6)
            res = minimize(lambda x: self.objective_free(x * scale) / j0, self.free(c0) / scale,
                           jac=lambda x: self.objective_gradient(x * scale) * scale / j0, method="SLSQP",
                           constraints=[{"type": "ineq", "fun": lambda x: self.inequalities_free(x * scale),
                                         "jac": lambda x: self.inequality_jacobian(x * scale) * scale}],
                           options={"maxiter": self.settings.max_iterations, "ftol": 1e-10})
            res.fun = float(res.fun) * j0
            c = co(res.x)
            feasible = bool(np.min(self.inequalities(c)) > -1e-3)
            worst = min(self.violations(c).items(), key=lambda kv: kv[1])
            tried.append((name, float(res.fun), feasible, f"{res.message}; least margin {worst[0]} {worst[1]:.3g}"))
            if feasible and (best is None or res.fun < best[0]):
                best = (float(res.fun), name, c)
        if best is None:
            raise ParameterError(f"no feasible swing path from the starts: {tried}")
        return SwingPath(self, best[2], best[1], tuple(tried))


class SwingPath:
    """A solved swing path: its coefficients, costs and dense tables for the controller.

    Attributes:
        problem: The problem it solves.
        coefficients: B-spline coefficients (β then r).
        start: The start it was found from.
        tried: ``(start, objective, feasible, message)`` of every start.
        costs: :class:`PathCosts`.
    """

    def __init__(self, problem: SwingProblem, coefficients: Array, start: str, tried: tuple) -> None:
        self.problem = problem
        self.coefficients = np.asarray(coefficients, dtype=np.float64)
        self.start = start
        self.tried = tried
        self.costs = problem.costs(self.coefficients)
        n = problem.n_c
        k = 5
        from scipy.interpolate import BSpline

        self._beta = BSpline(problem.knots, self.coefficients[:n], k)
        self._r = BSpline(problem.knots, self.coefficients[n:], k)

    @property
    def duration(self) -> float:
        """T [s]."""
        return self.problem.T

    def polar(self, t: Array | float) -> tuple[Array, Array, Array, Array, Array, Array]:
        """(β, r, β̇, ṙ, β̈, r̈) at path times ``t`` (clamped to [0, T])."""
        tt = np.clip(np.asarray(t, dtype=np.float64), 0.0, self.problem.T)
        return (self._beta(tt), self._r(tt), self._beta(tt, 1), self._r(tt, 1), self._beta(tt, 2), self._r(tt, 2))


def build_problem(robot: object, model: ReducedModel, plan: GaitPlan, gait: str, springs: tuple[float, float, float],
                  joint_friction: float, settings: PathSettings | None = None) -> SwingProblem:
    """The swing problem of one energy's plan on ``robot`` (a :class:`~wbc_modes.robot.model.RobotModel`).

    Args:
        robot: The robot (its legs' dynamics, torque limits, hips and trunk inertia).
        model: The gait's reduced model (its stance carries the hips; the pronk's is the doubled one).
        plan: The plan of E^d (eq. 15).
        gait: ``"trot"`` or ``"pronk"``.
        springs: One leg's (k_α [N m/rad], k_r [N/m], r0 [m]) (eq. 10).
        joint_friction: Viscous joint friction b [N m s/rad].
        settings: The path settings.
    """
    s = settings if settings is not None else PathSettings()
    desc = robot.desc  # type: ignore[attr-defined]
    hind, front = desc.diagonal_pairs[0]  # a pair that carries one copy of U_k (its closed chain)
    legs, hips = [], []
    for name in (hind, front):
        dyn, _ = LegDynamics.of(robot, name, *springs, friction=joint_friction)  # type: ignore[arg-type]
        legs.append(dyn)
        hips.append(float(robot.legs[name].hip[0]))  # type: ignore[attr-defined]
    tl = swing_timeline(model, plan, gait, s.samples_per_second)
    x_to, xd_to = np.asarray(plan.x_b_takeoff, dtype=np.float64), np.asarray(plan.xdot_b_takeoff, dtype=np.float64)
    p_to = np.asarray(model.h(x_to), dtype=np.float64)
    pd_to = np.asarray(model.H(x_to), dtype=np.float64) @ xd_to
    p0 = np.array([0.5 * (p_to[0] + p_to[2]), 0.5 * (p_to[1] + p_to[3])])  # the pair's legs agree on the mode
    pd0 = np.array([0.5 * (pd_to[0] + pd_to[2]), 0.5 * (pd_to[1] + pd_to[3])])
    pa = np.asarray(plan.p_atk, dtype=np.float64)
    p1 = np.array([0.5 * (pa[0] + pa[2]), 0.5 * (pa[1] + pa[3])])
    tau_max = s.torque_fraction * float(np.min(desc.torque_limit_vector()))
    pin_model = robot.model  # type: ignore[attr-defined]
    body = pin_model.inertias[pin_model.getJointId(desc.all_joint_names[2])]  # the trunk (with what is fixed to it)
    I_b = float(body.inertia[1, 1] + body.mass * (body.lever[0] ** 2 + body.lever[2] ** 2))
    c = float(desc.foot_radius) if s.clearance is None else s.clearance
    return SwingProblem(tuple(legs), tuple(hips), tl, p0, pd0, p1, np.zeros(2), c, tau_max, I_b, s,
                        pair_spring_torques(robot, (hind, front), springs))


def pair_spring_torques(robot: object, pair: tuple[str, str], springs: tuple[float, float, float]
                        ) -> Callable[[Array], Array] | None:
    """The closed-chain spring torques of the pair ``(hind, front)`` (N, 4) from its joints (N, 4), both in the
    swing kinematics' convention (:class:`~wbc_modes.robot.springs.JointSprings`, exact); ``None`` without springs."""
    from ...robot.springs import JointSprings

    k_alpha, k_r, r0 = springs
    if k_alpha == 0.0 and k_r == 0.0:
        return None
    desc = robot.desc  # type: ignore[attr-defined]
    js = JointSprings(desc, k_alpha=k_alpha, k_r=k_r, r0=r0)
    names = list(desc.joint_names)
    idx = [names.index(desc.legs[leg].hip) + k for leg in pair for k in (0, 1)]
    sig = np.repeat([float(robot.legs[leg].sigma) for leg in pair], 2)  # type: ignore[attr-defined]
    base = np.array(desc.q_fix_joints(), dtype=np.float64)

    def torques(q_pair: Array) -> Array:
        q = np.broadcast_to(base, (q_pair.shape[0], base.size)).copy()
        q[:, idx] = sig * q_pair
        return sig * js.torques(q)[:, idx]

    return torques
