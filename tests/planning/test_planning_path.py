"""Task paths: CSV reading, generators and resampling (ftrobot.planning.path)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftrobot.exceptions import FileFormatError, InvalidOptionError
from ftrobot.planning.path import (
    circle_path,
    line_path,
    make_path,
    parse_path_csv,
    quaternion_of,
    resample,
    rotation_of,
)

from conftest import random_rotation


def test_quaternion_round_trip() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        r = random_rotation(rng)
        q = quaternion_of(r)
        assert q[0] >= 0 and abs(np.linalg.norm(q) - 1) < 1e-12
        np.testing.assert_allclose(rotation_of(q), r, atol=1e-12)
        # scalar first, as pinocchio's (w, x, y, z) constructor
        pq = pin.Quaternion(q[0], q[1], q[2], q[3])
        np.testing.assert_allclose(pq.toRotationMatrix(), r, atol=1e-12)


def test_csv_with_header_and_both_widths() -> None:
    pose = parse_path_csv("x,y,z,qw,qx,qy,qz\n0,0,1,1,0,0,0\n\n0.1,0,1,0,0,0,1\n", "pose")
    assert len(pose) == 2
    np.testing.assert_allclose(pose.rotations[1], np.diag([-1.0, -1.0, 1.0]), atol=1e-15)
    position = parse_path_csv("1,2,3\n4,5,6\n", "position")
    np.testing.assert_allclose(position.positions, [[1, 2, 3], [4, 5, 6]])
    # a position task ignores the quaternions
    assert len(parse_path_csv("0,0,1,1,0,0,0\n", "position")) == 1


def test_rows_round_trip_through_csv() -> None:
    rng = np.random.default_rng(4)
    path = make_path("pose", rng.normal(size=(5, 3)), [random_rotation(rng) for _ in range(5)])
    text = "\n".join(",".join(repr(v) for v in row) for row in path.rows())
    again = parse_path_csv(text, "pose")
    np.testing.assert_allclose(again.positions, path.positions, atol=1e-15)
    np.testing.assert_allclose(again.rotations, path.rotations, atol=1e-12)


@pytest.mark.parametrize(
    ("text", "task", "needle"),
    [
        ("", "pose", "no waypoint"),
        ("x,y,z\n", "position", "no waypoint"),
        ("0,0,1\n0,0\n", "position", "line 2"),
        ("0,0,1\n0,a,1\n", "position", "line 2"),
        ("0,0,1\n0,nan,1\n", "position", "NaN"),
        ("0,0,1,1,0,0,0\n0,0,1\n", "position", "line 2"),
        ("0,0,1,2,0,0,0\n", "pose", "norm"),
        ("0,0,1,1,0,0,0\n0,0,1,1,0,inf,0\n", "pose", "line 2.*NaN or inf"),
        ("0,0,1\n", "pose", "pose task needs"),
    ],
)
def test_malformed_csv_is_refused_by_line(text: str, task: str, needle: str) -> None:
    with pytest.raises(FileFormatError, match=needle):
        parse_path_csv(text, task)  # type: ignore[arg-type]


@settings(max_examples=30, deadline=None)
@given(
    st.floats(0.005, 0.2),
    st.floats(0.5, 20.0),
    st.integers(0, 2**31 - 1),
)
def test_resampling_keeps_waypoints_and_respects_the_spacing(
    metres: float, degrees: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    path = make_path(
        "pose", rng.normal(size=(3, 3)) * 0.3, [random_rotation(rng) for _ in range(3)]
    )
    out = resample(path, metres, degrees)
    dp, angles = out.segment_sizes()
    assert dp.max() <= metres * (1 + 1e-9)
    assert np.degrees(angles).max() <= degrees * (1 + 1e-9)
    # every given waypoint is kept, in order
    for p, r in zip(path.positions, path.rotations, strict=True):
        i = int(np.argmin(np.linalg.norm(out.positions - p, axis=1)))
        assert np.linalg.norm(out.positions[i] - p) < 1e-12
        assert np.linalg.norm(pin.log3(out.rotations[i].T @ r)) < 1e-9
    # the fewest pieces: one piece fewer per segment would break a bound
    dp0, a0 = path.segment_sizes()
    pieces = np.maximum(np.ceil(dp0 / metres - 1e-9), np.ceil(np.degrees(a0) / degrees - 1e-9))
    assert len(out) == int(np.maximum(pieces, 1).sum()) + 1


def test_line_and_circle_geometry() -> None:
    line = resample(line_path("position", (0, 0, 0), (0.1, 0, 0)), 0.01, 2)
    assert len(line) == 11
    np.testing.assert_allclose(line.positions[:, 0], np.linspace(0, 0.1, 11), atol=1e-15)
    circle = circle_path("pose", (1, 2, 3), 0.25, normal=(0, 1, 1), pieces=12)
    radius = np.linalg.norm(circle.positions - [1, 2, 3], axis=1)
    np.testing.assert_allclose(radius, 0.25, atol=1e-14)
    normal = np.array([0, 1, 1]) / math.sqrt(2)
    np.testing.assert_allclose((circle.positions - [1, 2, 3]) @ normal, 0.0, atol=1e-14)
    np.testing.assert_allclose(circle.positions[0], circle.positions[-1], atol=1e-14)
    with pytest.raises(InvalidOptionError):
        circle_path("pose", (0, 0, 0), 0.0)
    with pytest.raises(InvalidOptionError):
        resample(line, 0.0, 2.0)
