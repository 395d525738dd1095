"""A cold ``ftrobot compile``: wall and CPU seconds, with and without linking callees as compiled.

Each mode runs ``ftrobot compile`` in a fresh process on an empty numba cache
(``NUMBA_CACHE_DIR`` in a temporary folder) and prints the command's own
per-run lines (``analyze``, ``analyze --self-motion``, ...) and the process's
wall and CPU time:

* ``as compiled``: the default, :func:`ftrobot.kinematics.linking.link_as_compiled`;
* ``numba``: ``FTROBOT_LINK_AS_COMPILED=0``, numba's own linking (every caller
  optimises its callees again).

The modes alternate (``--repeat``) so that they share the machine's load;
the load average is printed with each run.

    python benchmarks/bench_compile.py [--modes as-compiled,numba] [--repeat 1]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MODES = {"as-compiled": "1", "numba": "0"}


def cold_compile(mode: str) -> tuple[float, float, str]:
    """(wall s, CPU s, the command's stdout) of one cold ``ftrobot compile``."""
    with tempfile.TemporaryDirectory(prefix="ftrobot-bench-compile-") as tmp:
        env = {
            **os.environ,
            "NUMBA_CACHE_DIR": str(Path(tmp) / "cache"),
            "FTROBOT_LINK_AS_COMPILED": MODES[mode],
            "PYTHONPATH": str(REPO),
        }
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-m", "ftrobot.cli", "compile"],
            env=env,
            capture_output=True,
            text=True,
            cwd=tmp,
            check=False,
        )
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{mode}: ftrobot compile failed: {done.stderr.strip()}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, done.stdout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", default="as-compiled,numba")
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args()
    modes = args.modes.split(",")
    for mode in modes:
        if mode not in MODES:
            raise SystemExit(f"--modes: {mode!r} is not one of {', '.join(MODES)}")
    for r in range(args.repeat):
        for mode in modes:
            load = os.getloadavg()[0]
            wall, cpu, out = cold_compile(mode)
            print(f"[{r + 1}] {mode:<12} wall {wall:7.1f} s  CPU {cpu:7.1f} s  (load {load:.1f})")
            for line in out.splitlines():
                print(f"      {line}")


if __name__ == "__main__":
    main()
