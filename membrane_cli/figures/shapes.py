"""The deformed membrane: meridians at a few displacements and at the stop, to scale.

:func:`draw_shape` draws one profile into a given Axes (the CLI's panels and
:meth:`membrane_cli.results.IndentResult.plot_shape` share it): the meridian mirrored about the
axis and coloured by the areal dilation J/J0 (or the meridional tension), the indenter (a
cylinder of radius rho with its hemispherical cap, tip at the profile's pole height), the support
plane, the inflated sphere dotted for reference, and the failure site marked when the state is a
local failure.  :func:`shape_figure` puts several profiles of one case side by side on one common
axis scale, so the panels compare at a glance, with one colour bar.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from membrane_cli.figures.style import footnote, panel_size, parameters, pyplot, save, set_title

#: the text at each kind of site
SITE_TEXT = {"local_failure": r"local failure, $J = J_0$", "wrinkling": "wrinkling onset (a tension reaches 0)"}


def site_of(stop_reason: str, prof: Mapping[str, Any], row: Mapping[str, Any] | None) -> tuple[float, str] | None:
    """Where the stop happens on the membrane: max J for local failure (the row's phi_J_max_bar),
    the least principal tension in the free membrane for wrinkling (the core's ``min_tension``);
    None for other stops, and for a local failure at the inflated sphere (d = 0: J = (r0/R)^2
    exceeds J0 all over, so no point is the site)."""
    import math

    import numpy as np

    if stop_reason == "local_failure" and row is not None and row.get("d_bar") != 0.0:
        v = row.get("phi_J_max_bar")
        if v is not None and not (isinstance(v, float) and math.isnan(v)):
            return float(v), SITE_TEXT[stop_reason]
    if stop_reason == "wrinkling" and "T2" in prof:
        region = np.asarray(prof["region"])
        free = region == 2
        if free.any():
            T = np.minimum(np.asarray(prof["T1"], float), np.asarray(prof["T2"], float))
            T = np.where(free, T, np.inf)
            return float(np.asarray(prof["phi"], float)[int(np.argmin(T))] / np.pi), SITE_TEXT[stop_reason]
    return None

#: what the membrane can be coloured by: column, label (J is divided by J0 when there is one)
COLOR_BY = {"J": (r"areal dilation $J/J_0$", r"areal dilation $J$"),
            "T1": (r"meridional tension $T_1/G$", r"meridional tension $T_1/G$")}
REGION_NAMES = {1: "cap", 4: "shank", 2: "free", 3: "support"}


@dataclass
class Panel:
    """One profile of a shape figure: its displacement, arrays, and what it is."""

    d_bar: float
    profile: Mapping[str, Any]
    tag: str = ""  # e.g. "local failure (stop)"
    site: tuple[float, str] | None = None  # (phi/pi, what happens there), marked with a star


def _arrays(prof: Mapping[str, Any]):
    import numpy as np

    order = np.argsort(np.asarray(prof["phi"], float), kind="stable")
    return {k: np.asarray(prof[k])[order] for k in prof}


def color_values(prof: Mapping[str, Any], color_by: str, J0: float | None):
    import numpy as np

    v = np.asarray(prof[color_by], float)
    return v / J0 if color_by == "J" and J0 else v


def limits(panels: Sequence[Panel], rho: float, r0: float) -> tuple[float, float, float]:
    """(half width, bottom, top) that hold every panel's membrane and indenter, one scale for all."""
    import numpy as np

    u_max = max(float(np.nanmax(np.asarray(p.profile["u"], float))) for p in panels)
    h_max = max(float(np.nanmax(np.asarray(p.profile["h"], float))) for p in panels)
    top = max(h_max, 2.0 * r0) + max(0.35 * r0, 1.5 * rho)  # the indenter's shank shows above
    width = max(1.1 * u_max, 1.8 * rho, 1.15 * r0)
    return width, -0.07 * top, top


def draw_shape(ax, prof: Mapping[str, Any], *, rho: float, r0: float, J0: float | None = None,
               color_by: str = "J", d_bar: float | None = None, site: tuple[float, str] | None = None,
               lims: tuple[float, float, float] | None = None, norm=None, cmap: str = "viridis",
               tag: str = "", labels: bool = True, zoom: bool | None = None):
    """Draw one profile into ``ax``; returns the coloured LineCollection (for a colour bar).

    ``site``: (phi/pi, text) of the failure or wrinkling site, starred.  ``zoom``: an inset
    magnifying the contact with the indenter (default: when the indenter is small, rho < 0.15 r0,
    and the contact would be a few pixels wide).
    """
    import numpy as np
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    p = _arrays(prof)
    u, h = p["u"].astype(float), p["h"].astype(float)
    c = color_values(p, color_by, J0)
    width, bottom, top = lims or limits([Panel(d_bar or 0.0, prof)], rho, r0)
    h_d = float(h[0])  # phi = 0 is the pole under the indenter's tip
    # inflated sphere, resting on the support, for reference
    t = np.linspace(0.0, 2 * np.pi, 241)
    ax.plot(r0 * np.cos(t), r0 + r0 * np.sin(t), ls=":", color="0.55", lw=0.8, zorder=1)
    # indenter: the cap (radius rho, centre h_d + rho) and the shank up to the top of the panel
    a = np.linspace(np.pi, 2 * np.pi, 91)
    cx, cy = rho * np.cos(a), h_d + rho + rho * np.sin(a)
    ax.fill(np.concatenate([cx, [rho, -rho]]), np.concatenate([cy, [top, top]]), color="0.82", zorder=2, lw=0)
    ax.plot(cx, cy, color="0.25", lw=1.0, zorder=2)
    ax.plot([-rho, -rho], [h_d + rho, top], color="0.25", lw=1.0, zorder=2)
    ax.plot([rho, rho], [h_d + rho, top], color="0.25", lw=1.0, zorder=2)
    # support
    ax.fill_between([-width, width], [0.0, 0.0], [bottom, bottom], color="0.82", hatch="///",
                    edgecolor="0.55", lw=0, zorder=2)
    ax.axhline(0.0, color="0.25", lw=1.0, zorder=2)
    # the membrane, both halves, coloured
    norm = norm or Normalize(float(np.nanmin(c)), float(np.nanmax(c)))
    lc = None
    for sign in (1.0, -1.0):
        pts = np.column_stack([sign * u, h]).reshape(-1, 1, 2)
        seg = np.concatenate([pts[:-1], pts[1:]], axis=1)
        lc = LineCollection(seg, cmap=cmap, norm=norm, linewidths=2.4, zorder=4, capstyle="round")
        lc.set_array(0.5 * (c[:-1] + c[1:]))
        ax.add_collection(lc)
    _shade_wrinkled(ax, p)
    if site is not None:
        _star(ax, p, site)
    ax.set_xlim(-width, width)
    ax.set_ylim(bottom, top)
    ax.set_aspect("equal")
    ax.grid(False)
    if labels:
        ax.set_xlabel(r"radius $u/R$")
        ax.set_ylabel(r"height $h/R$")
    if d_bar is not None:
        set_title(ax, rf"$d/(2r_0) = {d_bar:.6g}$" + (f"\n{tag}" if tag else ""), fontsize="small")
    ax.set_xlim(-width, width)
    if zoom is None:
        zoom = rho < 0.15 * r0
    if zoom:
        _zoom(ax, prof, rho=rho, r0=r0, J0=J0, color_by=color_by, site=site, norm=norm, cmap=cmap, h_d=h_d)
    return lc


def _shade_wrinkled(ax, p) -> None:
    """A grey band under the hoop-wrinkled zone of the meridian (profile region 5: T2 = 0, the
    mean surface of fine meridional wrinkles, tension-field theory)."""
    import numpy as np

    if "region" not in p:
        return
    zone = np.asarray(p["region"]) == 5
    if not zone.any():
        return
    u, h = np.asarray(p["u"], float), np.asarray(p["h"], float)
    for sign in (1.0, -1.0):
        ax.plot(sign * u[zone], h[zone], color="0.35", lw=7.0, alpha=0.35, solid_capstyle="butt",
                zorder=3, label="wrinkled (hoop tension 0)" if sign > 0 else None)


def _star(ax, p, site, ms: float = 11) -> None:
    import numpy as np

    phi_bar, text = site
    phi = np.asarray(p["phi"], float)
    u, h = np.asarray(p["u"], float), np.asarray(p["h"], float)
    uf, hf = float(np.interp(phi_bar * np.pi, phi, u)), float(np.interp(phi_bar * np.pi, phi, h))
    xs, ys = ([uf, -uf], [hf, hf]) if uf > 1e-9 else ([0.0], [hf])
    ax.plot(xs, ys, "*", ms=ms, mfc="red", mec="k", mew=0.6, zorder=6, clip_on=False, ls="none")
    if text:  # off the pole: written towards the inside, from the left star, so it stays in the panel
        left = uf > 1e-9
        ax.annotate(text, xy=(-uf if left else 0.0, hf), xytext=(7 if not left else 9, -12),
                    textcoords="offset points", fontsize="x-small", color="darkred", zorder=7,
                    ha="left")


def _zoom(ax, prof, *, rho, r0, J0, color_by, site, norm, cmap, h_d) -> None:
    """An inset in the empty inside of the membrane, magnifying the tip: +-4 rho about it."""
    half = 4.0 * rho
    inset = ax.inset_axes([0.27, 0.1, 0.46, 0.46])
    draw_shape(inset, prof, rho=rho, r0=r0, J0=J0, color_by=color_by, site=None, norm=norm, cmap=cmap,
               lims=(half, h_d - 1.5 * half, h_d + 1.5 * half), labels=False, zoom=False)
    if site is not None:
        _star(inset, _arrays(prof), (site[0], ""), ms=9)
    inset.set_xlim(-half, half)
    inset.set_ylim(h_d - 0.8 * half, h_d + 1.2 * half)
    inset.set_xticks([])
    inset.set_yticks([])
    width = ax.get_xlim()[1]
    inset.set_title(f"the tip, {0.46 * width / half:.1f}x", fontsize="xx-small", pad=2)
    ax.indicate_inset_zoom(inset, edgecolor="0.4")


def color_range(panels: Sequence[Panel], J0: float | None, color_by: str = "J") -> tuple[float, float]:
    """(least, largest) of the colour quantity over the panels."""
    import numpy as np

    values = np.concatenate([color_values(_arrays(p.profile), color_by, J0) for p in panels])
    return float(np.nanmin(values)), float(np.nanmax(values))


def shape_figure(path: Path, panels: Sequence[Panel], *, rho: float, r0: float, J0: float | None,
                 pressure: str = "volume", material: str = "varga", color_by: str = "J",
                 vrange: tuple[float, float] | None = None) -> Path:
    """The panels of one case side by side (up to 4 a row), one axis scale, one colour bar
    over ``vrange`` (default: the panels' own range; a run of several cases passes the range
    over all of them, so that a colour is one J/J0 in every figure of the run)."""
    import numpy as np
    from matplotlib.colors import Normalize

    plt = pyplot()
    n = len(panels)
    ncol = min(n, 4)
    nrow = -(-n // ncol)
    w, h = panel_size(ncol, nrow, aspect=0.85)
    # no constrained layout: it draws the figure several times over to place the panels; the
    # colour bar takes its room from the panels and the tight bounding box trims the margins
    fig, axes = plt.subplots(nrow, ncol, figsize=(w + 0.9, h * 1.05), squeeze=False, sharex=True, sharey=True,
                             gridspec_kw=dict(wspace=0.08, hspace=0.25))
    lims = limits(panels, rho, r0)
    norm = Normalize(*(vrange or color_range(panels, J0, color_by)))
    lc = None
    for i, (ax, p) in enumerate(zip(axes.flat, panels)):
        lc = draw_shape(ax, p.profile, rho=rho, r0=r0, J0=J0, color_by=color_by, d_bar=p.d_bar,
                        site=p.site, lims=lims, norm=norm, tag=p.tag, labels=False)
        if i % ncol == 0:
            ax.set_ylabel(r"height $h/R$")
        if i // ncol == nrow - 1:
            ax.set_xlabel(r"radius $u/R$")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    label = COLOR_BY[color_by][0 if J0 else 1]
    fig.colorbar(lc, ax=axes.ravel().tolist(), label=label, shrink=0.85, pad=0.02, fraction=0.04)
    # just above the top row's panel titles (one or two lines of small type, 6 pt pad): at the
    # default y = 0.98 it ran into a two-line title on a one-panel figure
    lines = max(1 + bool(p.tag) for p in panels[:ncol])
    small = plt.rcParams["font.size"] * 0.833
    above = (lines * 1.05 * small + 9.0) / 72.0 / fig.get_figheight()
    top = []
    for ax in axes[0][:n]:
        ax.apply_aspect()  # to scale: the box shrinks to the data's aspect, below subplotpars.top
        top.append(ax.get_position().y1)
    fig.suptitle(parameters(J0=J0, rho=rho, r0=r0, pressure=pressure, material=material), fontsize="medium",
                 y=max(top) + above, va="bottom")
    note = "to scale; dotted: the inflated sphere; grey: indenter and support"
    if any(np.any(np.asarray(p.profile.get("region", ())) == 5) for p in panels):
        note += "; grey band: wrinkled (hoop tension 0)"
    footnote(axes.flat[min(n, ncol) - 1], note)
    return save(fig, path)
