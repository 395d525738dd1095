"""Bundled robots by name: the paper's designs and real 7-joint arms.

* ``robot1``, ``robot2``: Eq. (6) in the identity order and in Robot 2's
  order ``[j7 j6 j4 j2 j3 j1 j5]``, synthesized and exported to ``urdf/``.
* ``panda``, ``xarm7``: the 7-joint arms of ``example-robot-data``, whose
  6.x releases install URDFs under the cmeel prefix with no Python loader;
  the share folder is found from the installed distribution's file list.

Any other argument that names an existing file is loaded as a URDF.
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from numpy.typing import ArrayLike

from ftrobot.arm.model import ArmModel, load_arm
from ftrobot.design.synthesis import synthesize
from ftrobot.design.urdf_export import dh_to_urdf
from ftrobot.exceptions import FtrobotError, UnknownRobotError, URDFError
from ftrobot.jacobian.matrix import PAPER_JACOBIAN, ROBOT1_ORDER, ROBOT2_ORDER

_PACKAGE_DIR = Path(__file__).resolve().parents[1]


def urdf_dir() -> Path:
    """The folder of bundled URDFs: the checkout's ``urdf/``, or the wheel's copy."""
    for candidate in (_PACKAGE_DIR.parent / "urdf", _PACKAGE_DIR / "_urdf"):
        if candidate.is_dir():
            return candidate
    raise FtrobotError("bundled URDF folder not found; reinstall ftrobot")


@lru_cache(maxsize=1)
def example_robot_data_share() -> Path:
    """``.../share/example-robot-data`` of the installed example-robot-data.

    Raises:
        FtrobotError: example-robot-data is not installed.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as e:
        raise FtrobotError(
            "example-robot-data is not installed: pip install example-robot-data"
        ) from e
    for f in dist.files or []:
        parts = Path(str(f)).parts
        if "example-robot-data" in parts and "share" in parts and "robots" in parts:
            located = Path(str(dist.locate_file(f)))
            idx = located.parts.index("robots")
            return Path(*located.parts[:idx])
    raise FtrobotError("example-robot-data is installed but its share folder was not found")


@dataclass(frozen=True)
class BundledRobot:
    """A robot known by name.

    Attributes:
        name: The name users type.
        description: One line for listings.
        tip: Default tip frame.
        locate: Returns the URDF path.
        package_dirs: Returns the mesh search folders.
        design_q: Design-point configuration [rad] for URDFs that carry none.
    """

    name: str
    description: str
    tip: str
    locate: Callable[[], Path]
    package_dirs: Callable[[], tuple[str, ...]] = lambda: ()
    design_q: tuple[float, ...] | None = None


def _erd(relative: str) -> Callable[[], Path]:
    return lambda: example_robot_data_share() / "robots" / relative


def _erd_packages() -> tuple[str, ...]:
    return (str(example_robot_data_share().parent),)


BUNDLED: dict[str, BundledRobot] = {
    "robot1": BundledRobot(
        "robot1",
        "Eq. (6) in the identity order (Table I)",
        "tool",
        lambda: urdf_dir() / "robot1.urdf",
    ),
    "robot2": BundledRobot(
        "robot2",
        "Eq. (6) in the order [j7 j6 j4 j2 j3 j1 j5] (Table III)",
        "tool",
        lambda: urdf_dir() / "robot2.urdf",
    ),
    "pa10": BundledRobot(
        "pa10",
        "PA-10-like 7-joint arm: spherical shoulder and wrist (ftrobot.arm.pa10)",
        "tool",
        lambda: urdf_dir() / "pa10.urdf",
    ),
    # The real arms' design points are the best-K (6-D task) configurations found by
    # ftrobot.studies.best_k.best_k from 20,000 uniform joint vectors (seed 0), rounded to
    # 1 mrad: K = 0.0510 (panda) and 0.0454 (xarm7). The middle of their joint ranges,
    # the default for URDFs without a design point, is singular (K = 0).
    "panda": BundledRobot(
        "panda",
        "Franka Emika Panda (example-robot-data)",
        "panda_hand_tcp",
        _erd("panda_description/urdf/panda.urdf"),
        _erd_packages,
        (1.784, 0.727, 1.281, -2.424, 1.183, 0.019, 1.969),
    ),
    "xarm7": BundledRobot(
        "xarm7",
        "UFactory xArm7 (example-robot-data)",
        "link_eef",
        _erd("xarm_description/urdf/xarm7.urdf"),
        _erd_packages,
        (1.673, 0.776, 1.303, 0.743, 1.188, 3.109, 0.368),
    ),
}


