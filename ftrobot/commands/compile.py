"""``ftrobot compile``: compile every numba kernel once, into numba's on-disk cache.

The installation step that spares the first real run its compile time: it
runs ``analyze`` (with and without ``--self-motion``), ``failure`` (one and
two failures), ``limits``, ``plan`` (both tasks), ``compare`` and a
one-design ``sweep`` on the smallest inputs, and the one-at-a-time IK that no
command uses (``BatchEngine(lanes=False)``, the reference of the lanes), in this
process and in a temporary folder, so that every kernel is compiled for the
argument types of the real commands. Later processes load the kernels from the cache (numba's
``__pycache__`` folders next to the sources, or ``NUMBA_CACHE_DIR``). Run it
again after upgrading ftrobot or numba; with the cache warm it only loads the
kernels and runs the tiny commands (``docs/benchmarks.md`` has the times).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "compile",
        help="compile the kernels once into numba's cache (an installation step)",
        description=__doc__.splitlines()[0].split(": ", 1)[1],
    )
    p.set_defaults(run=run)


def tiny_runs(work: Path) -> dict[str, list[str]]:
    """Name -> argv of the commands whose kernels are compiled, at the smallest counts."""
    tiny = ["--samples", "2", "--reach-samples", "10", "--no-progress"]
    return {
        "analyze": ["analyze", "robot1", *tiny, "--store", str(work / "analyze")],
        "analyze --self-motion": [
            "analyze",
            "robot1",
            *tiny,
            "--self-motion",
            "--store",
            str(work / "self-motion"),
        ],
        "failure": [
            "failure",
            "robot1",
            *tiny,
            "--joints",
            "1",
            "--angles",
            "1",
            "--store",
            str(work / "failure"),
        ],
        "failure --failures 2": [
            "failure",
            "robot1",
            *tiny,
            "--failures",
            "2",
            "--pairs",
            "1-2",
            "--angles",
            "2",
            "--store",
            str(work / "pairs"),
        ],
        "limits": [
            "limits",
            "robot1",
            "--task",
            "both",
            "--samples",
            "2",
            "--reach-samples",
            "10",
            "--starts",
            "1",
            "--angles",
            "2",
            "--no-progress",
        ],
        "plan": ["plan", "robot1", "--line", "0.5,0,1,0.6,0,1"],
        "plan --task position": [
            "plan",
            "robot1",
            "--line",
            "0.5,0,1,0.6,0,1",
            "--task",
            "position",
        ],
        "compare": [
            "compare",
            "robot1",
            *tiny,
            "--joint-samples",
            "10",
            "--failure-angles",
            "1",
        ],
        "sweep": [
            "sweep",
            "--orders",
            "1234567",
            "--reach-samples",
            "10",
            "--workers",
            "1",
            "--no-progress",
            "--store",
            str(work / "sweep.sqlite"),
        ],
    }


def one_at_a_time_ik() -> None:
    """``BatchEngine(..., lanes=False).ik`` in both tasks, on one target."""
    import numpy as np

    from ftrobot import load_robot
    from ftrobot.kinematics.engine import BatchEngine

    engine = BatchEngine(load_robot("robot1"), lanes=False)
    rots, pos, _ = engine.fk_jacobian(engine.arm.design_q[None, :])
    engine.ik(pos + 0.1, mode="position")
    engine.ik(pos + 0.1, np.ascontiguousarray(rots), mode="pose")


def run(args: argparse.Namespace) -> int:
    from ftrobot.cli import main

    from .common import COMPILE_NOTICE

    print(COMPILE_NOTICE, file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="ftrobot-compile-") as tmp:
        for name, argv in tiny_runs(Path(tmp)).items():
            t = time.perf_counter()
            out, err = io.StringIO(), io.StringIO()
            with (
                contextlib.redirect_stdout(out),
                contextlib.redirect_stderr(err),
                warnings.catch_warnings(),
            ):
                warnings.simplefilter("ignore")  # the tiny runs' output is not the user's
                status = main(argv)
            if status != 0:
                print(f"ftrobot compile: {name} failed: {err.getvalue().strip()}", file=sys.stderr)
                return status
            print(f"{name:<22} {time.perf_counter() - t:6.1f} s", flush=True)
    t = time.perf_counter()
    one_at_a_time_ik()
    print(f"{'ik one at a time':<22} {time.perf_counter() - t:6.1f} s", flush=True)
    print(f"kernels compiled into numba's cache in {time.perf_counter() - t0:.1f} s")
    return 0
