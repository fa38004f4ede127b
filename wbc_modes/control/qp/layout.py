"""Layout of the torque QP's decision vector ``x = [v̇ (n_v), λ (2 n_c), τ (n_a)]`` (paper eq. 1).

``v̇`` are the generalised accelerations, ``λ = [λ_x,1, λ_z,1, λ_x,2, λ_z,2, ...]`` the planar ground reaction
forces on the robot of the stance feet (world frame) and ``τ`` the motor torques of the QP-controlled joints.
Tasks and constraints address their blocks through a :class:`QPLayout`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...errors import ParameterError

__all__ = ["NO_BOUND", "QPLayout", "check_name"]

#: proxsuite's "no bound" (an inequality bound of ±NO_BOUND is inactive).
NO_BOUND = 1e20


@dataclass(frozen=True)
class QPLayout:
    """Sizes and slices of ``x = [v̇, λ, τ]``.

    Attributes:
        n_v: Number of generalised velocities (≥ 1).
        n_c: Number of stance feet; each contributes a planar force [λ_x, λ_z] (≥ 0).
        n_a: Number of QP-controlled motor torques (≥ 0).
    """

    n_v: int
    n_c: int
    n_a: int

    def __post_init__(self) -> None:
        for name, lo in (("n_v", 1), ("n_c", 0), ("n_a", 0)):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < lo:
                raise ParameterError(f"QPLayout.{name} must be an integer >= {lo}, got {v!r}")

    @property
    def n(self) -> int:
        """Number of decision variables n_v + 2 n_c + n_a."""
        return self.n_v + 2 * self.n_c + self.n_a

    @property
    def n_lam(self) -> int:
        """Number of contact-force variables 2 n_c."""
        return 2 * self.n_c

    @property
    def sl_qdd(self) -> slice:
        """Columns of v̇."""
        return slice(0, self.n_v)

    @property
    def sl_lam(self) -> slice:
        """Columns of λ."""
        return slice(self.n_v, self.n_v + 2 * self.n_c)

    @property
    def sl_tau(self) -> slice:
        """Columns of τ."""
        return slice(self.n_v + 2 * self.n_c, self.n)

    def lam_x(self) -> NDArray[np.intp]:
        """Columns of the tangential forces λ_x,i (n_c,)."""
        return self.n_v + 2 * np.arange(self.n_c)

    def lam_z(self) -> NDArray[np.intp]:
        """Columns of the normal forces λ_z,i (n_c,)."""
        return self.n_v + 2 * np.arange(self.n_c) + 1

    def tau(self) -> NDArray[np.intp]:
        """Columns of the motor torques (n_a,)."""
        return np.arange(self.n_v + 2 * self.n_c, self.n)

    def variable_names(self, actuated_idx: Sequence[int] | None = None) -> list[str]:
        """Human-readable names of the decision variables, in order.

        Args:
            actuated_idx: Indices in v of the controlled joints (names ``tau[j]``); default ``0 .. n_a-1``.
        """
        act = range(self.n_a) if actuated_idx is None else actuated_idx
        if len(act) != self.n_a:
            raise ParameterError(f"actuated_idx must list n_a = {self.n_a} joints, got {len(act)}")
        names = [f"qdd[{i}]" for i in range(self.n_v)]
        for i in range(self.n_c):
            names += [f"lam_x[{i}]", f"lam_z[{i}]"]
        return names + [f"tau[{int(j)}]" for j in act]


def check_name(name: object, what: str) -> str:
    """``name`` if it is a non-empty string, else :class:`ParameterError` (names key the items of a stack)."""
    if not isinstance(name, str) or not name:
        raise ParameterError(f"the name of a {what} must be a non-empty string, got {name!r}")
    return name
