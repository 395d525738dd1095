"""A meshcat viewer for an :class:`~ftrobot.arm.ArmModel`: pose, locked joint, loops, workspace.

:class:`ArmViewer` starts meshcat-python's own server (its bundled viewer, no
internet needed) in a subprocess and drives it through Pinocchio's
``MeshcatVisualizer``. It shows the arm with a tool-frame triad, marks a
locked joint in red with its post-failure minimum singular value, animates
the self-motion the remaining joints still have (:mod:`ftrobot.arm.self_motion`),
animates a 7-joint arm's self-motion loop at a fixed tool pose coloured by K
with the configuration of largest K on it
(:mod:`ftrobot.kinematics.self_motion`), and draws a workspace result as a
point cloud coloured by K.

meshcat cannot draw 2-D overlays on the live page, so the colour bars and the
labels are PNG textures (made with matplotlib) on planes in the scene, placed
beside the arm and facing the camera that :meth:`ArmViewer.frame_camera` sets
up. They turn with the scene when the view is orbited.

The package's modules, in the order they build on each other:

* :mod:`~ftrobot.viewer.server`: the meshcat server subprocess and port choice;
* :mod:`~ftrobot.viewer.browser`: headless-Chromium screenshots;
* :mod:`~ftrobot.viewer.workspace`: workspace result files and their colours;
* :mod:`~ftrobot.viewer.skeleton`: the kinematic skeleton drawn when meshes are missing;
* :mod:`~ftrobot.viewer.scene`: visual geometry, placements, triad, camera framing;
* :mod:`~ftrobot.viewer.billboards`: colour bar and label images facing the camera;
* :mod:`~ftrobot.viewer.loop_animation`: a self-motion loop's frames coloured by
  K, the joints' paths and the configuration of largest K;
* :mod:`~ftrobot.viewer.plan_view`: a planned motion's frames and a failure's
  continuation (the planner's follower), the path;
* :mod:`~ftrobot.viewer.limits_view`: a box of artificial limits on the joint
  axes and its FTW points;
* :mod:`~ftrobot.viewer.arm_viewer`: :class:`ArmViewer`, which puts them together.

meshcat, selenium and matplotlib are imported only when they are used.
"""

from ftrobot.viewer.arm_viewer import ArmViewer, LockResult
from ftrobot.viewer.billboards import colorbar_png, text_png
from ftrobot.viewer.browser import Chromium, find_chromium, screenshot_url
from ftrobot.viewer.loop_animation import LoopAnimation
from ftrobot.viewer.scene import BACKGROUND, CAMERA_FOV_DEG, LOCKED_RGBA
from ftrobot.viewer.server import DEFAULT_PORT
from ftrobot.viewer.workspace import WorkspacePoints, load_workspace

__all__ = [
    "BACKGROUND",
    "CAMERA_FOV_DEG",
    "DEFAULT_PORT",
    "LOCKED_RGBA",
    "ArmViewer",
    "Chromium",
    "LockResult",
    "LoopAnimation",
    "WorkspacePoints",
    "colorbar_png",
    "find_chromium",
    "load_workspace",
    "screenshot_url",
    "text_png",
]
