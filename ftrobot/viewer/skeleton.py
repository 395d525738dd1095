"""The kinematic skeleton of an arm: what the viewer draws when its meshes cannot be found.

Each link is a cylinder from one joint's origin to the next (the first from
the base frame's origin, the last to the tool point), each joint a disc on
its axis at its origin, the tool a small sphere. The sizes follow the arm's
length (:func:`~ftrobot.arm.scale.characteristic_length`), so any URDF, with
meshes or without, still shows the arm: its joint axes, its offsets and its
pose.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ftrobot.arm.model import ArmModel
from ftrobot.arm.scale import characteristic_length
from ftrobot.jacobian.matrix import FloatArray

#: Colours (RGBA) of the links, the joint discs and the tool.
LINK_RGBA = (0.30, 0.50, 0.80, 1.0)
JOINT_RGBA = (0.95, 0.55, 0.15, 1.0)
TOOL_RGBA = (0.15, 0.70, 0.30, 1.0)


def z_to(direction: FloatArray) -> FloatArray:
    """A rotation taking the z axis onto ``direction`` (a non-zero vector)."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    return np.asarray(pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), d).matrix())


def joint_axis(model: pin.Model, joint: int) -> FloatArray:
    """The unit axis of revolute ``joint`` in its own frame."""
    data = model.createData()
    jac = pin.computeJointJacobian(model, data, pin.neutral(model), joint)
    return np.asarray(jac[3:, model.joints[joint].idx_v], dtype=float)


def _object(
    name: str, joint: int, rotation: FloatArray, center: FloatArray, shape: object, rgba: tuple
) -> pin.GeometryObject:
    import coal

    del coal  # the shapes' module, imported with pinocchio
    obj = pin.GeometryObject(name, joint, pin.SE3(rotation, np.asarray(center, dtype=float)), shape)
    obj.meshColor = np.array(rgba)
    obj.overrideMaterial = True
    return obj


def skeleton_geometry(arm: ArmModel) -> pin.GeometryModel:
    """Cylinders for the links, discs for the joints, a sphere for the tool of ``arm``'s chain."""
    import coal

    model = arm.model
    length = characteristic_length(arm)
    link_r, disc_r, disc_h = 0.025 * length, 0.06 * length, 0.04 * length
    geom = pin.GeometryModel()
    ends = [(j, model.jointPlacements[j].translation) for j in range(1, model.njoints)]
    tip = model.frames[arm.tip_id]
    ends.append((model.njoints, tip.placement.translation))
    for k, (j, end) in enumerate(ends):
        parent = int(model.parents[j]) if j < model.njoints else int(tip.parentJoint)
        span = np.asarray(end, dtype=float)
        size = float(np.linalg.norm(span))
        if size > 1e-9:
            geom.addGeometryObject(
                _object(
                    f"skeleton_link_{k}",
                    parent,
                    z_to(span),
                    span / 2,
                    coal.Cylinder(link_r, size),
                    LINK_RGBA,
                )
            )
    for j in range(1, model.njoints):
        geom.addGeometryObject(
            _object(
                f"skeleton_joint_{j}",
                j,
                z_to(joint_axis(model, j)),
                np.zeros(3),
                coal.Cylinder(disc_r, disc_h),
                JOINT_RGBA,
            )
        )
    geom.addGeometryObject(
        _object(
            "skeleton_tool",
            int(tip.parentJoint),
            np.eye(3),
            tip.placement.translation,
            coal.Sphere(1.2 * link_r),
            TOOL_RGBA,
        )
    )
    return geom
