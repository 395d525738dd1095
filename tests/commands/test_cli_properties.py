"""A property-based test of the whole CLI, in process through ``main(argv)``.

Hypothesis draws a command, then options and values from that command's own
argparse parser (introspected from :func:`ftrobot.cli.get_argument_parser`):
small valid values, and hostile ones (negative, huge, NaN, empty, directories,
FIFOs, devices, missing folders, the command's own inputs and its store).
Every run, whatever the draw, must:

* exit with status 0 or 2, never show a traceback or a warning;
* print at most one line on stderr when it exits with 2, and then leave its
  folder exactly as it was (nothing computed, nothing written);
* leave its inputs byte for byte (a file may only change if it was named as
  an output), and touch no file outside its folder: the repository's tracked
  files and the bundled URDFs, a sentinel folder next to it, ``/dev/null``.

Sample counts are capped in the strategies (a valid value is always small),
so that an example takes about a second. The default suite runs 200 examples of
the plain draws, and 300 more (``test_many_command_lines``, marked ``slow``)
that may also draw fresh sweep stores (a Dask cluster each).
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import json
import os
import re
import shutil
import socket
import stat
import subprocess
import tempfile
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ftrobot import PAPER_JACOBIAN
from ftrobot.cli import COMMANDS, get_argument_parser, main

from conftest import REPO, http_port

#: Values no option may accept (or that a valid option turns into a refusal).
HOSTILE = ["-1", "0", "nan", "inf", "-inf", "1e99", "2.5", "2.5e0", "", " ", "x", "0x10"]
HOSTILE += ["1e999999999", "9223372036854775808", "-0", "1,,2", ","]

#: Paths no command may read or write; the folder's files are made by :func:`populate`.
BAD_PATHS = ["adir", "fifo", "missing/x.out", "../outside/missing/x.out", "/dev/null", ""]
#: The inputs in each folder (any of them may also be given as an output).
INPUTS = ["r1.urdf", "j.csv", "ws.json", "orders.txt", "S.sqlite", "blob.json", "link"]
OUTPUTS = ["out.json", "out2.csv", "sub/out.txt"]
#: Outputs inside the stores of the folder: a failure store ``fst`` and an analyze store ``ast``.
IN_STORES = ["fst/pre/manifest.json", "fst/method.json", "ast/manifest.json", "ast/sub/x.json"]
#: URDFs no model can be built from (made by :func:`prepared`).
DEGENERATE = ["inverted.urdf", "nan.urdf", "zero.urdf", "equal.urdf"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


#: Ports of the folder's servers that are not Dask schedulers (started by :func:`base`).
SILENT_PORT, HTTP_PORT = _free_port(), _free_port()


def pools(valid: list[str], hostile: list[str]) -> tuple[list[str], list[str]]:
    return valid, hostile


#: (small valid values, hostile values) by the option's ``dest``.
POOLS: dict[str, tuple[list[str], list[str]]] = {
    "samples": pools(["1", "2", "3", "2e0"], [*HOSTILE, "1e10"]),
    "reach_samples": pools(["10", "1e1"], [*HOSTILE, "1e10"]),
    "joint_samples": pools(["1", "5"], HOSTILE),
    "tool_offset_samples": pools(["2", "5"], HOSTILE),
    "ascent_starts": pools(["8", "1"], [*HOSTILE, "1e4"]),
    "restarts": pools(["0", "1"], [*HOSTILE, "1001"]),
    "chunk": pools(["1", "2", "16384"], [*HOSTILE, "1e8"]),
    # 2 would start a Dask LocalCluster (5-10 s) in a quarter of the draws of every command
    # that has --workers; the worker-count tests of analyze, failure and limits cover it
    "workers": pools(["1"], [*HOSTILE, "1025"]),
    "batch_size": pools(["1", "24"], HOSTILE),
    "top": pools(["1", "5", "100"], HOSTILE),
    # above every command's largest: limits 64, tool-offset 1000, optimize-jacobian 10^4
    # (1001 was a valid optimize-jacobian run of minutes)
    "starts": pools(["1", "2"], [*HOSTILE, "10001"]),
    "maxiter": pools(["1", "5"], [*HOSTILE, "1e7"]),
    "seed": pools(["0", "1", "3", str(2**63 - 1)], [*HOSTILE, str(2**63)]),
    "k_min": pools(["0", "0.2", "0.5", "1.4"], ["2", "1e4", "-0.1", "nan", "x", ""]),
    "gamma": pools(["0", "0.5", "1"], ["1.5", "-1", "nan", ""]),
    "offsets": pools(["0", "0,0.5"], ["1e308", "100.5", ",", "", "-1", "nan", "0,,1", "x"]),
    "tool_offsets": pools(["0", "0.5"], ["1e308", ",", "", "-1", "nan", "0,,1"]),
    "jacobian": pools(["paper", "j.csv"], ["c.npy", "h.npy", "e.csv", "blob.json", *BAD_PATHS]),
    "file": pools(["paper", "j.csv"], ["c.npy", "h.npy", "e.csv", "blob.json", *BAD_PATHS]),
    "robot": pools(
        ["robot1", "pa10", "r1.urdf"], ["robot9", "blob.json", "j.csv", *DEGENERATE, *BAD_PATHS]
    ),
    "robots": pools(["robot1", "pa10", "r1.urdf"], ["robot9", "j.csv", *BAD_PATHS]),
    "orders": pools(["1234567", "orders.txt"], [",", "", "1234567,,7654321", "12345678", "1e5"]),
    "report": pools(["S.sqlite"], ["blob.json", "j.csv", "missing.sqlite", *BAD_PATHS]),
    "workspace": pools(["ws.json"], ["blob.json", "j.csv", "other.json", *BAD_PATHS]),
    "q": pools(
        ["design", "0,0,0,0,0,0,0", "-0.1,0.2,-0.3,0.4,-0.5,0.6,-0.7"],
        ["nan,0,0,0,0,0,0", "1e308,0,0,0,0,0,0", "1,2", ",", "0,0,0,,0,0,0,0"],
    ),
    "lock": pools(["1", "7"], ["0", "8", "2.5", "x", "1e99"]),
    "port": pools(["7000", "7e3"], ["0", "65536", "-1", "x"]),
    "host": pools(["127.0.0.1", "::1", "[::1]"], ["", "a b", "999.1.1.1", "/x"]),
    "tip": pools(["tool"], ["nope", ""]),
    "order": pools(["1234567", "7642315", "1,2,3,4,5,6,7"], ["1234566", "", "abc", "12345678"]),
    "name": pools(["r", "robot_x"], ["../x", "", "a b", "x" * 65]),
    "step": pools(["0.1", "0.05"], ["nan", "-1", "0", "1e308", "inf", "x"]),
    "scheduler": pools(
        [],
        [
            *("tcp://127.0.0.1:1", "not an address", "http://127.0.0.1:1"),
            *(f"tcp://127.0.0.1:{SILENT_PORT}", f"tcp://127.0.0.1:{HTTP_PORT}"),
        ],
    ),
    "measures": pools(["rmax", "full"], ["bogus"]),
    "joints": pools(["1", "1,7", "4"], ["0", "8", "1,,2", "", "x", "1,1"]),
    "angles": pools(["1", "2"], HOSTILE),
    "failure_angles": pools(["0", "1"], [*HOSTILE[:1], *HOSTILE[2:], "1e4"]),
    "angle": pools(["0", "45", "-30"], ["nan", "1e308", "x", "", "405"]),
    "length": pools(["1", "0.5"], ["0", "-1", "nan", "inf", "1e308", "x"]),
    "out": pools(["-", *OUTPUTS, *IN_STORES], [*BAD_PATHS, *INPUTS]),
    "task": pools(["pose", "position"], ["bogus"]),
    # Outputs: files a command writes, folders it writes into (the store of analyze
    # is a folder, that of a sweep a file); inputs are hostile outputs.
    "json": pools(["-", *OUTPUTS, *IN_STORES, "plots"], [*BAD_PATHS, *INPUTS]),
    "csv": pools(["-", *OUTPUTS], [*BAD_PATHS, *INPUTS]),
    "dh_csv": pools(["-", *OUTPUTS], [*BAD_PATHS, *INPUTS]),
    "urdf": pools(OUTPUTS, [*BAD_PATHS, *INPUTS, "bad name.urdf", "-"]),
    "html": pools(OUTPUTS, [*BAD_PATHS, *INPUTS, "-"]),
    "screenshot": pools([], [*BAD_PATHS, "-"]),  # a valid one would start Chromium
    "plot": pools(["plots", ".", "adir", "sub/plots"], [*BAD_PATHS[1:], "r1.urdf", "fst/pre"]),
    "store": pools(["st", "adir", "S.sqlite", "sub/st", "fst", "ast"], [*BAD_PATHS[1:], "r1.urdf"]),
}

#: A sweep's own values: only the prepared store and its order, so that no Dask
#: cluster starts; the slow test adds a fresh store and another order.
SWEEP: dict[str, tuple[list[str], list[str]]] = {
    "store": pools(["S.sqlite"], [*BAD_PATHS, "r1.urdf", "j.csv", "blob.json", "adir"]),
}
SWEEP_SLOW: dict[str, tuple[list[str], list[str]]] = {
    "store": pools(["S.sqlite", "fresh.sqlite", "sub/s.sqlite"], SWEEP["store"][1]),
    "orders": pools(["1234567", "orders.txt", "7654321"], POOLS["orders"][1]),
}

#: Chance that an option's value is drawn from its hostile values.
HOSTILE_SHARE = 0.1

#: Options drawn in every example, because their defaults are long runs.
ALWAYS: dict[str, set[str]] = {
    "analyze": {"samples", "reach_samples"},
    "compare": {
        *("samples", "reach_samples", "joint_samples"),
        *("tool_offset_samples", "tool_offsets", "failure_angles"),
    },
    "sweep": {"store", "orders", "reach_samples"},
    "tool-offset": {"samples", "offsets", "maxiter", "starts"},
    "view": {"no_serve"},
    "self-motion": set(),
    "failure": {"samples", "reach_samples", "joints", "angles"},
    "limits": {"samples", "reach_samples", "starts", "angles"},
    "optimize-jacobian": {"starts"},
}

#: Commands never drawn: ``compile`` has no option to vary and runs every tiny run
#: (about 9 s on a warm cache), so each draw was the same 9 s; its own tests are in
#: ``test_compile_command.py``.
SKIPPED = {"compile"}

#: Options never drawn: help, and what would open a browser.
NEVER = {"help", "version", "open"}

#: The sweep store each example starts with: order 1234567 at these options.
SWEEP_ARGV = ["sweep", "--orders", "1234567", "--reach-samples", "10"]


def sub_parsers() -> dict[str, argparse.ArgumentParser]:
    parser = get_argument_parser()
    (sub,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


PARSERS = sub_parsers()


def pool(
    action: argparse.Action, special: dict[str, tuple[list[str], list[str]]] | None = None
) -> tuple[list[str], list[str]]:
    """Values for an option: its pools, else its choices and a bad one, else generic ones."""
    if special and action.dest in special:
        return special[action.dest]
    if action.dest in POOLS:
        return POOLS[action.dest]
    if action.choices:
        return [*map(str, action.choices)], ["bogus"]
    return ["1"], [*HOSTILE, *BAD_PATHS]  # an option added later: a small value or hostile ones


def value(
    draw: st.DrawFn,
    action: argparse.Action,
    special: dict[str, tuple[list[str], list[str]]] | None = None,
) -> str:
    valid, hostile = pool(action, special)
    if hostile and (not valid or draw(st.floats(0, 1)) < HOSTILE_SHARE):
        return draw(st.sampled_from(hostile))
    return draw(st.sampled_from(valid))


@st.composite
def command_lines(draw: st.DrawFn, slow: bool = False) -> list[str]:
    """A command and options of its parser, values from :data:`POOLS`."""
    command = draw(st.sampled_from(sorted(set(COMMANDS) - SKIPPED)))
    parser = PARSERS[command]
    special = (SWEEP_SLOW if slow else SWEEP) if command == "sweep" else None
    argv = [command]
    options: list[str] = []
    for action in parser._actions:
        if action.dest in NEVER or isinstance(action, argparse._HelpAction):
            continue
        if not action.option_strings:  # a positional: always given
            count = draw(st.integers(1, 2)) if action.nargs == "+" else 1
            argv += [value(draw, action, special) for _ in range(count)]
            continue
        flag = action.option_strings[-1]
        if not draw(st.booleans()) and action.dest not in ALWAYS.get(command, set()):
            continue
        if isinstance(action, argparse._StoreTrueAction):
            options.append(flag)
            continue
        repeats = draw(st.integers(1, 2)) if isinstance(action, argparse._AppendAction) else 1
        for _ in range(repeats):
            options.append(f"{flag}={value(draw, action, special)}")
    return argv + options


# --- the folder of each example -------------------------------------------------------


@pytest.fixture(scope="module")
def prepared(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The inputs every example starts with (copied into its own folder)."""
    from ftrobot.commands.sweep import _params
    from ftrobot.sweep.run import evaluate_design
    from ftrobot.sweep.store import SweepStore

    folder = tmp_path_factory.mktemp("prepared")
    shutil.copy(REPO / "urdf" / "robot1.urdf", folder / "r1.urdf")
    np.savetxt(folder / "j.csv", PAPER_JACOBIAN, delimiter=",")
    np.save(folder / "c.npy", PAPER_JACOBIAN.astype(complex))
    np.save(folder / "h.npy", PAPER_JACOBIAN * 1e200)
    (folder / "e.csv").write_text("# no numbers\n")
    (folder / "blob.json").write_bytes(bytes(range(256)) * 8)
    (folder / "orders.txt").write_text("1234567\n")
    points = {"position": [[0.0, 0.0, 1.0]], "k": [0.3], "reachable_6d": [True]}
    (folder / "ws.json").write_text(_json({"robot": "robot1", "workspace_points": points}))
    (folder / "other.json").write_text(_json({"robot": "pa10", "workspace_points": points}))
    args = get_argument_parser().parse_args(SWEEP_ARGV)
    params = _params(args, PAPER_JACOBIAN)
    with SweepStore.open(folder / "S.sqlite", params.to_json()) as store:
        store.add(evaluate_design(PAPER_JACOBIAN, (1, 2, 3, 4, 5, 6, 7), params, folder))
    for leftover in folder.glob("design_*.urdf"):
        leftover.unlink()
    text = (folder / "r1.urdf").read_text()
    for name, pattern, repl in (
        ("inverted", r'lower="([^"]*)" upper="([^"]*)"', r'lower="\2" upper="\1"'),
        ("nan", r'<origin xyz="[^"]*"', '<origin xyz="nan 0 0"'),
        ("zero", r'<origin xyz="[^"]*"', '<origin xyz="0 0 0"'),
        ("equal", r'lower="[^"]*" upper="[^"]*"', 'lower="0.5" upper="0.5"'),
    ):
        (folder / f"{name}.urdf").write_text(re.sub(pattern, repl, text))
    (folder / "fst" / "pre").mkdir(parents=True)  # a failure store: its files are not outputs
    (folder / "fst" / "pre" / "manifest.json").write_text('{"format": 3, "params": {}}')
    (folder / "fst" / "method.json").write_text('{"method": "ik"}')
    (folder / "ast").mkdir()  # an analyze store
    (folder / "ast" / "manifest.json").write_text('{"format": 3, "params": {}}')
    (folder / "ast" / "chunk_0000000000.npz").write_bytes(b"x")
    return folder


