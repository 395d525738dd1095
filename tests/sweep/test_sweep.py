"""Tests of ftrobot.sweep.run: determinism across clusters, kill-and-resume, bad input."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from ftrobot import all_orders, format_order, load_robot
from ftrobot.cli import main
from ftrobot.exceptions import FileFormatError, InvalidOrderError
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.sweep.report import rank_of, ranking_csv
from ftrobot.sweep.run import design_seed, parse_orders
from ftrobot.sweep.store import SweepStore
from ftrobot.workspace.reach import max_reach

REACH = ["--reach-samples", "1000", "--ascent-starts", "4"]
ENV = {**os.environ, "NUMBA_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}


def _orders() -> list[str]:
    """Robot 1, Robot 2 and 22 other orders drawn with a fixed seed."""
    rng = np.random.default_rng(4)
    others = [format_order(o) for o in all_orders(7)[1:]]
    others.remove("7642315")
    return ["1234567", "7642315", *rng.choice(others, size=22, replace=False).tolist()]


ORDERS = _orders()
ORDERS_ARG = ",".join(ORDERS)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def numbers(store: Path) -> dict[str, tuple[object, ...]]:
    """Order -> (seed, K, R_max, best sample, DH json) of every row; rows counted too."""
    with sqlite3.connect(f"file:{store}?mode=ro", uri=True) as conn:
        rows = conn.execute(
            'SELECT "order", seed, k_design, r_max_m, r_best_sample_m, dh FROM designs'
        ).fetchall()
    out = {r[0]: tuple(r[1:]) for r in rows}
    assert len(out) == len(rows)
    return out


def row_count(store: Path) -> int:
    if not store.exists():
        return 0
    try:
        with sqlite3.connect(f"file:{store}?mode=ro", uri=True, timeout=1) as conn:
            return int(conn.execute("SELECT COUNT(*) FROM designs").fetchone()[0])
    except sqlite3.Error:
        return 0


def sweep_cmd(store: Path, *extra: str) -> list[str]:
    return [
        "sweep",
        "--orders",
        ORDERS_ARG,
        "--store",
        str(store),
        *REACH,
        "--no-progress",
        *extra,
    ]


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The 24 designs on one LocalCluster worker."""
    store = tmp_path_factory.mktemp("ref") / "ref.sqlite"
    assert main(sweep_cmd(store, "--workers", "1", "--batch-size", "8")) == 0
    return store


@pytest.fixture(scope="module")
def dask_pair(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A `dask scheduler` and a `dask worker` (two processes, one thread each) on loopback."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = tmp_path_factory.mktemp("dask")
    sched = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
         "--port", str(port), "--no-dashboard"],
        env=ENV, stdout=subprocess.DEVNULL, stderr=open(logs / "scheduler.log", "wb"),
    )  # fmt: skip
    worker = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "2",
         "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"],
        env=ENV, stdout=subprocess.DEVNULL, stderr=open(logs / "worker.log", "wb"),
    )  # fmt: skip
    try:
        from distributed import Client

        with Client(address, timeout=60) as c:
            c.wait_for_workers(2, timeout=60)
        yield address
    finally:
        # The worker first, while its scheduler still answers: each worker process then
        # closes in well under a second. Stopped together, a worker process whose scheduler
        # went away as its nanny asked it to close hung until the nanny killed it, 8 s later.
        for p in (worker, sched):
            p.terminate()
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_parse_orders(tmp_path: Path) -> None:
    assert parse_orders("7642315,1234567,7642315", 7) == [
        (7, 6, 4, 2, 3, 1, 5),
        (1, 2, 3, 4, 5, 6, 7),
    ]
    assert len(parse_orders("all", 7)) == 5040
    f = tmp_path / "o.txt"
    f.write_text("# robots\n1234567\n\n7,6,4,2,3,1,5  # robot 2\n")
    assert parse_orders(str(f), 7) == [(1, 2, 3, 4, 5, 6, 7), (7, 6, 4, 2, 3, 1, 5)]
    f.write_text("1234567\n1234568\n")
    with pytest.raises(InvalidOrderError, match=":2"):
        parse_orders(str(f), 7)
    with pytest.raises(FileFormatError):
        parse_orders("no-such-file.txt", 7)
    f.write_text("# nothing\n")
    with pytest.raises(FileFormatError):
        parse_orders(str(f), 7)


def test_design_seed_depends_on_order_and_base() -> None:
    a = design_seed(0, (1, 2, 3, 4, 5, 6, 7))
    assert a == design_seed(0, (1, 2, 3, 4, 5, 6, 7))
    assert a != design_seed(1, (1, 2, 3, 4, 5, 6, 7))
    assert a != design_seed(0, (7, 6, 4, 2, 3, 1, 5))
    assert 0 <= a < 2**63


