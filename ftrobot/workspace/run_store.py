"""The on-disk store of a volume run: a manifest and one file per finished chunk.

Each chunk is written atomically (temporary file + ``os.replace``) as soon as
it is computed, so an interrupted run keeps every finished chunk and a
resumed run computes only the missing ones; since sample ``i`` does not
depend on how the run was split, the resumed run ends with the same numbers.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ftrobot.exceptions import StoreError
from ftrobot.files import atomic_write_bytes, atomic_write_json
from ftrobot.workspace.results import SampleResults

MANIFEST = "manifest.json"
#: Format of the store: 2 keeps K at full precision (format 1 chunks held float32).
FORMAT = 2


def params_digest(params: dict[str, Any]) -> str:
    """A short stable hash of JSON-able parameters."""
    text = json.dumps(params, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


class RunStore:
    """A folder holding ``manifest.json`` and ``chunk_<start>.npz`` files.

    Args:
        folder: The store's folder (created by :meth:`write_manifest`).
        params: Parameters the stored samples depend on; a store made with
            other parameters is refused.
    """

    def __init__(self, folder: str | Path, params: dict[str, Any]) -> None:
        self.folder = Path(folder)
        self.params = params

    @property
    def manifest_path(self) -> Path:
        """Path of the manifest."""
        return self.folder / MANIFEST

    def read_manifest(self) -> dict[str, Any] | None:
        """The manifest, or ``None`` if there is none.

        Raises:
            StoreError: The manifest is corrupt or was made with other parameters.
        """
        if not self.manifest_path.exists():
            return None
        try:
            manifest = json.loads(self.manifest_path.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise StoreError(
                f"resume file {self.manifest_path} is corrupt ({e}); delete the folder "
                f"{self.folder} to start over"
            ) from e
        if not isinstance(manifest, dict) or "format" not in manifest:
            raise StoreError(f"{self.manifest_path} is not an ftrobot run manifest")
        if manifest["format"] != FORMAT:
            raise StoreError(
                f"store {self.folder} has format {manifest['format']!r}, this ftrobot writes "
                f"format {FORMAT} (K at full precision); use another --store folder"
            )
        if manifest.get("params") != json.loads(json.dumps(self.params, default=str)):
            raise StoreError(
                f"store {self.folder} was made with other parameters "
                f"({manifest.get('params')}); use another --store folder"
            )
        return manifest

    def write_manifest(self, extra: dict[str, Any]) -> dict[str, Any]:
        """Write the manifest (creating the folder), with ``extra`` such as R_max; return it.

        Call it when :meth:`read_manifest` found none: an existing manifest is replaced.
        """
        manifest = {"format": FORMAT, "params": self.params, **extra}
        atomic_write_json(self.manifest_path, manifest, make_parents=True)
        return manifest

    def chunk_path(self, start: int) -> Path:
        """File of the chunk starting at sample ``start``."""
        return self.folder / f"chunk_{start:010d}.npz"

    def save_chunk(self, start: int, results: SampleResults) -> None:
        """Write one chunk atomically."""
        buf = io.BytesIO()
        np.savez_compressed(buf, start=np.int64(start), **results.to_arrays())  # type: ignore[arg-type]
        atomic_write_bytes(self.chunk_path(start), buf.getvalue(), make_parents=True)

    def load_chunks(self) -> dict[int, SampleResults]:
        """Every saved chunk, by start sample.

        Raises:
            StoreError: A chunk file is corrupt (it is left in place).
        """
        out: dict[int, SampleResults] = {}
        for path in sorted(self.folder.glob("chunk_*.npz")):
            try:
                with np.load(path) as data:
                    start = int(data["start"])
                    out[start] = SampleResults.from_arrays(data)
            except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as e:
                raise StoreError(
                    f"resume file {path} is corrupt ({type(e).__name__}); delete that file "
                    "to recompute its chunk"
                ) from e
        return out
