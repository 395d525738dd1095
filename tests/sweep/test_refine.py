"""Refining stages between the screen and the full measures (``--refine-samples``).

A design the rule keeps after its screen is screened again at each refining
count, and measured in full only if still kept: each refining stage's measures
are exactly the screen's at that count (checked against a sweep screened there),
the rule reads a design's latest stage, the error of each bound accounts for
every stage, and the store keeps one committed block per stage, once.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from sweep_shared import shared_scheduler

from ftrobot.cli import main
from ftrobot.exceptions import InvalidOptionError, StoreError
from ftrobot.sweep.certificate import certificate_error, certify
from ftrobot.sweep.run import SweepParams, params_from_json, refining, round_jobs
from ftrobot.sweep.screen import (
    interval_error,
    latest_screen,
    refine_level,
    screen_state,
    store_levels,
)
from ftrobot.sweep.store import SweepStore

from conftest import as_format_2_store, screen_block, screen_design, small_full_sweep_params


def params(**extra: Any) -> SweepParams:
    """The smallest full sweep of the tests, screened at 100 samples (``extra`` on top)."""
    given: dict[str, Any] = {"screen_samples": 100, "screen_angles": 1, "alpha": 0.05, **extra}
    return replace(small_full_sweep_params(), **given)


def test_parameters_round_trip_and_appear_only_when_set() -> None:
    p = params(refine_samples=(150, 200))
    data = p.to_json()
    assert data["refine_samples"] == [150, 200]
    assert params_from_json(json.loads(json.dumps(data))) == p
    assert p.levels == 3 and store_levels(data) == 3
    assert "refine_samples" not in params().to_json() and params().levels == 1
    assert refining(p, 1) == params(screen_samples=200)
    with pytest.raises(InvalidOptionError, match="refining stage 2 does not exist"):
        refining(p, 2)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ({"refine_samples": (100,)}, "increase strictly"),
        ({"refine_samples": (200, 150)}, "increase strictly"),
        ({"refine_samples": (300,)}, "increase strictly"),
        ({"refine_samples": ()}, "at least one"),
        (
            {"screen_samples": None, "screen_angles": None, "alpha": None,
             "refine_samples": (200,)},
            "needs a screen",
        ),
    ],
)  # fmt: skip
def test_bad_refining_counts_are_refused(extra: dict[str, Any], message: str) -> None:
    with pytest.raises(InvalidOptionError, match=message):
        params(**extra)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--refine-samples", "200"], "needs --screen-samples"),
        (["--screen-samples", "100", "--refine-samples", "50"], "increase strictly"),
        (["--screen-samples", "100", "--refine-samples", "200,"], "refine-samples"),
    ],
)
def test_cli_refuses_bad_refining_counts(
    argv: list[str], message: str, tmp_path: Path, capsys
) -> None:  # type: ignore[no-untyped-def]
    store = tmp_path / "s.sqlite"
    base = ["sweep", "--measures", "full", "--samples", "300", "--store", str(store)]
    assert main([*base, *argv, "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not store.exists()


def test_each_stage_has_its_own_bounds_in_the_error() -> None:
    m = 5040
    assert interval_error(0.05, m) == pytest.approx(0.05 / (6 * m))
    assert interval_error(0.05, m, levels=2) == pytest.approx(0.05 / (9 * m))
    assert certificate_error(0.05, m) == pytest.approx(0.05 / (9 * m))
    assert certificate_error(0.05, m, levels=2) == pytest.approx(0.05 / (12 * m))
    with pytest.raises(InvalidOptionError):
        interval_error(0.05, m, levels=0)


def test_the_rule_reads_the_latest_stage() -> None:
    """A screened design too uncertain to drop at 200 samples is dropped once refined at
    20,000; its screen alone keeps it, its refined block alone drops it."""
    full = screen_block((9000, 20000), (4000, 20000), [(3000, 9000)] * 4)
    wide = screen_block((80, 200), (32, 200), [(10, 40)] * 4)
    tight = screen_block((8000, 20000), (3000, 20000), [(2000, 8000)] * 4)
    f = screen_design("f", 2.0, wide, full)
    d = screen_design("d", 1.0, wide)
    assert screen_state([f, d], 0.05, 3, levels=2).status["d"] == "pending"
    d["refine"] = [tight]
    assert latest_screen(d) is tight and refine_level(d) == 1
    state = screen_state([f, d], 0.05, 3, levels=2)
    assert state.status["d"] == "dropped" and state.dropped_by["d"] == "f"
    # e reaches farther than f, so only its fractions can rule it out as f's rival: its
    # refined block does, its screen alone does not
    e = {**screen_design("e", 3.0, wide), "refine": [tight]}
    assert certify([f, d, e], 0.05, 3, levels=2).rivals["f"] == []
    assert certify([f, d, {**e, "refine": None}], 0.05, 3, levels=2).rivals["f"] == ["e"]


def _row(order: str) -> dict[str, Any]:
    dh = [{"alpha_deg": 0.0, "a_m": 0.1, "d_m": 0.0, "theta_deg": 0.0}]
    return {"order": order, "seed": 1, "k_design": 0.5, "r_max_m": 9.0, "r_best_sample_m": 8.9,
            "dh": dh, "measures": None, "screen": {"s": 0}}  # fmt: skip


def test_a_round_gives_each_design_its_next_stage_the_longest_first() -> None:
    # three screen-like stages: refining stages 0 and 1, then the full measures
    todo = ["7654321", "1234567", "2143657", "3412765", "5671234"]
    done = {"7654321": 2, "1234567": 0, "2143657": 1, "3412765": 0, "5671234": 2}
    jobs = round_jobs(todo, done, levels=3)
    assert jobs == [
        (["7654321", "5671234"], "full", 2),
        (["2143657"], "refine", 1),
        (["1234567", "3412765"], "refine", 0),
    ]
    # every design once, in the round's order within its stage; no empty job
    assert sorted(o for orders, _s, _l in jobs for o in orders) == sorted(todo)
    assert round_jobs(["1234567"], {"1234567": 0}, levels=1) == [(["1234567"], "full", 0)]
    assert round_jobs(["1234567"], {"1234567": 0}, levels=2) == [(["1234567"], "refine", 0)]


def test_store_commits_each_stage_once_in_order(tmp_path: Path) -> None:
    with SweepStore.open(tmp_path / "s.sqlite", params(refine_samples=(150, 200)).to_json()) as s:
        s.add(_row("1234567"))
        s.add({**_row("7654321"), "screen": None})
        assert s.add_refine({"order": "1234567", "level": 1, "refine": {"r": 1}}) == 0  # skips 0
        assert s.add_refine({"order": "1234567", "level": 0, "refine": {"r": 0}}) == 1
        assert s.add_refine({"order": "1234567", "level": 0, "refine": {"r": 9}}) == 0  # a repeat
        assert s.add_refine({"order": "1234567", "level": 1, "refine": {"r": 1}}) == 1
        assert s.add_refine({"order": "7654321", "level": 0, "refine": {"r": 0}}) == 0  # no screen
        assert s.add_refine({"order": "2134567", "level": 0, "refine": {"r": 0}}) == 0  # absent
        s.set_measures({"order": "1234567", "measures": {"m": 1}})
        assert s.add_refine({"order": "1234567", "level": 2, "refine": {"r": 2}}) == 0  # full
        (d, e) = s.designs()
        assert d["refine"] == [{"r": 0}, {"r": 1}] and "refine" not in e


def test_format_2_store_gains_the_refine_column_on_resume(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    with SweepStore.open(path, params().to_json()) as s:
        s.add(_row("1234567"))
    as_format_2_store(path)
    with SweepStore.read(path) as s:
        assert "refine" not in s.designs()[0]
        with pytest.raises(StoreError, match="no refine column"):
            s.add_refine({"order": "1234567", "level": 0, "refine": {}})
    with SweepStore.open(path, params().to_json()) as s:
        assert s.meta["format"] == 3
        assert s.add_refine({"order": "1234567", "level": 0, "refine": {"r": 0}}) == 1


@pytest.fixture(scope="module")
def scheduler(pytestconfig: pytest.Config) -> str:
    """One worker as `--workers 1` starts for each command, for all of them (and others')."""
    return shared_scheduler(pytestconfig)


def _store(path: Path) -> list[str]:
    """``--store PATH`` and the loop cache `--workers 1` would give it (``PATH.loops``)."""
    return ["--store", str(path), "--loop-cache", f"{path}.loops"]


@pytest.mark.slow
def test_refined_sweep_end_to_end(scheduler: str, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """Every design measured in full went through the refining stage first; each refining
    block is, bit for bit, the screen block of a sweep screened at its count; a rerun
    computes nothing."""
    orders = "1234567,7642315,2654137,6127543,5127463,3157264"
    common = ["sweep", "--measures", "full", "--orders", orders, "--samples", "300"]
    common += ["--failure-angles", "1", "--screen-angles", "1", "--reach-samples", "1000"]
    common += ["--batch-size", "1", "--scheduler", scheduler, "--no-progress"]
    store, at_200 = tmp_path / "refined.sqlite", tmp_path / "screen200.sqlite"
    argv = [*common, "--screen-samples", "100", "--refine-samples", "200", "--round", "2"]
    assert main([*argv, *_store(store)]) == 0
    out = capsys.readouterr().out
    assert "full measures of" in out
    assert main([*common, "--screen-samples", "200", "--screen-only", *_store(at_200)]) == 0
    with SweepStore.read(store) as s:
        designs = s.designs()
    with SweepStore.read(at_200) as s:
        screened_200 = {d["order"]: d["screen"] for d in s.designs()}
    full = [d for d in designs if d.get("measures")]
    assert full, "the rule measured no design in full"
    assert all(len(d.get("refine") or ()) == 1 for d in full)
    refined = [d for d in designs if d.get("refine")]
    for d in refined:
        block, other = dict(d["refine"][0]), dict(screened_200[d["order"]])
        block.pop("cost"), other.pop("cost")
        assert block == other
    state = screen_state(designs, 0.05, 7, levels=2)
    assert not state.pending
    assert main([*argv, *_store(store), "--pareto"]) == 0
    text = capsys.readouterr().out
    assert "all 6 designs already in" in text and "full measures of" not in text
    assert "refining stage 1 (200 samples)" in text
    with SweepStore.read(store) as s:
        assert s.designs() == designs


@pytest.mark.slow
def test_each_round_sees_what_a_fresh_read_of_the_store_gives(
    scheduler: str, tmp_path: Path
) -> None:
    """``run_full_stage`` reads the store once, then only each round's rows: before every
    round its state is the rule applied to a fresh read of the whole store."""
    from distributed import Client

    from ftrobot import PAPER_JACOBIAN
    from ftrobot.sweep.run import parse_orders, run_full_stage, run_sweep

    p = params(refine_samples=(200,))
    orders = parse_orders("1234567,7642315,2654137,6127543,5127463,3157264", 7)
    seen: list[dict[str, int]] = []
    with SweepStore.open(tmp_path / "s.sqlite", p.to_json()) as store, Client(scheduler) as client:
        assert run_sweep(PAPER_JACOBIAN, orders, p, store, client, batch_size=1)[1] == []

        def on_round(state: Any) -> None:
            assert p.alpha is not None
            assert state == screen_state(store.designs(), p.alpha, 7, p.levels)
            seen.append(state.counts())
            # each of the 6 designs has at most two stages after its screen, two a round
            assert len(seen) <= 7, "a round measured a stage again"

        _, errors = run_full_stage(
            PAPER_JACOBIAN, p, store, client, batch_size=1, round_size=2, on_round=on_round
        )
    assert errors == []
    assert len(seen) >= 3 and seen[-1]["pending"] == 0 and seen[0]["pending"] > 0


def test_a_later_stage_with_another_r_max_is_refused(
    scheduler: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A refining or full row whose R_max is not the screen's is not committed."""
    import sqlite3

    common = ["sweep", "--measures", "full", "--orders", "1234567,7642315", "--samples", "300"]
    common += ["--failure-angles", "1", "--screen-angles", "1", "--reach-samples", "1000"]
    common += ["--batch-size", "1", "--scheduler", scheduler, "--no-progress"]
    common += ["--screen-samples", "100"]
    store = tmp_path / "s.sqlite"
    assert main([*common, "--screen-only", *_store(store)]) == 0
    conn = sqlite3.connect(store)
    with conn:
        conn.execute('UPDATE designs SET r_max_m = r_max_m + 1 WHERE "order" = ?', ("1234567",))
    conn.close()
    capsys.readouterr()
    assert main([*common, *_store(store)]) != 0
    err = capsys.readouterr().err
    assert "design 1234567: R_max" in err and "in the screen" in err
    with SweepStore.read(store) as s:
        tampered = {d["order"]: d for d in s.designs()}["1234567"]
    assert "measures" not in tampered and not tampered.get("refine")


def test_the_r_max_of_another_machine_is_the_same_design() -> None:
    """Last-bit differences (another CPU's BLAS kernels) pass; any real difference does not."""
    import numpy as np

    from ftrobot.sweep.run import same_reach

    r = 9.07087664920679  # design 1354726 on an AVX-512 machine; 9.070876649206795 on Zen 3
    assert same_reach(r, r) and same_reach(9.070876649206795, r)
    assert same_reach(float(np.nextafter(np.nextafter(r, 10.0), 10.0)), r)
    assert not same_reach(r * (1 + 1e-11), r) and not same_reach(r + 1e-9, r)
    assert not same_reach(r, None)
