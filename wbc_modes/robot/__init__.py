"""The full robot: Pinocchio model (:class:`RobotModel`) and joint springs (:class:`JointSprings`, §VI-A)."""

from .model import LumpedInertia, RobotDynamics, RobotModel, TrunkPose
from .springs import JointSprings, PairGeometry, PairSpring, PlanarLeg, PolynomialFit, planar_legs

__all__ = [
    "JointSprings",
    "LumpedInertia",
    "PairGeometry",
    "PairSpring",
    "PlanarLeg",
    "PolynomialFit",
    "RobotDynamics",
    "RobotModel",
    "TrunkPose",
    "planar_legs",
]
