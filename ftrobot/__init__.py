"""ftrobot: design redundant arms that survive a locked joint, and measure them.

Built on Pinocchio. The sub-packages follow the pipeline (``docs/architecture.md``):

* :mod:`ftrobot.jacobian`: K (Eq. 3), its bound (Eq. 4), Eq. (5)-(6), realizability,
  the K-optimal realizable Jacobian;
* :mod:`ftrobot.design`: synthesis, DH tables (Table I), URDF export;
* :mod:`ftrobot.arm`: the Pinocchio model, the bundled robots, the reference IK,
  the arm after a locked-joint failure;
* :mod:`ftrobot.kinematics`: the compiled FK, K and IK kernels, self-motion tracing;
* :mod:`ftrobot.workspace`: R_max and the Monte Carlo volumes (Tables II, III, Fig. 2),
  post-failure workspaces;
* :mod:`ftrobot.studies`, :mod:`ftrobot.sweep`: comparisons, the tool-offset study,
  the 5040 designs on Dask (Fig. 3);
* :mod:`ftrobot.plots`, :mod:`ftrobot.viewer`: figures and the meshcat viewer.

This module is the flat public API (:data:`__all__`).
"""

from __future__ import annotations

from ftrobot._version import __version__
from ftrobot.arm.ik import IKOptions, IKResult, solve_ik
from ftrobot.arm.model import ArmModel, JointLock, load_arm
from ftrobot.arm.pa10 import load_pa10, pa10_dh
from ftrobot.arm.robots import bundled_names, load_robot
from ftrobot.design.dh import DHRow, DHTable, dh_forward_kinematics, dh_jacobian
from ftrobot.design.synthesis import Synthesis, joint_axes, synthesize
from ftrobot.design.urdf_export import dh_to_urdf, write_urdf
from ftrobot.exceptions import (
    FileFormatError,
    FrameNotFoundError,
    FtrobotError,
    InfeasiblePathError,
    InvalidDHError,
    InvalidJacobianError,
    InvalidOptionError,
    InvalidOrderError,
    NotRealizableError,
    OptionValueError,
    OutputPathError,
    SchedulerError,
    StoreError,
    UnknownRobotError,
    UnreachableWaypointError,
    URDFError,
    ViewerError,
)
from ftrobot.failure.grid import FailureAnalysis, FailureOptions, failure_analysis
from ftrobot.failure.pairs import PairOptions, TwoFailureAnalysis, two_failure_analysis
from ftrobot.jacobian.fault_tolerance import (
    FaultTolerance,
    fault_tolerance,
    fault_tolerance_measure,
    is_optimally_fault_tolerant,
    optimal_k,
    post_failure_sigmas,
    stacked_fault_tolerance,
)
from ftrobot.jacobian.files import load_jacobian
from ftrobot.jacobian.matrix import (
    PAPER_JACOBIAN,
    ROBOT1_ORDER,
    ROBOT2_ORDER,
    all_orders,
    as_jacobian,
    canonical_jacobian,
    format_order,
    parse_order,
    permute_columns,
)
from ftrobot.jacobian.optimize import JacobianOptimization, optimize_jacobian
from ftrobot.jacobian.realizability import (
    Realizability,
    check_realizable,
    project_realizable,
    realizability,
)
from ftrobot.kinematics.engine import BatchEngine, BatchIKResult
from ftrobot.kinematics.self_motion import SelfMotionLoop, maximize_k, trace_self_motion
from ftrobot.planning.path import TaskPath, read_path_csv, resample
from ftrobot.planning.plan import Plan, PlanOptions, PlanResult, plan_path
from ftrobot.studies.compare import Comparison, compare
from ftrobot.studies.tool_offset import ToolOffsetStudy, tool_offset_study
from ftrobot.sweep.run import SweepParams, run_sweep
from ftrobot.viewer import ArmViewer
from ftrobot.workspace.analysis import Analysis, analyze
from ftrobot.workspace.estimate import VolumeEstimate
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.reach import ReachResult, max_reach

__all__ = [
    "PAPER_JACOBIAN",
    "ROBOT1_ORDER",
    "ROBOT2_ORDER",
    "Analysis",
    "ArmModel",
    "ArmViewer",
    "BatchEngine",
    "BatchIKResult",
    "Comparison",
    "DHRow",
    "DHTable",
    "FailureAnalysis",
    "FailureOptions",
    "FaultTolerance",
    "FileFormatError",
    "FrameNotFoundError",
    "FtrobotError",
    "IKOptions",
    "IKResult",
    "InfeasiblePathError",
    "InvalidDHError",
    "InvalidJacobianError",
    "InvalidOptionError",
    "InvalidOrderError",
    "JacobianOptimization",
    "JointLock",
    "NotRealizableError",
    "OptionValueError",
    "OutputPathError",
    "PairOptions",
    "Plan",
    "PlanOptions",
    "PlanResult",
    "ReachResult",
    "Realizability",
    "SchedulerError",
    "SelfMotionLoop",
    "StoreError",
    "SweepParams",
    "Synthesis",
    "TaskPath",
    "ToolOffsetStudy",
    "TwoFailureAnalysis",
    "URDFError",
    "UnknownRobotError",
    "UnreachableWaypointError",
    "ViewerError",
    "VolumeEstimate",
    "VolumeOptions",
    "__version__",
    "all_orders",
    "analyze",
    "as_jacobian",
    "bundled_names",
    "canonical_jacobian",
    "check_realizable",
    "compare",
    "dh_forward_kinematics",
    "dh_jacobian",
    "dh_to_urdf",
    "failure_analysis",
    "fault_tolerance",
    "fault_tolerance_measure",
    "format_order",
    "is_optimally_fault_tolerant",
    "joint_axes",
    "load_arm",
    "load_jacobian",
    "load_pa10",
    "load_robot",
    "max_reach",
    "maximize_k",
    "optimal_k",
    "optimize_jacobian",
    "pa10_dh",
    "parse_order",
    "permute_columns",
    "plan_path",
    "post_failure_sigmas",
    "project_realizable",
    "read_path_csv",
    "realizability",
    "resample",
    "run_sweep",
    "solve_ik",
    "stacked_fault_tolerance",
    "synthesize",
    "tool_offset_study",
    "trace_self_motion",
    "two_failure_analysis",
    "write_urdf",
]
