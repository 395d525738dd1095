"""ftrobot: design redundant arms that survive a locked joint, and measure them.

Built on Pinocchio. The pipeline reads like the package: Jacobian
(:mod:`~ftrobot.jacobian.matrix`) -> local measures (:mod:`~ftrobot.jacobian.fault_tolerance`)
-> synthesis (:mod:`~ftrobot.design.synthesis`) -> DH table (:mod:`~ftrobot.design.dh`)
-> URDF (:mod:`~ftrobot.design.urdf_export`) -> Pinocchio model (:mod:`~ftrobot.arm.model`).
"""

from __future__ import annotations

from ftrobot._version import __version__
from ftrobot.arm.ik import IKOptions, IKResult, solve_ik
from ftrobot.arm.model import ArmModel, load_arm
from ftrobot.arm.pa10 import load_pa10, pa10_dh
from ftrobot.arm.robots import bundled_names, load_robot
from ftrobot.design.dh import DHRow, DHTable, dh_forward_kinematics, dh_jacobian
from ftrobot.design.synthesis import Synthesis, joint_axes, synthesize
from ftrobot.design.urdf_export import dh_to_urdf, write_urdf
from ftrobot.exceptions import (
    FileFormatError,
    FrameNotFoundError,
    FtrobotError,
    InvalidDHError,
    InvalidJacobianError,
    InvalidOptionError,
    InvalidOrderError,
    NotRealizableError,
    SchedulerError,
    StoreError,
    UnknownRobotError,
    URDFError,
    ViewerError,
)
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
from ftrobot.kinematics.engine import BatchEngine, BatchIKResult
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
    "FaultTolerance",
    "FileFormatError",
    "FrameNotFoundError",
    "FtrobotError",
    "IKOptions",
    "IKResult",
    "InvalidDHError",
    "InvalidJacobianError",
    "InvalidOptionError",
    "InvalidOrderError",
    "NotRealizableError",
    "ReachResult",
    "Realizability",
    "SchedulerError",
    "StoreError",
    "SweepParams",
    "Synthesis",
    "ToolOffsetStudy",
    "URDFError",
    "UnknownRobotError",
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
    "optimal_k",
    "pa10_dh",
    "parse_order",
    "permute_columns",
    "post_failure_sigmas",
    "project_realizable",
    "realizability",
    "run_sweep",
    "solve_ik",
    "synthesize",
    "tool_offset_study",
    "write_urdf",
]
