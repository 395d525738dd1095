"""Self-motion tracing against Pinocchio, numpy and an arm whose loop is known in closed form."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ftrobot import DHTable, InvalidOptionError, dh_to_urdf, fault_tolerance, load_arm
from ftrobot.arm.model import ArmModel
from ftrobot.cli import main
from ftrobot.kinematics import k_kernel
from ftrobot.kinematics import trace_kernel as tk
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.self_motion import (
    SelfMotionLoop,
    TraceOptions,
    maximize_k,
    trace_self_motion,
)

#: The keys of the JSON that issue 12 specifies.
ISSUE_KEYS = {
    "robot",
    "q",
    "closed",
    "stop_reason",
    "length_rad",
    "k_start",
    "k_min",
    "k_max",
    "q_k_min",
    "q_k_max",
    "k_zero_crossings",
    "joint_ranges_rad",
    "size",
    "points",
}
TWO_PI = 2 * math.pi


def wrapped(delta: np.ndarray, wraps: np.ndarray) -> np.ndarray:
    return np.where(wraps, (delta + math.pi) % TWO_PI - math.pi, delta)


@pytest.fixture(scope="module")
def robot1_loops(robot1: ArmModel) -> list[SelfMotionLoop]:
    """The loops through Robot 1's design point and three seeded random configurations."""
    starts = [robot1.design_q, *robot1.random_configurations(3, np.random.default_rng(7))]
    return [trace_self_motion(robot1, q) for q in starts]


# --- Robot 1: the pose, K and the determinant signs along the loop ------------


def test_pose_fixed_along_loops(robot1: ArmModel, robot1_loops: list[SelfMotionLoop]) -> None:
    """Pinocchio's FK of every traced point is the start's tool pose to 1e-9 m and rad."""
    for loop in robot1_loops:
        start = robot1.forward_kinematics(loop.q)
        for q in loop.points:
            pose = robot1.forward_kinematics(q)
            assert np.linalg.norm(pose.translation - start.translation) < 1e-9
            assert np.linalg.norm(pin.log3(start.rotation.T @ pose.rotation)) < 1e-9


def test_loops_close(robot1: ArmModel, robot1_loops: list[SelfMotionLoop]) -> None:
    for loop in robot1_loops:
        assert loop.closed and loop.stop_reason == "closed" and loop.ends == ("closed",)
        gap = wrapped(loop.points[-1] - loop.points[0], robot1.wraps)
        assert np.linalg.norm(gap) <= TraceOptions().close_tol
        assert loop.start_index == 0 and np.array_equal(loop.points[0], loop.q)
        # arc length is at least the polygon through the points, and increases
        chords = np.linalg.norm(wrapped(np.diff(loop.points, axis=0), robot1.wraps), axis=1)
        assert loop.length >= chords.sum() - 1e-12
        assert np.all(np.diff(loop.s) > 0) and loop.s[-1] == pytest.approx(loop.length)


def test_k_matches_svd_at_every_point(robot1: ArmModel, robot1_loops: list[SelfMotionLoop]) -> None:
    """K, the critical joint and the determinant signs against numpy on Pinocchio's Jacobian."""
    for loop in robot1_loops:
        for q, k, worst, signs in zip(
            loop.points, loop.k, loop.critical_joint, loop.det_signs, strict=True
        ):
            jac = robot1.jacobian(q)
            ref = fault_tolerance(jac)
            assert k == pytest.approx(ref.k, abs=1e-8)
            sig = np.sort(ref.sigma_after_failure)
            if sig[1] - sig[0] > 1e-6:  # the critical joint is unique
                assert worst == ref.worst_joint
            dets = np.array([np.linalg.det(np.delete(jac, f, axis=1)) for f in range(7)])
            clear = np.abs(dets) > 1e-9
            assert np.array_equal(np.sign(dets[clear]), signs[clear])
        assert loop.k_start == pytest.approx(fault_tolerance(robot1.jacobian(loop.q)).k, abs=1e-8)
        # the largest K is refined between the recorded points (test_peak_refinement.py)
        assert loop.k_max >= loop.k.max()
        k_best = fault_tolerance(robot1.jacobian(loop.q_k_max)).k
        assert loop.k_max == pytest.approx(k_best, abs=1e-8)


