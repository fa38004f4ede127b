"""The reduced-order model scenario (paper §V-C, Fig. 8): the closed-loop hybrid model on massless legs.

``wbc-modes run reduced --energy 14 --duration 10 --json PATH`` builds this through the registry.  It
never imports PyBullet.

Start (Fig. 8): by default the trunk is at ``x = 0, z = 0.15 m, φ = 0.2 rad`` with ``ẋ = direction · 1 m/s``,
``ż = φ̇ = 0``, **standing in double support** on feet at ``(x(0) ∓ a, 0)`` with the mode controller
active from t = 0 (the state machine starts in stance).  With legs at the attack configuration the feet
would be under the ground at that height, so a flight start is not possible there; ``start="flight"``
is available for other initial states.

Options (``config.options``; unknown keys are an error):

* ``energy_switch``: ``[t, E]`` or a list of them — switch E^d at time t (the 10 → 14 J run:
  ``[[5.0, 14.0]]`` with ``--energy 10``); the stance controller at once, the attack configuration at
  the next take-off.
* ``initial_state``: ``[x, z, φ, ẋ, ż, φ̇]``; ``start``: ``"stance"`` (default), ``"double"`` or ``"flight"``.
* ``frame_dt`` [s] (default 2e-3), ``scene_every`` (frames per 3-D scene update, default 10),
  ``grf_arrow_scale`` [m/N] (default 0.004).
* ``transient_strides`` (default 5): strides discarded before the summary's speed / pitch statistics.
* ``mu`` (planner friction, default 1.0), ``force_threshold`` δ_z [N] (default 1.0), ``dwell_time`` [s]
  (default 0.002), ``K``, ``D``, ``gamma`` (mode-controller gains, default the paper's).
* Fall thresholds ``z_min`` [m], ``pitch_max`` [rad], ``min_short_ratio`` (see
  :class:`~sim.hybrid.HybridSimulator`).

Summary (:meth:`ReducedScenario.summary`): ``energy_error_rel`` is the largest ``|E_TD − E^d| / E^d`` over
the last ``n_last`` (3) stride touch-downs, with ``E_TD`` the hybrid energy at the first foot contact
(flight energy + the spring energy of the held attack configuration, i.e. the stance energy E_st the
mode controller starts from); ``mean_speed`` is the average forward speed (along ``direction``) between
the touch-downs after the transient (and after the last energy switch); ``u_p_to_spring_ratio`` is the
largest ``‖u_p‖ / ‖f_k‖`` over the last complete mode-controlled stance.
"""

from __future__ import annotations

import math
import time
from typing import Any, ClassVar

import numpy as np

from wbc_modes.errors import ParameterError
from wbc_modes.gaits import DEFAULT_ENERGY_RANGE

from .base import ChannelSpec, Frame, Scenario, ScenarioConfig

__all__ = ["FIG8_INITIAL_STATE", "ReducedScenario", "reduced_summary"]

#: Fig. 8's initial state (ẋ is multiplied by the direction): x, z, φ, ẋ, ż, φ̇.
FIG8_INITIAL_STATE = (0.0, 0.15, 0.2, 1.0, 0.0, 0.0)

_OPTIONS = {
    "energy_switch", "initial_state", "start", "frame_dt", "scene_every", "grf_arrow_scale", "transient_strides",
    "mu", "force_threshold", "dwell_time", "K", "D", "gamma", "z_min", "pitch_max", "min_short_ratio",
    "requested_speed", "n_last",
}

_SIM_KW = ("z_min", "pitch_max", "min_short_ratio")


