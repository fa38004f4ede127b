"""Flying the planned swing: per energy the path of :mod:`~wbc_modes.control.swing.path`, followed by the legs.

:class:`PathSchedule` gives the solved path of an energy: solved at the nodes of an energy grid (``node_step``
apart), cached on disk like the plans and manifolds, and between two nodes the spline coefficients and the
duration interpolated linearly (the boundary values, which the coefficients carry linearly, follow the plans
between the nodes).  :class:`PlannedSwing` holds the current energy's tables (joint targets, their rates and the
path's motor torque, per leg end) and each swing leg's lift-off time; a leg follows its path from its lift-off
until the path ends (then the swing schedule's attack target takes over, with its late touch-down search); a leg
finishes the path it lifted off on, whatever energy the controller turns to meanwhile::

    τ = u*(s) + K_p (q*(s) − q) + K_v (q̇*(s) − q̇),     s = t − t_lift-off                     (19'')

eq. (19) with the springs left to swing the leg: u* is the motor torque the path needs with them (not their
cancellation f_k), so on the path the PD acts only on the error.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...errors import ParameterError
from .leg_dynamics import JointPath, LegDynamics
from .path import PathSettings, build_problem

if TYPE_CHECKING:  # pragma: no cover
    from ...gaits import GaitLibrary
    from ...robot.model import RobotModel

__all__ = ["PATH_FORMAT", "PathSchedule", "PlannedSwing", "SolvedPath"]

Array = NDArray[np.float64]

#: Version of the path numbers (joins the cache key: a cache of older code is solved again, not loaded).
PATH_FORMAT = 8


class SolvedPath:
    """A path's duration and its spline over normalised time τ = t / T ∈ [0, 1] (β then r coefficients).

    Attributes:
        duration: T [s].
        coefficients: (2 n_c,) B-spline coefficients.
        costs: The path's costs per swing of a pair [J] (``PathCosts._asdict()``; interpolated between nodes).
        field: The legs' field g⃗ − ẍ_trunk along the path, on a uniform grid of τ (K, 2) [m/s²].
        segments: Boundaries of the path's phases in τ (the flights and the other pair's stance).
    """

    def __init__(self, duration: float, coefficients: Array, costs: dict[str, float], field: Array,
                 segments: Array | None = None, degree: int = 5) -> None:
        self.duration = float(duration)
        #: The path's phases in normalised time, [0, …, 1]: the trot's flight, the other pair's stance and the
        #: flight before its touch-down; the pronk's one flight.
        self.segments = np.array([0.0, 1.0] if segments is None else segments, dtype=np.float64)
        #: g⃗ − ẍ_trunk on the normalised grid τ = 0 … 1 (K, 2) [m/s²] (the legs' field along the path).
        self.field = np.asarray(field, dtype=np.float64)
        self.coefficients = np.asarray(coefficients, dtype=np.float64)
        self.costs = dict(costs)
        n = self.coefficients.size // 2
        self.degree = degree
        inner = np.linspace(0.0, 1.0, n - degree + 1)
        knots = np.concatenate([[0.0] * degree, inner, [1.0] * degree])
        from scipy.interpolate import BSpline  # slow to import: only with a planned swing

        self._b = BSpline(knots, self.coefficients[:n], degree)
        self._r = BSpline(knots, self.coefficients[n:], degree)

    def polar(self, t: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
        """(β, r, β̇, ṙ, β̈, r̈) at path times ``t`` [s] (clamped to [0, T])."""
        T = self.duration
        tau = np.clip(np.asarray(t, dtype=np.float64) / T, 0.0, 1.0)
        return (self._b(tau), self._r(tau), self._b(tau, 1) / T, self._r(tau, 1) / T,
                self._b(tau, 2) / T**2, self._r(tau, 2) / T**2)


class PathSchedule:
    """``(E^d, direction) -> SolvedPath`` for one gait and robot, solved at energy nodes and interpolated.

    Args:
        gait: ``"trot"`` or ``"pronk"``.
        robot: The robot whose legs swing.
        gaits: Its gait library (the plans).
        springs: One leg's (k_α, k_r, r0) (zeros for a robot without springs).
        joint_friction: The joints' viscous friction [N m s/rad].
        settings: The path settings.
        node_step: Energy spacing of the solved nodes [J].
        cache_dir: Where solved nodes are kept (``None``: no disk cache).
    """

    def __init__(self, gait: str, robot: RobotModel, gaits: GaitLibrary, springs: tuple[float, float, float],
                 joint_friction: float, settings: PathSettings | None = None, node_step: float = 1.0,
                 cache_dir: str | os.PathLike[str] | None = None) -> None:
        if not (math.isfinite(node_step) and node_step > 0):
            raise ParameterError(f"node_step must be finite and > 0 [J], got {node_step!r}")
        self.gait, self.robot, self.gaits = gait, robot, gaits
        self.springs = tuple(float(x) for x in springs)
        self.joint_friction = float(joint_friction)
        self.settings = settings if settings is not None else PathSettings()
        self.node_step = float(node_step)
        self.cache_dir = None if cache_dir is None else Path(cache_dir)
        self._nodes: dict[tuple[float, int], SolvedPath | None] = {}
        self._legs: dict[str, LegDynamics] = {}
        #: ``(energy, direction) -> reason`` of the nodes without a feasible path.
        self.infeasible: dict[tuple[float, int], str] = {}

    def legs(self) -> dict[str, LegDynamics]:
        """Each leg's dynamics by name (identified once)."""
        if not self._legs:
            for name in self.robot.desc.leg_names:
                self._legs[name] = LegDynamics.of(self.robot, name, *self.springs, friction=self.joint_friction)[0]
        return self._legs

    def cache_key(self, energy: float, direction: int) -> str:
        """The disk cache's key of the path at ``energy`` and ``direction``: the code's path format, the
        manifold numerics, the robot and its URDF, the springs, the friction, μ and the path settings."""
        s = self.settings
        from ...modes.manifold import NUMERICS_VERSION

        payload = json.dumps({"format": PATH_FORMAT, "numerics": NUMERICS_VERSION, "gait": self.gait,
                              "robot": self.robot.desc.name,
                              "urdf": hashlib.sha1(Path(self.robot.desc.urdf).read_bytes()).hexdigest(),
                              "springs": self.springs, "friction": self.joint_friction, "energy": round(energy, 9),
                              "direction": direction, "mu": self.gaits.mu, "settings": repr(s)}, sort_keys=True)
        return hashlib.sha1(payload.encode()).hexdigest()[:16]

    def node(self, energy: float, direction: int = 1) -> SolvedPath | None:
        """The path solved at exactly ``energy`` (cached in memory and on disk); ``None`` where the problem has
        no feasible path (the reason is kept in :attr:`infeasible`)."""
        key = (round(float(energy), 9), int(direction))
        if key in self._nodes:
            return self._nodes[key]
        fname = None
        if self.cache_dir is not None:
            fname = self.cache_dir / f"swing_path_{self.cache_key(*key)}.npz"
            if fname.with_suffix(".infeasible.txt").exists():
                self.infeasible[key] = fname.with_suffix(".infeasible.txt").read_text()
                self._nodes[key] = None
                return None
            if fname.exists():
                d = np.load(fname)
                sp = SolvedPath(float(d["duration"]), d["coefficients"],
                                dict(zip([str(k) for k in d["cost_names"]], d["cost_values"].tolist())), d["field"],
                                d["segments"])
                self._nodes[key] = sp
                return sp
        gm = self.gaits[self.gait]
        plan = gm.planner.touchdown(key[0], key[1])
        prob = build_problem(self.robot, gm.model, plan, self.gait, self.springs, self.joint_friction, self.settings)  # type: ignore[arg-type]
        starts = prob.starts()
        near = self._nearest_solved(key)
        if near is not None and near.coefficients.size == 2 * prob.n_c:  # continuation from the nearest node
            starts = {"continued": prob.fit_coefficients(near.coefficients), **starts}
        try:
            path = prob.solve(starts)
        except ParameterError as exc:  # no feasible path at this energy: the swing schedule flies there
            self.infeasible[key] = str(exc)
            self._nodes[key] = None
            if fname is not None:
                fname.parent.mkdir(parents=True, exist_ok=True)
                fname.with_suffix(".infeasible.txt").write_text(str(exc))
            return None
        tl = prob.timeline
        grid = np.linspace(0.0, 1.0, 201)
        fld = np.stack([np.interp(grid * tl.t[-1], tl.t, tl.field[:, k]) for k in range(2)], -1)
        bounds = sorted({0.0, 1.0, *(x / tl.t[-1] for f in tl.flights for x in f)})
        sp = SolvedPath(path.duration, path.coefficients, path.costs._asdict(), fld, np.array(bounds))
        if fname is not None:
            fname.parent.mkdir(parents=True, exist_ok=True)
            tmp = fname.with_suffix(".tmp.npz")
            np.savez(tmp, duration=sp.duration, coefficients=sp.coefficients, field=sp.field, segments=sp.segments,
                     cost_names=np.array(list(sp.costs)), cost_values=np.array(list(sp.costs.values())))
            os.replace(tmp, fname)
        self._nodes[key] = sp
        return sp

    def _nearest_solved(self, key: tuple[float, int]) -> SolvedPath | None:
        """The solved node nearest in energy to ``key`` (same direction), or ``None``."""
        done = [(abs(e - key[0]), sp) for (e, d), sp in self._nodes.items() if d == key[1] and sp is not None]
        return min(done, key=lambda x: x[0])[1] if done else None

    def __call__(self, energy: float, direction: int = 1) -> SolvedPath | None:
        """The path of ``energy``: a node, or the linear interpolation of its two neighbouring nodes (``None``
        if either has no feasible path)."""
        e = float(energy)
        lo = math.floor(e / self.node_step + 1e-9) * self.node_step
        if abs(e - lo) < 1e-9:
            return self.node(lo, direction)
        hi = lo + self.node_step
        rng = self.gaits[self.gait].manifold.energy_range if hasattr(self.gaits[self.gait], "manifold") else None
        if rng is not None:
            lo, hi = max(lo, float(rng[0])), min(hi, float(rng[1]))
        a, b = self.node(lo, direction), self.node(hi, direction)
        if a is None or b is None:
            return None
        w = (e - lo) / (hi - lo)
        costs = {k: (1 - w) * a.costs[k] + w * b.costs[k] for k in a.costs}
        return SolvedPath((1 - w) * a.duration + w * b.duration, (1 - w) * a.coefficients + w * b.coefficients, costs,
                          (1 - w) * a.field + w * b.field, (1 - w) * a.segments + w * b.segments)


