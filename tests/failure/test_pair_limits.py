"""Artificial limits against two failures (ftrobot.failure.pair_limits, limits --failures 2)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ftrobot.arm.model import ArmModel
from ftrobot.arm.robots import load_robot
from ftrobot.failure.box import JointBox, make_box, physical_box
from ftrobot.failure.box_search import SideLattice, pattern_search
from ftrobot.failure.grid import failure_analysis
from ftrobot.failure.limits import LimitsOptions
from ftrobot.failure.pair_limits import PairPositionFTW, prepare_two
from ftrobot.failure.pairs import PairOptions, locked_pair, two_failure_analysis
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.analysis import Analysis, analyze
from ftrobot.workspace.classify import POS_ANY
from ftrobot.workspace.options import VolumeOptions

from conftest import run_cli

OPTIONS = VolumeOptions(samples=500, seed=3, restarts=2)
REACH = 4000
#: The limits study's grid in these tests: 2 angles a joint plus the design angle.
STUDY = LimitsOptions(tasks=("position",), angle_count=2, reach_samples=REACH, failures=2)


@pytest.fixture(scope="module")
def pre1(robot1: ArmModel) -> Analysis:
    return analyze(robot1, OPTIONS, reach_samples=REACH)


@pytest.fixture(scope="module")
def ev1(robot1: ArmModel, pre1: Analysis) -> PairPositionFTW:
    ev = prepare_two(robot1, pre1, STUDY).evaluator
    assert isinstance(ev, PairPositionFTW)
    return ev


def lattice(arm: ArmModel, ev: PairPositionFTW) -> SideLattice:
    return SideLattice(physical_box(arm), [ev.grid_of(j) for j in range(1, arm.n + 1)])


def random_boxes(arm: ArmModel, ev: PairPositionFTW, count: int, seed: int) -> list[JointBox]:
    """Boxes on the lock grid: each side from one grid angle to another (every side holds one)."""
    lat = lattice(arm, ev)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        state = []
        for f, g in enumerate(lat.grids):
            m = len(g)
            if lat.wraps[f]:
                i = int(rng.integers(m))
                state.append((i, i + int(rng.integers(m + 1))))
            else:
                i, j = sorted(int(x) for x in rng.integers(m, size=2))
                state.append((i, j))
        out.append(lat.box(tuple(state)))
    return out


def test_physical_limits_are_failures_guaranteed_two(robot1: ArmModel, pre1: Analysis) -> None:
    """(a) B = physical limits: FTW2 is `failure --failures 2`'s guaranteed_two, same grid."""
    pair_opts = PairOptions(angle_count=3)
    grid_opts = pair_opts.single(robot1)
    ev = prepare_two(robot1, pre1, STUDY, grid_options=grid_opts).evaluator
    single = failure_analysis(robot1, pre=pre1, failure=grid_opts, reach_samples=REACH)
    two = two_failure_analysis(robot1, pairs=pair_opts, reach_samples=REACH, single=single)
    want = two.single.pre_reached("position").copy()
    for p in two.pairs:
        want &= p.reached
    w, got = ev.count_box(physical_box(robot1))
    assert np.array_equal(w, (pre1.results.flags & POS_ANY) != 0)
    assert np.array_equal(got, want)
    assert int(got.sum()) == two.guaranteed_two()[1].count
    assert ev.ftw_count(physical_box(robot1)) == int(want.sum())
    assert len(ev.pairs) == 21


def test_two_failures_keep_no_more_than_one(robot1: ArmModel, ev1: PairPositionFTW) -> None:
    """(b) FTW2(B) ⊆ FTW1(B) sample by sample; the packed AND is the plain one."""
    boxes = [physical_box(robot1), *random_boxes(robot1, ev1, 40, 7)]
    some = 0
    for box in boxes:
        w, one, two = ev1.count_all(box)
        assert np.all(one[two]) and np.all(w[one])
        assert ev1.ftw_count(box) == int(two.sum())
        assert ev1.ftw1_count(box) == int(one.sum())
        want = w.copy()
        for f, g in ev1.pairs:
            i = ev1.single.inside(box, f - 1)
            j = ev1.single.inside(box, g - 1)
            want &= ev1.reach_of((f, g))[np.ix_(i, j)].all(axis=(0, 1))
        assert np.array_equal(two, want)
        some += int(two.sum() < one.sum())
    assert some > 0  # a second failure costs something somewhere
    # a pair's reach is inside both single locks' at the same angles
    for (f, g), reach in ((p, ev1.reach_of(p)) for p in ev1.pairs):
        rf, rg = ev1.single.reach[f - 1], ev1.single.reach[g - 1]
        assert np.all(reach <= rf[:, None, :]) and np.all(reach <= rg[None, :, :])


