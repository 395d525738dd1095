"""What several sweep test modules use: a cluster as ``--workers 1`` starts, a small store.

Imported by the test modules (``from sweep_shared import ...``), not a conftest: the
tests import the top-level conftest's helpers as ``conftest``.
"""

from __future__ import annotations

import contextlib
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

#: The orders of :func:`paper_full_store`: Robot 1, Robot 2 and one other.
ORDERS = ["1234567", "7642315", "2654137"]

_made: dict[str, Path] = {}
_scheduler: list[str] = []


@contextlib.contextmanager
def one_worker_cluster() -> Iterator[str]:
    """The LocalCluster that ``ftrobot sweep --workers 1`` starts for each command (one
    worker process of one thread, ``NUMBA_NUM_THREADS=1``, on 127.0.0.1); its address.

    A module's sweeps given ``--scheduler ADDRESS`` run on its one worker, which starts
    (and loads the kernels) once instead of once per command. ``--scheduler`` turns the
    default loop cache off: give ``--loop-cache STORE.loops``, the folder of the default.
    """
    from ftrobot.sweep.cluster import LOCAL_HOST, _local_cluster

    cluster = _local_cluster(1, LOCAL_HOST, None)
    try:
        yield str(cluster.scheduler_address)
    finally:
        cluster.close(timeout=10)


def shared_scheduler(config: pytest.Config) -> str:
    """The address of a :func:`one_worker_cluster` of the test process: started at the
    first call, closed when the test session ends (``config.add_cleanup``).

    Its worker starts and loads the kernels once for the sweeps of every module that
    asks (about 4 s each time on 2 cores).
    """
    if not _scheduler:
        stack = contextlib.ExitStack()
        _scheduler.append(stack.enter_context(one_worker_cluster()))

        def close() -> None:
            _scheduler.clear()
            stack.close()

        config.add_cleanup(close)
    return _scheduler[0]


def paper_full_store(tmp_path_factory: pytest.TempPathFactory, path: Path) -> Path:
    """A full-measure store of Eq. (6)'s :data:`ORDERS` at the smallest counts
    (:func:`conftest.small_full_sweep_params`), written without Dask, copied to ``path``.

    The designs are computed once per test process and each caller gets a copy of its
    own, so that a module that changed its file would not change another's.
    """
    from ftrobot import PAPER_JACOBIAN
    from ftrobot.sweep.run import evaluate_design
    from ftrobot.sweep.store import SweepStore

    from conftest import small_full_sweep_params

    if "paper" not in _made:
        tmp = tmp_path_factory.mktemp("paper-full")
        p = small_full_sweep_params()
        made = tmp / "paper.sqlite"
        with SweepStore.open(made, p.to_json()) as s:
            for order in ORDERS:
                s.add(evaluate_design(PAPER_JACOBIAN, [int(c) for c in order], p, tmp))
        _made["paper"] = made
    shutil.copyfile(_made["paper"], path)
    return path
