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
        if hasattr(args, "no_progress"):  # nothing on stderr but the compile notice
            assert args.no_progress


def _cli(*argv: str, env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess[str]:
    done = subprocess.run(
        [sys.executable, "-m", "ftrobot.cli", *argv],
        env=env,
        capture_output=True,
        text=True,
        timeout=1800,
        cwd=cwd,
    )
    assert done.returncode == 0, done.stderr
    return done


def _first_stderr_line(*argv: str, env: dict[str, str], cwd: Path) -> str:
    """The first line a command writes to stderr; the process is stopped after it."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "ftrobot.cli", *argv],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,
    )
    try:
        assert proc.stderr is not None
        return proc.stderr.readline().rstrip("\n")
    finally:
        proc.kill()
        proc.wait(timeout=60)


TINY = ["--samples", "1", "--reach-samples", "10"]


def test_a_first_run_on_an_empty_cache_says_it_compiles_before_anything_else(
    tmp_path: Path,
) -> None:
    """On an empty numba cache the compile notice is the first line, before the progress bar.

    The notice is printed at numba's first compile event, so the process is
    stopped once the line has been read: the compile itself is the other
    test's (the suite pays for one cold compile, ``ftrobot compile``'s, not two).
    """
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(REPO)}
    argv = ["analyze", "robot1", *TINY, "--store", str(tmp_path / "a")]
    assert _first_stderr_line(*argv, env=env, cwd=tmp_path) == COMPILE_NOTICE
    assert _first_stderr_line("compile", env=env, cwd=tmp_path) == COMPILE_NOTICE


@pytest.mark.slow
def test_after_compile_no_command_compiles(tmp_path: Path) -> None:
    """After ``ftrobot compile`` on the suite's own numba cache, nothing compiles.

    ``analyze`` prints no notice but keeps its progress bar, and neither
    ``self-motion`` (the tracer, which ``analyze`` never runs) nor ``plan``
    (the locked arm's continuation) compiles anything. The README's test
    command runs ``ftrobot compile`` before the tests, so the commands are
    first run as they are; only if one of them compiles (a cache that
    ``compile`` has not filled yet) does the test run ``ftrobot compile``
    and ask again, and then nothing may compile.
    """
    env = {**os.environ, "PYTHONPATH": str(REPO)}

    def quiet_runs() -> bool:
        store = tmp_path / f"a{len(list(tmp_path.glob('a*')))}"  # a new run, not a resume
        again = _cli("analyze", "robot1", *TINY, "--store", str(store), env=env, cwd=tmp_path)
        assert "samples/s" in again.stderr  # the bar itself is there
        after = _cli("self-motion", "robot1", env=env, cwd=tmp_path)
        assert "K" in after.stdout
        plan = _cli("plan", "robot1", "--line", "0.5,0,1,0.6,0,1", env=env, cwd=tmp_path)
        assert "k_greedy" in plan.stdout
        return COMPILE_NOTICE not in again.stderr + after.stderr + plan.stderr

    if not quiet_runs():
        compiled = _cli("compile", env=env, cwd=tmp_path)
        assert "kernels compiled into numba's cache" in compiled.stdout
        assert quiet_runs()
