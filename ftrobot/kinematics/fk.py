"""Compiled forward kinematics: the tip pose and the 6 x n Jacobian of a chain.

Every function works on a :class:`~ftrobot.kinematics.chain.ChainArrays` and on
arrays the caller allocates, so nothing here allocates. A frame travels
between the helpers as scalars, a rotation as the 9-tuple
``(r00, r01, r02, r10, ..., r22)`` (row by row) and a position as a 3-tuple,
so that the compiled loop keeps them in registers.

Every kernel lets the compiler fuse a product and a sum into one
fused multiply-add (``fastmath={"contract"}``, no other fast-math
licence): one rounding instead of two, and faster.

Conventions: the Jacobian is ``[v; w]`` (6 x n) at the tip point in the base
frame's axes (Pinocchio's ``LOCAL_WORLD_ALIGNED``); orientation errors are
``log3(R_target R^T)`` in the base frame. ``tests/kinematics/test_fk.py``
checks both against Pinocchio.
"""

from __future__ import annotations

import math

import numba as nb

from ftrobot.kinematics.kernel_cache import BORROW, stamp_kernels

_IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
_ORIGIN = (0.0, 0.0, 0.0)

# fdlibm's split of pi/2 and its minimax kernels of sin and cos on [-pi/4, pi/4].
_PIO2_HI = 1.57079632673412561417e00
_PIO2_LO = 6.07710050650619224932e-11
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def sincos(x):
    """``(cos x, sin x)`` for joint angles (|x| below about 1e6), to 5e-16 of libm.

    One range reduction by pi/2, two short polynomials and a branch-free choice
    of quadrant, in place of separate ``math.cos`` and ``math.sin`` calls
    (faster in the FK loop; see ``docs/benchmarks.md``). Checked against numpy
    in ``tests/kinematics/test_fk.py``.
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


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _placement(r, p, m, t):
    """``(R, p) @ (m, t)``: the frame ``(R, p)`` moved by a placement; returns ``(R', p')``.

    A rotation ``m`` about the x axis (as in every Denavit-Hartenberg chain)
    turns only the y and z columns of ``R``: the same values as the full
    product, whose other terms are exact zeros, in 12 products instead of 27.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    tx, ty, tz = t[0], t[1], t[2]
    p = (
        p[0] + r00 * tx + r01 * ty + r02 * tz,
        p[1] + r10 * tx + r11 * ty + r12 * tz,
        p[2] + r20 * tx + r21 * ty + r22 * tz,
    )
    if m[0, 0] == 1.0 and m[0, 1] == 0.0 and m[0, 2] == 0.0 and m[1, 0] == 0.0 and m[2, 0] == 0.0:
        m11, m12, m21, m22 = m[1, 1], m[1, 2], m[2, 1], m[2, 2]
        r = (
            r00,
            r01 * m11 + r02 * m21,
            r01 * m12 + r02 * m22,
            r10,
            r11 * m11 + r12 * m21,
            r11 * m12 + r12 * m22,
            r20,
            r21 * m11 + r22 * m21,
            r21 * m12 + r22 * m22,
        )
        return r, p
    r = (
        r00 * m[0, 0] + r01 * m[1, 0] + r02 * m[2, 0],
        r00 * m[0, 1] + r01 * m[1, 1] + r02 * m[2, 1],
        r00 * m[0, 2] + r01 * m[1, 2] + r02 * m[2, 2],
        r10 * m[0, 0] + r11 * m[1, 0] + r12 * m[2, 0],
        r10 * m[0, 1] + r11 * m[1, 1] + r12 * m[2, 1],
        r10 * m[0, 2] + r11 * m[1, 2] + r12 * m[2, 2],
        r20 * m[0, 0] + r21 * m[1, 0] + r22 * m[2, 0],
        r20 * m[0, 1] + r21 * m[1, 1] + r22 * m[2, 1],
        r20 * m[0, 2] + r21 * m[1, 2] + r22 * m[2, 2],
    )
    return r, p


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _axis_rotation(k, c, s):
    """``Rot(k, angle)`` about a general unit axis ``k``; ``(c, s)`` are the angle's cos and sin."""
    kx, ky, kz = k[0], k[1], k[2]
    v = 1.0 - c
    return (
        c + kx * kx * v,
        kx * ky * v - kz * s,
        kx * kz * v + ky * s,
        ky * kx * v + kz * s,
        c + ky * ky * v,
        ky * kz * v - kx * s,
        kz * kx * v - ky * s,
        kz * ky * v + kx * s,
        c + kz * kz * v,
    )


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _turn(a, b, c, s):
    """Columns ``a`` and ``b`` (3-tuples) of a rotation turned about the third axis.

    Returns ``(c a + s b, -s a + c b)`` with ``(c, s)`` the angle's cos and sin.
    """
    return (
        (c * a[0] + s * b[0], c * a[1] + s * b[1], c * a[2] + s * b[2]),
        (-s * a[0] + c * b[0], -s * a[1] + c * b[1], -s * a[2] + c * b[2]),
    )


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _joint(r, kind, k, angle):
    """``R @ Rot(axis, angle)``; ``kind`` 0/1/2 is the x/y/z axis, 3 a general unit axis ``k``.

    About a coordinate axis only the other two columns of ``R`` turn: (x, y)
    about z, (y, z) about x, (z, x) about y.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    c, s = sincos(angle)
    x, y, z = (r00, r10, r20), (r01, r11, r21), (r02, r12, r22)  # the columns of R
    if kind == 2:
        x, y = _turn(x, y, c, s)
    elif kind == 0:
        y, z = _turn(y, z, c, s)
    elif kind == 1:
        z, x = _turn(z, x, c, s)
    else:
        b00, b01, b02, b10, b11, b12, b20, b21, b22 = _axis_rotation(k, c, s)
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
    return (x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2])


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _store_pose(r, p, out_r, out_p):
    """Write the scalar frame ``(r, p)`` into the 3 x 3 ``out_r`` and the 3-vector ``out_p``."""
    out_p[0], out_p[1], out_p[2] = p
    out_r[0, 0], out_r[0, 1], out_r[0, 2] = r[0], r[1], r[2]
    out_r[1, 0], out_r[1, 1], out_r[1, 2] = r[3], r[4], r[5]
    out_r[2, 0], out_r[2, 1], out_r[2, 2] = r[6], r[7], r[8]


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"}, **BORROW)
def fk_jac(q, chain, out_r, out_p, jac):
    """Tip pose (``out_r`` 3 x 3, ``out_p`` [m]) and the 6 x n Jacobian ``jac`` at ``q`` [rad].

    ``chain`` is a :class:`~ftrobot.kinematics.chain.ChainArrays`. Column ``i``
    of the Jacobian is ``[w_i x (p - o_i); w_i]`` with ``w_i`` joint ``i``'s
    axis and ``o_i`` its origin in the base frame; no allocation.
    """
    rot, trans, axes, kinds = chain.rot, chain.trans, chain.axes, chain.kinds
    n = axes.shape[0]
    r, p = _IDENTITY, _ORIGIN
    for i in range(n):
        r, p = _placement(r, p, rot[i], trans[i])
        kx, ky, kz = axes[i, 0], axes[i, 1], axes[i, 2]
        jac[3, i] = r[0] * kx + r[1] * ky + r[2] * kz  # world axis, joint origin for now
        jac[4, i] = r[3] * kx + r[4] * ky + r[5] * kz
        jac[5, i] = r[6] * kx + r[7] * ky + r[8] * kz
        jac[0, i], jac[1, i], jac[2, i] = p
        r = _joint(r, kinds[i], axes[i], q[i])
    r, p = _placement(r, p, rot[n], trans[n])
    _store_pose(r, p, out_r, out_p)
    px, py, pz = p
    for i in range(n):
        dx, dy, dz = px - jac[0, i], py - jac[1, i], pz - jac[2, i]
        wx, wy, wz = jac[3, i], jac[4, i], jac[5, i]
        jac[0, i] = wy * dz - wz * dy
        jac[1, i] = wz * dx - wx * dz
        jac[2, i] = wx * dy - wy * dx


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"}, **BORROW)
def fk_position(q, chain, out_p):
    """Tip position ``out_p`` [m] at ``q`` [rad] only (no rotation, no Jacobian)."""
    rot, trans, axes, kinds = chain.rot, chain.trans, chain.axes, chain.kinds
    n = axes.shape[0]
    r, p = _IDENTITY, _ORIGIN
    for i in range(n):
        r, p = _placement(r, p, rot[i], trans[i])
        r = _joint(r, kinds[i], axes[i], q[i])
    t = trans[n]
    out_p[0] = p[0] + r[0] * t[0] + r[1] * t[1] + r[2] * t[2]
    out_p[1] = p[1] + r[3] * t[0] + r[4] * t[1] + r[5] * t[2]
    out_p[2] = p[2] + r[6] * t[0] + r[7] * t[1] + r[8] * t[2]


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _axis_near_pi(m):
    """Rotation axis of ``M`` (a 9-tuple, angle near pi), unnormalised, and its norm.

    The axis comes from the symmetric part of ``M``, its sign from the skew part.
    """
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = m
    ax, ay, az = m21 - m12, m02 - m20, m10 - m01
    ux = math.sqrt(max(0.0, (m00 + 1.0) / 2.0))
    uy = math.sqrt(max(0.0, (m11 + 1.0) / 2.0))
    uz = math.sqrt(max(0.0, (m22 + 1.0) / 2.0))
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
    return ux, uy, uz, math.sqrt(ux * ux + uy * uy + uz * uz)


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"}, **BORROW)
def log3_error(rt, r, out, offset):
    """``out[offset:offset+3] = log3(rt @ r.T)``, a rotation vector [rad]; returns its angle [rad].

    Below 1e-6 rad a series, near pi (within 1e-4 rad) the axis from the
    symmetric part of ``rt @ r.T``, else ``theta / (2 sin theta)`` times its
    skew part.
    """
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
    m = (m00, m01, m02, m10, m11, m12, m20, m21, m22)
    ax, ay, az = m21 - m12, m02 - m20, m10 - m01
    cos_t = 0.5 * (m00 + m11 + m22 - 1.0)
    sin2 = 0.5 * math.sqrt(ax * ax + ay * ay + az * az)  # sin(theta)
    theta = math.atan2(sin2, cos_t)
    if theta < math.pi - 1e-4:
        f = 0.5 + theta * theta / 12.0 if theta < 1e-6 else 0.5 * theta / sin2
        out[offset], out[offset + 1], out[offset + 2] = f * ax, f * ay, f * az
    else:
        ux, uy, uz, norm = _axis_near_pi(m)
        out[offset] = theta * ux / norm
        out[offset + 1] = theta * uy / norm
        out[offset + 2] = theta * uz / norm
    return theta


# Tie the on-disk caches to every kernel source (ftrobot.kinematics.kernel_cache).
stamp_kernels(globals())
