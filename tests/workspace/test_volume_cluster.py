"""``analyze|failure --scheduler``: volume chunks on a separately started Dask cluster.

A ``dask scheduler`` and two single-thread ``dask worker`` processes are started
on free loopback ports for this module and killed at its end. The runs on them
must give the JSON of a local run (wall times aside), survive a worker killed
mid-run, resume from the chunks the client saved, and an unreachable
scheduler must fail fast with exit status 2.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ftrobot import load_robot
from ftrobot.cli import main
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.reach import max_reach
from ftrobot.workspace.results import FIELDS, SampleResults
from ftrobot.workspace.volumes import run_volumes, share_on_cluster

pytest.importorskip("distributed")

HOST = "127.0.0.1"
ROOT = Path(__file__).resolve().parents[2]
DASK = str(Path(sys.executable).with_name("dask"))
#: Small runs: many chunks of few samples, so that several tasks run at once.
ANALYZE = ["--samples", "480", "--chunk", "60", "--reach-samples", "2000", "--no-progress"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind((HOST, 0))
        return int(s.getsockname()[1])


def start_worker(address: str) -> subprocess.Popen[bytes]:
    """One ``dask worker`` process (no nanny, so that killing it loses the worker)."""
    env = {
        **os.environ,
        "PYTHONPATH": str(ROOT),
        "NUMBA_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
    }
    return subprocess.Popen(
        [
            DASK,
            "worker",
            address,
            "--nthreads",
            "1",
            "--no-nanny",
            "--host",
            HOST,
            "--no-dashboard",
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def stop(procs: list[subprocess.Popen[bytes]]) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


@pytest.fixture(scope="module")
def scheduler() -> Iterator[str]:
    """Address of a running ``dask scheduler`` with two single-thread workers."""
    from distributed import Client

    address = f"tcp://{HOST}:{free_port()}"
    port = address.rsplit(":", 1)[1]
    procs = [
        subprocess.Popen(
            [DASK, "scheduler", "--host", HOST, "--port", port, "--no-dashboard"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        with Client(address, timeout=30) as client:
            procs += [start_worker(address), start_worker(address)]
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        stop(procs[1:])
        stop(procs[:1])


def without_seconds(value: Any) -> Any:
    """The JSON without its wall times (every key named ``seconds``)."""
    if isinstance(value, dict):
        return {k: without_seconds(v) for k, v in value.items() if k != "seconds"}
    if isinstance(value, list):
        return [without_seconds(v) for v in value]
    return value


def chunk_tasks(address: str) -> int:
    """Chunk tasks the scheduler has seen finish so far (key prefix ``ftrobot-chunk``)."""
    from distributed import Client

    def count(dask_scheduler: Any) -> int:
        prefix = dask_scheduler.task_prefixes.get("ftrobot-chunk")
        return 0 if prefix is None else int(prefix.state_counts["memory"])

    with Client(address, timeout=30) as client:
        return int(client.run_on_scheduler(count))


def run_json(tmp_path: Path, name: str, argv: list[str]) -> dict[str, Any]:
    out = tmp_path / f"{name}.json"
    assert main([*argv, "--store", str(tmp_path / name), "--json", str(out)]) == 0
    return json.loads(out.read_text())


def test_analyze_on_the_cluster_is_the_local_run(scheduler: str, tmp_path: Path) -> None:
    argv = ["analyze", "robot1", *ANALYZE]
    local = run_json(tmp_path, "local", argv)
    before = chunk_tasks(scheduler)
    remote = run_json(tmp_path, "remote", [*argv, "--scheduler", scheduler])
    assert chunk_tasks(scheduler) - before == 480 // 60  # every chunk ran on the cluster
    assert without_seconds(remote) == without_seconds(local)
    # The client saved every chunk; a lost one is recomputed on the cluster on --resume.
    chunks = sorted((tmp_path / "remote").glob("chunk_*.npz"))
    assert len(chunks) == 480 // 60
    chunks[3].unlink()
    before = chunk_tasks(scheduler)
    resumed = run_json(tmp_path, "remote", [*argv, "--scheduler", scheduler, "--resume"])
    assert chunks[3].exists()
    assert chunk_tasks(scheduler) - before == 1
    assert without_seconds(resumed) == without_seconds(local)


def test_failure_on_the_cluster_is_the_local_run(scheduler: str, tmp_path: Path) -> None:
    argv = ["failure", "robot1", "--joints", "2", "--angles", "1", *ANALYZE]
    local = run_json(tmp_path, "local", argv)
    before = chunk_tasks(scheduler)
    remote = run_json(tmp_path, "remote", [*argv, "--scheduler", scheduler])
    # The chunks of the pre-failure run and of every lock ran on the cluster.
    assert chunk_tasks(scheduler) - before == (1 + len(local["locks"])) * (480 // 60)
    assert without_seconds(remote) == without_seconds(local)


def test_a_worker_killed_mid_run_is_survived(scheduler: str) -> None:
    """A third worker is killed while it runs a chunk; Dask reruns that chunk elsewhere."""
    from distributed import Client

    engine = BatchEngine(load_robot("robot1"))
    options = VolumeOptions(samples=600, chunk=40, seed=3)
    r_max = max_reach(engine, 2000, options.seed).r_max
    local = run_volumes(engine, r_max, options)
    extra = start_worker(scheduler)
    killed: dict[str, Any] = {}
    try:
        with Client(scheduler, timeout=30) as client:
            client.wait_for_workers(3, timeout=60)
            pids = client.run(os.getpid)
            victim = next(a for a, pid in pids.items() if pid == extra.pid)

            def on_chunk(start: int, chunk: SampleResults) -> None:
                if killed:
                    killed["after"] += 1
                    return
                deadline = time.monotonic() + 30
                while not client.processing([victim])[victim] and time.monotonic() < deadline:
                    time.sleep(0.02)
                killed["tasks"] = list(client.processing([victim])[victim])
                killed["after"] = 0
                extra.kill()

            remote = run_volumes(engine, r_max, options, on_chunk=on_chunk, executor=client)
    finally:
        stop([extra])
    assert killed["tasks"], "the killed worker was running no chunk"
    assert killed["after"] > 0
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(remote, field), getattr(local, field))


def only_on(address: str, key: str) -> Any:
    """Scheduler function: drop every replica of ``key`` but the one on ``address``.

    What the active memory manager does to the replicas no waiting task needs.
    """

    def drop(dask_scheduler: Any) -> list[str]:
        ts = dask_scheduler.tasks[key]
        for ws in list(ts.who_has or ()):
            if ws.address != address:
                dask_scheduler.request_remove_replicas(ws.address, [key], stimulus_id="test")
        return sorted(ws.address for ws in ts.who_has or ())

    return drop


def test_the_shared_value_outlives_the_worker_with_its_last_copy(scheduler: str) -> None:
    """A worker holding the only copy of the value every chunk needs dies: it is made again.

    A value scattered with ``client.scatter`` would be forgotten and every task
    needing it cancelled (``FutureCancelledError: ... already forgotten``), which
    is how a run lost a chunk when its worker was killed near the end.
    """
    from distributed import Client

    extra = start_worker(scheduler)
    value = np.arange(1000.0)
    try:
        with Client(scheduler, timeout=30) as client:
            client.wait_for_workers(3, timeout=60)
            victim = next(a for a, pid in client.run(os.getpid).items() if pid == extra.pid)
            shared = share_on_cluster(client, value, f"ftrobot-test-{uuid.uuid4().hex[:12]}")
            # A replica on the victim, then none elsewhere.
            client.submit(len, shared, workers=[victim], allow_other_workers=False).result(30)
            deadline = time.monotonic() + 30
            while client.run_on_scheduler(only_on(victim, shared.key)) != [victim]:
                assert time.monotonic() < deadline, "the other replicas were not dropped"
                time.sleep(0.05)
            extra.kill()
            deadline = time.monotonic() + 30
            while victim in client.scheduler_info()["workers"]:
                assert time.monotonic() < deadline, "the scheduler did not lose the worker"
                time.sleep(0.05)
            total = client.submit(np.sum, shared, pure=False).result(30)
            shared.release()
    finally:
        stop([extra])
    assert total == value.sum()


def test_an_unreachable_scheduler_fails_fast(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    address = f"tcp://{HOST}:{free_port()}"  # nothing listens there
    t0 = time.monotonic()
    code = main(["analyze", "robot1", *ANALYZE, "--store", str(tmp_path), "--scheduler", address])
    elapsed = time.monotonic() - t0
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert address in err
    assert elapsed < 5.0