def test_pairs_with_a_joint_that_does_not_move_the_tool_point_are_one_failure() -> None:
    """(c) PA-10's joint 7 turns about an axis through the tool point: a pair (f, 7) is the
    failure of f alone, at every angle of joint 7, and joint 7's side does not change FTW2."""
    pa10 = load_robot("pa10")
    pre = analyze(pa10, VolumeOptions(samples=400, seed=2, restarts=10), reach_samples=REACH)
    ev = prepare_two(pa10, pre, STUDY).evaluator
    assert isinstance(ev, PairPositionFTW)
    for f in range(1, 7):
        r = ev.reach_of((f, 7))
        assert all(np.array_equal(r[:, 0], r[:, j]) for j in range(r.shape[1]))
        single = ev.single.reach[f - 1] & ev.before
        # Any configuration of the arm with f locked reaching x is one of the arm with f and 7
        # locked (joint 7 set to its angle): the same positions. The pair's IK may only miss
        # some (its random restarts are other draws): with 10 restarts 0-2% of them, measured.
        assert np.all(single[r[:, 0]])
        assert r[:, 0].sum() >= 0.97 * single.sum(), (f, r[:, 0].sum(), single.sum())
    m7 = len(ev.grid_of(7))
    lat = lattice(pa10, ev)
    design = [int(np.argmin(np.abs(ev.grid_of(j) - pa10.design_q[j - 1]))) for j in range(1, 7)]
    states = [lat.nearest(box)[:6] for box in random_boxes(pa10, ev, 6, 4)]
    states += [tuple((d, d) for d in design), tuple((max(d - 1, 0), d) for d in design)]
    kept = 0
    for state in states:
        boxes = [lat.box((*state, side)) for side in ((0, m7 - 1), (0, 0), (1, m7 - 1))]
        surv = [ev.survives(box) for box in boxes]
        assert all(np.array_equal(s, surv[0]) for s in surv[1:])
        for f in range(1, 7):
            per = [ev.pair_survival(box, (f, 7)) for box in boxes]
            assert all(p is not None and np.array_equal(p, per[0]) for p in per)
            kept += int(np.count_nonzero(per[0]))
    assert kept > 0
    got = [ev.count_box(lat.box((*states[-1], side))) for side in ((0, m7 - 1), (1, 1))]
    assert np.array_equal(got[0][0], got[1][0]) and np.array_equal(got[0][1], got[1][1])


def test_ftw2_samples_survive_random_pairs_of_locks(robot1: ArmModel, ev1: PairPositionFTW) -> None:
    """(d) Samples counted in FTW2(B) are reached by the doubly locked arm's IK at random angles
    inside B (not on the grid)."""
    lat = lattice(robot1, ev1)
    c = robot1.design_q
    start = lat.outward(make_box(robot1, c - 1.0, c + 1.0))
    state, _, _ = pattern_search(ev1.ftw_count, lat, start, (2, 1), 300)
    box = lat.box(state)
    _, two = ev1.count_box(box)
    samples = np.flatnonzero(two)
    assert samples.size >= 10, samples.size
    rng = np.random.default_rng(5)
    tried = missed = 0
    for _ in range(30):
        f, g = ev1.pairs[int(rng.integers(len(ev1.pairs)))]
        angles = []
        for j in (f, g):
            a = float(box.lower[j - 1] + rng.uniform() * box.width[j - 1])
            if robot1.wraps[j - 1]:
                a = float(robot1.lower[j - 1] + (a - robot1.lower[j - 1]) % (2 * math.pi))
            angles.append(a)
        arm = locked_pair(robot1, (f, angles[0]), (g, angles[1]))
        engine = BatchEngine(arm)
        rows = rng.choice(samples, size=min(15, samples.size), replace=False)
        targets = ev1.single.positions[rows]
        ok = engine.ik(targets, q0=arm.design_q, mode="position").success
        for _ in range(40):
            if ok.all():
                break
            q0 = rng.uniform(arm.lower, arm.upper, size=(len(rows), arm.n))
            ok |= engine.ik(targets, q0=q0, mode="position").success
        tried += len(rows)
        missed += int(np.count_nonzero(~ok))
    assert tried >= 300
    # the grid is optimistic between its angles: a miss or two of a few hundred is allowed
    assert missed <= 0.02 * tried, f"{missed} of {tried} not reached"


def test_limits_cli_two_failures(tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    argv = ["limits", "robot1", "--task", "position", "--failures", "2", "--samples", "200"]
    argv += ["--restarts", "1", "--starts", "2", "--reach-samples", "2000", "--angles", "2"]
    code, stdout, stderr = run_cli([*argv, "--no-progress", "--json", str(out)])
    assert code == 0, stderr
    assert "two failures" in stdout and "FTW2" in stdout
    data = json.loads(out.read_text())
    t = data["tasks"]["position"]
    assert data["tasks"]["pose"] is None and t["failures"] == 2
    for key in ("box", "physical", "optimised", "search_ftw_count", "starts", "tradeoff"):
        assert key in t
    for m in (t["physical"], t["optimised"], *t["starts"], *t["tradeoff"]):
        assert {"FTW", "FTW2"} <= set(m)
        assert m["FTW2"]["count"] <= m["FTW"]["count"] <= (m["W"]["count"] if "W" in m else 200)
    assert len(t["two_failures"]["pairs"]) == 21


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--task", "pose"], "--task position"),
        (["--task", "both"], "--task position"),
        ([], "--task position"),
        (["--failures", "3", "--task", "position"], "--failures"),
    ],
)
def test_two_failures_in_6d_are_refused(tmp_path: Path, extra: list[str], message: str) -> None:
    out = tmp_path / "r.json"
    argv = ["limits", "robot1", "--failures", "2", *extra, "--json", str(out)]
    code, _, stderr = run_cli(argv)
    assert code == 2
    assert len(stderr.strip().splitlines()) == 1 and message in stderr
    assert not out.exists()
