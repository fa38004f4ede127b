"""The torque QP on the full rigid-body dynamics, as composable tasks and constraints (paper §V-B remark,
§VI-A, eqs. 1, 16-17).

The mode controller (eq. 16) asks for a generalised force ``w = u_st + u_in`` on the trunk coordinates
``x_b = [x, z, φ]`` *on top of* what gravity and the springs already do.  On the full robot the stance legs'
motors realise it through a QP over ``x = [v̇ (n_v), λ (2 n_c), τ (n_a)]`` (:class:`QPLayout`), solved with
proxsuite's dense ProxQP.

* :mod:`~wbc_modes.control.qp.tasks`: objective terms (:class:`Task` and the paper's four);
* :mod:`~wbc_modes.control.qp.constraints`: rows (:class:`Constraint`: dynamics, no slip, friction cone,
  normal-force and torque limits);
* :class:`QPStack`: named items, ``build(QPInputs) -> TorqueQPProblem`` (inspectable, savable) separate from
  ``solve(problem) -> TorqueQPSolution`` (warm-started :class:`TorqueQP`, checks, fallback, saved failures
  that :func:`replay` re-solves);
* :func:`default_stack`: the paper's QP, configured by :class:`QPSettings` / :class:`TorqueQPWeights`;
* :mod:`~wbc_modes.control.qp.backend`: which proxsuite build solves it (the portable one by default: runs
  are bit-reproducible; ``WBC_MODES_PROXSUITE=native`` for proxsuite's own choice).

Example::

    stack = default_stack(M_b, mu=0.8, fz_min=5.0)
    problem = stack.build(QPInputs(M, h, J, Jdot_v, f_known, actuated_idx, wrench, tau_max, key=("HR", "FL")))
    solution = stack.solve(problem, fallback_tau=tau_pinv)
"""

from . import backend, constraints, layout, problem, settings, solver, stack, tasks
from .constraints import *  # noqa: F403 - the package re-exports its modules' public names
from .layout import *  # noqa: F403
from .problem import *  # noqa: F403
from .settings import *  # noqa: F403
from .solver import *  # noqa: F403
from .stack import *  # noqa: F403
from .tasks import *  # noqa: F403

__all__ = sorted({*constraints.__all__, *layout.__all__, *problem.__all__, *settings.__all__, *solver.__all__,
                  *stack.__all__, *tasks.__all__})
