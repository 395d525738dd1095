"""The reference Pinocchio IK."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ftrobot import InvalidOptionError
from ftrobot.arm.ik import IKOptions, solve_ik
from ftrobot.kinematics.engine import BatchEngine


def test_reference_ik_reaches_fk_targets(robot1) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(10)
    ok = 0
    for q in robot1.random_configurations(20, rng):
        target = robot1.forward_kinematics(q)
        res = solve_ik(robot1, target, restarts=3, rng=rng)
        if res.success:
            ok += 1
            reached = robot1.forward_kinematics(res.q)
            assert np.linalg.norm(reached.translation - target.translation) < 1e-4
            assert np.linalg.norm(pin.log3(target.rotation @ reached.rotation.T)) < 1e-5
    assert ok >= 18


def test_reference_and_batched_ik_agree(robot1) -> None:  # type: ignore[no-untyped-def]
    """Same algorithm: from the same start both reach the same configuration."""
    engine = BatchEngine(robot1)
    rng = np.random.default_rng(11)
    qs = robot1.random_configurations(20, rng)
    rots, pos, _ = engine.fk_jacobian(qs)
    batch = engine.ik(pos, rots, mode="pose")
    for i in range(20):
        ref = solve_ik(robot1, np.vstack([np.c_[rots[i], pos[i]], [0, 0, 0, 1]]))
        assert ref.success == bool(batch.success[i])
        if ref.success:
            np.testing.assert_allclose(ref.q, batch.q[i], atol=1e-6)


def test_position_ik_and_failure_is_a_result(robot1) -> None:  # type: ignore[no-untyped-def]
    res = solve_ik(robot1, np.array([3.0, 1.0, 2.0]), mode="position")
    assert res.success and res.orientation_error == 0.0
    far = solve_ik(robot1, np.array([30.0, 0.0, 0.0]), mode="position")
    assert not far.success and far.reason in ("stagnated", "max_iterations")


def test_bad_options(robot1) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InvalidOptionError):
        IKOptions(max_iter=0)
    with pytest.raises(InvalidOptionError):
        IKOptions(tol_pos=-1)
    with pytest.raises(InvalidOptionError):
        solve_ik(robot1, np.zeros(3), mode="pose")
    with pytest.raises(InvalidOptionError):
        solve_ik(robot1, np.zeros(3), mode="orientation")  # type: ignore[arg-type]
