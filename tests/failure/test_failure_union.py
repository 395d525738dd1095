"""The union of the two post-failure methods (ftrobot.failure.union)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import InvalidOptionError
from ftrobot.failure.grid import FailureAnalysis, FailureOptions, failure_analysis
from ftrobot.failure.loops import METHODS, LoopFailure, loop_failure
from ftrobot.failure.union import UnionFailure, union_failure
from ftrobot.workspace.analysis import Analysis, analyze
from ftrobot.workspace.options import VolumeOptions

# The certificate of test_failure_loops: a configuration with q_f = theta exactly, built from
# the traced loop points and checked with Pinocchio's FK of the URDF (one home for it).
from conftest import check_loop_certificate, run_cli

OPTIONS = VolumeOptions(samples=240, seed=4, restarts=2, self_motion=True)
GRID = FailureOptions(joints=(2, 6), angles=(-1.0, 2.0))

Run = tuple[Analysis, LoopFailure, FailureAnalysis, UnionFailure]


@pytest.fixture(scope="module", params=["robot1", "robot2"])
def run(request: pytest.FixtureRequest) -> tuple[ArmModel, Run]:
    arm = request.getfixturevalue(request.param)
    pre = analyze(arm, OPTIONS, reach_samples=2000)
    loops = loop_failure(arm, pre, GRID)
    ik = failure_analysis(arm, failure=GRID, pre=pre)
    return arm, (pre, loops, ik, union_failure(loops, ik))


def test_union_counts_are_the_union_of_the_flags(run: tuple[ArmModel, Run]) -> None:
    """Per lock: at least each method, at most their sum, exactly |A_ik or A_loop| in A."""
    _, (_, loops, ik, union) = run
    before = ik.pre_reached("pose")
    assert union.union.methods == {"position": "ik", "pose": "union"}
    assert union.result.tasks == ("position", "pose")
    some_gain = 0
    for lu, lp, li, c in zip(
        union.result.locks, loops.result.locks, ik.locks, union.contributions, strict=True
    ):
        a, b = lp.reached["pose"], li.reached["pose"]
        n_a, n_b = int(np.sum(a & before)), int(np.sum(b & before))
        n_u = lu.retained["pose"].count
        assert max(n_a, n_b) <= n_u <= n_a + n_b
        assert n_u == len(set(np.flatnonzero(a & before)) | set(np.flatnonzero(b & before)))
        assert lu.retained["pose"].of == int(before.sum())
        assert lu.measures["pose"].count == int(np.sum(a | b))
        # what each method contributes, from the two runs' flags
        assert (c.only_loops, c.only_ik) == (int(np.sum(a & ~b)), int(np.sum(b & ~a)))
        assert c.union.count == n_u and c.loops.count == n_a and c.ik.count == n_b
        assert c.gain.count == n_u - max(n_a, n_b)
        some_gain += c.gain.count
        # the position task is the IK run's, untouched
        np.testing.assert_array_equal(lu.reached["position"], li.reached["position"])
        assert lu.retained["position"] == li.retained["position"]
    assert some_gain > 0  # on this grid each method finds poses the other misses
    assert union.union.continuum == loops.continuum


def test_union_beyond_the_ik_has_loop_certificates(run: tuple[ArmModel, Run]) -> None:
    """Every pose the union retains and the IK method does not has a configuration with
    q_f = theta exactly that reaches it (Pinocchio FK of the URDF)."""
    arm, (pre, _, ik, union) = run
    checked = 0
    for lu, li in zip(union.result.locks, ik.locks, strict=True):
        for s in np.flatnonzero(lu.reached["pose"] & ~li.reached["pose"]):
            check_loop_certificate(arm, pre, int(s), lu.lock.joint, lu.lock.angle)
            checked += 1
    assert checked > 0


def test_union_is_the_loops_when_the_ik_adds_nothing(run: tuple[ArmModel, Run]) -> None:
    """An IK run that retains only what the loops retain leaves the loop method's result."""
    _, (_, loops, ik, _) = run
    locks = tuple(
        replace(li, reached={**li.reached, "pose": li.reached["pose"] & lp.reached["pose"]})
        for li, lp in zip(ik.locks, loops.result.locks, strict=True)
    )
    union = union_failure(
        loops, replace(ik, options=replace(ik.options, tasks=("pose",)), locks=locks)
    )
    assert union.result.tasks == ("pose",) and union.union.methods == {"pose": "union"}
    for lu, lp, c in zip(union.result.locks, loops.result.locks, union.contributions, strict=True):
        np.testing.assert_array_equal(lu.reached["pose"], lp.reached["pose"])
        assert lu.retained["pose"] == lp.retained["pose"]
        assert lu.measures["pose"] == lp.measures["pose"]
        assert c.only_ik == 0 and c.gain.count == 0
    assert union.result.guaranteed("pose") == loops.result.guaranteed("pose")
    assert union.result.least_retained("pose") == loops.result.least_retained("pose")


