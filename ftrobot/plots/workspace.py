"""Figures of one analysis: the distribution of K and a slice of the sampled workspace.

* :func:`plot_k_histogram`: the distribution of K (Eq. (3)) over samples.
* :func:`plot_workspace_slice`: a slab through the base of the
  ``workspace_points`` of ``ftrobot analyze --json``, coloured by reachable,
  6-D reachable and fault tolerant (Eq. (11)-(13)).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ftrobot.exceptions import FileFormatError, InvalidOptionError
from ftrobot.plots.figure import pyplot, save

#: Planes of :func:`plot_workspace_slice`: (horizontal axis, vertical axis, normal axis).
PLANES = {"xy": (0, 1, 2), "xz": (0, 2, 1), "yz": (1, 2, 0)}


def plot_k_histogram(
    k_values: ArrayLike | Sequence[float | None],
    out_png: str | Path,
    thresholds: Sequence[float] = (0.2,),
    k_max: float | None = None,
    bins: int = 40,
    title: str = "",
) -> Path:
    """Histogram of K (Eq. (3)) over samples; NaN values (not reached) are left out.

    Args:
        k_values: K at each sample (e.g. ``workspace_points["k"]`` of analyze's JSON;
            ``None`` and NaN mark samples without K).
        out_png: Output image.
        thresholds: Vertical lines at these K values (the V_FT thresholds).
        k_max: A vertical line at a reference K, the paper's ``K_max`` (e.g. K at the
            design point, or the Eq. (4) bound).
        bins: Number of bins.
        title: Figure title.

    Raises:
        InvalidOptionError: No finite K value, or ``bins < 1``.
    """
    raw = np.array(
        [np.nan if v is None else v for v in np.asarray(k_values, dtype=object).reshape(-1)],
        dtype=float,
    )
    k = raw[np.isfinite(raw)]
    if k.size == 0:
        raise InvalidOptionError("plot_k_histogram needs at least one finite K value")
    if bins < 1:
        raise InvalidOptionError(f"bins must be >= 1, got {bins}")
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    ax.hist(k, bins=bins, color="tab:blue", alpha=0.8)
    for t in thresholds:
        share = float(np.mean(k > t)) * 100
        ax.axvline(t, color="tab:red", ls="--", label=f"K = {t:g} ({share:.1f}% above)")
    if k_max is not None:
        ax.axvline(k_max, color="k", ls=":", label=f"K_max = {k_max:.4f}")
    ax.set_xlabel("K (Eq. 3)")
    ax.set_ylabel("samples")
    ax.set_title(title or f"K over {k.size} samples ({raw.size - k.size} without K: not reached)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save(fig, out_png)


def _workspace_arrays(analysis_json_path: str | Path) -> tuple[str, Any, Any, Any]:
    path = Path(analysis_json_path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        pts = data["workspace_points"]
        position = np.asarray(pts["position"], dtype=float).reshape(-1, 3)
        k = np.array([math.nan if v is None else float(v) for v in pts["k"]])
        reach6 = np.asarray(pts["reachable_6d"], dtype=bool).reshape(-1)
        robot = str(data.get("robot", path.stem))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise FileFormatError(f"cannot read analysis result {path}: {e}") from e
    except (KeyError, TypeError, ValueError) as e:
        raise FileFormatError(
            f"{path}: expected the JSON of `ftrobot analyze --json` with 'workspace_points' "
            f"holding 'position', 'k' and 'reachable_6d' ({e})"
        ) from e
    if not len(position) == len(k) == len(reach6):
        raise FileFormatError(
            f"{path}: {len(position)} positions, {len(k)} K values and {len(reach6)} "
            "reachable_6d flags; they must match"
        )
    return robot, position, k, reach6


def plot_workspace_slice(
    analysis_json_path: str | Path,
    out_png: str | Path,
    plane: str = "xz",
    thickness: float | None = None,
    k_min: float = 0.2,
) -> Path:
    """A slab through the base of the sampled workspace, coloured by what each point allows.

    Every point of ``workspace_points`` is reachable in position (3-D). It is
    drawn grey if only that, blue if the full 6-D pose was reached, and red if
    K at the configuration reached from the design point exceeds ``k_min``
    (the fault-tolerant points of Eq. (13)).

    Args:
        analysis_json_path: JSON written by ``ftrobot analyze --json``.
        out_png: Output image.
        plane: ``"xz"`` (default), ``"xy"`` or ``"yz"`` of the base frame.
        thickness: Slab thickness [m] about the plane through the base
            (default: a fifth of the farthest point's distance).
        k_min: K threshold of the fault-tolerant colour.

    Raises:
        FileFormatError: Not an analysis JSON with ``workspace_points``.
        InvalidOptionError: Unknown plane, or a thickness that is not positive.
    """
    if plane not in PLANES:
        raise InvalidOptionError(f"plane must be one of {', '.join(PLANES)}, got {plane!r}")
    robot, position, k, reach6 = _workspace_arrays(analysis_json_path)
    if len(position) == 0:
        raise FileFormatError(f"{analysis_json_path}: 'workspace_points' holds no points")
    h, v, normal = PLANES[plane]
    extent = float(np.linalg.norm(position, axis=1).max())
    slab = 0.2 * extent if thickness is None else float(thickness)
    if not (math.isfinite(slab) and slab > 0):
        raise InvalidOptionError(f"thickness must be a positive length [m], got {thickness!r}")
    inside = np.abs(position[:, normal]) <= slab / 2
    ft = reach6 & np.isfinite(k) & (k > k_min)
    groups = (
        ("reachable (3-D)", inside & ~reach6, "0.65", 6),
        ("6-D reachable", inside & reach6 & ~ft, "tab:blue", 8),
        (f"fault tolerant (K > {k_min:g})", inside & ft, "tab:red", 14),
    )
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 6.0))
    for label, mask, color, size in groups:
        ax.scatter(
            position[mask, h],
            position[mask, v],
            s=size,
            c=color,
            label=f"{label}: {int(mask.sum())}",
            edgecolors="none",
        )
    ax.plot([0.0], [0.0], "k+", ms=12, label="base")
    names = "xyz"
    ax.set_xlabel(f"{names[h]} [m]")
    ax.set_ylabel(f"{names[v]} [m]")
    ax.set_aspect("equal")
    lim = 1.05 * extent
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_title(f"{robot}: |{names[normal]}| <= {slab / 2:.3g} m ({int(inside.sum())} points)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    return save(fig, out_png)
