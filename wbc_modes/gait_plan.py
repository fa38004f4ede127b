"""What the gait planner returns (paper §IV, eq. 15, Figs. 6–7): the plan of one energy, the touch-down
polynomials, and the GRF feasibility margin it is built on."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.polynomial import Polynomial
from numpy.typing import ArrayLike, NDArray

__all__ = ["GaitPlan", "TouchdownFit", "grf_margin"]

Array = NDArray[np.float64]


class GaitPlan(NamedTuple):
    """The periodic hybrid gait planned for one energy and direction (eq. 15, Figs. 6–7).

    Coordinates are the manifold's frame: feet at ``(∓a, 0)``, x measured from their midpoint.

    Attributes:
        energy: Desired energy E^d [J] (stance energy, eq. 18).
        direction: Direction of travel (+1 towards +x, -1 towards -x).
        mu: Friction coefficient used for feasibility.
        s_x: The paper's ``s_x = sign(x_TD)`` (``-direction`` for a U-shaped mode).
        x_b: Touch-down configuration [x, z, φ] (3,) [m, m, rad].
        xdot_b: Touch-down velocity [ẋ, ż, φ̇] (3,) [m/s, m/s, rad/s].
        p_atk: Attack configuration h(x_b) = [α_h, r_h, α_f, r_f] (4,) [rad, m, rad, m].
        x_b_takeoff: Take-off configuration (mirror image of the TD one) (3,).
        xdot_b_takeoff: Take-off velocity (3,).
        grf_touchdown: Spring GRF at touch-down [F_x,h, F_z,h, F_x,f, F_z,f] (4,) [N].
        t_stance: Double-support duration [s] (along the orbit, TD to TO).
        t_flight: Flight duration [s] (ballistic, TO height = TD height): ``-2 ż_TD / g``.
        stride: Distance travelled per stride, ``|x_TO - x_TD| + |ẋ_TD| t_flight`` [m].
        speed: Average forward speed of the periodic gait, ``stride / (t_stance + t_flight)`` [m/s] (>= 0).
        velocity: Signed average velocity, ``direction * speed`` [m/s].
        symmetry_error: max |exit state − mirrored TD state| found by integration (a self-check).
    """

    energy: float
    direction: int
    mu: float
    s_x: int
    x_b: Array
    xdot_b: Array
    p_atk: Array
    x_b_takeoff: Array
    xdot_b_takeoff: Array
    grf_touchdown: Array
    t_stance: float
    t_flight: float
    stride: float
    speed: float
    velocity: float
    symmetry_error: float

    @property
    def r_atk(self) -> float:
        """Attack leg length [m] (both legs are parallel and equally long on the mode: φ = 0)."""
        return float(max(self.p_atk[1], self.p_atk[3]))

    @property
    def alpha_atk(self) -> float:
        """Attack angle of the hind leg [rad] (equal to the front one on the mode)."""
        return float(self.p_atk[0])

    @property
    def period(self) -> float:
        """Stride duration t_stance + t_flight [s]."""
        return self.t_stance + self.t_flight


class TouchdownFit(NamedTuple):
    """Polynomial approximations of the touch-down state as functions of energy (Fig. 6).

    Attributes:
        energies: Energies of the fitted samples (the manifold's orbits in the gait range) [J].
        x_td, z_td: Exact touch-down x and z at those energies [m].
        alpha_atk, r_atk: Exact attack angle [rad] and length [m] at those energies.
        speed: Exact average speed at those energies [m/s] (Fig. 7).
        x_poly, z_poly: Fitted polynomials (``numpy.polynomial.Polynomial``, call them with E in J).
        degree: Polynomial degree.
        max_error_x, max_error_z: Max |fit − exact| over the samples [m].
        check_energies: Energies between the samples where the fit was checked against exact plans [J].
        check_error_x, check_error_z: Max |fit − exact| at those check energies [m].
        direction: Direction of travel the samples were planned for.
    """

    energies: Array
    x_td: Array
    z_td: Array
    alpha_atk: Array
    r_atk: Array
    speed: Array
    x_poly: Polynomial
    z_poly: Polynomial
    degree: int
    max_error_x: float
    max_error_z: float
    check_energies: Array
    check_error_x: float
    check_error_z: float
    direction: int


def grf_margin(grf: ArrayLike, mu: float) -> Array:
    """Feasibility margin of spring GRFs, ``min_i min(F_z,i, μ F_z,i − |F_x,i|)`` [N] (eq. 15's constraints).

    ``>= 0`` iff both feet push (``F_z >= 0``) inside the friction cone (``|F_x| <= μ F_z``).

    Args:
        grf: ``[F_x,h, F_z,h, F_x,f, F_z,f]`` (..., 4) [N], e.g. from :meth:`ReducedModel.grf`.
        mu: Friction coefficient (> 0).
    """
    F = np.asarray(grf, dtype=float)
    fx, fz = F[..., 0::2], F[..., 1::2]
    return np.min(np.minimum(fz, mu * fz - np.abs(fx)), axis=-1)
