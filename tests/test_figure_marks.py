"""What the figures mark (figures/style.MARKS, paths, shapes, failure_map): every stop and event
kind has a marker and words, the stops without failure are marked where a path ends, a failure
already at inflation is told apart from a crossing, overlaid cases part by line style too."""

from __future__ import annotations

import numpy as np
import pytest

from membrane_cli.core import results as R
from membrane_cli.figures import failure_map, paths, shapes, style


def test_every_stop_and_event_kind_has_a_marker_and_words():
    kinds = set(R.STOP_REASONS) | {R.UNWRINKLING}
    assert kinds <= set(style.MARKS), kinds - set(style.MARKS)
    assert kinds <= set(failure_map.STOP_WORDS)  # no raw identifier in a failure map's legend
    assert not any("_" in failure_map.STOP_WORDS[k] for k in kinds)
    assert (set(kinds) - {R.END_REACHED}) <= set(paths.EVENTS)


def _frame(d, events, **cols):
    n = len(d)
    out = {"d_bar": np.asarray(d, float), "event": np.asarray(events, dtype=object)}
    for k, v in cols.items():
        out[k] = np.asarray(v, float)
    assert all(len(v) == n for v in out.values())
    return out


def test_a_failure_at_inflation_is_not_a_crossing():
    df = _frame([0.0, 0.1, 0.2], ["energy_failure:corrected;local_failure", "", "limit_point"])
    assert paths._event_list(df, "corrected") == [(0, "energy_at_inflation"), (0, "local_at_inflation"),
                                                  (2, "limit_point")]
    df = _frame([0.0, 0.1, 0.2], ["", "energy_failure:corrected", "local_failure"])
    assert paths._event_list(df, "corrected") == [(1, "energy_failure"), (2, "local_failure")]
    assert paths._event_list(df, "thesis") == [(2, "local_failure")]  # the other formula's crossing


def test_merged_words():
    assert paths.merged_words(("local_failure", "shank_contact")) == "local failure + contact reaches the shank"
    assert paths.merged_words(("local_at_inflation", "energy_at_inflation")) == \
        "local + energy failure already at inflation"


@pytest.fixture
def ax():
    plt = style.pyplot()
    fig, ax = plt.subplots()
    yield ax
    plt.close(fig)


def _markers(ax):
    return [(ln.get_marker(), tuple(ln.get_xdata()), ln.get_markerfacecolor()) for ln in ax.lines
            if ln.get_linestyle() in ("None", "none", "") and len(ln.get_xdata())]


def test_a_stop_without_failure_is_marked_where_the_path_ends(ax):
    df = _frame([0.0, 0.1, 0.3], ["energy_failure:corrected", "wrinkling", "wrinkled_contact"],
                F_bar=[0.0, 0.5, 1.0], lambda_0_bar=[1.0, 1.1, 1.3])
    curve = paths.CaseCurve("", df, J0=15.0, rho=0.5, r0=1.5, stop_reason="wrinkled_contact")
    assert paths.draw_quantity(ax, [curve], "F_bar", smooth_curves=False)
    marks = _markers(ax)
    assert (style.MARKS["wrinkled_contact"][0], (0.3,)) in [(m, x) for m, x, _ in marks]
    at0 = [f for m, x, f in marks if x == (0.0,)]
    assert at0 == ["none"]  # hollow: E > E_p before any indentation, not a crossing
    labels = ax.get_legend_handles_labels()[1]
    assert "wrinkled zone meets the contact" in labels
    assert "energy failure: E > Eₚ already at inflation" in labels


def test_a_stop_the_table_does_not_name_is_marked_at_the_last_row(ax):
    df = _frame([0.0, 0.1, 0.2], ["", "", ""], F_bar=[0.0, 0.5, 0.7], lambda_0_bar=[1.0, 1.1, 1.2])
    curve = paths.CaseCurve("", df, J0=15.0, rho=0.5, r0=1.5, stop_reason="solver_failure")
    paths.draw_quantity(ax, [curve], "F_bar", smooth_curves=False)
    assert (style.MARKS["solver_failure"][0], (0.2,)) in [(m, x) for m, x, _ in _markers(ax)]


