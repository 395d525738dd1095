"""URDF export: a standard DH table becomes a serial revolute URDF.

The chain is ``base_link -> joint_1 -> link_1 -> ... -> joint_n -> link_n ->
tool_joint (fixed) -> tool``. Joint ``i`` turns about the ``z`` axis of its
parent's frame ``i-1`` and its coordinate is the DH angle ``theta_i``. The
fixed part of row ``i``, ``Tz(d_i) Tx(a_i) Rx(alpha_i)``, is the origin of
joint ``i+1`` (of the tool joint for the last row), so Pinocchio's FK equals
:func:`ftrobot.design.dh.dh_forward_kinematics` exactly.

Joints are ``revolute`` with limits (default ``[-pi, pi]``, the paper's
``0 <= theta < 2 pi`` modulo ``2 pi``): URDF ``continuous`` joints become
two-coordinate joints in Pinocchio. The design angles are kept in a comment
``<!-- ftrobot:design_q ... -->`` that :func:`ftrobot.arm.model.load_arm` reads.

Visual geometry: a cylinder along each joint axis, a thin cylinder along each
offset ``d_i`` and along each common normal ``a_i``, and a sphere at the tool.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from ftrobot.design.dh import DHTable
from ftrobot.exceptions import InvalidOptionError

DESIGN_Q_PATTERN = re.compile(r"<!--\s*ftrobot:design_q\s+([^>]*?)\s*-->")

_COLORS = {
    "joint": "0.85 0.45 0.10 1",
    "link": "0.25 0.45 0.75 1",
    "base": "0.30 0.30 0.30 1",
    "tool": "0.10 0.70 0.30 1",
}


def _f(x: float) -> str:
    """Shortest round-tripping float text (so FK is exact to double precision)."""
    value = float(x) + 0.0
    return repr(value)


def _v(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def _cylinder(
    length: float, radius: float, xyz: Sequence[float], rpy: Sequence[float], material: str
) -> str:
    return (
        f'    <visual>\n      <origin xyz="{_v(*xyz)}" rpy="{_v(*rpy)}"/>\n'
        f'      <geometry><cylinder radius="{_f(radius)}" length="{_f(length)}"/></geometry>\n'
        f'      <material name="{material}"/>\n    </visual>\n'
    )


def _sphere(radius: float, material: str) -> str:
    return (
        '    <visual>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
        f'      <geometry><sphere radius="{_f(radius)}"/></geometry>\n'
        f'      <material name="{material}"/>\n    </visual>\n'
    )


def _segment_visuals(a: float, d: float, radius: float) -> str:
    """Offset along z (0 -> d) and common normal along x (at height d, 0 -> a)."""
    out = ""
    if abs(d) > 1e-9:
        out += _cylinder(abs(d), radius, (0.0, 0.0, d / 2), (0.0, 0.0, 0.0), "link")
    if abs(a) > 1e-9:
        out += _cylinder(abs(a), radius, (a / 2, 0.0, d), (0.0, math.pi / 2, 0.0), "link")
    return out


def dh_to_urdf(
    table: DHTable,
    name: str = "ftrobot_arm",
    *,
    lower: float | Sequence[float] = -math.pi,
    upper: float | Sequence[float] = math.pi,
    comment: str | None = None,
) -> str:
    """URDF text for a DH table.

    Args:
        table: The standard DH table; its ``theta`` column is the design point.
        name: The robot's name.
        lower: Lower joint limit(s) in [rad], one value or one per joint.
        upper: Upper joint limit(s) in [rad].
        comment: Optional text for a leading XML comment (provenance).

    Raises:
        InvalidOptionError: Limits of the wrong length, or ``lower >= upper``.
    """
    n = table.n
    lo = (
        np.broadcast_to(np.asarray(lower, dtype=float), (n,))
        if np.ndim(lower) == 0
        else np.asarray(lower, dtype=float)
    )
    hi = (
        np.broadcast_to(np.asarray(upper, dtype=float), (n,))
        if np.ndim(upper) == 0
        else np.asarray(upper, dtype=float)
    )
    if lo.shape != (n,) or hi.shape != (n,):
        raise InvalidOptionError(f"joint limits need 1 or {n} values per bound")
    if not np.all(np.isfinite(lo)) or not np.all(np.isfinite(hi)) or np.any(lo >= hi):
        raise InvalidOptionError("joint limits must be finite with lower < upper for every joint")
    if not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
        raise InvalidOptionError(f"robot name {name!r} may use only letters, digits, _ . -")

    size = max(float(np.mean([abs(r.a) + abs(r.d) for r in table.rows])), 0.05)
    link_r, joint_r, joint_len = 0.04 * size, 0.09 * size, 0.35 * size

    parts = ['<?xml version="1.0"?>\n']
    if comment:
        parts.append(f"<!-- {comment.replace('--', '- -')} -->\n")
    q_text = " ".join(_f(x) for x in table.design_angles)
    parts.append(f"<!-- ftrobot:design_q {q_text} -->\n")
    parts.append(f"<robot name={quoteattr(name)}>\n")
    for mat, rgba in _COLORS.items():
        parts.append(f'  <material name="{mat}"><color rgba="{rgba}"/></material>\n')
    parts.append('  <link name="base_link">\n')
    parts.append(_cylinder(0.3 * size, 2.0 * joint_r, (0.0, 0.0, -0.15 * size), (0, 0, 0), "base"))
    parts.append("  </link>\n")
    parent = "base_link"
    for i, row in enumerate(table.rows, start=1):
        if i == 1:
            xyz, rpy = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        else:
            prev = table.rows[i - 2]
            xyz, rpy = (prev.a, 0.0, prev.d), (prev.alpha, 0.0, 0.0)
        child = f"link_{i}"
        parts.append(
            f'  <joint name="joint_{i}" type="revolute">\n'
            f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
            f'    <origin xyz="{_v(*xyz)}" rpy="{_v(*rpy)}"/>\n'
            '    <axis xyz="0 0 1"/>\n'
            f'    <limit lower="{_f(lo[i - 1])}" upper="{_f(hi[i - 1])}" effort="100" '
            'velocity="1"/>\n'
            "  </joint>\n"
        )
        parts.append(f'  <link name="{child}">\n')
        parts.append(_cylinder(joint_len, joint_r, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), "joint"))
        parts.append(_segment_visuals(row.a, row.d, link_r))
        parts.append("  </link>\n")
        parent = child
    last = table.rows[-1]
    parts.append(
        '  <joint name="tool_joint" type="fixed">\n'
        f'    <parent link="{parent}"/>\n    <child link="tool"/>\n'
        f'    <origin xyz="{_v(last.a, 0.0, last.d)}" rpy="{_v(last.alpha, 0.0, 0.0)}"/>\n'
        "  </joint>\n"
    )
    parts.append('  <link name="tool">\n')
    parts.append(_sphere(1.5 * link_r, "tool"))
    parts.append("  </link>\n</robot>\n")
    return "".join(parts)


def write_urdf(table: DHTable, path: str | Path, name: str | None = None, **kwargs: object) -> Path:
    """Write :func:`dh_to_urdf` to ``path`` atomically; returns the path."""
    from ftrobot.files import atomic_write_text

    p = Path(path)
    text = dh_to_urdf(table, name or p.stem, **kwargs)  # type: ignore[arg-type]
    atomic_write_text(p, text)
    return p


def read_design_q(urdf_text: str) -> np.ndarray | None:
    """Design angles stored by :func:`dh_to_urdf`, or ``None`` if absent."""
    match = DESIGN_Q_PATTERN.search(urdf_text)
    if not match:
        return None
    try:
        return np.array([float(t) for t in match.group(1).split()])
    except ValueError:
        return None
