"""The self-motion figure: K and every joint angle against arc length along the loop.

Drawn from a :class:`~ftrobot.kinematics.self_motion.SelfMotionLoop` with
matplotlib's Agg backend (no display needed); the format follows the suffix.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ftrobot.kinematics.self_motion import SelfMotionLoop


def plot_self_motion(loop: SelfMotionLoop, out: str | Path) -> Path:
    """Draw K (Eq. (3)) and the joint angles against the arc length of ``loop``.

    Top: K at every traced point, with the start, the point of largest K and
    the K = 0 crossings (where a post-failure determinant changes sign)
    marked. Bottom: each joint angle [rad], unwrapped so that a joint that
    turns fully draws a continuous line. Returns the path written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = loop.s
    fig, (ax_k, ax_q) = plt.subplots(2, 1, sharex=True, figsize=(9, 6.5), constrained_layout=True)
    ax_k.plot(s, loop.k, color="C0", lw=1.5, label="K along the self-motion")
    flips = np.flatnonzero(np.any(np.diff(loop.det_signs, axis=0) != 0, axis=1))
    for j, i in enumerate(flips):
        ax_k.axvline(
            0.5 * (s[i] + s[i + 1]),
            color="C3",
            lw=0.6,
            alpha=0.5,
            label="a det(^f J) changes sign (K = 0)" if j == 0 else None,
        )
    i_max = int(np.argmax(loop.k))
    ax_k.plot([s[i_max]], [loop.k[i_max]], "o", color="C2", label=f"largest K = {loop.k_max:.4f}")
    start = loop.start_index
    ax_k.plot([s[start]], [loop.k_start], "s", color="k", label=f"start, K = {loop.k_start:.4f}")
    ax_k.set_ylabel("K (Eq. 3)")
    ax_k.set_ylim(bottom=0.0)
    ax_k.legend(loc="best", fontsize=8)
    state = "closed loop" if loop.closed else f"arc, stopped: {', '.join(loop.ends)}"
    ax_k.set_title(
        f"{loop.robot}: self-motion through q, {state}; length {loop.length:.3f} rad, "
        f"size {loop.size:.3f}"
    )
    unwrapped = np.unwrap(loop.points, axis=0)
    for f in range(unwrapped.shape[1]):
        ax_q.plot(s, unwrapped[:, f], lw=1.2, label=f"q{f + 1} ({loop.joint_ranges[f]:.2f} rad)")
    ax_q.set_xlabel("arc length s in joint space [rad]")
    ax_q.set_ylabel("joint angle [rad] (unwrapped)")
    ax_q.axhline(math.pi, color="0.8", lw=0.5)
    ax_q.axhline(-math.pi, color="0.8", lw=0.5)
    ax_q.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8, title="joint (range)")
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
