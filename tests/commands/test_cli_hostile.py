"""The defect classes of issue 32, one test per class: each failed on the code before the fix.

Every refusal is one line on stderr, exit status 2, and nothing changed on
disk (the folder's tree is compared before and after); every accepted run
gives a correct result (JSON that parses, a store that is used).
"""

from __future__ import annotations

import contextlib
import json
import re
import socket
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from test_cli_inputs import TINY, tree

from ftrobot.cli import main
from ftrobot.exceptions import OutputPathError, SchedulerError, StoreError, URDFError
from ftrobot.files import atomic_write_json, json_text
from ftrobot.workspace.estimate import VolumeEstimate
from ftrobot.workspace.results import SampleResults
from ftrobot.workspace.run_store import RunStore

from conftest import REPO, http_port


@pytest.fixture
def here(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)
    return tmp_path


def one_line(argv: list[str], capfd: pytest.CaptureFixture[str], match: str) -> str:
    """``argv`` exits 2 with exactly one line on stderr (file descriptor 2 included)."""
    status = main(argv)
    err = capfd.readouterr().err
    lines = err.strip().splitlines()
    assert status == 2, err
    assert len(lines) == 1, lines
    assert match in lines[0], lines[0]
    return lines[0]


def refused_unchanged(
    argv: list[str], folder: Path, capfd: pytest.CaptureFixture[str], match: str
) -> str:
    before = tree(folder)
    line = one_line(argv, capfd, match)
    assert tree(folder) == before
    return line


# --- data loss: outputs inside a store, foreign stores, a store removed mid-run ------------


def _failure_store(folder: Path) -> Path:
    """A failure store's layout: its method file, ``pre/`` with a manifest, a lock folder."""
    (folder / "pre").mkdir(parents=True)
    (folder / "pre" / "manifest.json").write_text('{"format": 3, "params": {}}')
    (folder / "lock1_+0.000000000rad").mkdir()
    (folder / "method.json").write_text('{"method": "ik"}')
    return folder


@pytest.mark.parametrize(
    "argv,match",
    [
        (["failure", "robot1", "--store", "fst", "--json", "fst/pre/manifest.json"], "inside"),
        (["failure", "robot1", "--store", "fst", "--json", "fst/lock1_+0.000000000rad/c"], "in"),
        (["failure", "robot1", "--store", "fst", "--plot", "fst/pre"], "inside"),
        (["analyze", "robot1", "--store", "ast", "--json", "ast/deep/x.json"], "inside"),
        (["failure", "robot1", "--store", "ast"], "not of a failure store"),
        (["analyze", "robot1", "--store", "fst"], "not of an analyze run store"),
    ],
)
def test_outputs_inside_a_store_and_foreign_stores_are_refused(
    here: Path, capfd: pytest.CaptureFixture[str], argv: list[str], match: str
) -> None:
    _failure_store(here / "fst")
    (here / "ast" / "deep").mkdir(parents=True)
    (here / "ast" / "chunk_0000000000.npz").write_bytes(b"x")
    (here / "ast" / "manifest.json").write_text('{"format": 3, "params": {}}')
    refused_unchanged([*argv, *TINY], here, capfd, match)


def test_a_loop_cache_output_is_refused(here: Path, capfd: pytest.CaptureFixture[str]) -> None:
    (here / "cache").mkdir()
    argv = ["sweep", "--measures", "full", "--screen-samples", "100", "--orders", "1234567"]
    argv += ["--store", "s.sqlite", "--loop-cache", "cache", "--json", "cache/out.json"]
    refused_unchanged(argv, here, capfd, "inside the --loop-cache folder")


def test_a_store_folder_removed_mid_run_is_not_remade(tmp_path: Path) -> None:
    store = RunStore(tmp_path / "st", {"seed": 0})
    store.write_manifest({})
    (store.folder / "manifest.json").unlink()
    store.folder.rmdir()
    chunk = SampleResults.empty(2)
    with pytest.raises(StoreError, match=r"lost its manifest\.json"):
        store.save_chunk(0, chunk)
    assert not store.folder.exists()


def test_a_sweep_store_that_could_not_be_made_leaves_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from ftrobot.sweep import store as store_module

    path = tmp_path / "s.sqlite"
    monkeypatch.setattr(store_module, "_SCHEMA", "CREATE TABLE broken (")  # as a full disk fails
    with pytest.raises(StoreError, match="nothing was left behind"):
        store_module.SweepStore.open(path, {"x": 1})
    assert list(tmp_path.iterdir()) == []


