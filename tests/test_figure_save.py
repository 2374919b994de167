"""``style.save`` writes the PNG that ``bbox_inches="tight"`` writes, in one draw where the tight
box fits the enlarged canvas (``style._save_png``), and in savefig's way where it does not."""

from __future__ import annotations

import numpy as np
import pytest

from membrane_cli.figures import style

DPI = 100
W, H = 4.0, 3.0  # inches


def _image(path):
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGBA")).astype(float)


def _figure(*texts):
    """A plot with labels, and ``(x, text)`` pairs written at x inches from the figure's left."""
    plt = style.pyplot()
    fig, ax = plt.subplots(figsize=(W, H))
    ax.plot([0, 1], [0, 2], lw=2)
    ax.set_xlabel("x label")
    ax.set_ylabel("y label")
    ax.legend(["a line"], loc="upper left", bbox_to_anchor=(1.02, 1.0))  # outside, on the right
    for x, text in texts:
        fig.text(x / W, 0.5, text)
    return fig


def _both(tmp_path, *texts):
    """(one draw or not, this PNG, savefig's tight PNG) of the same figure."""
    fig = _figure(*texts)
    one = style._save_png(fig, tmp_path / "one.png", DPI)
    style.pyplot().close(fig)
    fig = _figure(*texts)
    fig.savefig(tmp_path / "tight.png", dpi=DPI, bbox_inches="tight")
    style.pyplot().close(fig)
    return one, _image(tmp_path / "one.png"), _image(tmp_path / "tight.png")


def test_one_draw_writes_the_tight_box(tmp_path):
    """Ink outside the figure (a text 0.3 in left of it, the legend right of it): drawn once, the
    same size as savefig's tight PNG, and the same drawing but for sub-pixel placement."""
    one, a, b = _both(tmp_path, (-0.3, "left text"))
    assert one
    assert a.shape == b.shape
    assert a.shape[1] > W * DPI  # wider than the figure: what lies outside it was kept
    assert np.abs(a - b).mean() < 3.0  # of 255: anti-aliased edges half a pixel apart
    # every column and row with ink in one has ink in the other within a pixel
    for axis in (0, 1):
        ink_a = (a[..., :3] < 250).any(axis=2).any(axis=axis)
        ink_b = (b[..., :3] < 250).any(axis=2).any(axis=axis)
        near_b = ink_b | np.roll(ink_b, 1) | np.roll(ink_b, -1)
        assert not (ink_a & ~near_b).any()


@pytest.mark.parametrize("texts", [
    [(-(style.REACH[0] + 2.0), "far text")],  # wholly beyond the canvas
    # across the canvas's left edge with a gap of blank columns at the edge itself: no ink on the
    # edge column, yet the words on the left of it lie outside (a crop of the pixels missed them)
    [(-(style.REACH[0] + 0.6), "words" + " " * 12 + "more words")],
])
def test_a_box_beyond_the_canvas_is_drawn_at_its_size(tmp_path, texts):
    one, a, b = _both(tmp_path, *texts)
    assert not one
    assert a.shape == b.shape and np.array_equal(a, b)  # savefig's own second draw
    assert a.shape[1] >= (style.REACH[0] + 0.6 + W * 0.9) * DPI


def test_a_blank_figure(tmp_path):
    fig = style.pyplot().figure(figsize=(W, H))
    assert style._save_png(fig, tmp_path / "one.png", DPI)
    fig2 = style.pyplot().figure(figsize=(W, H))
    fig2.savefig(tmp_path / "tight.png", dpi=DPI, bbox_inches="tight")
    assert _image(tmp_path / "one.png").shape == _image(tmp_path / "tight.png").shape
    for f in (fig, fig2):
        style.pyplot().close(f)


def test_other_formats_keep_savefig(tmp_path):
    out = style.save(_figure(), tmp_path / "a.svg", dpi=DPI)
    assert out.read_text(encoding="utf-8").lstrip().startswith("<?xml")
