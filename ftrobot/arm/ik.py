"""Damped-least-squares IK on the Pinocchio model: the reference single-query solver.

Each step solves ``(J J^T + lambda I) y = e``, ``dq = J^T y`` with the error
``e = [(p* - p) / L; log3(R* R^T)]`` (position-only: the first three rows)
and ``lambda = mu |e|^2 + lambda_0``. The step is cut to a bound on
``max |dq_i|`` and projected onto the joint limits (full-turn joints wrap,
the others clamp); it is accepted if it lowers ``|e|^2``. Two rules adapt
``mu`` and the bound (:attr:`IKOptions.adaptive`):

* classic (the default): ``mu`` is divided by 3 after an accepted step and
  multiplied by 8 after a rejected one; the bound is ``max_step``;
* adaptive: ``mu`` follows Nielsen's Levenberg-Marquardt rule on the gain
  ratio ``rho``, the actual over the predicted decrease of ``|e|^2``: after
  an accepted step it is multiplied by ``max(1/3, 1 - (2 rho - 1)^3)``, after
  a rejected one by ``nu``, which starts at 2 and doubles with every
  rejection in a row. The bound starts at ``max_step``, grows by 1.5 (up to
  ``2 max_step``) after an accepted step that was cut to it with
  ``rho > 0.75`` and shrinks by 1.5 (down to ``max_step``) after a rejected
  step. Fewer steps per solve (``docs/benchmarks.md``).

The solve stops on convergence, after ``max_iter`` steps, when the damping
blows up, or after ``stall_iters`` steps without relative progress
(stagnation). The compiled solver
:func:`ftrobot.kinematics.ik_kernel.ik_solve` runs the same method.

Failing to converge is a result (``IKResult.success`` is False); malformed
input raises.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ftrobot.arm.model import ArmModel, Task
from ftrobot.exceptions import InvalidOptionError
from ftrobot.jacobian.matrix import FloatArray


class IKParams(NamedTuple):
    """The IK options as the compiled solver takes them (:meth:`IKOptions.params`).

    Attributes:
        max_iter: Most steps per solve.
        tol_pos: Position tolerance [m] (already times the length scale).
        tol_rot: Orientation tolerance [rad].
        max_step: Bound on the largest joint change of a step [rad] (adaptive: at the
            start of a solve; it adapts between this and twice it).
        mu0: Initial damping factor.
        lambda0: Damping floor.
        stall_iters: Steps without relative progress before giving up.
        stall_rtol: Relative decrease of ``|e|^2`` that counts as progress.
        length_scale: Length [m] dividing the position error.
        adaptive: 1 for the adaptive step rule, 0 for the classic one.
    """

    max_iter: int
    tol_pos: float
    tol_rot: float
    max_step: float
    mu0: float
    lambda0: float
    stall_iters: int
    stall_rtol: float
    length_scale: float
    adaptive: int


@dataclass(frozen=True)
class IKOptions:
    """Options of the damped-least-squares IK (shared with the batched engine).

    Attributes:
        max_iter: Most steps per solve.
        tol_pos: Position tolerance as a fraction of the arm's length scale.
        tol_rot: Orientation tolerance [rad].
        max_step: Bound on the largest joint change of a step [rad] (adaptive: at the
            start of a solve; it adapts between this and twice it).
        mu0: Initial damping factor (``lambda = mu |e|^2 + lambda0``).
        lambda0: Damping floor.
        stall_iters: Steps without relative progress before giving up.
        stall_rtol: Relative decrease of ``|e|^2`` that counts as progress.
        adaptive: The adaptive step rule (Nielsen's damping update on the gain
            ratio and an adaptive step bound; fewer steps per solve) instead of
            the classic one (see the module docstring). The classic rule is the
            default: what the IK reaches from the design point defines V_FT.
    """

    max_iter: int = 100
    tol_pos: float = 1e-6
    tol_rot: float = 1e-6
    max_step: float = 0.5
    mu0: float = 1e-2
    lambda0: float = 1e-10
    stall_iters: int = 12
    stall_rtol: float = 1e-3
    adaptive: bool = False

    def __post_init__(self) -> None:
        if self.max_iter < 1:
            raise InvalidOptionError(f"max_iter must be >= 1, got {self.max_iter}")
        for name in ("tol_pos", "tol_rot", "max_step", "mu0", "stall_rtol"):
            value = getattr(self, name)
            if not (value > 0 and math.isfinite(value)):
                raise InvalidOptionError(f"IK option {name} must be positive, got {value}")
        if self.lambda0 < 0 or self.stall_iters < 1:
            raise InvalidOptionError("lambda0 must be >= 0 and stall_iters >= 1")

    def params(self, length_scale: float) -> IKParams:
        """The options of :func:`ftrobot.kinematics.ik_kernel.ik_solve` for a length scale [m].

        Integers stay integers and the rest become floats, so that every
        :class:`IKParams` has the same types (one compiled solver).
        """
        return IKParams(
            max_iter=int(self.max_iter),
            tol_pos=float(self.tol_pos * length_scale),
            tol_rot=float(self.tol_rot),
            max_step=float(self.max_step),
            mu0=float(self.mu0),
            lambda0=float(self.lambda0),
            stall_iters=int(self.stall_iters),
            stall_rtol=float(self.stall_rtol),
            length_scale=float(length_scale),
            adaptive=int(bool(self.adaptive)),
        )


@dataclass(frozen=True)
class IKResult:
    """Result of one IK solve.

    Attributes:
        q: Final configuration [rad].
        success: Converged to the tolerances.
        iterations: Steps taken.
        position_error: Final position error [m].
        orientation_error: Final orientation error [rad] (0 for position IK).
        reason: ``"converged"``, ``"max_iterations"`` or ``"stagnated"``.
    """

    q: FloatArray
    success: bool
    iterations: int
    position_error: float
    orientation_error: float
    reason: str

    @property
    def residual(self) -> float:
        """Position error [m] plus orientation error [rad]."""
        return self.position_error + self.orientation_error


def _target(target: pin.SE3 | ArrayLike, mode: Task) -> tuple[FloatArray, FloatArray]:
    if isinstance(target, pin.SE3):
        return np.array(target.translation), np.array(target.rotation)
    arr = np.asarray(target, dtype=float)
    if arr.shape == (4, 4):
        return arr[:3, 3].copy(), arr[:3, :3].copy()
    if arr.shape == (3,) and mode == "position":
        return arr, np.eye(3)
    raise InvalidOptionError(
        "IK target must be a pin.SE3, a 4 x 4 pose, or a 3-vector for position IK"
    )


def solve_ik(
    arm: ArmModel,
    target: pin.SE3 | ArrayLike,
    q0: ArrayLike | None = None,
    mode: Task = "pose",
    options: IKOptions | None = None,
    restarts: int = 0,
    rng: np.random.Generator | None = None,
    length_scale: float | None = None,
) -> IKResult:
    """Damped-least-squares IK with Pinocchio, from ``q0`` (default the design point).

    Args:
        arm: The arm.
        target: Desired tip pose (``pin.SE3`` or 4 x 4), or a position for
            ``mode="position"``.
        q0: Start configuration [rad].
        mode: ``"pose"`` (6-D) or ``"position"`` (3-D).
        options: Solver options.
        restarts: Extra attempts from uniform random configurations.
        rng: Generator for the restarts.
        length_scale: Length [m] that weighs position against orientation
            errors (default: :attr:`ArmModel.length_scale`).
    """
    if mode not in ("pose", "position"):
        raise InvalidOptionError(f"mode must be 'pose' or 'position', got {mode!r}")
    opts = options or IKOptions()
    tp, tr = _target(target, mode)
    if length_scale is None:
        length_scale = arm.length_scale
    start = arm.design_q if q0 is None else arm.check_q(q0)
    result = _solve_once(arm, tp, tr, start, mode, opts, length_scale)
    generator = rng or np.random.default_rng(0)
    for _ in range(restarts):
        if result.success:
            break
        q_start = arm.random_configurations(1, generator)[0]
        result = _solve_once(arm, tp, tr, q_start, mode, opts, length_scale)
    return result


def _errors(
    arm: ArmModel, q: FloatArray, tp: FloatArray, tr: FloatArray, pose: bool, inv_len: float
) -> tuple[FloatArray, float, float, FloatArray]:
    pin.framesForwardKinematics(arm.model, arm.data, q)
    m = arm.data.oMf[arm.tip_id]
    e_pos = (tp - m.translation) * inv_len
    jac = pin.computeFrameJacobian(
        arm.model, arm.data, q, arm.tip_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    )
    if pose:
        e_rot = pin.log3(tr @ m.rotation.T)
        e = np.concatenate([e_pos, e_rot])
        rot_err = float(np.linalg.norm(e_rot))
    else:
        e = e_pos
        rot_err = 0.0
    return e, float(np.linalg.norm(e_pos)), rot_err, np.array(jac)


def _solve_once(
    arm: ArmModel,
    tp: FloatArray,
    tr: FloatArray,
    q0: FloatArray,
    mode: Task,
    opts: IKOptions,
    length: float,
) -> IKResult:
    pose = mode == "pose"
    rows = 6 if pose else 3
    inv_len = 1.0 / length
    weights = np.array([inv_len] * 3 + [1.0] * 3)[:rows]
    q = arm.clip_to_limits(q0)
    e, pos_err, rot_err, jac = _errors(arm, q, tp, tr, pose, inv_len)
    err2 = float(e @ e)
    mu, stall, it, reason = opts.mu0, 0, 0, "max_iterations"
    nu, bound = 2.0, opts.max_step

    def converged(pe: float, re: float) -> bool:
        return pe * length <= opts.tol_pos * length and re <= opts.tol_rot

    while it < opts.max_iter:
        if converged(pos_err, rot_err):
            reason = "converged"
            break
        it += 1
        jw = jac[:rows] * weights[:, None]
        lam = mu * err2 + opts.lambda0
        y = np.linalg.solve(jw @ jw.T + lam * np.eye(rows), e)
        dq = jw.T @ y
        big = float(np.abs(dq).max())
        scale = bound / big if big > bound else 1.0
        q_new = arm.clip_to_limits(q + scale * dq)
        e_new, pe_new, re_new, jac_new = _errors(arm, q_new, tp, tr, pose, inv_len)
        err2_new = float(e_new @ e_new)
        if err2_new < err2:
            # the linear model's error after the step: (1 - scale) e + scale lam y
            left = (1.0 - scale) * e + scale * lam * y
            predicted = err2 - float(left @ left)
            rho = (err2 - err2_new) / predicted if predicted > 0.0 else 0.0
            stall = stall + 1 if err2 - err2_new < opts.stall_rtol * err2 else 0
            q, e, pos_err, rot_err, jac, err2 = q_new, e_new, pe_new, re_new, jac_new, err2_new
            if opts.adaptive:
                mu = max(mu * max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3), 1e-9)
                nu = 2.0
                if rho > 0.75 and scale < 1.0:
                    bound = min(bound * 1.5, 2.0 * opts.max_step)
            else:
                mu = max(mu / 3.0, 1e-9)
        else:
            if opts.adaptive:
                mu *= nu
                nu *= 2.0
                bound = max(bound / 1.5, opts.max_step)
            else:
                mu *= 8.0
            stall += 1
            if mu > 1e12:
                reason = "stagnated"
                break
        if stall >= opts.stall_iters:
            reason = "stagnated"
            break
    if reason != "converged" and converged(pos_err, rot_err):
        reason = "converged"
    return IKResult(
        q=q,
        success=reason == "converged",
        iterations=it,
        position_error=pos_err * length,
        orientation_error=rot_err,
        reason=reason,
    )
