"""V_FT_best and V_FT_loop: the compiled self-motion stage over a volume run's samples."""

from __future__ import annotations

import numpy as np
import pytest

from ftrobot.exceptions import FtrobotError, InvalidOptionError
from ftrobot.kinematics import trace_kernel as tk
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.self_motion import trace_self_motion
from ftrobot.workspace.classify import POSE_ANY, POSE_DESIGN
from ftrobot.workspace.estimate import Thresholds, estimate_volumes, fault_tolerant_mask
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.results import SampleResults
from ftrobot.workspace.self_motion_volumes import (
    loop_masks,
    self_motion_convergence,
    self_motion_volumes,
    trace_sample_loops,
)
from ftrobot.workspace.volumes import run_volumes

R_MAX = 9.4075  # Robot 1's R_max [m] (a smaller ball only changes which samples are inside)
OPTIONS = VolumeOptions(samples=256, seed=5, restarts=3, k_min=(0.2, 0.1, 0.0), chunk=100)


@pytest.fixture(scope="module")
def run(robot1):  # type: ignore[no-untyped-def]
    engine = BatchEngine(robot1)
    results = run_volumes(engine, R_MAX, OPTIONS)
    thresholds = Thresholds.resolve(OPTIONS, robot1.k(robot1.design_q, "pose"))
    sm = self_motion_volumes(engine, R_MAX, OPTIONS, results, thresholds)
    return engine, results, thresholds, sm


def test_traced_exactly_the_6d_samples(run) -> None:  # type: ignore[no-untyped-def]
    """A loop per 6-D-reached sample, none elsewhere; it starts at K of the classification."""
    _engine, results, _th, sm = run
    traced = sm.loops.stop != tk.NOT_TRACED
    reached = (results.flags & POSE_ANY) != 0
    assert reached.sum() > 20  # enough samples for the comparisons to mean something
    np.testing.assert_array_equal(traced, reached)
    np.testing.assert_array_equal(sm.loops.k_start[traced], results.k_any[traced])
    design = (results.flags & POSE_DESIGN) != 0
    np.testing.assert_array_equal(sm.loops.design[traced] == 1, design[traced])
    assert np.all(sm.loops.k_max[traced] >= sm.loops.k_start[traced])
    assert np.all(sm.loops.k_min[traced] <= sm.loops.k_start[traced])


def test_ordering_per_sample_and_in_the_counts(run) -> None:  # type: ignore[no-untyped-def]
    """V_FT_loop <= V_FT <= V_FT_best for every threshold, sample by sample and in the counts."""
    _engine, results, thresholds, sm = run
    report = estimate_volumes(results, R_MAX, OPTIONS, thresholds)
    strict = 0
    for value, label in zip(thresholds.values, thresholds.labels, strict=True):
        ft = fault_tolerant_mask(results, value, "endpoint", OPTIONS.k_floor)
        best, loop = loop_masks(sm.loops, value, OPTIONS.k_floor)
        assert not np.any(loop & ~ft) and not np.any(ft & ~best)
        lo = sm.measures[f"V_FT_loop({label})"].count
        mid = report.measures[f"V_FT({label})"].count
        hi = sm.measures[f"V_FT_best({label})"].count
        assert lo <= mid <= hi
        strict += hi > mid
    assert strict > 0  # the loop does find more fault tolerance than the IK endpoint


def test_loops_match_the_python_tracer(run) -> None:  # type: ignore[no-untyped-def]
    """The stage's loop summaries are the tracer's, from the IK solution of the same sample."""
    engine, results, _th, sm = run
    from ftrobot.workspace.sampling import workspace_samples

    design = np.flatnonzero((results.flags & POSE_DESIGN) != 0)[:3]
    c = engine.chain
    block = workspace_samples(
        OPTIONS.seed, 0, OPTIONS.samples, 1.1 * R_MAX, c.lower, c.upper, OPTIONS.restarts
    )
    for s in design:
        ik = engine.ik(block.positions[s : s + 1], block.rotations[s : s + 1])
        assert ik.success[0]
        loop = trace_self_motion(engine, ik.q[0])
        assert loop.k_start == pytest.approx(sm.loops.k_start[s], abs=1e-12)
        assert loop.k_max == pytest.approx(sm.loops.k_max[s], rel=1e-9)
        assert loop.length == pytest.approx(sm.loops.length[s], rel=1e-9)
        assert tk.STOP_REASONS.index(loop.stop_reason) == sm.loops.stop[s]


