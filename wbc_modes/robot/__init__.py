"""The full robot: Pinocchio model (:class:`RobotModel`), leg kinematics and joint springs (§VI-A).

Names import on first use (PEP 562), so that the light :mod:`wbc_modes.robot.kinematics` can be imported
(e.g. by the flight controller) without loading Pinocchio.
"""

from __future__ import annotations

from .._lazy import lazy_attributes

#: name -> submodule, imported on first attribute access
_LAZY = {
    "LumpedInertia": ".model",
    "RobotDynamics": ".model",
    "RobotModel": ".model",
    "TrunkPose": ".model",
    "LegsKinematics": ".kinematics",
    "PlanarLeg": ".kinematics",
    "leg_fk": ".kinematics",
    "leg_ik": ".kinematics",
    "leg_jacobian": ".kinematics",
    "leg_polar": ".kinematics",
    "leg_polar_jacobian": ".kinematics",
    "legs_fk": ".kinematics",
    "legs_jacobian": ".kinematics",
    "legs_kinematics": ".kinematics",
    "legs_polar": ".kinematics",
    "legs_polar_jacobian": ".kinematics",
    "pair_configuration": ".kinematics",
    "pair_polar": ".kinematics",
    "planar_legs": ".kinematics",
    "polar_jacobian": ".kinematics",
    "JointSprings": ".springs",
    "PairConstants": ".springs",
    "PairGeometry": ".springs",
    "PairSpring": ".springs",
    "pair_spring_regressors": ".spring_kernels",
    "pair_spring_scalar": ".springs",
    "PolynomialCoefficients": ".spring_fit",
    "PolynomialFit": ".spring_fit",
    "fit_pair_polynomial": ".spring_fit",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_attributes(__name__, _LAZY, globals())