class PlannedSwing:
    """The swing legs' path targets and feed-forward of eq. (19'') for the current energy.

    A leg flies its path from its lift-off to its touch-down in the time its last completed swing took on the
    robot, s = (t − t_lift-off) T / T_swing (the robot's phases need not last the reduced model's; a leg
    whose touch-down comes late holds the path's end, its attack configuration).  The offset between where the
    leg leaves the ground and the path's start decays over the first flight (a cubic Hermite from the measured
    angles and rates to zero).  The targets' rates and the feed-forward follow the stretch: q̇* = q′(s) ṡ,
    q̈* = q″(s) ṡ², u* the leg's inverse dynamics there with the springs at the targets.

    Args:
        legs: Each leg's dynamics, in the controller's leg order (4) (``None`` entries: a controller without a
            planned swing, which still follows the lift-offs and touch-downs but never gets a path).
        dt: The tables' step [s].
        spring_torques: The springs' joint torques (8,) at joint angles (8,), both in the swing kinematics'
            convention (the robot's closed-chain pairs: a leg's spring torque depends on its partner's angles);
            ``None``: each leg's own eq. (10).
    """

    def __init__(self, legs: Sequence[LegDynamics | None], dt: float = 1e-3,
                 spring_torques: Callable[[Array], Array] | None = None) -> None:
        self.legs = tuple(legs)
        self.dt = float(dt)
        self.spring_torques = spring_torques
        n = len(self.legs)
        #: Per leg: its lift-off time [s] (``nan``: on the ground).
        self.liftoff = np.full(n, np.nan)
        #: The last completed swing's duration on the robot, lift-off to touch-down [s] (``None``: the path's).
        self.swing_duration: float | None = None
        self._current: _Tables | None = None  # the path a leg lifting off now flies
        #: per leg: the path it lifted off on, until it lands (``None`` on the ground or on eq. (19)'s schedule)
        self._flown: list[_Tables | None] = [None] * n
        self._offset = np.zeros((n, 2, 2))  # per leg: (Δq, Δq̇) at lift-off, decaying over the first flight

    @property
    def path(self) -> SolvedPath | None:
        """The path of the current energy: the one a leg lifting off now flies (``None``: eq. (19)'s schedule)."""
        return None if self._current is None else self._current.path

    @property
    def active(self) -> bool:
        """A path to fly: the current energy has one, or a leg in flight is still on the one it lifted off on."""
        return self._current is not None or any(f is not None for f in self._flown)

    def flown(self, i: int) -> SolvedPath | None:
        """The path leg ``i`` flies (the one it lifted off on; ``None`` on the ground or on eq. (19)'s schedule)."""
        f = self._flown[i]
        return None if f is None else f.path

    def apply(self, path: SolvedPath | None) -> None:
        """Fly ``path`` from the next lift-off on; ``None``: no path (the swing schedule flies the legs that
        lift off from now on; lift-offs and touch-downs are still followed).  A leg in flight finishes the path it
        lifted off on: that path is the boundary-value solution from its lift-off state to its plan's touch-down,
        and another energy's path (possibly another family of solutions: other starts win at other energies)
        taken over mid-swing would make its targets jump."""
        if path is not None and any(leg is None for leg in self.legs):
            raise ParameterError("PlannedSwing without leg dynamics cannot fly a path")
        if path is None:
            self._current = None
            return
        T = path.duration
        t = np.arange(0.0, T + 0.5 * self.dt, self.dt)
        b, r, bd, rd, bdd, rdd = path.polar(t)
        q, qd, qdd = [], [], []
        for leg in self.legs:
            assert leg is not None
            jp = leg.joints_from_polar(b, r, bd, rd, bdd, rdd)
            q.append(jp.q)
            qd.append(jp.qd)
            qdd.append(jp.qdd)
        grid = np.linspace(0.0, T, path.field.shape[0])
        field = np.stack([np.interp(t, grid, path.field[:, k]) for k in range(2)], -1)
        self._current = _Tables(path, q, qd, qdd, field)

    @property
    def rate(self) -> float:
        """ṡ of the current path: its duration over the robot's last swing."""
        return self._rate(self._current)

    def _rate(self, tab: _Tables | None) -> float:
        if tab is None or self.swing_duration is None:
            return 1.0
        return tab.path.duration / self.swing_duration

    def event(self, kind: str, legs: Sequence[int], t: float, q: Array | None = None, qd: Array | None = None) -> None:
        """A phase event of ``legs`` at ``t`` [s] (``q``, ``qd``: the joints now, swing convention, (8,)):
        ``"takeoff"`` starts the current path of those on the ground, ``"touchdown"`` ends those in flight (and
        keeps the swing's duration).  A leg already in that state is left alone."""
        for i in legs:
            flying = self.liftoff[i] == self.liftoff[i]
            if kind == "touchdown" and flying:
                self._land(i, t)
            elif kind != "touchdown" and not flying:
                self.liftoff[i] = float(t)
                self._flown[i] = self._current
                self._start_offset(i, q, qd)

    def _land(self, i: int, t: float) -> None:
        d = float(t - self.liftoff[i])
        tab = self._flown[i]
        if tab is not None and 0.5 * tab.path.duration < d < 2.0 * tab.path.duration:
            self.swing_duration = d  # a swing of this gait, not one cut by a start or a stumble
        self.liftoff[i] = np.nan
        self._flown[i] = None

    def join(self, legs: Sequence[int], t: float) -> None:
        """``legs`` landed late, on their own (single support): their paths end."""
        for i in legs:
            if self.liftoff[i] == self.liftoff[i]:
                self._land(i, t)

    def leave(self, legs: Sequence[int], t: float) -> None:
        """``legs`` bounced off the ground (single support): they hold their path's end again (the current
        path's)."""
        for i in legs:
            if self.liftoff[i] != self.liftoff[i]:
                self.liftoff[i] = float(t) - 10.0  # long past its path's end
                self._flown[i] = self._current
                self._offset[i] = 0.0

    def _start_offset(self, i: int, q: Array | None, qd: Array | None) -> None:
        tab = self._flown[i]
        if q is None or tab is None:
            self._offset[i] = 0.0
            return
        self._offset[i, 0] = np.asarray(q[2 * i:2 * i + 2]) - tab.q[i][0]
        self._offset[i, 1] = ((np.zeros(2) if qd is None else np.asarray(qd[2 * i:2 * i + 2]))
                              - tab.qd[i][0] * self._rate(tab))

    def reset(self) -> None:
        """No leg on a path (a new run)."""
        self.liftoff[:] = np.nan
        self._flown = [None] * len(self.legs)
        self.swing_duration = None

    def path_time(self, i: int, t: float) -> tuple[float, float]:
        """``(s, ṡ)`` of leg ``i`` at ``t`` [s] on the path it flies (held at the path's end: ṡ = 0)."""
        tab = self._flown[i]
        assert tab is not None
        rate = self._rate(tab)
        s = (t - self.liftoff[i]) * rate
        if s >= tab.path.duration:
            return tab.path.duration, 0.0
        return s, rate

    def targets(self, t: float, q_des: Array, qd_des: Array, u_ff: Array) -> list[int]:
        """Write the path targets of the legs in flight on a path into ``q_des``, ``qd_des``, ``u_ff`` (8,) (the
        swing kinematics' convention; ``q_des`` holds the other legs' angles) and return those legs."""
        out: list[int] = []
        acc = np.zeros(8)
        ks = []
        for i in range(len(self.legs)):
            tab = self._flown[i]
            if tab is None:
                continue
            s, rate = self.path_time(i, t)
            k = min(int(round(s / self.dt)), tab.q[i].shape[0] - 1)
            q = tab.q[i][k]
            qd = tab.qd[i][k] * rate
            qdd = tab.qdd[i][k] * rate * rate
            T_b = float(tab.path.segments[1] * tab.path.duration) / self._rate(tab)  # its first flight [s]
            x = (t - self.liftoff[i]) / T_b
            if x < 1.0 and self._offset[i].any():  # the lift-off offset, a cubic Hermite to 0
                dq, dv = self._offset[i]
                h00, h10 = 2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x
                d00, d10 = (6 * x**2 - 6 * x) / T_b, 3 * x**2 - 4 * x + 1
                e00, e10 = (12 * x - 6) / T_b**2, (6 * x - 4) / T_b
                q = q + (dq * h00 + dv * T_b * h10)
                qd = qd + (dq * d00 + dv * d10)
                qdd = qdd + (dq * e00 + dv * e10)
            q_des[2 * i:2 * i + 2] = q
            qd_des[2 * i:2 * i + 2] = qd
            acc[2 * i:2 * i + 2] = qdd
            ks.append(k)
            out.append(i)
        if not out:
            return out
        spring = self.spring_torques(q_des) if self.spring_torques is not None else None
        for i, k in zip(out, ks):
            sl = slice(2 * i, 2 * i + 2)
            jp = JointPath(q_des[None, sl], qd_des[None, sl], acc[None, sl])
            leg = self.legs[i]
            tab = self._flown[i]
            assert leg is not None and tab is not None  # apply() refuses a path without them
            u = leg.inverse_dynamics(jp, tab.field[k:k + 1], None if spring is None else spring[None, sl])
            u_ff[sl] = u.motor[0]
        return out


class _Tables(NamedTuple):
    """One path on the tables' grid: per leg its joint targets, rates and accelerations, and the legs' field."""

    path: SolvedPath
    q: list[Array]
    qd: list[Array]
    qdd: list[Array]
    field: Array