def _quat_pitch(phi: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a nose-up pitch φ in the x-z plane (rotation by -φ about +y)."""
    return 0.0, -math.sin(0.5 * phi), 0.0, math.cos(0.5 * phi)


def _parse_switches(value: Any) -> list[tuple[float, float]]:
    if value is None:
        return []
    arr = np.asarray(value, dtype=float)
    if arr.shape == (2,):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.all(np.isfinite(arr)):
        raise ParameterError(f"option energy_switch must be [t, E] or a list of [t, E] (finite), got {value!r}")
    if np.any(arr[:, 0] < 0.0):
        raise ParameterError(f"option energy_switch times must be >= 0 s, got {value!r}")
    return [(float(t), float(e)) for t, e in arr]


def reduced_summary(sim: Any, planner: Any, direction: int, transient_strides: int = 5, n_last: int = 3,
                    switches: list[tuple[float, float]] | None = None) -> dict[str, Any]:
    """Gait statistics of a :class:`~sim.hybrid.HybridSimulator` run (module docstring)."""
    tds = sim.touchdowns
    t_change = max([t for t, _ in (switches or []) if t <= sim.t], default=0.0)
    after = [td for td in tds if td.t > t_change]
    conv = after[transient_strides:]
    mean_speed = None
    if len(conv) >= 2:
        mean_speed = direction * (conv[-1].x_b[0] - conv[0].x_b[0]) / (conv[-1].t - conv[0].t)
    last = tds[-n_last:]
    e_err = max((abs(td.energy - td.energy_target) / td.energy_target for td in last), default=None)
    H = sim.history.arrays()
    t_tr = conv[0].t if conv else None
    max_pitch = None
    if t_tr is not None:
        sel = H["t"] >= t_tr
        if np.any(sel):
            max_pitch = float(np.degrees(np.max(np.abs(H["state"][sel, 2]))))
    ratio = None
    stances = sim.stances()
    if stances:
        s0, s1 = stances[-1]
        sel = (H["t"] > s0 + 1e-12) & (H["t"] < s1 - 1e-12) & (H["phase"] == "stance")
        if np.any(sel):
            ratio = float(np.max(np.linalg.norm(H["u_p"][sel], axis=1) / np.linalg.norm(H["f_k"][sel], axis=1)))
    friction = None
    if t_tr is not None:
        sel = (H["t"] >= t_tr) & (H["phase"] == "stance")
        if np.any(sel):
            F = H["grf"][sel]
            fz = np.maximum(F[:, 1::2], 1e-9)
            friction = float(np.max(np.abs(F[:, 0::2]) / fz))
    e_target = float(sim.controller.energy_target)
    planned = float(planner.touchdown(e_target, direction).speed)
    return {
        "strides": len(tds),
        "fell": bool(sim.fell),
        "fall_reason": sim.fall_reason,
        "mean_speed": mean_speed,
        "planned_speed": planned,
        "speed_error_rel": None if mean_speed is None else abs(mean_speed - planned) / planned,
        "energy_error_rel": e_err,
        "touchdown_energies": [float(td.energy) for td in last],
        "max_abs_pitch_deg": max_pitch,
        "u_p_to_spring_ratio": ratio,
        "max_friction_ratio": friction,
        "transient_strides": transient_strides,
        "converged_strides": len(conv),
        "simulated_time": float(sim.t),
    }


class ReducedScenario(Scenario):
    """Closed-loop reduced-order hybrid model (paper Fig. 8); see the module docstring.

    Raises:
        ParameterError: bad options (named), or ``config.robot``-independent config errors.
        EnergyOutOfRangeError / InfeasibleGaitError: no gait at the requested energy.
    """

    name: ClassVar[str] = "reduced"
    energy_range: ClassVar[tuple[float, float]] = DEFAULT_ENERGY_RANGE
    planner_mu: ClassVar[float] = 1.0
    default_energy: ClassVar[float] = 14.0

    def __init__(self, config: ScenarioConfig) -> None:
        super().__init__(config)
        from sim.hybrid import PHASES, HybridSimulator
        from sim.hybrid.history import COLUMNS
        from wbc_modes.control import PAPER_GAINS, ModeController
        from wbc_modes.gaits import paper_library

        self._phases = PHASES
        self._cols = (COLUMNS["state"], COLUMNS["u_p"], COLUMNS["f_k"], COLUMNS["grf"])

        t_setup = time.perf_counter()
        opts = dict(config.options or {})
        unknown = sorted(set(opts) - _OPTIONS)
        if unknown:
            raise ParameterError(f"unknown option(s) {unknown} for scenario 'reduced'; expected some of {sorted(_OPTIONS)}")
        if config.direction not in (1, -1):
            raise ParameterError(f"direction must be +1 or -1, got {config.direction!r}")
        self.direction = int(config.direction)
        try:
            self.duration = float(config.duration)
        except (TypeError, ValueError):
            raise ParameterError(f"duration must be a number of seconds, got {config.duration!r}") from None
        if not math.isfinite(self.duration) or self.duration <= 0.0:
            raise ParameterError(f"duration must be finite and > 0 s, got {config.duration!r}")
        e0 = self.default_energy if config.energy is None else float(config.energy)
        self._frame_dt = float(opts.get("frame_dt", 2e-3))
        if not (0.0 < self._frame_dt <= 0.05):
            raise ParameterError(f"option frame_dt must be in (0, 0.05] s, got {opts.get('frame_dt')!r}")
        self.scene_every = int(opts.get("scene_every", 10))
        if self.scene_every < 1:
            raise ParameterError(f"option scene_every must be >= 1, got {opts.get('scene_every')!r}")
        self.arrow_scale = float(opts.get("grf_arrow_scale", 0.004))
        self.transient_strides = int(opts.get("transient_strides", 5))
        self.n_last = int(opts.get("n_last", 3))
        if self.transient_strides < 0 or self.n_last < 1:
            raise ParameterError("options transient_strides must be >= 0 and n_last >= 1")
        self.switches = _parse_switches(opts.get("energy_switch"))
        start = opts.get("start", "stance")
        init = np.asarray(opts.get("initial_state", FIG8_INITIAL_STATE), dtype=float)
        if init.shape != (6,) or not np.all(np.isfinite(init)):
            raise ParameterError(f"option initial_state must be 6 finite numbers [x, z, phi, xdot, zdot, phidot], got {init!r}")
        if "initial_state" not in opts:
            init = init.copy()
            init[3] *= self.direction

        trot = paper_library(float(opts.get("mu", self.planner_mu)), self.energy_range)["trot"]  # Table I, one pair
        self.model, self.manifold, self.planner = trot.model, trot.manifold, trot.planner
        self.controller = ModeController(
            self.model, self.manifold, e0,
            K=opts.get("K", PAPER_GAINS["K"]), D=opts.get("D", PAPER_GAINS["D"]),
            gamma=opts.get("gamma", PAPER_GAINS["gamma"]),
        )
        sim_kw = {k: float(opts[k]) for k in _SIM_KW if k in opts}
        self.sim = HybridSimulator(
            self.model, self.planner, self.controller, e0, self.direction,
            force_threshold=float(opts.get("force_threshold", 1.0)),
            dwell_time=float(opts.get("dwell_time", 0.002)), **sim_kw,
        )
        for t, e in self.switches:
            self.sim.schedule_energy(t, e)
        self.sim.reset(init[:3], init[3:], start=str(start))
        self._frame_index = 0
        self._done = False
        self._wall = 0.0
        self.setup_time_s = time.perf_counter() - t_setup

    # ------------------------------------------------------------------ contract
    @property
    def time(self) -> float:
        return self.sim.t

    @property
    def frame_dt(self) -> float:
        return self._frame_dt

    def channels(self) -> dict[str, ChannelSpec]:
        every = self.scene_every
        return {
            "trunk/state": ChannelSpec("vector", ("x", "z", "phi", "xdot", "zdot", "phidot"), "m, rad, m/s, rad/s",
                                       group="trunk"),
            "energy/E": ChannelSpec("scalar", unit="J", group="energy"),
            "energy/E_target": ChannelSpec("scalar", unit="J", group="energy"),
            "contact/phase": ChannelSpec("text", group="contact"),
            "control/u_p": ChannelSpec("vector", ("tau_h", "f_h", "tau_f", "f_f"), "N m, N", group="control"),
            "control/f_k": ChannelSpec("vector", ("tau_k_h", "f_k_h", "tau_k_f", "f_k_f"), "N m, N", group="control"),
            "control/u_p_to_spring_ratio": ChannelSpec("scalar", unit="", group="control"),
            "forces/grf": ChannelSpec("vector", ("Fx_h", "Fz_h", "Fx_f", "Fz_f"), "N", group="forces"),
            "scene/trunk": ChannelSpec("transform", every=every, group="scene"),
            "scene/feet": ChannelSpec("points", every=every, group="scene"),
            "scene/hips": ChannelSpec("points", every=every, group="scene"),
            "scene/grf": ChannelSpec("arrows", every=every, group="scene"),
        }

    def step(self) -> bool:
        if self._done:
            return False
        t0 = time.perf_counter()
        self._frame_index += 1
        target = min(self._frame_index * self._frame_dt, self.duration)
        ok = self.sim.advance_to(target)
        self._wall += time.perf_counter() - t0
        if not ok or self.sim.t >= self.duration - 1e-12:
            self._done = True
            return False
        return True

    def frame(self) -> Frame:
        r = self.sim.row()  # one copy of the history row; the arrays below are views of it
        (_, x, z, phi, _, _, _, _, _, _, fxh, fzh, fxf, fzf, _, _, _, _,
         k0, k1, k2, k3, u0, u1, u2, u3, g0, g1, g2, g3, energy, phase, _, _, e_target) = r.tolist()
        name = self._phases[int(phase)]
        state, u_p, f_k, grf = self._cols
        nf = math.sqrt(k0 * k0 + k1 * k1 + k2 * k2 + k3 * k3)
        ratio = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2 + u3 * u3) / nf if (name == "stance" and nf > 0.0) else 0.0
        frame: Frame = {
            "trunk/state": r[state],
            "energy/E": energy,
            "energy/E_target": e_target,
            "contact/phase": name,
            "control/u_p": r[u_p],
            "control/f_k": r[f_k],
            "control/u_p_to_spring_ratio": ratio,
            "forces/grf": r[grf],
        }
        if (self._frame_index - 1) % self.scene_every:
            return frame  # the 3-D scene only on the frames its channels keep (every ``scene_every``-th)
        a = self.model.params.a
        c, s = math.cos(phi), math.sin(phi)
        k = self.arrow_scale
        frame["scene/trunk"] = np.array([x, 0.0, z, *_quat_pitch(phi)])
        frame["scene/feet"] = np.array([[fxh, 0.0, fzh], [fxf, 0.0, fzf]])
        frame["scene/hips"] = np.array([[x - a * c, 0.0, z - a * s], [x + a * c, 0.0, z + a * s]])
        frame["scene/grf"] = np.array([[fxh, 0.0, fzh, g0 * k, 0.0, g1 * k], [fxf, 0.0, fzf, g2 * k, 0.0, g3 * k]])
        return frame

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "scenario": self.name,
            "energy_target": float(self.controller.energy_target),
            "energy_initial": float(self.config.energy if self.config.energy is not None else self.default_energy),
            "energy_switch": [list(s) for s in self.switches],
            "direction": self.direction,
            "duration": self.duration,
        }
        out.update(
            reduced_summary(self.sim, self.planner, self.direction, self.transient_strides, self.n_last, self.switches)
        )
        out["wall_time_s"] = self._wall
        out["setup_time_s"] = self.setup_time_s
        return out
