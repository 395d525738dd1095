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
import warnings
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

#: Seconds an existing scheduler is given to greet a new connection (a Dask
#: scheduler sends its handshake as soon as it accepts; it takes milliseconds).
GREETING_TIMEOUT = 2.0

#: Seconds a connected scheduler is given to have at least one worker.
WORKER_TIMEOUT = 5.0


def _host_port(address: str) -> tuple[str, int]:
    """``tcp://HOST:PORT`` (or ``HOST:PORT``) -> ``(HOST, PORT)``.

    Raises:
        InvalidOptionError: Another protocol, no port, or a port out of range.
    """
    text = address.strip()
    if "://" in text:
        proto, text = text.split("://", 1)
        if proto not in ("tcp", "tls"):
            raise InvalidOptionError(
                f"--scheduler {address!r}: ftrobot connects over tcp; give tcp://HOST:PORT"
            )
    host, sep, port = text.rpartition(":")
    host = host.strip("[]")
    if not sep or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise InvalidOptionError(
            f"--scheduler {address!r} is not tcp://HOST:PORT (e.g. tcp://10.0.0.5:8786)"
        )
    return host, int(port)


def probe_scheduler(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """Check that a Dask scheduler answers at ``address``, within ``timeout`` seconds.

    Dask's own connection waits for a handshake that a port which accepts and
    never answers does not send, and takes any reply for a message (an HTTP
    server's page once looked like a request for gigabytes). So the address is
    tried first with a plain socket: a Dask scheduler greets a new connection
    at once with its handshake (the keys ``compression`` and ``python``). A
    port that stays silent for :data:`GREETING_TIMEOUT` seconds is asked for
    an HTTP page, so that the message can say what is there.

    Raises:
        InvalidOptionError: ``address`` is not ``tcp://HOST:PORT``.
        SchedulerError: Nothing listens there, or something that is not a Dask
            scheduler does (the message says what was found).
    """
    host, port = _host_port(address)
    where = f"{host}:{port}"
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except socket.gaierror as e:
        raise SchedulerError(
            f"cannot reach Dask scheduler {address}: unknown host {host!r} ({e.strerror}); "
            "check the address (tcp://HOST:PORT)"
        ) from e
    except ConnectionRefusedError as e:
        raise SchedulerError(
            f"cannot reach Dask scheduler {address}: nothing listens on {where} "
            "(connection refused); start `dask scheduler` there or check the port"
        ) from e
    except OSError as e:  # a timeout among them
        raise SchedulerError(
            f"cannot reach Dask scheduler {address} within {timeout:g} s "
            f"({e.strerror or type(e).__name__}); check the address (tcp://HOST:PORT) and that "
            "`dask scheduler` is running"
        ) from e
    with sock:
        sock.settimeout(min(GREETING_TIMEOUT, timeout))
        greeting = b""
        try:
            greeting = sock.recv(512)
        except OSError:
            pass
        if b"compression" in greeting and b"python" in greeting:
            return
        if not greeting:
            reply = b""
            with contextlib.suppress(OSError):
                sock.sendall(b"GET / HTTP/1.0\r\nHost: " + host.encode() + b"\r\n\r\n")
                sock.settimeout(1.0)
                reply = sock.recv(64)
            greeting = reply
            if not greeting:
                raise SchedulerError(
                    f"{where} accepts connections but sent nothing in "
                    f"{min(GREETING_TIMEOUT, timeout):g} s (a Dask scheduler greets at once), so "
                    "it is not a Dask scheduler (the scheduler's port is usually 8786)"
                )
    if greeting.startswith(b"HTTP/"):
        first = greeting.split(b"\r\n", 1)[0].decode("latin-1")
        raise SchedulerError(
            f"{where} is an HTTP server ({first!r}), not a Dask scheduler; give the scheduler's "
            "own port (usually 8786; 8787 is its dashboard)"
        )
    raise SchedulerError(
        f"{where} answered, but not with a Dask scheduler's handshake ({greeting[:24]!r}); "
        "give the address of a running `dask scheduler`"
    )


def _wait_for_workers(client: Any, address: str, timeout: float) -> None:
    """Wait up to ``timeout`` seconds for the scheduler to have a worker.

    Raises:
        SchedulerError: It has none: nothing would ever run.
    """
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (TimeoutError, OSError) as e:
        raise SchedulerError(
            f"the Dask scheduler {address} has no workers (none joined within {timeout:g} s); "
            f"start some with `dask worker {address}`"
        ) from e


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


def _local_cluster(workers: int | None, host: str, dashboard: str | None) -> Any:
    """A LocalCluster of ``workers`` processes of one thread each, on ``host``."""
    from distributed import LocalCluster

    return LocalCluster(
        n_workers=workers or os.cpu_count() or 1,
        host=host,
        threads_per_worker=1,
        processes=True,
        env={"NUMBA_NUM_THREADS": "1"},
        dashboard_address=dashboard,
        silence_logs=logging.ERROR,
    )


@contextlib.contextmanager
def sweep_client(
    scheduler: str | None = None,
    workers: int | None = None,
    *,
    timeout: float = CONNECT_TIMEOUT,
    quiet: bool = False,
    host: str = LOCAL_HOST,
    worker_timeout: float = WORKER_TIMEOUT,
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
        worker_timeout: Seconds ``scheduler`` is given to have a worker [s].

    Raises:
        SchedulerError: The scheduler cannot be reached (see
            :func:`probe_scheduler`), has no worker, or the cluster cannot start.
        InvalidOptionError: ``workers < 1``.
    """
    from distributed import Client

    if workers is not None and workers < 1:
        raise InvalidOptionError(f"--workers must be >= 1, got {workers}")
    cluster = None
    if scheduler is not None:
        probe_scheduler(scheduler, timeout)
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError, TypeError) as e:
            raise SchedulerError(
                f"cannot reach Dask scheduler {scheduler} within {timeout:g} s "
                f"({type(e).__name__}); check the address (tcp://HOST:PORT) and that "
                "`dask scheduler` is running"
            ) from e
        try:
            _wait_for_workers(client, scheduler, worker_timeout)
        except SchedulerError:
            with contextlib.suppress(Exception):
                client.close(timeout=10)
            raise
    else:
        dashboard = _dashboard_address(host)
        try:
            with warnings.catch_warnings():
                # Dask warns in four lines when the dashboard's port is taken and
                # moves on to another; the link printed below is the one it took.
                warnings.filterwarnings("ignore", message="Port .* is already in use")
                cluster = _local_cluster(workers, host, dashboard)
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
