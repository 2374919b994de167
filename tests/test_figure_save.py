"""``style.save`` writes a PNG in one draw, cropped to its ink plus the pad
(``style._save_png_cropped``), and leaves to savefig's tight box what it cannot crop."""

from __future__ import annotations

import numpy as np
import pytest

from membrane_cli.figures import style

DPI = 100


def _image(path):
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGBA"))


def _ink_box(image):
    """(top, bottom, left, right) margins in pixels between the image's edge and its ink."""
    px = image.view(np.uint32)[..., 0]
    ink = px != px[0, 0]
    rows, cols = np.flatnonzero(ink.any(axis=1)), np.flatnonzero(ink.any(axis=0))
    return rows[0], ink.shape[0] - 1 - rows[-1], cols[0], ink.shape[1] - 1 - cols[-1]


def _figure(text_x=0.5, text_y=0.5):
    plt = style.pyplot()
    fig, ax = plt.subplots(figsize=(4.0, 3.0))
    ax.plot([0, 1], [0, 2], lw=2)
    ax.set_xlabel("x label")
    ax.set_ylabel("y label")
    fig.text(text_x, text_y, "far text", transform=fig.transFigure)
    return fig


def _tight(fig, path):
    fig.savefig(path, dpi=DPI, bbox_inches="tight")


def test_the_crop_is_the_ink_plus_the_pad_on_every_side(tmp_path):
    """Ink 0.3 in left of the figure's edge (inside REACH) is kept, and every margin is the pad."""
    import matplotlib

    fig = _figure(text_x=-0.3 / 4.0)  # 0.3 in outside the 4 in figure
    assert style._save_png_cropped(fig, tmp_path / "a.png", DPI)
    image = _image(tmp_path / "a.png")
    pad = round(matplotlib.rcParams["savefig.pad_inches"] * DPI)
    assert _ink_box(image) == (pad, pad, pad, pad)
    assert image.shape[1] > 4.0 * DPI  # wider than the figure: the text outside it was drawn
    style.pyplot().close(fig)


def test_the_crop_draws_what_the_tight_box_draws(tmp_path):
    """The same ink as savefig's two draws, up to sub-pixel placement: the ink's size agrees
    within a pixel, and so does every pixel's mean over the ink (the same marks at the same
    places)."""
    fig = _figure()
    assert style._save_png_cropped(fig, tmp_path / "one.png", DPI)
    fig2 = _figure()
    _tight(fig2, tmp_path / "two.png")
    one, two = _image(tmp_path / "one.png"), _image(tmp_path / "two.png")

    def ink(image):
        t, b, left, r = _ink_box(image)
        return image[t:image.shape[0] - b, left:image.shape[1] - r, :3].astype(float)

    a, b = ink(one), ink(two)
    assert abs(a.shape[0] - b.shape[0]) <= 1 and abs(a.shape[1] - b.shape[1]) <= 1
    h, w = min(a.shape[0], b.shape[0]), min(a.shape[1], b.shape[1])
    assert abs(a[:h, :w].mean() - b[:h, :w].mean()) < 1.0  # of 255
    for f in (fig, fig2):
        style.pyplot().close(f)


@pytest.mark.parametrize("case", ["beyond_reach", "blank"])
def test_what_cannot_be_cropped_is_left_to_the_tight_box(tmp_path, case):
    """Ink at the canvas's edge (it may go on beyond it) or no ink at all: nothing written, and
    ``save`` then writes savefig's tight box, which still holds the far text."""
    plt = style.pyplot()
    if case == "blank":
        fig = plt.figure(figsize=(4.0, 3.0))
    else:
        fig = _figure(text_x=-(style.REACH + 0.5) / 4.0)
    assert not style._save_png_cropped(fig, tmp_path / "a.png", DPI)
    assert not (tmp_path / "a.png").exists()
    out = style.save(fig, tmp_path / "b.png", dpi=DPI)
    assert out.is_file()
    if case == "beyond_reach":
        # from the far text, REACH + 0.5 in left of the figure, to the Axes' right edge at 3.6 in
        assert _image(out).shape[1] >= (style.REACH + 0.5 + 3.6) * DPI


def test_other_formats_keep_savefig(tmp_path):
    out = style.save(_figure(), tmp_path / "a.svg", dpi=DPI)
    assert out.read_text(encoding="utf-8").lstrip().startswith("<?xml")
