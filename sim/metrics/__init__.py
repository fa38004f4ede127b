"""Per-tick logs of a run and the metrics computed from them (pure functions, unit-tested on synthetic data).

* :mod:`sim.metrics.log` — :class:`TickLog`: preallocated columns declared once (name → ``(shape, dtype)``), one
  row per control tick (``append(**values)``, ``log[name]`` the rows so far, ``row(k)`` views);
* :mod:`sim.metrics.run` — speed, pitch, energy errors, torque ratios, QP statistics, tick timings, motor work
  and cost of transport, stance durations, foot slip, the baseline comparison;
* :mod:`sim.metrics.energy` — |work|, per-joint positive work and an electrical estimate (copper losses with
  stated :class:`MotorConstants`), split stance / swing / flight; power per leg;
* :mod:`sim.metrics.wrench` — delivered vs commanded trunk wrench, binding contact-force bounds.

Each metric function takes plain arrays (columns of a log over the rows the caller selected, or the event list)
and returns its summary entries as a dict; :meth:`sim.scenarios.robot.RobotScenario.summary` assembles them.
Example::

    log = TickLog({"t": ((), np.float64), "x_b": ((3,), np.float64)}, n=1000)
    log.append(t=0.0, x_b=[0.0, 0.25, 0.0])
    ...
    idx = metrics_window(log["t"], 2.0)
    speed = mean_speed(log["t"][idx], log["x_b"][idx, 0])
"""

from __future__ import annotations

from . import energy, log, run, wrench
from .energy import *  # noqa: F403 - the package re-exports its modules' public names
from .log import *  # noqa: F403
from .run import *  # noqa: F403
from .wrench import *  # noqa: F403

__all__ = sorted({*energy.__all__, *log.__all__, *run.__all__, *wrench.__all__})
