"""The loop cache: each stage reuses the loops and the volume run of its design's earlier stages.

A later stage that takes the loops of its first samples and the screen's
volume run from the cache gives the same row, bit for bit, as one that runs
them again; a head or a volume run is taken as it is (so it is really reused)
unless it does not fit the run, and then it is run again; the files follow
the stages (written, replaced, removed); and a missing, corrupt or foreign
file only costs time.
"""

from __future__ import annotations

import sqlite3
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sweep_shared import shared_scheduler

from ftrobot import PAPER_JACOBIAN
from ftrobot.arm.model import load_arm
from ftrobot.cli import main
from ftrobot.exceptions import InvalidOptionError
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.sweep.loop_cache import MADE_HERE, DesignLoops, LoopCache, sweep_key
from ftrobot.sweep.measures import _volume_run, platform_fingerprint, without_cost
from ftrobot.sweep.run import SweepParams, evaluate_design, refining
from ftrobot.workspace.analysis import VolumeRun, analyze
from ftrobot.workspace.classify import INSIDE, POS_ANY, POSE_ANY
from ftrobot.workspace.self_motion_volumes import (
    LoopArrays,
    band_thresholds,
    head_fits,
    trace_sample_loops,
)

from conftest import run_cli, small_full_sweep_params

ORDER = "7642315"
Q = [int(c) for c in ORDER]


def params(**extra: Any) -> SweepParams:
    """A screened loop-method sweep: screen at 100 samples, refining at 200, full at 300."""
    given: dict[str, Any] = {
        "self_motion": True,
        "failure_method": "loops",
        "screen_samples": 100,
        "refine_samples": (200,),
        "alpha": 0.05,
        "base_seed": 3,
        "failure_angles": 2,
        **extra,
    }
    return replace(small_full_sweep_params(), **given)


def files(folder: Path) -> list[str]:
    return sorted(p.name.rsplit("-", 1)[-1] for p in folder.glob("*.npz"))


def test_every_stage_with_the_cache_gives_the_rows_of_tracing_all(tmp_path: Path) -> None:
    p = params()
    cache = tmp_path / "loops"
    plain = tmp_path / "plain"
    plain.mkdir()
    rows = {}
    stages = [("screen", 0, ["100.npz", "v300.npz"]), ("refine", 0, ["200.npz", "v300.npz"])]
    for stage, level, left in [*stages, ("full", 0, [])]:
        rows[stage] = (
            evaluate_design(PAPER_JACOBIAN, Q, p, plain, stage, level),  # type: ignore[arg-type]
            evaluate_design(PAPER_JACOBIAN, Q, p, tmp_path, stage, level, cache),  # type: ignore[arg-type]
        )
        assert files(cache) == left, stage  # its latest stage's loops, the screen's volume run
    for stage, (traced, cached) in rows.items():
        assert without_cost(cached) == without_cost(traced), stage
    screen = rows["refine"][0]["refine"]
    assert screen["failure"]["samples"] == 200 and screen["V_FT_best(K>0.2)"]["samples"] == 200
    # each stage's cost records where its numbers came from (the CPU's BLAS kernels round them)
    here = platform_fingerprint()
    assert "BLAS openblas" in here and rows["full"][1]["measures"]["cost"]["platform"] == here


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    """Robot 2 analysed at 300 and at 120 samples (threshold mode), and its loops at 300."""
    tmp = tmp_path_factory.mktemp("head")
    urdf = tmp / "r2.urdf"
    assert main(["design", "--order", ORDER, "--urdf", str(urdf)]) == 0
    arm = load_arm(urdf, "tool")
    from ftrobot.workspace.options import VolumeOptions

    opts = VolumeOptions(samples=300, seed=11, restarts=2, k_min=(0.2, 0.0), self_motion=True)
    full = analyze(arm, opts, reach_samples=1000, exact_loop_k=False)
    short = analyze(arm, replace(opts, samples=120), reach_samples=1000, exact_loop_k=False)
    assert full.self_motion is not None and short.self_motion is not None
    return arm, opts, full, short.self_motion.loops


def _trace(runs: Any, head: LoopArrays | None) -> LoopArrays:
    arm, opts, full, _ = runs
    bands = band_thresholds(full.thresholds, opts.k_floor)
    return trace_sample_loops(
        BatchEngine(arm), full.reach.r_max, opts, full.results, k_bands=bands, head=head
    )


def _equal(a: LoopArrays, b: LoopArrays) -> bool:
    return all(np.array_equal(x, y, equal_nan=True) for x, y in zip(a, b, strict=True))


