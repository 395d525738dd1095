"""Every bad input of issue 15, one by one: one line on stderr, exit status 2, nothing lost.

Each test runs the CLI in process (``main(argv)``) in its own folder and
checks, besides the status and the line, that nothing was written or changed
(a refusal comes before any work).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ftrobot import PAPER_JACOBIAN
from ftrobot.cli import main
from ftrobot.sweep.store import SweepStore

from conftest import REPO

#: Tiny analyses: a couple of samples, a few joint vectors for R_max.
TINY = ["--samples", "2", "--reach-samples", "10", "--no-progress"]


def tree(folder: Path) -> dict[str, str]:
    """Relative path -> SHA-256 of every file under ``folder`` (folders as ``<dir>``)."""
    out = {}
    for p in sorted(folder.rglob("*")):
        key = str(p.relative_to(folder))
        if p.is_dir():
            out[key] = "<dir>"
        elif p.is_file():
            out[key] = hashlib.sha256(p.read_bytes()).hexdigest()
        else:
            out[key] = "<other>"
    return out


def refused(argv: list[str], capsys: pytest.CaptureFixture[str], match: str) -> str:
    """Run ``argv``: exit status 2, one line on stderr containing ``match``, no warning."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        status = main(argv)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert status == 2, captured.err
    assert len(lines) == 1, lines
    assert match in lines[0], lines[0]
    assert "Traceback" not in captured.err
    shown = [w for w in caught if not issubclass(w.category, DeprecationWarning)]
    assert not shown, [str(w.message) for w in shown]
    return lines[0]


@pytest.fixture
def work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """An empty working folder with a few inputs: a URDF, a Jacobian, a directory, a FIFO."""
    monkeypatch.chdir(tmp_path)
    shutil.copy(REPO / "urdf" / "robot1.urdf", tmp_path / "r1.urdf")
    np.savetxt(tmp_path / "j.csv", PAPER_JACOBIAN, delimiter=",")
    (tmp_path / "adir").mkdir()
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "blob.json").write_bytes(bytes(range(256)) * 8)
    yield tmp_path


# --- numbers: integers only where integers are meant, upper bounds, seeds -----------------


