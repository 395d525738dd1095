"""Safe output files: a result is either wholly on disk or not at all, and never lands on an input.

Every command writes its files through :func:`atomic_write_bytes` (or the
text and JSON forms). A write goes to a temporary file in the target's folder,
is flushed to disk and then renamed over the target, so a reader sees the old
file or the new one, never half of one. Before writing, the path is checked:

* an existing directory, or anything that is not a regular file (a device such
  as ``/dev/null``, a FIFO, a socket), is refused with :class:`OutputPathError`;
* a symbolic link is written through: its target is replaced atomically and
  the link stays a link;
* a new file gets the usual permissions, ``0666 & ~umask`` (not the ``0600``
  of a bare ``mkstemp``); a replaced file keeps its mode;
* a missing parent folder is an error, unless the caller passes
  ``make_parents=True`` for the command's own results folder (the chunk
  store under ``results/``); a folder that is not writable is an error too.

:func:`check_output_folder` checks a folder that a command writes several
files into (``--plot DIR``): the folder itself may be made, its parent must
exist. :func:`check_outputs` refuses an output path that is the same file as
one of the command's inputs, its store, or another of its outputs, naming both
options.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shlex
import stat
import tempfile
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ftrobot.exceptions import OutputPathError

PathLike = str | os.PathLike[str]

_UMASK_LOCK = threading.Lock()


def current_umask() -> int:
    """The process's umask (from ``/proc/self/status`` where it is there).

    Elsewhere it is read with ``os.umask``, which sets it for an instant; a
    lock keeps two ftrobot threads from doing that at the same time.
    """
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _UMASK_LOCK:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def _kind(mode: int) -> str:
    """What a non-regular file is, in words."""
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_output_file(path: PathLike, make_parents: bool = False) -> Path:
    """Check that ``path`` may be written as a file; return where the bytes go.

    The returned path is the file itself, or for a symbolic link the file it
    points to (which need not exist yet). Call it before long work so that a
    bad output path is refused before anything is computed.

    Args:
        path: The output path.
        make_parents: Create a missing parent folder (only for the command's
            own results folder); otherwise a missing folder is an error.

    Returns:
        The path the data is written to (symbolic links resolved).

    Raises:
        OutputPathError: ``path`` is empty, an existing directory, a device,
            FIFO or socket, or its folder does not exist (and ``make_parents``
            is false) or is not a folder.
    """
    text = os.fspath(path)
    if not text:
        raise OutputPathError(path, "an output path is empty; give a file name")
    p = Path(text)
    st = _stat(path, text)
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputPathError(
            path, f"output {text} is a directory; give a file name, e.g. {p / 'out'}"
        )
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise OutputPathError(
            path,
            f"output {text} is {_kind(st.st_mode)}, not a regular file; "
            "give the path of a regular file to write",
        )
    target = Path(os.path.realpath(p)) if p.is_symlink() else p
    parent = target.parent
    if not parent.exists():
        if not make_parents:
            raise OutputPathError(
                path,
                f"cannot write {text}: folder {parent} does not exist; "
                f"create it first (mkdir -p {shlex.quote(str(parent))}) or choose another path",
            )
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OutputPathError(
                path, f"cannot create folder {parent} for {text}: {e.strerror or e}"
            ) from e
    elif not parent.is_dir():
        raise OutputPathError(
            path, f"cannot write {text}: {parent} is not a folder; choose another path"
        )
    _check_writable(path, text, parent)
    return target


def _stat(path: PathLike, text: str) -> os.stat_result | None:
    """``os.stat`` of an output path (links followed), ``None`` if there is nothing there yet."""
    try:
        return os.stat(text)
    except (FileNotFoundError, NotADirectoryError):
        return None  # a new file, a link to one, or a parent that is no folder (checked later)
    except ValueError as e:  # an embedded NUL byte
        raise OutputPathError(path, f"output path {text!r} is not a valid path ({e})") from None
    except OSError as e:
        raise OutputPathError(path, f"cannot write {text}: {e.strerror or e}") from e


def _check_writable(path: PathLike, text: str, folder: Path) -> None:
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputPathError(
            path,
            f"cannot write {text}: folder {folder} is not writable (permission denied); "
            "choose another path",
        )


def check_output_folder(path: PathLike) -> Path:
    """Check that ``path`` is, or may become, a folder to write files into.

    An existing folder must be writable; a missing one is made later by the
    writer, but only it: its parent must already exist (no folders are made
    far away). Nothing is created here.

    Args:
        path: The folder, such as the ``--plot DIR`` of a command.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        OutputPathError: Empty, an existing file or device, a folder that is
            not writable, or a missing folder whose parent does not exist.
    """
    text = os.fspath(path)
    if not text:
        raise OutputPathError(path, "an output folder is empty; give a folder name")
    p = Path(text)
    st = _stat(path, text)
    if st is not None and not stat.S_ISDIR(st.st_mode):
        what = "a file" if stat.S_ISREG(st.st_mode) else _kind(st.st_mode)
        raise OutputPathError(
            path, f"output folder {text} is {what}, not a folder; give a folder to write into"
        )
    if st is not None:
        _check_writable(path, text, p)
        return p
    parent = Path(os.path.realpath(p)).parent if p.is_symlink() else p.parent
    if not parent.is_dir():
        raise OutputPathError(
            path,
            f"cannot make folder {text}: folder {parent} does not exist; "
            f"create it first (mkdir -p {shlex.quote(str(parent))}) or choose another path",
        )
    _check_writable(path, text, parent)
    return p


def make_folder(path: PathLike, *, make_parents: bool = False) -> Path:
    """Make the folder ``path`` (if it is not there yet) and return it.

    Args:
        path: The folder, such as a run store.
        make_parents: Make missing parent folders too (only for the command's
            own results folder, ``results/...``); otherwise a missing parent
            is an error, so that a mistyped path far away is not created.

    Raises:
        OutputPathError: See :func:`check_output_folder`; or the folder
            cannot be made.
    """
    p = Path(os.fspath(path))
    if make_parents and os.fspath(path) and not p.parent.exists():
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OutputPathError(
                path, f"cannot create folder {p.parent}: {e.strerror or e}"
            ) from e
    check_output_folder(path)
    try:
        p.mkdir(exist_ok=True)
    except OSError as e:
        raise OutputPathError(path, f"cannot create folder {p}: {e.strerror or e}") from e
    return p


def atomic_write_bytes(path: PathLike, data: bytes, *, make_parents: bool = False) -> None:
    """Write ``data`` to ``path`` through a temporary file and ``os.replace``.

    See the module docstring for what is refused and how symbolic links,
    permissions and parent folders are handled.

    Args:
        path: The output file.
        data: Its new contents.
        make_parents: Create a missing parent folder (the command's own results
            folder only).

    Raises:
        OutputPathError: The path is refused (see :func:`check_output_file`),
            or the write failed (no permission, disk full, ...); the old file,
            if any, is then left as it was.
    """
    target = check_output_file(path, make_parents=make_parents)
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except OSError:
        mode = 0o666 & ~current_umask()
    tmp: str | None = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
        with os.fdopen(fd, "wb") as fh:
            os.fchmod(fh.fileno(), mode)
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
        tmp = None
    except OSError as e:
        raise OutputPathError(
            path,
            f"cannot write {os.fspath(path)}: {e.strerror or e}; "
            "check the folder's permissions and free space, or choose another path",
        ) from e
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def atomic_write_text(path: PathLike, text: str, *, make_parents: bool = False) -> None:
    """Atomic text write (UTF-8); see :func:`atomic_write_bytes`."""
    atomic_write_bytes(path, text.encode("utf-8"), make_parents=make_parents)


def _non_finite(data: Any, where: str = "") -> str | None:
    """The first place in ``data`` that holds a float that is not finite, or ``None``."""
    if isinstance(data, float):
        return None if math.isfinite(data) else (where or "the value")
    if isinstance(data, Mapping):
        for key, item in data.items():
            found = _non_finite(item, f"{where}.{key}" if where else str(key))
            if found is not None:
                return found
    elif isinstance(data, (list, tuple)):
        for index, item in enumerate(data):
            found = _non_finite(item, f"{where}[{index}]")
            if found is not None:
                return found
    return None


def json_text(data: Any, path: PathLike = "-") -> str:
    """``data`` as indented JSON with a trailing newline; refuses what JSON cannot hold.

    ``NaN`` and infinities are not JSON (Python writes them as ``NaN`` and
    ``Infinity``, which other tools refuse): a result that holds one is an
    error, named by its key, rather than a file no one can read. A value that
    is missing on purpose is written as ``null`` by its ``to_json``.

    Raises:
        OutputPathError: ``data`` holds a non-finite number, or is not JSON-able.
    """
    try:
        return json.dumps(data, indent=2, sort_keys=False, allow_nan=False) + "\n"
    except ValueError:
        where = _non_finite(data) or "a value"
        raise OutputPathError(
            path,
            f"cannot write {os.fspath(path)}: {where} is not a finite number, which JSON cannot "
            "hold; this is a defect of ftrobot or of the input (check the robot's numbers)",
        ) from None
    except TypeError as e:
        raise OutputPathError(path, f"cannot write {os.fspath(path)} as JSON: {e}") from None


def atomic_write_json(path: PathLike, data: Any, *, make_parents: bool = False) -> None:
    """Atomic JSON write, indented, with a trailing newline; see :func:`atomic_write_bytes`.

    Raises:
        OutputPathError: As :func:`atomic_write_bytes`, or ``data`` holds a
            non-finite number (:func:`json_text`); nothing is written then.
    """
    atomic_write_text(path, json_text(data, path), make_parents=make_parents)


def file_sha256(path: PathLike) -> str:
    """SHA-256 (hex) of a file's bytes, read in blocks.

    Raises:
        OSError: The file cannot be read.
    """
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def same_file(a: PathLike, b: PathLike) -> bool:
    """Whether ``a`` and ``b`` name one file (or one file-to-be).

    Existing files are compared with :func:`os.path.samefile` (which sees hard
    links and symbolic links); otherwise the fully resolved paths are compared.
    """
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(os.path.abspath(a)) == os.path.realpath(os.path.abspath(b))


def check_outputs(
    outputs: Mapping[str, PathLike | None], inputs: Mapping[str, PathLike | None]
) -> None:
    """Refuse an output that is one of the command's inputs (or its store) or another output.

    ``None`` and ``-`` (standard output or input) are skipped. Call it before
    any work, with every file the command reads or writes.

    Args:
        outputs: Option name -> output path, e.g. ``{"--csv": "S.csv", "--json": None}``.
        inputs: Option name -> input path, e.g. ``{"--store": "S.sqlite"}``.

    Raises:
        OutputPathError: An output is the same file as an input or as an
            earlier output; the message names both options, e.g.
            ``--csv S.sqlite is the --store; choose another file``.
    """
    seen: list[tuple[str, PathLike]] = [
        (name, p) for name, p in inputs.items() if p is not None and os.fspath(p) not in ("", "-")
    ]
    n_inputs = len(seen)
    for name, p in outputs.items():
        if p is None or os.fspath(p) in ("", "-"):
            continue
        for index, (other, q) in enumerate(seen):
            if same_file(p, q):
                also = "" if index < n_inputs else "also "
                raise OutputPathError(
                    p, f"{name} {os.fspath(p)} is {also}the {other}; choose another file"
                )
        seen.append((name, p))
