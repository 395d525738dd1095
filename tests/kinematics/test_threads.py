"""kinematics.threads.run_strided: every task once, any thread count, errors not lost."""

from __future__ import annotations

import threading

import numba
import numpy as np
import pytest

from ftrobot import load_robot
from ftrobot.kinematics.threads import run_strided
from ftrobot.workspace.options import VolumeOptions


def _recorder(seen: list[tuple[int, int, int]], tasks: int):  # type: ignore[no-untyped-def]
    def kernel(first: int, stride: int, marks: np.ndarray) -> None:
        for t in range(first, tasks, stride):
            marks[t] += 1
            seen.append((first, stride, threading.get_ident()))

    return kernel


@pytest.mark.parametrize("tasks", [1, 2, 3, 17])
def test_every_task_runs_once_on_numbas_thread_count(tasks: int) -> None:
    before = numba.get_num_threads()
    try:
        for threads in range(1, numba.config.NUMBA_NUM_THREADS + 1):  # type: ignore[attr-defined]
            numba.set_num_threads(threads)
            seen: list[tuple[int, int, int]] = []
            marks = np.zeros(tasks, dtype=np.int64)
            run_strided(_recorder(seen, tasks), tasks, marks)
            assert marks.tolist() == [1] * tasks
            strides = {s for _, s, _ in seen}
            assert strides == {min(threads, tasks)}
            if min(threads, tasks) == 1:  # one thread: the caller's own
                assert {ident for *_, ident in seen} == {threading.get_ident()}
    finally:
        numba.set_num_threads(before)


def test_an_error_in_a_thread_is_raised_after_all_finish() -> None:
    done: list[int] = []

    def kernel(first: int, stride: int) -> None:
        if first == 0:
            raise ValueError("task 0 failed")
        done.append(first)

    before = numba.get_num_threads()
    try:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
        threads = numba.get_num_threads()
        with pytest.raises(ValueError, match="task 0 failed"):
            run_strided(kernel, 8, *())
        assert sorted(done) == list(range(1, threads))
    finally:
        numba.set_num_threads(before)


def test_the_volume_kernel_writes_the_same_rows_on_one_and_on_every_thread() -> None:
    from ftrobot.kinematics.engine import BatchEngine
    from ftrobot.workspace.volumes import chunk_job, classify_chunk

    arm = load_robot("robot1")
    job = chunk_job(BatchEngine(arm), 9.4, VolumeOptions(samples=300, seed=5))
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = classify_chunk(job, 0, 300)
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
        every = classify_chunk(job, 0, 300)
    finally:
        numba.set_num_threads(before)
    for name in one.arrays._fields:
        np.testing.assert_array_equal(getattr(one.arrays, name), getattr(every.arrays, name))