def test_crossings_are_joint_turning_points(
    robot1: ArmModel, robot1_loops: list[SelfMotionLoop]
) -> None:
    """Each K = 0 crossing is a turning point of one joint along the loop.

    For n = m + 1 the minors ``c_f = (-1)^f det(^f J)`` form a null vector of
    ``J``, so the unit tangent is ``t = +-c / |c|`` with one sign along the whole
    loop: ``det(^f J)`` changes sign exactly where joint f reverses. The two
    counts come from different data (the kernel's determinant signs; the
    recorded angles' increments), and on a closed loop the count is even.
    """
    for loop in robot1_loops:
        steps = wrapped(np.diff(loop.points, axis=0), robot1.wraps)
        reversals = 0
        for f in range(7):
            direction = np.sign(steps[:, f])
            direction = direction[direction != 0]
            reversals += int(np.sum(direction[1:] != direction[:-1]))
        assert loop.k_zero_crossings == reversals
        assert loop.k_zero_crossings % 2 == 0 and loop.k_min == 0.0
        assert loop.k_min <= loop.k_start <= loop.k_max


def test_ranges_and_size(robot1: ArmModel, robot1_loops: list[SelfMotionLoop]) -> None:
    for loop in robot1_loops:
        swept = np.minimum(np.ptp(np.unwrap(loop.points, axis=0), axis=0), TWO_PI)
        # the kernel adds each joint's extremum between two points: at most O(h^2) wider
        assert np.all(loop.joint_ranges >= swept - 1e-12)
        assert np.all(loop.joint_ranges <= swept + 0.5 * TraceOptions().step ** 2)
        assert loop.size == pytest.approx(loop.joint_ranges.sum() / (7 * TWO_PI), rel=1e-12)
        assert 0 < loop.size <= 1


def test_same_loop_from_another_start(robot1: ArmModel, robot1_loops: list[SelfMotionLoop]) -> None:
    """The loop traced from its own point of least K has the same length, ranges and size."""
    loop = robot1_loops[1]
    again = trace_self_motion(robot1, loop.q_k_min)
    assert again.closed
    assert again.length == pytest.approx(loop.length, rel=1e-6)
    np.testing.assert_allclose(again.joint_ranges, loop.joint_ranges, atol=1e-5)
    assert again.k_zero_crossings == loop.k_zero_crossings


def test_summary_without_points_is_the_same(robot1: ArmModel) -> None:
    """With no room for points (the per-sample use) the kernel's summary does not change."""
    engine = BatchEngine(robot1)
    q = np.ascontiguousarray(robot1.random_configurations(1, np.random.default_rng(11))[0])
    params = TraceOptions().params(engine.length_scale)
    summaries = []
    for capacity in (TraceOptions().max_steps + 1, 0):
        tb, kb = tk.new_trace_buffers(7), k_kernel.new_track_buffers(7)
        summary = np.zeros(tk.SUMMARY_SIZE)
        tk.trace_loop(
            q, engine.chain.arrays, params, tb, kb, tk.new_trace_points(capacity, 7), summary
        )
        summaries.append((summary.copy(), tb.ranges.copy(), tb.q_kmax.copy()))
    (s1, r1, m1), (s0, r0, m0) = summaries
    assert np.array_equal(np.delete(s1, tk.S_COUNT), np.delete(s0, tk.S_COUNT))
    assert s0[tk.S_COUNT] == 0 and np.array_equal(r1, r0) and np.array_equal(m1, m0)


# --- maximize_k ---------------------------------------------------------------


def test_maximize_k(robot1: ArmModel, robot1_loops: list[SelfMotionLoop]) -> None:
    for loop in robot1_loops:
        best = maximize_k(robot1, loop.q, loop=loop)
        assert best.k >= loop.k.max()
        assert best.k == pytest.approx(fault_tolerance(robot1.jacobian(best.q)).k, abs=1e-8)
        start, pose = robot1.forward_kinematics(loop.q), robot1.forward_kinematics(best.q)
        assert np.linalg.norm(pose.translation - start.translation) < 1e-9
        assert np.linalg.norm(pin.log3(start.rotation.T @ pose.rotation)) < 1e-9
    # without a loop given it traces one itself
    assert maximize_k(robot1, robot1.design_q).k == pytest.approx(
        maximize_k(robot1, robot1.design_q, loop=robot1_loops[0]).k, abs=1e-12
    )


