"""Spring design (paper §III): the k_α, k_r, r0 of eq. (10) for a robot, a speed range and a friction coefficient.

* :mod:`~wbc_modes.design.search` — the search (``SpringDesigner``, ``design_springs``): the smallest normalised
  margin maximised (its module docstring gives the method);
* :mod:`~wbc_modes.design.checks` — ``DesignChecker``: every constraint of a candidate with its margin, the swing
  the controller flies included;
* :mod:`~wbc_modes.design.types` — the settings and results both share.

The names below load on first use: the search needs scipy's optimiser, which a process that only reads the design
settings (the command line's parser) should not import.
"""

from .._lazy import lazy_attributes

__all__ = ["ConstraintMargin", "DesignEvaluation", "DesignSettings", "SpeedMap", "SpringDesign", "SpringDesigner",
           "design_springs", "evaluate_design"]

__getattr__, __dir__ = lazy_attributes(__name__, {n: ".search" for n in __all__}, globals())
