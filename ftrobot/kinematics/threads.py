"""The kernels' threads: a task loop shared out over Python threads, not a ``prange``.

A ``prange`` loop makes numba compile its body as a gufunc, which links and
optimises the whole tree of kernels under it again, and then once more for
the function that holds the loop: measured, those two levels were about 30%
of compiling ``analyze`` (docs/benchmarks.md, "Cold compile"). Every batch
kernel here is already a loop over independent tasks of
:data:`~ftrobot.kinematics.dispatch.TASK` rows that writes only its own rows,
compiled ``nogil``, so plain threads run it just as well: :func:`run_strided`
calls ``kernel(first, stride, *args)`` once per thread, thread ``w`` taking
tasks ``w, w + W, w + 2W, ...``. Which thread runs a task does not change what
it writes, so the results are the same for any thread count.

The thread count is numba's (:func:`numba.get_num_threads`), so
``numba.set_num_threads`` and ``NUMBA_NUM_THREADS`` keep their meaning.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numba

_POOLS: dict[int, ThreadPoolExecutor] = {}
_LOCK = threading.Lock()


def _pool(threads: int) -> ThreadPoolExecutor:
    """One pool per thread count, kept for the process's life (a pool costs ~0.1 ms)."""
    with _LOCK:
        pool = _POOLS.get(threads)
        if pool is None:
            pool = _POOLS[threads] = ThreadPoolExecutor(threads, "ftrobot-kernel")
        return pool


def run_strided(kernel: Callable[..., Any], tasks: int, *args: Any) -> None:
    """``kernel(w, W, *args)`` for ``w < W``, ``W = min(numba's threads, tasks)``, in parallel.

    ``kernel`` is a ``nogil`` kernel that runs tasks ``w, w + W, ...`` of
    ``tasks``. With one thread (or one task) it runs in the calling thread.

    Raises:
        Exception: The first exception a thread raised, once all have finished.
    """
    threads = max(1, min(int(numba.get_num_threads()), tasks))
    if threads == 1:
        kernel(0, 1, *args)
        return
    futures = [_pool(threads).submit(kernel, w, threads, *args) for w in range(threads)]
    errors = [f.exception() for f in futures]
    for error in errors:
        if error is not None:
            raise error