# --- an arm whose self-motion is known in closed form -------------------------

D1, D3, D5, D7 = 0.317, 0.45, 0.48, 0.1
Q_CIRCLE = np.array([0.3, 0.8, -0.4, 1.3, 0.5, 0.9, -0.2])


def rot(axis: np.ndarray, angle: float) -> np.ndarray:
    return np.asarray(pin.exp3(np.asarray(axis, dtype=float) * angle))


def rz(a: float) -> np.ndarray:
    return rot(np.array([0.0, 0.0, 1.0]), a)


def ry(a: float) -> np.ndarray:
    return rot(np.array([0.0, 1.0, 0.0]), a)


def rx(a: float) -> np.ndarray:
    return rot(np.array([1.0, 0.0, 0.0]), a)


def zyz(m: np.ndarray, sign: float) -> np.ndarray:
    """Angles (a, b, c) with ``m = Rz(a) Ry(b) Rz(c)`` and ``sign(sin b) = sign``."""
    b = math.atan2(sign * math.hypot(m[0, 2], m[1, 2]), m[2, 2])
    a = math.atan2(sign * m[1, 2], sign * m[0, 2])
    c = math.atan2(sign * m[2, 1], -sign * m[2, 0])
    return np.array([a, b, c])


def zyz_rates(a: float, b: float, omega: np.ndarray) -> np.ndarray:
    """``d(a, b, c)/dphi`` of ``Rz(a) Ry(b) Rz(c)`` turning at the space-frame rate ``omega``."""
    ez, ey = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
    axes = np.column_stack([ez, rz(a) @ ey, rz(a) @ ry(b) @ ez])
    return np.linalg.solve(axes, omega)