def test_a_head_gives_the_arrays_of_tracing_all(runs) -> None:  # type: ignore[no-untyped-def]
    _arm, _opts, full, head = runs
    assert full.self_motion is not None
    every = full.self_motion.loops
    assert _equal(_trace(runs, head), every)
    assert _equal(LoopArrays(*(a[:120] for a in every)), head)  # the first samples' loops
    assert int(np.sum(head.stop != -1)) > 10  # the head holds traced loops


def test_a_fitting_head_is_taken_as_it_is(runs) -> None:  # type: ignore[no-untyped-def]
    _arm, _opts, full, head = runs
    i = int(np.flatnonzero(head.stop != -1)[0])
    marked = LoopArrays(*(a.copy() for a in head))
    marked.length[i] = 123.0  # not one of the fields head_fits checks
    assert head_fits(marked, full.results, 3, 7)
    out = _trace(runs, marked)
    assert out.length[i] == 123.0  # reused, not traced again
    assert full.self_motion is not None
    assert np.array_equal(out.length[120:], full.self_motion.loops.length[120:], equal_nan=True)


@pytest.mark.parametrize("change", ["k_start", "traced", "check", "design", "longer", "shape"])
def test_a_head_that_does_not_fit_is_traced_again(runs, change: str) -> None:  # type: ignore[no-untyped-def]
    _arm, _opts, full, head = runs
    assert full.self_motion is not None
    h = LoopArrays(*(a.copy() for a in head))
    i = int(np.flatnonzero(h.stop != -1)[0])
    j = int(np.flatnonzero(h.stop == -1)[0])
    if change == "k_start":  # another arm or seed: K differs in its last bit
        h.k_start[i] = np.nextafter(h.k_start[i], 1.0)
    elif change == "traced":
        h.stop[j] = 0
    elif change == "check":
        h.check[i] = 1
    elif change == "design":
        h.design[i] = 1 - h.design[i]
    elif change == "longer":
        h = LoopArrays(*(np.concatenate([a, a]) for a in full.self_motion.loops))
    else:
        h = h._replace(lo=h.lo[:, :2], hi=h.hi[:, :2])
    assert not head_fits(h, full.results, 3, 7)
    assert _equal(_trace(runs, h), full.self_motion.loops)


def test_the_files_follow_the_design(tmp_path: Path, runs) -> None:  # type: ignore[no-untyped-def]
    _arm, _opts, full, head = runs
    assert full.self_motion is not None
    cache = LoopCache.of_sweep(tmp_path / "c", params())
    assert cache.head(ORDER, 300, 3, 7) is None  # nothing yet, and no folder made
    assert not (tmp_path / "c").exists()
    cache.keep(ORDER, head)
    cache.keep("1234567", head)
    got = cache.head(ORDER, 300, 3, 7)
    assert got is not None and _equal(got, head)
    assert cache.head(ORDER, 119, 3, 7) is None  # a head of more samples than the run's
    assert cache.head(ORDER, 300, 2, 7) is None  # another restart count
    cache.keep(ORDER, full.self_motion.loops)  # the next stage replaces the file
    assert _names(cache.folder) == sorted(
        [cache.path(ORDER, 300).name, cache.path("1234567", 120).name]
    )
    cache.prune({ORDER})
    assert _names(cache.folder) == [cache.path(ORDER, 300).name]
    DesignLoops(cache, ORDER).discard()
    assert not _names(cache.folder)
    cache.keep(ORDER, head)
    (cache.folder / f".{cache.path(ORDER, 120).name}.x1y2.tmp").write_bytes(b"")  # a killed write
    cache.clear()
    assert not cache.folder.exists()  # the cache made it (MADE_HERE), so it goes


def _names(folder: Path) -> list[str]:
    """The files of a cache folder but its marker."""
    return sorted(p.name for p in folder.iterdir() if p.name != MADE_HERE)


def test_clear_keeps_a_folder_it_did_not_make(tmp_path: Path, runs) -> None:  # type: ignore[no-untyped-def]
    head = runs[3]
    mine = tmp_path / "made-by-the-user"
    mine.mkdir()
    cache = LoopCache.of_sweep(mine, params())
    cache.keep(ORDER, head)
    assert not (mine / MADE_HERE).exists()
    cache.clear()
    assert mine.is_dir() and not list(mine.iterdir())  # its files gone, the folder kept


