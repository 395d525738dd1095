"""Monte Carlo volumes against an arm whose workspace is known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ftrobot import DHTable, dh_to_urdf, load_arm
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace import classify as vk
from ftrobot.workspace.reach import max_reach
from ftrobot.workspace.volumes import (
    SampleResults,
    Thresholds,
    VolumeEstimate,
    VolumeOptions,
    estimate_volumes,
    run_volumes,
)

D1, D3, D5 = 0.317, 0.45, 0.48


@pytest.fixture(scope="module")
def spherical_arm(tmp_path_factory):  # type: ignore[no-untyped-def]
    """Spherical shoulder, elbow, spherical wrist, tool at the wrist centre, no limits.

    Its wrist centre reaches exactly the shell D5 - D3 <= |p - s| <= D3 + D5 about
    the shoulder s = (0, 0, D1) with every orientation, so
    V_r = 4/3 pi ((D3 + D5)^3 - (D5 - D3)^3), V_6d = pi^2 V_r and R_max = D1 + D3 + D5.
    """
    deg = math.radians
    table = DHTable.from_array(
        [
            [deg(-90), 0, D1, 0.1],
            [deg(90), 0, 0, 0.4],
            [deg(-90), 0, D3, 0.2],
            [deg(90), 0, 0, 1.2],
            [deg(-90), 0, D5, 0.3],
            [deg(90), 0, 0, 0.9],
            [0, 0, 0, 0.2],
        ]
    )
    path = tmp_path_factory.mktemp("arm") / "spherical.urdf"
    path.write_text(dh_to_urdf(table, "spherical"))
    return load_arm(path)


def test_r_max_is_exact(spherical_arm) -> None:  # type: ignore[no-untyped-def]
    reach = max_reach(BatchEngine(spherical_arm), samples=20_000, seed=1)
    assert reach.r_max == pytest.approx(D1 + D3 + D5, abs=1e-6)
    assert reach.gain >= 0


def test_volumes_match_closed_form(spherical_arm) -> None:  # type: ignore[no-untyped-def]
    r_max = D1 + D3 + D5
    options = VolumeOptions(samples=12_000, seed=3, restarts=3, k_min=(0.0,))
    engine = BatchEngine(spherical_arm)
    results = run_volumes(engine, r_max, options)
    report = estimate_volumes(results, r_max, options, Thresholds.resolve(options, 0.0))
    v_r = 4 / 3 * math.pi * ((D3 + D5) ** 3 - (D5 - D3) ** 3)
    for name, truth in (("V_r", v_r), ("V_6d", v_r * math.pi**2)):
        est = report.measures[name]
        # 4 binomial standard errors of the true fraction
        p = truth / est.v_max
        se = math.sqrt(p * (1 - p) / est.samples) * est.v_max
        assert abs(est.value - truth) < 4 * se, (name, est.value, truth, se)


def test_estimate_arithmetic() -> None:
    est = VolumeEstimate("V", count=250, samples=1000, v_max=8.0, unit="m^3", percent_scale=133.1)
    assert est.value == pytest.approx(2.0)
    assert est.stderr == pytest.approx(math.sqrt(0.25 * 0.75 / 1000) * 8.0)
    assert est.percent == pytest.approx(0.25 * 133.1)
    lo, hi = est.interval()
    assert lo < 0.25 < hi and hi - lo == pytest.approx(
        2 * 1.96 * math.sqrt(0.25 * 0.75 / 1000), rel=0.05
    )
    zero = VolumeEstimate("V", count=0, samples=1000, v_max=1.0, unit="m^3", percent_scale=100)
    assert zero.interval()[0] == 0.0 and 0 < zero.interval()[1] < 0.004


def test_results_do_not_depend_on_chunks_or_threads(robot1) -> None:  # type: ignore[no-untyped-def]
    import numba

    engine = BatchEngine(robot1)
    base = VolumeOptions(samples=1500, seed=9, chunk=1500, track_path=True)
    a = run_volumes(engine, 9.4, base)
    previous = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        b = run_volumes(
            engine, 9.4, VolumeOptions(samples=1500, seed=9, chunk=311, track_path=True)
        )
    finally:
        numba.set_num_threads(previous)
    for field in ("flags", "k_design", "k_any", "kmin_path", "crossed", "iterations"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert isinstance(a, SampleResults) and len(a) == 1500


def test_readings_are_ordered(robot1) -> None:  # type: ignore[no-untyped-def]
    """Restarts only add samples; the path reading only removes them."""
    engine = BatchEngine(robot1)
    options = VolumeOptions(samples=3000, seed=2, track_path=True)
    report = estimate_volumes(
        run_volumes(engine, 9.4, options), 9.4, options, Thresholds.resolve(options, 0.5)
    )
    r = report.readings
    for name in r["endpoint"]:
        assert r["restarts"][name].count >= r["endpoint"][name].count
        assert r["path"][name].count <= r["endpoint"][name].count
    assert report.measures["V_FT(K>0.2)"].count <= report.measures["V_FT(K>0)"].count
    assert report.measures["V_FT(K>0)"].count <= report.measures["V_6d"].count


def test_tracked_path_matches_a_replay(robot1) -> None:  # type: ignore[no-untyped-def]
    """Least K along the design-point path and the K = 0 crossing, against a replay.

    The replay stops the same IK after k steps (k = 0, 1, ...) and evaluates K by
    SVD and the post-failure determinants with numpy at every configuration.
    """
    from dataclasses import replace

    from ftrobot import fault_tolerance
    from ftrobot.workspace.sampling import workspace_samples

    engine = BatchEngine(robot1)
    options = VolumeOptions(samples=60, seed=4, chunk=60, track_path=True)
    res = run_volumes(engine, 9.4, options)
    c = engine.chain
    block = workspace_samples(4, 0, 60, 1.1 * 9.4, c.lower, c.upper, 0)
    reached = np.flatnonzero(res.flags & vk.POSE_DESIGN)
    assert reached.size >= 10
    base = engine.options
    for s in reached[:12]:
        ks, signs = [], []
        target = (block.positions[s], block.rotations[s])
        for k in range(int(engine.ik(*target).iterations[0]) + 1):
            engine.options = replace(base, max_iter=max(k, 1))
            q = robot1.design_q if k == 0 else engine.ik(*target).q[0]
            jac = robot1.jacobian(q)
            ks.append(fault_tolerance(jac).k)
            signs.append(np.sign([np.linalg.det(np.delete(jac, f, axis=1)) for f in range(7)]))
        engine.options = base
        flipped = [bool(np.any(sg != signs[0])) for sg in signs]
        first = flipped.index(True) if any(flipped) else len(ks)
        assert res.crossed[s] == int(any(flipped))
        expected = 0.0 if any(flipped) else min(ks)
        assert res.kmin_path[s] == pytest.approx(min(min(ks[:first]), expected), abs=1e-9)


def test_restart_options_leave_the_design_point_results(robot1) -> None:  # type: ignore[no-untyped-def]
    """Restarts decide V_r and V_6d only: V_FT's per-sample inputs do not move."""
    from ftrobot.arm.ik import IKOptions

    engine = BatchEngine(robot1)
    a = run_volumes(engine, 9.4, VolumeOptions(samples=800, seed=5))
    b = run_volumes(
        engine, 9.4, VolumeOptions(samples=800, seed=5, restart_ik=IKOptions(max_iter=5))
    )
    for field in ("k_design", "kmin_path", "crossed"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    design = vk.POS_DESIGN | vk.POSE_DESIGN | vk.INSIDE
    np.testing.assert_array_equal(a.flags & design, b.flags & design)
    assert a.iterations.sum() > b.iterations.sum()  # the restarts did use the options
    assert np.count_nonzero(a.flags & vk.POSE_ANY) > np.count_nonzero(b.flags & vk.POSE_ANY)


@pytest.mark.parametrize("name", ["robot1", "robot2", "pa10", "panda", "xarm7"])
def test_wrist_test_is_a_necessary_condition(name: str) -> None:
    """Poses of random configurations pass the wrist test, with the exact wrist reach.

    Pinocchio's joint origins check the geometry: joint n's origin is where the
    tip pose puts it, and joint n - 1's lies on the circle the test uses.
    """
    import pinocchio as pin

    from ftrobot import load_robot
    from ftrobot.workspace.reach import wrist_reach

    arm = load_robot(name)
    engine = BatchEngine(arm)
    w = wrist_reach(engine, samples=20_000)
    qs = arm.random_configurations(300, np.random.default_rng(6))
    rots, pos, _ = engine.fk_jacobian(qs)
    c = engine.chain
    n = c.n
    for i in range(300):
        pin.forwardKinematics(arm.model, arm.data, arm.clip_to_limits(qs[i]))
        o_last = arm.data.oMi[n].translation
        o_second = arm.data.oMi[n - 1].translation
        q_frame = rots[i] @ c.rotations[n].T
        np.testing.assert_allclose(o_last, pos[i] - q_frame @ c.translations[n], atol=1e-9)
        assert np.linalg.norm(o_last) <= w.last * (1 + 1e-9)
        assert np.linalg.norm(o_second) <= w.second_last * (1 + 1e-9)
        # the circle of joint n - 1's origin comes no farther than the origin itself
        assert not vk.wrist_unreachable(
            pos[i], rots[i], c.arrays, np.inf, np.linalg.norm(o_second) * (1 + 1e-9) + 1e-12
        )
        # the exact reaches as cuts: a reached pose is never cut
        assert not vk.wrist_unreachable(
            pos[i], rots[i], c.arrays, w.last * (1 + 1e-9), w.second_last * (1 + 1e-9)
        )
    # and the test does cut: a pose whose wrist is beyond reach
    far = pos[0] / np.linalg.norm(pos[0]) * (w.last + 2 * np.linalg.norm(c.translations[n]) + 1)
    assert vk.wrist_unreachable(far, rots[0], c.arrays, w.last, w.second_last)


@pytest.mark.parametrize("name", ["robot1", "robot2", "panda"])
def test_wrist_test_changes_no_number(name: str) -> None:
    """Same flags with and without the test, also with joint limits (panda)."""
    from ftrobot import load_robot

    engine = BatchEngine(load_robot(name))
    r_max = {"robot1": 9.4075, "robot2": 7.9224, "panda": 1.2799}[name]
    on = run_volumes(engine, r_max, VolumeOptions(samples=2500, seed=8))
    off = run_volumes(engine, r_max, VolumeOptions(samples=2500, seed=8, wrist_test=False))
    cut = (on.flags & vk.WRIST_CUT) != 0
    assert np.count_nonzero(cut) > 50  # it does skip work
    np.testing.assert_array_equal(on.flags & ~vk.WRIST_CUT, off.flags)
    for field in ("k_design", "k_any", "kmin_path", "crossed"):
        np.testing.assert_array_equal(getattr(on, field), getattr(off, field))
    assert on.iterations.sum() < off.iterations.sum()
