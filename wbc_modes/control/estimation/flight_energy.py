"""The reduced model's energy in flight, as the controller reports it (eq. 18's E outside the stance).

In stance the mode controller measures ``E = ½ ẋ_bᵀ M_b ẋ_b + m g z + U_k(h(x_b))`` from the trunk (eq. 18).  In
flight the reduced model's legs are massless and held at the attack configuration, so its energy is
``E_trunk = ½ ẋ_bᵀ M_b ẋ_b + m g z + U_k(p_atk)``: with the real robot's legs swinging, the trunk moves against the
robot's centre of mass and ``E_trunk`` swings with them although no force but gravity acts (by about a tenth of
E^d on the fast pronk: docs/guides/results.md, "Measurements behind the docstrings").

The estimate carries the take-off value along the centre of mass instead: on the first flight tick
``E = E_trunk``; after it ``E = E_trunk(t_0) + ½ m (|v_c|² − |v_c(t_0)|²) + m g (z_c − z_c(t_0))`` with
``(z_c, v_c)`` the whole robot's centre of mass and ``m = M_b[0, 0]`` the reduced model's mass.  That is
constant in a ballistic flight (the robot's centre of mass is), so the estimate only changes when something
does work on the robot (a push, a foot that scuffs the ground).  No control law reads the flight energy: it is
logged and enters the summary's energy errors.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    from .estimators import TickRecord

__all__ = ["FlightEnergy"]


class FlightEnergy:
    """The flight energy estimate of one flight phase after another (see the module docstring).

    Args:
        mass: The reduced model's mass m [kg].
        g: Gravitational acceleration [m/s²].
    """

    def __init__(self, mass: float, g: float) -> None:
        if not mass > 0.0 or not g > 0.0:
            raise ParameterError(f"FlightEnergy needs mass > 0 [kg] and g > 0 [m/s^2], got {mass!r}, {g!r}")
        self.mass, self.g = float(mass), float(g)
        self._offset: float | None = None  # E_trunk(t_0) - the CoM's energy at t_0, None outside a flight

    #: Its name among the controller's estimators (:mod:`wbc_modes.control.estimation.estimators`).
    name = "flight_energy"
    needs_dynamics = False

    def reset(self) -> None:
        """A new run: no flight under way."""
        self._offset = None

    def end_tick(self, record: TickRecord) -> None:
        """A stance tick ends the flight whose energy was carried (the next flight tick starts a new one)."""
        if record.stance:
            self._offset = None

    def end_flight(self) -> None:
        """A stance tick: the next flight tick starts a new flight."""
        self._offset = None

    def __call__(self, e_trunk: float, z_c: float, vx_c: float, vz_c: float) -> float:
        """The energy reported on this flight tick [J].

        Args:
            e_trunk: The trunk-based estimate ``½ ẋ_bᵀ M_b ẋ_b + m g z + U_k(p_atk)`` [J].
            z_c: The robot's centre-of-mass height [m].
            vx_c: Its horizontal velocity [m/s].
            vz_c: Its vertical velocity [m/s].
        """
        e_c = 0.5 * self.mass * (vx_c * vx_c + vz_c * vz_c) + self.mass * self.g * z_c
        if self._offset is None:  # the first tick of this flight: continue from the trunk-based value
            self._offset = e_trunk - e_c
        return e_c + self._offset