def test_a_corrupt_or_foreign_file_is_not_read(tmp_path: Path, runs) -> None:  # type: ignore[no-untyped-def]
    head = runs[3]
    cache = LoopCache.of_sweep(tmp_path, params())
    cache.path(ORDER, 120).write_bytes(b"not an npz")
    assert cache.head(ORDER, 300, 3, 7) is None
    cache.keep(ORDER, head._replace(stop=head.stop.astype(float)))  # a float stop code
    assert cache.head(ORDER, 300, 3, 7) is None
    other = LoopCache.of_sweep(tmp_path, replace(params(), restarts=3))
    cache.keep(ORDER, head)
    assert other.head(ORDER, 300, 3, 7) is None  # another sweep's key


def test_the_key_ignores_the_stage_counts_only() -> None:
    p = params()
    assert sweep_key(p) == sweep_key(refining(p, 0))
    assert sweep_key(p) == sweep_key(replace(p, samples=400, alpha=0.1))
    for other in (replace(p, base_seed=4), replace(p, restarts=3), replace(p, reach_samples=999),
                  replace(p, jacobian_sha256="0" * 64), replace(p, k_min=(0.3, 0.0))):  # fmt: skip
        assert sweep_key(other) != sweep_key(p)


def test_the_key_changes_with_the_kernel_sources(monkeypatch: pytest.MonkeyPatch) -> None:
    import ftrobot.kinematics.kernel_cache as kc

    before = sweep_key(params())
    monkeypatch.setattr(kc, "sources_digest", lambda: "0" * 64)
    assert sweep_key(params()) != before


def test_a_cached_volume_run_is_taken_as_it_is(tmp_path: Path) -> None:
    """A later stage counts the cached run's samples: one marked sample moves V_r by one."""
    p = params()
    cache = tmp_path / "loops"
    evaluate_design(PAPER_JACOBIAN, Q, p, tmp_path, "screen", 0, cache)
    entry = DesignLoops(LoopCache.of_sweep(cache, p), ORDER)
    run = entry.volume_run(300)
    assert run is not None
    flags = run.results.flags
    # a sample past the refining stage's 200 (its loops are not in the head), reached in 3-D only
    tail = flags[200:]
    i = 200 + int(np.flatnonzero(((tail & POS_ANY) > 0) & ((tail & POSE_ANY) == 0))[0])
    flags[i] = INSIDE  # now reached by nothing
    entry.keep_volume_run(run)
    plain = evaluate_design(PAPER_JACOBIAN, Q, p, tmp_path, "refine", 0)
    marked = evaluate_design(PAPER_JACOBIAN, Q, p, tmp_path, "refine", 0, cache)
    count = plain["refine"]["V_r"]["count"]
    assert marked["refine"]["V_r"]["count"] == count - 1
    assert marked["refine"]["V_6d"] == plain["refine"]["V_6d"]


def test_a_volume_run_that_does_not_fit_is_run_again(tmp_path: Path) -> None:
    p = params()
    cache = tmp_path / "loops"
    screen = evaluate_design(PAPER_JACOBIAN, Q, p, tmp_path, "screen", 0, cache)
    entry = DesignLoops(LoopCache.of_sweep(cache, p), ORDER)
    run = entry.volume_run(300)
    assert run is not None
    from ftrobot.sweep.measures import _volume_options

    opts = _volume_options(p, screen["seed"], 300, screen=False)
    assert _volume_run(entry, opts, p.reach_samples) is not None  # it fits the run it came from
    assert _volume_run(entry, replace(opts, samples=299), p.reach_samples) is None
    assert _volume_run(entry, replace(opts, seed=opts.seed + 1), p.reach_samples) is None
    assert _volume_run(entry, opts, p.reach_samples + 1) is None
    assert _volume_run(entry, replace(opts, wrist_test=False), p.reach_samples) is None
    assert _volume_run(None, opts, p.reach_samples) is None
    path = entry.cache.volume_path(ORDER, 300)
    for bad in (b"not an npz", None):
        if bad is None:  # a per-sample field of the wrong length
            entry.keep_volume_run(VolumeRun(run.reach, run.wrist, run.results.head(299)))
            entry.cache.volume_path(ORDER, 299).replace(path)
        else:
            path.write_bytes(bad)
        assert entry.volume_run(300) is None
        again = evaluate_design(PAPER_JACOBIAN, Q, p, tmp_path, "refine", 0, cache)
        plain = evaluate_design(PAPER_JACOBIAN, Q, p, tmp_path, "refine", 0)
        assert without_cost(again) == without_cost(plain)


