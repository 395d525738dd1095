"""The compiled box test of traced loops: does some kept configuration of a loop lie in B?

The optimiser's inner loop (:mod:`ftrobot.failure.pose_ftw`) asks this of
every loop of every sample for each candidate box, so it is a small numba
kernel with an early exit per configuration (the first joint outside its side
ends the test of that configuration; the first configuration inside ends the
loop's).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ftrobot.kinematics.kernel_cache import BORROW, stamp_kernels

#: numba's on-disk cache, by name so this file stays outside the shared kernel
#: stamp (:mod:`ftrobot.failure.loop_points` says why).
_CACHE = True


@nb.njit(cache=_CACHE, nogil=True, error_model="numpy", **BORROW)
def loops_in_box(q, count, active, lower, width, wraps, tol, out):
    """Per loop: one of its first ``count`` configurations lies in the box, into ``out``.

    Args:
        q (np.ndarray): ``loops x points x n`` configurations [rad] (float32).
        count (np.ndarray): Configurations kept per loop.
        active (np.ndarray): Loops to test (the others get False).
        lower (np.ndarray): ``a_f`` [rad].
        width (np.ndarray): ``b_f - a_f`` [rad] (``>= 2 pi``: the whole circle).
        wraps (np.ndarray): Full-turn joints (compared modulo 2 pi).
        tol (float): Slack [rad] on each side (the float32 rounding of ``q``).
        out (np.ndarray): Bool per loop, written.
    """
    two_pi = 2.0 * math.pi
    n = q.shape[2]
    for ell in range(q.shape[0]):
        out[ell] = False
        if not active[ell]:
            continue
        for k in range(count[ell]):
            inside = True
            for i in range(n):
                w = width[i]
                if wraps[i] and w >= two_pi:
                    continue
                d = np.float64(q[ell, k, i]) - lower[i]
                if wraps[i]:
                    d -= two_pi * math.floor(d / two_pi)
                    if d > w + tol and d < two_pi - tol:
                        inside = False
                        break
                elif d < -tol or d > w + tol:
                    inside = False
                    break
            if inside:
                out[ell] = True
                break


def in_box(
    q: np.ndarray,
    count: np.ndarray,
    active: np.ndarray,
    lower: np.ndarray,
    width: np.ndarray,
    wraps: np.ndarray,
    tol: float,
) -> np.ndarray:
    """:func:`loops_in_box` into a new array."""
    out = np.zeros(q.shape[0], np.bool_)
    loops_in_box(
        q,
        count,
        np.ascontiguousarray(active, np.bool_),
        np.ascontiguousarray(lower, float),
        np.ascontiguousarray(width, float),
        np.ascontiguousarray(wraps, np.bool_),
        float(tol),
        out,
    )
    return out


__all__ = ["in_box", "loops_in_box"]

# Tie the on-disk caches to every kernel source (ftrobot.kinematics.kernel_cache).
stamp_kernels(globals())
