"""K's scale: a scale-free reading of K and its threshold.

K of Eq. (3) is a singular value of ``J = [v; w]``, whose linear rows are in
metres (per radian) and whose angular rows are pure numbers, so K has no unit
of its own: a 9 m arm and a 1 m arm of the same shape have different K, and
``K > 0`` cannot tell a fault-tolerant arm from one whose only redundancy is
a sub-millimetre offset in its URDF. The scale-free reading divides every
length by a characteristic length ``L`` of the arm,

.. math:: J_s = \\mathrm{diag}(1/L, 1/L, 1/L, 1, 1, 1)\\, J, \\qquad
          K_s = \\min_f {}^f\\sigma_m(J_s),

(the 3-D task: ``K_s = K / L``), and counts a configuration as fault
tolerant when ``K_s > K_S_MIN``: after any one failure the tool still moves
at least ``K_S_MIN`` arm-lengths per radian in every task direction.

``L`` is :func:`characteristic_length`: the length of the chain from the
first joint's origin to the tool (the sum of the link lengths), which no
configuration can exceed. The paper's readings (absolute K, lengths in
metres) are kept as they are; the scale-free one is reported beside them.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ftrobot.arm.model import ArmModel, Task, task_rows
from ftrobot.jacobian.fault_tolerance import fault_tolerance, stacked_fault_tolerance
from ftrobot.jacobian.matrix import FloatArray

#: The scale-free threshold: K_s above it counts as fault tolerant (1 mm per metre of arm).
K_S_MIN = 1e-3


def characteristic_length(arm: ArmModel) -> float:
    """``L`` [m]: the chain's length from the first joint's origin to the tool point.

    Floored at 1e-9 m (a chain of zero length is refused when it is loaded).
    """
    model = arm.model
    links = [np.linalg.norm(model.jointPlacements[i].translation) for i in range(2, arm.n + 1)]
    links.append(np.linalg.norm(model.frames[arm.tip_id].placement.translation))
    return max(float(np.sum(links)), 1e-9)


def scale_free_k(arm: ArmModel, q: ArrayLike, task: Task = "pose") -> float:
    """``K_s`` at ``q``: K of the Jacobian with its linear rows divided by ``L``."""
    jac = arm.jacobian(q)
    jac[:3] /= characteristic_length(arm)
    return fault_tolerance(jac[task_rows(task)]).k


def scaled_arm(arm: ArmModel, length: float | None = None) -> ArmModel:
    """The arm with every length divided by ``length`` (default :func:`characteristic_length`).

    Its Jacobian is :math:`J_s` at every configuration, so its K is ``K_s``
    and its workspace, in fractions of its R_max sphere, is the arm's.
    """
    scale = characteristic_length(arm) if length is None else float(length)
    model = pin.Model(arm.model)
    for i in range(1, model.njoints):
        placement = model.jointPlacements[i]
        model.jointPlacements[i] = pin.SE3(placement.rotation, placement.translation / scale)
    for i in range(len(model.frames)):
        placement = model.frames[i].placement
        model.frames[i].placement = pin.SE3(placement.rotation, placement.translation / scale)
    return ArmModel(
        model=model,
        tip=arm.tip,
        name=f"{arm.name}-scale-free",
        urdf_path=arm.urdf_path,
        design_q=arm.design_q.copy(),
        locked_joints=arm.locked_joints,
        base=arm.base,
        notes=arm.notes,
    )


def design_singularity(arm: ArmModel, task: Task) -> str:
    """Why the design point is singular, in a few words (``""``: it is not).

    Singular: J loses rank, or ``K_s`` is below :data:`K_S_MIN` (some single
    failure leaves the arm at, or next to, a singularity).
    """
    jac = arm.jacobian(arm.design_q)[task_rows(task)]
    jac[:3] /= characteristic_length(arm)
    sv = np.linalg.svd(jac, compute_uv=False)
    full = min(jac.shape)
    rank = int(np.count_nonzero(sv > 1e-9 * max(float(sv[0]), 1e-300)))
    if rank < full:
        return f"J has rank {rank} of {full}"
    k_s = fault_tolerance(jac).k
    if k_s < K_S_MIN:
        return f"K = {arm.k(arm.design_q, task):.3g}, scale-free K_s = {k_s:.3g} < {K_S_MIN:g}"
    return ""


#: Uniform configurations of :func:`largest_sampled_k_s` (about 20 ms for a 7-joint arm).
K_SEARCH_SAMPLES = 512
#: ``K_s`` at or below this is zero: the rounding of a J that loses rank after a
#: failure is of order 1e-16, a real offset's ``K_s`` of order its size over ``L``.
K_S_ZERO = 1e-9


def largest_sampled_k_s(
    arm: ArmModel, task: Task, samples: int = K_SEARCH_SAMPLES, seed: int = 0
) -> tuple[float, FloatArray]:
    """The largest ``K_s`` over ``samples`` uniform configurations within the limits.

    A cheap, bounded look (one Pinocchio Jacobian and ``n + 1`` small SVDs per
    configuration, no compiled kernel, no optimizer) at whether any design
    point could make the arm fault tolerant: ``ftrobot fault-tolerance`` runs
    the thorough search. The configurations come from ``seed``, so the answer
    is the same on every run.

    Returns:
        ``(k_s, q)``: the largest ``K_s`` found and its configuration [rad].
    """
    qs = arm.random_configurations(samples, np.random.default_rng(seed))
    jac = arm.jacobians(qs)
    jac[:, :3] /= characteristic_length(arm)
    k_s = stacked_fault_tolerance(jac[:, task_rows(task)]).k
    best = int(np.argmax(k_s))
    return float(k_s[best]), qs[best]


def design_advice(arm: ArmModel, task: Task) -> str:
    """What to do about a singular design point, from :func:`largest_sampled_k_s`.

    ``--design-q`` (or the configuration of largest K) when some configuration
    tried has ``K_s >= K_S_MIN``; otherwise that no design point helps: K is 0
    at every configuration tried (``K_s <= K_S_ZERO``, an arm singular after a
    failure by construction, such as an S-R-S arm in the pose task), or only
    sub-threshold K is there (a modelling detail's).
    """
    k_s, _ = largest_sampled_k_s(arm, task)
    tried = f"{K_SEARCH_SAMPLES} uniform configurations within the limits"
    if k_s <= K_S_ZERO:
        return (
            f"K is 0 at every configuration tried ({tried}; largest K_s {k_s:.2g}): no design "
            f"point makes this arm fault tolerant in the {task} task, as far as a sample shows "
            "(an S-R-S arm, for one, is singular after an elbow failure by construction)"
        )
    if k_s < K_S_MIN:
        return (
            f"K_s < {K_S_MIN:g} at every configuration tried ({tried}; largest K_s {k_s:.3g}): "
            f"no design point makes this arm fault tolerant in the {task} task at the "
            "scale-free threshold, as far as a sample shows; its K > 0 is a modelling "
            "detail's (docs/own_arm.md)"
        )
    return (
        f"give --design-q J1,..,J{arm.n}, for example the configuration of largest K that "
        "`ftrobot fault-tolerance ROBOT` finds"
    )
