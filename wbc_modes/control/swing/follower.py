"""Flying the planned swing: per energy the path of :mod:`~wbc_modes.control.swing.path`, followed by the legs.

:class:`PathSchedule` gives the solved path of an energy: solved at the nodes of an energy grid (``node_step``
apart), cached on disk like the plans and manifolds, and between two nodes the spline coefficients and the
duration interpolated linearly (the boundary values, which the coefficients carry linearly, follow the plans
between the nodes).  :class:`PlannedSwing` holds the current energy's tables (joint targets, their rates and the
path's motor torque, per leg end) and each swing leg's lift-off time; a leg follows its path from its lift-off
until the path ends (then the swing schedule's attack target takes over, with its late touch-down search)::

    τ = u*(s) + K_p (q*(s) − q) + K_v (q̇*(s) − q̇),     s = t − t_lift-off                     (19'')

eq. (19) with the springs left to swing the leg: u* is the motor torque the path needs with them (not their
cancellation f_k), so on the path the PD acts only on the error.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import BSpline

from ...errors import ParameterError
from .leg_dynamics import LegDynamics
from .path import PathSettings, build_problem

if TYPE_CHECKING:  # pragma: no cover
    from ...gaits import GaitLibrary
    from ...robot.model import RobotModel

__all__ = ["PATH_FORMAT", "PathSchedule", "PlannedSwing", "SolvedPath"]

Array = NDArray[np.float64]

#: Version of the path numbers (joins the cache key: a cache of older code is solved again, not loaded).
PATH_FORMAT = 1


class SolvedPath:
    """A path's duration and its spline over normalised time τ = t / T ∈ [0, 1] (β then r coefficients).

    Attributes:
        duration: T [s].
        coefficients: (2 n_c,) B-spline coefficients.
        costs: The path's costs per swing of a pair [J] (``PathCosts._asdict()``; interpolated between nodes).
        field: The legs' field g⃗ − ẍ_trunk along the path, on a uniform grid of τ (K, 2) [m/s²].
    """

    def __init__(self, duration: float, coefficients: Array, costs: dict[str, float], field: Array,
                 degree: int = 5) -> None:
        self.duration = float(duration)
        #: g⃗ − ẍ_trunk on the normalised grid τ = 0 … 1 (K, 2) [m/s²] (the legs' field along the path).
        self.field = np.asarray(field, dtype=np.float64)
        self.coefficients = np.asarray(coefficients, dtype=np.float64)
        self.costs = dict(costs)
        n = self.coefficients.size // 2
        self.degree = degree
        inner = np.linspace(0.0, 1.0, n - degree + 1)
        knots = np.concatenate([[0.0] * degree, inner, [1.0] * degree])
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
        self._nodes: dict[tuple[float, int], SolvedPath] = {}
        self._legs: dict[str, LegDynamics] = {}

    def legs(self) -> dict[str, LegDynamics]:
        """Each leg's dynamics by name (identified once)."""
        if not self._legs:
            for name in self.robot.desc.leg_names:
                self._legs[name] = LegDynamics.of(self.robot, name, *self.springs, friction=self.joint_friction)[0]
        return self._legs

    def _key(self, energy: float, direction: int) -> str:
        s = self.settings
        payload = json.dumps({"format": PATH_FORMAT, "gait": self.gait, "robot": self.robot.desc.name,
                              "urdf": hashlib.sha1(Path(self.robot.desc.urdf).read_bytes()).hexdigest(),
                              "springs": self.springs, "friction": self.joint_friction, "energy": round(energy, 9),
                              "direction": direction, "mu": self.gaits.mu, "settings": repr(s)}, sort_keys=True)
        return hashlib.sha1(payload.encode()).hexdigest()[:16]

    def node(self, energy: float, direction: int = 1) -> SolvedPath:
        """The path solved at exactly ``energy`` (cached in memory and on disk)."""
        key = (round(float(energy), 9), int(direction))
        if key in self._nodes:
            return self._nodes[key]
        fname = None
        if self.cache_dir is not None:
            fname = self.cache_dir / f"swing_path_{self._key(*key)}.npz"
            if fname.exists():
                d = np.load(fname)
                sp = SolvedPath(float(d["duration"]), d["coefficients"],
                                dict(zip([str(k) for k in d["cost_names"]], d["cost_values"].tolist())), d["field"])
                self._nodes[key] = sp
                return sp
        gm = self.gaits[self.gait]
        plan = gm.planner.touchdown(key[0], key[1])
        prob = build_problem(self.robot, gm.model, plan, self.gait, self.springs, self.joint_friction, self.settings)  # type: ignore[arg-type]
        path = prob.solve()
        tl = prob.timeline
        grid = np.linspace(0.0, 1.0, 201)
        fld = np.stack([np.interp(grid * tl.t[-1], tl.t, tl.field[:, k]) for k in range(2)], -1)
        sp = SolvedPath(path.duration, path.coefficients, path.costs._asdict(), fld)
        if fname is not None:
            fname.parent.mkdir(parents=True, exist_ok=True)
            tmp = fname.with_suffix(".tmp.npz")
            np.savez(tmp, duration=sp.duration, coefficients=sp.coefficients, field=sp.field,
                     cost_names=np.array(list(sp.costs)), cost_values=np.array(list(sp.costs.values())))
            os.replace(tmp, fname)
        self._nodes[key] = sp
        return sp

    def __call__(self, energy: float, direction: int = 1) -> SolvedPath:
        """The path of ``energy``: a node, or the linear interpolation of its two neighbouring nodes."""
        e = float(energy)
        lo = math.floor(e / self.node_step + 1e-9) * self.node_step
        if abs(e - lo) < 1e-9:
            return self.node(lo, direction)
        hi = lo + self.node_step
        rng = self.gaits[self.gait].manifold.energy_range if hasattr(self.gaits[self.gait], "manifold") else None
        if rng is not None:
            lo, hi = max(lo, float(rng[0])), min(hi, float(rng[1]))
        a, b = self.node(lo, direction), self.node(hi, direction)
        w = (e - lo) / (hi - lo)
        costs = {k: (1 - w) * a.costs[k] + w * b.costs[k] for k in a.costs}
        return SolvedPath((1 - w) * a.duration + w * b.duration, (1 - w) * a.coefficients + w * b.coefficients, costs,
                          (1 - w) * a.field + w * b.field)


