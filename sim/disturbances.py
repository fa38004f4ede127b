"""Disturbances of a full-robot run, applied in the simulator only (the controller is never told).

One option of the robot scenarios, ``disturbances`` (CLI ``--option 'disturbances={...}'``, Python
``ScenarioConfig(options={"disturbances": {...}})``), parsed by :meth:`Disturbances.from_options`::

    {"push": {"impulse_x": 1.0, "t": 2.0, "phase": "random"},          # or "pushes": [{...}, ...]
     "mismatch": {"trunk_mass": 1.2, "k_alpha": 0.9, "joint_friction": 3.0},
     "ground": {"mu": 0.5, "terrain": "step", "step_height": 0.02, "step_x": 1.0},
     "sensing": {"noise": "realistic", "latency_ms": 2.0, "torque_limit_factor": 0.8}}

* **pushes** — an impulse [N s] on the trunk's CoM in the world frame, applied as F = J / dt over one
  physics step (``PyBulletWorld.apply_impulse``), at ``t`` or, with ``phase``, at that fraction of the step
  period after the first touch-down at or after ``t`` (``"random"``: drawn from the run's seed);
* **mismatch** — factors on the plant only: the rigid trunk's mass (trunk and shoulder links, inertia
  scaled with it), its pitch inertia about its CoM, the thigh / shank masses (all legs), the springs'
  k_α, k_r, r0 and the viscous joint friction; the controller keeps its nominal model;
* **ground** — combined friction μ, contact stiffness / damping and the terrain (:mod:`sim.terrain`);
* **sensing** — white Gaussian noise on what the controller reads (σ per channel, :data:`NOISE_CHANNELS`,
  or ``"realistic"``: :data:`REALISTIC_NOISE`), an actuation latency (a FIFO of whole ticks) and the
  torque limit lowered by a factor.

Every bad key or value raises :class:`~wbc_modes.errors.ParameterError` naming it and what was expected.
The mechanisms (:class:`PushSchedule`, :class:`Sensor`, :class:`Actuator`, :func:`apply_mismatch`) cost
nothing when a disturbance is not set: the scenario only builds those that are.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wbc_modes.errors import ParameterError

__all__ = [
    "NOISE_CHANNELS",
    "REALISTIC_NOISE",
    "Actuator",
    "Disturbances",
    "Ground",
    "ModelMismatch",
    "Push",
    "PushSchedule",
    "Sensing",
    "Sensor",
    "apply_mismatch",
    "real",
]

Array = NDArray[np.float64]

#: Noise channels [unit of σ] and the part of the state each perturbs.
NOISE_CHANNELS: dict[str, str] = {
    "joint_q": "rad", "joint_v": "rad/s", "trunk_pos": "m", "trunk_pitch": "rad",
    "trunk_vel": "m/s", "trunk_pitch_rate": "rad/s", "foot_force": "N",
}
#: "Realistic" σ: a 14-bit joint encoder with its differentiated velocity, a state estimator's trunk
#: position / velocity, an IMU's pitch and rate, a foot force sensor's noise.
REALISTIC_NOISE: dict[str, float] = {
    "joint_q": 5e-4, "joint_v": 0.05, "trunk_pos": 1e-3, "trunk_pitch": 2e-3, "trunk_vel": 0.02,
    "trunk_pitch_rate": 0.02, "foot_force": 0.5,
}
TERRAINS = ("flat", "step", "slope", "heightfield")


def real(path: str, value: Any, *, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
         what: str = "") -> float:
    """``value`` as a finite float in [lo, hi] (``lo_open``: > lo), else a ParameterError naming ``path``."""
    rng = []
    if lo is not None:
        rng.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        rng.append(f"<= {hi:g}")
    expect = f"a finite {what or 'number'}{' ' + ' and '.join(rng) if rng else ''}"
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"{path} must be {expect}, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or (lo is not None and (v <= lo if lo_open else v < lo)) or (hi is not None and v > hi):
        raise ParameterError(f"{path} must be {expect}, got {value!r}")
    return v


def _fields(cls: type, path: str, data: Any) -> dict[str, Any]:
    """``data`` as a dict whose keys are fields of the dataclass ``cls`` (else a ParameterError)."""
    if not isinstance(data, Mapping):
        raise ParameterError(f"{path} must be a table / dict of settings, got {data!r}")
    names = {f.name for f in dataclasses.fields(cls)}
    bad = sorted(str(k) for k in data if k not in names)
    if bad:
        raise ParameterError(f"unknown key(s) {bad} in {path}; expected some of {sorted(names)}")
    return dict(data)


@dataclass(frozen=True)
class Push:
    """One impulse on the trunk.

    Attributes:
        impulse_x: Horizontal impulse [N s] (world x, forward +).
        impulse_z: Vertical impulse [N s] (world z, up +).
        t: Time of the push [s], or the earliest time when ``phase`` is set.
        phase: Fraction of the step period after a touch-down, in [0, 1), or ``"random"`` (seeded).
    """

    impulse_x: float = 0.0  # [N s]
    impulse_z: float = 0.0  # [N s]
    t: float = 2.0  # [s]
    phase: float | str | None = None

    @classmethod
    def parse(cls, data: Any, path: str = "disturbances.push") -> Push:
        d = _fields(cls, path, data)
        kw: dict[str, Any] = {k: real(f"{path}.{k}", d[k], lo=-50.0, hi=50.0, what="impulse [N s]")
                              for k in ("impulse_x", "impulse_z") if k in d}
        if "t" in d:
            kw["t"] = real(f"{path}.t", d["t"], lo=0.0, what="time [s]")
        ph = d.get("phase")
        if ph is not None and ph != "random":
            ph = real(f"{path}.phase", ph, lo=0.0, hi=1.0, what="gait phase (or 'random')")
            if ph >= 1.0:
                raise ParameterError(f"{path}.phase must be a gait phase in [0, 1) or 'random', got {ph!r}")
        kw["phase"] = ph
        return cls(**kw)


@dataclass(frozen=True)
class ModelMismatch:
    """Plant / nominal factors (1 = nominal) of the trunk, the leg segments, the springs and the friction."""

    trunk_mass: float = 1.0
    trunk_pitch_inertia: float = 1.0
    thigh_mass: float = 1.0
    shank_mass: float = 1.0
    k_alpha: float = 1.0
    k_r: float = 1.0
    r0: float = 1.0
    joint_friction: float = 1.0

    @classmethod
    def parse(cls, data: Any, path: str = "disturbances.mismatch") -> ModelMismatch:
        d = _fields(cls, path, data)
        kw = {}
        for k, v in d.items():
            lo, hi = (0.0, 10.0) if k == "joint_friction" else (0.0, 5.0)
            kw[k] = real(f"{path}.{k}", v, lo=lo, hi=hi, lo_open=k != "joint_friction", what="factor")
        if "r0" in kw and not 0.7 <= kw["r0"] <= 1.3:
            raise ParameterError(f"{path}.r0 must be a factor in [0.7, 1.3] (the legs reach 0.24 m), got {kw['r0']!r}")
        return cls(**kw)

    @property
    def active(self) -> bool:
        return any(getattr(self, f.name) != 1.0 for f in dataclasses.fields(self))

    @property
    def springs_differ(self) -> bool:
        return (self.k_alpha, self.k_r, self.r0) != (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class Ground:
    """Contact and terrain of the plant.

    Attributes:
        mu: Combined foot-ground friction (``None``: the world's, 1.0).
        contact_stiffness: [N/m] (``None``: the world's). contact_damping: [N s/m] (``None``: the world's).
        terrain: ``"flat"``, ``"step"`` (``step_height`` at ``x_start``), ``"slope"`` (``slope_deg`` from
            ``x_start`` on) or ``"heightfield"`` (random, ``rms`` from ``x_start`` on, one height per ``cell``
            along x, seeded by ScenarioConfig.seed).
        step_height: Signed step [m] (up +). slope_deg: Signed slope [deg] (up +). rms: RMS height [m].
        x_start: Where the terrain starts [m] (the robot starts at x = 0). cell: Height-field spacing [m].
        length: Extent of the terrain beyond ``x_start`` [m].
    """

    mu: float | None = None
    contact_stiffness: float | None = None  # [N/m]
    contact_damping: float | None = None  # [N s/m]
    terrain: str = "flat"
    step_height: float = 0.0  # [m]
    slope_deg: float = 0.0  # [deg]
    rms: float = 0.0  # [m]
    x_start: float = 1.0  # [m]
    cell: float = 0.02  # [m]
    length: float = 40.0  # [m]

    @classmethod
    def parse(cls, data: Any, path: str = "disturbances.ground") -> Ground:
        d = _fields(cls, path, data)
        kw: dict[str, Any] = {}
        limits = {"mu": (0.0, 10.0, True), "contact_stiffness": (0.0, 1e9, True), "contact_damping": (0.0, 1e5, False),
                  "step_height": (-0.1, 0.1, False), "slope_deg": (-20.0, 20.0, False), "rms": (0.0, 0.05, False),
                  "x_start": (0.3, 100.0, False), "cell": (0.005, 1.0, False), "length": (1.0, 500.0, False)}
        for k, v in d.items():
            if k == "terrain":
                if v not in TERRAINS:
                    raise ParameterError(f"{path}.terrain must be one of {list(TERRAINS)}, got {v!r}")
                kw[k] = v
            elif v is None and k in ("mu", "contact_stiffness", "contact_damping"):
                kw[k] = None
            else:
                lo, hi, op = limits[k]
                kw[k] = real(f"{path}.{k}", v, lo=lo, hi=hi, lo_open=op)
        g = cls(**kw)
        need = {"step": "step_height", "slope": "slope_deg", "heightfield": "rms"}.get(g.terrain)
        if need is not None and getattr(g, need) == 0.0:
            raise ParameterError(f"{path}.terrain = {g.terrain!r} needs a non-zero {path}.{need}, got 0")
        return g

    @property
    def active(self) -> bool:
        return self != Ground()


@dataclass(frozen=True)
class Sensing:
    """Sensor noise σ per channel (:data:`NOISE_CHANNELS`), actuation latency and torque-limit factor."""

    noise: Mapping[str, float] = field(default_factory=dict)
    latency_ms: float = 0.0  # [ms]
    torque_limit_factor: float = 1.0

    @classmethod
    def parse(cls, data: Any, path: str = "disturbances.sensing") -> Sensing:
        d = _fields(cls, path, data)
        noise = d.get("noise", {})
        if noise == "realistic":
            noise = dict(REALISTIC_NOISE)
        if not isinstance(noise, Mapping):
            raise ParameterError(f"{path}.noise must be 'realistic' or a dict channel -> sigma, got {noise!r}")
        bad = sorted(str(k) for k in noise if k not in NOISE_CHANNELS)
        if bad:
            raise ParameterError(f"unknown noise channel(s) {bad} in {path}.noise; expected some of "
                                 f"{sorted(NOISE_CHANNELS)}")
        sig = {k: real(f"{path}.noise.{k}", v, lo=0.0, what=f"sigma [{NOISE_CHANNELS[k]}]") for k, v in noise.items()}
        lat = real(f"{path}.latency_ms", d.get("latency_ms", 0.0), lo=0.0, hi=50.0, what="latency [ms]")
        fac = real(f"{path}.torque_limit_factor", d.get("torque_limit_factor", 1.0), lo=0.0, hi=1.0, lo_open=True,
                   what="factor")
        return cls({k: v for k, v in sig.items() if v > 0.0}, lat, fac)

    def latency_steps(self, dt: float) -> int:
        """The latency as whole ticks of ``dt`` [s] (a latency must be a multiple of dt)."""
        n = self.latency_ms * 1e-3 / dt
        if abs(n - round(n)) > 1e-6:
            raise ParameterError(f"disturbances.sensing.latency_ms must be a multiple of the time step "
                                 f"{dt * 1e3:g} ms, got {self.latency_ms!r}")
        return round(n)


@dataclass(frozen=True)
class Disturbances:
    """Everything that makes the plant differ from the ideal (see the module docstring)."""

    pushes: tuple[Push, ...] = ()
    mismatch: ModelMismatch = ModelMismatch()
    ground: Ground = Ground()
    sensing: Sensing = Sensing()

    @classmethod
    def from_options(cls, data: Any, path: str = "disturbances") -> Disturbances:
        """Parse the ``disturbances`` option (a dict; ``None``: no disturbance).

        Raises:
            ParameterError: An unknown key, a non-finite / out-of-range value, a malformed entry.
        """
        if data is None:
            return cls()
        if not isinstance(data, Mapping):
            raise ParameterError(f"{path} must be a dict with keys push/pushes/mismatch/ground/sensing, got {data!r}")
        known = ("push", "pushes", "mismatch", "ground", "sensing")
        bad = sorted(str(k) for k in data if k not in known)
        if bad:
            raise ParameterError(f"unknown key(s) {bad} in {path}; expected some of {list(known)}")
        pushes: list[Push] = []
        if data.get("push") is not None:
            pushes.append(Push.parse(data["push"], f"{path}.push"))
        raw = data.get("pushes") or []
        if not isinstance(raw, (list, tuple)):
            raise ParameterError(f"{path}.pushes must be a list of push dicts, got {raw!r}")
        pushes += [Push.parse(p, f"{path}.pushes[{i}]") for i, p in enumerate(raw)]
        return cls(tuple(sorted(pushes, key=lambda p: p.t)),
                   ModelMismatch.parse(data.get("mismatch") or {}, f"{path}.mismatch"),
                   Ground.parse(data.get("ground") or {}, f"{path}.ground"),
                   Sensing.parse(data.get("sensing") or {}, f"{path}.sensing"))

    @property
    def active(self) -> bool:
        return self != Disturbances()

    def as_dict(self) -> dict[str, Any]:
        """The non-default parts as plain JSON-able data (what the summary reports)."""
        out: dict[str, Any] = {}
        if self.pushes:
            out["pushes"] = [dataclasses.asdict(p) for p in self.pushes]
        for name in ("mismatch", "ground", "sensing"):
            part = getattr(self, name)
            d = {k: v for k, v in dataclasses.asdict(part).items()
                 if v != dataclasses.asdict(type(part)())[k]}
            if name == "sensing" and "noise" in d:
                d["noise"] = dict(d["noise"])
            if d:
                out[name] = d
        return out


# ---------------------------------------------------------------------------------------------- mechanisms
class PushSchedule:
    """When each push acts (call :meth:`update` once per tick, before the world steps).

    Args:
        pushes: The pushes. rng: Draws the ``"random"`` phases.
    """

    def __init__(self, pushes: tuple[Push, ...], rng: np.random.Generator) -> None:
        self.pushes = pushes
        self.phases = [float(rng.uniform(0.0, 1.0)) if p.phase == "random" else p.phase for p in pushes]
        self._at: list[float | None] = [p.t if p.phase is None else None for p in pushes]
        self._done = [False] * len(pushes)
        self._tds: list[float] = []
        self._period: float | None = None  # [s] the step period measured for the last phase push
        #: What was applied: one dict per push (time [s], impulses [N s], phase, step period [s]).
        self.applied: list[dict[str, Any]] = []

    def update(self, t: float, touchdown: bool) -> tuple[float, float] | None:
        """The impulse [N s] (x, z) to apply in the step starting at ``t`` [s], or None.

        Args:
            t: Time of this tick [s]. touchdown: A touch-down happened at the previous tick.
        """
        if touchdown:
            self._tds.append(t)
        out = None
        for i, p in enumerate(self.pushes):
            if self._done[i]:
                continue
            if self._at[i] is None and touchdown and t >= p.t and len(self._tds) >= 2:
                period = self._tds[-1] - self._tds[-2]
                self._at[i] = t + float(self.phases[i]) * period
                self._period = period
            at = self._at[i]
            if at is not None and t >= at - 1e-9:
                self._done[i] = True
                self.applied.append({"t": t, "impulse_x": p.impulse_x, "impulse_z": p.impulse_z,
                                     "phase": self.phases[i],
                                     "step_period_s": None if p.phase is None else self._period})
                jx, jz = out or (0.0, 0.0)
                out = (jx + p.impulse_x, jz + p.impulse_z)
        return out


class Sensor:
    """What the controller reads: a noisy copy of the world's RobotState (σ per channel, seeded)."""

    def __init__(self, sensing: Sensing, rng: np.random.Generator) -> None:
        s = sensing.noise
        self.rng = rng
        self.sq = np.array([s.get("trunk_pos", 0.0), s.get("trunk_pos", 0.0), s.get("trunk_pitch", 0.0)]
                           + [s.get("joint_q", 0.0)] * 8)
        self.sv = np.array([s.get("trunk_vel", 0.0), s.get("trunk_vel", 0.0), s.get("trunk_pitch_rate", 0.0)]
                           + [s.get("joint_v", 0.0)] * 8)
        self.sf = float(s.get("foot_force", 0.0))

    def __call__(self, st: Any) -> Any:
        """A copy of ``st`` with noisy q, v and foot forces (the world's state is left untouched)."""
        r = self.rng
        n = st.q.shape[0]
        q = st.q + self.sq[:n] * r.standard_normal(n)
        v = st.v + self.sv[:n] * r.standard_normal(n)
        f = st.foot_forces + self.sf * r.standard_normal(st.foot_forces.shape) if self.sf else st.foot_forces
        return dataclasses.replace(st, q=q, v=v, foot_forces=f)


class Actuator:
    """Motor torques as applied: clipped to ``factor`` × the limits, then delayed by ``steps`` ticks."""

    def __init__(self, limits: ArrayLike, factor: float = 1.0, steps: int = 0) -> None:
        self.limits = factor * np.asarray(limits, dtype=float)
        self.steps = int(steps)
        self._fifo: deque[Array] = deque([np.zeros_like(self.limits) for _ in range(self.steps)])

    def __call__(self, tau: ArrayLike) -> Array:
        """The torque to send now given the controller's ``tau`` of this tick (zeros for the first ``steps``)."""
        t = np.clip(np.asarray(tau, dtype=float), -self.limits, self.limits)
        if not self.steps:
            return t
        self._fifo.append(t)
        return self._fifo.popleft()


def apply_mismatch(world: Any, mm: ModelMismatch) -> dict[str, float]:
    """Change the plant's link masses / inertia in PyBullet (springs and friction: see the scenario).

    The rigid trunk (trunk + shoulder links) has its masses and inertia scaled by ``trunk_mass``; its pitch
    inertia about its CoM is then scaled by ``trunk_pitch_inertia`` through the trunk link's I_yy.

    Returns:
        The plant's rigid-trunk mass [kg] and pitch inertia [kg m^2] after the change.
    """
    desc = world.desc
    shoulders = [f"{leg}_shoulder" for leg in desc.leg_names]
    trunk = desc.trunk_frame if hasattr(desc, "trunk_frame") else "trunk"
    rigid = [trunk] + [s for s in shoulders if world.has_link(s)]
    for name in rigid:
        m, inertia = world.link_dynamics(name)
        world.set_link_dynamics(name, mass=m * mm.trunk_mass, inertia=np.asarray(inertia) * mm.trunk_mass)
    masses = {n: world.link_dynamics(n)[0] for n in rigid}
    com = world.link_com(trunk)
    i_total = sum(world.link_dynamics(n)[1][1] + masses[n] * float(np.sum((world.link_com(n) - com)[[0, 2]] ** 2))
                  for n in rigid)
    if mm.trunk_pitch_inertia != 1.0:
        m, inertia = world.link_dynamics(trunk)
        iyy = inertia[1] + (mm.trunk_pitch_inertia - 1.0) * i_total
        if iyy <= 0.0:
            raise ParameterError(f"disturbances.mismatch.trunk_pitch_inertia = {mm.trunk_pitch_inertia!r} leaves "
                                 f"the trunk link a negative I_yy; expected a factor > {1 - inertia[1] / i_total:.3f}")
        world.set_link_dynamics(trunk, inertia=[inertia[0], iyy, inertia[2]])
        i_total *= mm.trunk_pitch_inertia
    for seg, fac in (("thigh", mm.thigh_mass), ("shank", mm.shank_mass)):
        if fac != 1.0:
            for leg in desc.leg_names:
                m, inertia = world.link_dynamics(f"{leg}_{seg}")
                world.set_link_dynamics(f"{leg}_{seg}", mass=m * fac, inertia=np.asarray(inertia) * fac)
    return {"trunk_mass_kg": float(sum(masses.values())), "trunk_pitch_inertia_kgm2": float(i_total)}
