"""The arm's URDF with a box of artificial limits as its joint limits (``limits --urdf``).

Each chain joint's ``<limit lower upper>`` becomes its side ``[a_f, b_f]`` of
the box (a full-turn joint's arc as the range ``[a_f, b_f]``, which may pass
pi; a ``continuous`` joint becomes ``revolute``), and a comment at the top says
that these are artificial *pre-failure* limits: after a joint locks, the
healthy joints may use their physical ranges again, which the comment lists.
The ``ftrobot:design_q`` comment holds the arm's design point pulled into the box.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import URDFError
from ftrobot.failure.box import JointBox
from ftrobot.failure.position_ftw import into_box


def limits_urdf(arm: ArmModel, box: JointBox, what: str) -> str:
    """The URDF text of ``arm`` with ``box`` as its chain joints' limits.

    Args:
        arm: The arm (its URDF file, or the text it was built from).
        box: The box (radians).
        what: One line on where the box comes from, for the comment.

    Raises:
        URDFError: The arm has no URDF text, or a chain joint is not in it.
    """
    if arm.model_xml is not None:
        text = arm.model_xml
    elif arm.urdf_path is not None:
        text = Path(arm.urdf_path).read_text(encoding="utf-8")
    else:
        raise URDFError(f"{arm.name} has no URDF to write the limits into")
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    root = ET.fromstring(text, parser=parser)
    joints = {j.get("name"): j for j in root.iter("joint")}
    physical = []
    for f, name in enumerate(arm.joint_names):
        joint = joints.get(name)
        if joint is None:
            raise URDFError(f"joint {name} of {arm.name} is not in its URDF")
        if joint.get("type") == "continuous":
            joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = ET.SubElement(joint, "limit", {"effort": "0", "velocity": "0"})
        physical.append(
            f"{name} [{math.degrees(arm.lower[f]):.4f}, {math.degrees(arm.upper[f]):.4f}]"
        )
        limit.set("lower", repr(float(box.lower[f])))
        limit.set("upper", repr(float(box.upper[f])))
    comment = ET.Comment(
        f" ftrobot limits: ARTIFICIAL pre-failure joint limits ({what}). Keep the arm's "
        "configuration inside them before any failure; after a joint locks, the healthy "
        "joints may use their physical ranges again, in degrees: " + "; ".join(physical) + " "
    )
    design = into_box(box, np.asarray(arm.design_q, float)[None, :])[0]
    design_text = " ftrobot:design_q " + " ".join(repr(float(v)) for v in design) + " "
    old = [n for n in root if n.tag is ET.Comment and "ftrobot:design_q" in (n.text or "")]
    for node in old:
        root.remove(node)
    root.insert(0, ET.Comment(design_text))  # (a comment before <robot> is not kept)
    root.insert(0, comment)
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


__all__ = ["limits_urdf"]