def test_reference_store_and_report(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    got = numbers(reference)
    assert sorted(got) == sorted(ORDERS)
    for _seed, k, r, best, _ in got.values():
        assert k == pytest.approx(0.5159, abs=1e-3)  # K of Eq. (6) from its printed digits
        assert 5.0 < float(best) <= float(r) < 15.0  # type: ignore[arg-type]
    out_json, out_csv = tmp_path / "s.json", tmp_path / "s.csv"
    before = sha(reference)
    assert main(["sweep", "--report", str(reference), "--json", str(out_json), "--csv",
                 str(out_csv), "--plot", str(tmp_path / "plots")]) == 0  # fmt: skip
    assert sha(reference) == before
    text = capsys.readouterr().out
    assert "Robot 1 (1234567)" in text and "Robot 2 (7642315)" in text
    data = json.loads(out_json.read_text())
    assert [d["order"] for d in data] == sorted(ORDERS)
    assert {"order", "k_design", "r_max_m", "dh", "seed"} <= set(data[0])
    assert "measures" not in data[0]
    assert len(data[0]["dh"]) == 7
    assert rank_of(data, "1234567") is not None
    assert ranking_csv(data).count("\n") == 25
    assert (tmp_path / "plots" / "sweep_rmax.png").stat().st_size > 10_000


def test_robots_agree_with_max_reach(reference: Path) -> None:
    got = numbers(reference)
    for name, order in (("robot1", "1234567"), ("robot2", "7642315")):
        seed = design_seed(0, [int(c) for c in order])
        direct = max_reach(BatchEngine(load_robot(name)), 1000, seed, 4)
        assert got[order][0] == seed
        assert got[order][2] == pytest.approx(direct.r_max, rel=1e-12)
        assert got[order][3] == pytest.approx(direct.r_best_sample, rel=1e-12)
    assert got["1234567"][2] == pytest.approx(9.4075, abs=1e-4)
    assert got["7642315"][2] == pytest.approx(7.9224, abs=1e-4)


@pytest.mark.slow
def test_two_workers_identical(reference: Path, tmp_path: Path) -> None:
    store = tmp_path / "two.sqlite"
    assert main(sweep_cmd(store, "--workers", "2", "--batch-size", "5")) == 0
    assert numbers(store) == numbers(reference)


@pytest.mark.slow
def test_external_scheduler_identical(reference: Path, dask_pair: str, tmp_path: Path) -> None:
    store = tmp_path / "ext.sqlite"
    assert main(sweep_cmd(store, "--scheduler", dask_pair, "--batch-size", "16")) == 0
    assert numbers(store) == numbers(reference)


@pytest.mark.slow
def test_full_measures(dask_pair: str, tmp_path: Path) -> None:
    """--measures full: volumes with standard errors in the analysis JSON form, post-failure
    measures, the V_FT_best places; resumed with the same command, nothing is recomputed."""
    store, out = tmp_path / "full.sqlite", tmp_path / "full.json"
    args = ["sweep", "--measures", "full", "--samples", "300", "--orders", "1234567,7642315"]
    args += ["--store", str(store), "--reach-samples", "1000", "--failure-angles", "1"]
    args += ["--no-progress", "--scheduler", dask_pair]
    assert main([*args, "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert [d["order"] for d in data] == ["1234567", "7642315"]
    for d in data:
        m = d["measures"]
        assert list(m) == [
            "V_r", "V_6d", "V_FT(K>0.2)", "V_FT(K>0)", "V_FT_best(K>0.2)", "V_FT_best(K>0)",
            "failure", "cost",
        ]  # fmt: skip
        for name in ("V_r", "V_6d", "V_FT(K>0.2)", "V_FT(K>0)"):
            e = m[name]
            assert {"value", "unit", "percent", "percent_stderr", "ci95_percent"} <= set(e)
            assert e["samples"] == 300
        assert m["V_FT(K>0)"]["count"] <= m["V_6d"]["count"]
        assert m["V_FT(K>0.2)"]["count"] <= m["V_FT(K>0)"]["count"]
        assert m["failure"]["locks"] == 14  # the lower limit and the design angle of 7 joints
        assert 0 <= m["failure"]["least_retained_6d"]["fraction"] <= 1
    header = ranking_csv(data).splitlines()[0]
    assert "V_FT_best(K>0.2)_percent" in header and "least_retained_6d_percent" in header
    rmax = {o: v[2] for o, v in numbers(store).items()}
    assert rmax["1234567"] == pytest.approx(9.4075, abs=1e-4)
    before = numbers(store)
    assert main(args) == 0
    assert numbers(store) == before


def _start_cli(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "ftrobot.cli", *args],
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=open(log, "wb"),
    )


def _wait_rows(store: Path, proc: subprocess.Popen[bytes], timeout: float = 120) -> int:
    """Wait until the sweep in ``proc`` has committed a few designs."""
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        n = row_count(store)
        if n >= 2:
            return n
        time.sleep(0.02)
    raise AssertionError(f"no rows appeared (exit status {proc.poll()})")


@pytest.mark.slow
def test_killed_client_resumes(reference: Path, dask_pair: str, tmp_path: Path) -> None:
    """SIGKILL the client halfway; the same command then computes only what is missing."""
    store = tmp_path / "kill.sqlite"
    args = sweep_cmd(store, "--scheduler", dask_pair, "--batch-size", "2")
    proc = _start_cli(args, tmp_path / "client.log")
    _wait_rows(store, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    partial = numbers(store)
    assert 0 < len(partial) < len(ORDERS)
    assert main(args) == 0
    got = numbers(store)
    assert got == numbers(reference)
    assert all(got[o] == v for o, v in partial.items())


@pytest.mark.slow
def test_killed_worker_resumes(reference: Path, dask_pair: str, tmp_path: Path) -> None:
    """SIGKILL a worker process mid-task; the sweep (or its rerun) ends with every design once."""
    import threading

    from distributed import Client

    store = tmp_path / "wkill.sqlite"
    args = sweep_cmd(store, "--scheduler", dask_pair, "--batch-size", "2")
    with Client(dask_pair, timeout=10) as c:
        pids = list(c.run(os.getpid).values())
    status: list[int] = []
    sweep = threading.Thread(target=lambda: status.append(main(args)))
    sweep.start()
    end = time.monotonic() + 120
    while row_count(store) < 2 and sweep.is_alive() and time.monotonic() < end:
        time.sleep(0.02)
    assert 0 < row_count(store) < len(ORDERS)
    os.kill(pids[0], signal.SIGKILL)  # mid-task: the sweep is still running
    sweep.join(timeout=180)
    assert status and status[0] in (0, 2)  # 2: a batch failed; its designs are missing
    assert main(args) == 0  # resume: computes only what is missing
    assert numbers(store) == numbers(reference)


def _one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("ftrobot: error:")
    return err[0]


def test_unreachable_scheduler(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    store = tmp_path / "copy.sqlite"
    store.write_bytes(reference.read_bytes())
    assert "1234576" not in ORDERS
    extra = ["--orders", "1234567,1234576"]  # one design is missing: a cluster is needed
    before = sha(store)
    t0 = time.monotonic()
    args = sweep_cmd(store, "--scheduler", f"tcp://127.0.0.1:{free_port()}")
    assert main([*args[:1], *extra, *args[3:]]) == 2
    assert time.monotonic() - t0 < 15
    assert "scheduler" in _one_line_error(capsys)
    assert sha(store) == before


def test_store_with_other_parameters(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    store = tmp_path / "copy.sqlite"
    store.write_bytes(reference.read_bytes())
    before = sha(store)
    assert main(sweep_cmd(store, "--seed", "1")) == 2
    assert "other params" in _one_line_error(capsys)
    assert main([*sweep_cmd(store)[:-1], "--reach-samples", "999", "--no-progress"]) == 2
    _one_line_error(capsys)
    assert main(sweep_cmd(store, "--measures", "full")) == 2
    _one_line_error(capsys)
    assert sha(store) == before
    with SweepStore.read(store) as s:
        assert s.count() == len(ORDERS)


@pytest.mark.parametrize(
    "content", [b"1234567\n1234568\n", b"hello world\n", b"\xff\xfe\x00garbage", b"12345\n", b"\n"]
)
def test_malformed_orders_file(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], content: bytes
) -> None:
    store = tmp_path / "copy.sqlite"
    store.write_bytes(reference.read_bytes())
    before = sha(store)
    bad = tmp_path / "orders.txt"
    bad.write_bytes(content)
    args = sweep_cmd(store)
    args[2] = str(bad)
    assert main(args) == 2
    _one_line_error(capsys)
    assert sha(store) == before


def test_not_a_store(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"not a database at all" * 100)
    before = sha(junk)
    assert main(sweep_cmd(junk)) == 2
    _one_line_error(capsys)
    assert main(["sweep", "--report", str(tmp_path / "missing.sqlite")]) == 2
    _one_line_error(capsys)
    assert sha(junk) == before
