"""The Pinocchio model of a serial revolute arm, loaded from URDF.

:class:`ArmModel` owns a Pinocchio ``Model`` reduced to the chain from a
base frame to a tip frame (joints off that chain, such as gripper fingers,
mimic joints and joints before the base, are locked at their neutral
position; :mod:`ftrobot.arm.urdf_chain` decides which) and expressed in the
base frame, its ``Data``, the tip frame and the joint limits. It supplies FK
as ``pin.SE3``, the 6 x n tool-point Jacobian ``[v; w]`` in the base-aligned
frame (``LOCAL_WORLD_ALIGNED``) and K(q).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ftrobot.arm.urdf_chain import (
    UrdfTree,
    base_placement,
    choose_tip,
    full_turn_xml,
    plan_chain,
    rebase,
)
from ftrobot.design.urdf_export import read_design_q
from ftrobot.exceptions import InvalidOptionError, URDFError
from ftrobot.jacobian.fault_tolerance import FaultTolerance, fault_tolerance
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.validate import MAX_ANGLE, identifier

Task = Literal["pose", "position"]
#: Every task, 6-D first: the full pose, then the 3-D positioning task (linear rows).
TASKS: tuple[Task, ...] = ("pose", "position")


def task_rows(task: Task) -> slice:
    """Rows of a ``[v; w]`` Jacobian used by a task: all six, or the linear three."""
    if task == "pose":
        return slice(0, 6)
    if task == "position":
        return slice(0, 3)
    raise InvalidOptionError(f"task must be 'pose' or 'position', got {task!r}")


@dataclass(frozen=True)
class JointLock:
    """A locked-joint failure: joint ``joint`` fixed at ``angle``.

    Attributes:
        joint: The failed joint, 1-based, in the arm before the failure.
        name: Its URDF name.
        angle: The URDF joint value it is locked at [rad].
    """

    joint: int
    name: str
    angle: float


@dataclass
class ArmModel:
    """A serial revolute arm on Pinocchio.

    Attributes:
        model: Pinocchio model of the chain to the tip (every joint revolute, nq = n).
        tip: Name of the tip frame.
        name: Robot name.
        urdf_path: The URDF it came from, if any.
        design_q: The design-point configuration [rad] (from the URDF's
            ``ftrobot:design_q`` comment, else the middle of the joint ranges).
        locked_joints: Names of the joints that were locked at their neutral value
            (off the chain, mimic joints, joints before the base).
        package_dirs: Folders for ``package://`` mesh paths (viewer only).
        base: The base frame FK, the Jacobian, the R_max sphere and the tasks are
            expressed in (``""``: the model's root).
        base_placement: The base frame in the URDF's root frame (``None``: the root).
        model_xml: The URDF text the model was built from when it differs from
            the file's (``continuous`` joints made full-turn revolute ones).
        notes: One line each on what was chosen for the user (the tip, locked
            mimic joints, full-turn joints), printed by every command.
        failure: The locked-joint failure this arm is left with (:meth:`locked`), if any.
        unlocked: The arm before that failure, if any.
    """

    model: pin.Model
    tip: str
    name: str
    urdf_path: Path | None = None
    design_q: FloatArray = field(default_factory=lambda: np.zeros(0))
    locked_joints: tuple[str, ...] = ()
    package_dirs: tuple[str, ...] = ()
    base: str = ""
    base_placement: pin.SE3 | None = None
    model_xml: str | None = None
    notes: tuple[str, ...] = ()
    failure: JointLock | None = None
    unlocked: ArmModel | None = None

    def __post_init__(self) -> None:
        self.data = self.model.createData()
        self.tip_id = int(self.model.getFrameId(self.tip))
        if self.design_q.shape != (self.n,):
            self.design_q = self.default_configuration()

    # --- structure -------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.model.nq)

    @property
    def joint_names(self) -> list[str]:
        """Names of the chain's joints, base to tip."""
        return list(self.model.names)[1:]

    def chain_line(self) -> str:
        """The chain in one line: joint count and names, base and tip."""
        names = self.joint_names
        turns = int(np.count_nonzero(self.wraps))
        full = f", {turns} of them full-turn" if turns else ""
        return (
            f"chain of {self.name}: {self.n} revolute joints ({', '.join(names)}){full}, "
            f"base {self.base or 'the root'}, tip {self.tip}"
        )

    @property
    def lower(self) -> FloatArray:
        """Lower joint limits in [rad]."""
        return np.array(self.model.lowerPositionLimit, dtype=float)

    @property
    def upper(self) -> FloatArray:
        """Upper joint limits in [rad]."""
        return np.array(self.model.upperPositionLimit, dtype=float)

    @property
    def length_scale(self) -> float:
        """A characteristic length of the arm [m], weighing position against orientation in IK.

        Half the sum of the lengths of the joint placements' translations and
        the tip frame's, floored at 1e-3 m.
        """
        n = self.n
        translations = np.empty((n + 1, 3))
        for i in range(1, n + 1):
            translations[i - 1] = self.model.jointPlacements[i].translation
        translations[n] = self.model.frames[self.tip_id].placement.translation
        length = float(np.linalg.norm(translations, axis=1).sum()) / 2
        return max(length, 1e-3)

    @property
    def wraps(self) -> NDArray[np.bool_]:
        """Joints whose range spans a full turn: angles wrap instead of clamping."""
        return (self.upper - self.lower) >= 2 * math.pi - 1e-9

    def default_configuration(self) -> FloatArray:
        """The middle of each joint range (zero for full-turn joints)."""
        mid = 0.5 * (self.lower + self.upper)
        return np.where(self.wraps, 0.0, mid)

    def check_joint(self, joint: int) -> int:
        """Validate a 1-based joint number; returns it as an ``int``.

        Raises:
            InvalidOptionError: Not an integer in ``1..n`` (names the valid range).
        """
        if (
            isinstance(joint, bool)
            or not isinstance(joint, (int, np.integer))
            or not (1 <= joint <= self.n)
        ):
            raise InvalidOptionError(
                f"joint {joint!r} out of range: {self.name} has joints 1..{self.n}"
            )
        return int(joint)

    def check_q(self, q: ArrayLike) -> FloatArray:
        """Validate a configuration vector."""
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.n,):
            raise InvalidOptionError(
                f"{self.name} has {self.n} joints; got a configuration of shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidOptionError("configuration has NaN or inf entries")
        return arr

    def clip_to_limits(self, q: ArrayLike) -> FloatArray:
        """Bring ``q`` within the limits; values already within them are unchanged.

        Full-turn joints (range >= 2 pi) wrap by multiples of 2 pi into
        ``[lower, lower + 2 pi)``; the others clamp.
        """
        arr = np.asarray(q, dtype=float)
        lo, hi = self.lower, self.upper
        outside = (arr < lo) | (arr > hi)
        wrapped = np.where(outside, lo + np.mod(arr - lo, 2 * math.pi), arr)
        return np.where(self.wraps, wrapped, np.clip(arr, lo, hi))

    def within_limits(self, q: ArrayLike, tol: float = 1e-9) -> bool:
        """True when ``q`` lies within the joint limits."""
        arr = np.asarray(q, dtype=float)
        return bool(np.all(arr >= self.lower - tol) and np.all(arr <= self.upper + tol))

    # --- kinematics ------------------------------------------------------
    def forward_kinematics(self, q: ArrayLike) -> pin.SE3:
        """Pose of the tip frame in the base frame."""
        qq = self.check_q(q)
        pin.framesForwardKinematics(self.model, self.data, qq)
        return self.data.oMf[self.tip_id].copy()

    def tool_position(self, q: ArrayLike) -> FloatArray:
        """Tip position in the base frame [m]."""
        return np.array(self.forward_kinematics(q).translation)

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """6 x n Jacobian ``[v; w]`` of the tip point in the base-aligned frame."""
        qq = self.check_q(q)
        return np.array(
            pin.computeFrameJacobian(
                self.model, self.data, qq, self.tip_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            )
        )

    def jacobians(self, qs: ArrayLike) -> FloatArray:
        """``k x 6 x n`` Jacobians ``[v; w]`` of the tip point, one per row of ``qs``.

        The same frame as :meth:`jacobian` (``LOCAL_WORLD_ALIGNED``), one
        Pinocchio call per configuration.

        Raises:
            InvalidOptionError: ``qs`` is not ``k x n`` or has NaN or inf entries.
        """
        configs = np.asarray(qs, dtype=float)
        if configs.ndim != 2 or configs.shape[1] != self.n:
            raise InvalidOptionError(
                f"{self.name} has {self.n} joints; configurations must be k x {self.n}, "
                f"got shape {configs.shape}"
            )
        if not np.all(np.isfinite(configs)):
            raise InvalidOptionError("configurations have NaN or inf entries")
        out = np.empty((configs.shape[0], 6, self.n))
        frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for i, q in enumerate(configs):
            out[i] = pin.computeFrameJacobian(self.model, self.data, q, self.tip_id, frame)
        return out

    def fault_tolerance(self, q: ArrayLike, task: Task = "pose") -> FaultTolerance:
        """Eq. (3) at ``q``: K, every post-failure sigma and the critical joint."""
        return fault_tolerance(self.jacobian(q)[task_rows(task)])

    def k(self, q: ArrayLike, task: Task = "pose") -> float:
        """K(q) of Eq. (3) in the full 6-D task or the 3-D positioning task."""
        return self.fault_tolerance(q, task).k

    def random_configurations(self, count: int, rng: np.random.Generator) -> FloatArray:
        """Uniform joint vectors within the limits, ``count x n``."""
        return rng.uniform(self.lower, self.upper, size=(count, self.n))

    # --- failures ---------------------------------------------------------
    def locked(self, joint: int, angle: float) -> ArmModel:
        """The arm left after joint ``joint`` fails and locks at ``angle`` [rad].

        Built with Pinocchio's ``buildReducedModel``: the locked joint's rotation
        by ``angle`` is folded into the placement of the next joint (or of the
        tip frame), so the result is a serial revolute chain of ``n - 1`` joints
        that keep their limits, and its FK at ``q`` equals the FK of this arm at
        :meth:`full_configuration` ``(q)``. Its design point is this arm's without
        the locked joint's angle.

        Args:
            joint: The failed joint, 1-based.
            angle: The value of the URDF joint it locks at [rad], within its limits.

        Raises:
            InvalidOptionError: ``joint`` out of range, ``angle`` not finite or
                outside the joint's limits, or this arm already has a failure.
        """
        j = self.check_joint(joint)
        if self.failure is not None:
            raise InvalidOptionError(
                f"{self.name} already has joint {self.failure.joint} locked; lock the joints "
                "of the arm before the failure"
            )
        value = float(angle)
        lo, hi = float(self.lower[j - 1]), float(self.upper[j - 1])
        if not (math.isfinite(value) and lo - 1e-9 <= value <= hi + 1e-9):
            raise InvalidOptionError(
                f"joint {j} of {self.name} moves within [{math.degrees(lo):.6g}, "
                f"{math.degrees(hi):.6g}] deg; cannot lock it at {math.degrees(value):.6g} deg"
            )
        reference = self.design_q.copy()
        reference[j - 1] = value
        model = pin.buildReducedModel(self.model, [j], reference)
        return ArmModel(
            model=model,
            tip=self.tip,
            name=f"{self.name}-lock{j}",
            urdf_path=self.urdf_path,
            design_q=np.delete(self.design_q, j - 1),
            locked_joints=self.locked_joints,
            package_dirs=self.package_dirs,
            base=self.base,
            base_placement=self.base_placement,
            model_xml=self.model_xml,
            notes=self.notes,
            failure=JointLock(j, self.joint_names[j - 1], value),
            unlocked=self,
        )

    def full_configuration(self, q: ArrayLike) -> FloatArray:
        """``q`` with the locked joint's angle put back: a configuration of :attr:`unlocked`.

        For an arm without a failure, a checked copy of ``q``.
        """
        arr = self.check_q(q)
        if self.failure is None:
            return arr.copy()
        return np.insert(arr, self.failure.joint - 1, self.failure.angle)


def _check_urdf_file(path: Path) -> str:
    if not path.is_file():
        raise URDFError(f"URDF file {path} does not exist")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise URDFError(f"cannot read URDF {path}: {e}") from e
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        raise URDFError(f"URDF {path} is not well-formed XML: {e}") from e
    if root.tag != "robot":
        raise URDFError(f"URDF {path} has root element <{root.tag}>, expected <robot>")
    _check_urdf_numbers(root, path)
    return text


#: Largest length a URDF origin may hold [m]: the largest arm ftrobot measures is far shorter.
MAX_URDF_LENGTH = 1e4


def _numbers(text: str | None, count: int, where: str, path: Path) -> list[float]:
    """``count`` finite numbers from an attribute, or a :class:`URDFError` naming it."""
    parts = (text or "").split()
    try:
        values = [float(t) for t in parts]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise URDFError(
            f"URDF {path}: {where} is {text!r}, not {count} finite numbers; fix the file"
        )
    return values


def _check_urdf_numbers(root: ET.Element, path: Path) -> None:
    """Refuse the numbers a model cannot be built from, before Pinocchio reads the file.

    Every ``origin`` (``xyz`` within :data:`MAX_URDF_LENGTH` metres, ``rpy``)
    and ``axis`` (not zero) holds finite numbers; every ``limit`` of a joint
    has finite ``lower <= upper`` (revolute joints within
    :data:`~ftrobot.validate.MAX_ANGLE`). Pinocchio's parser would print its
    own lines for some of these, skip the element and go on; NaN or inverted
    limits would surface as a traceback or as NaN in the results.

    Raises:
        URDFError: The first such number, with the element it is in.
    """
    named: list[tuple[ET.Element, str]] = [(root, "")]
    while named:
        element, within = named.pop()
        owner = element.get("name")
        label = f"<{element.tag}{f' name={owner!r}' if owner else ''}>"
        inside = f"{label} of {within}" if within and not owner else label
        named.extend((child, inside) for child in element)
        for child in element:
            tag = child.tag
            where = f"<{tag}> of {inside}"
            if tag == "origin":
                xyz = _numbers(child.get("xyz", "0 0 0"), 3, f"xyz of the {where}", path)
                _numbers(child.get("rpy", "0 0 0"), 3, f"rpy of the {where}", path)
                if max(abs(v) for v in xyz) > MAX_URDF_LENGTH:
                    raise URDFError(
                        f"URDF {path}: xyz of the {where} is {child.get('xyz')!r}, farther than "
                        f"{MAX_URDF_LENGTH:g} m (lengths are in metres); fix the file"
                    )
            elif tag == "axis" and element.tag == "joint":
                axis = _numbers(child.get("xyz", "1 0 0"), 3, f"xyz of the {where}", path)
                # the URDF spec ignores the axis of a fixed or floating joint (KUKA's
                # iiwa files write "0 0 0" there); a moving joint needs a direction
                moving = element.get("type") in ("revolute", "continuous", "prismatic")
                if moving and not any(axis):
                    raise URDFError(f"URDF {path}: the {where} is the zero vector; fix the file")
            elif tag == "limit" and element.tag == "joint":
                for key in ("lower", "upper", "effort", "velocity"):
                    if child.get(key) is not None:
                        _numbers(child.get(key), 1, f"{key} of the {where}", path)
                lower = float(child.get("lower", "0"))
                upper = float(child.get("upper", "0"))
                if lower > upper:
                    raise URDFError(
                        f"URDF {path}: the {where} has lower {lower:g} > upper {upper:g}; swap them"
                    )
                if element.get("type") == "revolute" and max(abs(lower), abs(upper)) > MAX_ANGLE:
                    raise URDFError(
                        f"URDF {path}: the {where} reaches {max(abs(lower), abs(upper)):g} rad, "
                        f"more than {MAX_ANGLE:g} (a thousand turns); give limits in radians"
                    )


@contextlib.contextmanager
def _parser_output() -> Iterator[list[str]]:
    """Keep what the URDF parser prints (on file descriptor 2) off the terminal.

    urdfdom prints its complaints itself (``Error: Unable to parse component
    ...``) before Pinocchio raises or goes on; the lines are collected into
    the list yielded, for the message of the error that follows.
    """
    lines: list[str] = []
    try:
        saved = os.dup(2)
    except OSError:  # no file descriptor 2 (an embedded interpreter)
        yield lines
        return
    with tempfile.TemporaryFile(mode="w+b") as sink:
        try:
            sys.stderr.flush()
            os.dup2(sink.fileno(), 2)
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            text = sink.read().decode("utf-8", "replace")
            lines.extend(line.strip() for line in text.splitlines() if line.strip())


def file_stem_name(path: Path) -> str:
    """A robot name from a URDF file's stem that is safe in file names.

    Robot names become parts of file names (plots, default stores), so a stem
    with other characters than letters, digits, ``_``, ``-`` and ``.``
    (a newline, a slash, a space) has each replaced by ``_``, and one that
    does not start with a letter or digit (``.hidden``) is prefixed with
    ``robot_``; at most 64 characters are kept.
    """
    allowed = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.")
    name = "".join(c if c in allowed else "_" for c in path.stem)[:64]
    if not name or not (name[0].isascii() and name[0].isalnum()):
        name = ("robot_" + name)[:64]
    return name


def _check_chain(model: pin.Model, tip: str, path: Path) -> None:
    """Refuse a chain that no workspace can be measured on.

    Every joint needs a range (``lower < upper``), and the tip must move:
    with every joint origin after the first and the tip on one point, the
    tool point cannot translate (a chain of zero-length links), and each
    volume would be a fraction of a sphere of radius 0.

    Raises:
        URDFError: A joint without a range, or a tip that cannot move.
    """
    for i in range(model.nq):
        lo, hi = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
        if not lo < hi:
            raise URDFError(
                f"URDF {path}: joint {model.names[i + 1]!r} on the chain to {tip!r} has no range "
                f"(lower {lo:g}, upper {hi:g}); give it limits with lower < upper"
            )
    joints = range(2, model.njoints)
    lengths = [np.linalg.norm(model.jointPlacements[i].translation) for i in joints]
    lengths.append(np.linalg.norm(model.frames[model.getFrameId(tip)].placement.translation))
    if float(np.sum(lengths)) < 1e-9:
        raise URDFError(
            f"URDF {path}: every link from the first joint to {tip!r} has zero length, so the "
            "tip cannot move and there is no workspace to measure; fix the joint origins"
        )


def load_arm(
    urdf: str | Path,
    tip: str | None = "tool",
    *,
    name: str | None = None,
    design_q: ArrayLike | None = None,
    package_dirs: tuple[str, ...] = (),
    base: str | None = None,
) -> ArmModel:
    """Load a serial revolute arm from a URDF into Pinocchio.

    The chain, its base and its tip are chosen by :mod:`ftrobot.arm.urdf_chain`:
    ``continuous`` joints are full-turn revolute joints, mimic joints, joints
    before the base and joints off the chain are locked at their neutral value,
    and the model is expressed in the base frame.

    Args:
        urdf: Path to the URDF file.
        tip: Name of the tip (tool) frame; ``None``: ``tool`` if the model has
            it, else the one leaf that ends the longest revolute chain.
        name: Robot name, safe as a file stem (default: the file's stem,
            made safe by :func:`file_stem_name`).
        design_q: Design-point configuration [rad]; default from the URDF's
            ``<!-- ftrobot:design_q J1 ... Jn -->`` comment, else the middle of
            the ranges (0 for full-turn joints).
        package_dirs: Folders for ``package://`` mesh paths.
        base: The frame the chain is expressed in (default: the parent link of
            the first joint of the revolute run that ends at the tip).

    Raises:
        URDFError: Missing or malformed file, a non-revolute joint on the
            chain to the tip, or no joint at all.
        FrameNotFoundError: No frame named ``tip`` or ``base`` (names the option,
            the candidates and the frames there are).
        InvalidOptionError: A design point of the wrong length.
    """
    path = Path(urdf)
    text = _check_urdf_file(path)
    root = ET.fromstring(text)
    tree = UrdfTree.from_xml(root)
    xml, full_turn = full_turn_xml(root)
    with _parser_output() as said:
        try:
            full = pin.buildModelFromXML(xml) if full_turn else pin.buildModelFromUrdf(str(path))
        except (ValueError, RuntimeError) as e:
            why = str(e).strip() or (said[0] if said else type(e).__name__)
            raise URDFError(f"Pinocchio cannot load URDF {path}: {why}") from e
    frames = [f.name for f in full.frames if f.name != "universe"]
    tip_name, tip_note = choose_tip(tree, frames, tip)
    plan = plan_chain(full, tree, tip_name, base, path)
    model = full
    if plan.locked:
        locked = [int(full.getJointId(j)) for j in plan.locked]
        model = pin.buildReducedModel(full, locked, pin.neutral(full))
    placement = base_placement(model, plan.base) if plan.base != "universe" else pin.SE3.Identity()
    moved = not placement.isIdentity(1e-15)
    if moved:
        rebase(model, placement)
    _check_chain(model, tip_name, path)
    on_chain = [j for j in full_turn if j in plan.chain]
    notes = [
        tip_note,
        plan.note(),
        f"continuous joints as full-turn joints [-180, 180] deg: {', '.join(on_chain)}"
        if on_chain
        else "",
        f"the chain has {len(plan.chain)} joints: a tip inside a gripper adds its finger "
        "joints; choose a tip before them with --tip"
        if len(plan.chain) > 7
        else "",
    ]
    if design_q is None:
        q0 = read_design_q(text)
    else:
        q0 = np.asarray(design_q, dtype=float)
        if q0.shape != (model.nq,):
            raise InvalidOptionError(
                f"--design-q has {q0.size} angles; the chain of {path.name} has {model.nq} "
                f"joints ({', '.join(plan.chain)})"
            )
    arm = ArmModel(
        model=model,
        tip=tip_name,
        name=identifier(name, "name") if name is not None else file_stem_name(path),
        urdf_path=path,
        design_q=q0 if q0 is not None else np.zeros(0),
        locked_joints=plan.locked,
        package_dirs=package_dirs,
        base=plan.base if plan.base != "universe" else "",
        base_placement=placement if moved else None,
        model_xml=xml if full_turn else None,
        notes=tuple(n for n in notes if n),
    )
    if not arm.within_limits(arm.design_q, tol=1e-6):
        arm.design_q = arm.clip_to_limits(arm.design_q)
    return arm
