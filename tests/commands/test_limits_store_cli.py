"""``ftrobot limits --store --resume --workers --scheduler``: the same numbers for any worker
count and after a kill, and bad stores refused in one line with nothing changed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from conftest import LIMITS_SMALL as SMALL
from conftest import run_cli


def numbers(path: Path) -> Any:
    """The JSON without its wall times."""

    def strip(d: Any) -> Any:
        if isinstance(d, dict):
            return {k: strip(v) for k, v in d.items() if k != "seconds"}
        if isinstance(d, list):
            return [strip(x) for x in d]
        return d

    return strip(json.loads(path.read_text()))


def tree(folder: Path) -> dict[str, bytes | None]:
    """Every entry below ``folder`` with its bytes (None: a folder)."""
    return {
        str(p.relative_to(folder)): (None if p.is_dir() else p.read_bytes())
        for p in sorted(folder.rglob("*"))
    }


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """An uninterrupted run with a store, one worker: its JSON and its store."""
    out = tmp_path_factory.mktemp("limits_store")
    code, _, stderr = run_cli(
        [
            "limits",
            "robot1",
            *SMALL,
            "--workers",
            "1",
            "--store",
            str(out / "store"),
            "--json",
            str(out / "one.json"),
        ]
    )
    assert code == 0, stderr
    return out / "one.json", out / "store"


def test_the_store_holds_every_unit(reference: tuple[Path, Path]) -> None:
    _, store = reference
    names = {p.name for p in store.iterdir()}
    assert names == {"units", "pre-search", "pre-fresh", "grid-search", "grid-fresh"}
    units = {p.stem for p in (store / "units").glob("*.npz")}
    for task in ("position", "pose"):
        assert {f"{task}-start-0", f"{task}-start-1", f"{task}-measure", f"{task}-binding"} <= units
    assert {"pose-loops-search", "pose-loops-fresh"} <= units
    assert any((store / "grid-search").glob("lock*/chunk_*.npz"))


def test_two_workers_give_the_numbers_of_one(reference: tuple[Path, Path], tmp_path: Path) -> None:
    one, _ = reference
    two = tmp_path / "two.json"
    code, _, stderr = run_cli(["limits", "robot1", *SMALL, "--workers", "2", "--json", str(two)])
    assert code == 0, stderr
    assert numbers(two) == numbers(one)


def test_a_killed_run_resumes_to_the_same_numbers(
    reference: tuple[Path, Path], tmp_path: Path
) -> None:
    one, _ = reference
    store = tmp_path / "store"
    out = tmp_path / "resumed.json"
    exe = str(Path(sys.executable).parent / "ftrobot")
    argv = [exe, "limits", "robot1", *SMALL, "--workers", "1", "--store", str(store)]
    proc = subprocess.Popen(
        [*argv, "--json", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 300
        while not any((store / "units").glob("*.npz")):  # the first saved unit
            assert proc.poll() is None, "the run ended before it saved a unit"
            assert time.monotonic() < deadline
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not out.exists()  # killed mid-way
    saved = {p.name for p in (store / "units").glob("*.npz")}
    assert 1 <= len(saved) < 10
    code, _, stderr = run_cli(
        [
            "limits",
            "robot1",
            *SMALL[:-1],  # with the stage lines
            "--workers",
            "1",
            "--store",
            str(store),
            "--resume",
            "--json",
            str(out),
        ]
    )
    assert code == 0, stderr
    assert f"{len(saved)} units read back" in stderr
    assert numbers(out) == numbers(one)


def _analyze_store(folder: Path) -> None:
    folder.mkdir()
    (folder / "manifest.json").write_text('{"format": 3, "params": {}}')
    (folder / "chunk_0000000000.npz").write_bytes(b"not really")


def _failure_store(folder: Path) -> None:
    (folder / "pre").mkdir(parents=True)
    (folder / "method.json").write_text('{"method": "ik"}')


def _own_files(folder: Path) -> None:
    folder.mkdir()
    (folder / "notes.txt").write_text("mine")


@pytest.mark.parametrize(
    ("make", "extra", "message"),
    [
        (_analyze_store, [], "not of a limits store"),
        (_failure_store, [], "not of a limits store"),
        (_own_files, [], "not of a limits store"),
        (lambda f: f.write_text("a file"), [], "is a file, not a folder"),
        (None, ["--seed", "5"], "seed: store 0, now 5"),
        (None, ["--starts", "3", "--resume"], "starts: store 2, now 3"),
        (None, ["--json", "STORE/units/x.json"], "inside the --store folder"),
        (None, ["--plot", "STORE"], "inside the --store folder"),
    ],
)
def test_bad_stores_are_one_line_and_change_nothing(
    reference: tuple[Path, Path], tmp_path: Path, make: Any, extra: list[str], message: str
) -> None:
    if make is None:  # the reference run's store
        store = reference[1]
    else:
        store = tmp_path / "store"
        make(store)
    before = tree(store) if store.is_dir() else store.read_bytes()
    out = tmp_path / "r.json"
    args = [a.replace("STORE", str(store)) for a in extra]
    if "--json" not in args:
        args += ["--json", str(out)]
    code, _, stderr = run_cli(["limits", "robot1", *SMALL, "--store", str(store), *args])
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], stderr
    assert (tree(store) if store.is_dir() else store.read_bytes()) == before
    assert not out.exists()


def test_resume_needs_a_store(tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    code, _, stderr = run_cli(["limits", "robot1", *SMALL, "--resume", "--json", str(out)])
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "--resume needs --store" in lines[0]
    assert not out.exists()


def test_an_unreachable_scheduler_makes_no_store(tmp_path: Path) -> None:
    import socket

    with socket.socket() as s:  # a free port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    store = tmp_path / "store"
    code, _, stderr = run_cli(
        [
            "limits",
            "robot1",
            *SMALL,
            "--store",
            str(store),
            "--scheduler",
            f"tcp://127.0.0.1:{port}",
        ]
    )
    assert code == 2 and len(stderr.strip().splitlines()) == 1, stderr
    assert "cannot reach Dask scheduler" in stderr
    assert not store.exists()
