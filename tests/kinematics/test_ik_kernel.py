"""The compiled damped-least-squares IK: its pieces against numpy, its solves against Pinocchio."""

from __future__ import annotations

from pathlib import Path

import numba as nb
import numpy as np
import pinocchio as pin
import pytest

from ftrobot import load_arm, load_robot
from ftrobot.arm.ik import IKOptions, IKParams, solve_ik
from ftrobot.arm.model import ArmModel
from ftrobot.kinematics.chain import chain_from_arm
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.fk import fk_jac
from ftrobot.kinematics.ik_kernel import (
    CONVERGED,
    MAX_ITERATIONS,
    POSE,
    STAGNATED,
    TRACK_FROM_START,
    TRACK_ON,
    IKTarget,
    PathWatch,
    _damped_solve,
    _gain_ratio,
    _joint_step,
    ik_solve,
    new_ik_buffers,
    project_limits,
)
from ftrobot.kinematics.k_kernel import TaskRows, new_track_buffers, track_start

from conftest import random_rotation


def load_test_arm(name: str) -> ArmModel:
    """A bundled robot, or the mixed-axes test arm of ``test_fk.py``."""
    return (
        load_arm(Path(__file__).with_name("mixed_axes.urdf"))
        if name == "mixed_axes"
        else load_robot(name)
    )


@pytest.fixture(scope="module", params=["robot1", "panda", "xarm7", "mixed_axes"])
def engine(request) -> BatchEngine:  # type: ignore[no-untyped-def]
    return BatchEngine(load_test_arm(request.param))


@pytest.mark.parametrize("name", ["panda", "mixed_axes"])
def test_project_limits_matches_clip_to_limits(name: str) -> None:
    """Wrapping full-turn joints, clamping the others, leaving values within the limits."""
    arm = load_test_arm(name)
    chain = chain_from_arm(arm).arrays
    rng = np.random.default_rng(1)
    qs = np.concatenate(
        [rng.uniform(-20, 20, size=(300, arm.n)), arm.random_configurations(50, rng)]
    )
    for q in qs:
        out = q.copy()
        project_limits(out, chain)
        np.testing.assert_array_equal(out, arm.clip_to_limits(q))
        assert arm.within_limits(out)
    inside = arm.random_configurations(50, rng)
    for q in inside:
        out = q.copy()
        project_limits(out, chain)
        np.testing.assert_array_equal(out, q)


def test_params_keep_integers_and_scale_the_position_tolerance() -> None:
    options = IKOptions(max_iter=40, tol_pos=2e-6, stall_iters=7)
    params = options.params(1.5)
    assert isinstance(params, IKParams)
    assert type(params.max_iter) is int and type(params.stall_iters) is int
    assert params == IKParams(40, 2e-6 * 1.5, 1e-6, 0.5, 1e-2, 1e-10, 7, 1e-3, 1.5, 0)
    assert IKOptions(adaptive=True).params(1.0).adaptive == 1
    assert all(type(v) is float for v in params[1:6] + params[7:9])
    assert type(params.adaptive) is int


@nb.njit(cache=False)
def _damped_step(jac, m, inv_len, lam, e, y, dq):  # type: ignore[no-untyped-def]
    ok = _damped_solve(jac, m, inv_len, lam, e, y)
    return ok, _joint_step(jac, m, inv_len, y, dq)


@pytest.mark.parametrize("m", [3, 6])
def test_damped_step_matches_numpy(m: int) -> None:
    """``dq = J_w^T (J_w J_w^T + lam I)^-1 e`` and ``max |dq|``, J_w's position rows over L."""
    arm = load_robot("robot1")
    rng = np.random.default_rng(2)
    length = 2.5
    weights = np.array([1 / length] * 3 + [1.0] * 3)[:m]
    for q in arm.random_configurations(50, rng):
        jac = arm.jacobian(q)
        e = rng.normal(size=6)
        lam = 10.0 ** rng.uniform(-10, 0)
        y, dq = np.empty(6), np.empty(7)
        ok, big = _damped_step(jac, m, 1 / length, lam, e, y, dq)
        jw = jac[:m] * weights[:, None]
        ref_y = np.linalg.solve(jw @ jw.T + lam * np.eye(m), e[:m])
        ref = jw.T @ ref_y
        assert ok
        np.testing.assert_allclose(y[:m], ref_y, rtol=1e-8, atol=1e-10 * np.abs(ref_y).max())
        np.testing.assert_allclose(dq, ref, rtol=1e-8, atol=1e-10 * np.abs(ref).max())
        assert big == pytest.approx(np.abs(ref).max(), rel=1e-8)