def bundled_names() -> list[str]:
    """Names of the bundled robots."""
    return list(BUNDLED)


def robot_urdf_path(name: str) -> Path:
    """URDF path of a bundled robot or an existing file.

    Raises:
        UnknownRobotError: Neither a bundled name nor an existing file.
    """
    if name in BUNDLED:
        return BUNDLED[name].locate()
    path = Path(name)
    if path.suffix.lower() == ".urdf" or path.exists():
        if not path.is_file():
            raise URDFError(f"URDF file {path} does not exist")
        return path
    raise UnknownRobotError(name, bundled_names())


def load_robot(
    name: str,
    tip: str | None = None,
    *,
    base: str | None = None,
    design_q: ArrayLike | None = None,
    package_dirs: tuple[str, ...] = (),
) -> ArmModel:
    """A bundled robot by name, or a URDF by path, as an :class:`ArmModel`.

    Args:
        name: ``robot1``, ``robot2``, ``panda``, ``xarm7``, ... or a URDF path.
        tip: Tip frame; default the robot's own (for URDF files ``tool``, else
            the one leaf that ends the longest revolute chain).
        base: Base frame (default: the parent link of the first chain joint).
        design_q: Design point [rad] (default: the robot's own, the URDF's
            ``ftrobot:design_q`` comment, else the middle of the joint ranges).
        package_dirs: Folders for ``package://`` mesh paths, searched first.
    """
    if name in BUNDLED:
        robot = BUNDLED[name]
        return load_arm(
            robot.locate(),
            tip or robot.tip,
            name=name,
            design_q=robot.design_q if design_q is None else design_q,
            package_dirs=tuple(package_dirs) + robot.package_dirs(),
            base=base,
        )
    path = robot_urdf_path(name)
    return load_arm(
        path, tip, design_q=design_q, package_dirs=mesh_dirs(path, package_dirs), base=base
    )


def mesh_dirs(urdf: Path, given: tuple[str, ...] = ()) -> tuple[str, ...]:
    """Folders searched for ``package://NAME/...`` meshes, in order.

    The folders given (``--package-dir``), then those of ``ROS_PACKAGE_PATH``,
    then the URDF's own folder and its four parents (a package laid out as
    ``NAME/urdf/robot.urdf`` next to its ``NAME/meshes`` is found so).
    """
    import os

    ros = [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    folder = Path(urdf).resolve().parent
    near = [folder, *list(folder.parents)[:4]]
    out: list[str] = []
    for d in [*given, *ros, *(str(f) for f in near)]:
        if d not in out:
            out.append(d)
    return tuple(out)


def paper_robot_urdf(name: str) -> str:
    """URDF text of ``robot1`` or ``robot2`` regenerated from Eq. (6)."""
    order = {"robot1": ROBOT1_ORDER, "robot2": ROBOT2_ORDER}[name]
    syn = synthesize(PAPER_JACOBIAN, order)
    return dh_to_urdf(
        syn.dh,
        name,
        comment=(
            f"Generated by ftrobot from Eq. (6) of Ben-Gharbia, Maciejewski and Roberts, "
            f"column order {syn.order_string}; regenerate with: python -m ftrobot.regenerate"
        ),
    )


def regenerate_bundled_urdfs(folder: Path | None = None) -> list[Path]:
    """Write the generated bundled URDFs (``robot1``, ``robot2``, ``pa10``) into ``folder``."""
    from ftrobot.files import atomic_write_text

    out = folder or urdf_dir()
    paths = []
    for name in ("robot1", "robot2"):
        p = out / f"{name}.urdf"
        atomic_write_text(p, paper_robot_urdf(name))
        paths.append(p)
    from ftrobot.arm.pa10 import pa10_urdf

    atomic_write_text(out / "pa10.urdf", pa10_urdf())
    paths.append(out / "pa10.urdf")
    return paths
