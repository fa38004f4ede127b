"""Parameters of the reduced-order sagittal model (paper Table I) and their validation."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from .errors import ParameterError

__all__ = ["GRAVITY", "SagittalParams"]

GRAVITY = 9.81  # [m/s^2]


@dataclass(frozen=True)
class SagittalParams:
    """Reduced-order model parameters (paper Table I).

    Attributes:
        m: Trunk mass [kg] (the legs are massless, condition C1).
        I_b: Trunk pitch inertia about the CoM [kg m^2].
        k_alpha: Torsional stiffness of each leg's angular spring [N m/rad] (eq. 10).
        k_r: Radial stiffness of each leg's length spring [N/m] (eq. 10).
        a: Half distance between the hips, CoM to shoulder [m].
        r0: Rest length of the radial springs [m].
        g: Gravity acceleration [m/s^2].

    Construction validates every value (finite, positive) and that the potential yields a
    stable upright equilibrium (paper §III-C: "the spring forces must be sufficiently strong").
    """

    m: float
    I_b: float
    k_alpha: float
    k_r: float
    a: float
    r0: float
    g: float = GRAVITY

    @classmethod
    def paper(cls) -> SagittalParams:
        """Table I: m = 4.3 kg, I_b = 0.1 kg m^2, k_α = 10 N m/rad, k_r = 650 N/m, a = 16.5 cm, r0 = 21 cm."""
        return cls(m=4.3, I_b=0.1, k_alpha=10.0, k_r=650.0, a=0.165, r0=0.21)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise ParameterError(f"SagittalParams.{f.name} must be a real number, got {value!r}") from None
            if not math.isfinite(v) or v <= 0.0:
                raise ParameterError(f"SagittalParams.{f.name} must be finite and > 0, got {value!r}")
            object.__setattr__(self, f.name, v)
        # Upright equilibrium (x = φ = 0): m g = 2 k_r (r0 - z)  ->  z_eq = r0 - m g / (2 k_r).
        weight = self.m * self.g
        if 2.0 * self.k_r * self.r0 <= weight:
            raise ParameterError(
                "no upright equilibrium with 0 < r < r0: the radial springs carry at most "
                f"2 k_r r0 = {2 * self.k_r * self.r0:.4g} N < m g = {weight:.4g} N "
                f"(short by {weight - 2 * self.k_r * self.r0:.4g} N); increase k_r or r0"
            )
        z = self.z_eq
        # Linear stiffnesses at the equilibrium (see ReducedModel.linearize): K_zz = 2 k_r,
        # K_φφ = 2 k_r a^2, K_xx = 2 k_α / z^2 - 2 k_r (r0 - z) / z.  Only K_xx can turn negative.
        k_xx = self.stiffness_xx
        if k_xx <= 0.0:
            need = 0.5 * weight * z
            raise ParameterError(
                "the upright equilibrium is unstable in x (negative stiffness of the swing mode): "
                f"K_xx = 2 k_alpha / z_eq^2 - 2 k_r (r0 - z_eq) / z_eq = {k_xx:.4g} N/m; "
                f"k_alpha = {self.k_alpha:.4g} N m/rad must exceed m g z_eq / 2 = {need:.4g} N m/rad "
                f"(short by {need - self.k_alpha:.4g})"
            )

    @property
    def z_eq(self) -> float:
        """Height of the upright equilibrium [m] (paper: 17.76 cm for Table I)."""
        return self.r0 - self.m * self.g / (2.0 * self.k_r)

    @property
    def stiffness_xx(self) -> float:
        """Linear stiffness of the horizontal (swing) direction at the equilibrium [N/m]."""
        z = self.z_eq
        return 2.0 * self.k_alpha / z**2 - 2.0 * self.k_r * (self.r0 - z) / z

    def as_dict(self) -> dict[str, float]:
        """The parameters as a plain dict (for saving next to computed results)."""
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}