@pytest.mark.parametrize("m", [3, 6])
def test_damped_solve_refuses_a_singular_system(m: int) -> None:
    """No damping and a rank-deficient Jacobian: not positive definite, ``y`` left as it was."""
    jac = np.zeros((6, 7))
    jac[0, 0] = jac[3, 1] = 1.0  # every other row is zero
    y = np.full(6, 7.0)
    assert not _damped_solve(jac, m, 1.0, 0.0, np.ones(6), y)
    assert np.all(y == 7.0)
    # damped, the same system is solvable: (J J^T + lam I) y = e row by row
    assert _damped_solve(jac, m, 1.0, 1e-12, np.ones(6), y)
    expected = np.array([1 / (1 + 1e-12)] + [1e12] * 5)[:m]
    expected[3 if m == 6 else 0] = 1 / (1 + 1e-12)
    np.testing.assert_allclose(y[:m], expected, rtol=1e-9)


def test_gain_ratio_of_a_linear_model_is_one() -> None:
    """For a linear error the actual decrease is the predicted one: rho = 1, cut or not."""
    rng = np.random.default_rng(5)
    for m in (3, 6):
        jw = rng.normal(size=(m, 7))
        e = rng.normal(size=6)
        lam = 0.3
        y = np.zeros(6)
        y[:m] = np.linalg.solve(jw @ jw.T + lam * np.eye(m), e[:m])
        for scale in (1.0, 0.4):
            e_new = e[:m] - scale * jw @ (jw.T @ y[:m])
            err2, err2_new = float(e[:m] @ e[:m]), float(e_new @ e_new)
            assert _gain_ratio(e, y, m, scale, lam, err2, err2_new) == pytest.approx(1.0, rel=1e-9)
            # half the predicted decrease: rho = 1/2
            half = err2 - 0.5 * (err2 - err2_new)
            assert _gain_ratio(e, y, m, scale, lam, err2, half) == pytest.approx(0.5, rel=1e-9)


@pytest.mark.parametrize("adaptive", [False, True])
@pytest.mark.parametrize("mode", ["position", "pose"])
def test_first_steps_match_the_reference_solver(mode: str, adaptive: bool) -> None:
    """One, two and three steps from the design point: the same q as the Pinocchio solver.

    Both step rules (:attr:`IKOptions.adaptive`).
    """
    arm = load_robot("robot1")
    engine = BatchEngine(arm)
    rng = np.random.default_rng(3)
    qs = arm.random_configurations(40, rng)
    rots, pos, _ = engine.fk_jacobian(qs)
    for steps in (1, 2, 3):
        options = IKOptions(max_iter=steps, adaptive=adaptive)
        engine.options = options
        res = engine.ik(pos, rots, mode=mode)  # type: ignore[arg-type]
        for i in range(40):
            target = pos[i] if mode == "position" else pin.SE3(rots[i], pos[i])
            ref = solve_ik(
                arm, target, mode=mode, options=options, length_scale=engine.length_scale
            )  # type: ignore[arg-type]
            assert res.iterations[i] == ref.iterations
            np.testing.assert_allclose(res.q[i], ref.q, atol=1e-9)


@pytest.mark.parametrize("mode", ["position", "pose"])
def test_ik_successes_are_genuine(engine: BatchEngine, mode: str) -> None:
    """Targets made by FK: most solves converge, and every success is verified with Pinocchio."""
    arm = engine.arm
    qs = arm.random_configurations(300, np.random.default_rng(3))
    rots, pos, _ = engine.fk_jacobian(qs)
    if arm.wraps.all():  # the paper's arms: full-turn joints, start from the design point
        res = engine.ik(pos, rots, mode=mode)  # type: ignore[arg-type]
        assert res.success.mean() > 0.6
    else:  # joint limits: start near the target (0.3 rad noise)
        starts = arm.clip_to_limits(qs + np.random.default_rng(4).normal(0, 0.3, qs.shape))
        res = engine.ik(pos, rots, q0=starts, mode=mode)  # type: ignore[arg-type]
        assert res.success.mean() > 0.9
    tol_p = engine.options.tol_pos * engine.length_scale
    for i in np.flatnonzero(res.success):
        m = arm.forward_kinematics(res.q[i])
        assert np.linalg.norm(m.translation - pos[i]) <= tol_p * (1 + 1e-6)
        assert res.position_error[i] <= tol_p
        if mode == "pose":
            assert np.linalg.norm(pin.log3(rots[i] @ m.rotation.T)) <= engine.options.tol_rot * 1.01
        assert arm.within_limits(res.q[i])