def test_independent_of_chunks_and_threads(robot1, run) -> None:  # type: ignore[no-untyped-def]
    """Another chunk size gives the same per-sample loops, bit for bit."""
    engine, results, _th, sm = run
    import dataclasses

    other = trace_sample_loops(engine, R_MAX, dataclasses.replace(OPTIONS, chunk=77), results)
    for a, b in zip(other, sm.loops, strict=True):
        np.testing.assert_array_equal(a, b)


def test_estimates_and_convergence(run) -> None:  # type: ignore[no-untyped-def]
    """Counts are the masks' counts over the same N; convergence ends at the full estimate."""
    _engine, results, thresholds, sm = run
    best, loop = loop_masks(sm.loops, 0.2, OPTIONS.k_floor)
    assert sm.measures["V_FT_best(K>0.2)"].count == int(best.sum())
    assert sm.measures["V_FT_loop(K>0.2)"].count == int(loop.sum())
    assert all(e.samples == len(results) for e in sm.measures.values())
    points = self_motion_convergence(sm.loops, R_MAX, OPTIONS, thresholds, [100, 256])
    last = {p.measure: p for p in points if p.samples == 256}
    assert set(last) == set(sm.measures)
    for name, est in sm.measures.items():
        assert last[name].value == est.value
    d = sm.distribution()
    assert d["traced"] == int((sm.loops.stop != tk.NOT_TRACED).sum())
    q = d["k_max"]["quantiles"]
    assert q == sorted(q) and 0 <= q[0]


def test_a_changed_run_is_refused(run) -> None:  # type: ignore[no-untyped-def]
    """Per-sample results that the rerun IK does not repeat raise (never a silent trace)."""
    engine, results, _th, _sm = run
    changed = SampleResults(*(a.copy() for a in results.arrays))
    s = int(np.flatnonzero(changed.flags & POSE_DESIGN)[0])
    changed.iterations[s] += 1
    with pytest.raises(FtrobotError, match="rerun IK differs"):
        trace_sample_loops(engine, R_MAX, OPTIONS, changed)


def test_bad_input(robot1) -> None:  # type: ignore[no-untyped-def]
    """The 3-D task and arms without one degree of redundancy are refused."""
    with pytest.raises(InvalidOptionError, match="6-D task"):
        VolumeOptions(task="position", self_motion=True)
    engine = BatchEngine(robot1).truncated(6)
    with pytest.raises(InvalidOptionError, match="7 joints"):
        trace_sample_loops(engine, R_MAX, OPTIONS, SampleResults.empty(4))


def test_cli_self_motion(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """``analyze --self-motion`` adds the measures and a key; without it the keys are unchanged."""
    import json

    from ftrobot.cli import main

    base = ["analyze", "robot1", "--samples", "120", "--reach-samples", "2000", "--no-progress"]
    with_sm, without = tmp_path / "sm.json", tmp_path / "plain.json"
    store = ["--store", str(tmp_path / "s")]
    assert main([*base, *store, "--self-motion", "--json", str(with_sm)]) == 0
    out = capsys.readouterr().out
    assert "V_FT_best(K>0.2)" in out and "V_FT_loop(K>0)" in out and "loops traced" in out
    assert main([*base, *store, "--json", str(without)]) == 0
    a, b = json.loads(with_sm.read_text()), json.loads(without.read_text())
    assert set(a) - set(b) == {"self_motion"} and set(b) <= set(a)
    extra = set(a["measures"]) - set(b["measures"])
    assert extra == {f"V_FT_{k}(K>{t})" for k in ("best", "loop") for t in ("0.2", "0")}
    assert set(a["measures"]["V_FT_best(K>0.2)"]) == set(b["measures"]["V_FT(K>0.2)"])
    for name in b["measures"]:
        assert a["measures"][name] == b["measures"][name]
    assert main([*base, "--self-motion", "--task", "position"]) == 2
    assert "6-D task" in _one_line(capsys.readouterr().err)


def _one_line(text: str) -> str:
    lines = [line for line in text.splitlines() if line.strip()]
    assert len(lines) == 1, text
    return lines[0]
