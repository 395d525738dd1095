"""Compiled distances between sets of configurations: the graph's edges and loop membership.

Differences of full-turn joints are taken modulo ``2 pi`` (into ``[-pi, pi)``).
Cached on disk and stamped as :mod:`ftrobot.planning.locked_kernel` (see there
why the cache keyword is not spelled out).
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from ftrobot.kinematics.kernel_cache import BORROW, stamp_kernels

_DISK: dict[str, Any] = {"cache": True}
TWO_PI = 2.0 * math.pi


@nb.njit(nogil=True, error_model="numpy", **_DISK, **BORROW)
def _diff(a, b, wrap):
    d = a - b
    if wrap:
        d = (d + math.pi) % TWO_PI - math.pi
    return d


@nb.njit(nogil=True, error_model="numpy", **_DISK)
def edges_within(a, b, wraps, step):
    """Pairs ``(i, j)`` with ``|b_j - a_i|_inf <= step``, sorted by ``j`` then ``i``.

    Returns ``(src, dst, cost)`` with ``cost = |b_j - a_i|_2`` [rad].
    """
    n = a.shape[1]
    count = 0
    for j in range(b.shape[0]):
        for i in range(a.shape[0]):
            ok = True
            for f in range(n):
                if abs(_diff(b[j, f], a[i, f], wraps[f])) > step:
                    ok = False
                    break
            if ok:
                count += 1
    src = np.empty(count, dtype=np.int64)
    dst = np.empty(count, dtype=np.int64)
    cost = np.empty(count)
    c = 0
    for j in range(b.shape[0]):
        for i in range(a.shape[0]):
            ok = True
            s = 0.0
            for f in range(n):
                d = _diff(b[j, f], a[i, f], wraps[f])
                if abs(d) > step:
                    ok = False
                    break
                s += d * d
            if ok:
                src[c] = i
                dst[c] = j
                cost[c] = math.sqrt(s)
                c += 1
    return src, dst, cost


@nb.njit(nogil=True, error_model="numpy", **_DISK)
def nearest_distance(points, qs, wraps):
    """For each row of ``qs``, the least 2-norm distance to a row of ``points`` [rad]."""
    out = np.empty(qs.shape[0])
    n = qs.shape[1]
    for r in range(qs.shape[0]):
        best = np.inf
        for p in range(points.shape[0]):
            s = 0.0
            for f in range(n):
                d = _diff(qs[r, f], points[p, f], wraps[f])
                s += d * d
                if s >= best:
                    break
            if s < best:
                best = s
        out[r] = math.sqrt(best)
    return out


# Tie the on-disk caches to the other kernel sources (ftrobot.kinematics.kernel_cache).
stamp_kernels(globals())