def test_union_refuses_runs_that_differ(run: tuple[ArmModel, Run]) -> None:
    """Another grid, other samples, no pose task or a second union: one clear error."""
    arm, (pre, loops, ik, union) = run
    other_grid = failure_analysis(
        arm, failure=FailureOptions(joints=(2,), angles=(-1.0,), tasks=("pose",)), pre=pre
    )
    with pytest.raises(InvalidOptionError, match="different joints or angles"):
        union_failure(loops, other_grid)
    with pytest.raises(InvalidOptionError, match="IK method's pose task"):
        union_failure(loops, replace(ik, options=replace(ik.options, tasks=("position",))))
    with pytest.raises(InvalidOptionError, match="loop method's pose task"):
        union_failure(union.union, ik)
    other = analyze(arm, replace(OPTIONS, seed=5, self_motion=False), reach_samples=2000)
    with pytest.raises(InvalidOptionError, match="different pre-failure samples"):
        union_failure(loops, replace(ik, pre=other))


# --- the command ---------------------------------------------------------------------------

SMALL = ["--samples", "60", "--reach-samples", "200", "--restarts", "1", "--joints", "4"]


def _files(store: Path) -> list[tuple[Path, bytes | None]]:
    """Every path under ``store`` with its bytes (None: a folder)."""
    return sorted(
        (p.relative_to(store), p.read_bytes() if p.is_file() else None) for p in store.rglob("*")
    )


def test_cli_union(tmp_path: Path) -> None:
    """--method union: the loop mode's keys plus the contributions, the loop mode's continuum
    and position task; stores of another method and --task position refused."""
    assert METHODS == ("ik", "loops", "union")
    from ftrobot.commands.failure import METHOD_CHOICES

    assert METHOD_CHOICES == METHODS
    common = ["failure", "robot1", "--angles", "2", *SMALL, "--no-progress"]
    out = {m: tmp_path / f"{m}.json" for m in ("loops", "union")}
    for m in ("loops", "union"):
        argv = [*common, "--method", m, "--store", str(tmp_path / m), "--json", str(out[m])]
        code, stdout, _ = run_cli(argv)
        assert code == 0, stdout
    assert "only loops" in stdout and "cover the self-motion loops only" in stdout
    loops, union = (json.loads(out[m].read_text()) for m in ("loops", "union"))
    assert set(union) == set(loops) | {"contributions_6d", "continuum_scope"}
    assert union["methods"] == {"position": "ik", "pose": "union"}
    assert union["continuum_6d"] == loops["continuum_6d"]
    assert union["pre"] == loops["pre"]
    assert len(union["contributions_6d"]) == len(union["locks"]) == len(loops["locks"])
    for lu, lp, c in zip(union["locks"], loops["locks"], union["contributions_6d"], strict=True):
        assert lu["retained_r"] == lp["retained_r"]  # both by the IK, same samples
        assert c["loops"] == lp["retained_6d"] and c["union"] == lu["retained_6d"]
        extra = c["only_ik"]["count"]
        assert lu["retained_6d"]["count"] == lp["retained_6d"]["count"] + extra
    # a store of another method is refused, one line, nothing in it touched
    ik_store = tmp_path / "ik"
    code, _, _ = run_cli([*common, "--angles", "1", "--store", str(ik_store)])
    assert code == 0
    old_ik = tmp_path / "old"  # an IK store from before method.json: lock folders only
    (old_ik / "lock4_+0.000000000rad").mkdir(parents=True)
    for store, made in ((tmp_path / "loops", "loops"), (ik_store, "ik"), (old_ik, "ik")):
        before = _files(store)
        code, _, err = run_cli([*common, "--method", "union", "--store", str(store)])
        assert code == 2 and f"--method {made}" in err and len(err.strip().splitlines()) == 1
        assert _files(store) == before
    before = _files(tmp_path / "union")
    code, _, err = run_cli([*common, "--method", "loops", "--store", str(tmp_path / "union")])
    assert code == 2 and "--method union" in err and len(err.strip().splitlines()) == 1
    assert _files(tmp_path / "union") == before
    code, _, err = run_cli(["failure", "robot1", "--method", "union", "--task", "position"])
    assert code == 2 and "--method ik" in err and len(err.strip().splitlines()) == 1
