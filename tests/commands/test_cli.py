"""The ``ftrobot`` entry point in process: help, usage errors, shared options, compile notice."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ftrobot import __version__
from ftrobot.cli import COMMANDS, get_argument_parser, main
from ftrobot.commands.common import COMPILE_NOTICE, SHARED_OPTIONS, add_options, with_k_min
from ftrobot.workspace.options import VolumeOptions

from conftest import REPO


def one_line(text: str) -> str:
    lines = text.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_subcommand_help_exits_0(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: ftrobot {command}")


def test_top_level_help_lists_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert all(command in out for command in COMMANDS)


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"ftrobot {__version__}"


@pytest.mark.parametrize(
    "argv,match",
    [
        ([], "required: COMMAND"),
        (["bogus"], "invalid choice: 'bogus'"),
        (["analyze"], "required: robot"),
        (
            ["analyze", "robot1", "--samples", "x"],
            "must be a positive integer in 1..1000000000",
        ),
        (["sweep", "--measures", "some"], "invalid choice: 'some'"),
        (["compare", "robot1", "--task", "orientation"], "invalid choice: 'orientation'"),
        (["view", "robot1", "--lock", "two"], "must be an integer"),
    ],
)
def test_usage_error_is_one_line_exit_2(
    argv: list[str], match: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    captured = capsys.readouterr()
    line = one_line(captured.err)
    assert line.startswith("ftrobot") and match in line and "--help" in line
    assert captured.out == ""


def test_shared_k_min_help_names_the_default_of_volume_options() -> None:
    default = " and ".join(f"{k:g}" for k in VolumeOptions.k_min)
    assert f"(default: {default})" in SHARED_OPTIONS["k_min"]["help"]


def test_k_min_only_when_given() -> None:
    base = VolumeOptions(samples=10)
    parser = argparse.ArgumentParser()
    add_options(parser, k_min=True)
    assert with_k_min(base, parser.parse_args([])) is base
    given = with_k_min(base, parser.parse_args(["--k-min", "0.1", "--k-min", "0.3"]))
    assert given.k_min == (0.1, 0.3) and given.samples == 10


def test_add_options_forms() -> None:
    parser = argparse.ArgumentParser()
    add_options(parser, samples=(7, "samples (default 7)"), seed="the seed", task=True)
    args = parser.parse_args([])
    assert (args.samples, args.seed, args.task) == (7, 0, "pose")
    assert parser.parse_args(["--samples", "1e3"]).samples == 1000
    with pytest.raises(TypeError, match="--reach-samples needs its help"):
        add_options(argparse.ArgumentParser(), reach_samples=True)


def test_every_shared_option_is_used_and_keeps_its_keywords() -> None:
    """Each shared option appears in some command with the shared type, default or metavar."""
    used: set[str] = set()
    sub = next(
        a for a in get_argument_parser()._actions if isinstance(a, argparse._SubParsersAction)
    )
    for parser in sub.choices.values():
        for action in parser._actions:
            name = action.dest
            if name in SHARED_OPTIONS and action.option_strings:
                used.add(name)
                spec = SHARED_OPTIONS[name]
                assert action.option_strings == ["--" + name.replace("_", "-")]
                for key in ("type", "metavar", "choices"):
                    if key in spec:
                        assert getattr(action, key) == spec[key], (name, key)
    assert used == set(SHARED_OPTIONS)


TINY_KERNEL = """
import numba


@numba.njit(cache=True)
def plus_one(x):
    return x + 1.0
"""

RUN_TINY = """
import sys
sys.path.insert(0, sys.argv[1])
from tiny_kernel import plus_one
from ftrobot.commands.common import compile_kernels
print(compile_kernels(lambda: plus_one(1.0)))
"""


def _fresh_cache_env(tmp_path: Path) -> dict[str, str]:
    return {
        **os.environ,
        "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache"),
        "PYTHONPATH": str(REPO),
    }


def test_compile_notice_only_on_a_cache_miss(tmp_path: Path) -> None:
    """numba's own compile event: the notice on the first run, none once the cache is warm."""
    (tmp_path / "tiny_kernel.py").write_text(textwrap.dedent(TINY_KERNEL))
    env = _fresh_cache_env(tmp_path)
    runs = [
        subprocess.run(
            [sys.executable, "-c", RUN_TINY, str(tmp_path)],
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
            check=True,
        )
        for _ in range(2)
    ]
    assert runs[0].stdout.strip() == "True"
    assert one_line(runs[0].stderr) == COMPILE_NOTICE
    assert runs[1].stdout.strip() == "False"
    assert runs[1].stderr == ""
    assert any((tmp_path / "numba-cache").rglob("*.nbi"))


def test_a_closed_pipe_exits_quietly(tmp_path: Path) -> None:
    """``ftrobot robots | head -0``: the reader is gone before the first line; no traceback.

    The read end is closed before the child writes (its imports take far longer
    than closing a pipe), so its first write fails with EPIPE.
    """
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "ftrobot.cli", "robots"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
        cwd=tmp_path,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 1
    assert err == ""  # neither a traceback nor "Exception ignored ... BrokenPipeError"


def test_a_closed_pipe_in_process_returns_1(monkeypatch: pytest.MonkeyPatch) -> None:
    from ftrobot.commands import robots

    def closed(args: argparse.Namespace) -> int:
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(robots, "run", closed)
    assert main(["robots"]) == 1


@pytest.mark.parametrize(
    "error,line",
    [
        (
            OSError(28, "No space left on device", "out/k.png"),
            "ftrobot: error: No space left on device: 'out/k.png' (check the path",
        ),
        (PermissionError(13, "Permission denied"), "ftrobot: error: Permission denied (check"),
        (MemoryError(), "ftrobot: error: out of memory; use fewer --samples or a smaller --chunk"),
    ],
)
def test_what_no_check_foresees_is_one_line(
    error: BaseException,
    line: str,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """A full disk or a lost permission during the run (here raised by the command itself)."""
    from ftrobot.commands import robots

    def fails(args: argparse.Namespace) -> int:
        raise error

    monkeypatch.setattr(robots, "run", fails)
    assert main(["robots"]) == 2
    assert one_line(capsys.readouterr().err).startswith(line)


def test_an_error_message_over_several_lines_prints_its_first(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from ftrobot.commands import robots
    from ftrobot.exceptions import FtrobotError

    def fails(args: argparse.Namespace) -> int:
        raise FtrobotError("what is wrong\nmore detail")

    monkeypatch.setattr(robots, "run", fails)
    assert main(["robots"]) == 2
    assert one_line(capsys.readouterr().err) == "ftrobot: error: what is wrong"