class ElbowCircle:
    """The self-motion of a spherical-shoulder, elbow, spherical-wrist arm in closed form.

    DH rows ``(alpha, a, d)``: ``(-90, 0, D1), (90, 0, 0), (-90, 0, D3), (90, 0, 0),
    (-90, 0, D5), (90, 0, 0), (0, 0, D7)`` [deg, m]. Then ``Rx(-90) Rz(q) Rx(90) =
    Ry(q)``, so the frame rotations are ``R_03 = Rz(q1) Ry(q2) Rz(q3) Rx(-90)``,
    ``R_04 = R_03 Rz(q4) Rx(90)`` and ``R_47 = Rz(q5) Ry(q6) Rz(q7)``: ZYZ Euler
    angles at the shoulder and the wrist. Joints 1-3 meet at ``S = (0, 0, D1)``,
    joints 5-7 at the wrist centre ``W``; a fixed tool pose fixes ``W`` and
    ``|W - S|``, which fixes the elbow ``q4``. What is left is the triangle
    S-E-W turning rigidly about the line S-W (unit ``u``) by an angle ``phi``:
    frames 3 and 4 turn with it, ``R_0i(phi) = Rot(u, phi) R_0i(0)``, and the
    wrist undoes the turn, ``R_47(phi) = Rot(v, -phi) R_47(0)`` with
    ``v = R_04(0)^T u``. So ``q1..q3`` are the ZYZ angles of
    ``Rot(u, phi) R_03(0) Rx(90)``, ``q5..q7`` those of ``R_47(phi)`` (signs of
    ``sin q2``, ``sin q6`` kept from the start; the start below keeps them
    away from 0), and their rates solve ``omega = a' z + b' Rz(a) y +
    c' Rz(a) Ry(b) z`` with ``omega = u`` (shoulder) and ``-v`` (wrist).

    The loop length ``int_0^{2 pi} |q'(phi)| dphi`` is the integral of that
    closed-form, smooth, 2 pi-periodic integrand, which the trapezoid rule
    computes to round-off (its error falls exponentially with the number of
    nodes). A joint's range is ``2 pi`` if it winds once around the loop, else
    its largest minus its least value, found where its closed-form rate
    vanishes (bisection to 1e-14 rad).
    """

    def __init__(self, q0: np.ndarray) -> None:
        self.q0 = q0
        r03 = rz(q0[0]) @ ry(q0[1]) @ rz(q0[2]) @ rx(-math.pi / 2)
        self.r04 = r03 @ rz(q0[3]) @ rx(math.pi / 2)
        self.m03 = r03 @ rx(math.pi / 2)
        self.r47 = rz(q0[4]) @ ry(q0[5]) @ rz(q0[6])
        s = np.array([0.0, 0.0, D1])
        e = s + D3 * (self.m03 @ [0.0, 0.0, 1.0])
        w = e + D5 * (self.r04 @ [0.0, 0.0, 1.0])
        self.u = (w - s) / np.linalg.norm(w - s)
        self.v = self.r04.T @ self.u
        self.signs = (np.sign(math.sin(q0[1])), np.sign(math.sin(q0[5])))

    def q(self, phi: float) -> np.ndarray:
        shoulder = zyz(rot(self.u, phi) @ self.m03, self.signs[0])
        wrist = zyz(rot(self.v, -phi) @ self.r47, self.signs[1])
        return np.concatenate([shoulder, [self.q0[3]], wrist])

    def rate(self, phi: float) -> np.ndarray:
        q = self.q(phi)
        return np.concatenate(
            [zyz_rates(q[0], q[1], self.u), [0.0], zyz_rates(q[4], q[5], -self.v)]
        )

    def length(self, nodes: int = 2048) -> float:
        phis = np.arange(nodes) * TWO_PI / nodes
        return float(sum(np.linalg.norm(self.rate(p)) for p in phis) * TWO_PI / nodes)

    def ranges_and_turning_points(self, nodes: int = 720) -> tuple[np.ndarray, int]:
        phis = np.arange(nodes + 1) * TWO_PI / nodes
        qs = np.unwrap(np.array([self.q(p) for p in phis]), axis=0)
        rates = np.array([self.rate(p) for p in phis])
        winds = np.round((qs[-1] - qs[0]) / TWO_PI)
        ranges = np.zeros(7)
        turns = 0
        for f in range(7):
            if f == 3:
                continue  # the elbow does not move
            values = list(qs[:, f])
            for i in np.flatnonzero(np.sign(rates[:-1, f]) != np.sign(rates[1:, f])):
                lo, hi = phis[i], phis[i + 1]
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    same = np.sign(self.rate(mid)[f]) == np.sign(rates[i, f])
                    lo, hi = (mid, hi) if same else (lo, mid)
                turns += 1
                values.append(qs[i, f] + wrapped(self.q(lo)[f] - qs[i, f], np.array(True)))
            ranges[f] = TWO_PI if winds[f] else max(values) - min(values)
        return ranges, turns


@pytest.fixture(scope="module")
def spherical_arm(tmp_path_factory) -> ArmModel:  # type: ignore[no-untyped-def]
    deg = math.radians
    table = DHTable.from_array(
        [
            [deg(-90), 0, D1, 0],
            [deg(90), 0, 0, 0],
            [deg(-90), 0, D3, 0],
            [deg(90), 0, 0, 0],
            [deg(-90), 0, D5, 0],
            [deg(90), 0, 0, 0],
            [0, 0, D7, 0],
        ]
    )
    path = tmp_path_factory.mktemp("arm") / "spherical.urdf"
    path.write_text(dh_to_urdf(table, "spherical"))
    return load_arm(path)


