"""Histograms of K (Eq. (3)) on fixed bins, so that arms compare bin for bin."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ftrobot.jacobian.matrix import FloatArray

#: Fixed histogram edges for K, in K's own units (1-2-5 steps). The first bin
#: ``[0, 1e-6)`` is "K = 0" (the default ``k_floor``); K above the last edge is
#: counted in the last bin.
K_BINS: tuple[float, ...] = (0.0, 1e-6, 1e-3, 2e-3, 5e-3, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5)


@dataclass(frozen=True)
class KHistogram:
    """Counts of K on :data:`K_BINS` (``len(counts) == len(bins) - 1``)."""

    bins: tuple[float, ...]
    counts: tuple[int, ...]

    @staticmethod
    def of(k: FloatArray, bins: Sequence[float] = K_BINS) -> KHistogram:
        """Histogram of the finite values of ``k`` (values above the last edge go last)."""
        vals = np.asarray(k, dtype=float)
        vals = np.clip(vals[np.isfinite(vals)], bins[0], bins[-1])
        counts, _ = np.histogram(vals, bins=np.asarray(bins, dtype=float))
        return KHistogram(tuple(float(b) for b in bins), tuple(int(c) for c in counts))

    @property
    def total(self) -> int:
        """Number of values counted."""
        return sum(self.counts)

    def fractions(self) -> FloatArray:
        """Counts over the total (zeros when empty)."""
        c = np.asarray(self.counts, dtype=float)
        return c / c.sum() if c.sum() > 0 else c

    def to_dict(self) -> dict[str, Any]:
        """``{"bins": [...], "counts": [...]}``."""
        return {"bins": list(self.bins), "counts": list(self.counts)}
