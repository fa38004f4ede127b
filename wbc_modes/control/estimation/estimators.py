"""The controller's estimators behind one protocol, updated in one place at the end of the tick.

Each estimator (the ground under the robot, the plant's springs and delay, the swing disturbance observer, the
flight energy) is an object with a ``name`` and ``end_tick(record)``: it reads this tick's sensed state and stage
results, a :class:`TickRecord`, once the tick's torques are known, and its estimate is an input of the next
tick.  :class:`Estimators` holds them in order, by name (``add``, ``remove``, ``names``, ``[name]``), like the QP's
tasks and the take-off rules; the run summary lists the ones that ran.

One measurement is taken earlier, on purpose: the spring estimator's regression row of tick k − 1 (eq. 2 of
:mod:`~wbc_modes.control.estimation.spring_adapt`: M(q_{k−1}) (v_k − v_{k−1}) / Δt + h_{k−1} = τ_{k−1} + Jᵀ f) needs
tick k's velocity and foot forces, and the springs' torques of tick k are evaluated with the estimate that row gives.
It is the sensing stage's (``SpringEstimator.update``), not a write into another object: completing the row at the
end of tick k instead uses that estimate one tick later and changes the runs (docs/guides/results.md,
"Measurements behind the docstrings"), so it stays where its input is.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ...errors import ParameterError

__all__ = ["Estimator", "Estimators", "TickRecord"]

Array = NDArray[np.float64]


class TickRecord(NamedTuple):
    """What the estimators read at the end of a tick.

    Attributes:
        t: Time [s].
        q: Generalised positions (11,).
        v: Generalised velocities (11,).
        stance: Controller indices of the legs on the ground this tick (empty in flight).
        phase_start: Start time of the current phase [s] (identifies a stance).
        M: Mass matrix (nv, nv) at q (None if no estimator needs the dynamics).
        h: Nonlinear effects (nv,) at (q, v) (None likewise).
        J: The stance feet's Jacobian (2 n_feet, nv) (None in flight).
        J_wy: Its rotational rows about y (None in flight).
        foot_pos: World (x, z) of the stance feet's centres (n_feet, 2) [m] (None in flight).
        feet: Controller indices of the feet of ``J`` / ``foot_pos``.
        tau_total: Joint torques the plant receives: motors + springs + friction (8,) [N m].
        tau_motor: Motor torques (8,) [N m].
    """

    t: float
    q: Array
    v: Array
    stance: tuple[int, ...]
    phase_start: float
    M: Array | None
    h: Array | None
    J: Array | None
    J_wy: Array | None
    foot_pos: Array | None
    feet: tuple[int, ...]
    tau_total: Array
    tau_motor: Array


@runtime_checkable
class Estimator(Protocol):
    """An estimate the controller keeps from tick to tick.

    Attributes:
        name: Its name in :class:`Estimators`.
        needs_dynamics: Whether :meth:`end_tick` reads ``M`` and ``h`` (then computed in flight too).
    """

    name: str
    needs_dynamics: bool

    def reset(self) -> None:
        """Forget everything measured (a new run)."""

    def end_tick(self, record: TickRecord) -> None:
        """Take this tick's sensed state and stage results (called once, at the end of the tick)."""


class Estimators:
    """The estimators of a controller, in order, by name."""

    def __init__(self, estimators: Iterable[Estimator] = ()) -> None:
        self._items: dict[str, Estimator] = {}
        for e in estimators:
            self.add(e)

    def add(self, estimator: Estimator) -> None:
        """Add ``estimator`` after the others (its ``name`` must be new).

        Raises:
            ParameterError: not an estimator, or its name is taken.
        """
        if not isinstance(estimator, Estimator):
            raise ParameterError(f"an estimator needs name, needs_dynamics, reset() and end_tick(record), "
                                 f"got {type(estimator).__name__}")
        if estimator.name in self._items:
            raise ParameterError(f"an estimator named {estimator.name!r} is already there; remove it first")
        self._items[estimator.name] = estimator

    def remove(self, name: str) -> Estimator:
        """Remove the estimator ``name`` and return it (its estimate then stays as it is).

        Raises:
            ParameterError: no estimator of that name (the known ones named).
        """
        if name not in self._items:
            raise ParameterError(f"no estimator named {name!r}; expected one of {list(self._items)}")
        return self._items.pop(name)

    @property
    def names(self) -> tuple[str, ...]:
        """The estimators' names, in order."""
        return tuple(self._items)

    @property
    def needs_dynamics(self) -> bool:
        """Whether any estimator reads ``M``, ``h``."""
        return any(e.needs_dynamics for e in self._items.values())

    def __getitem__(self, name: str) -> Estimator:
        if name not in self._items:
            raise ParameterError(f"no estimator named {name!r}; expected one of {list(self._items)}")
        return self._items[name]

    def __contains__(self, name: object) -> bool:
        return name in self._items

    def __iter__(self) -> Iterator[Estimator]:
        return iter(tuple(self._items.values()))

    def __len__(self) -> int:
        return len(self._items)

    def reset(self) -> None:
        """Reset every estimator."""
        for e in self._items.values():
            e.reset()

    def end_tick(self, record: TickRecord) -> None:
        """Give every estimator, in order, this tick's record."""
        for e in self._items.values():
            e.end_tick(record)
