"""The disturbed plant of a full-robot scenario: what sits between the world and the controller.

:class:`DisturbedPlant` turns a :class:`sim.disturbances.Disturbances` into world settings (plant springs,
friction, contact, terrain, link dynamics) and per-tick hooks, so that the scenario does only::

    plant = DisturbedPlant(dist, desc, seed)
    world = PyBulletWorld(desc, dt, **plant.world_kwargs(nominal_springs)); plant.attach(world)
    ...
    st = world.read()                                   # the truth (fall check, logs)
    out = ctrl.step(plant.sense(st) if plant.active else st)
    if plant.active:
        plant.before_step(world, st.t, touchdown)       # pushes
    world.apply(plant.actuate(out.tau) if plant.active else out.tau)

Nothing of it reaches the controller, which keeps its nominal model, springs and friction.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .disturbances import Actuator, Disturbances, PushSchedule, Sensor, apply_mismatch
from .robustness import recovery_times

__all__ = ["DisturbedPlant"]


class DisturbedPlant:
    """World settings and tick hooks of one disturbed run.

    Args:
        dist: The disturbances. desc: The robot description. seed: Seeds the noise, random phases and terrain.
    """

    def __init__(self, dist: Disturbances, desc: Any, seed: int = 0) -> None:
        self.dist = dist
        self.desc = desc
        ss = np.random.SeedSequence(int(seed))
        rng_push, rng_noise = (np.random.default_rng(s) for s in ss.spawn(2))
        self.pushes = PushSchedule(dist.pushes, rng_push) if dist.pushes else None
        self.sensor = Sensor(dist.sensing, rng_noise) if dist.sensing.noise else None
        self.actuator: Actuator | None = None
        self.terrain = None
        if dist.ground.terrain != "flat":
            from .terrain import Terrain

            self.terrain = Terrain(dist.ground, int(seed))
        s = dist.sensing
        #: Any per-tick hook to call (False: the scenario's hot path is untouched).
        self.active = bool(self.pushes or self.sensor or s.latency_ms > 0 or s.torque_limit_factor < 1.0)
        self.plant_info: dict[str, float] = {}

    # ------------------------------------------------------------------ set-up
    @staticmethod
    def nominal_joint_friction() -> float:
        """The controller's viscous joint friction [N m s/rad] (the world's default)."""
        from .world import WorldConfig

        return WorldConfig().joint_friction

    def world_kwargs(self, springs: Any) -> dict[str, Any]:
        """``springs``, ``config`` and ``terrain`` of the plant's :class:`~sim.world.PyBulletWorld`.

        Args:
            springs: The controller's (nominal) :class:`JointSprings` or None (no springs on the robot).
        """
        from wbc_modes.robot.springs import JointSprings

        from .world import WorldConfig

        mm, g = self.dist.mismatch, self.dist.ground
        plant_springs = springs
        if springs is not None and mm.springs_differ:
            p = springs.params
            plant_springs = JointSprings(self.desc, p.k_alpha * mm.k_alpha, p.k_r * mm.k_r, p.r0 * mm.r0,
                                         mode=getattr(springs, "mode", "exact"))
        base = WorldConfig()
        cfg = dataclasses.replace(
            base, joint_friction=base.joint_friction * mm.joint_friction,
            mu=base.mu if g.mu is None else g.mu,
            contact_stiffness=base.contact_stiffness if g.contact_stiffness is None else g.contact_stiffness,
            contact_damping=base.contact_damping if g.contact_damping is None else g.contact_damping)
        return {"springs": plant_springs, "config": cfg, "terrain": self.terrain}

    def attach(self, world: Any) -> None:
        """Change the built world's link dynamics and make the actuator (needs the world's limits, dt)."""
        if self.dist.mismatch.active:
            self.plant_info = apply_mismatch(world, self.dist.mismatch)
        s = self.dist.sensing
        if s.latency_ms > 0 or s.torque_limit_factor < 1.0:
            self.actuator = Actuator(world._limits, s.torque_limit_factor, s.latency_steps(world.dt))

    def ground_height(self, x: float) -> float:
        """Terrain height under x [m] (0 on flat ground)."""
        return 0.0 if self.terrain is None else self.terrain.height(x)

    # ------------------------------------------------------------------ ticks
    def sense(self, st: Any) -> Any:
        """What the controller reads (a noisy copy of ``st``, or ``st`` itself)."""
        return self.sensor(st) if self.sensor is not None else st

    def before_step(self, world: Any, t: float, touchdown: bool) -> None:
        """Apply the push due in the step starting at ``t`` [s] (``touchdown``: one at the previous tick)."""
        if self.pushes is not None:
            j = self.pushes.update(t, touchdown)
            if j is not None:
                world.apply_impulse(j)

    def actuate(self, tau: ArrayLike) -> Any:
        """The motor torques the world gets (limited and delayed), or ``tau`` itself."""
        return self.actuator(tau) if self.actuator is not None else tau

    # ------------------------------------------------------------------ summary
    def summary(self, t: ArrayLike, E: ArrayLike, E_d: ArrayLike, pitch: ArrayLike) -> dict[str, Any]:
        """``disturbance`` (the config as a dict), the pushes applied and their recovery times [s].

        ``recovery_time_s`` is the longest over the pushes (None if one never recovered, or no push).
        """
        out: dict[str, Any] = {"disturbance": self.dist.as_dict()}
        if self.plant_info:
            out["plant"] = dict(self.plant_info)
        if self.pushes is None:
            out["recovery_time_s"] = None
            return out
        applied = self.pushes.applied
        out["pushes_applied"] = [dict(a) for a in applied]
        rts = recovery_times(t, E, E_d, pitch, [a["t"] for a in applied]) if len(np.asarray(t)) else []
        out["recovery_times_s"] = rts
        out["recovery_time_s"] = (max(rts) if rts and all(r is not None for r in rts) else None)  # type: ignore[type-var]
        return out
