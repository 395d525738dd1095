"""Dask distributed clients for sweeps and volume runs: a LocalCluster, or an existing scheduler.

:func:`scheduler_chunks` runs the volume chunks of ``ftrobot analyze`` and
``ftrobot failure`` on an existing scheduler (``--scheduler``).

A LocalCluster's scheduler, workers and dashboard listen on 127.0.0.1
only. Workers are processes with one Dask thread each; numba is held to one thread
per worker (``NUMBA_NUM_THREADS=1`` in a LocalCluster's worker environment,
and :class:`OneNumbaThread` on any cluster) so that ``W`` workers use ``W``
cores. Dask's connection errors are re-raised as
:class:`~ftrobot.exceptions.SchedulerError`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import sys
from collections.abc import Iterator
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from ftrobot.exceptions import InvalidOptionError, SchedulerError

#: Seconds to wait for an existing scheduler before giving up.
CONNECT_TIMEOUT = 5.0

#: Seconds ``analyze|failure --scheduler`` wait for the scheduler: the command fails within 5 s.
CHUNKS_CONNECT_TIMEOUT = 4.0

#: Address a LocalCluster's scheduler, workers and dashboard listen on: this machine only.
LOCAL_HOST = "127.0.0.1"


def _dashboard_address(host: str = LOCAL_HOST) -> str | None:
    """``host:8787`` if free, else ``host:0`` (any free port); ``None`` without bokeh.

    The host is always spelled out: Dask binds a bare ``:8787`` to every address.
    """
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return None
    with socket.socket() as s:
        try:
            s.bind((host, 8787))
        except OSError:
            return f"{host}:0"
    return f"{host}:8787"


class OneNumbaThread(WorkerPlugin):
    """Worker plugin: ``NUMBA_NUM_THREADS=1`` before numba is imported in the worker."""

    name = "ftrobot-one-numba-thread"

    def setup(self, worker: Any) -> None:
        os.environ["NUMBA_NUM_THREADS"] = "1"
        if "numba" in sys.modules:
            import numba

            numba.set_num_threads(1)


@contextlib.contextmanager
def sweep_client(
    scheduler: str | None = None,
    workers: int | None = None,
    *,
    timeout: float = CONNECT_TIMEOUT,
    quiet: bool = False,
    host: str = LOCAL_HOST,
) -> Iterator[Any]:
    """A ``distributed.Client`` for the duration of a ``with`` block.

    Args:
        scheduler: Address such as ``tcp://host:8786`` of an existing
            scheduler; ``None`` starts a LocalCluster.
        workers: LocalCluster worker processes (default: every core).
        timeout: Seconds to wait for ``scheduler`` [s].
        quiet: Do not print the dashboard link.
        host: Address a LocalCluster's scheduler, workers and dashboard listen
            on; default 127.0.0.1, this machine only.

    Raises:
        SchedulerError: The scheduler cannot be reached or the cluster started.
        InvalidOptionError: ``workers < 1``.
    """
    from distributed import Client, LocalCluster

    if workers is not None and workers < 1:
        raise InvalidOptionError(f"--workers must be >= 1, got {workers}")
    cluster = None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError, TypeError) as e:
            raise SchedulerError(
                f"cannot reach Dask scheduler {scheduler} within {timeout:g} s "
                f"({type(e).__name__}); check the address (tcp://HOST:PORT) and that "
                "`dask scheduler` is running"
            ) from e
    else:
        dashboard = _dashboard_address(host)
        try:
            cluster = LocalCluster(
                n_workers=workers or os.cpu_count() or 1,
                host=host,
                threads_per_worker=1,
                processes=True,
                env={"NUMBA_NUM_THREADS": "1"},
                dashboard_address=dashboard,
                silence_logs=logging.ERROR,
            )
            client = Client(cluster, timeout=60)
        except (OSError, TimeoutError, RuntimeError) as e:
            if cluster is not None:
                cluster.close()
            raise SchedulerError(f"cannot start a local Dask cluster: {e}") from e
        if not quiet and dashboard is not None and cluster.dashboard_link:
            print(f"Dask dashboard: {cluster.dashboard_link}", file=sys.stderr)
    try:
        client.register_plugin(OneNumbaThread(), name=OneNumbaThread.name)
        yield client
    finally:
        with contextlib.suppress(Exception):
            client.close(timeout=10)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close(timeout=10)


@contextlib.contextmanager
def scheduler_chunks(
    scheduler: str | None, timeout: float = CHUNKS_CONNECT_TIMEOUT
) -> Iterator[Any]:
    """Run the volume chunks of the ``with`` block on an existing Dask scheduler.

    Yields the client, or ``None`` (and changes nothing) when ``scheduler`` is
    ``None``. See :func:`ftrobot.workspace.volumes.chunks_on`.

    Args:
        scheduler: Address ``tcp://HOST:PORT`` of a running ``dask scheduler``.
        timeout: Seconds to wait for it [s].

    Raises:
        SchedulerError: The scheduler cannot be reached within ``timeout``.
    """
    from ftrobot.workspace.volumes import chunks_on

    if scheduler is None:
        yield None
        return
    with sweep_client(scheduler, timeout=timeout, quiet=True) as client, chunks_on(client):
        yield client
