"""``ftrobot compile``: the installation step that fills numba's cache."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from ftrobot.cli import COMMANDS, get_argument_parser
from ftrobot.commands.common import COMPILE_NOTICE
from ftrobot.commands.compile import tiny_runs

from conftest import REPO


def test_every_tiny_run_is_a_valid_command_line(tmp_path: Path) -> None:
    """The runs name real subcommands and parse with the real parser."""
    parser = get_argument_parser()
    runs = tiny_runs(tmp_path)
    assert {argv[0] for argv in runs.values()} <= set(COMMANDS)
    for argv in runs.values():
        args = parser.parse_args(argv)
        assert args.run is not None
        assert "--no-progress" in argv  # nothing on stderr but the compile notice


@pytest.mark.slow
def test_the_first_run_says_it_compiles_and_after_compile_nothing_does(tmp_path: Path) -> None:
    """One fresh numba cache, one cold compile of every kernel, four processes in turn.

    ``analyze`` on the empty cache prints the compile notice before its
    progress bar; ``analyze`` again prints none (its kernels are cached) but
    keeps its bar; ``ftrobot compile`` then compiles the kernels of every
    other command (the notice again, first); after it, ``self-motion`` (the
    tracer, which ``analyze`` never ran) compiles nothing. The two
    promises shared one cold compile instead of two (the suite's cost).
    """
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(REPO)}

    def run(*argv: str) -> subprocess.CompletedProcess[str]:
        done = subprocess.run(
            [sys.executable, "-m", "ftrobot.cli", *argv],
            env=env,
            capture_output=True,
            text=True,
            timeout=1200,
            cwd=tmp_path,
        )
        assert done.returncode == 0, done.stderr
        return done

    tiny = ["--samples", "1", "--reach-samples", "10"]
    first = run("analyze", "robot1", *tiny, "--store", str(tmp_path / "a"))
    assert first.stderr.splitlines()[0] == COMPILE_NOTICE  # before the progress bar
    again = run("analyze", "robot1", *tiny, "--store", str(tmp_path / "a"))
    assert COMPILE_NOTICE not in again.stderr
    assert "samples/s" in again.stderr  # the bar itself is still there
    compiled = run("compile")
    assert compiled.stderr.splitlines()[0] == COMPILE_NOTICE
    assert "kernels compiled into numba's cache" in compiled.stdout
    after = run("self-motion", "robot1")  # the tracer, which analyze did not compile
    assert COMPILE_NOTICE not in after.stderr and "K" in after.stdout
