"""The self-motion tracer, compiled with numba: predictor-corrector continuation.

An ``n = m + 1 = 7`` joint arm held at a 6-D tool pose ``x*`` moves along the
solution curve of ``F(q) = x* - f(q) = 0`` (its self-motion). From an accepted
point ``q_k`` with unit tangent ``t_k`` (a null vector of the 6 x 7 Jacobian)
one step is

* predictor: ``x = q_k + h t_k``;
* corrector: Newton steps ``dx = J^T (J J^T)^{-1} e`` (the minimum-norm
  correction, position rows scaled by ``1 / L`` as in the IK), with the IK's
  error ``e = [(p* - p) / L; log3(R* R^T)]``, until the pose error is below
  the tolerances;
* tangent: ``t_{k+1}`` is ``t_k`` projected onto the null space of ``J`` at the
  new point, ``(I - J^T (J J^T)^{-1} J) t_k``, normalized, so its sign stays
  continuous (``t_{k+1} . t_k > 0``).

Step control: a step is rejected, and ``h`` halved, when the first correction
is longer than ``RHO h``, a correction is not at most ``THETA`` times the
previous one, the corrector needs more than ``max_newton`` iterations, ``J J^T``
is not positive definite, the tangent turns by more than ``max_turn``, or a
joint that does not turn fully leaves its limits. After an easy step (at
most ``EASY_NEWTON`` corrections and a turn below ``max_turn / 2``) ``h`` grows
by ``GROW`` up to the largest step. The no-branch-jump argument is in
``docs/self_motion.md``.

Threshold mode (``params[P_K_COUNT] = T > 0``, thresholds ``t_1 < ... < t_T``
after the parameter vector): for a caller that needs only which thresholds
the largest K of a pose and the least K of one loop exceed (the volume
measures V_FT_best and V_FT_loop), K is not computed at every accepted point.
The path does not depend on K (only on the pose, the rank of J and the
determinant signs), so it is the same in both modes; at each point the tracer
certifies ``sigma_6 / sigma_1 > rank_tol`` from the corrector's Cholesky
factor (:func:`_rank_certified`; the eigenvalues otherwise)
and asks :func:`~ftrobot.kinematics.k_kernel.k_above` whether K exceeds the
next threshold above the largest K so far (``P_K_KNOWN`` carries the pose's
earlier loops; not asked where an upper bound of K from the corrector's
factor, :func:`_k_upper`, is below that threshold, as it is at most points of
most loops) and, with ``P_WATCH_MIN``, whether it stays above the highest
threshold below the least K so far; only where the answer moves an extreme
to another threshold band is K computed (:func:`k_measure`), and that exact
value is what the extreme records. So the summary's ``S_K_MAX`` and
``S_K_MIN_RECORDED`` lie in the same band as the every-point values (they
may differ within it), ``S_K_MIN`` is NaN and crossings are not counted
unless ``P_WATCH_MIN`` is set (then they are counted as in the other mode,
from the post-failure sigmas of both ends of the step, computed when a
determinant changes sign), and the recorded points have K NaN and critical
joint -1 where K was not computed. Once the least K is not (or no longer)
followed, only the determinant sign the orientation test reads (that of the
joint moving most along the tangent) is computed; the others are recorded
as 0. A K within rounding of a threshold can
fall in the neighbouring band; otherwise every band, stop, step, range and
point equals the other mode's.

Peak refinement: K is the least of ``n`` smooth functions ``^f sigma_m``, so
its peaks are kinks (two of them cross) and fall between the recorded points;
the largest recorded K of a loop is low by up to ``slope x step / 2``. Each
local maximum of recorded K brackets a peak with its two neighbours. The
tracer keeps a window of the last three points (:func:`_examine`) and, at a
local maximum, searches each of its two steps whose bound on K (Weyl's
``(K_a + K_b + D) / 2``, ``D`` bounding ``|J_b - J_a|_2``, and the chords of the
critical ``^f sigma`` plus a curvature term, :func:`_model_bound`) exceeds the
largest K so far: on the loop, by :func:`point_on_loop` at predictor lengths
between the step's ends, with the Illinois method on ``^a sigma - ^b sigma``
at a kink and golden section otherwise (:func:`_refine`). The least K is
refined the same way at local minima while it is followed (no crossing yet).
In threshold mode the targets are the next threshold above the largest K (and
below the least K), and K is computed at the window's three points only when
the middle one is within ``D / 2`` of it (:func:`k_above`), so a loop whose
recorded points are all below a threshold but whose peak is above it is
counted. The refined extremes (``S_K_MAX``, ``S_K_MIN_RECORDED``,
``tb.q_kmax``, ``tb.q_kmin``) are K at points of the loop; the recorded points
are unchanged, and ``S_REFINED`` and ``S_REFINE_EVALS`` count the work.

Everything works on buffers passed in (:class:`TraceBuffers`,
:class:`~ftrobot.kinematics.k_kernel.TrackBuffers`, :class:`TracePoints`), so a
trace allocates nothing and can run per sample inside a compiled volume
kernel; a :class:`TracePoints` with zero rows records no points and keeps only
the summary.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from ftrobot.kinematics.fk import fk_jac, log3_error
from ftrobot.kinematics.ik_kernel import project_limits
from ftrobot.kinematics.k_kernel import (
    RANK_CERTIFY_MIN,
    TaskRows,
    cholesky6,
    det_sign,
    det_signs,
    k_above,
    k_measure,
)
from ftrobot.kinematics.kernel_cache import BORROW, stamp_kernels

#: The 6-D task: every row of the ``[v; w]`` Jacobian.
POSE_ROWS = TaskRows(0, 6)

# Stop codes (STOP_REASONS names them).
CLOSED = 0
JOINT_LIMIT = 1
SINGULAR = 2
MAX_LENGTH = 3
MAX_STEPS = 4
SINGULAR_START = 5
NOT_TRACED = -1

# Bits of TraceBuffers.limit: the joint limit a JOINT_LIMIT stop reached.
AT_LOWER = 1
AT_UPPER = 2
STOP_REASONS = ("closed", "joint_limit", "singular", "max_length", "max_steps", "singular_start")

# Indices of the parameter vector (ftrobot.kinematics.self_motion.TraceOptions.params).
P_STEP = 0  # initial and largest step [rad]
P_MIN_STEP = 1  # smallest step before giving up [rad]
P_MAX_LENGTH = 2  # most arc length over both directions [rad]
P_MAX_STEPS = 3  # most accepted steps over both directions
P_TOL_POS = 4  # corrector position tolerance [m]
P_TOL_ROT = 5  # corrector orientation tolerance [rad]
P_MAX_NEWTON = 6  # most corrections per step
P_MAX_TURN = 7  # largest tangent turn per step [rad]
P_RANK_TOL = 8  # sigma_6 / sigma_1 of J below which J has lost rank
P_CLOSE_TOL = 9  # distance to the start [rad] that closes the loop
P_LENGTH = 10  # length scale L [m] of the error and the scaled Jacobian
P_K_COUNT = 11  # T: K thresholds after the vector (0: K at every point; threshold mode below)
P_WATCH_MIN = 12  # threshold mode: 1 to follow the least K of this trace, 0 not
P_K_KNOWN = 13  # threshold mode: the largest K already found at this pose (-inf: none)
P_REFINE = 14  # 1: refine the K extremes between the recorded points (peak refinement), 0 not
N_PARAMS = 15
# params[N_PARAMS : N_PARAMS + T]: the K thresholds, ascending (threshold mode).

# Indices of the summary vector written by trace_loop.
S_STOP = 0
S_FORWARD = 1  # stop code of the forward direction
S_BACKWARD = 2  # stop code of the backward direction (NOT_TRACED if not traced)
S_LENGTH = 3  # arc length [rad]
S_K_START = 4
S_K_MIN = 5  # least K; 0 once a post-failure determinant changed sign
S_K_MAX = 6
S_CROSSINGS = 7
S_SIZE = 8  # sum of the joint ranges / (n 2 pi)
S_STEPS = 9  # accepted steps
S_REJECTED = 10  # rejected steps
S_START_INDEX = 11  # row of the start in the points
S_COUNT = 12  # points recorded
S_K_MIN_RECORDED = 13  # least K over the recorded points
S_RANK_START = 14  # sigma_6 / sigma_1 of J at the start
S_REFINED = 15  # steps refined around a local extreme of K (peak refinement)
S_REFINE_EVALS = 16  # loop points the refinements evaluated K at
S_WINDOW_K = 17  # threshold mode: K computed at recorded points for the refinement
SUMMARY_SIZE = 18

# Step control constants (see the module docstring and docs/self_motion.md).
RHO = 0.25  # the first correction may be at most RHO h long
THETA = 0.5  # each correction at most THETA times the previous one
EASY_NEWTON = 2  # a step with at most this many corrections is easy
GROW = 1.5  # step growth after an easy step
CLOSE_ALIGN = 0.9  # aim at the start only if |t . (q0 - q)| >= CLOSE_ALIGN |q0 - q|
#: Relative to sigma_1(J): a post-failure sigma below this at both ends of a step
#: belongs to a determinant that vanishes identically (round-off signs, not crossings).
SIGMA_FLOOR = 1e-6
#: Peak refinement: the bound ``(K_a + K_b + D) / 2`` of K on a step uses
#: ``D = WEYL_MARGIN |J_b - J_a|_F`` (the chord of the Jacobian's path, which its
#: arc exceeds by a factor ``1 + O(step^2)``).
WEYL_MARGIN = 1.1
#: Peak refinement: a step is also bounded by the chords of the critical ``^f sigma``
#: plus ``MODEL_SAFETY`` times their curvature term ``kappa L^2 / 8`` (kappa from
#: the window's second differences, L the step's arc length).
MODEL_SAFETY = 4.0
#: Peak refinement: the golden-section search on a step stops when its interval
#: times the step's slope bound ``D / |h|`` is below this (K units).
REFINE_TOL = 1e-7
#: Peak refinement: most K evaluations of one step's search.
REFINE_MAX_EVALS = 60

# Corrector outcomes.
_OK = 0
_SLOW = 1
_FAR = 2
_RANK = 3
_TURN = 4
_LIMIT = 5


class TraceBuffers(NamedTuple):
    """Scratch and per-trace state of :func:`trace_loop` (see :func:`new_trace_buffers`).

    ``q_kmin``, ``q_kmax`` (configurations of least and largest K, within the
    limits), ``ranges`` (the range each joint sweeps [rad]), ``lo``, ``hi``
    (the least and largest value of each joint along the trace, unwrapped [rad])
    and ``limit`` are results; ``jac_prev``, ``jac0`` (the Jacobian at the
    previous accepted point and at the start) serve the threshold mode's
    crossings. The peak refinement (:func:`_examine`) keeps a window:
    ``pq``, ``pt``, ``pk``, ``psig`` (the last three accepted points, their
    tangents, K, NaN where not computed, and post-failure sigmas), ``sq``,
    ``st``, ``sv`` (the two steps between them: origin, tangent, predictor
    length, Weyl bound, origin-is-later flag, arc length), ``fq``, ``fsig``,
    ``fv`` (the first forward step's end, its sigmas, its K, predictor
    length, bound, whether it exists and arc length), ``jlast`` and
    ``jmid`` (the Jacobians at the window's newest and middle points) and
    ``qbest`` (a search's best point). The threshold mode's upper bound of K
    (:func:`_k_upper`) keeps ``ku`` (the bound at the window's newest and
    middle points and at the current point, ``inf`` where none was computed,
    and ``tr(J J^T)``), ``rd`` (the reciprocal diagonal of the Cholesky factor
    ``tb.a``) and ``uw`` (the solves' scratch).
    ``limit[f]`` says which limit of a joint that does not turn fully a
    direction that stopped with ``JOINT_LIMIT`` reached:
    :data:`AT_LOWER` and / or :data:`AT_UPPER` (bits), when that joint alone
    left its limits at the last, rejected, corrected point; the loop then
    passes through the limit between the last accepted point and that point
    (less than ``2 min_step`` apart along the loop), so the joint's value range
    along the loop reaches the limit itself.
    """

    p: np.ndarray
    r: np.ndarray
    jac: np.ndarray
    tp: np.ndarray
    tr: np.ndarray
    a: np.ndarray
    e: np.ndarray
    y: np.ndarray
    x: np.ndarray
    dq: np.ndarray
    qa: np.ndarray
    ta: np.ndarray
    t2: np.ndarray
    q0: np.ndarray
    t0: np.ndarray
    qw: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    q_kmin: np.ndarray
    q_kmax: np.ndarray
    ranges: np.ndarray
    sig_prev: np.ndarray
    sig0: np.ndarray
    ref: np.ndarray
    ref0: np.ndarray
    limit: np.ndarray
    jac_prev: np.ndarray
    jac0: np.ndarray
    pq: np.ndarray
    pt: np.ndarray
    pk: np.ndarray
    psig: np.ndarray
    sq: np.ndarray
    st: np.ndarray
    sv: np.ndarray
    fq: np.ndarray
    fsig: np.ndarray
    fv: np.ndarray
    jlast: np.ndarray
    qbest: np.ndarray
    jmid: np.ndarray
    ku: np.ndarray
    rd: np.ndarray
    uw: np.ndarray


@nb.njit(cache=True, nogil=True, error_model="numpy")
def new_trace_buffers(n):
    """Allocate :class:`TraceBuffers` for an n-joint arm."""
    return TraceBuffers(
        np.empty(3),
        np.empty((3, 3)),
        np.empty((6, n)),
        np.empty(3),
        np.empty((3, 3)),
        np.empty((6, 6)),
        np.empty(6),
        np.empty(6),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n, np.int64),
        np.empty(n, np.int64),
        np.zeros(n, np.int64),
        np.empty((6, n)),
        np.empty((6, n)),
        np.empty((3, n)),
        np.empty((3, n)),
        np.empty(3),
        np.empty((3, n)),
        np.empty((2, n)),
        np.empty((2, n)),
        np.empty((2, 4)),
        np.empty(n),
        np.empty(n),
        np.zeros(5),
        np.empty((6, n)),
        np.empty(n),
        np.empty((6, n)),
        np.full(4, np.inf),
        np.empty(6),
        np.empty((8, n)),
    )


class TracePoints(NamedTuple):
    """The recorded points of a trace, one row each (capacity ``max_steps + 1``, or 0).

    Attributes:
        q: Configurations within the joint limits [rad].
        s: Arc length from the start in joint space [rad] (negative before it).
        k: K of Eq. (3).
        worst: Critical joint (0-based).
        signs: Signs of the ``n`` post-failure determinants ``det(^f J)``.
    """

    q: np.ndarray
    s: np.ndarray
    k: np.ndarray
    worst: np.ndarray
    signs: np.ndarray


def new_trace_points(capacity: int, n: int) -> TracePoints:
    """Allocate :class:`TracePoints` for ``capacity`` points of an n-joint arm."""
    return TracePoints(
        np.empty((capacity, n)),
        np.empty(capacity),
        np.empty(capacity),
        np.empty(capacity, np.int64),
        np.empty((capacity, n), np.int64),
    )


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _factor(jac, inv_len, a):
    """Cholesky factor (lower, in place) of ``Jw Jw^T``; False if not positive definite."""
    n = jac.shape[1]
    if n == 7:  # the same sums with the size known to the compiler (it unrolls them)
        for i in range(6):
            si = inv_len if i < 3 else 1.0
            for j in range(i, 6):
                sj = inv_len if j < 3 else 1.0
                s = 0.0
                for k in range(7):
                    s += jac[i, k] * jac[j, k]
                a[i, j] = s * si * sj
                a[j, i] = a[i, j]
        return cholesky6(a)
    for i in range(6):
        si = inv_len if i < 3 else 1.0
        for j in range(i, 6):
            sj = inv_len if j < 3 else 1.0
            s = 0.0
            for k in range(n):
                s += jac[i, k] * jac[j, k]
            a[i, j] = s * si * sj
            a[j, i] = a[i, j]
    return cholesky6(a)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _min_norm(jac, inv_len, a, rhs, y, out):
    """``out = Jw^T (Jw Jw^T)^{-1} rhs`` with ``a`` from :func:`_factor`; ``y`` is scratch."""
    n = jac.shape[1]
    for i in range(6):
        s = rhs[i]
        for k in range(i):
            s -= a[i, k] * y[k]
        y[i] = s / a[i, i]
    for i in range(5, -1, -1):
        s = y[i]
        for k in range(i + 1, 6):
            s -= a[k, i] * y[k]
        y[i] = s / a[i, i]
    for k in range(n):
        s = 0.0
        for i in range(6):
            s += jac[i, k] * (inv_len if i < 3 else 1.0) * y[i]
        out[k] = s


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _null_projection(jac, inv_len, a, v, e, y, out):
    """``out = (I - Jw^+ Jw) v`` normalized; returns the norm before normalizing."""
    n = jac.shape[1]
    for i in range(6):
        s = 0.0
        for k in range(n):
            s += jac[i, k] * v[k]
        e[i] = s * (inv_len if i < 3 else 1.0)
    _min_norm(jac, inv_len, a, e, y, out)
    norm2 = 0.0
    for k in range(n):
        out[k] = v[k] - out[k]
        norm2 += out[k] * out[k]
    norm = math.sqrt(norm2)
    if norm > 0.0:
        for k in range(n):
            out[k] /= norm
    return norm


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def set_target(q, chain, tb):
    """Hold the tool pose of ``q``: ``tb.tp``, ``tb.tr`` (and ``tb.jac`` at ``q``)."""
    fk_jac(q, chain, tb.r, tb.p, tb.jac)
    for i in range(3):
        tb.tp[i] = tb.p[i]
        for j in range(3):
            tb.tr[i, j] = tb.r[i, j]


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def correct(x, h, chain, params, tb):
    """Newton corrections of ``x`` (in place) back onto the pose ``tb.tp``, ``tb.tr``.

    ``h`` is the predictor step that led to ``x`` [rad]. On success ``tb.jac``
    holds the Jacobian at ``x`` and ``tb.a`` the Cholesky factor of
    ``Jw Jw^T`` there. Returns ``(outcome, corrections)``, outcome 0 on success.
    """
    inv_len = 1.0 / params[P_LENGTH]
    tol_pos = params[P_TOL_POS]
    tol_rot = params[P_TOL_ROT]
    max_newton = int(params[P_MAX_NEWTON])
    n = x.shape[0]
    prev = np.inf
    for it in range(max_newton + 1):
        fk_jac(x, chain, tb.r, tb.p, tb.jac)
        e = tb.e
        e[0] = (tb.tp[0] - tb.p[0]) * inv_len
        e[1] = (tb.tp[1] - tb.p[1]) * inv_len
        e[2] = (tb.tp[2] - tb.p[2]) * inv_len
        pos_err = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) / inv_len
        rot_err = log3_error(tb.tr, tb.r, e, 3)
        if not _factor(tb.jac, inv_len, tb.a):
            return _RANK, it
        if pos_err <= tol_pos and rot_err <= tol_rot:
            return _OK, it
        if it == max_newton:
            return _SLOW, it
        _min_norm(tb.jac, inv_len, tb.a, e, tb.y, tb.dq)
        nd = 0.0
        for k in range(n):
            nd += tb.dq[k] * tb.dq[k]
        nd = math.sqrt(nd)
        if it == 0 and nd > RHO * abs(h) + 1e-10:
            return _FAR, it
        if it > 0 and nd > THETA * prev and nd > 1e-10:
            return _SLOW, it
        prev = nd
        for k in range(n):
            x[k] += tb.dq[k]
    return _SLOW, max_newton


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _distance_to_start(q, q0, wraps, delta):
    """``|q0 - q|`` with full-turn joints compared modulo 2 pi; ``delta`` gets the difference."""
    two_pi = 2.0 * math.pi
    d2 = 0.0
    for i in range(q.shape[0]):
        d = q0[i] - q[i]
        if wraps[i]:
            d -= two_pi * math.floor(d / two_pi + 0.5)
        delta[i] = d
        d2 += d * d
    return math.sqrt(d2)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _widen(v, f, lo, hi):
    if v < lo[f]:
        lo[f] = v
    if v > hi[f]:
        hi[f] = v


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _hermite_extremes(qa, ma, qb, mb, ds, f, lo, hi):
    """Widen ``[lo[f], hi[f]]`` by the cubic Hermite arc of joint ``f`` over one step.

    ``qa``, ``qb`` are the joint's values at the ends of the step, ``ma``,
    ``mb`` its rates ``dq_f/ds`` there and ``ds`` the step's arc length; where
    the rate changes sign the arc's extremum (error ``O(ds^4)``) is used.
    """
    _widen(qb, f, lo, hi)
    if ma * mb >= 0.0:
        return
    c1 = ma * ds
    c2 = 3.0 * (qb - qa) - (2.0 * ma + mb) * ds
    c3 = 2.0 * (qa - qb) + (ma + mb) * ds
    # p(u) = qa + c1 u + c2 u^2 + c3 u^3; p'(u) = c1 + 2 c2 u + 3 c3 u^2 = 0 on (0, 1)
    if abs(c3) <= 1e-12 * (abs(c1) + abs(c2)):
        u = -c1 / (2.0 * c2)
        if 0.0 < u < 1.0:
            _widen(qa + c1 * u + c2 * u * u, f, lo, hi)
        return
    disc = c2 * c2 - 3.0 * c3 * c1
    if disc < 0.0:
        return
    sq = math.sqrt(disc)
    for u in ((-c2 + sq) / (3.0 * c3), (-c2 - sq) / (3.0 * c3)):
        if 0.0 < u < 1.0:
            _widen(qa + u * (c1 + u * (c2 + u * c3)), f, lo, hi)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _copy_jac(src, dst):
    for i in range(src.shape[0]):
        for k in range(src.shape[1]):
            dst[i, k] = src[i, k]


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _band(x, params):
    """How many of the threshold mode's K thresholds ``x`` exceeds."""
    b = 0
    for i in range(int(params[P_K_COUNT])):
        if x > params[N_PARAMS + i]:
            b += 1
    return b


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _update_extremes(k, tb, summary):
    """Widen the K extremes of the summary by K at ``tb.qw`` (and keep the configurations)."""
    n = tb.qw.shape[0]
    if k > summary[S_K_MAX]:
        summary[S_K_MAX] = k
        for i in range(n):
            tb.q_kmax[i] = tb.qw[i]
    if k < summary[S_K_MIN_RECORDED]:
        summary[S_K_MIN_RECORDED] = k
        for i in range(n):
            tb.q_kmin[i] = tb.qw[i]


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _evaluate_bands(chain, tb, kb, summary, params):
    """:func:`_evaluate` at an accepted point in threshold mode (module docstring).

    Returns ``(K, critical joint, sigma_6 / sigma_1 of J)``; K is NaN and the
    joint -1 where K was not computed, and the ratio is 1 where the rank test
    certified it above ``rank_tol`` instead.
    """
    n = tb.qa.shape[0]
    count = int(params[P_K_COUNT])
    inv_len = 1.0 / params[P_LENGTH]
    tb.ku[2] = np.inf  # no bound of K at this point yet
    for i in range(n):
        tb.qw[i] = tb.qa[i]
    project_limits(tb.qw, chain)
    watch = (
        params[P_WATCH_MIN] > 0.0
        and summary[S_CROSSINGS] == 0
        and _band(summary[S_K_MIN_RECORDED], params) > 0
    )
    if watch:
        tangent_signs(tb.jac, tb.ta, kb)
    else:  # only the sign _orientation reads (crossings no longer matter, nor do the others)
        f_top = 0
        for i in range(n):
            if abs(tb.ta[i]) > abs(tb.ta[f_top]):
                f_top = i
        for i in range(n):
            kb.signs[i] = 0
        kb.signs[f_top] = det_sign(tb.jac, POSE_ROWS, kb.work, f_top)
    flipped = False
    for f in range(n):
        if kb.signs[f] != 0 and kb.signs[f] != tb.ref[f] and tb.ref[f] != 0:
            flipped = True
    exact = False
    k = np.nan
    worst = -1
    if watch and flipped:
        # the post-failure sigmas at both ends of the step, as the other mode keeps them
        k_measure(tb.jac_prev, POSE_ROWS, kb.k)
        for f in range(n):
            tb.sig_prev[f] = kb.k.sig[f]
        k, worst = k_measure(tb.jac, POSE_ROWS, kb.k)
        exact = True
    elif not _rank_certified(inv_len, params[P_RANK_TOL], tb.a, tb.rd, tb.uw[0], tb.ku):
        k, worst = k_measure(tb.jac, POSE_ROWS, kb.k)
        exact = True
    rank = 1.0
    floor = 0.0
    if exact:
        sigma1 = math.sqrt(max(kb.k.w[5], 0.0))
        rank = math.sqrt(max(kb.k.w[0], 0.0)) / sigma1 if sigma1 > 0.0 else 0.0
        floor = SIGMA_FLOOR * sigma1
    for f in range(n):
        sgn = kb.signs[f]
        if sgn != 0 and sgn != tb.ref[f]:
            if watch and tb.ref[f] != 0 and (kb.k.sig[f] > floor or tb.sig_prev[f] > floor):
                summary[S_CROSSINGS] += 1
            tb.ref[f] = sgn
    _copy_jac(tb.jac, tb.jac_prev)
    if not exact:
        b = _band(max(summary[S_K_MAX], params[P_K_KNOWN]), params)
        if b < count:  # an upper bound of K here: it skips k_above whose answer is False
            tb.ku[2] = _k_upper(tb.jac, inv_len, tb.a, tb.rd, tb.ku[3], tb.uw)
        if (
            b < count
            and not tb.ku[2] < params[N_PARAMS + b]
            and k_above(tb.jac, POSE_ROWS, params[N_PARAMS + b], kb.k)
        ):
            exact = True  # K rises into a higher band
        elif watch and summary[S_CROSSINGS] == 0:
            low = _band(summary[S_K_MIN_RECORDED], params) - 1
            if not k_above(tb.jac, POSE_ROWS, params[N_PARAMS + low], kb.k):
                exact = True  # K falls into a lower band
        if exact:
            k, worst = k_measure(tb.jac, POSE_ROWS, kb.k)
    if exact:
        _update_extremes(k, tb, summary)
    return k, worst, rank


#: :func:`_rank_certified` asks ``lambda_min`` above ``4 ratio^2 tr`` by this
#: relative margin (the rounding of its bound is about ``1e-10`` relative there).
RANK_MARGIN = 1e-3
#: :func:`_k_upper`: margins that cover the rounding of its bound of ``K^2``:
#: relative, absolute in ``zeta_f^2``, and absolute times ``tr(J J^T)`` and the
#: scaling's ``max(L^2, 1 / L^2)`` (the factorisation's backward error ``E``,
#: ``|E| <~ 6 eps tr(Jw Jw^T)``, moves the unscaled ``^f sigma^2`` by at most
#: ``|E| / min(D)^2``, and ``tr(Jw Jw^T) <= max(D)^2 tr(J J^T)``).
UPPER_REL = 1e-9
UPPER_ZETA = 1e-14
UPPER_TRACE = 1e-13


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _rank_certified(inv_len, ratio, a, rd, x, ku):
    """Certify ``sigma_6 / sigma_1`` of ``J`` above ``ratio`` from the corrector's factor.

    ``a`` holds ``L``, the Cholesky factor of ``Jw Jw^T = D J J^T D``
    (:func:`_factor`, ``D`` the scaling of the position rows by ``inv_len``)
    at the point. Then ``(J J^T)^{-1} = (X D)^T (X D)`` with ``X = L^{-1}``, so
    ``lambda_min(J J^T) >= 1 / |X D|_F^2`` (tight near a singularity, where
    one singular value of ``X D`` dominates) and ``tr(J J^T) = sum_i
    |L_i|^2 / D_ii^2``; True when ``1 / |X D|_F^2 > 4 ratio^2 tr`` (times
    ``1 + RANK_MARGIN``), the criterion of
    :func:`~ftrobot.kinematics.k_kernel.rank_above` without its second
    factorisation: ``sqrt(w[0] / w[m-1]) > 2 ratio``. False means "not
    certified" (compute the eigenvalues); always False below
    ``RANK_CERTIFY_MIN``. Writes ``rd = 1 / diag(L)`` and ``ku[3] = tr(J J^T)``
    (for :func:`_k_upper`) and the scratch ``x``.
    """
    if ratio < RANK_CERTIFY_MIN:
        return False
    for i in range(6):
        d = a[i, i]
        if not d > 0.0:
            return False
        rd[i] = 1.0 / d
    fro = 0.0
    for j in range(6):
        dj = inv_len if j < 3 else 1.0
        x[j] = rd[j]
        col = x[j] * x[j]
        for i in range(j + 1, 6):
            s = 0.0
            for k in range(j, i):
                s += a[i, k] * x[k]
            x[i] = -s * rd[i]
            col += x[i] * x[i]
        fro += col * dj * dj
    tr = 0.0
    for i in range(6):
        di = inv_len if i < 3 else 1.0
        r = 0.0
        for k in range(i + 1):
            r += a[i, k] * a[i, k]
        tr += r / (di * di)
    ku[3] = tr
    return fro * 4.0 * ratio * ratio * tr * (1.0 + RANK_MARGIN) < 1.0


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _k_upper(jac, inv_len, a, rd, tr, w):
    """An upper bound of K at the point from the corrector's factor, without K.

    For each failed joint ``f``, ``^f sigma_m^2`` is the root ``mu`` in ``[0,
    lambda_min(J J^T))`` of ``g(mu) = j_f^T (J J^T - mu I)^{-1} j_f = 1``
    (:mod:`~ftrobot.kinematics.k_kernel`). ``g`` is convex and increasing
    there, so it lies above its tangent at 0 and the root is at most where the
    tangent reaches 1:

    .. math:: {}^f\\sigma_m^2 \\le \\zeta_f^2 / |(J J^T)^{-1} j_f|^2, \\qquad
        \\zeta_f^2 = 1 - j_f^T (J J^T)^{-1} j_f,

    a first-order estimate where ``^f sigma_m`` is small (within 0.4% of K
    at the median point of Robot 1's loops, 13% at the 99th percentile).
    ``(J J^T)^{-1} = D Lw^{-T} Lw^{-1} D`` from ``a`` (:func:`_factor`, ``rd =
    1 / diag`` and ``tr = tr(J J^T)`` from :func:`_rank_certified`), one pair
    of triangular solves per joint, the joints side by side. Returns the least
    bound, with margins for rounding (``UPPER_*``): only the threshold mode's
    tests read it, to skip a :func:`~ftrobot.kinematics.k_kernel.k_above`
    whose answer it proves False. ``w`` is ``8 x n`` scratch.
    """
    if jac.shape[1] == 7:  # the size known to the compiler: 200 against 310 ns a call
        return _k_upper_rows(jac, inv_len, a, rd, tr, w, 7)
    return _k_upper_rows(jac, inv_len, a, rd, tr, w, jac.shape[1])


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _k_upper_rows(jac, inv_len, a, rd, tr, w, n):
    """:func:`_k_upper` for ``n`` joints."""
    for i in range(6):  # y = Lw^{-1} D j_f
        di = inv_len if i < 3 else 1.0
        for f in range(n):
            w[i, f] = jac[i, f] * di
        for k in range(i):
            aik = a[i, k]
            for f in range(n):
                w[i, f] -= aik * w[k, f]
        ri = rd[i]
        for f in range(n):
            w[i, f] *= ri
    for f in range(n):
        w[6, f] = 0.0
        w[7, f] = 0.0
    for i in range(6):
        for f in range(n):
            w[6, f] += w[i, f] * w[i, f]  # j_f^T (J J^T)^{-1} j_f
    for i in range(5, -1, -1):  # z = Lw^{-T} y; (J J^T)^{-1} j_f = D z
        for k in range(i + 1, 6):
            aki = a[k, i]
            for f in range(n):
                w[i, f] -= aki * w[k, f]
        di = inv_len if i < 3 else 1.0
        ri = rd[i]
        for f in range(n):
            w[i, f] *= ri
            v = w[i, f] * di
            w[7, f] += v * v
    best = np.inf
    for f in range(n):
        if w[7, f] > 0.0:
            best = min(best, (max(1.0 - w[6, f], 0.0) + UPPER_ZETA) / w[7, f])
    scale = max(inv_len * inv_len, 1.0 / (inv_len * inv_len))
    return math.sqrt(best * (1.0 + UPPER_REL) + UPPER_TRACE * tr * scale)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _weyl(jac, jac_prev):
    """``|J - J_prev|_F``, a bound of the spectral norm ``|J - J_prev|_2``.

    By Weyl's inequality no singular value of any ``^f J`` moves by more
    than this between the two points.
    """
    s = 0.0
    for i in range(jac.shape[0]):
        for k in range(jac.shape[1]):
            d = jac[i, k] - jac_prev[i, k]
            s += d * d
    return math.sqrt(s)


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _push(oq, ot, hs, bound, ds, rev, q, t, k, sig, tb):
    """Shift the peak refinement's window: a step from ``oq`` along ``ot`` (length ``hs``) to ``q``.

    The window holds the last three points (``tb.pq``, ``tb.pt``, ``tb.pk``,
    newest last; ``tb.psig``: their post-failure sigmas ``sig``) and the two
    steps between them (``tb.sq``, ``tb.st``, ``tb.sv``: origin, tangent,
    predictor length, Weyl bound ``D``, arc length ``ds`` and ``rev`` 1 when
    the origin is the later of the step's two points).
    """
    n = q.shape[0]
    for i in range(n):
        tb.sq[0, i] = tb.sq[1, i]
        tb.st[0, i] = tb.st[1, i]
    for c in range(4):
        tb.sv[0, c] = tb.sv[1, c]
    for i in range(n):
        tb.sq[1, i] = oq[i]
        tb.st[1, i] = ot[i]
    tb.sv[1, 0] = hs
    tb.sv[1, 1] = bound
    tb.sv[1, 2] = rev
    tb.sv[1, 3] = ds
    for r in range(2):
        for i in range(n):
            tb.pq[r, i] = tb.pq[r + 1, i]
            tb.pt[r, i] = tb.pt[r + 1, i]
            tb.psig[r, i] = tb.psig[r + 1, i]
        tb.pk[r] = tb.pk[r + 1]
    for i in range(n):
        tb.pq[2, i] = q[i]
        tb.pt[2, i] = t[i]
        tb.psig[2, i] = sig[i]
    tb.pk[2] = k


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _offer(k, q, chain, tb, summary):
    """Widen the K extremes by K at the loop point ``q`` (kept within the limits)."""
    for i in range(q.shape[0]):
        tb.qw[i] = q[i]
    project_limits(tb.qw, chain)
    _update_extremes(k, tb, summary)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _window_k(r, chain, tb, kb, summary):
    """K at point ``r`` of the window, computed (and offered to the extremes) if not known."""
    if math.isnan(tb.pk[r]):
        fk_jac(tb.pq[r], chain, tb.r, tb.p, tb.jac)
        tb.pk[r], _w = k_measure(tb.jac, POSE_ROWS, kb.k)
        summary[S_WINDOW_K] += 1
        for i in range(tb.pq.shape[1]):
            tb.psig[r, i] = kb.k.sig[i]
        _offer(tb.pk[r], tb.pq[r], chain, tb, summary)
    return tb.pk[r]


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _critical(sig):
    """The failed joint of least post-failure sigma (K's critical joint)."""
    w = 0
    for f in range(sig.shape[0]):
        if sig[f] < sig[w]:
            w = f
    return w


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _loop_value(j, h, sign, chain, params, tb, kb):
    """``sign`` times K at the loop point of step ``j`` of the window at predictor length ``h``.

    The point goes into ``tb.x`` and its post-failure sigmas into ``kb.k.sig``;
    ``-inf`` when the corrector fails or the point leaves the limits of a
    joint that does not turn fully.
    """
    ok, k = point_on_loop(tb.sq[j], tb.st[j], h, chain, params, tb, kb)
    if not ok:
        return -np.inf
    for i in range(tb.x.shape[0]):
        if not chain.wraps[i] and (tb.x[i] < chain.lower[i] or tb.x[i] > chain.upper[i]):
            return -np.inf
    return sign * k


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _keep(f, best, tb):
    """The better of ``f`` and ``best``; the point ``tb.x`` goes into ``tb.qbest`` if ``f``."""
    if f > best:
        for i in range(tb.x.shape[0]):
            tb.qbest[i] = tb.x[i]
        return f
    return best


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _golden(j, lo, hi, sign, smooth, best, chain, params, tb, kb):
    """Golden-section search of ``sign`` K over ``[lo, hi]`` (predictor lengths of step ``j``).

    Stops when the interval ``w`` bounds the error: ``w D / |h|`` (the step's
    slope bound) in general, ``w^2 D / h^2`` while every point has the critical
    joint ``smooth`` (a smooth extreme of one ``^f sigma``; -1: none).
    Returns ``(best, evaluations)``.
    """
    golden = (math.sqrt(5.0) - 1.0) / 2.0
    hs = abs(tb.sv[j, 0])
    slope = tb.sv[j, 1] / hs
    x1 = hi - golden * (hi - lo)
    f1 = _loop_value(j, x1, sign, chain, params, tb, kb)
    best = _keep(f1, best, tb)
    if _critical(kb.k.sig) != smooth:
        smooth = -1
    x2 = lo + golden * (hi - lo)
    f2 = _loop_value(j, x2, sign, chain, params, tb, kb)
    best = _keep(f2, best, tb)
    if _critical(kb.k.sig) != smooth:
        smooth = -1
    evals = 2
    while evals < REFINE_MAX_EVALS:
        w = hi - lo
        if w * slope * (w / hs if smooth >= 0 else 1.0) <= REFINE_TOL:
            break
        if f1 >= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - golden * (hi - lo)
            f1 = _loop_value(j, x1, sign, chain, params, tb, kb)
            best = _keep(f1, best, tb)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + golden * (hi - lo)
            f2 = _loop_value(j, x2, sign, chain, params, tb, kb)
            best = _keep(f2, best, tb)
        if _critical(kb.k.sig) != smooth:
            smooth = -1
        evals += 1
    return best, evals


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _kink(j, lo, hi, a, b, gl, gh, best, chain, params, tb, kb):
    """The largest K on a kink: where ``^a sigma = ^b sigma`` in ``[lo, hi]`` (Illinois method).

    ``gl = ^a sigma - ^b sigma <= 0`` at ``lo`` (``a`` critical there), ``gh >= 0``
    at ``hi`` (``b`` critical). Returns ``(best, evaluations, done, lo, hi)``;
    not done when a trial fails or has another critical joint (a golden-section
    search of the bracket ``[lo, hi]`` then takes over).
    """
    slope = tb.sv[j, 1] / abs(tb.sv[j, 0])
    side = 0
    evals = 0
    while evals < REFINE_MAX_EVALS:
        if (hi - lo) * slope <= REFINE_TOL:
            return best, evals, True, lo, hi
        u = (lo * gh - hi * gl) / (gh - gl)
        if not lo < u < hi:
            u = 0.5 * (lo + hi)
        f = _loop_value(j, u, 1.0, chain, params, tb, kb)
        evals += 1
        if f == -np.inf:
            return best, evals, False, lo, hi
        best = _keep(f, best, tb)
        w = _critical(kb.k.sig)
        if w != a and w != b:
            return best, evals, False, lo, hi
        g = kb.k.sig[a] - kb.k.sig[b]
        if abs(g) <= REFINE_TOL:  # K at u is within |g| of the crossing's
            return best, evals, True, lo, hi
        if g < 0.0:
            lo, gl = u, g
            if side < 0:
                gh *= 0.5
            side = -1
        else:
            hi, gh = u, g
            if side > 0:
                gl *= 0.5
            side = 1
    return best, evals, True, lo, hi


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _refine(j, sign, chain, params, tb, kb, summary):
    """Search step ``j`` of the window for a larger (``sign`` 1) or smaller (-1) K; offer it.

    Each trial point is :func:`point_on_loop` at a predictor length between 0
    (the step's origin) and the step's own (its end), so every trial is a
    point of the loop with the start's pose. A maximum where the critical
    joint differs at the step's ends is a kink, the crossing of two
    ``^f sigma`` (:func:`_kink`); otherwise, and for minima, golden section
    (:func:`_golden`).
    """
    hs = tb.sv[j, 0]
    if hs == 0.0:
        return
    rev = int(tb.sv[j, 2])
    p0, p1 = j + rev, j + 1 - rev  # the window points at predictor lengths 0 and hs
    if hs > 0.0:
        lo, plo, hi, phi = 0.0, p0, hs, p1
    else:
        lo, plo, hi, phi = hs, p1, 0.0, p0
    a = _critical(tb.psig[plo])
    b = _critical(tb.psig[phi])
    best = -np.inf
    evals = 0
    done = False
    if sign > 0.0 and a != b:
        gl = tb.psig[plo, a] - tb.psig[plo, b]
        gh = tb.psig[phi, a] - tb.psig[phi, b]
        if gl <= 0.0 <= gh and gh > gl:
            best, evals, done, lo, hi = _kink(j, lo, hi, a, b, gl, gh, best, chain, params, tb, kb)
    if not done:
        best, more = _golden(j, lo, hi, sign, a if a == b else -1, best, chain, params, tb, kb)
        evals += more
    summary[S_REFINED] += 1
    summary[S_REFINE_EVALS] += evals
    if best > -np.inf:
        _offer(sign * best, tb.qbest, chain, tb, summary)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _band_target(side, params, summary, pk, sv, jmid, kbk, kup):
    """The threshold mode's test at the window's middle point, before any search (:func:`_examine`).

    ``side`` 1: the next threshold ``c`` above the largest K, if K at the
    middle point exceeds ``c - D / 2``; ``side`` -1 (while the least K is
    followed): the threshold below the least K, if K there is not above
    ``c + D / 2``. Otherwise NaN. K is :func:`k_above` on the middle point's
    kept Jacobian ``jmid`` when not known and its upper bound ``kup``
    (:func:`_k_upper`) is not below the threshold. Its arguments are the few
    arrays it reads, as it runs at every step: a call passes named tuples by value.
    """
    count = int(params[P_K_COUNT])
    half = 0.5 * max(sv[0, 1], sv[1, 1])
    if side > 0:
        b = _band(max(summary[S_K_MAX], params[P_K_KNOWN]), params)
        if b < count:
            c = params[N_PARAMS + b]
            if _k_above_mid(c - half, pk, jmid, kbk, kup):
                return c
        return np.nan
    if params[P_WATCH_MIN] > 0.0 and summary[S_CROSSINGS] == 0:
        low = _band(summary[S_K_MIN_RECORDED], params) - 1
        if low >= 0:
            c = params[N_PARAMS + low]
            if not _k_above_mid(c + half, pk, jmid, kbk, kup):
                return c
    return np.nan


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _k_above_mid(c, pk, jmid, kbk, kup):
    """Whether K at the window's middle point exceeds ``c`` (True if ``c < 0``).

    ``kup`` is an upper bound of K there (``inf`` if none): below ``c`` it
    answers False without :func:`k_above`.
    """
    if not math.isnan(pk[1]):
        return pk[1] > c
    if c < 0.0:
        return True
    if kup < c:
        return False
    return k_above(jmid, POSE_ROWS, c, kbk)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _model_bound(j, side, tb):
    """The chord bound of K on step ``j`` of the window: largest (``side`` 1) or least (-1).

    With ``a``, ``b`` the critical joints at the step's ends, K on the step is
    at most ``min(^a sigma, ^b sigma)``; their chords meet where a kink would
    be, and each function departs from its chord by at most ``kappa L^2 / 8``
    (``kappa`` its curvature, here the second difference over the window's
    three points, times :data:`MODEL_SAFETY`). The least K is at least the
    smaller end's K less that term (the chords of all ``^f sigma`` are
    linear, so their minimum is least at an end).
    """
    p, r = j, j + 1
    a = _critical(tb.psig[p])
    b = _critical(tb.psig[r])
    d1 = tb.sv[0, 3]
    d2 = tb.sv[1, 3]
    kappa = 0.0
    if d1 > 0.0 and d2 > 0.0:
        for f in (a, b):
            c = (
                tb.psig[0, f] / (d1 * (d1 + d2))
                - tb.psig[1, f] / (d1 * d2)
                + tb.psig[2, f] / (d2 * (d1 + d2))
            )
            kappa = max(kappa, 2.0 * abs(c))
    length = tb.sv[j, 3]
    margin = MODEL_SAFETY * kappa * length * length / 8.0
    if side < 0:
        return min(tb.pk[p], tb.pk[r]) - margin
    top = max(tb.pk[p], tb.pk[r])
    if a != b:
        g0 = tb.psig[p, a] - tb.psig[p, b]
        g1 = tb.psig[r, a] - tb.psig[r, b]
        if g1 != g0:
            u = min(max(-g0 / (g1 - g0), 0.0), 1.0)
            sa = tb.psig[p, a] + u * (tb.psig[r, a] - tb.psig[p, a])
            sb = tb.psig[p, b] + u * (tb.psig[r, b] - tb.psig[p, b])
            top = max(top, min(sa, sb))
    return top + margin


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _refine_extremes(side, target, chain, params, tb, kb, summary):
    """Refine the steps beside the window's middle point if it is a local extreme of K.

    ``side`` 1: a local maximum (K there at least its neighbours'), each
    step whose bound (the smaller of Weyl's ``(K_a + K_b + D) / 2`` and
    :func:`_model_bound`) exceeds ``target`` is searched for a larger K;
    ``side`` -1: a local minimum, each step whose bound (the larger of
    ``(K_a + K_b - D) / 2`` and the model's) is below ``target`` for a smaller one.
    """
    ka = _window_k(0, chain, tb, kb, summary)
    km = _window_k(1, chain, tb, kb, summary)
    kz = _window_k(2, chain, tb, kb, summary)
    if side * (km - ka) < 0.0 or side * (km - kz) < 0.0:
        return
    for j in range(2):
        k_end = ka if j == 0 else kz
        weyl = 0.5 * (km + k_end + side * tb.sv[j, 1])
        model = _model_bound(j, side, tb)
        bound = min(weyl, model) if side > 0 else max(weyl, model)
        if side * (bound - target) > 0.0:
            _refine(j, float(side), chain, params, tb, kb, summary)
            if side > 0:
                target = max(target, summary[S_K_MAX])
            else:
                target = min(target, summary[S_K_MIN_RECORDED])


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _extreme(pk, low):
    """Whether the window's middle K is a local maximum (or, with ``low``, minimum)."""
    if pk[1] >= pk[0] and pk[1] >= pk[2]:
        return True
    return low and pk[1] <= pk[0] and pk[1] <= pk[2]


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _examine(chain, params, tb, kb, summary):
    """Peak refinement at the window's middle point (module docstring, ``docs/self_motion.md``).

    K at a recorded point need not be K's largest value near it: K is the
    least of ``n`` smooth functions and its peaks are kinks between points.
    K on a step from ``a`` to ``b`` is at most ``(K_a + K_b + D) / 2`` (Weyl's
    inequality: no ``^f sigma`` moves faster than ``|J - J_a|_2``), so only the
    steps beside a local maximum whose bound exceeds the largest K so far are
    searched, and beside a local minimum whose bound is below the least K so
    far (while the least K is followed: no crossing yet). In threshold mode
    the targets are the next threshold above the largest K and below the
    least K, and K is computed at the three points only when the middle one
    lies within ``D / 2`` of that threshold (:func:`k_above`).
    """
    count = int(params[P_K_COUNT])
    if count == 0:
        _refine_extremes(1, summary[S_K_MAX], chain, params, tb, kb, summary)
        if summary[S_CROSSINGS] == 0:
            _refine_extremes(-1, summary[S_K_MIN_RECORDED], chain, params, tb, kb, summary)
        return
    for side in (1, -1):
        c = _band_target(side, params, summary, tb.pk, tb.sv, tb.jmid, kb.k, tb.ku[1])
        if not math.isnan(c):
            _refine_extremes(side, c, chain, params, tb, kb, summary)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _evaluate(chain, tb, kb, summary, start, params):
    """K, critical joint, determinant signs and crossings at ``tb.qa`` (``tb.jac`` there).

    Updates the K extremes, the crossing count and ``tb.qw`` (``qa`` within the
    limits). Returns ``(K, critical joint, sigma_6 / sigma_1 of J)``. Past the
    start in threshold mode, :func:`_trace_direction` calls :func:`_evaluate_bands`.
    """
    n = tb.qa.shape[0]
    k, worst = k_measure(tb.jac, POSE_ROWS, kb.k)
    sigma1 = math.sqrt(max(kb.k.w[5], 0.0))
    rank = math.sqrt(max(kb.k.w[0], 0.0)) / sigma1 if sigma1 > 0.0 else 0.0
    if start:  # no tangent yet
        det_signs(tb.jac, POSE_ROWS, kb.work, kb.signs)
    else:
        tangent_signs(tb.jac, tb.ta, kb)
    for i in range(n):
        tb.qw[i] = tb.qa[i]
    project_limits(tb.qw, chain)
    if start:
        _copy_jac(tb.jac, tb.jac0)
        for f in range(n):
            tb.ref0[f] = kb.signs[f]
            tb.sig0[f] = kb.k.sig[f]
        summary[S_K_START] = k
        summary[S_K_MIN_RECORDED] = k
        summary[S_K_MAX] = k
        for i in range(n):
            tb.q_kmin[i] = tb.qw[i]
            tb.q_kmax[i] = tb.qw[i]
        return k, worst, rank
    floor = SIGMA_FLOOR * sigma1
    for f in range(n):
        sgn = kb.signs[f]
        if sgn != 0 and sgn != tb.ref[f]:
            if tb.ref[f] != 0 and (kb.k.sig[f] > floor or tb.sig_prev[f] > floor):
                summary[S_CROSSINGS] += 1
            tb.ref[f] = sgn
        tb.sig_prev[f] = kb.k.sig[f]
    _update_extremes(k, tb, summary)
    return k, worst, rank


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _record(idx, s, k, worst, tb, kb, pts):
    """Store the point ``tb.qw`` as row ``idx`` of ``pts`` if there is room."""
    if idx >= pts.q.shape[0]:
        return
    for i in range(tb.qw.shape[0]):
        pts.q[idx, i] = tb.qw[i]
        pts.signs[idx, i] = kb.signs[i]
    pts.s[idx] = s
    pts.k[idx] = k
    pts.worst[idx] = worst


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _swap_rows(pts, i, j):
    n = pts.q.shape[1]
    for c in range(n):
        pts.q[i, c], pts.q[j, c] = pts.q[j, c], pts.q[i, c]
        pts.signs[i, c], pts.signs[j, c] = pts.signs[j, c], pts.signs[i, c]
    pts.s[i], pts.s[j] = pts.s[j], pts.s[i]
    pts.k[i], pts.k[j] = pts.k[j], pts.k[i]
    pts.worst[i], pts.worst[j] = pts.worst[j], pts.worst[i]


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _reverse(pts, lo, hi):
    """Reverse rows ``lo .. hi - 1`` of ``pts`` in place."""
    i, j = lo, hi - 1
    while i < j:
        _swap_rows(pts, i, j)
        i += 1
        j -= 1


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def tangent_signs(jac, t, kb):
    """The signs of the ``n`` post-failure determinants ``det(^f J)`` into ``kb.signs``.

    ``t`` is a unit null vector of ``J`` (the tangent at the point). The minors
    ``c_f = (-1)^f det(^f J)`` form a null vector of ``J`` (see
    :func:`_orientation`), so ``c = det([J; t^T]) t`` and ``sign(det(^f J)) =
    (-1)^f o sign(t_f)``, ``o`` the sign of ``det([J; t^T])``. ``o`` comes from
    one determinant, that of the joint ``f`` of largest ``|t_f|`` (the one
    :func:`_orientation` reads, and which it keeps as computed), instead of
    ``n`` determinants (:func:`~ftrobot.kinematics.k_kernel.det_signs`,
    about 1.1 us more per point). Both ways the sign is exact unless ``^f J`` is
    within rounding of singular, where either is decided by rounding (and the
    crossings count only sigmas above ``SIGMA_FLOOR``);
    ``tests/kinematics/test_self_motion.py`` checks the recorded signs against
    numpy's determinants at every traced point.
    """
    n = t.shape[0]
    f_top = 0
    for i in range(n):
        if abs(t[i]) > abs(t[f_top]):
            f_top = i
    s_top = det_sign(jac, POSE_ROWS, kb.work, f_top)
    o = (1 if t[f_top] > 0.0 else -1) * (1 if f_top % 2 == 0 else -1) * s_top
    for f in range(n):
        parity = 1 if f % 2 == 0 else -1
        kb.signs[f] = o * parity * (1 if t[f] > 0.0 else (-1 if t[f] < 0.0 else 0))
    kb.signs[f_top] = s_top


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _orientation(t, signs):
    """Sign of ``det([J; t^T])`` from the signs of the post-failure determinants.

    The minors ``c_f = (-1)^f det(^f J)`` form a null vector of ``J`` (expand
    ``det([J; v^T])`` along its last row), so ``det([J; t^T]) = t . c`` and, as
    ``t`` is parallel to ``c``, its sign is ``sign(t_f) (-1)^f sign(det(^f J))``
    for the joint ``f`` of largest ``|t_f|``. It changes sign exactly where the
    trace passes a point where ``J`` loses rank (a simple bifurcation). 0 if
    that determinant is exactly 0.
    """
    f = 0
    for i in range(t.shape[0]):
        if abs(t[i]) > abs(t[f]):
            f = i
    parity = 1 if f % 2 == 0 else -1
    return (1 if t[f] > 0.0 else -1) * parity * signs[f]


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _mark_limit(x, chain, limit):
    """Set the :data:`AT_LOWER` / :data:`AT_UPPER` bit of the one joint ``x`` has beyond its limits.

    ``x`` is the corrected point a ``JOINT_LIMIT`` stop rejected. When several
    joints are beyond their limits none is marked (which of them the loop meets
    first is not known).
    """
    beyond = -1
    bit = 0
    for i in range(x.shape[0]):
        if chain.wraps[i]:
            continue
        if x[i] < chain.lower[i]:
            b = AT_LOWER
        elif x[i] > chain.upper[i]:
            b = AT_UPPER
        else:
            continue
        if beyond >= 0:
            return
        beyond = i
        bit = b
    if beyond >= 0:
        limit[beyond] |= bit


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _trace_direction(sign, idx, chain, params, tb, kb, pts, summary):
    """Follow the loop from ``tb.q0`` along ``sign * tb.t0``; returns ``(stop code, idx)``.

    ``idx`` is the next free row of ``pts``; every accepted point is recorded.
    """
    n = tb.q0.shape[0]
    wraps, lower, upper = chain.wraps, chain.lower, chain.upper
    h_max = params[P_STEP]
    h_min = params[P_MIN_STEP]
    max_length = params[P_MAX_LENGTH]
    max_steps = params[P_MAX_STEPS]
    max_turn = params[P_MAX_TURN]
    rank_tol = params[P_RANK_TOL]
    close_tol = params[P_CLOSE_TOL]
    inv_len = 1.0 / params[P_LENGTH]
    for i in range(n):
        tb.qa[i] = tb.q0[i]
        tb.ta[i] = sign * tb.t0[i]
        tb.ref[i] = tb.ref0[i]
        tb.sig_prev[i] = tb.sig0[i]
    _copy_jac(tb.jac0, tb.jac_prev)
    refine = params[P_REFINE] > 0.0
    banded = params[P_K_COUNT] > 0
    _copy_jac(tb.jac0, tb.jlast)
    tb.ku[0] = np.inf  # no bound of K (threshold mode) at the window's points yet
    tb.ku[1] = np.inf
    window = 1  # points in the peak refinement's window
    if sign < 0.0 and tb.fv[3] > 0.0:  # the forward direction's first step ends at q0 too
        _push(tb.q0, tb.t0, tb.fv[1], tb.fv[2], tb.fv[4], 1.0, tb.fq, tb.t0, tb.fv[0], tb.fsig, tb)
        window = 2
    _push(tb.q0, tb.ta, 0.0, 0.0, 0.0, 0.0, tb.q0, tb.ta, summary[S_K_START], tb.sig0, tb)
    if window == 2:  # _push moved the forward step out of the newest slot: put it back
        for i in range(n):
            tb.sq[1, i] = tb.q0[i]
            tb.st[1, i] = tb.t0[i]
        tb.sv[1, 0] = tb.fv[1]
        tb.sv[1, 1] = tb.fv[2]
        tb.sv[1, 2] = 1.0
        tb.sv[1, 3] = tb.fv[4]
    orient = _orientation(tb.ta, tb.ref0)
    h = h_max
    s = 0.0
    left = False  # has been more than 2 h from the start
    aim = True  # may aim at the start (off after an aimed step that failed to close in)
    while True:
        if summary[S_STEPS] >= max_steps:
            return MAX_STEPS, idx
        if summary[S_LENGTH] >= max_length:
            return MAX_LENGTH, idx
        d = _distance_to_start(tb.qa, tb.q0, wraps, tb.dq)
        hs = h
        closing = False
        if left and aim and d <= h:
            proj = 0.0
            for i in range(n):
                proj += tb.ta[i] * tb.dq[i]
            if abs(proj) >= CLOSE_ALIGN * d:  # the start lies ahead along the loop: aim at it
                hs = proj
                closing = True
        d_before = d
        for i in range(n):
            tb.x[i] = tb.qa[i] + hs * tb.ta[i]
        outcome, iters = correct(tb.x, hs, chain, params, tb)
        turn = 0.0
        if outcome == _OK:
            if _null_projection(tb.jac, inv_len, tb.a, tb.ta, tb.e, tb.y, tb.t2) <= 1e-12:
                outcome = _RANK
            else:
                diff2 = 0.0
                for i in range(n):
                    diff2 += (tb.t2[i] - tb.ta[i]) ** 2
                turn = 2.0 * math.asin(min(1.0, 0.5 * math.sqrt(diff2)))
                if turn > max_turn:
                    outcome = _TURN
        if outcome == _OK:
            for i in range(n):
                if not wraps[i] and (tb.x[i] < lower[i] or tb.x[i] > upper[i]):
                    outcome = _LIMIT
        if outcome != _OK:
            summary[S_REJECTED] += 1
            h = min(h, abs(hs)) * 0.5 if closing else h * 0.5
            if h < h_min:
                if outcome != _LIMIT:
                    return SINGULAR, idx
                _mark_limit(tb.x, chain, tb.limit)
                return JOINT_LIMIT, idx
            continue
        # accept: arc length of the step from its chord and the tangent turn
        chord2 = 0.0
        for i in range(n):
            chord2 += (tb.x[i] - tb.qa[i]) ** 2
        chord = math.sqrt(chord2)
        half = 0.5 * turn
        ds = chord * (1.0 + half * half / 6.0 if half < 1e-4 else half / math.sin(half))
        travel = 1.0 if hs >= 0.0 else -1.0
        for f in range(n):
            _hermite_extremes(
                tb.qa[f], travel * tb.ta[f], tb.x[f], travel * tb.t2[f], ds, f, tb.lo, tb.hi
            )
        s += travel * ds
        summary[S_LENGTH] += travel * ds
        for i in range(n):
            tb.qa[i] = tb.x[i]
            tb.ta[i] = tb.t2[i]
        if banded:
            k, worst, rank = _evaluate_bands(chain, tb, kb, summary, params)
        else:
            k, worst, rank = _evaluate(chain, tb, kb, summary, False, params)
        _record(idx, sign * s, k, worst, tb, kb, pts)
        idx += 1
        summary[S_STEPS] += 1
        if refine:
            bound = WEYL_MARGIN * _weyl(tb.jac, tb.jlast)
            _copy_jac(tb.jlast, tb.jmid)  # the newest point becomes the middle one
            _copy_jac(tb.jac, tb.jlast)
            tb.ku[1] = tb.ku[0]
            tb.ku[0] = tb.ku[2] if banded else np.inf
            _push(tb.pq[2], tb.pt[2], hs, bound, ds, 0.0, tb.qa, tb.ta, k, kb.k.sig, tb)
            if sign > 0.0 and tb.fv[3] == 0.0:  # the forward direction's first step
                for i in range(n):
                    tb.fq[i] = tb.qa[i]
                    tb.fsig[i] = kb.k.sig[i]
                tb.fv[0] = k
                tb.fv[1] = hs
                tb.fv[2] = bound
                tb.fv[3] = 1.0
                tb.fv[4] = ds
            window = min(window + 1, 3)
            if window == 3 and banded:  # _examine's threshold mode, its tests first
                for side in (1, -1):
                    c = _band_target(side, params, summary, tb.pk, tb.sv, tb.jmid, kb.k, tb.ku[1])
                    if not math.isnan(c):
                        _refine_extremes(side, c, chain, params, tb, kb, summary)
            elif window == 3 and _extreme(tb.pk, summary[S_CROSSINGS] == 0):
                _examine(chain, params, tb, kb, summary)
        o = _orientation(tb.ta, kb.signs)
        if rank <= rank_tol or (o != 0 and orient != 0 and o != orient):
            return SINGULAR, idx  # J lost rank at this point or on the step to it
        if o != 0:
            orient = o
        d = _distance_to_start(tb.qa, tb.q0, wraps, tb.dq)
        if left and d <= close_tol:
            if refine and sign > 0.0 and tb.fv[3] > 0.0 and window >= 2:
                # the closing point is the start: its next step is the first one
                f = tb.fv
                _copy_jac(tb.jlast, tb.jmid)
                tb.ku[1] = tb.ku[0]
                _push(tb.q0, tb.t0, f[1], f[2], f[4], 0.0, tb.fq, tb.t0, f[0], tb.fsig, tb)
                _examine(chain, params, tb, kb, summary)
            return CLOSED, idx
        if closing and d > 0.5 * d_before:
            aim = False  # the start is beside this part of the loop, not on it
        if d > 2.0 * h:
            left = True
            aim = True
        if not closing and iters <= EASY_NEWTON and turn <= 0.5 * max_turn:
            h = min(h * GROW, h_max)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def initial_tangent(tb, inv_len):
    """The unit null vector of ``J`` at the start into ``tb.t0`` (``tb.jac``, ``tb.a`` there).

    It is the null-space projection of the unit vector ``e_j`` of the joint
    that moves most along the self-motion (largest ``1 - (J^+ J)_jj``), so
    that joint increases in the forward direction. Returns that projection's norm.
    """
    n = tb.q0.shape[0]
    best = -1.0
    jbest = 0
    for j in range(n):
        for i in range(n):
            tb.dq[i] = 0.0
        tb.dq[j] = 1.0
        norm = _null_projection(tb.jac, inv_len, tb.a, tb.dq, tb.e, tb.y, tb.t2)
        if norm > best:
            best = norm
            jbest = j
    for i in range(n):
        tb.dq[i] = 0.0
    tb.dq[jbest] = 1.0
    return _null_projection(tb.jac, inv_len, tb.a, tb.dq, tb.e, tb.y, tb.t0)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def trace_loop(q0, chain, params, tb, kb, pts, summary):
    """Trace the self-motion through ``q0`` (an n = 7 arm, 6-D pose); returns the point count.

    Follows the loop forward from ``q0``; unless it closes or a budget
    (``max_length``, ``max_steps``) runs out, traces backward from ``q0`` too
    and orders the points along the whole arc. Writes the summary (indices
    ``S_*``), ``tb.ranges``, ``tb.lo``, ``tb.hi``, ``tb.limit``, ``tb.q_kmin``
    and ``tb.q_kmax``. A start where
    ``sigma_6 / sigma_1`` of ``J`` is below ``rank_tol`` stops at once with
    ``SINGULAR_START``.

    Args:
        q0: Start configuration [rad] (full-turn joints may lie outside their limits).
        chain: :class:`~ftrobot.kinematics.chain.ChainArrays` of the arm.
        params: Parameter vector (indices ``P_*``).
        tb: :class:`TraceBuffers`.
        kb: :class:`~ftrobot.kinematics.k_kernel.TrackBuffers`.
        pts: :class:`TracePoints`; rows beyond its capacity are not recorded.
        summary: ``SUMMARY_SIZE`` floats, overwritten.
    """
    n = q0.shape[0]
    two_pi = 2.0 * math.pi
    inv_len = 1.0 / params[P_LENGTH]
    for i in range(summary.shape[0]):
        summary[i] = 0.0
    summary[S_BACKWARD] = NOT_TRACED
    for i in range(n):
        tb.q0[i] = q0[i]
        tb.qa[i] = q0[i]
        tb.lo[i] = q0[i]
        tb.hi[i] = q0[i]
        tb.limit[i] = 0
    tb.fv[3] = 0.0  # no forward step yet (peak refinement)
    set_target(q0, chain, tb)
    k0, worst0, rank0 = _evaluate(chain, tb, kb, summary, True, params)
    summary[S_RANK_START] = rank0
    _record(0, 0.0, k0, worst0, tb, kb, pts)
    count = 1
    regular = rank0 > params[P_RANK_TOL] and _factor(tb.jac, inv_len, tb.a)
    if not regular or initial_tangent(tb, inv_len) <= 1e-12:
        summary[S_STOP] = SINGULAR_START
        summary[S_FORWARD] = SINGULAR_START
        summary[S_COUNT] = count
        summary[S_K_MIN] = k0
        for i in range(n):
            tb.ranges[i] = 0.0
        return count
    forward, count = _trace_direction(1.0, count, chain, params, tb, kb, pts, summary)
    summary[S_FORWARD] = forward
    stop = forward
    closed = forward == CLOSED
    winding_q = tb.qa  # the end of the forward direction (unwrapped)
    if forward == JOINT_LIMIT or forward == SINGULAR:
        nf = count
        backward, count = _trace_direction(-1.0, count, chain, params, tb, kb, pts, summary)
        summary[S_BACKWARD] = backward
        if backward == CLOSED:
            stop = CLOSED
            closed = True
        elif backward == MAX_LENGTH or backward == MAX_STEPS:
            stop = backward
        elif backward == SINGULAR or forward == SINGULAR:
            stop = SINGULAR
        else:
            stop = JOINT_LIMIT
        if count <= pts.q.shape[0]:
            _reverse(pts, 0, count)
            _reverse(pts, count - nf, count)
            summary[S_START_INDEX] = count - nf
    summary[S_STOP] = stop
    summary[S_COUNT] = min(count, pts.q.shape[0])
    total = 0.0
    for f in range(n):
        r = tb.hi[f] - tb.lo[f]
        if chain.wraps[f]:
            if closed and abs(winding_q[f] - tb.q0[f]) > math.pi:
                r = two_pi  # a full turn of this joint around the loop
            r = min(r, two_pi)
        tb.ranges[f] = r
        total += r
    summary[S_SIZE] = total / (n * two_pi)
    summary[S_K_MIN] = 0.0 if summary[S_CROSSINGS] > 0 else summary[S_K_MIN_RECORDED]
    if params[P_K_COUNT] > 0 and not params[P_WATCH_MIN] > 0.0:
        summary[S_K_MIN] = np.nan  # threshold mode without the least K: not followed
    return count


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def point_on_loop(qa, ta, h, chain, params, tb, kb):
    """The loop point a predictor step ``h`` along ``ta`` from the loop point ``qa`` leads to.

    The pose held is ``tb.tp``, ``tb.tr`` (:func:`set_target`). The corrected
    point goes into ``tb.x``. Returns ``(True, K there)``, or ``(False, nan)``
    when the corrector fails.
    """
    n = qa.shape[0]
    for i in range(n):
        tb.x[i] = qa[i] + h * ta[i]
    outcome, _it = correct(tb.x, h, chain, params, tb)
    if outcome != _OK:
        return False, np.nan
    k, _worst = k_measure(tb.jac, POSE_ROWS, kb.k)
    return True, k


# Tie the on-disk caches to every kernel source (ftrobot.kinematics.kernel_cache).
stamp_kernels(globals())
