"""V_FT_best and V_FT_loop: the compiled self-motion stage over a volume run's samples."""

from __future__ import annotations

import numpy as np
import pytest

from ftrobot.exceptions import FtrobotError, InvalidOptionError
from ftrobot.kinematics import trace_kernel as tk
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.self_motion import TraceOptions, trace_self_motion
from ftrobot.workspace.classify import POSE_ANY, POSE_DESIGN
from ftrobot.workspace.estimate import Thresholds, estimate_volumes, fault_tolerant_mask
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.results import SampleResults
from ftrobot.workspace.self_motion_volumes import (
    band_thresholds,
    loop_masks,
    on_loop,
    pose_solutions,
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


def test_k_best_converged_at_the_default_step(run) -> None:  # type: ignore[no-untyped-def]
    """The largest K per pose and per first loop at 0.1 rad equal a 0.01 rad trace's within 1e-4.

    K's peaks are kinks between recorded points; the tracer refines them
    (``tests/kinematics/test_peak_refinement.py``), so V_FT_best does not
    depend on the step.
    """
    engine, results, _th, sm = run
    fine = trace_sample_loops(engine, R_MAX, OPTIONS, results, TraceOptions(step=0.01))
    traced = sm.loops.stop != tk.NOT_TRACED
    for name in ("k_best", "k_max"):
        coarse_k, fine_k = getattr(sm.loops, name)[traced], getattr(fine, name)[traced]
        np.testing.assert_allclose(coarse_k, fine_k, rtol=0, atol=1e-4, err_msg=name)


def test_independent_of_chunks_and_threads(robot1, run) -> None:  # type: ignore[no-untyped-def]
    """Another chunk size, on one thread, gives the same per-sample loops, bit for bit."""
    engine, results, _th, sm = run
    import dataclasses

    import numba

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        other = trace_sample_loops(engine, R_MAX, dataclasses.replace(OPTIONS, chunk=77), results)
    finally:
        numba.set_num_threads(threads)
    for a, b in zip(other, sm.loops, strict=True):
        np.testing.assert_array_equal(a, b)


def test_every_solution_adds_to_the_first(run) -> None:  # type: ignore[no-untyped-def]
    """The first solution's loop is the same with or without the other solutions; K best grows."""
    engine, results, _th, sm = run
    first = trace_sample_loops(engine, R_MAX, OPTIONS, results, all_solutions=False)
    for name in ("stop", "design", "k_start", "k_max", "k_min", "length", "size", "check"):
        np.testing.assert_array_equal(getattr(first, name), getattr(sm.loops, name))
    traced = sm.loops.stop != tk.NOT_TRACED
    np.testing.assert_array_equal(first.k_best[traced], first.k_max[traced])
    assert np.all(first.loops[traced] == 1)
    loops, sols = sm.loops.loops[traced], sm.loops.solutions[traced]
    assert np.all(sm.loops.k_best[traced] >= sm.loops.k_max[traced])
    assert np.all((loops >= 1) & (loops <= sols) & (sols <= OPTIONS.restarts + 1))
    assert np.all(sm.loops.steps[traced] >= first.steps[traced])
    assert np.any(loops > 1)  # some poses of Robot 1 have several separate loops
    for value in (0.2, 0.1, 0.0):
        more, _ = loop_masks(sm.loops, value, OPTIONS.k_floor)
        fewer, _ = loop_masks(first, value, OPTIONS.k_floor)
        assert not np.any(fewer & ~more)
    assert sum(sm.loops_per_pose().values()) == int(traced.sum())
    assert sum(sm.solutions_per_pose().values()) == int(traced.sum())


def test_threshold_mode_gives_the_same_measures(run) -> None:  # type: ignore[no-untyped-def]
    """The tracer's threshold mode: the same paths and masks; K extremes only in the same band."""
    engine, results, thresholds, sm = run
    fast = self_motion_volumes(engine, R_MAX, OPTIONS, results, thresholds, exact_k=False)
    a, b = sm.loops, fast.loops
    for name in ("stop", "design", "k_start", "length", "size", "steps", "check", "loops"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
    for name in ("solutions", "lo", "hi", "loop_stop"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
    for value in thresholds.values:
        masks = loop_masks(a, value, OPTIONS.k_floor), loop_masks(b, value, OPTIONS.k_floor)
        for exact, banded in zip(*masks, strict=True):
            np.testing.assert_array_equal(banded, exact)
    assert {k: v.count for k, v in fast.measures.items()} == {
        k: v.count for k, v in sm.measures.items()
    }
    bands = np.array(band_thresholds(thresholds, OPTIONS.k_floor))
    traced = a.stop != tk.NOT_TRACED
    band = lambda x: np.sum(x[:, None] > bands[None, :], axis=1)  # noqa: E731
    np.testing.assert_array_equal(band(b.k_best[traced]), band(a.k_best[traced]))
    watched = traced & (a.design == 1)
    np.testing.assert_array_equal(band(b.k_min[watched]), band(a.k_min[watched]))
    assert np.all(np.isnan(b.k_min[traced & (a.design == 0)]))
    # the banded extremes are K values the loops pass: within the every-point extremes
    assert np.all(b.k_best[traced] <= a.k_best[traced])
    assert np.all(b.k_min[watched] >= a.k_min[watched])
    # and the mode did skip work: the extremes differ where a band was reached early
    assert np.any(b.k_best[traced] < a.k_best[traced])
    assert fast.distribution()["k_best"] is None and sm.distribution()["k_best"] is not None
    assert "loop size median" in fast.summary_line()


def test_threshold_mode_watches_crossings_of_the_design_loop(robot1) -> None:  # type: ignore[no-untyped-def]
    """V_FT_loop's least K in threshold mode: crossings between points count, as in the other mode.

    With bands at K_floor and 0.5 the least K of a design-point loop is
    followed until it falls to K_floor, which a loop's points rarely do; a
    loop through a post-failure singularity then gets K_min = 0 from the
    determinant signs, as the every-point tracer gives it. With a band at
    0.02 the least K stops being followed once a point falls below 0.02.
    """
    engine = BatchEngine(robot1)
    options = VolumeOptions(samples=200, seed=9, restarts=1, k_min=(0.5, 0.0), chunk=200)
    results = run_volumes(engine, R_MAX, options)
    thresholds = Thresholds.resolve(options, robot1.k(robot1.design_q, "pose"))
    exact = trace_sample_loops(engine, R_MAX, options, results)
    bands = band_thresholds(thresholds, options.k_floor)
    fast = trace_sample_loops(engine, R_MAX, options, results, k_bands=bands)
    traced = exact.stop != tk.NOT_TRACED
    assert traced.sum() > 20
    for value in thresholds.values:
        for e, f in zip(
            loop_masks(exact, value, options.k_floor),
            loop_masks(fast, value, options.k_floor),
            strict=True,
        ):
            np.testing.assert_array_equal(f, e)
    design = traced & (exact.design == 1)
    crossed = design & (exact.k_min == 0.0)
    assert crossed.sum() > 5  # design-point loops through a post-failure singularity
    np.testing.assert_array_equal(fast.k_min[crossed], 0.0)
    below = np.sum(exact.k_min[design, None] > np.array(bands)[None, :], axis=1)
    np.testing.assert_array_equal(
        np.sum(fast.k_min[design, None] > np.array(bands)[None, :], axis=1), below
    )
    coarse = trace_sample_loops(engine, R_MAX, options, results, k_bands=[0.02, 0.5])
    low = design & (exact.k_min <= 0.02)
    assert np.any(low) and np.all(coarse.k_min[low] <= 0.02)
    assert np.all(coarse.k_min[design & ~low] > 0.02)
    with pytest.raises(InvalidOptionError, match="k_bands"):
        trace_sample_loops(engine, R_MAX, options, results, k_bands=[-0.1])


def _wrapped_distances(q: np.ndarray, points: np.ndarray, wraps: np.ndarray) -> np.ndarray:
    """Distances from ``q`` to each row of ``points`` [rad], full-turn joints modulo 2 pi."""
    d = points - q
    d = np.where(wraps, (d + np.pi) % (2 * np.pi) - np.pi, d)
    return np.linalg.norm(d, axis=1)


def test_distinct_loops_regrouped_in_numpy(run) -> None:  # type: ignore[no-untyped-def]
    """Solutions grouped by the Python tracer's loops (numpy distances) give the stage's counts."""
    engine, _results, _th, sm = run
    wraps = engine.arm.wraps
    step = 0.1  # the stage's tracer step (TraceOptions default)
    several = np.flatnonzero(sm.loops.loops > 1)[:4]
    assert several.size
    for s in several:
        sols = pose_solutions(engine, R_MAX, OPTIONS, int(s))
        assert len(sols) == sm.loops.solutions[s]
        traced = []
        for q in sols:
            if any(_wrapped_distances(q, loop.points, wraps).min() <= step for loop in traced):
                continue
            traced.append(trace_self_motion(engine, q, step))
        assert len(traced) == sm.loops.loops[s]
        assert traced[0].k_start == sm.loops.k_start[s]
        assert max(loop.k_max for loop in traced) == pytest.approx(sm.loops.k_best[s], rel=1e-9)
        for a in traced:  # each loop's start lies off every other loop
            for b in traced:
                if a is not b:
                    assert _wrapped_distances(a.q, b.points, wraps).min() > step


def test_on_loop_bound_holds_along_a_finer_trace(robot1) -> None:  # type: ignore[no-untyped-def]
    """Every point of the same loop traced with a finer step is within 0.77 h of the h-trace."""
    engine = BatchEngine(robot1)
    h = 0.1
    coarse = trace_self_motion(engine, robot1.design_q, h)
    fine = trace_self_motion(engine, coarse.points[len(coarse.points) // 3], 0.013)
    assert coarse.closed and fine.closed
    pts = tk.new_trace_points(len(coarse.points), engine.n)
    pts.q[:] = coarse.points
    gaps = [_wrapped_distances(q, coarse.points, robot1.wraps).min() for q in fine.points]
    assert max(gaps) <= 0.77 * h
    assert all(on_loop(q, pts, len(coarse.points), h, robot1.wraps) for q in fine.points)
    rng = np.random.default_rng(2)
    near = coarse.points[rng.integers(len(coarse.points), size=200)]
    near = near + rng.normal(scale=0.06, size=near.shape)  # some within h, some not
    inside = [_wrapped_distances(q, coarse.points, robot1.wraps).min() <= h for q in near]
    assert 20 < sum(inside) < 180
    assert [on_loop(q, pts, len(coarse.points), h, robot1.wraps) for q in near] == inside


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
    banded = tmp_path / "bands.json"
    assert main([*base, *store, "--self-motion", "--loop-k", "bands", "--json", str(banded)]) == 0
    c = json.loads(banded.read_text())
    assert c["measures"] == a["measures"]  # the same measures, every field
    assert c["self_motion"]["distribution"]["k_best"] is None
    assert a["self_motion"]["distribution"]["k_best"]["mean"] > 0
    assert c["self_motion"]["steps"] == a["self_motion"]["steps"]
    assert main([*base, "--self-motion", "--loop-k", "nope"]) == 2
    capsys.readouterr()
    assert main([*base, "--self-motion", "--task", "position"]) == 2
    assert "6-D task" in _one_line(capsys.readouterr().err)


def test_cli_self_motion_with_no_pose_traced(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """One sample outside the 6-D workspace: nothing is traced and the JSON still writes.

    Found by the command-line property test: the empty distribution was NaN,
    which JSON cannot hold; it is ``null`` now.
    """
    import json

    from ftrobot.cli import main

    out = tmp_path / "one.json"
    argv = ["analyze", "robot1", "--samples", "1", "--reach-samples", "10", "--no-progress"]
    assert main([*argv, "--self-motion", "--json", str(out)]) == 0
    assert "self-motion: 0 poses, 0 loops traced" in capsys.readouterr().out
    d = json.loads(out.read_text())["self_motion"]["distribution"]
    assert d["traced"] == 0
    assert all(d[k] is None for k in ("k_best", "k_max", "size", "length_rad"))


def _one_line(text: str) -> str:
    lines = [line for line in text.splitlines() if line.strip()]
    assert len(lines) == 1, text
    return lines[0]