def _json(data: Any) -> str:
    import json

    return json.dumps(data)


def populate(folder: Path, prepared: Path) -> None:
    for item in prepared.iterdir():
        if item.is_dir():
            shutil.copytree(item, folder / item.name)
        else:
            shutil.copy(item, folder / item.name)
    (folder / "adir").mkdir()
    (folder / "sub").mkdir()
    os.mkfifo(folder / "fifo")
    os.symlink("r1.urdf", folder / "link")


def snapshot(folder: Path) -> dict[str, tuple[str, str]]:
    """Relative path -> (kind, SHA-256 or link target) of everything under ``folder``."""
    out: dict[str, tuple[str, str]] = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            p = Path(root) / name
            key = str(p.relative_to(folder))
            mode = os.lstat(p).st_mode
            if stat.S_ISLNK(mode):
                out[key] = ("link", os.readlink(p))
            elif stat.S_ISDIR(mode):
                out[key] = ("dir", "")
            elif stat.S_ISREG(mode):
                out[key] = ("file", hashlib.sha256(p.read_bytes()).hexdigest())
            else:
                out[key] = ("other", str(stat.S_IFMT(mode)))
    return out


def repo_files() -> dict[str, tuple[int, int]]:
    """Tracked files of the repository -> (mtime [ns], size) (bundled URDFs among them)."""
    names = subprocess.run(
        ["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True
    ).stdout.split(b"\0")
    out = {}
    for name in filter(None, names):
        p = REPO / name.decode()
        if p.exists():
            st_ = p.stat()
            out[str(p)] = (st_.st_mtime_ns, st_.st_size)
    return out


@contextlib.contextmanager
def in_folder(folder: Path) -> Iterator[None]:
    old = os.getcwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(old)


def value_of(argv: list[str], dest: str) -> list[str]:
    """Every value given for the option ``dest`` (``--dest=value`` forms)."""
    flag = "--" + dest.replace("_", "-") + "="
    return [a[len(flag) :] for a in argv if a.startswith(flag)]


#: Options whose values a command writes (files, or folders it writes into).
OUTPUT_OPTIONS = ("json", "csv", "dh_csv", "urdf", "html", "screenshot", "out")


def may_change(argv: list[str], folder: Path) -> tuple[set[str], list[Path]]:
    """Files a successful run may write: its outputs; folders whose contents it may write."""
    files = set()
    for dest in OUTPUT_OPTIONS:
        for value in value_of(argv, dest):
            if value not in ("", "-"):
                files.add(os.path.realpath(folder / value))
    folders = [folder / "results"]
    for value in value_of(argv, "plot") + value_of(argv, "store"):
        if value:
            folders.append(folder / value)
    if argv[0] == "sweep":
        for value in value_of(argv, "store") or ["results/sweep.sqlite"]:
            for suffix in ("", "-wal", "-shm", "-journal"):
                files.add(os.path.realpath(folder / f"{value}{suffix}"))
    return files, [Path(os.path.realpath(f)) for f in folders]


def inside(path: Path, folders: list[Path]) -> bool:
    real = Path(os.path.realpath(path))
    return any(real == f or f in real.parents for f in folders)


def shown_by_python(w: warnings.WarningMessage) -> bool:
    """Whether Python's default filters print this warning (not deprecations or resources)."""
    hidden = (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning)
    return not issubclass(w.category, hidden)


def check_run(argv: list[str], base: Path, prepared: Path) -> None:
    """Run ``argv`` in a fresh folder under ``base`` and check every promise of the module."""
    import numba

    folder = Path(tempfile.mkdtemp(prefix="ex", dir=base))
    populate(folder, prepared)
    outside = base / "outside"
    before, before_outside, before_base = snapshot(folder), snapshot(outside), set(os.listdir(base))
    devnull = os.stat("/dev/null")
    threads = numba.get_num_threads()
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught, in_folder(folder):
        warnings.simplefilter("always")
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            status = main(argv)
    numba.set_num_threads(threads)
    text = err.getvalue()
    where = f"argv {argv!r}, status {status}, stderr {text[-2000:]!r}"
    assert status in (0, 2), where
    if status == 0:
        check_outputs_of_a_run(argv, folder, out.getvalue(), where)
    assert "Traceback" not in text and "Exception ignored" not in text, where
    shown = [f"{w.category.__name__}: {w.message}" for w in caught if shown_by_python(w)]
    assert not shown, (shown, where)
    after = snapshot(folder)
    if status == 2:
        assert len(text.strip().split("\n")) == 1, where
        assert after == before, where  # refused before any work: nothing written or changed
    else:
        files, folders = may_change(argv, folder)
        for key, value in before.items():
            path = folder / key
            if value[0] == "file" and (os.path.realpath(path) in files or inside(path, folders)):
                continue
            assert after.get(key) == value, (key, where)
    assert snapshot(outside) == before_outside, where
    assert set(os.listdir(base)) == before_base, where
    now = os.stat("/dev/null")
    assert stat.S_ISCHR(now.st_mode) and now.st_ino == devnull.st_ino, where
    shutil.rmtree(folder)


def check_outputs_of_a_run(argv: list[str], folder: Path, stdout: str, where: str) -> None:
    """A run that succeeded kept its promises on outputs.

    No output lies inside the store the run used (it could replace a
    manifest or a chunk); with ``--json -`` standard output is JSON alone,
    with a CSV at ``-`` it holds no line of the table.
    """
    outputs = [v for dest in OUTPUT_OPTIONS for v in value_of(argv, dest) if v not in ("", "-")]
    for store in value_of(argv, "store"):
        if argv[0] in ("analyze", "failure") and store:
            for out in outputs:
                assert not inside(folder / out, [Path(os.path.realpath(folder / store))]), where
    if value_of(argv, "json") == ["-"]:
        json.loads(stdout)  # nothing but the JSON
    elif any(value_of(argv, dest) == ["-"] for dest in ("csv", "dh_csv", "out")):
        assert stdout and all("," in line for line in stdout.strip().splitlines()), where


@contextlib.contextmanager
def not_dask_servers() -> Iterator[None]:
    """A port that accepts and never answers, and an HTTP server (neither is a scheduler)."""
    silent = socket.socket()
    silent.bind(("127.0.0.1", SILENT_PORT))
    silent.listen(64)  # connections wait in the backlog, never answered
    try:
        with http_port(HTTP_PORT):
            yield
    finally:
        silent.close()


@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """The folder of the examples' folders, with a sentinel folder beside them."""
    folder = tmp_path_factory.mktemp("cli")
    (folder / "outside").mkdir()
    (folder / "outside" / "sentinel.json").write_text("{}")
    before = repo_files()
    with not_dask_servers():
        yield folder
    assert repo_files() == before  # no tracked file of the repository was touched


PROPERTIES = settings(
    deadline=None,
    database=None,  # the examples change the working folder; no .hypothesis in theirs
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


@settings(PROPERTIES, max_examples=200)
@given(argv=command_lines())
def test_any_command_line_exits_0_or_2_and_loses_nothing(
    argv: list[str], base: Path, prepared: Path
) -> None:
    check_run(argv, base, prepared)


@pytest.mark.slow
# 300, not 600: a compare draw with --failure-angles 1 is ~25 s of reach ascents, and no
# example database is kept, so every run of the suite draws 300 new command lines anyway
@settings(PROPERTIES, max_examples=300)
@given(argv=command_lines(slow=True))
def test_many_command_lines(argv: list[str], base: Path, prepared: Path) -> None:
    check_run(argv, base, prepared)


def test_every_option_of_every_command_has_values_to_draw() -> None:
    """The strategies follow the parsers: an option added later is drawn too."""
    for command, parser in PARSERS.items():
        for action in parser._actions:
            if action.dest in NEVER or isinstance(action, argparse._HelpAction):
                continue
            valid, hostile = pool(action)
            assert valid or hostile, (command, action.dest)
        assert set(ALWAYS.get(command, set())) <= {a.dest for a in parser._actions}


@pytest.mark.parametrize(
    "argv",
    [
        ["sweep", "--store=S.sqlite", "--orders=1234567", "--reach-samples=10", "--csv=S.sqlite"],
        ["sweep", "--store=S.sqlite", "--orders=1234567", "--reach-samples=10", "--json=out.json"],
        ["sweep", "--report=S.sqlite", "--json=-", "--csv=out.csv", "--plot=plots"],
        ["analyze", "robot1", "--samples=2", "--reach-samples=10", "--store=st", "--json=st"],
        ["analyze", "r1.urdf", "--samples=2", "--reach-samples=10", "--plot=.", "--json=-"],
        [
            *("compare", "robot1", "pa10", "--samples=2", "--reach-samples=10"),
            *("--joint-samples=5", "--tool-offset-samples=2", "--tool-offsets=0", "--json=o.json"),
            "--failure-angles=1",
        ],
        ["design", "--jacobian=j.csv", "--urdf=link", "--dh-csv=out2.csv"],
        ["view", "link", "--no-serve", "--html=out.json", "--workspace=ws.json"],
        ["tool-offset", "--samples=2", "--offsets=0", "--maxiter=1", "--starts=1", "--plot=."],
        # the classes of issue 32: each was accepted (or lost data) before its fix
        ["failure", "robot1", "--samples=2", "--store=fst", "--json=fst/pre/manifest.json"],
        ["analyze", "robot1", "--samples=2", "--reach-samples=10", "--store=fst"],
        ["failure", "robot1", "--samples=2", "--reach-samples=10", "--store=ast", "--angles=1"],
        ["failure", "robot1", "--samples=2", "--reach-samples=10", "--joints=1,,2"],
        ["analyze", "zero.urdf", "--samples=2", "--reach-samples=10"],
        ["analyze", "nan.urdf", "--samples=2", "--reach-samples=10", "--json=-"],
        ["design", "--jacobian=j.csv", "--json=-"],
        ["design", "--jacobian=j.csv", "--dh-csv=-"],
        ["analyze", "robot1", "--samples=2", "--reach-samples=10", "--json=plots", "--plot=plots"],
        ["analyze", "robot1", "--samples=2", f"--scheduler=tcp://127.0.0.1:{SILENT_PORT}"],
        ["failure", "robot1", "--samples=2", f"--scheduler=tcp://127.0.0.1:{HTTP_PORT}"],
    ],
)
def test_examples_the_strategies_can_draw(argv: list[str], base: Path, prepared: Path) -> None:
    """A few draws spelled out, run every time (hypothesis may not pick them)."""
    check_run(argv, base, prepared)
