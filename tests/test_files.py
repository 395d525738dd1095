"""Tests of ftrobot.files: atomic writes that never clobber directories, devices or inputs."""

from __future__ import annotations

import json
import os
import socket
import stat
from collections.abc import Iterator
from pathlib import Path

import pytest

from ftrobot.cli import main
from ftrobot.exceptions import FtrobotError, OutputPathError
from ftrobot.files import (
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    check_output_file,
    check_output_folder,
    check_outputs,
    current_umask,
    file_sha256,
    make_folder,
    same_file,
)


@pytest.fixture
def umask() -> Iterator[None]:
    """Restore the process's umask after a test that sets it."""
    old = os.umask(0o022)
    os.umask(old)
    yield
    os.umask(old)


def leftovers(folder: Path) -> list[str]:
    """Temporary files an atomic write left behind."""
    return [p.name for p in folder.iterdir() if p.name.endswith(".tmp")]


def test_write_replaces_whole_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    out = tmp_path / "a.json"
    out.write_text("old contents that are longer than the new ones")
    atomic_write_json(out, {"k": 0.5})
    assert json.loads(out.read_text()) == {"k": 0.5}
    atomic_write_text(out, "x")
    assert out.read_text() == "x"
    assert leftovers(tmp_path) == []


def test_an_existing_directory_is_refused(tmp_path: Path) -> None:
    folder = tmp_path / "results"
    folder.mkdir()
    with pytest.raises(OutputPathError, match=r"results is a directory; give a file name") as e:
        atomic_write_text(folder, "x")
    assert e.value.path == folder
    assert folder.is_dir() and list(folder.iterdir()) == []


def test_a_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(OutputPathError, match=r"pipe is a FIFO \(named pipe\), not a regular"):
        atomic_write_text(fifo, "x")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert leftovers(tmp_path) == []


def test_a_character_device_is_refused_and_kept() -> None:
    before = os.stat("/dev/null")
    assert stat.S_ISCHR(before.st_mode)
    with pytest.raises(OutputPathError, match=r"/dev/null is a character device"):
        atomic_write_bytes("/dev/null", b"x")
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_ino == before.st_ino


def test_a_link_to_a_device_is_refused(tmp_path: Path) -> None:
    link = tmp_path / "null.json"
    link.symlink_to("/dev/null")
    with pytest.raises(OutputPathError, match="character device"):
        atomic_write_text(link, "x")
    assert link.is_symlink() and stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_a_socket_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "s.sock"
    with socket.socket(socket.AF_UNIX) as s:
        s.bind(str(path))
        with pytest.raises(OutputPathError, match="is a socket"):
            atomic_write_text(path, "x")
    assert stat.S_ISSOCK(os.stat(path).st_mode)


def test_a_symlink_is_written_through_and_stays_a_link(tmp_path: Path) -> None:
    data, links = tmp_path / "data", tmp_path / "links"
    data.mkdir()
    links.mkdir()
    target = data / "result.json"
    target.write_text("old")
    inode = os.stat(target).st_ino
    link = links / "result.json"
    link.symlink_to(Path("..") / "data" / "result.json")  # relative, into another folder
    atomic_write_text(link, "new")
    assert link.is_symlink() and os.readlink(link) == os.path.join("..", "data", "result.json")
    assert target.read_text() == "new"
    # Atomic: a new file was renamed over the target (a new inode), in the target's folder.
    assert os.stat(target).st_ino != inode
    assert leftovers(data) == [] and leftovers(links) == []
    assert sorted(p.name for p in links.iterdir()) == ["result.json"]


def test_a_dangling_symlink_creates_its_target(tmp_path: Path) -> None:
    link = tmp_path / "out.txt"
    link.symlink_to(tmp_path / "made.txt")
    atomic_write_text(link, "made")
    assert link.is_symlink() and (tmp_path / "made.txt").read_text() == "made"


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o077, 0o002])
def test_new_files_follow_the_umask(tmp_path: Path, umask: None, mask: int) -> None:
    os.umask(mask)
    assert current_umask() == mask
    out = tmp_path / "new.txt"
    atomic_write_text(out, "x")
    assert stat.S_IMODE(os.stat(out).st_mode) == 0o666 & ~mask


def test_a_replaced_file_keeps_its_mode(tmp_path: Path, umask: None) -> None:
    os.umask(0o022)
    out = tmp_path / "kept.txt"
    out.write_text("old")
    out.chmod(0o640)
    atomic_write_text(out, "new")
    assert stat.S_IMODE(os.stat(out).st_mode) == 0o640 and out.read_text() == "new"


def test_a_missing_parent_folder_is_an_error_unless_asked_for(tmp_path: Path) -> None:
    out = tmp_path / "no" / "such" / "folder" / "a.json"
    with pytest.raises(OutputPathError, match=r"folder .*folder does not exist; create it first"):
        atomic_write_json(out, {})
    assert not (tmp_path / "no").exists()
    atomic_write_json(out, {"ok": True}, make_parents=True)
    assert json.loads(out.read_text()) == {"ok": True}


