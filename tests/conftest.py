"""Shared fixtures and helpers for the ftrobot tests."""

from __future__ import annotations

import contextlib
import http.server
import math
import os
import re
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

# pytest -n auto runs one process per core and each runs numba's OpenMP thread
# pool of one thread per core: the cores are oversubscribed, and GNU OpenMP's
# threads spin at every barrier for the time slices of the others (about 60 s
# of the suite's CPU time on 2 cores). Passive threads sleep instead. Set before
# libgomp loads; subprocesses (the CLI, notebooks, Dask workers) inherit it.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import strategies as st

from ftrobot import load_robot
from ftrobot.arm.ik import IKOptions, solve_ik
from ftrobot.arm.model import ArmModel

if TYPE_CHECKING:
    from ftrobot.sweep.run import SweepParams
    from ftrobot.workspace.analysis import Analysis

REPO = Path(__file__).resolve().parents[1]

#: Table I of the paper: alpha [deg], a [m], d [m], theta [deg].
TABLE_I = np.array(
    [
        [-98, 0.17, 0, 0],
        [-114, 1.42, 1.67, 62],
        [-66, 1.42, -0.69, 126],
        [50, 0.56, -1.77, -28],
        [-92, 1.32, 2.42, -172],
        [-93, 1.27, -0.38, 88],
        [0, 1, 0.95, 152],
    ],
    dtype=float,
)


_NUMBER = re.compile(r"-?\d+\.\d+(?:[eE][-+]?\d+)?|-?\d+[eE][-+]?\d+")


def assert_equal_but_rounding(got: str, committed: str, what: str) -> None:
    """The two texts are one file but for the last bits of their decimal numbers.

    A synthesized arm's numbers are the same bit for bit on one machine, not
    across CPUs whose BLAS kernels round the synthesis's dot products
    otherwise (about 1e-16 relative; :func:`ftrobot.sweep.run.same_reach`).
    Everything but the numbers must match exactly, and each number to 1e-12.
    """
    skeleton_got, skeleton_committed = _NUMBER.sub("#", got), _NUMBER.sub("#", committed)
    assert skeleton_got == skeleton_committed, f"{what} is stale (its text differs)"
    a = np.array([float(x) for x in _NUMBER.findall(got)])
    b = np.array([float(x) for x in _NUMBER.findall(committed)])
    assert a.shape == b.shape and np.allclose(a, b, rtol=1e-12, atol=1e-12), (
        f"{what} is stale (its numbers differ by up to {np.max(np.abs(a - b)):.3g})"
    )


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniform random rotation matrix (QR of a Gaussian matrix, sign fixed)."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def random_realizable_jacobian(
    rng: np.random.Generator, n: int = 7, scale: float = 1.0
) -> np.ndarray:
    """Random axis lines: unit w_i, points p_i; columns [p_i x w_i; w_i].

    C-ordered, as every Jacobian of the toolkit is: a Fortran-ordered one would
    make numba compile every K kernel once more, for that layout only, in the
    tests (no command calls them so; ``ftrobot compile`` has not).
    """
    w = rng.normal(size=(n, 3))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    p = scale * rng.normal(size=(n, 3))
    v = np.cross(p, w)
    return np.ascontiguousarray(np.vstack([v.T, w.T]))


