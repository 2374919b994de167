"""--wrinkling relax|stop: CLI and API wiring to the core, validation, and the failure map's
d_wrinkle_bar column (fake core and fake cases: no solves)."""

from __future__ import annotations

import pytest

from membrane_cli import api
from membrane_cli.commands import failure_cases as fc
from membrane_cli.commands import failure_map as fm
from membrane_cli.core.results import Event, IndentResult, Stop
from membrane_cli.specs import FailureMapSpec


def test_indent_passes_wrinkling_to_the_core(fake_core, invoke, tmp_path):
    """membrane indent: relax by default, --wrinkling stop reaches the core as given."""
    r = invoke("indent", "--until", "0.2", "--out", tmp_path / "a", "--no-figures", "--quiet")
    assert r.exit_code == 0, r.stderr
    r = invoke("indent", "--until", "0.2", "--wrinkling", "stop", "--out", tmp_path / "b",
               "--no-figures", "--quiet")
    assert r.exit_code == 0, r.stderr
    assert fake_core.wrinkling == ["relax", "stop"]


def test_bad_wrinkling_value_exits_2_naming_the_option(fake_core, invoke, tmp_path):
    """An unknown --wrinkling value, or --wrinkling with the shooting baseline (which does not
    detect wrinkling), is bad input (exit 2) and the core is never called."""
    r = invoke("indent", "--wrinkling", "ignore", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 2 and "wrinkling" in r.stderr and "Traceback" not in r.stderr
    r = invoke("indent", "--wrinkling", "stop", "--method", "shooting", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 2 and "wrinkling" in r.stderr and "Traceback" not in r.stderr
    assert fake_core.calls == []
    with pytest.raises(ValueError, match="wrinkling"):
        api.indent(wrinkling="maybe")


def test_failure_map_row_records_the_wrinkling_onset():
    """A case that wrinkled has its onset in d_wrinkle_bar; one that did not has it empty."""
    events = [Event("wrinkling", 0.25, None, False), Event("local_failure", 0.7, None, True)]
    res = IndentResult(params={}, rows=[], events=events, stop=Stop("local_failure", 0.7), profiles={},
                       E_p=None, E_p_thesis=None, p0=1.0)
    row = fc.case_row(5.0, 0.2, 1.05, res, "corrected", 0.1)
    assert row["d_wrinkle_bar"] == 0.25 and row["mode"] == "local" and row["d_fail_bar"] == 0.7
    assert "d_wrinkle_bar" in fc.COLUMNS and "d_wrinkle_bar" in fc.NUMERIC
    res2 = IndentResult(params={}, rows=[], events=events[1:], stop=Stop("local_failure", 0.7),
                        profiles={}, E_p=None, E_p_thesis=None, p0=1.0)
    assert fc.case_row(5.0, 0.2, 1.05, res2, "corrected", 0.1)["d_wrinkle_bar"] is None


def test_failure_map_spec_takes_wrinkling():
    """failure-map's spec has wrinkling (default relax) and rejects other values."""
    assert FailureMapSpec().wrinkling == "relax"
    assert FailureMapSpec(wrinkling="stop").wrinkling == "stop"
    with pytest.raises(ValueError):
        FailureMapSpec(wrinkling="later")


@pytest.mark.parametrize("method", ["path", "curve"])
def test_failure_map_passes_wrinkling_to_each_case(monkeypatch, invoke, tmp_path, method):
    """membrane failure-map --wrinkling stop: every case (path) or (J0, rho) unit (curve, the
    default) is solved with wrinkling='stop'."""
    seen = []
    res = IndentResult(params={}, rows=[], events=[], stop=Stop("bottomed_out", 1.0), profiles={},
                       E_p=None, E_p_thesis=None, p0=1.0)

    def case(J0, rho, r0, **kw):
        seen.append(kw["wrinkling"])
        return {"row": fc.case_row(J0, rho, r0, res, kw["energy_formula"], 0.0), "rows": None}

    def group(J0, rho, r0s, **kw):
        seen.extend([kw["wrinkling"]] * len(r0s))
        return {"group_rows": [fc.case_row(J0, rho, r0, res, kw["energy_formula"], 0.0) for r0 in r0s],
                "changes": [], "stats": {}}

    monkeypatch.setattr(fm, "CASE_FUNCTION", case)
    monkeypatch.setattr(fm, "GROUP_FUNCTION", group)
    given = () if method == "curve" else ("--method", "path")
    r = invoke("failure-map", "--J0", "5", "--rho", "0.2", "--r0", "1.05,1.1", "--wrinkling", "stop", *given,
               "--workers", "1", "--no-figures", "--quiet", "--out", tmp_path)
    assert r.exit_code == 0, r.stderr
    assert seen == ["stop", "stop"]


def test_shape_figure_shades_the_wrinkled_zone():
    """The shape panel draws a grey band under the profile's wrinkled zone (region 5), and none
    for a taut profile."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from membrane_cli.figures.shapes import draw_shape

    phi = np.linspace(0, np.pi, 61)
    r0 = 1.05
    region = np.repeat([1, 2, 5, 2, 3], [5, 10, 8, 30, 8])
    prof = {"phi": phi, "u": r0 * np.sin(phi), "h": r0 * (1 + np.cos(phi)), "lam": np.full(61, r0),
            "mu": np.full(61, r0), "J": np.full(61, r0**2), "T1": np.ones(61), "T2": np.ones(61),
            "p_c": np.zeros(61), "region": region}
    for reg, n_bands in ((region, 1), (np.where(region == 5, 2, region), 0)):
        fig, ax = plt.subplots()
        draw_shape(ax, dict(prof, region=reg), rho=0.2, r0=r0, J0=5.0, zoom=False)
        labels = [ln.get_label() for ln in ax.get_lines()]
        assert labels.count("wrinkled (hoop tension 0)") == n_bands
        plt.close(fig)
