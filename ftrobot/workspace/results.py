"""Per-sample results of a volume run (:class:`SampleResults`), in sample order."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftrobot.jacobian.matrix import FloatArray
from ftrobot.workspace.classify import SampleArrays

IntArray = NDArray[np.int64]


@dataclass
class SampleResults:
    """Per-sample results of a volume run, in sample order.

    The fields are those of the kernel's :class:`~ftrobot.workspace.classify.SampleArrays`
    (:attr:`arrays`), in the same order (:data:`FIELDS`).

    Attributes:
        flags: Bit flags of :mod:`ftrobot.workspace.classify` (INSIDE, POS_DESIGN, ...).
        k_design: K at the configuration pose IK reached from the design point (NaN if not).
        k_any: K at the first configuration any attempt reached (NaN if none).
        kmin_path: Least K along the design-point IK path (NaN if not reached).
        crossed: 1 if that path crossed a K = 0 surface, 0 if not, -1 if unknown.
        iterations: IK steps spent on the sample.
    """

    flags: IntArray
    k_design: FloatArray
    k_any: FloatArray
    kmin_path: FloatArray
    crossed: IntArray
    iterations: IntArray

    @staticmethod
    def empty(count: int) -> SampleResults:
        """Arrays for ``count`` samples."""
        return SampleResults(
            flags=np.zeros(count, dtype=np.int64),
            k_design=np.full(count, np.nan),
            k_any=np.full(count, np.nan),
            kmin_path=np.full(count, np.nan),
            crossed=np.full(count, -1, dtype=np.int64),
            iterations=np.zeros(count, dtype=np.int64),
        )

    @property
    def arrays(self) -> SampleArrays:
        """The same arrays (not copies) as the kernel writes them (:class:`SampleArrays`)."""
        return SampleArrays(*(getattr(self, f) for f in FIELDS))

    @staticmethod
    def concatenate(parts: Sequence[SampleResults]) -> SampleResults:
        """Join chunks in order."""
        return SampleResults(*(np.concatenate([getattr(p, f) for p in parts]) for f in FIELDS))

    def head(self, count: int) -> SampleResults:
        """The first ``count`` samples (views, not copies)."""
        return SampleResults(*(getattr(self, f)[:count] for f in FIELDS))

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Arrays for storage: flags and counts compact, K at full precision (a resumed
        run must give the numbers of an uninterrupted one, bit for bit)."""
        return {
            "flags": self.flags.astype(np.int8),
            "k_design": self.k_design.astype(np.float64),
            "k_any": self.k_any.astype(np.float64),
            "kmin_path": self.kmin_path.astype(np.float64),
            "crossed": self.crossed.astype(np.int8),
            "iterations": self.iterations.astype(np.int32),
        }

    @staticmethod
    def from_arrays(arrays: Any) -> SampleResults:
        """Inverse of :meth:`to_arrays`."""
        return SampleResults(
            flags=np.asarray(arrays["flags"], dtype=np.int64),
            k_design=np.asarray(arrays["k_design"], dtype=float),
            k_any=np.asarray(arrays["k_any"], dtype=float),
            kmin_path=np.asarray(arrays["kmin_path"], dtype=float),
            crossed=np.asarray(arrays["crossed"], dtype=np.int64),
            iterations=np.asarray(arrays["iterations"], dtype=np.int64),
        )

    def __len__(self) -> int:
        return int(self.flags.shape[0])


#: The per-sample fields, in the order of :class:`SampleArrays`.
FIELDS = tuple(f.name for f in fields(SampleResults))
