"""PNG textures (colour bar, labels) on planes that face the camera.

meshcat cannot draw 2-D overlays on the live page, so the colour bar and the
locked-joint label are PNG images made with matplotlib (no pyplot, no
display) and drawn as textures on planes in the scene. matplotlib and meshcat
are imported only when an image is made or drawn.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ftrobot.jacobian.matrix import FloatArray
from ftrobot.viewer.scene import homogeneous, meshcat_geometry


@dataclass(frozen=True)
class Billboard:
    """A PNG placed beside the framed scene, facing the camera.

    Attributes:
        png: The image.
        right: Centre's offset to the right of the scene centre, in framing radii.
        up: Centre's offset upwards, in framing radii.
        width: Width of the plane, in framing radii.
        aspect: Width / height of the image.
    """

    png: bytes
    right: float
    up: float
    width: float
    aspect: float


def png_figure(draw: Callable[[Any], None], size_in: tuple[float, float]) -> bytes:
    """PNG bytes of a matplotlib figure drawn by ``draw(fig)`` (no pyplot, no display).

    Args:
        draw: Draws on the ``matplotlib.figure.Figure`` it is given.
        size_in: Figure width and height [in], at 100 dpi.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=size_in, dpi=100)
    draw(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", facecolor="white")
    return buf.getvalue()


#: The colour bar's axes in :func:`colorbar_png` (left, bottom, width, height), figure fractions.
COLORBAR_AXES = (0.12, 0.14, 0.28, 0.76)
#: Width / height of :func:`colorbar_png`'s image (1.6 x 4.8 in).
COLORBAR_ASPECT = 1 / 3


def colorbar_png(
    vmax: float,
    cmap: str = "viridis",
    label: str = "K",
    note: str = "grey: not\nreachable in 6-D",
) -> bytes:
    """A vertical colour bar from 0 to ``vmax`` as PNG bytes (1.6 x 4.8 in).

    Args:
        vmax: Value at the top of the bar.
        cmap: A matplotlib colour map name.
        label: Title above the bar.
        note: Small text below the bar.
    """
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    def draw(fig: Any) -> None:
        ax = fig.add_axes(COLORBAR_AXES)
        fig.colorbar(ScalarMappable(Normalize(0.0, vmax), cmap), cax=ax)
        ax.set_title(label, fontsize=16, pad=10)
        ax.tick_params(labelsize=13)
        fig.text(0.5, 0.015, note, ha="center", fontsize=10)

    return png_figure(draw, (1.6, 4.8))


def colorbar_point(fraction: float, x: float = 0.0) -> FloatArray:
    """A point on a colour-bar billboard, in the plane's frame with its width as unit.

    Args:
        fraction: Value over the bar's top value (0 at the bottom of the bar, 1 at its top).
        x: Horizontal position as a fraction of the image width (0 left edge, 1 right edge).

    Returns:
        ``(x, y, 0)`` with the plane's centre at the origin (see :func:`draw_billboard`).
    """
    _, bottom, _, height = COLORBAR_AXES
    y = (bottom + height * float(np.clip(fraction, 0.0, 1.0)) - 0.5) / COLORBAR_ASPECT
    return np.array([x - 0.5, y, 0.0])


def text_png(text: str, color: str = "#b00000") -> tuple[bytes, float]:
    """A one-line label (matplotlib mathtext allowed) as PNG bytes and its width / height.

    Args:
        text: The label.
        color: A matplotlib colour (default dark red, the locked joint's).
    """
    size = (0.5 + 0.115 * len(text), 0.55)

    def draw(fig: Any) -> None:
        fig.text(0.5, 0.5, text, ha="center", va="center", fontsize=15, color=color)

    return png_figure(draw, size), size[0] / size[1]


class PlaneGeometry:
    """three.js ``PlaneGeometry`` (in the local x-y plane, facing +z) for meshcat.

    Args:
        width: Size along local x [m].
        height: Size along local y [m].
    """

    field = "geometries"

    def __init__(self, width: float, height: float) -> None:
        import uuid

        self.uuid = str(uuid.uuid1())
        self.width, self.height = width, height

    def intrinsic_transform(self) -> FloatArray:
        """No transform: the plane is drawn as given."""
        return np.eye(4)

    def lower_in_object(self, object_data: dict[str, Any]) -> str:
        """Add the plane to meshcat's scene JSON and return its uuid."""
        object_data.setdefault(self.field, []).append(
            {"uuid": self.uuid, "type": "PlaneGeometry", "width": self.width, "height": self.height}
        )
        return self.uuid


def draw_billboard(
    vis: Any,
    path: str,
    board: Billboard,
    center: FloatArray,
    radius: float,
    view_dir: FloatArray,
) -> None:
    """Draw ``board`` at ``path``, facing the camera, beside the framed scene.

    The plane is one unit wide (``1 / board.aspect`` high) and the transform
    at ``path`` scales it to its size, so nodes under ``path`` are placed in
    units of the plane's width, centred on it (see :func:`colorbar_point`)
    and keep their place on it when the scene is framed again.

    Args:
        vis: The ``meshcat.Visualizer``.
        path: Viewer path of the plane.
        board: The image and its placement in framing radii.
        center: Centre of the framed scene [m].
        radius: Framing radius [m].
        view_dir: Unit vector from the scene centre towards the camera.
    """
    mg = meshcat_geometry()
    back = view_dir
    up_dir = np.array([0.0, 0.0, 1.0]) - back[2] * back
    up_dir /= np.linalg.norm(up_dir)
    right_dir = np.cross(up_dir, back)
    size = board.width * radius
    texture = mg.ImageTexture(image=mg.PngImage(board.png))
    material = mg.MeshBasicMaterial(map=texture, transparent=False)
    vis[path].set_object(mg.Mesh(PlaneGeometry(1.0, 1.0 / board.aspect), material))
    centre = center + radius * (board.right * right_dir + board.up * up_dir)
    rotation = np.column_stack([right_dir, up_dir, back])
    vis[path].set_transform(homogeneous(size * rotation, centre))
