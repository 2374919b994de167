"""What every figure shares: pyplot on the Agg backend, saving, and one look for all commands.

One look, so figures from different runs sit side by side in a paper:

* :func:`context` applies the run's ``figure_size`` (inches), ``font_size`` (points) and a
  matplotlib ``style`` file (``--figure-size``, ``--font-size``, ``--style``) to every figure
  drawn inside it; the style file is applied first, so the two options win over it;
* :func:`legend`: one legend style (no frame, small type, the parameters written as ratios:
  ``rho/R``, ``r0/R``, ``J0``, never a mix of bars and ratios);
* :func:`parameters`: the constant parameters of a figure in one line (its title);
* :func:`threshold`: a horizontal line at a failure threshold with its meaning written on it;
* :func:`footnote`: a small line under the axes (how the curves were drawn);
* :func:`pyplot` (imported on first use, Agg backend: no display needed) and :func:`save`.

matplotlib is imported by the functions, never with this module.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Sequence
from pathlib import Path

#: figure size of a one-panel figure, inches (a column of a two-column paper is about 3.5 in)
DEFAULT_SIZE = (6.0, 4.2)
#: every legend in every figure
LEGEND_KW = dict(frameon=False, fontsize="small", handlelength=1.8, borderaxespad=0.4)
#: each parameter as a ratio, in Unicode (cheaper to draw than mathtext, typeset the same)
SYMBOLS = {"J0": "J₀", "rho": "ρ/R", "r0": "r₀/R"}
PRESSURE_WORDS = {"volume": "volume-controlled (V = V₀)", "constant": "constant pressure (p = p₀, permeable)"}

#: (k, n): this process draws and saves its share, the k-th of n, of a job's figures
#: (:mod:`membrane_cli.figures.workers` splits them between processes this way); (0, 1): every
#: figure.  Every process sees the same sequence of figures.  With a :class:`Ticket` shared by
#: the processes (forked from one another), each figure is taken by the first process to reach
#: it, so a process that drew cheap figures goes on to the next while the other still draws;
#: without one (spawned workers), each figure in turn goes to the process with the least
#: drawing so far (figures weighted by their cost, ties to the lowest k), which each process
#: knows without a word to the others.
_share = (0, 1)
_loads: list[float] = [0.0]
_ticket = None  # the shared Ticket of share(), or None
_seen = 0  # figures of the sequence this process has reached
_claimed: bool | None = None  # a claim made before the figure was built, for its save()


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (no display needed): the run's figure files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    _share_mathtext()
    return plt


def user_pyplot():
    """``matplotlib.pyplot`` on whatever backend the user's session has (a notebook's inline
    one, a script's window): the Python API's plots into a new figure.  ``pyplot()`` would
    switch a notebook to Agg, after which its figures no longer show."""
    import matplotlib.pyplot as plt

    return plt


class _SharedMathText:
    """``RendererAgg.mathtext_parser`` while :func:`save` writes a figure: one parser for every
    figure of the process.

    matplotlib caches a parsed ``$...$`` label per parser, and every figure's renderer makes its
    own parser, so each figure parsed its labels again (the x label of the 11 path figures, the
    y labels, the thresholds): pyparsing was 15 % of the drawing time.  A parse depends only on
    the text, dpi, font and hinting, which are its cache key, so a shared parser draws the
    same pixels (measured: 12 figures of the main case 2.35 -> 2.21 s of CPU, best of 6).
    Outside :func:`save` (a notebook's own figures) each renderer keeps its own parser.

    The shared parser is the first renderer's own one, kept per output type: matplotlib 3.11's
    Agg renderer parses to paths, 3.7-3.10's to raster images, and a parser of the other type
    returns what the renderer cannot unpack (every figure failed under matplotlib 3.10).
    """

    active = False
    parsers: dict = {}  # output type -> the parser every renderer of that type shares

    def __get__(self, renderer, cls=None):
        if renderer is None:
            return self
        own = renderer.__dict__["_own_mathtext_parser"]
        kind = getattr(own, "_output_type", None)
        if _SharedMathText.active and kind is not None:
            return _SharedMathText.parsers.setdefault(kind, own)
        return own

    def __set__(self, renderer, parser):
        renderer.__dict__["_own_mathtext_parser"] = parser


# A forked process must parse its own labels: a parse holds the FreeType faces it laid out
# with, and a fork shares their open font files (one file position for both processes), so
# two processes drawing at once read each other's glyphs: FT_Load_Glyph errors ("too many
# hints") that sent the figures back to the run's process, and once a wrong letter in a
# legend (review of 9b77ef1, a process that had drawn figures before it started the workers).
# matplotlib clears its own font cache in a fork the same way.
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_SharedMathText.parsers.clear)


def _share_mathtext() -> None:
    from matplotlib.backends import backend_agg

    if not isinstance(backend_agg.RendererAgg.__dict__.get("mathtext_parser"), _SharedMathText):
        backend_agg.RendererAgg.mathtext_parser = _SharedMathText()


@contextlib.contextmanager
def context(figure_size: Sequence[float] | None = None, font_size: float | None = None,
            style: str | Path | None = None) -> Iterator[None]:
    """rcParams for the figures drawn inside: a style file, then the size and font options."""
    plt = pyplot()
    rc = {"figure.figsize": tuple(figure_size) if figure_size else DEFAULT_SIZE,
          "axes.grid": True, "grid.alpha": 0.3, "legend.frameon": False,
          "savefig.bbox": "tight"}
    if font_size:
        rc.update({"font.size": float(font_size)})
    with contextlib.ExitStack() as stack:
        if style:
            stack.enter_context(plt.style.context(str(style)))
        stack.enter_context(plt.rc_context(rc))
        yield


def panel_size(ncols: int, nrows: int = 1, aspect: float | None = None) -> tuple[float, float]:
    """Size of a figure of ``ncols x nrows`` panels, each as wide as the one-panel figure's height
    times ``aspect`` (default: square-ish panels for shapes)."""
    plt = pyplot()
    w, h = plt.rcParams["figure.figsize"]
    a = 1.0 if aspect is None else aspect
    return (min(h * a, w) * ncols, h * nrows)


#: marker and words of every event and stop kind a figure marks, most important first (a merged
#: marker of several kinds shows the first in the second's outline).  One table for the path
#: figures and the failure maps, so a stop reads and looks the same in both; the run's stops
#: without failure (a fold, a slack meridian, a wrinkled zone at the contact) are marked too,
#: where a curve that just ends looked like a failure.  ``*_at_inflation``: a failure already
#: at the inflated sphere (d = 0), hollow, since it is not a crossing of its threshold.
MARKS: dict[str, tuple[str, str]] = {
    "local_failure": ("X", "local failure"),
    "energy_failure": ("o", "energy failure"),
    "local_at_inflation": ("X", "local failure: J > J₀ already at inflation"),
    "energy_at_inflation": ("o", "energy failure: E > Eₚ already at inflation"),
    "slack_meridian": ("P", "meridian goes slack"),
    "limit_point": ("<", "path folds back (limit point)"),
    "wrinkled_contact": ("h", "wrinkled zone meets the contact"),
    "bottomed_out": ("D", "indenter at the support"),
    "stretch_limit": ("*", "stretch limit reached"),
    "unstable_sphere": ("p", "unstable sphere (past the pressure maximum)"),
    "wrinkling": ("s", "wrinkling"),
    "unwrinkling": (">", "wrinkled zone closes"),
    "contact_loss": ("v", "contact loss"),
    "shank_contact": ("^", "contact reaches the shank"),
    "solver_failure": ("x", "solver failure (path ends)"),
    "end_reached": ("|", "end of the run"),
}
#: the kinds drawn hollow: not a located crossing (a failure at inflation, a path that ends)
HOLLOW = ("local_at_inflation", "energy_at_inflation", "solver_failure")
#: line styles of overlaid cases, with their colours, so they part in greyscale too
LINE_STYLES = ("-", "--", "-.", ":")


#: a legend with more entries than this goes outside the Axes, to the right (it would hide curves)
LEGEND_INSIDE_MAX = 5


def legend(ax, handles=None, labels=None, **kw):
    """The one legend style: inside ("best") when short, outside on the right when long;
    ``None`` when the Axes has nothing labelled."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return None
    where = (dict(loc="best") if len(handles) <= LEGEND_INSIDE_MAX
             else dict(loc="upper left", bbox_to_anchor=(1.01, 1.0)))
    return ax.legend(handles, labels, **{**LEGEND_KW, **where, **kw})


def value(x: float) -> str:
    """A parameter value as a person writes it (``0.5``, ``1.05``, ``15``)."""
    return f"{float(x):.6g}"


def parameters(*, J0=None, rho=None, r0=None, pressure: str | None = None, material: str = "varga",
               extra: Sequence[str] = ()) -> str:
    """``J₀ = 15, ρ/R = 0.5, r₀/R = 1.5, volume-controlled (V = V₀)``: the given (constant)
    parameters of a figure, for its title.

    Unicode, not mathtext: the symbols are typeset all the same, and a mathtext title costs a
    fifth of a figure's drawing time (measured: 0.03 of 0.16 s), twice over with a tight box.
    """
    parts = []
    if material != "varga":
        parts.append(material)
    elif J0 is not None:
        parts.append(f"J₀ = {value(J0)}")
    if rho is not None:
        parts.append(f"ρ/R = {value(rho)}")
    if r0 is not None:
        parts.append(f"r₀/R = {value(r0)}")
    if pressure:
        parts.append(PRESSURE_WORDS.get(pressure, pressure))
    parts += list(extra)
    return ", ".join(parts)


def case_label(vary: Sequence[str], *, J0=None, rho=None, r0=None, material: str = "varga") -> str:
    """A legend label naming only the parameters in ``vary`` (those that differ between cases)."""
    vals = {"J0": J0, "rho": rho, "r0": r0}
    parts = []
    for k in ("J0", "rho", "r0"):
        if k in vary and vals[k] is not None and not (k == "J0" and material != "varga"):
            parts.append(f"{SYMBOLS[k]} = {value(vals[k])}")
    return ", ".join(parts)


def set_title(ax, text: str, **kw):
    """``ax.set_title``, pinned at the top of the Axes where matplotlib would place it there
    anyway, which saves its placement: about a tenth of a path figure's drawing (0.015-0.02
    of 0.16 s).

    matplotlib moves an automatically placed title up past what lies above the Axes: x tick
    labels or an x label on top, a y-axis offset text (``1e-5``) under the title, another
    Axes sharing the box (a twin, an inset); to know, it measures every y tick label at each
    draw, twice with a tight bounding box.  Where none of these is there (the data's limits
    are set: call it after plotting) the title stays at y = 1 and pinning it there draws the
    same pixels (tests/test_figure_marks.py); anywhere else it is left to matplotlib.
    """
    if _title_stays(ax):
        kw.setdefault("y", 1.0)
    return ax.set_title(text, **kw)


def _title_stays(ax) -> bool:
    try:
        if ax.xaxis.get_ticks_position() in ("top", "unknown") or ax.xaxis.get_label_position() == "top":
            return False
        if ax.child_axes:
            return False
        box = ax.get_position()
        if any(o is not ax and o.get_position().overlaps(box) for o in ax.get_figure().axes):
            return False
        fmt = ax.yaxis.get_major_formatter()
        if hasattr(fmt, "set_locs") and hasattr(fmt, "get_offset"):
            fmt.set_locs(ax.yaxis.get_majorticklocs())  # as the draw will, at these limits
            if fmt.get_offset():
                return False
        return True
    except Exception:  # noqa: BLE001 - an Axes this cannot read: matplotlib places the title
        return False


def threshold(ax, y: float, text: str, *, color: str = "0.35") -> None:
    """A dotted line at ``y`` across the Axes, named in the legend (a label written on the line
    would sit under the markers of the cases that start or end there)."""
    ax.axhline(y, color=color, lw=1.0, ls=":", zorder=1, label=text)


def footnote(ax, text: str) -> None:
    """A small grey line under the Axes' x label, flush right (how its curves were drawn)."""
    ax.annotate(text, xy=(1.0, 0.0), xycoords=("axes fraction", ax.xaxis.label), xytext=(0, -3),
                textcoords="offset points", ha="right", va="top", fontsize="xx-small", color="0.45")


class Ticket:
    """The number of the next figure nobody has taken, in memory shared with forked processes.

    A process reaching figure i takes it if the number is i (and moves it on to i + 1); if it
    is past i, another process took figure i.  It cannot be below i: a process reaches figure
    i only after each figure before it was taken, by itself or another.  So every figure is
    drawn by exactly one process, whichever gets there first.
    """

    def __init__(self):
        import multiprocessing as mp

        self._next = mp.get_context("fork").Value("q", 0)  # with a lock, inherited by forks

    @classmethod
    def shared(cls) -> "Ticket | None":
        """A new ticket, or None where this system cannot share one (no POSIX semaphores or
        shared memory, as in some containers): then the shares are the static ones."""
        try:
            return cls()
        except (OSError, ImportError):
            return None

    def take(self, i: int) -> bool:
        with self._next.get_lock():
            if self._next.value != i:
                return False
            self._next.value = i + 1
            return True


def share(k: int, n: int, ticket: Ticket | None = None) -> None:
    """Draw and save only the k-th of n shares of the figures from now on (see :data:`_share`);
    ``ticket``: the figures go to whichever process reaches them first."""
    global _share, _loads, _claimed, _ticket, _seen
    _share, _loads, _claimed, _ticket, _seen = (k, n), [0.0] * n, None, ticket, 0


def claim(weight: float = 1.0) -> bool:
    """Whether the next figure is this process's to draw; called before building a figure, so
    the others' figures are not built at all, and its :func:`save` keeps this answer.
    ``weight``: its drawing cost in path figures (a shape figure of three panels is about 2.5),
    for shares without a ticket."""
    global _claimed, _seen
    if _ticket is not None:
        _claimed, _seen = _ticket.take(_seen), _seen + 1
        return _claimed
    k = min(range(len(_loads)), key=lambda i: (_loads[i], i))
    _loads[k] += weight
    _claimed = k == _share[0]
    return _claimed


def save(fig, path: Path, dpi: int = 150) -> Path:
    """Write ``fig`` (tight bounding box), close it, return the path.

    A PNG is drawn once (:func:`_save_png`) and written at zlib level 1: the same pixels as the
    default level 6, 13 % larger files, a tenth of the drawing time saved.  Under :func:`share`
    a figure that is another process's is closed unsaved; a figure whose :func:`claim` was made
    before it was built keeps that answer, any other claims its share here (weight 1).
    """
    global _claimed
    mine = claim() if _claimed is None else _claimed
    _claimed = None
    if mine:
        _SharedMathText.active = True
        try:
            if Path(path).suffix.lower() == ".png":
                _save_png(fig, path, dpi)
            else:
                fig.savefig(path, dpi=dpi, bbox_inches="tight")
        finally:
            _SharedMathText.active = False
    pyplot().close(fig)
    return Path(path)


#: how far (inches) beyond the figure's left, bottom, right and top edges the one draw of
#: :func:`_save_png` reaches: a path figure's y label and footnote lie 0.1-0.2 in outside its
#: 6 x 4.2 in, the legends placed right of the Axes 1.5 in (Fig. 2.8) to 3.2 in (four cases'
#: path figures at font size 13)
REACH = (1.5, 1.5, 5.0, 1.5)


def _png() -> dict:
    """savefig's and imsave's options for a PNG (a new dict each time: Pillow's options are
    the caller's)."""
    return {"pil_kwargs": {"compress_level": 1}}


class _Discard:
    """A file that keeps nothing: savefig's raw image is read from the canvas instead (a copy of
    16 MB for a shape figure's canvas saved)."""

    def write(self, data) -> int:
        return len(data)

    def seek(self, *args) -> int:  # matplotlib takes an object with seek() for a file
        return 0


def _save_png(fig, path: Path, dpi: int) -> bool:
    """Write ``fig`` as the PNG ``bbox_inches="tight"`` writes, in one draw where it can; True
    if it could.

    savefig's tight box draws a figure twice: once to measure every artist, once more onto a
    canvas of the measured size, with a new renderer that lays out every text again.  Here the
    figure is drawn once onto a canvas :data:`REACH` larger than the figure on each side, the
    tight box (padded by ``savefig.pad_inches``) is measured on that draw's renderer, whose text
    layouts are cached, and the PNG is the canvas cut to the box: the same size and drawing as
    savefig's but for sub-pixel placement (the main case's 12 figures: 2.77 -> 2.34 s of CPU in
    one process).  A box that does not fit in the canvas (what lies more than REACH beyond the
    figure) is drawn once more, at its size, as savefig would (two draws, as before); another
    canvas than Agg's, or a pad given as ``"layout"``, is left to savefig whole.
    """
    import matplotlib
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.transforms import Bbox

    pad = matplotlib.rcParams["savefig.pad_inches"]
    if not isinstance(fig.canvas, FigureCanvasAgg) or not isinstance(pad, (int, float)):
        fig.savefig(path, dpi=dpi, bbox_inches="tight", **_png())
        return False
    fig.set_dpi(dpi)  # the tight box is measured at the dpi it is drawn at, as savefig does
    w, h = fig.get_size_inches()
    left, bottom, right, top = REACH
    canvas = Bbox.from_extents(-left, -bottom, w + right, h + top)
    fig.savefig(_Discard(), format="rgba", dpi=dpi, bbox_inches=canvas)
    renderer = fig.canvas.renderer  # the canvas keeps the renderer savefig drew with
    image = np.asarray(renderer.buffer_rgba())
    tight = fig.get_tightbbox(renderer).padded(pad)  # inches, what bbox_inches="tight" takes
    # the box in the canvas's pixels, as large as savefig makes it, rows from the top; Agg
    # places y from the image's bottom edge
    width, height = _canvas_pixels(tight.size, dpi)
    x0 = round((tight.x0 + left) * dpi)
    y0 = round(image.shape[0] - (tight.y0 + bottom) * dpi) - height
    x1, y1 = x0 + width, y0 + height
    if abs(image.shape[0] - canvas.height * dpi) > 1 or abs(image.shape[1] - canvas.width * dpi) > 1 \
            or min(x0, y0) < 2 or x1 > image.shape[1] - 2 or y1 > image.shape[0] - 2 or x1 <= x0 or y1 <= y0:
        fig.savefig(path, dpi=dpi, bbox_inches=tight, **_png())  # one draw more, at the box's size
        return False
    # contiguous: the Pillow of matplotlib 3.7's day maps a strided array's buffer and refuses it
    matplotlib.image.imsave(path, np.ascontiguousarray(image[y0:y1, x0:x1]), format="png", origin="upper",
                            dpi=dpi, **_png())
    return True


def _canvas_pixels(size, dpi: int) -> tuple[int, int]:
    """(width, height) in pixels of a canvas of ``size`` inches, as this matplotlib rounds them:
    down (3.7), or up from within 1e-8 of the next whole pixel (3.11: 4.2 in at 100 dpi is
    419.99999999999994 px, made 420); asked of an empty figure of that size (a millisecond)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    return FigureCanvasAgg(Figure(figsize=tuple(size), dpi=dpi)).get_width_height(physical=True)
