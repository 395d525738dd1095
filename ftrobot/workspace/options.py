"""Options of a Monte Carlo volume run (:class:`VolumeOptions`) and the kernel's fixed settings."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from ftrobot.arm.ik import IKOptions
from ftrobot.arm.model import Task
from ftrobot.exceptions import InvalidOptionError

#: IK options of the restarts. A restart starts far from its solution, so its
#: steps may be longer (a step bound of 1 rad, not 0.5), it takes the adaptive
#: step rule (:attr:`~ftrobot.arm.ik.IKOptions.adaptive`) and it gives up
#: sooner (after 4 steps without progress, not 12): fewer IK steps for the same
#: V_6d (measured in ``docs/benchmarks.md`` with ``reproduce/restart_budget.py``).
#: The design-point attempt, which decides V_FT, keeps the engine's own options.
RESTART_IK = IKOptions(max_step=1.0, stall_iters=4, adaptive=True)

#: Relative margin on the reach of the wrist points in the wrist test
#: (:func:`ftrobot.workspace.classify.wrist_unreachable`): the test stays a proof of
#: unreachability even if the ascent of :func:`ftrobot.workspace.reach.wrist_reach`
#: fell short of the true reach by up to 1%.
WRIST_MARGIN = 0.01


@dataclass(frozen=True)
class VolumeOptions:
    """Options of a volume run.

    Attributes:
        samples: Number of samples N.
        seed: Base seed.
        restarts: Extra IK attempts after the design point (0 = none).
        k_min: Absolute K thresholds for V_FT.
        gamma: Thresholds as fractions of K at the design point.
        task: ``"pose"`` (K in the 6-D task) or ``"position"`` (3-D task).
        k_floor: K at or below this counts as zero ("K > 0" means K > k_floor).
        radius_factor: Sampling-ball radius over R_max (1.1 in the paper).
        chunk: Samples per chunk (does not change the numbers).
        track_path: Watch K along the design-point IK path (for ``path``).
        restart_ik: IK options of the restart attempts (:data:`RESTART_IK`).
        wrist_test: Skip the pose IK of samples whose wrist points are out of
            reach (a proof that the pose is unreachable; the numbers are the
            same with and without it, only faster).
        self_motion: Also trace the self-motion loops of every 6-D-reached
            sample (one per distinct IK solution) and estimate V_FT_best and V_FT_loop
            (:mod:`ftrobot.workspace.self_motion_volumes`; 7-joint arms, 6-D task).
            It reads the per-sample results and changes none of them.
    """

    samples: int = 100_000
    seed: int = 0
    restarts: int = 10
    k_min: tuple[float, ...] = (0.2, 0.0)
    gamma: tuple[float, ...] = ()
    task: Task = "pose"
    k_floor: float = 1e-6
    radius_factor: float = 1.1
    chunk: int = 16384
    track_path: bool = True
    restart_ik: IKOptions = RESTART_IK
    wrist_test: bool = True
    self_motion: bool = False

    def __post_init__(self) -> None:
        if self.samples < 1:
            raise InvalidOptionError(f"samples must be positive, got {self.samples}")
        if self.restarts < 0:
            raise InvalidOptionError(f"restarts must be >= 0, got {self.restarts}")
        if self.chunk < 1:
            raise InvalidOptionError(f"chunk must be positive, got {self.chunk}")
        for k in self.k_min:
            if not (math.isfinite(k) and k >= 0):
                raise InvalidOptionError(f"a K threshold must be a number >= 0, got {k}")
        for g in self.gamma:
            if not (math.isfinite(g) and 0 <= g <= 1):
                raise InvalidOptionError(f"gamma must lie in [0, 1], got {g}")
        if self.task not in ("pose", "position"):
            raise InvalidOptionError(f"task must be 'pose' or 'position', got {self.task!r}")
        if not self.radius_factor >= 1.0:
            raise InvalidOptionError("radius_factor must be >= 1")
        if self.self_motion and self.task != "pose":
            raise InvalidOptionError(
                "self-motion measures need the 6-D task: use task 'pose' (--task pose)"
            )
        if not self.k_floor >= 0:
            raise InvalidOptionError("k_floor must be >= 0")

    def key(self) -> dict[str, Any]:
        """The options that change the per-sample results (for resume checks)."""
        return {
            "seed": self.seed,
            "restarts": self.restarts,
            "task": self.task,
            "radius_factor": self.radius_factor,
            "track_path": self.track_path,
            "restart_ik": dataclasses.asdict(self.restart_ik),
            "wrist_test": self.wrist_test,
        }