def test_overlaid_cases_part_by_line_style(ax):
    curves = [paths.CaseCurve(f"J₀ = {J0}", _frame([0.0, 0.1, 0.2], ["", "", ""], F_bar=[0, 1, 2],
                                                    lambda_0_bar=[1.0, 1.1, 1.2]), J0=J0, rho=0.5, r0=1.5)
              for J0 in (2.0, 5.0, 15.0)]
    curves[0].frame = _frame([0.0], ["local_failure"], F_bar=[0.0], lambda_0_bar=[1.0])
    paths.draw_quantity(ax, curves, "F_bar", smooth_curves=False)
    drawn = [ln for ln in ax.lines if ln.get_label() and not ln.get_label().startswith("_")
             and ln.get_label().startswith("J₀")]
    assert len({ln.get_linestyle() for ln in drawn}) == 3
    assert drawn[0].get_label() == "J₀ = 2.0 (fails at inflation)"  # one state at d = 0: no line


def test_no_failure_site_on_a_sphere_failed_at_inflation():
    prof = {"phi": np.linspace(0, np.pi, 5)}
    assert shapes.site_of("local_failure", prof, {"d_bar": 0.0, "phi_J_max_bar": 0.0}) is None
    site = shapes.site_of("local_failure", prof, {"d_bar": 0.6, "phi_J_max_bar": 0.0})
    assert site is not None and site[0] == 0.0


def _png(fig):
    import io

    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    buf.seek(0)
    return np.asarray(Image.open(buf))


@pytest.mark.parametrize("ys", [[0.0, 1.0, 0.5], [1e5, 1e5 + 1e-3, 1e5 + 2e-3]])
def test_a_title_is_pinned_only_where_matplotlib_would_leave_it(ys):
    """Pinned where nothing lies above the Axes, and then the same pixels as matplotlib's own
    placement; left to matplotlib where a y offset text (1e5 + small values) sits under it."""
    plt = style.pyplot()
    text = "J₀ = 15, ρ/R = 0.5, r₀/R = 1.5, volume-controlled (V = V₀), a long title over the offset"
    figs = []
    for pin in (False, True):
        fig, ax = plt.subplots()
        ax.plot([0.0, 0.5, 1.0], ys)
        if pin:
            style.set_title(ax, text, fontsize="medium")
        else:
            ax.set_title(text, fontsize="medium")
        figs.append(fig)
    fig, ax = plt.subplots()
    ax.plot([0.0, 0.5, 1.0], ys)
    ax.set_title(text, fontsize="medium", y=1.0)  # pinned whatever lies under it
    figs.append(fig)
    offset = ys[0] > 1.0
    assert figs[1].axes[0]._autotitlepos is offset  # pinned (False) unless an offset text is there
    np.testing.assert_array_equal(_png(figs[0]), _png(figs[1]))
    # and the guard matters: pinned over the offset text, the title would sit elsewhere
    assert np.array_equal(_png(figs[0]), _png(figs[2])) is not offset
    for f in figs:
        plt.close(f)


def test_a_twin_or_an_inset_leaves_the_title_to_matplotlib():
    plt = style.pyplot()
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    ax.twinx()
    assert not style._title_stays(ax)
    fig2, ax2 = plt.subplots()
    ax2.inset_axes([0.6, 0.6, 0.3, 0.3])
    assert not style._title_stays(ax2)
    plt.close(fig)
    plt.close(fig2)


def test_the_shape_figures_of_a_run_share_one_colour_scale(fake_core, invoke, tmp_path, monkeypatch):
    """A colour is one J/J0 in every shape figure of a run: the range over all its cases."""
    import json

    from conftest import run_folders
    from membrane_cli.figures import indent as indent_figs
    from membrane_cli.specs import IndentSpec

    r = invoke("indent", "--J0", "5,15", "--profiles-at", "0.1", "--no-figures", "--out", tmp_path / "runs")
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path / "runs")
    spec = IndentSpec.model_validate(json.loads((run / "spec.json").read_text()))
    ids = [c["id"] for c in json.loads((run / "manifest.json").read_text())["cases"]]
    seen = []
    monkeypatch.setattr(shapes, "shape_figure", lambda path, panels, **kw: seen.append((panels, kw)) or path)
    records = indent_figs._manifest_cases(run)
    indent_figs._shape_figures(run, spec, indent_figs._curves(run, spec, ids, records), records)
    assert len(seen) == 2
    own = [shapes.color_range(panels, kw["J0"]) for panels, kw in seen]
    assert own[0] != own[1]  # J/J0 of the two cases differ
    shared = (min(o[0] for o in own), max(o[1] for o in own))
    assert all(kw["vrange"] == shared for _, kw in seen)
