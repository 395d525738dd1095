"""A serial revolute chain as plain arrays, extracted from a Pinocchio model.

The compiled kernels of :mod:`ftrobot.kinematics.fk` work on these arrays, so they
serve any serial revolute URDF that :func:`ftrobot.arm.model.load_arm` accepts:
joint ``i`` sits at ``placement_i`` in the frame of joint ``i-1`` and turns
about its unit ``axis_i``; the tip frame sits at ``placement_{n}`` in the
frame of the last joint.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import URDFError
from ftrobot.jacobian.matrix import FloatArray


class ChainArrays(NamedTuple):
    """The arrays of :class:`Chain`, in one value the kernels take."""

    rot: np.ndarray
    trans: np.ndarray
    axes: np.ndarray
    kinds: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    wraps: np.ndarray


_AXES = {
    "JointModelRX": (1.0, 0.0, 0.0),
    "JointModelRY": (0.0, 1.0, 0.0),
    "JointModelRZ": (0.0, 0.0, 1.0),
}


@dataclass(frozen=True)
class Chain:
    """Arrays describing a serial revolute chain.

    Attributes:
        rotations: ``(n+1) x 3 x 3`` rotation of each joint placement, then the tip's.
        translations: ``(n+1) x 3`` translation of each placement [m], then the tip's.
        axes: ``n x 3`` unit joint axes in their joint frames.
        lower: Lower joint limits [rad].
        upper: Upper joint limits [rad].
        kinds: Axis kind per joint: 0, 1, 2 for the x, y, z axis, 3 for another axis.
        wraps: 1 for joints whose range spans a full turn (angles wrap), else 0.
        length_scale: A characteristic length of the arm [m], to weigh position
            errors against orientation errors (sum of placement lengths / 2).
    """

    rotations: FloatArray
    translations: FloatArray
    axes: FloatArray
    lower: FloatArray
    upper: FloatArray
    kinds: np.ndarray
    wraps: np.ndarray
    length_scale: float

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.axes.shape[0])

    def truncated(self, k: int) -> Chain:
        """The first ``k`` joints, with the origin of joint ``k + 1`` as the tip.

        That origin lies on joint ``k + 1``'s axis, so it does not move with
        joints ``k + 1 .. n``: the wrist test of
        :func:`ftrobot.workspace.classify.wrist_unreachable` bounds its reach.
        """
        if not 1 <= k < self.n:
            raise URDFError(f"a truncated chain keeps 1 .. {self.n - 1} joints, not {k}")
        return replace(
            self,
            rotations=np.ascontiguousarray(self.rotations[: k + 1]),
            translations=np.ascontiguousarray(self.translations[: k + 1]),
            axes=np.ascontiguousarray(self.axes[:k]),
            lower=self.lower[:k].copy(),
            upper=self.upper[:k].copy(),
            kinds=self.kinds[:k].copy(),
            wraps=self.wraps[:k].copy(),
        )

    @property
    def arrays(self) -> ChainArrays:
        """The arrays as the kernels take them (:class:`ChainArrays`)."""
        return ChainArrays(
            self.rotations,
            self.translations,
            self.axes,
            self.kinds,
            self.lower,
            self.upper,
            self.wraps,
        )


def chain_from_arm(arm: ArmModel) -> Chain:
    """Extract the chain arrays from an :class:`~ftrobot.arm.model.ArmModel`.

    Raises:
        URDFError: The model is not a serial chain of revolute joints.
    """
    model = arm.model
    n = arm.n
    rotations = np.empty((n + 1, 3, 3))
    translations = np.empty((n + 1, 3))
    axes = np.empty((n, 3))
    kinds = np.full(n, 3, dtype=np.int64)
    for i in range(1, n + 1):
        if int(model.parents[i]) != i - 1:
            raise URDFError(f"{arm.name}: joint {model.names[i]!r} does not follow joint {i - 1}")
        joint = model.joints[i]
        kind = joint.shortname()
        if kind in _AXES:
            axes[i - 1] = _AXES[kind]
            kinds[i - 1] = list(_AXES).index(kind)
        elif kind == "JointModelRevoluteUnaligned":
            axis = np.array(joint.extract().axis, dtype=float)
            axes[i - 1] = axis / np.linalg.norm(axis)
        else:
            raise URDFError(f"{arm.name}: joint {model.names[i]!r} is {kind}, not revolute")
        placement = model.jointPlacements[i]
        rotations[i - 1] = placement.rotation
        translations[i - 1] = placement.translation
    frame = model.frames[arm.tip_id]
    if int(frame.parentJoint) != n:
        raise URDFError(f"{arm.name}: tip frame {arm.tip!r} is not on the last joint")
    rotations[n] = frame.placement.rotation
    translations[n] = frame.placement.translation
    return Chain(
        rotations=np.ascontiguousarray(rotations),
        translations=np.ascontiguousarray(translations),
        axes=np.ascontiguousarray(axes),
        lower=arm.lower.copy(),
        upper=arm.upper.copy(),
        kinds=kinds,
        wraps=arm.wraps.astype(np.int64),
        length_scale=arm.length_scale,
    )