def test_a_parent_that_is_a_file_is_an_error(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("keep")
    with pytest.raises(OutputPathError, match="is not a folder"):
        atomic_write_text(tmp_path / "file" / "a.txt", "x")
    with pytest.raises(OutputPathError):
        atomic_write_text(tmp_path / "file" / "a.txt", "x", make_parents=True)
    assert (tmp_path / "file").read_text() == "keep"


def test_an_empty_path_is_refused() -> None:
    with pytest.raises(OutputPathError, match="empty"):
        check_output_file("")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_an_unwritable_folder_is_one_error(tmp_path: Path) -> None:
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        with pytest.raises(OutputPathError, match=r"cannot write .*Permission denied"):
            atomic_write_text(folder / "a.txt", "x")
    finally:
        folder.chmod(0o700)


def test_a_refused_temporary_file_is_one_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """What a read-only folder does for a user who is not root."""
    import tempfile

    def denied(*_: object, **__: object) -> None:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", denied)
    with pytest.raises(OutputPathError, match=r"cannot write .*a\.txt: Permission denied; check"):
        atomic_write_text(tmp_path / "a.txt", "x")
    assert not (tmp_path / "a.txt").exists()


def test_a_failed_write_keeps_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "a.txt"
    out.write_text("old")

    def no_space(*_: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", no_space)
    with pytest.raises(OutputPathError, match="No space left on device"):
        atomic_write_text(out, "new")
    assert out.read_text() == "old" and leftovers(tmp_path) == []


def test_same_file_sees_links_and_spellings(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    store = tmp_path / "S.sqlite"
    store.write_text("db")
    (tmp_path / "hard").hardlink_to(store)
    (tmp_path / "soft").symlink_to(store)
    (tmp_path / "sub").mkdir()
    assert same_file("S.sqlite", store)
    assert same_file("sub/../S.sqlite", store)
    assert same_file(tmp_path / "hard", store)
    assert same_file(tmp_path / "soft", store)
    assert same_file("new.csv", tmp_path / "sub" / ".." / "new.csv")  # neither exists
    assert not same_file("other.csv", store)


def test_check_outputs_names_both_options(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    Path("S.sqlite").write_text("db")
    Path("link.csv").symlink_to("S.sqlite")
    inputs = {"--store": "S.sqlite", "--workspace": None}
    with pytest.raises(OutputPathError, match=r"^--csv S\.sqlite is the --store; choose another"):
        check_outputs({"--csv": "S.sqlite"}, inputs)
    with pytest.raises(OutputPathError, match=r"^--json link\.csv is the --store"):
        check_outputs({"--json": "link.csv"}, inputs)
    with pytest.raises(OutputPathError, match=r"^--csv \./out\.json is also the --json"):
        check_outputs({"--json": "out.json", "--csv": "./out.json"}, inputs)
    check_outputs({"--json": "-", "--csv": "out.csv", "--plot": None}, inputs)
    assert Path("S.sqlite").read_text() == "db"


def test_output_errors_are_ftrobot_errors_and_one_cli_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert issubclass(OutputPathError, FtrobotError)
    folder = tmp_path / "dir.json"
    folder.mkdir()
    cases = [
        ["fault-tolerance", "paper", "--json", str(folder)],
        ["fault-tolerance", "paper", "--json", str(tmp_path / "missing" / "k.json")],
        ["design", "--urdf", str(folder)],
    ]
    for argv in cases:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("ftrobot: error:") and err.count("\n") == 1, err
    assert folder.is_dir() and not (tmp_path / "missing").exists()


def test_an_output_folder_may_be_made_but_not_its_parents(tmp_path: Path) -> None:
    assert check_output_folder(tmp_path) == tmp_path  # an existing folder
    assert check_output_folder(tmp_path / "plots") == tmp_path / "plots"  # made later
    assert not (tmp_path / "plots").exists()  # a check makes nothing
    with pytest.raises(OutputPathError, match=r"folder .*no does not exist; create it first"):
        check_output_folder(tmp_path / "no" / "plots")
    (tmp_path / "file").write_text("keep")
    with pytest.raises(OutputPathError, match="is a file, not a folder"):
        check_output_folder(tmp_path / "file")
    os.mkfifo(tmp_path / "fifo")
    with pytest.raises(OutputPathError, match=r"is a FIFO \(named pipe\), not a folder"):
        check_output_folder(tmp_path / "fifo")
    with pytest.raises(OutputPathError, match="empty"):
        check_output_folder("")
    assert (tmp_path / "file").read_text() == "keep" and not (tmp_path / "no").exists()


def test_make_folder_makes_parents_only_when_asked(tmp_path: Path) -> None:
    assert make_folder(tmp_path / "store").is_dir()
    assert make_folder(tmp_path / "store").is_dir()  # already there
    with pytest.raises(OutputPathError, match="does not exist"):
        make_folder(tmp_path / "a" / "b" / "store")
    assert not (tmp_path / "a").exists()
    assert make_folder(tmp_path / "a" / "b" / "store", make_parents=True).is_dir()


def test_a_path_with_a_nul_byte_is_one_error(tmp_path: Path) -> None:
    with pytest.raises(OutputPathError, match="not a valid path"):
        check_output_file(f"{tmp_path}/a\0b.json")
    with pytest.raises(OutputPathError, match="not a valid path"):
        check_output_folder(f"{tmp_path}/a\0b")


def test_file_sha256_reads_in_blocks(tmp_path: Path) -> None:
    import hashlib

    data = os.urandom(3 * 2**20 + 17)  # more than one block
    (tmp_path / "f").write_bytes(data)
    assert file_sha256(tmp_path / "f") == hashlib.sha256(data).hexdigest()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_an_unwritable_folder_is_refused_before_any_work(tmp_path: Path) -> None:
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        with pytest.raises(OutputPathError, match="is not writable"):
            check_output_file(folder / "a.json")
        with pytest.raises(OutputPathError, match="is not writable"):
            check_output_folder(folder / "plots")
    finally:
        folder.chmod(0o700)


def test_an_unwritable_folder_seen_through_access(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """What ``os.access`` says for a user who may not write there (root may write anywhere)."""
    monkeypatch.setattr(os, "access", lambda *_a, **_k: False)
    with pytest.raises(OutputPathError, match=r"folder .* is not writable \(permission denied\)"):
        check_output_file(tmp_path / "a.json")
    with pytest.raises(OutputPathError, match="is not writable"):
        check_output_folder(tmp_path)
