"""K on lanes of SIMD (``ftrobot.kinematics.k_lanes``) against ``k_measure``, bit for bit.

The lanes kernel performs each Jacobian's operations of ``k_measure`` in the
same order, so every output must be equal to the last bit, not close: the
tests compare the raw bits. ``k_measure``'s own accuracy against the SVD is
``test_k_kernel.py``'s; here one set is also checked against the SVD through
``BatchEngine``, which runs on the lanes.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import special_ortho_group

from ftrobot import load_robot
from ftrobot.jacobian.matrix import canonical_jacobian
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.k_kernel import TaskRows, k_measure, new_k_buffers
from ftrobot.kinematics.k_lanes import LANES, k_lanes, k_lanes_least, new_k_lane_buffers

from conftest import random_realizable_jacobian

ROWS = {"pose": TaskRows(0, 6), "position": TaskRows(0, 3), "orientation": TaskRows(3, 3)}


def scalar(jacs: np.ndarray, task: TaskRows) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``k_measure`` of every Jacobian of a stack: K, the worst joint, the sigmas."""
    count, n = jacs.shape[0], jacs.shape[2]
    kb = new_k_buffers(n)
    k, worst, sig = np.empty(count), np.empty(count, np.int64), np.empty((count, n))
    for s in range(count):
        k[s], worst[s] = k_measure(jacs[s], task, kb)
        sig[s] = kb.sig
    return k, worst, sig


