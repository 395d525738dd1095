"""Tests of ftrobot.plots.figure: the one backend and save helper."""

from __future__ import annotations

from pathlib import Path

import pytest

from ftrobot.plots.figure import pyplot, save

from conftest import assert_nontrivial_png


def _figure():  # type: ignore[no-untyped-def]
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4.0, 3.0))
    ax.plot([0, 1, 2, 3], [0, 1, 0, 1], "o-", label="line")
    ax.fill_between([0, 3], [0, 0], [0.5, 0.5], alpha=0.3)
    ax.set_title("a title")
    ax.legend()
    return plt, fig


def test_backend_is_agg() -> None:
    import matplotlib

    pyplot()
    assert matplotlib.get_backend().lower() == "agg"


def test_save_writes_the_folder_and_closes_the_figure(tmp_path: Path) -> None:
    plt, fig = _figure()
    out = save(fig, tmp_path / "a" / "b" / "fig.png")
    assert out == tmp_path / "a" / "b" / "fig.png"
    assert_nontrivial_png(out)
    assert not plt.fignum_exists(fig.number)


@pytest.mark.parametrize(("suffix", "magic"), [(".pdf", b"%PDF"), (".svg", b"<?xml")])
def test_format_follows_the_suffix(tmp_path: Path, suffix: str, magic: bytes) -> None:
    _, fig = _figure()
    out = save(fig, tmp_path / f"fig{suffix}")
    assert out.read_bytes()[: len(magic)] == magic


def test_dpi_sets_the_pixel_size(tmp_path: Path) -> None:
    from PIL import Image

    _, fig = _figure()
    out = save(fig, tmp_path / "fig.png", dpi=100)
    with Image.open(out) as img:
        assert img.size == (400, 300)  # 4 x 3 inches at 100 dots per inch
