"""The one matplotlib set-up of ftrobot: the Agg backend and saving a figure.

Every figure module draws through :func:`pyplot` (matplotlib imported only
then, with the Agg backend, so no display is needed) and ends with
:func:`save`, which creates the folder, writes the image in the format of
its suffix (``.png``, ``.pdf``, ``.svg``), closes the figure and returns the path.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

#: Resolution of the written images [dots per inch].
DPI = 120


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig: Any, path: str | Path, dpi: float = DPI) -> Path:
    """Write ``fig`` to ``path`` (folders created), close it and return the path.

    Args:
        fig: A matplotlib figure.
        path: Output image; the format follows the suffix.
        dpi: Resolution [dots per inch].
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    pyplot().close(fig)
    return out
