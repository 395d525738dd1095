"""Post-failure workspaces against arms whose post-failure workspace is known in closed form."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ftrobot import DHTable, InvalidOptionError, VolumeOptions, dh_to_urdf, load_arm
from ftrobot.arm.model import ArmModel
from ftrobot.cli import main
from ftrobot.failure.grid import (
    FailureOptions,
    Proportion,
    failure_analysis,
    lock_angles,
)
from ftrobot.workspace.classify import POS_ANY

L1, L2, L3 = 1.0, 0.3, 0.2
D1, D3, D5 = 0.317, 0.45, 0.48


def _arm(tmp_path_factory: pytest.TempPathFactory, rows: list[list[float]], name: str) -> ArmModel:
    path = tmp_path_factory.mktemp(name) / f"{name}.urdf"
    path.write_text(dh_to_urdf(DHTable.from_array(rows), name))
    return load_arm(path)


@pytest.fixture(scope="module")
def planar_like(tmp_path_factory: pytest.TempPathFactory) -> ArmModel:
    """A base yaw joint, then three parallel pitch joints with links L1, L2, L3 (L1 > L2 + L3).

    With every joint free its tool point reaches the solid of revolution of a planar
    3R annulus about the shoulder: the shell L1 - L2 - L3 <= |p| <= L1 + L2 + L3.
    """
    deg = math.radians
    return _arm(
        tmp_path_factory,
        [[deg(90), 0, 0, 0.3], [0, L1, 0, 0.4], [0, L2, 0, 1.1], [0, L3, 0, -0.7]],
        "planar_like",
    )


@pytest.fixture(scope="module")
def spherical_wrist(tmp_path_factory: pytest.TempPathFactory) -> ArmModel:
    """Spherical shoulder, elbow, spherical wrist, tool point at the wrist centre."""
    deg = math.radians
    return _arm(
        tmp_path_factory,
        [
            [deg(-90), 0, D1, 0.1],
            [deg(90), 0, 0, 0.4],
            [deg(-90), 0, D3, 0.2],
            [deg(90), 0, 0, 1.2],
            [deg(-90), 0, D5, 0.3],
            [deg(90), 0, 0, 0.9],
            [0, 0, 0, 0.2],
        ],
        "spherical_wrist",
    )


def test_locked_arm_is_the_arm_with_the_joint_fixed(robot1: ArmModel) -> None:
    rng = np.random.default_rng(5)
    for joint in range(1, robot1.n + 1):
        angle = float(rng.uniform(robot1.lower[joint - 1], robot1.upper[joint - 1]))
        locked = robot1.locked(joint, angle)
        assert locked.n == robot1.n - 1
        assert locked.failure is not None and locked.failure.joint == joint
        np.testing.assert_array_equal(locked.lower, np.delete(robot1.lower, joint - 1))
        np.testing.assert_array_equal(locked.design_q, np.delete(robot1.design_q, joint - 1))
        for q in locked.random_configurations(20, rng):
            full = locked.full_configuration(q)
            assert full[joint - 1] == angle
            np.testing.assert_allclose(
                locked.forward_kinematics(q).homogeneous,
                robot1.forward_kinematics(full).homogeneous,
                atol=1e-12,
            )
            # its Jacobian is the unlocked arm's without the locked joint's column (Eq. (2))
            np.testing.assert_allclose(
                locked.jacobian(q), np.delete(robot1.jacobian(full), joint - 1, axis=1), atol=1e-12
            )


def test_locked_arm_refuses_bad_joints_and_angles(panda: ArmModel) -> None:
    with pytest.raises(InvalidOptionError, match="out of range"):
        panda.locked(8, 0.0)
    with pytest.raises(InvalidOptionError, match="out of range"):
        panda.locked(0, 0.0)
    with pytest.raises(InvalidOptionError, match="cannot lock it at"):
        panda.locked(4, 0.5)  # panda's joint 4 moves within about [-176, -4] deg
    with pytest.raises(InvalidOptionError, match="cannot lock it at"):
        panda.locked(1, math.nan)
    with pytest.raises(InvalidOptionError, match="already has joint"):
        panda.locked(1, 0.0).locked(2, 0.0)


def test_lock_angles_grid(robot1: ArmModel, panda: ArmModel) -> None:
    angles, design = lock_angles(robot1, 4)  # full turn: 12 angles 30 deg apart plus design
    assert len(angles) == 13
    assert angles[design] == robot1.design_q[3]
    assert list(angles) == sorted(angles)
    grid = [a for k, a in enumerate(angles) if k != design]
    np.testing.assert_allclose(np.diff(grid), 2 * math.pi / 12)
    angles, design = lock_angles(panda, 4, 5)  # limited: both limits and 3 between
    assert angles[0] == panda.lower[3] and angles[-1] == panda.upper[3]
    assert angles[design] == panda.design_q[3]
    with pytest.raises(InvalidOptionError):
        lock_angles(panda, 4, 0)


def test_proportion_interval() -> None:
    p = Proportion(30, 120)
    assert p.fraction == 0.25
    assert p.stderr == pytest.approx(math.sqrt(0.25 * 0.75 / 120))
    lo, hi = p.ci95()
    assert lo < 0.25 < hi
    assert Proportion(0, 0).to_dict()["fraction"] is None


def test_post_failure_reached_implies_pre_failure_reached(robot1: ArmModel) -> None:
    options = VolumeOptions(samples=1500, seed=2, restarts=3)
    result = failure_analysis(
        robot1,
        options,
        FailureOptions(joints=(2, 6), angle_count=2),
        reach_samples=50_000,
    )
    for lk in result.locks:
        for task in result.tasks:
            before = result.pre_reached(task)
            after = lk.reached[task]
            assert not np.any(after & ~before)
            assert lk.retained[task].of == int(before.sum())
            assert lk.retained[task].count == int(after.sum())
        # the locked arm is asked nothing about samples the unlocked arm missed
        missed = (result.pre.results.flags & POS_ANY) == 0
        assert np.all(lk.iterations[missed] == 0)
        assert np.all(lk.iterations[~missed] > 0)


def test_a_wrist_joint_cannot_matter_for_the_wrist_centre(spherical_wrist: ArmModel) -> None:
    """Joints 5-7 turn about the wrist centre, the tool point: every position survives."""
    options = VolumeOptions(samples=4000, seed=1, restarts=3)
    result = failure_analysis(
        spherical_wrist,
        options,
        FailureOptions(joints=(5, 6, 7), angle_count=3, tasks=("position",)),
        reach_samples=50_000,
    )
    for lk in result.locks:
        assert lk.retained["position"].of > 1000
        assert lk.retained["position"].fraction == 1.0, lk.lock


def test_locked_shoulder_matches_pappus(planar_like: ArmModel) -> None:
    """Joint 2 locked: the elbow E is fixed in the arm's plane and the last two links reach the
    annulus L2 - L3 <= |p - E| <= L2 + L3 about it; the base yaw turns that annulus about the z
    axis. The annulus does not cross the axis (its centre is at distance rho_E > L2 + L3), so by
    Pappus the post-failure volume is 2 pi rho_E * pi ((L2 + L3)^2 - (L2 - L3)^2)."""
    angle = 0.0
    locked = planar_like.locked(2, angle)
    # rho_E from Pinocchio: the origin of the third joint with joint 1 at 0
    elbow = locked.model.jointPlacements[2].translation
    rho_e = math.hypot(elbow[0], elbow[1])
    assert rho_e > L2 + L3
    expected = 2 * math.pi * rho_e * math.pi * ((L2 + L3) ** 2 - (L2 - L3) ** 2)
    r_max = L1 + L2 + L3
    options = VolumeOptions(samples=16_000, seed=4, restarts=4, task="position")
    result = failure_analysis(
        planar_like,
        options,
        FailureOptions(joints=(2,), angles=(angle,), tasks=("position",)),
        reach_samples=50_000,
    )
    assert result.pre.r_max == pytest.approx(r_max, abs=1e-6)
    pre = result.pre.report.measures["V_r"]
    shell = 4 / 3 * math.pi * (r_max**3 - (L1 - L2 - L3) ** 3)
    assert abs(pre.value - shell) <= 4 * pre.stderr
    post = result.locks[0].measures["position"]
    assert abs(post.value - expected) <= 4 * post.stderr, (post.value, expected, post.stderr)


def test_cli_failure_json_and_bad_input(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "f.json"
    argv = ["failure", "robot2", "--samples", "600", "--reach-samples", "20000"]
    argv += ["--joints", "1,4", "--angles", "2", "--store", str(tmp_path / "s")]
    assert main([*argv, "--json", str(out), "--no-progress"]) == 0
    data = json.loads(out.read_text())
    assert data["tasks"] == ["position", "pose"]
    assert {"V_r", "V_6d"} <= set(data["pre"])
    lock = data["locks"][0]
    assert set(lock) >= {"joint", "angle_rad", "is_design_angle", "V_r", "V_6d"}
    assert set(lock["retained_r"]) == {"fraction", "stderr", "ci95", "count", "of"}
    assert [r["joint"] for r in data["per_joint"]] == [1, 4]
    assert set(data["guaranteed"]) >= {"V_r", "V_6d"}
    # the viewer draws what the locked arm still reaches
    from ftrobot.viewer.workspace import load_workspace

    points = data["workspace_points"]
    kept = load_workspace(out, lock=4)
    assert len(kept.position) == sum(4 in row for row in points["survives_r"]) > 0
    assert len(kept.position) < len(points["position"])
    assert kept.reachable_6d.sum() == sum(
        4 in six for six, r in zip(points["survives_6d"], points["reachable_6d"], strict=True) if r
    )
    assert len(load_workspace(out).position) == len(points["position"])
    with pytest.raises(InvalidOptionError, match="not joint 2"):
        load_workspace(out, lock=2)
    page = tmp_path / "view.html"
    view = ["view", "robot2", "--lock", "4", "--workspace", str(out), "--html", str(page)]
    assert main([*view, "--no-serve"]) == 0
    assert page.stat().st_size > 1000
    # a resumed run gives the same numbers
    again = tmp_path / "g.json"
    assert main([*argv, "--json", str(again), "--no-progress", "--resume"]) == 0
    first, second = json.loads(out.read_text()), json.loads(again.read_text())
    for d in (first, second):
        d.pop("seconds")
    assert first == second
    capsys.readouterr()
    for bad, message in (
        (["--joints", "9"], "must be an integer in 1..7"),
        (["--joints", "1,x"], "item 'x' of the comma-separated list"),
        (["--angle", "400"], "cannot lock"),
        (["--angles", "0"], "positive"),
        (["--angles", "1000000000"], "between 1 and 3600"),
        (["--task", "orbit"], "invalid choice"),
    ):
        assert main(["failure", "robot2", *bad, "--no-progress"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err


def test_volumes_that_cannot_depend_on_the_lock_angle(robot1: ArmModel) -> None:
    """Joint 1's axis passes through the centre of the sampling ball: locks at two angles give
    workspaces that are rotations of one another about it (same V_r and V_6d). Locking the last
    joint right-multiplies every reachable pose by a fixed rigid motion, which preserves SE(3)'s
    bi-invariant measure (same V_6d). Tolerance: 4 standard errors of the difference."""
    options = VolumeOptions(samples=6000, seed=7, restarts=4)
    result = failure_analysis(
        robot1,
        options,
        FailureOptions(joints=(1, 7), angles=(-2.0, 1.0)),
        reach_samples=50_000,
    )
    checks = [(1, "position"), (1, "pose"), (7, "pose")]
    for joint, task in checks:
        a, b = (lk.measures[task] for lk in result.locks if lk.lock.joint == joint)
        assert a.count > 300
        assert abs(a.value - b.value) <= 4 * math.hypot(a.stderr, b.stderr), (joint, task)
    # ... and the last joint does matter for positions: the tool point is 1 m off its axis
    a, b = (lk.measures["position"] for lk in result.locks if lk.lock.joint == 7)
    assert abs(a.value - b.value) > 4 * math.hypot(a.stderr, b.stderr)


def test_unreachable_scheduler_writes_nothing(tmp_path, monkeypatch, capsys) -> None:  # type: ignore[no-untyped-def]
    """A run refused for its scheduler makes no default store folder (found by the CLI
    property test): one line, exit 2, the working folder as it was."""
    monkeypatch.chdir(tmp_path)
    argv = ["failure", "robot1", "--joints", "1", "--angles", "1", "--samples", "1"]
    argv += ["--reach-samples", "10", "--scheduler", "tcp://127.0.0.1:1", "--no-progress"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot reach Dask scheduler" in err[0], err
    assert list(tmp_path.iterdir()) == []