class PlannedSwing:
    """The swing legs' path targets and feed-forward of eq. (19'') for the current energy.

    Args:
        legs: Each leg's dynamics, in the controller's leg order (4).
        dt: The tables' step (the control period) [s].
    """

    def __init__(self, legs: Sequence[LegDynamics], dt: float = 1e-3) -> None:
        self.legs = tuple(legs)
        self.dt = float(dt)
        self.liftoff = np.full(len(self.legs), np.nan)
        #: The last completed swing's duration, lift-off to touch-down [s] (``None``: none yet; the path's then).
        self.swing_duration: float | None = None
        self.path: SolvedPath | None = None
        self._tables: list[tuple[Array, Array, Array]] = []

    def apply(self, path: SolvedPath) -> None:
        """Fly ``path`` from the next lift-off on (a leg already on a path finishes the new one's remainder)."""
        self.path = path
        t = np.arange(0.0, path.duration + 0.5 * self.dt, self.dt)
        b, r, bd, rd, bdd, rdd = path.polar(t)
        self._tables = []
        grid = np.linspace(0.0, path.duration, path.field.shape[0])
        fld = np.stack([np.interp(t, grid, path.field[:, k]) for k in range(2)], -1)
        for leg in self.legs:
            jp = leg.joints_from_polar(b, r, bd, rd, bdd, rdd)
            u = leg.inverse_dynamics(jp, fld).motor
            self._tables.append((jp.q, jp.qd, u))

    def lift_off(self, idx: Sequence[int], t: float) -> None:
        """The legs ``idx`` left the ground at ``t`` [s]: their paths start."""
        for i in idx:
            self.liftoff[i] = float(t)

    def land(self, idx: Sequence[int], t: float) -> None:
        """The legs ``idx`` are on the ground at ``t`` [s]: no path; their swing's duration is kept (the next
        swings are flown in that time: the robot's steps need not last the reduced model's)."""
        for i in idx:
            t0 = self.liftoff[i]
            if t0 == t0 and self.path is not None and 0.5 * self.path.duration < t - t0 < 2.0 * self.path.duration:
                self.swing_duration = float(t - t0)
            self.liftoff[i] = np.nan

    def reset(self) -> None:
        """No leg on a path (a new run)."""
        self.liftoff[:] = np.nan
        self.swing_duration = None

    def targets(self, t: float, q_des: Array, qd_des: Array, u_ff: Array) -> list[int]:
        """Write the path targets of the legs on their paths into ``q_des``, ``qd_des``, ``u_ff`` (8,) (the swing
        kinematics' convention) and return those legs."""
        out = []
        if self.path is None:
            return out
        n = self._tables[0][0].shape[0]
        T = self.path.duration
        scale = 1.0 if self.swing_duration is None else T / self.swing_duration
        for i, t0 in enumerate(self.liftoff.tolist()):
            if t0 != t0:  # NaN: on the ground
                continue
            k = int(round((t - t0) * scale / self.dt))
            q, qd, u = self._tables[i]
            if k >= n:  # the path has ended before the touch-down: the schedule's attack target (and search)
                continue
            q_des[2 * i:2 * i + 2] = q[k]  # the path in the robot's swing time, its rates scaled with it
            qd_des[2 * i:2 * i + 2] = scale * qd[k]
            u_ff[2 * i:2 * i + 2] = u[k]
            out.append(i)
        return out