def test_elbow_circle_closed_form(spherical_arm: ArmModel) -> None:
    """Length, joint ranges and K = 0 crossings of the elbow circle against the closed form.

    The tracer's arc length per step, ``chord (theta/2) / sin(theta/2)`` with
    ``theta`` the tangent turn, is exact on circles and fourth order
    otherwise, as is the Hermite extremum of a joint within a step: with
    curvatures of order 1/rad the error is below ``h^4`` per radian of loop.
    That bound is loose; the sharp check is the order: halving the step must
    cut both errors by more than 8 (16 for a fourth-order estimate, 4 for the
    polygon of chords).
    """
    circle = ElbowCircle(Q_CIRCLE)
    arm = spherical_arm
    target = arm.forward_kinematics(Q_CIRCLE)
    for phi in (0.5, 2.0, 4.0):  # the closed form holds the pose
        pose = arm.forward_kinematics(circle.q(phi))
        assert np.linalg.norm(pose.translation - target.translation) < 1e-12
    exact = circle.length()
    ranges, turns = circle.ranges_and_turning_points()
    errors, range_errors = [], []
    for h in (0.1, 0.05):
        loop = trace_self_motion(arm, Q_CIRCLE, h)
        assert loop.closed
        errors.append(abs(loop.length - exact))
        range_errors.append(np.abs(loop.joint_ranges - ranges).max())
        assert errors[-1] <= h**4 * exact
        np.testing.assert_allclose(loop.joint_ranges, ranges, atol=h**4)
        assert loop.size == pytest.approx(ranges.sum() / (7 * TWO_PI), abs=h**4)
        assert np.ptp(loop.points[:, 3]) < 1e-9  # the elbow stays put
        # the elbow locked, the rest is a rigid S-W body and a wrist: K = 0 everywhere
        assert loop.k_max < 1e-6
        assert loop.k_zero_crossings == turns
    assert errors[1] < errors[0] / 8 and range_errors[1] < range_errors[0] / 8


def test_bifurcation_is_reported(spherical_arm: ArmModel) -> None:
    """A pose whose elbow circle crosses the shoulder's gimbal line stops 'singular' both ways.

    With ``q2 = 0`` joints 1 and 3 share an axis, so ``(q1 + t, q3 - t)`` keeps
    the pose: a second branch, which the elbow circle of that pose crosses
    where ``J`` loses rank. Tracing from a regular point of the circle must
    stop at both crossings (the sign of ``det([J; t^T])`` flips), not run on.
    """
    gimbal = np.array([0.3, 0.0, -0.4, 1.3, 0.5, 0.9, -0.2])
    circle = ElbowCircle(gimbal)
    circle.signs = (1.0, 1.0)
    q = circle.q(0.7)
    loop = trace_self_motion(spherical_arm, q)
    assert loop.stop_reason == "singular" and loop.ends == ("singular", "singular")
    sigma_start = np.linalg.svd(spherical_arm.jacobian(q), compute_uv=False)[-1]
    for end in (loop.points[0], loop.points[-1]):
        assert np.linalg.svd(spherical_arm.jacobian(end), compute_uv=False)[-1] < 0.1 * sigma_start
    assert loop.steps < 200


def test_singular_start_is_a_result(spherical_arm: ArmModel) -> None:
    """The elbow straight (S, E and W on a line): J has rank 5, nothing is traced."""
    q = np.array([0.3, 0.8, -0.4, 0.0, 0.5, 0.9, -0.2])
    loop = trace_self_motion(spherical_arm, q)
    assert loop.stop_reason == "singular_start" and not loop.closed
    assert len(loop.points) == 1 and loop.length == 0.0 and loop.steps == 0
    assert maximize_k(spherical_arm, q, loop=loop).k == loop.k_start


# --- joint limits -------------------------------------------------------------


def test_joint_limits_end_both_directions(panda: ArmModel) -> None:
    """Panda's limits cut its loops into arcs; each arc ends at a limit on both sides."""
    arcs = 0
    for q in panda.random_configurations(4, np.random.default_rng(5)):
        loop = trace_self_motion(panda, q)
        assert np.all(loop.points >= panda.lower) and np.all(loop.points <= panda.upper)
        if loop.closed:
            continue
        arcs += 1
        assert loop.stop_reason == "joint_limit" and loop.ends == ("joint_limit", "joint_limit")
        for end in (loop.points[0], loop.points[-1]):
            to_limit = np.minimum(end - panda.lower, panda.upper - end)
            assert to_limit.min() < 1e-6
        assert loop.s[0] < 0 < loop.s[-1] and loop.s[loop.start_index] == 0.0
        assert loop.length == pytest.approx(loop.s[-1] - loop.s[0])
    assert arcs > 0


# --- bad input ----------------------------------------------------------------


def six_joint_arm(tmp_path: Path) -> ArmModel:
    table = DHTable.from_array([[math.radians(90), 0.3, 0.1, 0.2]] * 6)
    path = tmp_path / "six.urdf"
    path.write_text(dh_to_urdf(table, "six"))
    return load_arm(path)