def test_an_empty_sweep_store_file_is_made_a_store(tmp_path: Path) -> None:
    from ftrobot.sweep.store import SweepStore

    path = tmp_path / "s.sqlite"
    path.write_bytes(b"")  # what an older ftrobot left on a full disk
    with SweepStore.open(path, {"x": 1}) as store:
        assert store.meta["params"] == {"x": 1}
    with SweepStore.open(path, {"x": 1}) as store:  # and it is a store from then on
        assert store.designs() == []


# --- degenerate URDFs ------------------------------------------------------------------------


def _edited_urdf(folder: Path, name: str, pattern: str, repl: str) -> Path:
    text = (REPO / "urdf" / "robot1.urdf").read_text()
    edited, count = re.subn(pattern, repl, text, count=0 if name == "zero" else 1)
    assert count
    path = folder / f"{name}.urdf"
    path.write_text(edited)
    return path


@pytest.mark.parametrize(
    "name,pattern,repl,match",
    [
        ("inverted", r'lower="([^"]*)" upper="([^"]*)"', r'lower="\2" upper="\1"', "swap them"),
        ("nan_origin", r'<origin xyz="[^"]*"', '<origin xyz="nan 0 0"', "not 3 finite numbers"),
        ("nan_limit", r'lower="[^"]*"', 'lower="nan"', "not 1 finite numbers"),
        ("absurd", r'lower="[^"]*" upper="[^"]*"', 'lower="-1e300" upper="1e300"', "turns"),
        ("equal", r'lower="[^"]*" upper="[^"]*"', 'lower="0.5" upper="0.5"', "has no range"),
        ("zero", r'<origin xyz="[^"]*"', '<origin xyz="0 0 0"', "zero length"),
        ("zero_axis", r'<axis xyz="[^"]*"', '<axis xyz="0 0 0"', "zero vector"),
    ],
)
def test_degenerate_urdfs_are_one_line_before_pinocchio(
    here: Path, capfd: pytest.CaptureFixture[str], name: str, pattern: str, repl: str, match: str
) -> None:
    urdf = _edited_urdf(here, name, pattern, repl)
    for argv in (["analyze", str(urdf), *TINY, "--json", "o.json"], ["view", str(urdf)]):
        refused_unchanged([*argv, "--no-serve"] if argv[0] == "view" else argv, here, capfd, match)


def test_a_fixed_joint_may_have_a_zero_axis(tmp_path: Path) -> None:
    """The URDF spec ignores a fixed joint's axis; KUKA's iiwa files write ``0 0 0`` there."""
    from ftrobot.arm.model import load_arm

    text = (REPO / "urdf" / "robot1.urdf").read_text()
    fixed = '<child link="tool"/>'
    assert fixed in text
    path = tmp_path / "zero_fixed_axis.urdf"
    path.write_text(text.replace(fixed, fixed + '\n    <axis xyz="0 0 0"/>'))
    arm, reference = load_arm(path), load_arm(REPO / "urdf" / "robot1.urdf")
    q = reference.design_q
    assert np.allclose(arm.jacobian(q), reference.jacobian(q), atol=1e-15)


def test_json_refuses_non_finite_numbers(tmp_path: Path) -> None:
    for bad in (float("nan"), float("-inf"), np.float64("inf")):
        with pytest.raises(OutputPathError, match=r"r_max\.value is not a finite number"):
            json_text({"r_max": {"value": bad}})
        with pytest.raises(OutputPathError):
            atomic_write_json(tmp_path / "x.json", {"a": [1.0, bad]})
        assert not list(tmp_path.iterdir())
    assert json.loads(json_text({"a": None, "b": 1.5})) == {"a": None, "b": 1.5}


def test_intervals_are_clipped_to_the_sphere() -> None:
    scale = 100 * 1.1**3
    est = VolumeEstimate("V_r", count=70, samples=100, v_max=1.0, unit="m^3", percent_scale=scale)
    lo, hi = est.ci95_percent()
    assert est.percent < 100 and lo < est.percent <= hi <= 100.0  # was 105.0 before the clip
    whole = VolumeEstimate("V_r", 100, 100, v_max=1.0, unit="m^3", percent_scale=scale)
    assert whole.ci95_percent()[1] == pytest.approx(whole.percent)  # never below the estimate


