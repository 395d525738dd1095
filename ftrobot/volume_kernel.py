"""The compiled per-sample kernel of the workspace volume estimate (Section III-D).

For each sample (a target position and orientation) it decides, with the
damped-least-squares IK of :func:`ftrobot.kernels.ik_solve`:

* whether the position is reachable (position IK from the design point,
  then from ``R`` random restarts),
* whether the pose is reachable (pose IK from the design point, then from
  the position-IK solution and ``R - 1`` random restarts),
* K (Eq. (3)) at the configuration that pose IK reached from the design
  point, at the first configuration any attempt reached, the least K along
  the design-point IK path, and whether that path crossed a K = 0 surface.

The design-point attempts use ``params``; the restarts use ``params_restart``
(by default longer steps and a quicker stagnation test, see
:data:`ftrobot.volumes.RESTART_IK`). The restarts decide only V_r and V_6d,
never which configuration the design-point IK reaches, so V_FT (in its
default reading) does not depend on them.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ftrobot.kernels import (
    CONVERGED,
    TASK,
    ik_solve,
    k_measure,
    new_ik_buffers,
    new_track_buffers,
)

INSIDE = 1
POS_DESIGN = 2
POS_ANY = 4
POSE_DESIGN = 8
POSE_ANY = 16


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _volume_range(
    lo,
    hi,
    positions,
    rotations,
    restarts,
    q_design,
    r_cut,
    chain,
    params,
    params_restart,
    k_row0,
    k_rows,
    track,
    out_flags,
    out_k_design,
    out_k_any,
    out_kmin_path,
    out_crossed,
    out_iters,
):
    n = chain.axes.shape[0]
    n_restarts = restarts.shape[1]
    buffers = new_ik_buffers(n)
    q = np.empty(n)
    q_pos = np.empty(n)
    kb = new_track_buffers(n)
    for s in range(lo, hi):
        out_k_design[s] = np.nan
        out_k_any[s] = np.nan
        out_kmin_path[s] = np.nan
        out_crossed[s] = -1
        out_iters[s] = 0
        tp = positions[s]
        if math.sqrt(tp[0] * tp[0] + tp[1] * tp[1] + tp[2] * tp[2]) > r_cut:
            out_flags[s] = 0
            continue
        flags = INSIDE
        tr = rotations[s]
        iters = 0
        # 3-D reachability: design point, then random restarts.
        for attempt in range(n_restarts + 1):
            for k in range(n):
                q[k] = q_design[k] if attempt == 0 else restarts[s, attempt - 1, k]
            st, it, _pe, _re, _km, _cr = ik_solve(
                q,
                0,
                tp,
                tr,
                chain,
                params if attempt == 0 else params_restart,
                buffers,
                0,
                k_row0,
                k_rows,
                kb,
            )
            iters += it
            if st == CONVERGED:
                flags |= POS_ANY
                if attempt == 0:
                    flags |= POS_DESIGN
                for k in range(n):
                    q_pos[k] = q[k]
                break
        if flags & POS_ANY:
            # 6-D reachability: design point (path watched), then the
            # position solution, then random restarts.
            for attempt in range(n_restarts + 1):
                for k in range(n):
                    if attempt == 0:
                        q[k] = q_design[k]
                    elif attempt == 1:
                        q[k] = q_pos[k]
                    else:
                        q[k] = restarts[s, attempt - 2, k]
                st, it, _pe, _re, kmin, crossed = ik_solve(
                    q,
                    1,
                    tp,
                    tr,
                    chain,
                    params if attempt == 0 else params_restart,
                    buffers,
                    track if attempt == 0 else 0,
                    k_row0,
                    k_rows,
                    kb,
                )
                iters += it
                if st == CONVERGED:
                    kq, _w = k_measure(buffers.jac, k_row0, k_rows, kb.a, kb.w, kb.u, kb.bt, kb.sig)
                    flags |= POSE_ANY
                    out_k_any[s] = kq
                    if attempt == 0:
                        flags |= POSE_DESIGN
                        out_k_design[s] = kq
                        out_kmin_path[s] = kmin
                        out_crossed[s] = crossed
                    break
        out_flags[s] = flags
        out_iters[s] = iters


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def volume_samples(
    positions,
    rotations,
    restarts,
    q_design,
    r_cut,
    chain,
    params,
    params_restart,
    k_row0,
    k_rows,
    track,
    out_flags,
    out_k_design,
    out_k_any,
    out_kmin_path,
    out_crossed,
    out_iters,
):
    """Classify every sample; see the module docstring. Writes the ``out_*`` arrays."""
    count = positions.shape[0]
    for t in nb.prange((count + TASK - 1) // TASK):
        _volume_range(
            t * TASK,
            min(count, (t + 1) * TASK),
            positions,
            rotations,
            restarts,
            q_design,
            r_cut,
            chain,
            params,
            params_restart,
            k_row0,
            k_rows,
            track,
            out_flags,
            out_k_design,
            out_k_any,
            out_kmin_path,
            out_crossed,
            out_iters,
        )
