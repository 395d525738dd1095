"""From any URDF to the chain ftrobot measures: its tip, its base and its joints.

A URDF that ftrobot did not write has no ``tool`` frame, may declare
``continuous`` joints, may hang a gripper with ``mimic`` joints after the
arm, and may mount the arm on a torso behind a prismatic lift. This module
reads the URDF's tree (links and joints, no Pinocchio) and decides:

* **continuous joints** become full-turn revolute joints, ``[-pi, pi]``
  (:func:`full_turn_xml`); Pinocchio would give each two coordinates;
* **the tip** (:func:`choose_tip`): the frame asked for, else ``tool``, else
  the one leaf link that ends the longest revolute chain; otherwise the
  error names ``--tip`` and the candidates;
* **the chain** (:func:`plan_chain`): the joints from the base to the tip.
  The base is the frame asked for (``--base``), else the parent link of the
  first joint of the run of revolute joints that ends at the tip (a
  prismatic torso lift, a floating base or the model's root ends the run).
  Joints before the base, mimic joints on the chain and every joint off it
  are locked at their neutral value (0), each group said in one note;
* **the base frame** (:func:`rebase`): the reduced model re-expressed in the
  base frame, so that FK, the Jacobian, the R_max sphere and every task are
  expressed in it. For an arm whose first joint's parent is the root link
  (every bundled robot) this changes nothing.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import pinocchio as pin

from ftrobot.exceptions import FrameNotFoundError, URDFError

#: URDF joint types that ftrobot puts on a chain (``continuous`` as a full turn).
REVOLUTE_TYPES = ("revolute", "continuous")


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>`` of a URDF: its type, parent and child links, whether it mimics another."""

    name: str
    kind: str
    parent: str
    child: str
    mimic: bool


@dataclass(frozen=True)
class UrdfTree:
    """The links and joints of a URDF.

    Attributes:
        joints: Joint name -> :class:`UrdfJoint`, in file order.
        links: Link names, in file order.
    """

    joints: dict[str, UrdfJoint]
    links: tuple[str, ...]

    @classmethod
    def from_xml(cls, root: ET.Element) -> UrdfTree:
        joints = {}
        for j in root.findall("joint"):
            parent, child = j.find("parent"), j.find("child")
            joints[j.get("name", "")] = UrdfJoint(
                j.get("name", ""),
                j.get("type", ""),
                "" if parent is None else parent.get("link", ""),
                "" if child is None else child.get("link", ""),
                j.find("mimic") is not None,
            )
        links = tuple(link.get("name", "") for link in root.findall("link"))
        return cls(joints, links)

    def joint_to(self, link: str) -> UrdfJoint | None:
        """The joint whose child is ``link`` (``None`` for the root link)."""
        for joint in self.joints.values():
            if joint.child == link:
                return joint
        return None

    def revolute_depth(self, link: str) -> int:
        """Revolute (and continuous) joints, mimic ones aside, from the root to ``link``."""
        depth, seen = 0, set()
        joint = self.joint_to(link)
        while joint is not None and joint.name not in seen:
            seen.add(joint.name)
            depth += joint.kind in REVOLUTE_TYPES and not joint.mimic
            joint = self.joint_to(joint.parent)
        return depth

    def leaves(self) -> list[str]:
        """Links that no joint has as its parent."""
        parents = {j.parent for j in self.joints.values()}
        return [link for link in self.links if link not in parents]

    def tip_candidates(self) -> tuple[int, list[str]]:
        """The leaves that end the longest revolute chain, and its length."""
        depths = {leaf: self.revolute_depth(leaf) for leaf in self.leaves()}
        longest = max(depths.values(), default=0)
        return longest, [leaf for leaf, d in depths.items() if d == longest and longest > 0]


def full_turn_xml(root: ET.Element) -> tuple[str, tuple[str, ...]]:
    """The URDF text with every ``continuous`` joint a revolute one over ``[-pi, pi]``.

    Returns:
        ``(xml, names)``: the text to build the model from and the joints changed.
    """
    changed = []
    for j in root.findall("joint"):
        if j.get("type") != "continuous":
            continue
        j.set("type", "revolute")
        limit = j.find("limit")
        if limit is None:
            limit = ET.SubElement(j, "limit", {"effort": "0", "velocity": "0"})
        limit.set("lower", repr(-math.pi))
        limit.set("upper", repr(math.pi))
        changed.append(j.get("name", ""))
    return ET.tostring(root, encoding="unicode"), tuple(changed)


def choose_tip(tree: UrdfTree, frames: list[str], requested: str | None) -> tuple[str, str]:
    """The tip frame and a note on how it was chosen (``""``: asked for, or ``tool``).

    Raises:
        FrameNotFoundError: ``requested`` is not a frame; or none was asked for,
            there is no ``tool`` frame and not exactly one leaf ends the longest
            revolute chain (the message names ``--tip`` and the candidates).
    """
    depth, candidates = tree.tip_candidates()
    if requested is not None:
        if requested not in frames:
            raise FrameNotFoundError(requested, frames, candidates)
        return requested, ""
    if "tool" in frames:
        return "tool", ""
    if len(candidates) == 1:
        return candidates[0], (
            f"no frame named 'tool': tip {candidates[0]!r}, the one leaf that ends the "
            f"longest revolute chain ({depth} joints); choose another with --tip FRAME"
        )
    raise FrameNotFoundError("tool", frames, candidates, depth)


