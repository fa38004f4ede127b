"""Spring design (paper §III): the k_α, k_r, r0 of eq. (10) for a robot, a speed range and a friction coefficient.

* :mod:`~wbc_modes.design.search` — the search (``SpringDesigner``, ``design_springs``): the smallest normalised
  margin maximised (its module docstring gives the method);
* :mod:`~wbc_modes.design.checks` — ``DesignChecker``: every constraint of a candidate with its margin, the swing
  the controller flies included;
* :mod:`~wbc_modes.design.types` — the settings and results both share.
"""

from .search import (
    ConstraintMargin,
    DesignEvaluation,
    DesignSettings,
    SpeedMap,
    SpringDesign,
    SpringDesigner,
    design_springs,
    evaluate_design,
)

__all__ = ["ConstraintMargin", "DesignEvaluation", "DesignSettings", "SpeedMap", "SpringDesign", "SpringDesigner",
           "design_springs", "evaluate_design"]