def test_analyze_with_an_earlier_volume_run_gives_its_numbers(runs) -> None:  # type: ignore[no-untyped-def]
    arm, opts, full, _ = runs
    plain = analyze(arm, replace(opts, self_motion=False), reach_samples=1000)
    taken = analyze(arm, opts, reach_samples=1000, exact_loop_k=False, volume_run=plain.volume_run)
    assert taken.results is plain.results and taken.reach is plain.reach
    assert taken.report.measures == full.report.measures
    small = analyze(arm, replace(opts, samples=120, self_motion=False), reach_samples=1000,
                    reach=plain.reach)  # fmt: skip
    assert small.reach is plain.reach
    alone = analyze(arm, replace(opts, samples=120, self_motion=False), reach_samples=1000)
    assert small.report.measures == alone.report.measures
    run = plain.volume_run
    bad = [
        dict(volume_run=run, store=str(Path("/nonexistent"))),
        dict(volume_run=VolumeRun(plain.reach, plain.wrist, plain.results.head(299))),
        dict(volume_run=VolumeRun(plain.reach, None, plain.results)),
        dict(reach=replace(plain.reach, r_max=plain.reach.r_max + 1e-9), volume_run=run),
        dict(reach=replace(plain.reach, seed=plain.reach.seed + 1)),
    ]
    for kwargs in bad:
        with pytest.raises(InvalidOptionError, match=r"earlier volume run|given R_max"):
            analyze(arm, opts, reach_samples=1000, **kwargs)  # type: ignore[arg-type]
    with pytest.raises(InvalidOptionError, match="reach samples"):
        analyze(arm, opts, reach_samples=999, reach=plain.reach)


def test_cli_sweep_with_its_default_cache_leaves_no_folder(
    tmp_path: Path, pytestconfig: pytest.Config
) -> None:
    """The rows of a sweep with the cache are those of one without; the folder goes at the end.

    The sweep without runs on the test process's worker (as `--workers 1` starts one); the
    one with the default cache on its own `--workers 1`, as the default is for local workers.
    """
    common = ["sweep", "--measures", "full", "--orders", "7642315,1234567", "--samples", "300"]
    common += ["--failure-angles", "1", "--reach-samples", "1000", "--self-motion"]
    common += ["--failure-method", "loops", "--screen-samples", "100", "--refine-samples", "200"]
    common += ["--batch-size", "1", "--no-progress"]
    cached, plain = tmp_path / "cached.sqlite", tmp_path / "plain.sqlite"
    assert main([*common, "--workers", "1", "--store", str(cached)]) == 0
    on_worker = ["--scheduler", shared_scheduler(pytestconfig), "--loop-cache", "none"]
    assert main([*common, *on_worker, "--store", str(plain)]) == 0
    assert not Path(f"{cached}.loops").exists() and not Path(f"{plain}.loops").exists()

    def rows(path: Path) -> list[Any]:
        conn = sqlite3.connect(path)
        cols = '"order", seed, r_max_m, dh, measures, screen, refine'
        out = conn.execute(f'SELECT {cols} FROM designs ORDER BY "order"').fetchall()
        conn.close()
        import json

        return [[without_cost(json.loads(c)) if isinstance(c, str) and c[:1] in "[{" else c
                 for c in row] for row in out]  # fmt: skip

    assert rows(cached) == rows(plain)


def test_cli_refuses_a_loop_cache_that_is_a_file(tmp_path: Path) -> None:
    f = tmp_path / "f.txt"
    f.write_text("x")
    argv = ["sweep", "--measures", "full", "--orders", "7642315", "--samples", "300"]
    argv += ["--self-motion", "--failure-method", "loops", "--screen-samples", "100"]
    argv += ["--store", str(tmp_path / "s.sqlite"), "--loop-cache", str(f), "--no-progress"]
    code, _out, err = run_cli(argv)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "not a folder" in err
    assert not (tmp_path / "s.sqlite").exists()


def test_the_default_folder_is_beside_the_store_and_none_with_a_scheduler(tmp_path: Path) -> None:
    import argparse

    from ftrobot.commands.sweep import _loop_cache

    store = str(tmp_path / "s.sqlite")
    ns = argparse.Namespace(loop_cache=None, store=store, scheduler=None)
    assert _loop_cache(ns, params()) == f"{store}.loops"
    unscreened = params(screen_samples=None, alpha=None, refine_samples=None)
    assert _loop_cache(ns, unscreened) is None  # no later stage to reuse the loops
    ns.scheduler = "tcp://127.0.0.1:8786"  # workers elsewhere may not see this folder
    assert _loop_cache(ns, params()) is None
    ns.loop_cache = str(tmp_path / "shared")
    assert _loop_cache(ns, params()) == str(tmp_path / "shared")
    ns.loop_cache = "none"
    assert _loop_cache(ns, params()) is None