@dataclass(frozen=True)
class ChainPlan:
    """Which joints of the full model form the chain, and in which frame.

    Attributes:
        tip: The tip frame.
        base: The base frame the chain is expressed in.
        chain: Names of the chain's joints, base to tip.
        before_base: Joints between the root and the base, locked.
        mimic: Mimic joints on the chain, locked.
        off_chain: Every other joint, locked.
    """

    tip: str
    base: str
    chain: tuple[str, ...]
    before_base: tuple[str, ...]
    mimic: tuple[str, ...]
    off_chain: tuple[str, ...]

    @property
    def locked(self) -> tuple[str, ...]:
        """Every joint locked at its neutral value."""
        return self.before_base + self.mimic + self.off_chain

    def note(self) -> str:
        """One line on the joints locked for a reason the user may not expect (``""``: none)."""
        parts = []
        if self.mimic:
            parts.append(f"mimic joints {', '.join(self.mimic)}")
        if self.before_base:
            parts.append(f"joints before the base {', '.join(self.before_base)}")
        if not parts:
            return ""
        return f"locked at their neutral value: {'; '.join(parts)}"


def _path_joints(model: pin.Model, frame_id: int) -> list[int]:
    """Pinocchio joint ids from the root to the joint that moves frame ``frame_id``."""
    joint = int(model.frames[frame_id].parentJoint)
    path = []
    while joint > 0:
        path.append(joint)
        joint = int(model.parents[joint])
    return path[::-1]


def _revolute(model: pin.Model, jid: int) -> bool:
    return model.joints[jid].shortname().startswith(("JointModelR", "JointModelRevolute"))


def plan_chain(
    full: pin.Model, tree: UrdfTree, tip: str, base: str | None, path: object
) -> ChainPlan:
    """The chain from the base to ``tip`` in ``full`` (see the module docstring).

    Raises:
        FrameNotFoundError: ``base`` is not a frame of the model.
        URDFError: The base is moved by a joint that is not on the path to the
            tip, or lies past the tip; a joint on the chain is not revolute; or
            no joint moves the tip.
    """
    frames = [f.name for f in full.frames if f.name != "universe"]
    to_tip = _path_joints(full, full.getFrameId(tip))
    names = [str(full.names[j]) for j in to_tip]
    mimic = {n for n in names if n in tree.joints and tree.joints[n].mimic}
    if base is not None:
        if not full.existFrame(base):
            raise FrameNotFoundError(base, frames, option="--base")
        moved_by = int(full.frames[full.getFrameId(base)].parentJoint)
        if moved_by and moved_by not in to_tip:
            raise URDFError(
                f"URDF {path}: --base {base!r} is moved by joint {full.names[moved_by]!r}, which "
                f"is not on the path from the root to the tip {tip!r}; give a frame on that path"
            )
        start = to_tip.index(moved_by) + 1 if moved_by else 0
    else:
        start = len(to_tip)
        while start > 0 and (_revolute(full, to_tip[start - 1]) or names[start - 1] in mimic):
            start -= 1
    chain = [n for n in names[start:] if n not in mimic]
    for jid, name in zip(to_tip[start:], names[start:], strict=True):
        if name not in mimic and not _revolute(full, jid):
            kind = tree.joints[name].kind if name in tree.joints else full.joints[jid].shortname()
            raise URDFError(
                f"URDF {path}: joint {name!r} on the chain to {tip!r} is not revolute ({kind}); "
                "ftrobot analyses serial revolute arms: choose a tip before it (--tip) or a "
                "base after it (--base)"
            )
    if not chain:
        last = f"joint {names[-1]!r}, which is not revolute" if names else "no joint"
        raise URDFError(
            f"URDF {path}: frame {tip!r} is not moved by any joint"
            + (f" after the base {base!r}" if base is not None else "")
            + f" of a revolute chain (it is moved by {last}); choose another --tip"
        )
    if base is None:
        first = tree.joints.get(chain[0])
        base = first.parent if first is not None and full.existFrame(first.parent) else "universe"
    return ChainPlan(
        tip=tip,
        base=base,
        chain=tuple(chain),
        before_base=tuple(names[:start]),
        mimic=tuple(n for n in names[start:] if n in mimic),
        off_chain=tuple(str(full.names[j]) for j in range(1, full.njoints) if j not in to_tip),
    )


def base_placement(model: pin.Model, base: str) -> pin.SE3:
    """Placement of ``base`` in the root frame of ``model`` (a frame no joint of it moves)."""
    frame = model.frames[model.getFrameId(base)]
    if int(frame.parentJoint) != 0:
        raise URDFError(f"base frame {base!r} is moved by a joint of the chain")
    return pin.SE3(frame.placement)


def rebase(model: pin.Model, base: pin.SE3, geom: pin.GeometryModel | None = None) -> None:
    """Express ``model`` (and ``geom``) in the frame ``base`` of its root, in place.

    Whatever hangs on the root (the first joint, the root's frames and
    geometry objects) is moved by ``base^-1``; the rest follows.
    """
    inverse = base.inverse()
    for j in range(1, model.njoints):
        if int(model.parents[j]) == 0:
            model.jointPlacements[j] = inverse * model.jointPlacements[j]
    for i in range(len(model.frames)):
        if int(model.frames[i].parentJoint) == 0:
            model.frames[i].placement = inverse * model.frames[i].placement
    if geom is not None:
        for i in range(len(geom.geometryObjects)):
            if int(geom.geometryObjects[i].parentJoint) == 0:
                geom.geometryObjects[i].placement = inverse * geom.geometryObjects[i].placement