@pytest.mark.parametrize(
    "argv,match",
    [
        (["analyze", "robot1", "--seed", "-1"], "--seed: must be an integer in 0..9223"),
        (["compare", "robot1", "--seed", "-1"], "--seed: must be an integer in 0..9223"),
        (["tool-offset", "--seed", "-1"], "--seed: must be an integer in 0..9223"),
        (["sweep", "--orders", "1234567", "--seed", "-1"], "--seed: must be an integer"),
        (["analyze", "robot1", "--seed", "9223372036854775808"], "in 0..9223372036854775807"),
        (["analyze", "robot1", "--samples", "1e99"], "in 1..1000000000; got '1e99'"),
        (["analyze", "robot1", "--samples", "2.5e0"], "positive integer"),
        (["analyze", "robot1", "--samples", "2.5"], "positive integer"),
        (["analyze", "robot1", "--reach-samples", "nan"], "positive integer"),
        (["compare", "robot1", "--joint-samples", "0"], "positive integer"),
        (["compare", "robot1", "--failure-angles", "-1"], "--failure-angles: must be an integer"),
        (["compare", "robot1", "--failure-angles", "1e4"], "in 0..360"),
        (
            ["analyze", "robot1", "--restarts", "1e4"],
            "--restarts: must be an integer in 0..1000",
        ),
        (["analyze", "robot1", "--chunk", "1e12"], "--chunk: must be a positive integer in"),
        (["analyze", "robot1", "--workers", "0"], "--workers: must be a positive integer"),
        (["sweep", "--workers", "1e6"], "--workers: must be a positive integer in 1..1024"),
        (["sweep", "--batch-size", "-3"], "--batch-size: must be a positive integer"),
        (["sweep", "--top", "1.5"], "--top: must be a positive integer"),
        (["tool-offset", "--maxiter", "1e99"], "--maxiter: must be a positive integer"),
        (["tool-offset", "--starts", "inf"], "--starts: must be a positive integer"),
        (["analyze", "robot1", "--gamma", "1.5"], "--gamma: must be a finite number in 0..1"),
        (["analyze", "robot1", "--k-min", "nan"], "--k-min: must be a K threshold"),
        (["analyze", "robot1", "--k-min", "1e4"], "K threshold in 0..1000"),
        (["view", "robot1", "--port", "65536"], "--port: must be an integer in 1..65535"),
        (["view", "robot1", "--lock", "2.5"], "--lock: must be an integer"),
        (["design", "--name", "../x"], "--name: must be 1..64 letters"),
        (["optimize-jacobian", "--length", "1e308"], "--length: must be a finite number in 0..100"),
        (["failure", "robot1", "--samples", "2.5"], "--samples: must be a positive integer"),
    ],
)
def test_bad_numbers_are_usage_errors(
    argv: list[str], match: str, work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = tree(work)
    line = refused(argv, capsys, match)
    assert line.startswith(f"ftrobot {argv[0]}: argument") and line.endswith("--help)")
    assert tree(work) == before


@pytest.mark.parametrize(
    "argv,match",
    [
        (
            ["tool-offset", "--offsets", "1e308"],
            "item '1e308' of the comma-separated list must be >= 0 and <= 100",
        ),
        (
            ["tool-offset", "--offsets", "0,-0.5"],
            "item '-0.5' of the comma-separated list must be >= 0 and <= 100",
        ),
        (["tool-offset", "--offsets", ","], "none of them empty"),
        (["compare", "pa10", "--tool-offsets", "0,,1"], "none of them empty"),
        (["compare", "pa10", "--tool-offsets", "nan"], "(a length in metres); got 'nan'"),
    ],
)
def test_tool_offsets_are_bounded_lengths(
    argv: list[str], match: str, work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    refused(argv, capsys, match)


@pytest.mark.parametrize(
    "argv,match",
    [
        (["analyze", "robot1", "--k-min", "2"], "in 0..1.41421 (no arm of 7 revolute joints"),
        (["analyze", "robot1", "--k-min", "0.2", "--k-min", "1.5"], "sqrt((n-1)/3)"),
        (["analyze", "robot1", "--task", "position", "--k-min", "20"], "k_ceiling of robot1"),
        (["compare", "robot1", "pa10", "--k-min", "3"], "no arm of 7 revolute joints"),
        (["sweep", "--orders", "1234567", "--k-min", "2"], "K threshold in 0..1.41421"),
    ],
)
def test_k_min_above_what_the_arm_can_reach(
    argv: list[str], match: str, work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Refused once the arm is loaded, with the bound and which bound it is."""
    before = tree(work)
    line = refused([*argv, *TINY[:4]], capsys, match)
    assert line.startswith("ftrobot: error: --k-min must be a K threshold in 0..")
    assert tree(work) == before  # no store, no results folder: refused before the work


# --- input files ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv,match",
    [
        (["analyze", "adir"], "ROBOT is a directory, not a URDF file"),
        (["analyze", "fifo"], "ROBOT is not a regular file"),
        (["analyze", "missing.urdf"], "does not exist"),
        (["compare", "robot1", "adir"], "ROBOT is a directory, not a URDF file"),
        (["view", "adir", "--no-serve"], "ROBOT is a directory, not a URDF file"),
        (["design", "--jacobian", "adir"], "--jacobian is a directory, not a Jacobian file"),
        (["design", "--jacobian", "fifo"], "--jacobian is not a regular file"),
        (["fault-tolerance", "adir"], "FILE is a directory, not a Jacobian file"),
        (["sweep", "--jacobian", "adir"], "--jacobian is a directory"),
        (["sweep", "--orders", ","], "--orders must be a comma-separated list of column orders"),
        (["sweep", "--orders", ""], "none of them empty"),
        (["sweep", "--orders", "1234567,,7654321"], "none of them empty"),
        (["sweep", "--orders", "adir"], "--orders is a directory, not a file of column orders"),
        (["sweep", "--orders", "fifo"], "--orders is not a regular file"),
        (["sweep", "--report", "adir"], "sweep store adir is a directory"),
        (["sweep", "--report", "fifo"], "sweep store fifo is not a regular file"),
        (["view", "robot1", "--workspace", "blob.json", "--no-serve"], "not a JSON text file"),
        (["view", "robot1", "--workspace", "fifo", "--no-serve"], "--workspace is not a regular"),
        (["view", "robot1", "--workspace", "adir", "--no-serve"], "--workspace is a directory"),
        (["view", "robot1", "--q", "1e308,0,0,0,0,0,0", "--no-serve"], "each finite and within"),
        (["view", "robot1", "--q", "nan,0,0,0,0,0,0", "--no-serve"], "comma-separated angles"),
        (["view", "robot1", "--q", "0,0,,0,0,0,0,0", "--no-serve"], "none of them empty"),
        (["failure", "robot1", "--joints", "1,,2"], "none of them empty"),
        (["failure", "robot1", "--joints", "1,2,1"], "lists joint 1 twice"),
        (["failure", "robot1", "--angle", "10", "--angle", "10.0000000001"], "same lock"),
        (["failure", "robot1", "--angle", "10", "--angle", "370"], "a turn apart"),
        (["sweep", "--orders", "1234567,,7654321"], "none of them empty"),
    ],
)
def test_bad_input_files_are_one_line(
    argv: list[str], match: str, work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = tree(work)
    refused(argv, capsys, match)
    assert tree(work) == before


@pytest.mark.parametrize(
    "name,make,match",
    [
        ("c.npy", lambda p: np.save(p, PAPER_JACOBIAN.astype(complex)), "complex entries"),
        ("h.npy", lambda p: np.save(p, PAPER_JACOBIAN * 1e200), "beyond 1e+06 in magnitude"),
        ("e.csv", lambda p: p.write_text("# no numbers\n"), "holds no numbers"),
        ("e.npy", lambda p: np.save(p, np.zeros((0, 7))), "non-empty m x n matrix"),
        ("o.npy", lambda p: np.save(p, np.array([{}]), allow_pickle=True), "cannot read"),
        ("b.csv", lambda p: p.write_bytes(b"\xff\xfe\x00" * 50), "cannot read Jacobian"),
    ],
)
@pytest.mark.parametrize("command", ["design", "fault-tolerance", "sweep"])
def test_jacobian_files_numpy_would_warn_about(
    name: str, make: Any, match: str, command: str, work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """No numpy warning before the line (``refused`` records them): refused with the reason."""
    make(work / name)
    argv = {
        "design": ["design", "--jacobian", name],
        "fault-tolerance": ["fault-tolerance", name],
        "sweep": ["sweep", "--jacobian", name, "--orders", "1234567"],
    }[command]
    before = tree(work)
    refused(argv, capsys, match)
    assert tree(work) == before


# --- outputs ----------------------------------------------------------------------------

#: Every output option of every command that writes, with the rest of a quick argv.
OUTPUTS = [
    (["analyze", "robot1", *TINY], "--json", "file"),
    (["analyze", "robot1", *TINY], "--plot", "folder"),
    (["analyze", "robot1", *TINY], "--store", "folder"),
    (["compare", "robot1", *TINY], "--json", "file"),
    (["compare", "robot1", *TINY], "--plot", "folder"),
    (["sweep", "--orders", "1234567", "--no-progress"], "--json", "file"),
    (["sweep", "--orders", "1234567", "--no-progress"], "--csv", "file"),
    (["sweep", "--orders", "1234567", "--no-progress"], "--plot", "folder"),
    (["sweep", "--orders", "1234567", "--no-progress"], "--store", "file"),
    (["design"], "--urdf", "file"),
    (["design"], "--json", "file"),
    (["design"], "--dh-csv", "file"),
    (["fault-tolerance", "paper"], "--json", "file"),
    (["tool-offset", "--samples", "2", "--offsets", "0"], "--json", "file"),
    (["tool-offset", "--samples", "2", "--offsets", "0"], "--csv", "file"),
    (["tool-offset", "--samples", "2", "--offsets", "0"], "--plot", "folder"),
    (["view", "robot1", "--no-serve"], "--html", "file"),
    (["view", "robot1", "--no-serve"], "--screenshot", "file"),
]


@pytest.mark.parametrize("argv,option,kind", OUTPUTS, ids=lambda x: str(x))
@pytest.mark.parametrize("bad", ["directory", "missing folder", "unwritable", "device"])
def test_bad_output_paths_are_refused_before_any_work(
    argv: list[str],
    option: str,
    kind: str,
    bad: str,
    work: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A directory for a file (or a file for a folder), a missing parent, no write permission."""
    if bad == "directory":
        path, match = ("adir", "is a directory") if kind == "file" else ("r1.urdf", "a file")
    elif bad == "missing folder":
        path, match = "no/such/out", "folder no/such does not exist; create it first"
    elif bad == "device":
        path, match = "/dev/null", "is a character device"
    else:
        path, match = "out", "is not writable (permission denied)"
        real = os.access
        monkeypatch.setattr(os, "access", lambda p, m, **k: not m & os.W_OK and real(p, m, **k))
    if bad == "device" and kind == "folder":
        match = "a character device, not a folder"
    if argv[0] == "sweep" and option == "--store" and bad == "directory":
        match = "is a directory"
    before = tree(work)
    refused([*argv, option, path], capsys, match)
    assert tree(work) == before  # nothing computed, no store, no results folder


def test_sweep_outputs_never_replace_the_store(
    work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--csv`` or ``--json`` onto the store (or its WAL) is refused; the store keeps its bytes."""
    from ftrobot.cli import get_argument_parser
    from ftrobot.commands.sweep import _params

    args = get_argument_parser().parse_args(["sweep", "--orders", "1234567"])
    SweepStore.open(work / "S.sqlite", _params(args, PAPER_JACOBIAN).to_json()).close()
    before = tree(work)
    base = ["sweep", "--orders", "1234567", "--store", "S.sqlite", "--no-progress"]
    for option in ("--csv", "--json"):
        refused([*base, option, "S.sqlite"], capsys, f"{option} S.sqlite is the --store")
        refused([*base, option, "./S.sqlite"], capsys, "is the --store")
    refused([*base, "--csv", "S.sqlite-wal"], capsys, "is the --store (its -wal file)")
    refused(["sweep", "--report", "S.sqlite", "--csv", "S.sqlite"], capsys, "is the --report")
    refused([*base, "--json", "x.json", "--csv", "x.json"], capsys, "is also the --json")
    assert tree(work) == before


def test_a_mismatched_sweep_store_is_refused_naming_the_difference(
    work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from ftrobot.cli import get_argument_parser
    from ftrobot.commands.sweep import _params

    args = get_argument_parser().parse_args(["sweep", "--orders", "1234567"])
    SweepStore.open(work / "S.sqlite", _params(args, PAPER_JACOBIAN).to_json()).close()
    before = tree(work)
    argv = ["sweep", "--orders", "1234567", "--store", "S.sqlite", "--reach-samples", "30"]
    line = refused(argv, capsys, "reach_samples: store 20000, now 30")
    assert len(line) < 300
    assert tree(work) == before


def test_outputs_never_replace_an_input(work: Path, capsys: pytest.CaptureFixture[str]) -> None:
    os.symlink("r1.urdf", work / "link.html")
    (work / "store").mkdir()
    before = tree(work)
    refused(
        ["analyze", "r1.urdf", *TINY, "--json", "r1.urdf"], capsys, "--json r1.urdf is the ROBOT"
    )
    refused(["design", "--jacobian", "j.csv", "--dh-csv", "j.csv"], capsys, "is the --jacobian")
    refused(["fault-tolerance", "j.csv", "--json", "j.csv"], capsys, "--json j.csv is the FILE")
    refused(["view", "r1.urdf", "--html", "r1.urdf"], capsys, "--html r1.urdf is the ROBOT")
    refused(["view", "r1.urdf", "--html", "link.html"], capsys, "--html link.html is the ROBOT")
    refused(
        ["analyze", "robot1", *TINY, "--store", "store", "--json", "store/manifest.json"],
        capsys,
        "inside the --store folder",
    )
    assert tree(work) == before


def test_the_commands_own_results_folder_is_made(work: Path) -> None:
    """Without ``--store`` the chunks go to results/runs/<robot>-<hash>, parents made."""
    assert main(["analyze", "robot1", *TINY]) == 0
    (folder,) = (work / "results" / "runs").iterdir()
    assert folder.name.startswith("robot1-") and (folder / "manifest.json").is_file()


# --- run stores: the manifest, what is read back ----------------------------------------


def analyze_store(store: str, *extra: str) -> int:
    return main(["analyze", "robot1", *TINY, "--store", store, *extra])


def test_manifest_records_the_seed_and_the_urdf(
    work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["analyze", "r1.urdf", *TINY, "--store", "s", "--seed", "5"]) == 0
    manifest = json.loads((work / "s" / "manifest.json").read_text())
    assert manifest["params"]["seed"] == 5
    assert (
        manifest["params"]["urdf_sha256"]
        == hashlib.sha256((work / "r1.urdf").read_bytes()).hexdigest()
    )
    capsys.readouterr()
    before = tree(work / "s")
    refused(
        ["analyze", "r1.urdf", *TINY, "--store", "s", "--resume"], capsys, "seed: store 5, now 0"
    )
    # The same file name with other contents (one joint limit changed) is another arm.
    text = (work / "r1.urdf").read_text()
    (work / "r1.urdf").write_text(text.replace('upper="3.14159', 'upper="3.1', 1))
    line = refused(
        ["analyze", "r1.urdf", *TINY, "--store", "s", "--seed", "5", "--resume"],
        capsys,
        "urdf_sha256: store",
    )
    assert "design_q" not in line or "urdf_sha256" in line
    assert tree(work / "s") == before


def test_chunks_without_a_manifest_are_not_resumed(
    work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The chunks of seed 0, the manifest lost: a resume with seed 5 must not report them."""
    assert analyze_store("s") == 0
    (work / "s" / "manifest.json").unlink()
    capsys.readouterr()
    before = tree(work)
    for extra in (["--seed", "5", "--resume"], ["--resume"], []):
        refused(
            ["analyze", "robot1", *TINY, "--store", "s", *extra], capsys, "but no manifest.json"
        )
    assert tree(work) == before


@pytest.mark.parametrize(
    "edit,match",
    [
        (lambda m: m["reach"].update(r_max=m["reach"]["r_max"] + 0.5), "disagrees with the arm"),
        (lambda m: m["reach"].update(r_max="9.4"), 'r_max is "9.4", not a number'),
        (lambda m: m["reach"].update(samples="ten"), 'samples is "ten", not a whole number'),
        (lambda m: m.update(format="two"), 'run-store format "two"'),
        (lambda m: m["params"].update(seed="0"), 'seed: store "0", now 0'),
    ],
)
def test_edited_manifest_is_refused_and_kept(
    edit: Any, match: str, work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert analyze_store("s") == 0
    path = work / "s" / "manifest.json"
    manifest = json.loads(path.read_text())
    edit(manifest)
    path.write_text(json.dumps(manifest))
    capsys.readouterr()
    before = tree(work)
    line = refused(["analyze", "robot1", *TINY, "--store", "s", "--resume"], capsys, match)
    assert "delete the folder" not in line
    assert tree(work) == before


def test_corrupt_manifest_keeps_the_chunks(work: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert analyze_store("s") == 0
    (work / "s" / "manifest.json").write_text("{oops")
    capsys.readouterr()
    before = tree(work)
    line = refused(["analyze", "robot1", *TINY, "--store", "s", "--resume"], capsys, "is corrupt")
    assert "its chunks are kept" in line and "another --store folder" in line
    assert "delete" not in line
    assert tree(work) == before


def test_chunk_of_inconsistent_lengths_is_named_and_kept(
    work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert analyze_store("s") == 0
    (chunk,) = (work / "s").glob("chunk_*.npz")
    with np.load(chunk) as data:
        arrays = {name: data[name] for name in data.files}
    arrays["k_any"] = arrays["k_any"][:1]
    np.savez_compressed(chunk, **arrays)
    capsys.readouterr()
    before = tree(work)
    line = refused(["analyze", "robot1", *TINY, "--store", "s", "--resume"], capsys, chunk.name)
    assert "different lengths: flags 2, k_design 2, k_any 1" in line
    assert tree(work) == before


def test_a_store_far_away_is_not_made(work: Path, capsys: pytest.CaptureFixture[str]) -> None:
    refused(
        ["analyze", "robot1", *TINY, "--store", "far/away/s"], capsys, "far/away does not exist"
    )
    assert not (work / "far").exists()
    assert analyze_store("s") == 0  # the store folder itself is made
    assert (work / "s" / "manifest.json").is_file()


@pytest.mark.parametrize(
    "computed,match",
    [(0, "every batch failed (boom); no design was computed"), (1, "1 batches failed (boom)")],
)
def test_a_sweep_whose_batches_failed_says_whether_a_rerun_helps(
    computed: int,
    match: str,
    work: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A rerun computes the rest after some failures; after nothing but failures it cannot."""
    import contextlib

    from ftrobot.sweep import cluster, run

    monkeypatch.setattr(run, "warm_up", lambda *a, **k: None)
    monkeypatch.setattr(run, "run_sweep", lambda *a, **k: (computed, ["boom"]))
    monkeypatch.setattr(cluster, "sweep_client", lambda *a, **k: contextlib.nullcontext())
    argv = ["sweep", "--orders", "1234567", "--store", "s.sqlite", "--no-progress"]
    assert main(argv) == 2
    assert match in capsys.readouterr().err.strip().splitlines()[-1]
