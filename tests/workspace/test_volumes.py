"""The volume driver: closed-form volumes, chunks and threads, readings, the tracked path.

The kernel and its wrist test are checked in ``test_classify.py``, the
estimates in ``test_estimate.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ftrobot import DHTable, dh_to_urdf, load_arm
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace import classify as vk
from ftrobot.workspace.estimate import Thresholds, estimate_volumes
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.reach import max_reach, wrist_reach
from ftrobot.workspace.results import SampleResults
from ftrobot.workspace.volumes import classify_samples, run_volumes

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


def test_chunks_are_the_samples_they_name(robot1) -> None:  # type: ignore[no-untyped-def]
    """Resuming: chunks already done are kept as given, the others computed."""
    engine = BatchEngine(robot1)
    options = VolumeOptions(samples=900, seed=3, chunk=400, track_path=False)
    wrist = wrist_reach(engine, seed=3)
    whole = run_volumes(engine, 9.4, options, wrist=wrist)
    middle = classify_samples(engine, 9.4, options, 400, 800, wrist)
    for field in vk.SampleArrays._fields:
        np.testing.assert_array_equal(getattr(middle, field), getattr(whole, field)[400:800])
    seen: list[int] = []
    marked = SampleResults.empty(400)
    marked.iterations[:] = -7  # not what the kernel would write
    resumed = run_volumes(
        engine,
        9.4,
        options,
        done={400: marked},
        on_chunk=lambda start, _: seen.append(start),
        wrist=wrist,
    )
    assert seen == [0, 800]
    assert np.all(resumed.iterations[400:800] == -7)
    np.testing.assert_array_equal(resumed.flags[:400], whole.flags[:400])
