"""From a Jacobian to a physical arm: joint axes, a DH table and a URDF.

Modules, in pipeline order:

* :mod:`~ftrobot.design.synthesis`: a realizable Jacobian (in any column
  order) to joint axis lines and the design-point angles;
* :mod:`~ftrobot.design.dh`: standard DH tables (Table I), their FK and Jacobian;
* :mod:`~ftrobot.design.urdf_export`: a DH table to a URDF that Pinocchio loads.

This layer imports :mod:`ftrobot.jacobian` and :mod:`ftrobot.exceptions` only.
"""

from ftrobot.design.dh import DHRow, DHTable, dh_forward_kinematics, dh_jacobian
from ftrobot.design.synthesis import Synthesis, joint_axes, synthesize
from ftrobot.design.urdf_export import dh_to_urdf, write_urdf

__all__ = [
    "DHRow",
    "DHTable",
    "Synthesis",
    "dh_forward_kinematics",
    "dh_jacobian",
    "dh_to_urdf",
    "joint_axes",
    "synthesize",
    "write_urdf",
]