@pytest.mark.parametrize(
    "q,step,match",
    [
        ([0.1] * 6, None, "7 joints"),
        ([0.1] * 8, None, "7 joints"),
        (["a", 0, 0, 0, 0, 0, 0], None, "joint angles"),
        ([np.nan, 0, 0, 0, 0, 0, 0], None, "NaN"),
        (None, 0.0, "positive"),
        (None, -0.1, "positive"),
        (None, math.inf, "positive"),
        (None, math.nan, "positive"),
    ],
)
def test_bad_input_raises(robot1: ArmModel, q, step, match) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InvalidOptionError, match=match):
        trace_self_motion(robot1, robot1.design_q if q is None else q, step)


def test_bad_arm_and_limits_raise(panda: ArmModel, tmp_path: Path) -> None:
    with pytest.raises(InvalidOptionError, match="n = m \\+ 1 = 7"):
        trace_self_motion(six_joint_arm(tmp_path), np.zeros(6))
    q = panda.design_q.copy()
    q[3] = 0.5  # above joint 4's upper limit
    with pytest.raises(InvalidOptionError, match=r"joint 4 .* outside its limits"):
        trace_self_motion(panda, q)
    with pytest.raises(InvalidOptionError, match="min_step"):
        TraceOptions(step=1e-8)


# --- the command --------------------------------------------------------------


def test_cli_writes_json_and_plot(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "loop.json"
    assert main(["self-motion", "robot1", "--json", str(out), "--plot", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "closed loop" in text and "size" in text and "joint  range [rad]" in text
    data = json.loads(out.read_text())
    assert set(data) == ISSUE_KEYS
    assert data["closed"] is True and data["stop_reason"] == "closed"
    assert len(data["points"]) > 10 and set(data["points"][0]) == {
        "s_rad",
        "q",
        "k",
        "critical_joint",
        "det_signs",
    }
    assert (tmp_path / "robot1_self_motion.png").stat().st_size > 10_000


def test_cli_q_in_radians_and_json_to_stdout(robot1: ArmModel, capsys) -> None:  # type: ignore[no-untyped-def]
    q = robot1.random_configurations(1, np.random.default_rng(3))[0]
    text = ",".join(repr(float(x)) for x in q)
    # a first angle below 0 needs the --q=... form (argparse would take it for an option)
    assert main(["self-motion", "robot1", f"--q={text}", "--step", "0.2", "--json", "-"]) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    np.testing.assert_allclose(data["q"], q, atol=0)
    assert "self-motion through" in captured.err


def test_help_default_step_is_the_tracers(capsys) -> None:  # type: ignore[no-untyped-def]
    from ftrobot.commands import self_motion

    assert float(self_motion._DEFAULT_STEP_TEXT) == TraceOptions().step


@pytest.mark.parametrize(
    "argv,match",
    [
        (["--q", "1,2,3"], "needs 7 joint angles"),
        (["--q", "1,2,x,4,5,6,7"], "comma-separated angles"),
        (["--q=nan,1,1,1,1,1,1"], "each finite"),
        (["--step", "0"], "--step: must be a finite number of radians above 0"),
        (["--step=-1"], "--step: must be a finite number of radians above 0"),
        (["--step", "abc"], "--step: must be a finite number of radians above 0"),
        (["--step", "nan"], "--step: must be a finite number of radians above 0"),
        (["--step", "inf"], "--step: must be a finite number of radians above 0"),
        (["--step", "1e-9"], "must exceed min_step"),
    ],
)
def test_cli_bad_input_one_line_exit_2(argv, match, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["self-motion", "robot1", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err


def test_cli_singular_start_and_six_joints_exit_2(  # type: ignore[no-untyped-def]
    tmp_path: Path, spherical_arm: ArmModel, capsys
) -> None:
    assert spherical_arm.urdf_path is not None
    argv = ["self-motion", str(spherical_arm.urdf_path), "--q", "0.3,0.8,-0.4,0,0.5,0.9,-0.2"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "singular" in err
    # with the JSON on stdout the chain line goes to stderr: the start is checked before it
    assert main([*argv, "--json", "-"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "singular" in err
    six = six_joint_arm(tmp_path)
    assert main(["self-motion", str(six.urdf_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "n = m + 1 = 7" in err
