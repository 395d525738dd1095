"""Compiled (numba) kernels: FK, Jacobian, K and damped-least-squares IK.

Every kernel works on the arrays of :class:`ftrobot.kinematics.chain.Chain` and on
buffers allocated once per sample, so the IK inner loop allocates nothing.
They are checked against Pinocchio in ``tests/test_batch.py``.

Conventions: the Jacobian is ``[v; w]`` (6 x n) at the tip point in the base
frame's axes (Pinocchio's ``LOCAL_WORLD_ALIGNED``); orientation errors are
``log3(R_target R^T)`` in the base frame.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np


class IKBuffers(NamedTuple):
    """Scratch arrays of one IK solve (see :func:`new_ik_buffers`), reused across solves."""

    p: np.ndarray
    r: np.ndarray
    jac: np.ndarray
    p2: np.ndarray
    r2: np.ndarray
    jac2: np.ndarray
    q2: np.ndarray
    e: np.ndarray
    e2: np.ndarray
    a: np.ndarray
    y: np.ndarray
    dq: np.ndarray


@nb.njit(cache=True, nogil=True, error_model="numpy")
def new_ik_buffers(n):
    """Allocate :class:`IKBuffers` for an n-joint arm."""
    return IKBuffers(
        np.empty(3),
        np.empty((3, 3)),
        np.empty((6, n)),
        np.empty(3),
        np.empty((3, 3)),
        np.empty((6, n)),
        np.empty(n),
        np.zeros(6),
        np.zeros(6),
        np.empty((6, 6)),
        np.empty(6),
        np.empty(n),
    )


class TrackBuffers(NamedTuple):
    """Scratch arrays for K and determinant tracking (see :func:`new_track_buffers`)."""

    a: np.ndarray
    w: np.ndarray
    u: np.ndarray
    bt: np.ndarray
    sig: np.ndarray
    work: np.ndarray
    signs: np.ndarray
    signs0: np.ndarray
    k0: np.ndarray


@nb.njit(cache=True, nogil=True, error_model="numpy")
def new_track_buffers(n):
    """Allocate :class:`TrackBuffers` for an n-joint arm."""
    return TrackBuffers(
        np.empty((6, 6)),
        np.empty(6),
        np.empty((6, 6)),
        np.empty(6),
        np.empty(n),
        np.empty((6, 6)),
        np.empty(n, np.int64),
        np.empty(n, np.int64),
        np.empty(1),
    )


@nb.njit(cache=True, nogil=True, error_model="numpy")
def track_start(q, chain, k_row0, k_rows, buffers, kb):
    """K and the post-failure determinant signs at ``q`` into ``kb`` (for ``track`` = 2).

    Many solves from the same start (the design point) then share them.
    """
    fk_jac(q, chain.rot, chain.trans, chain.axes, chain.kinds, buffers.r, buffers.p, buffers.jac)
    kb.k0[0], _w = k_measure(buffers.jac, k_row0, k_rows, kb.a, kb.w, kb.u, kb.bt, kb.sig)
    if k_rows == chain.axes.shape[0] - 1:
        _minor_signs_rows(buffers.jac, k_row0, k_rows, kb.work, kb.signs0)


# IK status codes
CONVERGED = 0
MAX_ITERATIONS = 1
STAGNATED = 2


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _placement(r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz, m, t):
    """``T @ placement`` for T = (R, p) kept in scalars."""
    tx, ty, tz = t[0], t[1], t[2]
    px, py, pz = (
        px + r00 * tx + r01 * ty + r02 * tz,
        py + r10 * tx + r11 * ty + r12 * tz,
        pz + r20 * tx + r21 * ty + r22 * tz,
    )
    a00 = r00 * m[0, 0] + r01 * m[1, 0] + r02 * m[2, 0]
    a01 = r00 * m[0, 1] + r01 * m[1, 1] + r02 * m[2, 1]
    a02 = r00 * m[0, 2] + r01 * m[1, 2] + r02 * m[2, 2]
    a10 = r10 * m[0, 0] + r11 * m[1, 0] + r12 * m[2, 0]
    a11 = r10 * m[0, 1] + r11 * m[1, 1] + r12 * m[2, 1]
    a12 = r10 * m[0, 2] + r11 * m[1, 2] + r12 * m[2, 2]
    a20 = r20 * m[0, 0] + r21 * m[1, 0] + r22 * m[2, 0]
    a21 = r20 * m[0, 1] + r21 * m[1, 1] + r22 * m[2, 1]
    a22 = r20 * m[0, 2] + r21 * m[1, 2] + r22 * m[2, 2]
    return a00, a01, a02, a10, a11, a12, a20, a21, a22, px, py, pz


# fdlibm's split of pi/2 and its minimax kernels of sin and cos on [-pi/4, pi/4].
_PIO2_HI = 1.57079632673412561417e00
_PIO2_LO = 6.07710050650619224932e-11
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def sincos(x):
    """``(cos x, sin x)`` for joint angles (|x| below about 1e6), to 5e-16 of libm.

    One range reduction by pi/2, two short polynomials and a branch-free choice
    of quadrant: about twice as fast as separate ``math.cos`` and ``math.sin``
    (seven pairs: 0.12 against 0.24 us here). Checked against numpy in
    ``tests/test_batch.py``.
    """
    j = math.floor(x * 0.63661977236758134308 + 0.5)
    r = (x - j * _PIO2_HI) - j * _PIO2_LO
    z = r * r
    sr = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    cr = 1.0 - 0.5 * z + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    k = int(j) & 3
    # quadrant k: (cos, sin) = (cr, sr), (-sr, cr), (-cr, -sr), (sr, -cr)
    odd = k & 1
    c = sr if odd else cr
    s = cr if odd else sr
    return (1.0 - 2.0 * (((k + 1) >> 1) & 1)) * c, (1.0 - 2.0 * (k >> 1)) * s


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _joint(r00, r01, r02, r10, r11, r12, r20, r21, r22, kind, k, angle):
    """``R @ Rot(axis, angle)``; kind 0/1/2 is the x/y/z axis, 3 a general unit axis ``k``."""
    c, s = sincos(angle)
    if kind == 2:
        return (
            c * r00 + s * r01,
            -s * r00 + c * r01,
            r02,
            c * r10 + s * r11,
            -s * r10 + c * r11,
            r12,
            c * r20 + s * r21,
            -s * r20 + c * r21,
            r22,
        )
    if kind == 0:
        return (
            r00,
            c * r01 + s * r02,
            -s * r01 + c * r02,
            r10,
            c * r11 + s * r12,
            -s * r11 + c * r12,
            r20,
            c * r21 + s * r22,
            -s * r21 + c * r22,
        )
    if kind == 1:
        return (
            c * r00 - s * r02,
            r01,
            s * r00 + c * r02,
            c * r10 - s * r12,
            r11,
            s * r10 + c * r12,
            c * r20 - s * r22,
            r21,
            s * r20 + c * r22,
        )
    kx, ky, kz = k[0], k[1], k[2]
    v = 1.0 - c
    b00 = c + kx * kx * v
    b01 = kx * ky * v - kz * s
    b02 = kx * kz * v + ky * s
    b10 = ky * kx * v + kz * s
    b11 = c + ky * ky * v
    b12 = ky * kz * v - kx * s
    b20 = kz * kx * v - ky * s
    b21 = kz * ky * v + kx * s
    b22 = c + kz * kz * v
    return (
        r00 * b00 + r01 * b10 + r02 * b20,
        r00 * b01 + r01 * b11 + r02 * b21,
        r00 * b02 + r01 * b12 + r02 * b22,
        r10 * b00 + r11 * b10 + r12 * b20,
        r10 * b01 + r11 * b11 + r12 * b21,
        r10 * b02 + r11 * b12 + r12 * b22,
        r20 * b00 + r21 * b10 + r22 * b20,
        r20 * b01 + r21 * b11 + r22 * b21,
        r20 * b02 + r21 * b12 + r22 * b22,
    )


@nb.njit(cache=True, nogil=True, error_model="numpy")
def fk_jac(q, rot, trans, axes, kinds, out_r, out_p, jac):
    """Tip pose (``out_r``, ``out_p``) and 6 x n Jacobian ``jac`` at ``q``; no allocation."""
    n = axes.shape[0]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    px, py, pz = 0.0, 0.0, 0.0
    for i in range(n):
        r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz = _placement(
            r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz, rot[i], trans[i]
        )
        kx, ky, kz = axes[i, 0], axes[i, 1], axes[i, 2]
        jac[3, i] = r00 * kx + r01 * ky + r02 * kz  # world axis, joint origin for now
        jac[4, i] = r10 * kx + r11 * ky + r12 * kz
        jac[5, i] = r20 * kx + r21 * ky + r22 * kz
        jac[0, i] = px
        jac[1, i] = py
        jac[2, i] = pz
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = _joint(
            r00, r01, r02, r10, r11, r12, r20, r21, r22, kinds[i], axes[i], q[i]
        )
    r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz = _placement(
        r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz, rot[n], trans[n]
    )
    out_p[0], out_p[1], out_p[2] = px, py, pz
    out_r[0, 0], out_r[0, 1], out_r[0, 2] = r00, r01, r02
    out_r[1, 0], out_r[1, 1], out_r[1, 2] = r10, r11, r12
    out_r[2, 0], out_r[2, 1], out_r[2, 2] = r20, r21, r22
    for i in range(n):
        dx, dy, dz = px - jac[0, i], py - jac[1, i], pz - jac[2, i]
        wx, wy, wz = jac[3, i], jac[4, i], jac[5, i]
        jac[0, i] = wy * dz - wz * dy
        jac[1, i] = wz * dx - wx * dz
        jac[2, i] = wx * dy - wy * dx


@nb.njit(cache=True, nogil=True, error_model="numpy")
def fk_position(q, rot, trans, axes, kinds, out_p):
    """Tip position only."""
    n = axes.shape[0]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    px, py, pz = 0.0, 0.0, 0.0
    for i in range(n):
        r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz = _placement(
            r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz, rot[i], trans[i]
        )
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = _joint(
            r00, r01, r02, r10, r11, r12, r20, r21, r22, kinds[i], axes[i], q[i]
        )
    t = trans[n]
    out_p[0] = px + r00 * t[0] + r01 * t[1] + r02 * t[2]
    out_p[1] = py + r10 * t[0] + r11 * t[1] + r12 * t[2]
    out_p[2] = pz + r20 * t[0] + r21 * t[1] + r22 * t[2]


@nb.njit(cache=True, nogil=True, error_model="numpy")
def log3_error(rt, r, out, offset):
    """``out[offset:offset+3] = log3(rt @ r.T)``; returns the angle [rad]."""
    # m = rt @ r^T
    m00 = rt[0, 0] * r[0, 0] + rt[0, 1] * r[0, 1] + rt[0, 2] * r[0, 2]
    m01 = rt[0, 0] * r[1, 0] + rt[0, 1] * r[1, 1] + rt[0, 2] * r[1, 2]
    m02 = rt[0, 0] * r[2, 0] + rt[0, 1] * r[2, 1] + rt[0, 2] * r[2, 2]
    m10 = rt[1, 0] * r[0, 0] + rt[1, 1] * r[0, 1] + rt[1, 2] * r[0, 2]
    m11 = rt[1, 0] * r[1, 0] + rt[1, 1] * r[1, 1] + rt[1, 2] * r[1, 2]
    m12 = rt[1, 0] * r[2, 0] + rt[1, 1] * r[2, 1] + rt[1, 2] * r[2, 2]
    m20 = rt[2, 0] * r[0, 0] + rt[2, 1] * r[0, 1] + rt[2, 2] * r[0, 2]
    m21 = rt[2, 0] * r[1, 0] + rt[2, 1] * r[1, 1] + rt[2, 2] * r[1, 2]
    m22 = rt[2, 0] * r[2, 0] + rt[2, 1] * r[2, 1] + rt[2, 2] * r[2, 2]
    ax, ay, az = m21 - m12, m02 - m20, m10 - m01
    cos_t = 0.5 * (m00 + m11 + m22 - 1.0)
    sin2 = 0.5 * math.sqrt(ax * ax + ay * ay + az * az)  # sin(theta)
    theta = math.atan2(sin2, cos_t)
    if theta < 1e-6:
        f = 0.5 + theta * theta / 12.0
        out[offset], out[offset + 1], out[offset + 2] = f * ax, f * ay, f * az
    elif theta < math.pi - 1e-4:
        f = 0.5 * theta / sin2
        out[offset], out[offset + 1], out[offset + 2] = f * ax, f * ay, f * az
    else:
        # near pi: axis from the symmetric part
        xx = max(0.0, (m00 + 1.0) / 2.0)
        yy = max(0.0, (m11 + 1.0) / 2.0)
        zz = max(0.0, (m22 + 1.0) / 2.0)
        ux, uy, uz = math.sqrt(xx), math.sqrt(yy), math.sqrt(zz)
        if ux >= uy and ux >= uz:
            uy = math.copysign(uy, m01 + m10)
            uz = math.copysign(uz, m02 + m20)
            if ax < 0:
                ux, uy, uz = -ux, -uy, -uz
        elif uy >= uz:
            ux = math.copysign(ux, m01 + m10)
            uz = math.copysign(uz, m12 + m21)
            if ay < 0:
                ux, uy, uz = -ux, -uy, -uz
        else:
            ux = math.copysign(ux, m02 + m20)
            uy = math.copysign(uy, m12 + m21)
            if az < 0:
                ux, uy, uz = -ux, -uy, -uz
        norm = math.sqrt(ux * ux + uy * uy + uz * uz)
        out[offset] = theta * ux / norm
        out[offset + 1] = theta * uy / norm
        out[offset + 2] = theta * uz / norm
    return theta


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _sym_eig(a, w, u):
    """Cyclic Jacobi: eigenvalues ``w`` (ascending) and eigenvectors ``u`` (columns) of ``a``.

    ``a`` is overwritten. Small (m <= 6) symmetric matrices only.
    """
    m = a.shape[0]
    for i in range(m):
        for j in range(m):
            u[i, j] = 1.0 if i == j else 0.0
    scale = 0.0
    for i in range(m):
        for j in range(m):
            scale += a[i, j] * a[i, j]
    for _sweep in range(30):
        rotated = False
        for p in range(m - 1):
            for r in range(p + 1, m):
                apr = a[p, r]
                if abs(apr) <= 1e-15 * math.sqrt(scale):
                    continue
                rotated = True
                theta = (a[r, r] - a[p, p]) / (2.0 * apr)
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(m):
                    akp, akr = a[k, p], a[k, r]
                    a[k, p] = c * akp - s * akr
                    a[k, r] = s * akp + c * akr
                for k in range(m):
                    apk, ark = a[p, k], a[r, k]
                    a[p, k] = c * apk - s * ark
                    a[r, k] = s * apk + c * ark
                for k in range(m):
                    ukp, ukr = u[k, p], u[k, r]
                    u[k, p] = c * ukp - s * ukr
                    u[k, r] = s * ukp + c * ukr
        if not rotated:
            break
    for i in range(m):
        w[i] = a[i, i]
    # sort ascending (insertion sort, swapping eigenvector columns)
    for i in range(1, m):
        j = i
        while j > 0 and w[j - 1] > w[j]:
            w[j - 1], w[j] = w[j], w[j - 1]
            for k in range(m):
                u[k, j - 1], u[k, j] = u[k, j], u[k, j - 1]
            j -= 1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _lowest_after_rank_one(w, bt, bnorm2):
    """Least eigenvalue of ``diag(w) - bt bt^T`` (``w`` ascending): the secular equation.

    The root ``mu < w[0]`` of ``1 = psi(mu) = sum_k bt_k^2 / (w_k - mu)`` is found
    with the rational model ``psi ~ p + q / (w[0] - mu)`` matched to ``psi`` and
    ``psi'`` at the current point (Bunch, Nielsen and Sorensen), which converges
    monotonically from the left; bisection on ``[w[0] - |b|^2, w[0]]`` guards it.
    """
    m = w.shape[0]
    lam1 = w[0]
    lo = lam1 - bnorm2
    hi = lam1
    if bnorm2 <= 0.0:
        return lam1
    tol = 1e-15 * (abs(lam1) + bnorm2)
    mu = lo
    for _it in range(100):
        psi = 0.0
        dpsi = 0.0
        for k in range(m):
            d = w[k] - mu
            if d <= 0.0:
                psi = np.inf
                break
            t = bt[k] * bt[k] / d
            psi += t
            dpsi += t / d
        f = 1.0 - psi
        if f == 0.0:
            return mu
        if f > 0.0:
            lo = mu
        else:
            hi = mu
        if hi - lo <= tol:
            break
        nxt = np.nan
        if np.isfinite(psi):
            d1 = lam1 - mu
            q = dpsi * d1 * d1
            p = psi - dpsi * d1
            if p < 1.0:
                nxt = lam1 - q / (1.0 - p)
        if not (lo < nxt < hi):
            nxt = 0.5 * (lo + hi)
        if abs(nxt - mu) <= tol:
            return nxt
        mu = nxt
    return 0.5 * (lo + hi)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def k_measure(jac, row0, rows, a, w, u, bt, sig):
    """K of Eq. (3) for rows ``row0 .. row0+rows-1`` of ``jac``; ``sig[f]`` gets ^f sigma_m.

    Uses ``^f J ^f J^T = J J^T - j_f j_f^T``: one symmetric eigen-decomposition
    of ``J J^T`` and a rank-one secular equation per failed joint.
    Returns ``(K, worst joint (0-based))``.
    """
    n = jac.shape[1]
    m = rows
    for i in range(m):
        for j in range(i, m):
            s = 0.0
            for k in range(n):
                s += jac[row0 + i, k] * jac[row0 + j, k]
            a[i, j] = s
            a[j, i] = s
    _sym_eig(a[:m, :m], w[:m], u[:m, :m])
    best = np.inf
    worst = 0
    for f in range(n):
        b2 = 0.0
        for i in range(m):
            s = 0.0
            for k in range(m):
                s += u[k, i] * jac[row0 + k, f]
            bt[i] = s
            b2 += jac[row0 + i, f] * jac[row0 + i, f]
        lam = _lowest_after_rank_one(w[:m], bt[:m], b2)
        val = math.sqrt(lam) if lam > 0.0 else 0.0
        sig[f] = val
        if val < best:
            best = val
            worst = f
    return best, worst


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _minor_signs_rows(jac, row0, m, work, signs):
    """Signs of the n determinants of the m x m post-failure Jacobians (n = m + 1).

    ``det(^fJ)`` changes sign exactly where ``^f sigma_m`` passes through zero.
    """
    n = jac.shape[1]
    for f in range(n):
        c = 0
        for k in range(n):
            if k == f:
                continue
            for i in range(m):
                work[i, c] = jac[row0 + i, k]
            c += 1
        det = 1.0
        for col in range(m):
            piv = col
            best = abs(work[col, col])
            for r in range(col + 1, m):
                if abs(work[r, col]) > best:
                    best = abs(work[r, col])
                    piv = r
            if best == 0.0:
                det = 0.0
                break
            if piv != col:
                for k in range(m):
                    work[col, k], work[piv, k] = work[piv, k], work[col, k]
                det = -det
            det *= work[col, col]
            for r in range(col + 1, m):
                factor = work[r, col] / work[col, col]
                for k in range(col + 1, m):
                    work[r, k] -= factor * work[col, k]
        signs[f] = 1 if det > 0 else (-1 if det < 0 else 0)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def project_limits(q, lower, upper, wraps):
    """Bring ``q`` within the limits in place; values within them are unchanged.

    Full-turn joints wrap by multiples of 2 pi into ``[lower, lower + 2 pi)``,
    the others clamp (the same rule as :meth:`ftrobot.arm.model.ArmModel.clip_to_limits`).
    """
    two_pi = 2.0 * math.pi
    for i in range(q.shape[0]):
        if wraps[i]:
            if q[i] < lower[i] or q[i] > upper[i]:
                q[i] = lower[i] + (q[i] - lower[i]) % two_pi
        elif q[i] < lower[i]:
            q[i] = lower[i]
        elif q[i] > upper[i]:
            q[i] = upper[i]


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _error(pose, tp, tr, p, r, inv_len, e):
    e[0] = (tp[0] - p[0]) * inv_len
    e[1] = (tp[1] - p[1]) * inv_len
    e[2] = (tp[2] - p[2]) * inv_len
    pos2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
    if not pose:
        return pos2, math.sqrt(pos2), 0.0
    theta = log3_error(tr, r, e, 3)
    return pos2 + theta * theta, math.sqrt(pos2), theta


@nb.njit(cache=True, nogil=True, error_model="numpy")
def ik_solve(
    q,
    pose,
    tp,
    tr,
    chain,
    params,
    buffers,
    track,
    k_row0,
    k_rows,
    kb,
):
    """Damped-least-squares (Levenberg-Marquardt) IK from ``q`` (modified in place).

    ``pose`` = 0 solves for the tip position, 1 for the full pose. The error
    is ``[(p* - p) / L; log3(R* R^T)]``; each step solves
    ``(J J^T + lambda I) y = e``, ``dq = J^T y`` with
    ``lambda = mu |e|^2 + lambda_0`` (mu adapts: /3 on an accepted step,
    x8 on a rejected one), clamps ``max |dq_i|`` and projects onto the joint
    limits. Stops on convergence, ``max_iter``, a damping blow-up or too many
    steps without relative progress (stagnation).

    ``params`` = ``[max_iter, tol_pos (m), tol_rot (rad), max_step (rad),
    mu0, lambda0, stall_iters, stall_rtol, length_scale]``.
    ``chain`` is a :class:`ChainArrays` and ``buffers`` an :class:`IKBuffers`;
    on return the buffers' ``p``, ``r`` and ``jac``
    hold the tip pose and Jacobian at ``q``.

    With ``track`` = 1 the path is watched: K (Eq. (3), rows ``k_row0 ..
    k_row0 + k_rows - 1``) at the start and after every accepted step, and,
    for a square post-failure Jacobian (``k_rows = n - 1``), the signs of the
    ``n`` post-failure determinants, which flip exactly where some
    ``^f sigma_m`` passes through zero. With ``track`` = 2 the start's K and
    signs are taken from ``kb`` (:func:`track_start`, for a start ``q`` already
    within the limits). Once a determinant has flipped, K vanished on
    the straight joint-space segment just taken, so the least K along the
    path is 0 and K is no longer evaluated. ``kb`` is a :class:`TrackBuffers`.

    Returns ``(status, iterations, position error [m], orientation error [rad],
    min K along the path, 1 if a determinant changed sign else 0)``; the last
    two are ``nan`` and ``-1`` when not tracked.
    """
    rot, trans, axes, kinds, lower, upper, wraps = chain
    p, r, jac, p2, r2, jac2, q2, e, e2, a, y, dq = buffers
    n = axes.shape[0]
    max_iter = int(params[0])
    tol_pos = params[1]
    tol_rot = params[2]
    max_step = params[3]
    mu = params[4]
    lam0 = params[5]
    stall_iters = int(params[6])
    stall_rtol = params[7]
    length = params[8]
    inv_len = 1.0 / length
    m = 6 if pose else 3
    project_limits(q, lower, upper, wraps)
    fk_jac(q, rot, trans, axes, kinds, r, p, jac)
    err2, pos_err, rot_err = _error(pose, tp, tr, p, r, inv_len, e)
    kmin = np.nan
    crossed = -1
    square = track and k_rows == n - 1
    if track == 2:  # the start's K and signs are in kb already (track_start)
        kmin = kb.k0[0]
        if square:
            crossed = 0
    elif track:
        kmin, _w = k_measure(jac, k_row0, k_rows, kb.a, kb.w, kb.u, kb.bt, kb.sig)
        if square:
            _minor_signs_rows(jac, k_row0, k_rows, kb.work, kb.signs0)
            crossed = 0
    stall = 0
    status = MAX_ITERATIONS
    it = 0
    while it < max_iter:
        if pos_err * length <= tol_pos and rot_err <= tol_rot:
            status = CONVERGED
            break
        it += 1
        lam = mu * err2 + lam0
        # A = Jw Jw^T + lam I (position rows scaled by 1/L)
        for i in range(m):
            si = inv_len if i < 3 else 1.0
            for j in range(i, m):
                sj = inv_len if j < 3 else 1.0
                s = 0.0
                for k in range(n):
                    s += jac[i, k] * jac[j, k]
                s *= si * sj
                if i == j:
                    s += lam
                a[i, j] = s
                a[j, i] = s
        # Cholesky solve A y = e
        ok = True
        for j in range(m):
            s = a[j, j]
            for k in range(j):
                s -= a[j, k] * a[j, k]
            if s <= 0.0:
                ok = False
                break
            d = math.sqrt(s)
            a[j, j] = d
            for i in range(j + 1, m):
                s = a[i, j]
                for k in range(j):
                    s -= a[i, k] * a[j, k]
                a[i, j] = s / d
        if not ok:
            status = STAGNATED
            break
        for i in range(m):
            s = e[i]
            for k in range(i):
                s -= a[i, k] * y[k]
            y[i] = s / a[i, i]
        for i in range(m - 1, -1, -1):
            s = y[i]
            for k in range(i + 1, m):
                s -= a[k, i] * y[k]
            y[i] = s / a[i, i]
        big = 0.0
        for k in range(n):
            s = 0.0
            for i in range(m):
                si = inv_len if i < 3 else 1.0
                s += jac[i, k] * si * y[i]
            dq[k] = s
            if abs(s) > big:
                big = abs(s)
        scale = max_step / big if big > max_step else 1.0
        for k in range(n):
            q2[k] = q[k] + scale * dq[k]
        project_limits(q2, lower, upper, wraps)
        fk_jac(q2, rot, trans, axes, kinds, r2, p2, jac2)
        err2n, pos_n, rot_n = _error(pose, tp, tr, p2, r2, inv_len, e2)
        if err2n < err2:
            if err2 - err2n < stall_rtol * err2:
                stall += 1
            else:
                stall = 0
            for k in range(n):
                q[k] = q2[k]
            for i in range(3):
                p[i] = p2[i]
                for j in range(3):
                    r[i, j] = r2[i, j]
            for i in range(6):
                e[i] = e2[i]
                for k in range(n):
                    jac[i, k] = jac2[i, k]
            err2, pos_err, rot_err = err2n, pos_n, rot_n
            mu = max(mu / 3.0, 1e-9)
            if track and crossed != 1:
                if square:
                    _minor_signs_rows(jac, k_row0, k_rows, kb.work, kb.signs)
                    for f in range(n):
                        if kb.signs[f] != kb.signs0[f]:
                            crossed = 1
                if crossed == 1:
                    kmin = 0.0  # K vanished on the segment just taken
                else:
                    kq, _w = k_measure(jac, k_row0, k_rows, kb.a, kb.w, kb.u, kb.bt, kb.sig)
                    if kq < kmin:
                        kmin = kq
        else:
            mu *= 8.0
            stall += 1
            if mu > 1e12:
                status = STAGNATED
                break
        if stall >= stall_iters:
            status = STAGNATED
            break
    if status != CONVERGED and pos_err * length <= tol_pos and rot_err <= tol_rot:
        status = CONVERGED
    return status, it, pos_err * length, rot_err, kmin, crossed


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def batch_fk_jac(qs, rot, trans, axes, kinds, out_r, out_p, out_j):
    """FK and Jacobian for every row of ``qs`` (threads over rows)."""
    for s in nb.prange(qs.shape[0]):
        fk_jac(qs[s], rot, trans, axes, kinds, out_r[s], out_p[s], out_j[s])


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def batch_fk_position(qs, rot, trans, axes, kinds, out_p):
    """Tip positions for every row of ``qs``."""
    for s in nb.prange(qs.shape[0]):
        fk_position(qs[s], rot, trans, axes, kinds, out_p[s])


#: Samples per parallel task. Buffers are allocated inside the (non-parallel)
#: range functions, never directly in a ``prange`` body, where numba may hoist
#: an allocation out of the loop and share it between threads.
TASK = 64


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _k_range(lo, hi, jacs, row0, rows, out_k, out_worst, out_sig):
    a = np.empty((6, 6))
    w = np.empty(6)
    u = np.empty((6, 6))
    bt = np.empty(6)
    for s in range(lo, hi):
        k, worst = k_measure(jacs[s], row0, rows, a, w, u, bt, out_sig[s])
        out_k[s] = k
        out_worst[s] = worst


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def batch_k(jacs, row0, rows, out_k, out_worst, out_sig):
    """K of Eq. (3) for a batch of Jacobians."""
    count = jacs.shape[0]
    for t in nb.prange((count + TASK - 1) // TASK):
        _k_range(t * TASK, min(count, (t + 1) * TASK), jacs, row0, rows, out_k, out_worst, out_sig)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _ik_range(
    lo,
    hi,
    q0s,
    pose,
    tps,
    trs,
    chain,
    params,
    out_q,
    out_status,
    out_iters,
    out_pos_err,
    out_rot_err,
):
    n = chain.axes.shape[0]
    buffers = new_ik_buffers(n)
    kb = new_track_buffers(n)
    for s in range(lo, hi):
        q = out_q[s]
        for k in range(n):
            q[k] = q0s[s, k]
        st, it, pe, re, _kmin, _crossed = ik_solve(
            q,
            pose,
            tps[s],
            trs[s],
            chain,
            params,
            buffers,
            0,
            0,
            6,
            kb,
        )
        out_status[s] = st
        out_iters[s] = it
        out_pos_err[s] = pe
        out_rot_err[s] = re


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def batch_ik(
    q0s,
    pose,
    tps,
    trs,
    chain,
    params,
    out_q,
    out_status,
    out_iters,
    out_pos_err,
    out_rot_err,
):
    """IK for every target (row ``s`` starts from ``q0s[s]``)."""
    count = tps.shape[0]
    for t in nb.prange((count + TASK - 1) // TASK):
        _ik_range(
            t * TASK,
            min(count, (t + 1) * TASK),
            q0s,
            pose,
            tps,
            trs,
            chain,
            params,
            out_q,
            out_status,
            out_iters,
            out_pos_err,
            out_rot_err,
        )
