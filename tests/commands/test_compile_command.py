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
def test_after_compile_a_new_process_compiles_nothing(tmp_path: Path) -> None:
    """On a fresh numba cache: ``ftrobot compile``, then ``analyze`` prints no compile notice."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(REPO)}
    first = subprocess.run(
        [sys.executable, "-m", "ftrobot.cli", "compile"],
        env=env,
        capture_output=True,
        text=True,
        timeout=1200,
        cwd=tmp_path,
    )
    assert first.returncode == 0, first.stderr
    assert first.stderr.splitlines()[0] == COMPILE_NOTICE
    assert "kernels compiled into numba's cache" in first.stdout
    argv = [sys.executable, "-m", "ftrobot.cli", "analyze", "robot1", "--samples", "3"]
    argv += ["--reach-samples", "10", "--store", str(tmp_path / "store"), "--no-progress"]
    second = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=600)
    assert second.returncode == 0, second.stderr
    assert COMPILE_NOTICE not in second.stderr
