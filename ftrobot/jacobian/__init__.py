"""The Jacobian and its local measures: where a design starts.

Modules, in pipeline order:

* :mod:`~ftrobot.jacobian.matrix`: 6 x n Jacobians, the paper's Eq. (6), the
  canonical optimally fault-tolerant Jacobian of Eq. (5), column orders;
* :mod:`~ftrobot.jacobian.fault_tolerance`: K of Eq. (3), the post-failure
  singular values of Eq. (2) and the bound of Eq. (4);
* :mod:`~ftrobot.jacobian.realizability`: whether each column is a revolute
  joint's, and the nearest realizable Jacobian;
* :mod:`~ftrobot.jacobian.columns`: revolute columns from three angles each,
  realizable by construction;
* :mod:`~ftrobot.jacobian.optimize`: the realizable Jacobian of largest K;
* :mod:`~ftrobot.jacobian.files`: reading Jacobians from ``.csv`` / ``.npy``.

This layer imports only :mod:`ftrobot.exceptions`, numpy and scipy.
"""

from ftrobot.jacobian.fault_tolerance import (
    FaultTolerance,
    fault_tolerance,
    fault_tolerance_measure,
    is_optimally_fault_tolerant,
    optimal_k,
    post_failure_sigmas,
)
from ftrobot.jacobian.files import load_jacobian
from ftrobot.jacobian.matrix import (
    PAPER_JACOBIAN,
    ROBOT1_ORDER,
    ROBOT2_ORDER,
    FloatArray,
    all_orders,
    as_jacobian,
    canonical_jacobian,
    format_order,
    parse_order,
    permute_columns,
)
from ftrobot.jacobian.realizability import (
    Realizability,
    check_realizable,
    project_realizable,
    realizability,
)

__all__ = [
    "PAPER_JACOBIAN",
    "ROBOT1_ORDER",
    "ROBOT2_ORDER",
    "FaultTolerance",
    "FloatArray",
    "Realizability",
    "all_orders",
    "as_jacobian",
    "canonical_jacobian",
    "check_realizable",
    "fault_tolerance",
    "fault_tolerance_measure",
    "format_order",
    "is_optimally_fault_tolerant",
    "load_jacobian",
    "optimal_k",
    "parse_order",
    "permute_columns",
    "post_failure_sigmas",
    "project_realizable",
    "realizability",
]
