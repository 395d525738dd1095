"""The loops and the volume run a design's screen-like stage made, kept on disk for its next stage.

In a screened sweep with ``--self-motion`` every stage of a design traces the
self-motion loops of its samples: the screen those of its ``screen_samples``,
each refining stage those of its count, the full stage those of all
``samples``. The samples of a stage are the first of every later stage's (one
stream, :func:`~ftrobot.workspace.sampling.workspace_samples`), and the loops
of a sample depend on nothing else. So a later stage takes the loops of the
earlier stage's samples as they were traced and traces only the rest
(:func:`~ftrobot.workspace.self_motion_volumes.trace_sample_loops`'s
``head``): the same rows, bit for bit, at the cost of the new samples.

Every stage also runs the IK of all ``samples`` for the volumes (V_r, V_6d,
V_FT), at the same options: the screen keeps that run (R_max, the wrist
reach and each sample's results, :class:`~ftrobot.workspace.analysis.VolumeRun`)
in the same folder, and the refining and full stages take it
(:func:`~ftrobot.workspace.analysis.analyze`'s ``volume_run``) instead of
running it again.

The cache is an optimisation and nothing else. A missing, unreadable or
mismatched file means the loops are traced again, and no row depends on
whether it was there (tested). Files are written atomically, one per design
(its latest stage's loops, ``ORDER-KEY-N.npz``, and its volume run,
``ORDER-KEY-vN.npz``), named by the order, a digest of the sweep's parameters
and of the code (:func:`sweep_key`) and the sample count; a design's files are
removed once its full measures are taken, and the folder, if the cache made
it, when the sweep has nothing pending (a folder that was there before stays). On a Dask cluster
each worker reads and writes the folder it is given: a folder the workers
share gives every stage its head; without one, a stage that misses the file
traces its loops, as without a cache.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ftrobot.exceptions import OutputPathError
from ftrobot.files import atomic_write_bytes

if TYPE_CHECKING:
    from ftrobot.sweep.run import SweepParams
    from ftrobot.workspace.analysis import VolumeRun
    from ftrobot.workspace.self_motion_volumes import LoopArrays

#: Parameters that set how many samples a stage takes or which designs get it,
#: not the loops of a sample: left out of the digest, so every stage shares it.
STAGE_COUNTS = ("samples", "screen_samples", "refine_samples", "alpha", "screen_angles")


#: The file that marks a cache folder the cache made itself (and so may remove).
MADE_HERE = ".ftrobot-loop-cache"


def sweep_key(params: SweepParams) -> str:
    """16 hex digits of what fixes each sample's loops: the parameters and the code.

    The sweep's parameters but the stage counts, ftrobot's version, the
    algorithm version and the digest of every kernel source
    (:func:`~ftrobot.kinematics.kernel_cache.sources_digest`): files traced by
    other code, even an edited working tree of the same version, are not read.
    """
    from ftrobot import __version__
    from ftrobot.kinematics.kernel_cache import sources_digest
    from ftrobot.workspace.analysis import ALGORITHM_VERSION

    data = {k: v for k, v in params.to_json().items() if k not in STAGE_COUNTS}
    data |= {
        "ftrobot": __version__,
        "algorithm_version": ALGORITHM_VERSION,
        "kernels": sources_digest(),
    }
    text = json.dumps(data, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class LoopCache:
    """The loop files of one sweep in ``folder`` (see the module docstring).

    Attributes:
        folder: Where the files are (made when the first is written).
        key: :func:`sweep_key` of the sweep's parameters.
    """

    folder: Path
    key: str

    @staticmethod
    def of_sweep(folder: str | Path, params: SweepParams) -> LoopCache:
        """The cache of a sweep with ``params`` in ``folder``."""
        return LoopCache(Path(folder), sweep_key(params))

    def path(self, order: str, samples: int) -> Path:
        """The file of ``order``'s loops at ``samples`` samples."""
        return self.folder / f"{order}-{self.key}-{samples}.npz"

    def volume_path(self, order: str, samples: int) -> Path:
        """The file of ``order``'s volume run at ``samples`` samples."""
        return self.folder / f"{order}-{self.key}-v{samples}.npz"

    def _make_folder(self) -> None:
        """Make the folder if it is missing, and mark it as the cache's own.

        :meth:`clear` removes only a folder the cache made (:data:`MADE_HERE`
        inside it): a folder that was there before, which the user may have
        made for it, stays.
        """
        try:
            self.folder.mkdir(parents=True)
        except FileExistsError:
            return
        with contextlib.suppress(OSError):
            (self.folder / MADE_HERE).touch()

    def _files(self, order: str) -> list[tuple[int, Path]]:
        out = []
        for p in self.folder.glob(f"{order}-{self.key}-*.npz"):
            count = p.name[: -len(".npz")].rsplit("-", 1)[-1]
            if count.isdigit():
                out.append((int(count), p))
        return sorted(out)

    def head(self, order: str, samples: int, loops: int, n: int) -> LoopArrays | None:
        """The loops of ``order``'s first samples from its latest earlier stage, or ``None``.

        The file of most samples, at most ``samples``; ``None`` when there is
        none or it cannot be read as :class:`LoopArrays` of ``loops`` loops
        of ``n`` joints (the caller then traces every loop).
        """
        from ftrobot.workspace.self_motion_volumes import loop_arrays_from

        usable = [(c, p) for c, p in self._files(order) if c <= samples]
        if not usable:
            return None
        count, path = usable[-1]
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {name: data[name] for name in data.files}
            return loop_arrays_from(arrays, count, loops, n)
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
            return None

    def keep(self, order: str, loops: LoopArrays) -> None:
        """Write ``order``'s loops (atomically) and remove its files of fewer samples.

        A folder that cannot be written is skipped: the next stage then traces
        its loops again.
        """
        count = len(loops.stop)
        buf = io.BytesIO()
        np.savez_compressed(buf, **loops._asdict())
        try:
            self._make_folder()
            atomic_write_bytes(self.path(order, count), buf.getvalue())
        except (OSError, OutputPathError):
            return
        for c, p in self._files(order):
            if c != count:
                with contextlib.suppress(OSError):
                    p.unlink()

    def volume_run(self, order: str, samples: int) -> VolumeRun | None:
        """``order``'s volume run at ``samples`` samples, or ``None``.

        ``None`` when there is no such file or it cannot be read as one: every
        per-sample field 1-D of ``samples`` entries, a valid reach, a wrist
        reach of two values or none (the caller then runs the volumes).
        """
        from ftrobot.exceptions import FileFormatError
        from ftrobot.workspace.analysis import VolumeRun
        from ftrobot.workspace.reach import ReachResult, WristReach
        from ftrobot.workspace.results import FIELDS, SampleResults

        path = self.volume_path(order, samples)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {name: data[name] for name in data.files}
            if any(arrays[f].shape != (samples,) for f in FIELDS):
                return None
            results = SampleResults.from_arrays(arrays)
            reach = ReachResult.from_dict(json.loads(str(arrays["reach"])))
            wrist_values = np.asarray(arrays["wrist"], dtype=float)
            if wrist_values.shape not in ((0,), (2,)):
                return None
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, FileFormatError):
            return None
        wrist = WristReach(*map(float, wrist_values)) if len(wrist_values) else None
        return VolumeRun(reach, wrist, results)

    def keep_volume_run(self, order: str, run: VolumeRun) -> None:
        """Write ``order``'s volume run (atomically); a folder that cannot be written is skipped."""
        wrist = [] if run.wrist is None else [run.wrist.last, run.wrist.second_last]
        buf = io.BytesIO()
        np.savez_compressed(
            buf,
            reach=np.array(json.dumps(run.reach.to_dict())),
            wrist=np.array(wrist, dtype=float),
            **run.results.to_arrays(),  # type: ignore[arg-type]
        )
        try:
            self._make_folder()
            atomic_write_bytes(self.volume_path(order, len(run.results)), buf.getvalue())
        except (OSError, OutputPathError):
            return

    def discard(self, order: str) -> None:
        """Remove every file of ``order``: its loops and its volume runs."""
        for p in self.folder.glob(f"{order}-{self.key}-*.npz"):
            with contextlib.suppress(OSError):
                p.unlink()

    def prune(self, keep: set[str]) -> None:
        """Remove the files of every order not in ``keep`` (one listing of the folder)."""
        for p in self.folder.glob(f"*-{self.key}-*.npz"):
            if p.name.split("-", 1)[0] not in keep:
                with contextlib.suppress(OSError):
                    p.unlink()

    def clear(self) -> None:
        """Remove every file of this sweep, and the folder if the cache made it and it is empty.

        Also the temporary files of writes that an interrupted worker left.
        """
        for pattern in (f"*-{self.key}-*.npz", f".*-{self.key}-*.npz.*.tmp"):
            for p in self.folder.glob(pattern):
                with contextlib.suppress(OSError):
                    p.unlink()
        marker = self.folder / MADE_HERE
        if marker.is_file() and [p.name for p in self.folder.iterdir()] == [MADE_HERE]:
            with contextlib.suppress(OSError):
                marker.unlink()
                self.folder.rmdir()


@dataclass(frozen=True)
class DesignLoops:
    """One design's entry in a :class:`LoopCache`: what a stage reads and writes."""

    cache: LoopCache
    order: str

    def head(self, samples: int, loops: int, n: int) -> LoopArrays | None:
        """:meth:`LoopCache.head` of this design."""
        return self.cache.head(self.order, samples, loops, n)

    def keep(self, loops: LoopArrays) -> None:
        """:meth:`LoopCache.keep` of this design."""
        self.cache.keep(self.order, loops)

    def volume_run(self, samples: int) -> VolumeRun | None:
        """:meth:`LoopCache.volume_run` of this design."""
        return self.cache.volume_run(self.order, samples)

    def keep_volume_run(self, run: VolumeRun) -> None:
        """:meth:`LoopCache.keep_volume_run` of this design."""
        self.cache.keep_volume_run(self.order, run)

    def discard(self) -> None:
        """:meth:`LoopCache.discard` of this design."""
        self.cache.discard(self.order)


__all__ = ["MADE_HERE", "STAGE_COUNTS", "DesignLoops", "LoopCache", "sweep_key"]
