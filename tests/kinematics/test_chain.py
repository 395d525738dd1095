"""The chain arrays read from a Pinocchio model, and the truncated chain of the wrist test."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ftrobot import URDFError, load_arm, load_robot
from ftrobot.kinematics.chain import ChainArrays, chain_from_arm
from ftrobot.kinematics.engine import BatchEngine

MIXED_AXES = Path(__file__).with_name("mixed_axes.urdf")


def test_arrays_of_the_mixed_axes_arm() -> None:
    arm = load_arm(MIXED_AXES)
    chain = chain_from_arm(arm)
    np.testing.assert_array_equal(chain.kinds, [0, 1, 2, 3, 3, 3, 0])
    np.testing.assert_allclose(np.linalg.norm(chain.axes, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(chain.axes[4], [0.0, -1.0, 0.0])
    np.testing.assert_array_equal(chain.wraps, arm.wraps.astype(np.int64))
    np.testing.assert_array_equal(chain.lower, arm.lower)
    arrays = chain.arrays
    assert isinstance(arrays, ChainArrays)
    assert arrays.rot is chain.rotations and arrays.trans is chain.translations
    assert chain.rotations.shape == (8, 3, 3) and chain.translations.shape == (8, 3)


@pytest.mark.parametrize("name", ["robot1", "panda", "mixed_axes"])
def test_truncated_chain_ends_at_the_next_joint_origin(name: str) -> None:
    """The tip of ``truncated(k)`` is joint k + 1's frame before it turns (Pinocchio's ``oMi``)."""
    arm = load_arm(MIXED_AXES) if name == "mixed_axes" else load_robot(name)
    engine = BatchEngine(arm)
    qs = arm.random_configurations(20, np.random.default_rng(1))
    for k in range(1, arm.n):
        sub = engine.truncated(k)
        assert sub.n == k and sub.chain.n == k
        rots, pos, jac = sub.fk_jacobian(qs[:, :k])
        assert jac.shape == (20, 6, k)
        for i, q in enumerate(qs):
            q_rest_zero = q.copy()
            q_rest_zero[k:] = 0.0
            pin.forwardKinematics(arm.model, arm.data, q_rest_zero)
            frame = arm.data.oMi[k + 1]
            np.testing.assert_allclose(pos[i], frame.translation, atol=1e-12)
            np.testing.assert_allclose(rots[i], frame.rotation, atol=1e-12)
            pin.forwardKinematics(arm.model, arm.data, q)  # the origin ignores joints k + 1 ..
            np.testing.assert_allclose(pos[i], arm.data.oMi[k + 1].translation, atol=1e-12)


def test_truncated_keeps_one_to_n_minus_one_joints() -> None:
    chain = chain_from_arm(load_robot("robot1"))
    for k in (0, 7, -1):
        with pytest.raises(URDFError, match=r"1 \.\. 6"):
            chain.truncated(k)
    assert chain.truncated(6).lower.shape == (6,)
