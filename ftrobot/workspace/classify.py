"""The compiled per-sample kernel of the workspace volume estimate (Section III-D).

For each sample (a target position and orientation) it decides, with the
damped-least-squares IK of :func:`ftrobot.kinematics.kernels.ik_solve`:

* whether the position is reachable (position IK from the design point,
  then from ``R`` random restarts),
* whether the pose is reachable (pose IK from the design point, then from
  the position-IK solution and ``R - 1`` random restarts),
* K (Eq. (3)) at the configuration that pose IK reached from the design
  point, at the first configuration any attempt reached, the least K along
  the design-point IK path, and whether that path crossed a K = 0 surface.

Before any pose IK, :func:`wrist_unreachable` checks two necessary conditions
of pose reachability (the wrist test); a sample that fails them is not
reachable in 6-D and no pose IK is run for it.

The design-point attempts use ``params``; the restarts use ``params_restart``
(by default longer steps and a quicker stagnation test, see
:data:`ftrobot.workspace.volumes.RESTART_IK`). The restarts decide only V_r and V_6d,
never which configuration the design-point IK reaches, so V_FT (in its
default reading) does not depend on them.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ftrobot.kinematics.kernels import (
    CONVERGED,
    TASK,
    ik_solve,
    k_measure,
    new_ik_buffers,
    new_track_buffers,
    project_limits,
    track_start,
)

INSIDE = 1
POS_DESIGN = 2
POS_ANY = 4
POSE_DESIGN = 8
POSE_ANY = 16
WRIST_CUT = 32  # pose proven unreachable by the wrist test; no pose IK was run


@nb.njit(cache=True, nogil=True, error_model="numpy")
def wrist_unreachable(tp, tr, chain, cut_last, cut_second):
    """True when no configuration reaches the tip pose ``(tp, tr)``: the wrist test.

    The origin ``O_n`` of the last joint lies on that joint's axis, so it does
    not move with the last joint: a pose puts it at ``O_n = p - Q t_tip`` with
    ``Q = R rot_tip^T``. Beyond ``cut_last`` (the reach of ``O_n``) the pose is
    unreachable. The origin of joint n - 1 then lies on a circle about the last
    axis ``Q k`` through ``O_n`` (the last joint's angle is free); if even its
    point nearest the base is beyond ``cut_second`` (the reach of that origin),
    the pose is unreachable too. Both are necessary conditions, so a pose
    reachable by IK always passes (``tests/test_volumes.py`` checks that the
    flags are the same with the test on and off).
    """
    rot, trans, axes = chain.rot, chain.trans, chain.axes
    n = axes.shape[0]
    rt, tt = rot[n], trans[n]
    k = axes[n - 1]
    # O_n = p - Q t_tip and the last axis a = Q k, with Q = R rot_tip^T (scalars:
    # this runs once per sample)
    o0, o1, o2 = tp[0], tp[1], tp[2]
    a0 = a1 = a2 = 0.0
    for j in range(3):
        q0j = tr[0, 0] * rt[j, 0] + tr[0, 1] * rt[j, 1] + tr[0, 2] * rt[j, 2]
        q1j = tr[1, 0] * rt[j, 0] + tr[1, 1] * rt[j, 1] + tr[1, 2] * rt[j, 2]
        q2j = tr[2, 0] * rt[j, 0] + tr[2, 1] * rt[j, 1] + tr[2, 2] * rt[j, 2]
        o0 -= q0j * tt[j]
        o1 -= q1j * tt[j]
        o2 -= q2j * tt[j]
        a0 += q0j * k[j]
        a1 += q1j * k[j]
        a2 += q2j * k[j]
    if o0 * o0 + o1 * o1 + o2 * o2 > cut_last * cut_last:
        return True
    if not math.isfinite(cut_second) or n < 3:
        return False
    # joint n - 1's origin: O_n - Q Rot(k, -q_n) v, v = rot_n^T t_n (last joint placement)
    rp, tn = rot[n - 1], trans[n - 1]
    v0 = rp[0, 0] * tn[0] + rp[1, 0] * tn[1] + rp[2, 0] * tn[2]
    v1 = rp[0, 1] * tn[0] + rp[1, 1] * tn[1] + rp[2, 1] * tn[2]
    v2 = rp[0, 2] * tn[0] + rp[1, 2] * tn[1] + rp[2, 2] * tn[2]
    vk = v0 * k[0] + v1 * k[1] + v2 * k[2]
    rho2 = max(v0 * v0 + v1 * v1 + v2 * v2 - vk * vk, 0.0)
    # a circle of radius rho about the axis a through C = O_n - vk a
    cx, cy, cz = o0 - vk * a0, o1 - vk * a1, o2 - vk * a2
    c_sq = cx * cx + cy * cy + cz * cz
    ca = cx * a0 + cy * a1 + cz * a2
    d2_min = c_sq + rho2 - 2.0 * math.sqrt(rho2 * max(c_sq - ca * ca, 0.0))
    return d2_min > cut_second * cut_second


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _volume_range(
    lo,
    hi,
    positions,
    rotations,
    restarts,
    q_design,
    r_cut,
    wrist_cut,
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
    if track:
        for k in range(n):
            q[k] = q_design[k]
        project_limits(q, chain.lower, chain.upper, chain.wraps)
        track_start(q, chain, k_row0, k_rows, buffers, kb)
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
        if flags & POS_ANY and wrist_unreachable(tp, tr, chain, wrist_cut[0], wrist_cut[1]):
            flags |= WRIST_CUT
        elif flags & POS_ANY:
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
                    2 if (track and attempt == 0) else 0,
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
    wrist_cut,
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
            wrist_cut,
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