def test_a_robot_name_from_a_file_stem_is_safe_in_file_names(tmp_path: Path) -> None:
    from ftrobot.arm.model import load_arm

    text = (REPO / "urdf" / "robot1.urdf").read_text()
    for stem, want in ((".hidden", "robot_.hidden"), ("a\nb c", "a_b_c"), ("-x", "robot_-x")):
        path = tmp_path / f"{stem}.urdf"
        path.write_text(text)
        assert load_arm(path).name == want
    with pytest.raises(Exception, match="letters, digits"):
        load_arm(tmp_path / "a\nb c.urdf", name="../x")


# --- a scheduler that is not Dask --------------------------------------------------------------


@contextlib.contextmanager
def silent_port() -> Iterator[int]:
    """A port that accepts connections and never answers."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    held: list[socket.socket] = []
    stop = threading.Event()

    def accept() -> None:
        server.settimeout(0.2)
        while not stop.is_set():
            with contextlib.suppress(OSError):
                held.append(server.accept()[0])

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        yield server.getsockname()[1]
    finally:
        stop.set()
        thread.join()
        for c in held:
            c.close()
        server.close()


@pytest.mark.parametrize("kind", ["silent", "http"])
def test_a_port_that_is_not_a_scheduler_is_named_within_seconds(
    here: Path, capfd: pytest.CaptureFixture[str], kind: str
) -> None:
    import time

    ports = silent_port() if kind == "silent" else http_port()
    match = "sent nothing" if kind == "silent" else "is an HTTP server"
    with ports as port:
        for command in (["analyze", "robot1"], ["failure", "robot1", "--angles", "1"]):
            began = time.monotonic()
            argv = [*command, *TINY, "--scheduler", f"tcp://127.0.0.1:{port}"]
            refused_unchanged(argv, here, capfd, match)
            assert time.monotonic() - began < 10


def test_a_scheduler_without_workers_says_so() -> None:
    from distributed import LocalCluster

    from ftrobot.sweep.cluster import sweep_client

    with LocalCluster(n_workers=0, host="127.0.0.1", dashboard_address="127.0.0.1:0") as cluster:
        address = cluster.scheduler_address
        with (
            pytest.raises(SchedulerError, match=r"has no workers.*dask worker"),
            sweep_client(address, worker_timeout=0.5),
        ):
            pass


# --- lists and numbers -------------------------------------------------------------------------


def test_negative_angles_after_a_space(here: Path, capfd: pytest.CaptureFixture[str]) -> None:
    q = "-0.1,0.2,-0.3,0.4,-0.5,0.6,-7e-1"
    assert main(["self-motion", "robot1", "--q", q, "--json", "-"]) == 0
    data = json.loads(capfd.readouterr().out)
    assert data["q"] == pytest.approx([float(x) for x in q.split(",")])


# --- '-' is standard output ----------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["design", "--json", "-"],
        ["fault-tolerance", "paper", "--json", "-"],
        ["analyze", "robot1", *TINY, "--store", "st", "--json", "-"],
        ["failure", "robot1", *TINY, "--angles", "1", "--task", "position", "--json", "-"],
        ["tool-offset", "--offsets", "0", "--samples", "20", "--starts", "1", "--json", "-"],
    ],
)
def test_json_to_stdout_is_all_that_goes_there(
    here: Path, capfd: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    assert main(argv) == 0
    captured = capfd.readouterr()
    json.loads(captured.out)  # nothing but the JSON
    assert captured.err.strip()  # the table went to stderr


def test_csv_to_stdout_and_refusals(here: Path, capfd: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "--dh-csv", "-"]) == 0
    rows = capfd.readouterr().out.strip().splitlines()
    assert len(rows) == 8 and rows[0].count(",") == 4  # a header and 7 joints, nothing else
    refused_unchanged(["design", "--json", "-", "--dh-csv", "-"], here, capfd, "are each '-'")
    refused_unchanged(["design", "--urdf", "-"], here, capfd, "cannot go to standard output")
    argv = ["optimize-jacobian", "--starts", "1", "--out", "-", "--json", "-"]
    refused_unchanged(argv, here, capfd, "are each '-'")


# --- checks before the work ----------------------------------------------------------------------


def test_a_file_and_a_folder_on_one_path(here: Path, capfd: pytest.CaptureFixture[str]) -> None:
    for argv in (
        ["analyze", "robot1", *TINY, "--json", "X", "--plot", "X"],
        ["failure", "robot1", *TINY, "--angles", "1", "--json", "X", "--plot", "X"],
    ):
        refused_unchanged(argv, here, capfd, "is also the --plot folder")
    assert not (here / "X").exists()


# --- messages that name the right fix ---------------------------------------------------------


def test_messages_name_the_right_fix(here: Path, capfd: pytest.CaptureFixture[str]) -> None:
    points = {
        "position": [[0.0, 0.0, 1.0]],
        "k": [0.3],
        "reachable_6d": [True],
        "survives_r": [[2]],
        "design_angle_joints": [2],
    }
    result = {"robot": "robot1", "workspace_points": points, "locks": [{"joint": 1}, {"joint": 2}]}
    (here / "f.json").write_text(json.dumps(result))
    argv = ["view", "robot1", "--workspace", "f.json", "--lock", "1", "--no-serve"]
    refused_unchanged(argv, here, capfd, "only at other angles (--angle)")
    np.savetxt(here / "j65.csv", np.eye(6, 5), delimiter=",")
    line = refused_unchanged(["fault-tolerance", "j65.csv"], here, capfd, "3 linear rows")
    assert "transpose" not in line
    np.savetxt(here / "j76.csv", np.ones((7, 6)), delimiter=",")
    refused_unchanged(["fault-tolerance", "j76.csv"], here, capfd, "its transpose")
    (here / "with space").mkdir()
    line = refused_unchanged(
        ["design", "--json", "with space/missing/o.json"], here, capfd, "mkdir -p 'with space"
    )


def test_urdf_errors_name_the_file_only_once(tmp_path: Path) -> None:
    from ftrobot.arm.model import load_arm

    path = _edited_urdf(tmp_path, "nan_origin", r'<origin xyz="[^"]*"', '<origin xyz="nan 0 0"')
    with pytest.raises(URDFError, match="of <visual> of <link name='base_link'>"):
        load_arm(path)


# --- documented limits are the enforced ones ----------------------------------------------------


def _limit(text: str) -> int:
    """``1000``, ``10^4`` or ``10^9`` (the last number of a limit cell) as an integer."""
    number = text.replace("`", "").split("=")[-1].strip()
    if "^" in number:
        base, power = number.split("^")
        return int(base) ** int(power)
    return int(number)


def test_documented_limits_are_the_enforced_ones() -> None:
    import argparse

    from ftrobot.cli import UsageError, get_argument_parser

    text = (REPO / "docs" / "reliability.md").read_text()
    rows = re.findall(r"^\| (`[^|]*`) \| (\d+) \.\. ([^|]*?) \|$", text, flags=re.M)
    assert len(rows) >= 6
    parser = get_argument_parser()
    (sub,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    checked = 0
    for names, low, high in rows:
        for spelled in re.findall(r"`([^`]+)`", names):
            command, _, flag = spelled.rpartition(" ")
            commands = [command] if command else list(sub.choices)
            for name in commands:
                actions = {o: a for a in sub.choices[name]._actions for o in a.option_strings}
                if flag not in actions:
                    assert command == "", f"{spelled}: no such option"
                    continue
                convert = actions[flag].type
                assert callable(convert), spelled
                lo, hi = int(low), _limit(high)
                assert convert(str(lo)) == lo and convert(str(hi)) == hi, (name, flag)
                for outside in (lo - 1, hi + 1):
                    with pytest.raises((argparse.ArgumentTypeError, UsageError, ValueError)):
                        convert(str(outside))
                checked += 1
    assert checked >= 15


def test_the_method_file_has_one_name() -> None:
    from ftrobot.commands import failure as command
    from ftrobot.failure import grid as failure

    assert command.METHOD_FILE == failure.METHOD_FILE


def test_a_busy_dashboard_port_is_not_four_lines_of_warning() -> None:
    import warnings

    from ftrobot.sweep.cluster import sweep_client

    held = socket.socket()
    with contextlib.suppress(OSError):  # already taken: the case itself
        held.bind(("127.0.0.1", 8787))
        held.listen(1)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with sweep_client(workers=1, quiet=True):
                pass
    finally:
        held.close()
    assert not [w for w in caught if "already in use" in str(w.message)]
