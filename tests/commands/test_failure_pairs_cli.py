"""``ftrobot failure --failures 2``: its JSON, resume, plots and refusals; ``--failures 1`` is
the one-failure command unchanged."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path

import numba
import pytest

from ftrobot.cli import main

#: One numba thread: the R_max and wrist ascents make many one-configuration calls, which
#: threads only slow down (the worker count changes no number: tests/failure/test_two_failures).
TINY = ["--samples", "200", "--reach-samples", "10000", "--restarts", "3", "--no-progress"]
TINY += ["--workers", "1"]


@pytest.fixture(autouse=True)
def _numba_threads() -> Iterator[None]:
    """Run on one thread; give back the thread count the tests found."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


def _json(path: Path) -> dict:  # type: ignore[type-arg]
    data = json.loads(path.read_text())
    for key in ("seconds", "pair_seconds"):
        data.pop(key, None)
    for lock in data.get("locks", []):
        lock.pop("seconds", None)
    return data


def test_failures_1_is_the_one_failure_command(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """The same JSON (but its wall time) and the same printed table, with or without the flag."""
    outs = []
    for k, extra in enumerate(([], ["--failures", "1"])):
        here = tmp_path / str(k)
        here.mkdir()
        out, store = here / "f.json", here / "s"
        argv = ["failure", "robot2", "--samples", "100", "--reach-samples", "5000"]
        argv += ["--no-progress", "--joints", "5", "--angles", "1", "--workers", "1"]
        assert main([*argv, *extra, "--store", str(store), "--json", str(out)]) == 0
        text = capsys.readouterr().out.replace(str(here), "HERE")
        data = json.loads(out.read_text())
        data.pop("seconds")
        outs.append((text, json.dumps(data)))
        assert "pairs" not in data and "failures" not in data
    assert outs[0] == outs[1]


def test_two_failures_json_resume_and_plot(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out, again = tmp_path / "two.json", tmp_path / "again.json"
    store = tmp_path / "st"
    argv = ["failure", "robot1", *TINY, "--failures", "2", "--pairs", "6-4,2-4", "--angles", "2"]
    argv += ["--task", "position", "--store", str(store)]
    assert main([*argv, "--json", str(out), "--plot", str(tmp_path / "plots")]) == 0
    text = capsys.readouterr().out
    assert "two locked joints leave 5 joints for the 6 pose coordinates" in text
    data = json.loads(out.read_text())
    assert data["failures"] == 2 and data["pair_tasks"] == ["position"]
    assert [p["joints"] for p in data["per_pair"]] == [[2, 4], [4, 6]]
    assert len(data["pairs"]) == 2 * 2 * 2
    pair = data["pairs"][0]
    assert set(pair) >= {"joints", "angles_rad", "is_design_angle", "V_r", "retained_r"}
    assert set(pair["retained_r"]) == {"fraction", "stderr", "ci95", "count", "of"}
    assert pair["retained_r"]["of"] == data["pre"]["V_r"]["count"]
    # each joint's design angle is on its grid, and each angle pair is run once
    assert sum(all(p["is_design_angle"]) for p in data["pairs"] if p["joints"] == [2, 4]) == 1
    assert {tuple(p["angles_rad"]) for p in data["pairs"] if p["joints"] == [4, 6]}.__len__() == 4
    assert set(data["guaranteed_two"]) >= {"V_r", "retained_r"}
    kept = data["guaranteed_two"]["retained_r"]["count"]
    assert kept <= min(p["retained_r"]["count"] for p in data["pairs"])
    worst = min(data["per_pair"], key=lambda r: r["retained_r_min"])
    assert data["worst_pair"] == worst["joints"]
    assert {"locks", "per_joint", "guaranteed"} <= set(data)  # the one-failure keys stay
    assert (tmp_path / "plots" / "robot1_pair_map.png").stat().st_size > 1000
    # resumed, and resumed after losing one pair's chunks: the same numbers
    assert main([*argv, "--json", str(again), "--resume"]) == 0
    assert _json(again) == _json(out)
    pair_dirs = sorted(store.glob("pair*"))
    assert len(pair_dirs) == 8
    for chunk in pair_dirs[3].glob("chunk_*"):
        os.remove(chunk)
    again.unlink()
    assert main([*argv, "--json", str(again), "--resume"]) == 0
    assert _json(again) == _json(out)


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (["--failures", "0"], "--failures"),
        (["--failures", "3"], "--failures"),
        (["--failures", "2", "--pairs", "4-4"], "locks joint 4 twice"),
        (["--failures", "2", "--pairs", "4-6,6-4"], "lists the pair 4-6 twice"),
        (["--failures", "2", "--pairs", "4-9"], "1..7"),
        (["--failures", "2", "--pairs", "4"], "pairs of joints F-G"),
        (["--pairs", "4-6"], "--pairs needs --failures 2"),
        (["--failures", "2", "--joints", "4"], "at least two joints"),
        (["--failures", "2", "--task", "pose"], "3-D positioning task"),
        (["--failures", "2", "--method", "loops"], "--failures 2 runs the locked arms' IK"),
        (["--failures", "2", "--pairs", "1-2", "--joints", "1,2"], "not both"),
    ],
)
def test_bad_two_failure_input_is_one_line_and_writes_nothing(  # type: ignore[no-untyped-def]
    tmp_path: Path, monkeypatch, capsys, bad: list[str], message: str
) -> None:
    monkeypatch.chdir(tmp_path)
    argv = ["failure", "robot1", *TINY, *bad, "--json", "x.json", "--plot", "p"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert list(tmp_path.iterdir()) == []


def test_compare_two_failure_rows_agree_with_the_failure_command(  # type: ignore[no-untyped-def]
    tmp_path: Path, capsys
) -> None:
    """compare --pair-angles N: the worst pair and the workspace kept after any two failures are
    those of ``failure --failures 2 --angles N`` on the same samples; the pair maps are drawn."""
    small = ["--samples", "200", "--reach-samples", "10000", "--no-progress"]  # one thread
    cmp_json, fail_json = tmp_path / "c.json", tmp_path / "f.json"
    argv = ["compare", "robot1", *small, "--joint-samples", "50", "--failure-angles", "0"]
    argv += ["--pair-angles", "1", "--json", str(cmp_json), "--plot", str(tmp_path / "p")]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "worst failed pair 3-D" in text and "guaranteed V_r, 2 fail. [%]" in text
    argv = ["failure", "robot1", *small, "--failures", "2", "--angles", "1", "--task", "position"]
    assert main([*argv, "--store", str(tmp_path / "s"), "--json", str(fail_json)]) == 0
    two = json.loads(cmp_json.read_text())[0]["two_failures"]
    fail = json.loads(fail_json.read_text())
    assert two["pairs_of_locks"] == len(fail["pairs"]) == 21
    assert two["worst_pair"] == fail["worst_pair"]
    assert two["guaranteed_two_retained_r"] == fail["guaranteed_two"]["retained_r"]
    least = min(p["retained_r"]["fraction"] for p in fail["pairs"])
    assert two["least_retained_r"]["fraction"] == least
    assert (tmp_path / "p" / "compare_pair_maps.png").stat().st_size > 1000
