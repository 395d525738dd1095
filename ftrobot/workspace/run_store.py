"""The on-disk store of a volume run: a manifest and one file per finished chunk.

Each chunk is written atomically (temporary file + ``os.replace``) as soon as
it is computed, so an interrupted run keeps every finished chunk and a
resumed run computes only the missing ones; since sample ``i`` does not
depend on how the run was split, the resumed run ends with the same numbers.

The manifest records every parameter the stored numbers depend on
(``params``, e.g. :func:`ftrobot.workspace.analysis.run_params`) and R_max;
each chunk carries the SHA-256 of those parameters. Everything read back is
checked before it is used:

* a store with chunks but no manifest is refused (the chunks' parameters are
  unknown), as is a manifest of other parameters (the message names those
  that differ) or of another format;
* a corrupt manifest is named and kept with its chunks (nothing is deleted);
* the stored R_max must have the types of :class:`~ftrobot.workspace.reach.ReachResult`,
  agree with ``params`` (sample count, seed, joint count) and with the arm
  (``r_max`` is the distance of the tool at ``q_max``, or the best sample);
* a chunk must be a regular ``.npz`` file of six one-dimensional arrays of
  one length, with integer flags, counts and crossings in their ranges, K
  values that are NaN or in ``0..MAX_K_THRESHOLD``, the start of its file
  name and the parameters' SHA-256.

A later stage of the run can keep its own arrays beside the chunks
(:meth:`RunStore.save_arrays`, ``<name>.npz``, with the same SHA-256): the
self-motion loops of :func:`ftrobot.workspace.analysis.analyze`, which a
resumed run reads back (and checks) instead of tracing again.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import stat
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ftrobot.exceptions import FileFormatError, StoreError
from ftrobot.files import atomic_write_bytes, atomic_write_json, make_folder
from ftrobot.validate import MAX_K_THRESHOLD
from ftrobot.workspace.reach import ReachResult
from ftrobot.workspace.results import SampleResults

MANIFEST = "manifest.json"
#: Format of the manifest and chunks: 2 keeps K at full precision (format 1
#: chunks held float32); 3 adds the parameters' SHA-256 to every chunk and the
#: URDF's SHA-256 to the parameters.
FORMAT = 3

#: Relative tolerance of the stored R_max against the tool's distance at ``q_max``.
REACH_RTOL = 1e-9

#: Arrays of a chunk and the kind of number each holds (numpy ``dtype.kind``).
CHUNK_ARRAYS: dict[str, str] = {
    "flags": "iu",
    "k_design": "f",
    "k_any": "f",
    "kmin_path": "f",
    "crossed": "iu",
    "iterations": "iu",
}

#: Largest flag value: the bits of :mod:`ftrobot.workspace.classify` (INSIDE .. WRIST_CUT).
_MAX_FLAGS = 63


def _canonical(params: Mapping[str, Any]) -> str:
    return json.dumps(params, sort_keys=True, default=str)


def params_sha256(params: Mapping[str, Any]) -> str:
    """The SHA-256 (hex) of JSON-able parameters, independent of key order."""
    return hashlib.sha256(_canonical(params).encode()).hexdigest()


def params_digest(params: Mapping[str, Any]) -> str:
    """A short stable hash of JSON-able parameters: 12 digits of :func:`params_sha256`."""
    return params_sha256(params)[:12]


def _short(value: Any, width: int = 60) -> str:
    text = json.dumps(value, sort_keys=True, default=str)
    return text if len(text) <= width else text[: width - 3] + "..."


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, Mapping) and value:
        out: dict[str, Any] = {}
        for key, item in value.items():
            out.update(_flatten(item, f"{prefix}.{key}" if prefix else str(key)))
        return out
    return {prefix: value}


def param_differences(have: Any, want: Any) -> str:
    """The parameters that differ, one ``name: store X, now Y`` each, nested keys dotted.

    Values longer than 60 characters are cut, so that the line stays short.

    Example::

        >>> param_differences({"seed": 0, "ik": {"tol": 1e-6}}, {"seed": 5, "ik": {"tol": 1e-6}})
        'seed: store 0, now 5'
    """
    a = _flatten(have) if isinstance(have, Mapping) else {"": have}
    b = _flatten(want) if isinstance(want, Mapping) else {"": want}
    missing = object()
    diffs = []
    for key in sorted(set(a) | set(b)):
        x, y = a.get(key, missing), b.get(key, missing)
        if x != y:
            old = "(none)" if x is missing else _short(x)
            new = "(none)" if y is missing else _short(y)
            diffs.append(f"{key or 'value'}: store {old}, now {new}")
    return "; ".join(diffs) or "unknown difference"


def is_run_store_entry(path: Path) -> bool:
    """Whether ``path`` (an entry of a folder) is a file a :class:`RunStore` writes.

    Its manifest, its chunks, a later stage's ``<name>.npz`` and the temporary
    files of writes that were interrupted (``.<name>.<random>.tmp``).
    """
    name = path.name
    if name.startswith(".") and name.endswith(".tmp"):
        return True
    return not path.is_dir() and (name == MANIFEST or name.endswith(".npz"))


def check_holds_only(folder: Path, belongs: Callable[[Path], bool], kind: str) -> None:
    """Refuse a store folder that holds something that is not of its kind.

    A store that is new to a command (no manifest of its own yet) must be
    missing, empty or hold only what the command itself writes: a folder of
    another command's store (``ftrobot failure``'s given to ``analyze``, or
    the other way round) or of the user's own files is not filled.

    Args:
        folder: The store folder.
        belongs: Whether an entry of the folder is of the store's kind.
        kind: What the store is, for the message (``"an analyze run store"``).

    Raises:
        StoreError: An entry that does not belong; it and the folder are left as they are.
    """
    if not folder.is_dir():
        return
    try:
        entries = sorted(folder.iterdir())
    except OSError as e:
        raise StoreError(f"cannot list the store {folder}: {e.strerror or e}") from e
    foreign = [p for p in entries if not belongs(p)]
    if foreign:
        names = ", ".join(p.name + ("/" if p.is_dir() else "") for p in foreign[:3])
        more = f" and {len(foreign) - 3} more" if len(foreign) > 3 else ""
        raise StoreError(
            f"the store {folder} holds {names}{more}, which is not of {kind} (another "
            "command's store, or other files); give an empty or new --store folder "
            "(this one is left as it is)"
        )


class RunStore:
    """A folder holding ``manifest.json`` and ``chunk_<start>.npz`` files.

    Args:
        folder: The store's folder (made by :meth:`write_manifest` or
            :meth:`save_chunk`; its parent must exist unless ``make_parents``).
        params: Parameters the stored samples depend on; a store made with
            other parameters is refused.
        make_parents: Make missing parent folders (only for the command's own
            results folder, ``results/runs/...``).
    """

    def __init__(
        self, folder: str | Path, params: dict[str, Any], *, make_parents: bool = False
    ) -> None:
        self.folder = Path(folder)
        self.params = params
        self.make_parents = make_parents
        self.sha256 = params_sha256(params)
        #: The folder was made or found by a write, and a manifest written or
        #: read: from then on neither may go missing (:meth:`_check_still_there`).
        self._has_folder = False
        self._has_manifest = False

    @property
    def manifest_path(self) -> Path:
        """Path of the manifest."""
        return self.folder / MANIFEST

    def chunk_files(self) -> list[Path]:
        """The chunk files in the folder, in order of their start sample."""
        if not self.folder.is_dir():
            return []
        return sorted(self.folder.glob("chunk_*.npz"))

    def read_manifest(self) -> dict[str, Any] | None:
        """The manifest, or ``None`` for a new store (no manifest and no chunks).

        Raises:
            StoreError: The folder holds chunks but no manifest, the manifest
                is corrupt, of another format, or was made with other
                parameters (the message names them). Nothing is changed or
                deleted.
        """
        where = self.manifest_path
        if self.folder.exists() and not self.folder.is_dir():
            raise StoreError(f"store {self.folder} is a file, not a folder; use another --store")
        if not where.exists() and not where.is_symlink():
            chunks = self.chunk_files()
            if chunks:
                raise StoreError(
                    f"store {self.folder} holds {len(chunks)} chunk files but no {MANIFEST}, so "
                    "the parameters they were made with are unknown and they are not used; "
                    f"restore {where} to resume them, or use another --store folder "
                    "(this one is left as it is)"
                )
            check_holds_only(self.folder, is_run_store_entry, "an analyze run store")
            return None
        keep = (
            f"its chunks are kept: restore {MANIFEST} (a JSON object with format, params and "
            "reach) to resume them, or use another --store folder to start over"
        )
        try:
            if not stat.S_ISREG(os.stat(where).st_mode):
                raise StoreError(f"{where} is not a regular file; {keep}")
            manifest = json.loads(where.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as e:
            raise StoreError(
                f"manifest {where} is corrupt ({type(e).__name__}: {e}); {keep}"
            ) from e
        if not isinstance(manifest, dict) or not isinstance(manifest.get("params"), dict):
            raise StoreError(f"{where} is not an ftrobot run manifest; {keep}")
        fmt = manifest.get("format")
        if fmt != FORMAT or isinstance(fmt, bool):
            raise StoreError(
                f"store {self.folder} has run-store format {_short(fmt)}, this ftrobot reads "
                f"format {FORMAT}; use another --store folder (this one is left as it is)"
            )
        wanted = json.loads(_canonical(self.params))
        if manifest["params"] != wanted:
            raise StoreError(
                f"store {self.folder} was made with other parameters "
                f"({param_differences(manifest['params'], wanted)}); "
                "use another --store folder or the same options"
            )
        self._has_folder = self._has_manifest = True
        return manifest

    def write_manifest(self, extra: dict[str, Any]) -> dict[str, Any]:
        """Write the manifest (making the folder), with ``extra`` such as R_max; return it.

        Call it when :meth:`read_manifest` found none: an existing manifest is replaced.

        Raises:
            OutputPathError: The folder cannot be made (its parent is missing, ...).
        """
        manifest = {"format": FORMAT, "params": self.params, **extra}
        make_folder(self.folder, make_parents=self.make_parents)
        atomic_write_json(self.manifest_path, manifest)
        self._has_folder = self._has_manifest = True
        return manifest

    def stored_reach(
        self, tool_position: Callable[[ArrayLike], ArrayLike] | None = None
    ) -> ReachResult | None:
        """R_max stored in the manifest, checked; ``None`` if there is none.

        The reach must agree with the parameters (``reach_samples``, ``seed``
        and the number of joints of ``design_q``, where they are recorded)
        and, given ``tool_position`` (the arm's forward kinematics, ``q ->
        p`` [m]), with the arm: ``r_max`` is ``|p(q_max)|`` or the best
        sample's distance, whichever is larger (:func:`~ftrobot.workspace.reach.max_reach`).

        Raises:
            StoreError: No valid manifest (see :meth:`read_manifest`), or the
                stored reach is malformed or disagrees with the parameters or
                the arm.
        """
        manifest = self.read_manifest()
        if manifest is None or "reach" not in manifest:
            return None
        where = self.manifest_path
        fix = f"restore {where} or use another --store folder (its chunks are kept)"
        data = manifest["reach"]
        try:
            if not isinstance(data, Mapping):
                raise FileFormatError(f"'reach' is {_short(data)}, not an object")
            for key in ("r_max", "r_best_sample"):
                value = data.get(key)
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise FileFormatError(f"{key} is {_short(value)}, not a number")
            for key in ("samples", "seed", "ascent_starts"):
                value = data.get(key)
                if isinstance(value, bool) or not isinstance(value, int):
                    raise FileFormatError(f"{key} is {_short(value)}, not a whole number")
            q_max = data.get("q_max")
            if not isinstance(q_max, list) or any(
                isinstance(x, bool) or not isinstance(x, (int, float)) for x in q_max
            ):
                raise FileFormatError(f"q_max is {_short(q_max)}, not a list of angles")
            reach = ReachResult.from_dict(data)
        except FileFormatError as e:
            raise StoreError(f"manifest {where} has a malformed R_max entry ({e}); {fix}") from e
        problems = _reach_problems(reach, self.params, tool_position)
        if problems:
            raise StoreError(
                f"manifest {where} has an R_max entry that disagrees with "
                f"{'; '.join(problems)}; {fix}"
            )
        return reach

    def check(
        self, resume: bool, tool_position: Callable[[ArrayLike], ArrayLike] | None = None
    ) -> None:
        """Everything a run would read from the store, checked before the run starts.

        The manifest (:meth:`read_manifest`); with ``resume`` also the stored
        R_max (:meth:`stored_reach`) and every chunk (:meth:`load_chunks`).

        Raises:
            StoreError: What :meth:`read_manifest`, :meth:`stored_reach` or
                :meth:`load_chunks` refuse.
        """
        self.read_manifest()
        if resume:
            self.stored_reach(tool_position)
            for path in self.chunk_files():
                self._load_chunk(path)

    def _check_still_there(self) -> None:
        """Refuse to write a chunk once the store's folder or manifest has gone.

        The first write makes the folder; once the folder was there, or a
        manifest written or read, a later write that finds it gone is refused:
        remaking the folder would make a store without a manifest, which no
        later run could use.

        Raises:
            StoreError: The folder or the manifest is no longer there.
            OutputPathError: The folder cannot be made (its parent is missing).
        """
        gone = (self._has_folder and not self.folder.is_dir()) or (
            self._has_manifest and not self.manifest_path.is_file()
        )
        if gone:
            raise StoreError(
                f"the store {self.folder} lost its {MANIFEST} during the run (was the folder "
                "removed?); the chunks of this run are not written without it: rerun the "
                "command (with --resume to keep the chunks still there)"
            )
        if not self._has_folder:  # the first write makes the folder (its parent must exist)
            make_folder(self.folder, make_parents=self.make_parents)
            self._has_folder = True

    def chunk_path(self, start: int) -> Path:
        """File of the chunk starting at sample ``start``."""
        return self.folder / f"chunk_{start:010d}.npz"

    def save_chunk(self, start: int, results: SampleResults) -> None:
        """Write one chunk atomically, with the SHA-256 of the store's parameters.

        Raises:
            OutputPathError: The folder cannot be made or the file written.
        """
        buf = io.BytesIO()
        np.savez_compressed(
            buf,
            start=np.int64(start),
            params_sha256=np.array(self.sha256),
            **results.to_arrays(),  # type: ignore[arg-type]
        )
        self._check_still_there()
        atomic_write_bytes(self.chunk_path(start), buf.getvalue())

    def arrays_path(self, name: str) -> Path:
        """File of the named arrays of a later stage (``<name>.npz``)."""
        return self.folder / f"{name}.npz"

    def save_arrays(self, name: str, arrays: Mapping[str, np.ndarray]) -> None:
        """Write a later stage's arrays (the loops) atomically, with the parameters' SHA-256.

        Raises:
            OutputPathError: The folder cannot be made or the file written.
        """
        buf = io.BytesIO()
        np.savez_compressed(buf, params_sha256=np.array(self.sha256), **arrays)  # type: ignore[arg-type]
        self._check_still_there()
        atomic_write_bytes(self.arrays_path(name), buf.getvalue())

    def load_arrays(self, name: str) -> dict[str, np.ndarray] | None:
        """A later stage's arrays saved by :meth:`save_arrays`, or ``None`` if there is no file.

        Only the file and the parameters' SHA-256 are checked here; the caller
        checks the arrays themselves.

        Raises:
            StoreError: The file is corrupt or was made with other parameters
                (it is named and left in place).
        """
        path = self.arrays_path(name)
        if not path.exists() and not path.is_symlink():
            return None
        fix = "delete that file to recompute it (the chunks are kept)"
        try:
            if not stat.S_ISREG(os.stat(path).st_mode):
                raise StoreError(f"resume file {path} is not a regular file; {fix}")
            with np.load(path, allow_pickle=False) as data:
                arrays = {key: np.asarray(data[key]) for key in data.files}
        except StoreError:
            raise
        except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as e:
            raise StoreError(f"resume file {path} is corrupt ({type(e).__name__}); {fix}") from e
        sha = arrays.pop("params_sha256", None)
        if sha is None or sha.shape != () or sha.dtype.kind != "U" or str(sha) != self.sha256:
            raise StoreError(
                f"resume file {path} was made with other parameters than its store's "
                f"manifest (copied from another store?); {fix}"
            )
        return arrays

    def load_chunks(self) -> dict[int, SampleResults]:
        """Every saved chunk, by start sample, each checked (see the module docstring).

        Raises:
            StoreError: A chunk file is corrupt, malformed or of other
                parameters; it is named and left in place.
        """
        out: dict[int, SampleResults] = {}
        for path in self.chunk_files():
            start, results = self._load_chunk(path)
            out[start] = results
        return out

    def _load_chunk(self, path: Path) -> tuple[int, SampleResults]:
        def corrupt(why: str) -> StoreError:
            return StoreError(
                f"resume file {path} is corrupt ({why}); delete that file to recompute its "
                "chunk (the others are kept)"
            )

        try:
            if not stat.S_ISREG(os.stat(path).st_mode):
                raise corrupt("not a regular file")
            with np.load(path, allow_pickle=False) as data:
                arrays = {name: np.asarray(data[name]) for name in data.files}
        except StoreError:
            raise
        except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as e:
            raise corrupt(type(e).__name__) from e
        missing = sorted({"start", "params_sha256", *CHUNK_ARRAYS} - set(arrays))
        if missing:
            raise corrupt(f"no array {', '.join(missing)}")
        sha = arrays["params_sha256"]
        if sha.shape != () or sha.dtype.kind != "U" or str(sha) != self.sha256:
            raise StoreError(
                f"resume file {path} was made with other parameters than its store's "
                "manifest (copied from another store?); delete that file to recompute its chunk"
            )
        start_array = arrays["start"]
        expected = path.name[len("chunk_") : -len(".npz")]
        if (
            start_array.shape != ()
            or start_array.dtype.kind not in "iu"
            or not expected.isdigit()
            or int(start_array) != int(expected)
        ):
            raise corrupt(
                f"its start {_short(start_array.tolist())} is not the {expected} of its name"
            )
        lengths = set()
        for name, kinds in CHUNK_ARRAYS.items():
            array = arrays[name]
            if array.ndim != 1 or array.dtype.kind not in kinds:
                raise corrupt(f"{name} is a {array.dtype} array of shape {array.shape}")
            lengths.add(len(array))
        if len(lengths) != 1 or 0 in lengths:
            shown = ", ".join(f"{name} {len(arrays[name])}" for name in CHUNK_ARRAYS)
            raise corrupt(f"its arrays have different lengths: {shown}")
        flags, crossed, iterations = arrays["flags"], arrays["crossed"], arrays["iterations"]
        if np.any((flags < 0) | (flags > _MAX_FLAGS)):
            raise corrupt(f"flags outside 0..{_MAX_FLAGS}")
        if np.any((crossed < -1) | (crossed > 1)):
            raise corrupt("crossed outside -1..1")
        if np.any(iterations < 0):
            raise corrupt("negative iteration counts")
        for name in ("k_design", "k_any", "kmin_path"):
            k = arrays[name]
            known = k[~np.isnan(k)]
            if np.any(~np.isfinite(known) | (known < 0) | (known > MAX_K_THRESHOLD)):
                raise corrupt(f"{name} values outside 0..{MAX_K_THRESHOLD:g}")
        return int(start_array), SampleResults.from_arrays(arrays)


def _reach_problems(
    reach: ReachResult,
    params: Mapping[str, Any],
    tool_position: Callable[[ArrayLike], ArrayLike] | None,
) -> list[str]:
    """How a stored reach disagrees with the parameters and the arm (empty: it agrees)."""
    problems = []
    if "reach_samples" in params and reach.samples != params["reach_samples"]:
        problems.append(
            f"the parameters (samples {reach.samples}, reach_samples {params['reach_samples']})"
        )
    if "seed" in params and reach.seed != params["seed"]:
        problems.append(f"the parameters (seed {reach.seed}, seed {params['seed']})")
    n = len(params["design_q"]) if isinstance(params.get("design_q"), list) else None
    if n is not None and len(reach.q_max) != n:
        problems.append(f"the arm (q_max has {len(reach.q_max)} angles, the arm {n} joints)")
        return problems
    values = (reach.r_max, reach.r_best_sample, *reach.q_max)
    if not all(math.isfinite(x) for x in values) or reach.r_best_sample < 0:
        problems.append("itself (r_max, r_best_sample and q_max must be finite, r >= 0)")
        return problems
    if reach.r_best_sample > reach.r_max:
        problems.append(
            f"itself (r_best_sample {reach.r_best_sample!r} > r_max {reach.r_max!r}; "
            "the ascent never lowers the best sample)"
        )
    if tool_position is not None and not problems:
        at_q_max = float(np.linalg.norm(np.asarray(tool_position(reach.q_max), dtype=float)))
        expected = max(at_q_max, reach.r_best_sample)
        if not math.isclose(reach.r_max, expected, rel_tol=REACH_RTOL, abs_tol=1e-12):
            problems.append(
                f"the arm (r_max {reach.r_max!r} m, but the tool is {at_q_max!r} m from "
                "the base at q_max)"
            )
    return problems