def finite_difference_jacobian(arm: ArmModel, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences of the tool pose: linear part from positions, angular by log3."""
    import pinocchio as pin

    jac = np.zeros((6, arm.n))
    for i in range(arm.n):
        dq = np.zeros(arm.n)
        dq[i] = h
        plus, minus = arm.forward_kinematics(q + dq), arm.forward_kinematics(q - dq)
        jac[:3, i] = (plus.translation - minus.translation) / (2 * h)
        jac[3:, i] = pin.log3(plus.rotation @ minus.rotation.T) / (2 * h)
    return jac


def table_i_urdf(folder: Path, name: str, scale: float = 1.0, joints: int = 7) -> Path:
    """URDF of Table I (lengths times ``scale``, the first ``joints`` rows) in ``folder``."""
    from ftrobot.design.dh import DHRow, DHTable
    from ftrobot.design.urdf_export import dh_to_urdf

    table = DHTable(
        tuple(
            DHRow(math.radians(al), scale * a, scale * d, math.radians(th))
            for al, a, d, th in TABLE_I[:joints]
        )
    )
    path = folder / f"{name}.urdf"
    path.write_text(dh_to_urdf(table, name))
    return path


def small_full_sweep_params(self_motion: bool = False) -> SweepParams:
    """``SweepParams`` of a full-measure sweep at the smallest counts the sweep tests use
    (the paper's Jacobian, 300 samples, 2 restarts, 1 lock angle per joint)."""
    from ftrobot import PAPER_JACOBIAN
    from ftrobot.sweep.run import SweepParams, jacobian_digest

    return SweepParams(
        jacobian_sha256=jacobian_digest(PAPER_JACOBIAN),
        measures="full",
        reach_samples=1000,
        ascent_starts=8,
        base_seed=0,
        samples=300,
        k_min=(0.2, 0.0),
        restarts=2,
        failure_angles=1,
        self_motion=True if self_motion else None,
    )


#: Cheap ``ftrobot limits`` settings that still reach every stage and store unit of both tasks.
LIMITS_SMALL = [
    "--samples",
    "200",
    "--restarts",
    "1",
    "--starts",
    "2",
    "--reach-samples",
    "2000",
    "--angles",
    "2",
    "--resolution",
    "10",
    "--no-progress",
]


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``ftrobot ARGV`` in this process: exit status, stdout, stderr."""
    import contextlib
    import io

    from ftrobot.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def assert_nontrivial_png(path: Path) -> None:
    """A PNG that PIL reads, of reasonable size with many colours (so something was drawn)."""
    from PIL import Image

    assert path.is_file()
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 10_000
    with Image.open(path) as img:
        assert img.format == "PNG"
        pixels = np.asarray(img.convert("RGB")).reshape(-1, 3)
    assert img.size[0] > 300 and img.size[1] > 300
    colours = np.unique(pixels, axis=0)
    assert len(colours) > 50
    # Not a blank canvas: a real share of the pixels is not the background.
    background = np.all(pixels == pixels[0], axis=1).mean()
    assert background < 0.97


seeds = st.integers(min_value=0, max_value=2**32 - 1)


@pytest.fixture(scope="session")
def robot1() -> ArmModel:
    return load_robot("robot1")


@pytest.fixture(scope="session")
def robot2() -> ArmModel:
    return load_robot("robot2")


@pytest.fixture(scope="session")
def panda() -> ArmModel:
    return load_robot("panda")


def deg(x: float) -> float:
    return math.degrees(x)


# --- synthetic sweep designs: the counts the screen and the certificate read ---------------

#: The fault-tolerant objective of the synthetic screen data.
FT = "V_FT(K>0.2)"


def screen_block(
    p6: tuple[int, int], ft: tuple[int, int], locks: list[tuple[int, int]]
) -> dict[str, Any]:
    """Screen or full measures with the counts the rule reads: V_6d, V_FT, per-lock 6-D retained."""
    return {
        "V_6d": {"count": p6[0], "samples": p6[1], "percent": 133.1 * p6[0] / p6[1]},
        FT: {"count": ft[0], "samples": ft[1], "percent": 133.1 * ft[0] / ft[1]},
        "V_FT_best(K>0.2)": None,
        "failure": {"retained": [[1, 0.0, 0, 0, c, n] for c, n in locks]},
    }


def screen_design(
    order: str, r_max: float, screen: dict[str, Any] | None, full: dict[str, Any] | None = None
) -> dict[str, Any]:
    """A design of a store: screen measures (``None``: none) and, optionally, full ones."""
    d: dict[str, Any] = {"order": order, "r_max_m": r_max, "dh": [{}] * 3, "screen": screen}
    if full is not None:
        d["measures"] = full
    return d


def simulate_counts(
    rng: np.random.Generator,
    truth: tuple[float, float, float, list[float]],
    n: int,
    n_locks: int | None = None,
) -> dict[str, Any]:
    """Counts of one design: V_6d and V_FT at ``n`` samples, the retained fraction of each
    lock among the poses reached in the first ``n_locks`` samples (default ``n``)."""
    _, p6, pft, rho = truth
    k6 = int(rng.binomial(n, p6))
    k6_locks = k6 if n_locks is None else int(rng.binomial(n_locks, p6))
    return screen_block(
        (k6, n),
        (int(rng.binomial(n, pft)), n),
        [(int(rng.binomial(k6_locks, r)), k6_locks) for r in rho],
    )


# --- loop certificates: a configuration with q_f = theta on a sample's pose -----------------


def loop_target(pre: Analysis, arm: ArmModel, s: int) -> pin.SE3:
    """The pose of workspace sample ``s`` of ``pre``'s run."""
    from ftrobot.workspace.sampling import workspace_samples

    block = workspace_samples(
        pre.options.seed,
        s,
        s + 1,
        pre.options.radius_factor * pre.r_max,
        arm.lower,
        arm.upper,
        pre.options.restarts,
    )
    return pin.SE3(block.rotations[0], block.positions[0])


def loops_of(arm: ArmModel, pre: Analysis, s: int) -> list[np.ndarray]:
    """The recorded points of the loop through every pose solution of sample ``s``."""
    from ftrobot.kinematics import k_kernel
    from ftrobot.kinematics import trace_kernel as tk
    from ftrobot.kinematics.engine import BatchEngine
    from ftrobot.workspace.self_motion_volumes import VOLUME_TRACE, pose_solutions

    engine = BatchEngine(arm)
    out = []
    params = VOLUME_TRACE.params(engine.length_scale)
    for q in pose_solutions(engine, pre.r_max, pre.options, s):
        tb, kb = tk.new_trace_buffers(arm.n), k_kernel.new_track_buffers(arm.n)
        pts = tk.new_trace_points(VOLUME_TRACE.max_steps + 1, arm.n)
        count = tk.trace_loop(
            q, engine.chain.arrays, params, tb, kb, pts, np.zeros(tk.SUMMARY_SIZE)
        )
        out.append(pts.q[: min(count, pts.q.shape[0])].copy())
    return out


def near_theta(points: np.ndarray, f: int, theta: float, wraps: bool) -> np.ndarray | None:
    """A point on the loop's polyline with ``q_f`` = theta (interpolated), else the nearest."""
    d = points[:, f] - theta
    if wraps:
        d = (d + math.pi) % (2 * math.pi) - math.pi
    for k in range(len(d) - 1):
        if d[k] * d[k + 1] <= 0.0 and abs(d[k] - d[k + 1]) < math.pi:
            t = d[k] / (d[k] - d[k + 1]) if d[k] != d[k + 1] else 0.0
            return points[k] + t * (points[k + 1] - points[k])
    return points[int(np.argmin(np.abs(d)))].copy() if len(d) else None


def loop_certificate(arm: ArmModel, pre: Analysis, s: int, joint: int, theta: float) -> np.ndarray:
    """A configuration of the arm with joint ``joint`` at ``theta`` reaching sample ``s``'s pose."""
    f = joint - 1
    target = loop_target(pre, arm, s)
    locked = arm.locked(joint, theta)
    for points in loops_of(arm, pre, s):
        q = near_theta(points, f, theta, bool(arm.wraps[f]))
        if q is None:
            continue
        res = solve_ik(locked, target, np.delete(q, f), "pose", IKOptions())
        if res.success:
            return locked.full_configuration(res.q)
    raise AssertionError(f"no configuration with joint {joint} at {theta} rad on sample {s}")


def pinocchio_pose(arm: ArmModel, q: np.ndarray) -> pin.SE3:
    """FK of the URDF itself, by Pinocchio (not through the ftrobot model)."""
    model = pin.buildModelFromUrdf(str(arm.urdf_path))
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(arm.tip)]


def check_loop_certificate(arm: ArmModel, pre: Analysis, s: int, joint: int, theta: float) -> None:
    """Rebuild a configuration with joint ``joint`` at ``theta`` exactly on sample ``s``'s loops
    and check it with Pinocchio's FK of the URDF (within the limits and IK tolerances)."""
    q = loop_certificate(arm, pre, s, joint, theta)
    assert q[joint - 1] == theta
    limited = ~arm.wraps
    assert np.all(q[limited] >= arm.lower[limited] - 1e-12)
    assert np.all(q[limited] <= arm.upper[limited] + 1e-12)
    target = loop_target(pre, arm, s)
    pose = pinocchio_pose(arm, q)
    ik = IKOptions()
    assert np.linalg.norm(pose.translation - target.translation) <= ik.tol_pos * arm.length_scale
    assert np.linalg.norm(pin.log3(pose.rotation @ target.rotation.T)) <= ik.tol_rot


def as_format_2_store(path: Path) -> None:
    """Turn a sweep store back into a format-2 one (no ``refine`` column), as older code wrote."""
    import sqlite3

    conn = sqlite3.connect(path)
    conn.execute("ALTER TABLE designs DROP COLUMN refine")
    conn.execute("UPDATE meta SET value = '2' WHERE key = 'format'")
    conn.commit()
    conn.close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    """An HTTP server's handler that logs nothing (its log would be on stderr)."""

    def log_message(self, format: str, *args: object) -> None:
        pass


class _QuietServer(http.server.HTTPServer):
    """An HTTP server that does not print a client's hang-up (ftrobot reads a line and goes)."""

    def handle_error(self, request: object, client_address: object) -> None:
        pass


@contextlib.contextmanager
def http_port(port: int = 0) -> Iterator[int]:
    """A quiet HTTP server on 127.0.0.1 (``port`` 0: any free one), yielding its port."""
    httpd = _QuietServer(("127.0.0.1", port), _QuietHandler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    try:
        yield int(httpd.server_address[1])
    finally:
        httpd.shutdown()
        httpd.server_close()