@pytest.mark.parametrize("mode", ["position", "pose"])
def test_adaptive_rule_solutions_are_verified_by_pinocchio(mode: str) -> None:
    """The adaptive step rule on reachable targets of Robot 1 from the design point."""
    arm = load_robot("robot1")
    engine = BatchEngine(arm, IKOptions(adaptive=True))
    qs = arm.random_configurations(300, np.random.default_rng(8))
    rots, pos, _ = engine.fk_jacobian(qs)
    res = engine.ik(pos, rots, mode=mode)  # type: ignore[arg-type]
    assert res.success.mean() > 0.6
    tol_p = engine.options.tol_pos * engine.length_scale
    for i in np.flatnonzero(res.success):
        m = arm.forward_kinematics(res.q[i])
        assert np.linalg.norm(m.translation - pos[i]) <= tol_p * (1 + 1e-6)
        if mode == "pose":
            assert np.linalg.norm(pin.log3(rots[i] @ m.rotation.T)) <= engine.options.tol_rot * 1.01
        assert arm.within_limits(res.q[i])


@pytest.mark.parametrize("name", ["panda", "mixed_axes"])
def test_ik_never_leaves_joint_limits(name: str) -> None:
    engine = BatchEngine(load_test_arm(name))
    rng = np.random.default_rng(4)
    targets = rng.uniform(-1.5, 1.5, size=(400, 3))  # many unreachable
    rots = np.stack([random_rotation(rng) for _ in range(400)])
    for mode in ("position", "pose"):
        res = engine.ik(targets, rots, mode=mode)  # type: ignore[arg-type]
        assert np.all(res.q >= engine.arm.lower - 1e-12)
        assert np.all(res.q <= engine.arm.upper + 1e-12)


def test_statuses() -> None:
    """At the target: converged in 0 steps; out of reach: stagnated; one step: max iterations."""
    arm = load_robot("robot1")
    engine = BatchEngine(arm)
    _, pos, _ = engine.fk_jacobian(arm.design_q[None, :])
    far = np.array([[40.0, 0.0, 0.0]])
    res = engine.ik(np.vstack([pos, far]), mode="position")
    assert list(res.status) == [CONVERGED, STAGNATED]
    assert res.iterations[0] == 0 and res.reason(0) == "converged"
    assert res.reason(1) == "stagnated" and not res.success[1]
    engine.options = IKOptions(max_iter=1)
    one = engine.ik(pos + 0.5, mode="position")
    assert one.status[0] == MAX_ITERATIONS and one.reason(0) == "max_iterations"


def _watched_solve(arm: ArmModel, target: IKTarget, mode: int, tb) -> tuple:  # type: ignore[no-untyped-def]
    chain = chain_from_arm(arm)
    q = arm.design_q.copy()
    watch = PathWatch(mode, TaskRows(0, 6), tb)
    params = IKOptions().params(chain.length_scale)
    out = ik_solve(q, target, chain.arrays, params, new_ik_buffers(arm.n), watch)
    return tuple(out), q


def test_watch_from_start_equals_watch_on() -> None:
    """Taking the start's K and signs from :func:`track_start` changes nothing."""
    arm = load_robot("robot1")
    chain = chain_from_arm(arm).arrays
    rng = np.random.default_rng(5)
    rots, pos, _ = BatchEngine(arm).fk_jacobian(arm.random_configurations(30, rng))
    start = new_track_buffers(7)
    r, p, jac = np.empty((3, 3)), np.empty(3), np.empty((6, 7))
    fk_jac(arm.design_q.copy(), chain, r, p, jac)
    track_start(jac, TaskRows(0, 6), start)
    watched = 0
    for i in range(30):
        target = IKTarget(pos[i], rots[i], POSE)
        on, q_on = _watched_solve(arm, target, TRACK_ON, new_track_buffers(7))
        from_start, q_from = _watched_solve(arm, target, TRACK_FROM_START, start)
        assert on == from_start
        np.testing.assert_array_equal(q_on, q_from)
        watched += on[5] >= 0
    assert watched == 30  # a square post-failure Jacobian: the signs were watched