def lanes(
    jacs: np.ndarray, task: TaskRows, lo: int = 0, hi: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`k_lanes` of rows ``lo .. hi - 1`` of a stack (the other rows stay NaN / -1)."""
    count, n = jacs.shape[0], jacs.shape[2]
    hi = count if hi is None else hi
    k, worst, sig = np.full(count, np.nan), np.full(count, -1), np.full((count, n), np.nan)
    k_lanes(jacs, lo, hi, task.first, task.m, new_k_lane_buffers(n), k, worst, sig)
    return k, worst, sig


def assert_same_bits(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> None:
    """Every array of ``a`` equals the one of ``b`` bit for bit (NaN and -0.0 included)."""
    for x, y in zip(a, b, strict=True):
        assert x.dtype == y.dtype and x.shape == y.shape
        assert np.array_equal(x.view(np.int64), y.view(np.int64)), np.flatnonzero(x != y)


def stack(rng: np.random.Generator, kind: str, count: int, n: int = 7) -> np.ndarray:
    """``count`` Jacobians of one kind: random, near-singular, tied, rank-deficient, ...."""
    out = np.empty((count, 6, n))
    for s in range(count):
        jac = random_realizable_jacobian(rng, n, scale=rng.uniform(0.3, 2.3))
        if kind == "near":  # one ^fJ nearly singular: K about delta / 10
            d = rng.normal(size=6)
            jac[:, 5 % n] = jac[:, 1] + 10.0 ** rng.uniform(-11, -4) * d / np.linalg.norm(d)
        elif kind == "tied":  # two equal columns: their sigmas tie, the others are 0
            jac[:, 4 % n] = jac[:, 2]
        elif kind == "rank5":
            u, sv, vt = np.linalg.svd(jac, full_matrices=False)
            sv[-1] = 0.0
            jac = (u * sv) @ vt
        elif kind == "zero_column":
            jac[:, s % n] = 0.0
        elif kind == "integer":  # exact zeros and ties in the reductions
            jac = np.round(2.0 * jac)
        out[s] = jac
    return np.ascontiguousarray(out)


KINDS = ["random", "near", "tied", "rank5", "zero_column", "integer"]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("task", sorted(ROWS))
def test_lanes_equal_k_measure_bit_for_bit(kind: str, task: str) -> None:
    """Every K, worst joint and ^f sigma_m of 2 blocks and a part block, as k_measure's."""
    rng = np.random.default_rng([31, KINDS.index(kind), sorted(ROWS).index(task)])
    jacs = stack(rng, kind, 2 * LANES + 5)
    assert_same_bits(lanes(jacs, ROWS[task]), scalar(jacs, ROWS[task]))


def test_lanes_of_a_mixed_block() -> None:
    """Lanes that stop at once (a zero Jacobian), early or late beside each other in one block."""
    rng = np.random.default_rng(41)
    parts = [stack(rng, kind, 6) for kind in KINDS]
    jacs = np.concatenate([*parts, np.zeros((3, 6, 7)), canonical_jacobian(6, 7)[None]])
    jacs = np.ascontiguousarray(jacs[rng.permutation(jacs.shape[0])])
    assert jacs.shape[0] > LANES
    for task in ROWS.values():
        assert_same_bits(lanes(jacs, task), scalar(jacs, task))


@pytest.mark.parametrize(("m", "n"), [(6, 8), (6, 10), (3, 4), (3, 9), (2, 5), (1, 3)])
def test_lanes_of_other_sizes(m: int, n: int) -> None:
    """Sizes without a specialised block (any m <= 6 and n > m), bit for bit."""
    rng = np.random.default_rng(50 + 10 * m + n)
    jacs = stack(rng, "random", LANES + 3, n)
    assert_same_bits(lanes(jacs, TaskRows(0, m)), scalar(jacs, TaskRows(0, m)))


def test_lanes_write_only_their_rows() -> None:
    """``lo .. hi``: the rows before and after are not written."""
    rng = np.random.default_rng(43)
    jacs = stack(rng, "random", 3 * LANES)
    k, worst, sig = lanes(jacs, ROWS["pose"], 7, 7 + LANES + 2)
    ref = scalar(jacs, ROWS["pose"])
    inside = slice(7, 7 + LANES + 2)
    assert_same_bits((k[inside], worst[inside], sig[inside]), tuple(r[inside] for r in ref))
    assert np.isnan(k[:7]).all() and np.isnan(k[7 + LANES + 2 :]).all()
    assert (worst[:7] == -1).all() and np.isnan(sig[7 + LANES + 2 :]).all()


@pytest.mark.parametrize("task", ["pose", "position"])
def test_batch_engine_runs_on_the_lanes(task: str) -> None:
    """``BatchEngine.fault_tolerance`` (batch_k): k_measure's bits, and the SVD's values;
    ``BatchEngine.k`` (K alone): the same K and worst joint, bit for bit."""
    arm = load_robot("robot1")
    engine = BatchEngine(arm)
    qs = arm.random_configurations(3 * LANES + 1, np.random.default_rng(44))
    k, worst, sig = engine.fault_tolerance(qs, task)  # type: ignore[arg-type]
    jacs = np.ascontiguousarray(engine.fk_jacobian(qs)[2])
    ref_k, ref_worst, ref_sig = scalar(jacs, ROWS[task])
    assert_same_bits((k, worst - 1, sig), (ref_k, ref_worst, ref_sig))
    assert_same_bits(engine.k(qs, task), (k, worst))  # type: ignore[arg-type]
    rows = slice(0, 6) if task == "pose" else slice(0, 3)
    for s in range(0, qs.shape[0], 17):
        jac = jacs[s, rows]
        svd = [np.linalg.svd(np.delete(jac, f, 1), compute_uv=False)[-1] for f in range(7)]
        np.testing.assert_allclose(sig[s], svd, rtol=1e-9, atol=1e-12)


def least(jacs: np.ndarray, lo: int = 0, hi: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`k_lanes_least` (the pose task) of rows ``lo .. hi - 1`` (the others stay NaN / -1)."""
    count, n = jacs.shape[0], jacs.shape[2]
    hi = count if hi is None else hi
    k, worst = np.full(count, np.nan), np.full(count, -1)
    k_lanes_least(jacs, lo, hi, 0, new_k_lane_buffers(n), k, worst, 1.0)
    return k, worst


@pytest.mark.parametrize("kind", KINDS)
def test_least_equals_k_lanes_bit_for_bit(kind: str) -> None:
    """K and the worst joint without the sigmas: k_lanes's (hence k_measure's) bits."""
    rng = np.random.default_rng([32, KINDS.index(kind)])
    jacs = stack(rng, kind, 3 * LANES + 7)
    assert_same_bits(least(jacs), lanes(jacs, ROWS["pose"])[:2])


@pytest.mark.parametrize("n", [7, 8, 10])
def test_least_of_equal_sigmas(n: int) -> None:
    """The paper's optimal Jacobian turned about (every ^f sigma equal, every joint the worst
    within rounding), and perturbed by 1e-14: the first worst joint and K, bit for bit."""
    rng = np.random.default_rng(60 + n)
    jacs = []
    for s in range(2 * LANES + 3):
        jac = special_ortho_group.rvs(6, random_state=rng) @ canonical_jacobian(6, n)
        jacs.append(jac + (1e-14 * rng.normal(size=jac.shape) if s % 2 else 0.0))
    stacked = np.ascontiguousarray(np.array(jacs))
    k, worst = least(stacked)
    assert_same_bits((k, worst), lanes(stacked, ROWS["pose"])[:2])
    assert len(set(worst.tolist())) > 2  # the ties resolve to different joints


@pytest.mark.parametrize("n", [8, 10])
def test_least_of_other_joint_counts(n: int) -> None:
    rng = np.random.default_rng(70 + n)
    jacs = stack(rng, "random", LANES + 9, n)
    assert_same_bits(least(jacs), lanes(jacs, ROWS["pose"])[:2])


def test_least_writes_only_its_rows() -> None:
    """``lo .. hi``: the rows before and after are not written."""
    rng = np.random.default_rng(45)
    jacs = stack(rng, "near", 3 * LANES)
    k, worst = least(jacs, 5, 5 + LANES + 3)
    ref = lanes(jacs, ROWS["pose"])
    inside = slice(5, 5 + LANES + 3)
    assert_same_bits((k[inside], worst[inside]), (ref[0][inside], ref[1][inside]))
    assert np.isnan(k[:5]).all() and np.isnan(k[5 + LANES + 3 :]).all()
    assert (worst[:5] == -1).all() and (worst[5 + LANES + 3 :] == -1).all()


def test_least_checks_the_joints_it_set_aside() -> None:
    """The check of the joints set aside: with every unfinished joint set aside after its
    first step (``scale=-inf``) each lane has no K yet, so every such joint fails the
    check and is iterated to the end: the same bits again."""
    rng = np.random.default_rng(46)
    jacs = np.concatenate([stack(rng, kind, 9) for kind in KINDS])
    k, worst = np.full(len(jacs), np.nan), np.full(len(jacs), -1)
    k_lanes_least(jacs, 0, len(jacs), 0, new_k_lane_buffers(7), k, worst, -np.inf)
    assert_same_bits((k, worst), lanes(jacs, ROWS["pose"])[:2])
