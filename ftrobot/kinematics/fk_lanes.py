"""Forward kinematics and Jacobian of many configurations at once, as lanes of SIMD.

:func:`~ftrobot.kinematics.fk.fk_jac` computes one configuration at a time:
every product depends on the one before, and a core runs about one
floating-point operation per cycle. :func:`fk_jac_lanes` computes the same
chain for ``L`` configurations side by side, in a structure of arrays (the
lane is the last, contiguous axis), so that each step of the chain is a loop
over lanes which the compiler turns into vector instructions (four doubles
per AVX2 instruction, with fused multiply-adds): the same products in the
same order per lane, 3-4 times faster per configuration at 32-64 lanes
(``benchmarks/bench_ik.py``, ``docs/benchmarks.md``).

Every lane computes exactly what :func:`fk_jac` computes for it, except
where the compiler fuses a product and a sum into one multiply-add in one
and not the other (``fastmath={"contract"}``): the values agree to a few
units of rounding (``tests/kinematics/test_ik_lanes.py`` checks them against
Pinocchio and :func:`fk_jac`).
"""

from __future__ import annotations

import numba as nb

from ftrobot.kinematics.fk import _axis_rotation, sincos
from ftrobot.kinematics.kernel_cache import BORROW, stamp_kernels


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _turn_lanes(a0, b0, a1, b1, a2, b2, qi, lanes):
    """Columns ``a`` and ``b`` (rows ``a0 b0``, ``a1 b1``, ``a2 b2``) turned by ``qi`` per lane.

    ``fk._turn`` on every lane: ``(c a + s b, -s a + c b)``, ``(c, s)`` the
    cos and sin of the lane's angle.
    """
    for lane in range(lanes):
        c, s = sincos(qi[lane])
        a, b = a0[lane], b0[lane]
        a0[lane], b0[lane] = c * a + s * b, -s * a + c * b
        a, b = a1[lane], b1[lane]
        a1[lane], b1[lane] = c * a + s * b, -s * a + c * b
        a, b = a2[lane], b2[lane]
        a2[lane], b2[lane] = c * a + s * b, -s * a + c * b


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"}, **BORROW)
def fk_jac_lanes(q, chain, fr, fp, jac, width):
    """Tip poses and Jacobians of the configurations in lanes ``0 .. width - 1``.

    Args:
        q: ``n x L`` joint angles [rad], configuration ``l`` in column ``l``.
        chain: A :class:`~ftrobot.kinematics.chain.ChainArrays`.
        fr: ``9 x L`` out: the tip rotations, row-major (``fr[3 i + j, l] = R_l[i, j]``).
        fp: ``3 x L`` out: the tip positions [m].
        jac: ``6 x n x L`` out: the Jacobians ``[w_i x (p - o_i); w_i]``.
        width: The lanes computed (the others are left as they are), at most ``L``.
    """
    rot, trans, axes, kinds = chain.rot, chain.trans, chain.axes, chain.kinds
    n = axes.shape[0]
    lanes = width
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = (
        fr[0],
        fr[1],
        fr[2],
        fr[3],
        fr[4],
        fr[5],
        fr[6],
        fr[7],
        fr[8],
    )
    p0, p1, p2 = fp[0], fp[1], fp[2]
    for lane in range(lanes):
        r0[lane], r1[lane], r2[lane] = 1.0, 0.0, 0.0
        r3[lane], r4[lane], r5[lane] = 0.0, 1.0, 0.0
        r6[lane], r7[lane], r8[lane] = 0.0, 0.0, 1.0
        p0[lane], p1[lane], p2[lane] = 0.0, 0.0, 0.0
    for i in range(n + 1):
        # the fixed placement of joint i (the tip's for i = n), as _placement
        m = rot[i]
        tx, ty, tz = trans[i, 0], trans[i, 1], trans[i, 2]
        for lane in range(lanes):
            p0[lane] = p0[lane] + r0[lane] * tx + r1[lane] * ty + r2[lane] * tz
            p1[lane] = p1[lane] + r3[lane] * tx + r4[lane] * ty + r5[lane] * tz
            p2[lane] = p2[lane] + r6[lane] * tx + r7[lane] * ty + r8[lane] * tz
        if (
            m[0, 0] == 1.0
            and m[0, 1] == 0.0
            and m[0, 2] == 0.0
            and m[1, 0] == 0.0
            and m[2, 0] == 0.0
        ):
            m11, m12, m21, m22 = m[1, 1], m[1, 2], m[2, 1], m[2, 2]
            for lane in range(lanes):
                a, b = r1[lane], r2[lane]
                r1[lane] = a * m11 + b * m21
                r2[lane] = a * m12 + b * m22
                a, b = r4[lane], r5[lane]
                r4[lane] = a * m11 + b * m21
                r5[lane] = a * m12 + b * m22
                a, b = r7[lane], r8[lane]
                r7[lane] = a * m11 + b * m21
                r8[lane] = a * m12 + b * m22
        else:
            m00, m01, m02 = m[0, 0], m[0, 1], m[0, 2]
            m10, m11, m12 = m[1, 0], m[1, 1], m[1, 2]
            m20, m21, m22 = m[2, 0], m[2, 1], m[2, 2]
            for lane in range(lanes):
                a, b, c = r0[lane], r1[lane], r2[lane]
                r0[lane] = a * m00 + b * m10 + c * m20
                r1[lane] = a * m01 + b * m11 + c * m21
                r2[lane] = a * m02 + b * m12 + c * m22
                a, b, c = r3[lane], r4[lane], r5[lane]
                r3[lane] = a * m00 + b * m10 + c * m20
                r4[lane] = a * m01 + b * m11 + c * m21
                r5[lane] = a * m02 + b * m12 + c * m22
                a, b, c = r6[lane], r7[lane], r8[lane]
                r6[lane] = a * m00 + b * m10 + c * m20
                r7[lane] = a * m01 + b * m11 + c * m21
                r8[lane] = a * m02 + b * m12 + c * m22
        if i == n:
            break
        # the joint's world axis and origin, then its rotation, as _joint
        kx, ky, kz = axes[i, 0], axes[i, 1], axes[i, 2]
        j0, j1, j2, j3, j4, j5 = jac[0, i], jac[1, i], jac[2, i], jac[3, i], jac[4, i], jac[5, i]
        for lane in range(lanes):
            j3[lane] = r0[lane] * kx + r1[lane] * ky + r2[lane] * kz
            j4[lane] = r3[lane] * kx + r4[lane] * ky + r5[lane] * kz
            j5[lane] = r6[lane] * kx + r7[lane] * ky + r8[lane] * kz
            j0[lane] = p0[lane]
            j1[lane] = p1[lane]
            j2[lane] = p2[lane]
        qi = q[i]
        kind = kinds[i]
        if kind == 2:  # about z: the x and y columns turn
            _turn_lanes(r0, r1, r3, r4, r6, r7, qi, lanes)
        elif kind == 0:  # about x: y and z
            _turn_lanes(r1, r2, r4, r5, r7, r8, qi, lanes)
        elif kind == 1:  # about y: z and x
            _turn_lanes(r2, r0, r5, r3, r8, r6, qi, lanes)
        else:  # about a general unit axis
            k = axes[i]
            for lane in range(lanes):
                c, s = sincos(qi[lane])
                b00, b01, b02, b10, b11, b12, b20, b21, b22 = _axis_rotation(k, c, s)
                a0, a1, a2 = r0[lane], r1[lane], r2[lane]
                r0[lane] = a0 * b00 + a1 * b10 + a2 * b20
                r1[lane] = a0 * b01 + a1 * b11 + a2 * b21
                r2[lane] = a0 * b02 + a1 * b12 + a2 * b22
                a0, a1, a2 = r3[lane], r4[lane], r5[lane]
                r3[lane] = a0 * b00 + a1 * b10 + a2 * b20
                r4[lane] = a0 * b01 + a1 * b11 + a2 * b21
                r5[lane] = a0 * b02 + a1 * b12 + a2 * b22
                a0, a1, a2 = r6[lane], r7[lane], r8[lane]
                r6[lane] = a0 * b00 + a1 * b10 + a2 * b20
                r7[lane] = a0 * b01 + a1 * b11 + a2 * b21
                r8[lane] = a0 * b02 + a1 * b12 + a2 * b22
    for i in range(n):
        j0, j1, j2, j3, j4, j5 = jac[0, i], jac[1, i], jac[2, i], jac[3, i], jac[4, i], jac[5, i]
        for lane in range(lanes):
            dx, dy, dz = p0[lane] - j0[lane], p1[lane] - j1[lane], p2[lane] - j2[lane]
            wx, wy, wz = j3[lane], j4[lane], j5[lane]
            j0[lane] = wy * dz - wz * dy
            j1[lane] = wz * dx - wx * dz
            j2[lane] = wx * dy - wy * dx


# Tie the on-disk caches to every kernel source (ftrobot.kinematics.kernel_cache).
stamp_kernels(globals())
