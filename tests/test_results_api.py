"""The notebook API against the real core: named options, the stop under the chosen E_p formula,
IndentResult (repr, frame, profiles on demand, figures into an Axes), the default shape figure."""

from __future__ import annotations

import dataclasses
import inspect
import json

import numpy as np
import pytest

from conftest import run_folders
from membrane_cli import api
from membrane_cli.core.results import IndentResult as CoreIndentResult
from membrane_cli.errors import SpecError
from membrane_cli.specs import CriticalInflationSpec, FailureMapSpec, IndentSpec, PenetrationEnergySpec, validate


@pytest.mark.parametrize("fn, model", [(api.indent, IndentSpec), (api.failure_map, FailureMapSpec),
                                       (api.critical_inflation, CriticalInflationSpec),
                                       (api.penetration_energy, PenetrationEnergySpec)])
def test_api_signatures_name_the_options_with_the_models_defaults(fn, model):
    """inspect.signature shows every physics option as a keyword with the spec model's default."""
    params = inspect.signature(fn).parameters
    keywords = {n: p.default for n, p in params.items() if p.kind is p.KEYWORD_ONLY and n != "on_state"}
    # keep_tables writes the failure map's path tables into its run folder: the API writes no files
    fields = set(model.model_fields) - model.OUTPUT - {"command", "keep_tables"}
    assert set(keywords) == fields
    command = model.model_fields["command"].default
    assert validate(model, {"command": command, **keywords}) == model()  # the shown defaults are the model's


def test_bad_keys_list_only_the_api_keys(fake_core):
    """A key that is not an option (a typo, or the CLI's out/figures/format) names the API's own keys only."""
    for bad in ("rh", "out", "figures", "format"):
        with pytest.raises(SpecError, match=f"unknown key '{bad}'") as info:
            api.indent(**{bad: 1})
        known = str(info.value).split("known keys: ")[1]
        assert "J0" in known and "energy_formula" in known
        assert not {"out", "figures", "format", "figure_size", "command"} & set(known.rstrip(")").split(", "))
    with pytest.raises(SpecError, match="unknown key 'out' in the spec"):
        api.indent({"out": "x"})
    assert fake_core.calls == []


@pytest.mark.parametrize("formula, d_stop", [("thesis", 0.777325), ("corrected", 0.0)])
def test_stop_on_energy_under_the_chosen_formula(formula, d_stop):
    """J0 15, rho 1, r0 1.7: --stop-on-energy stops at the printed formula's energy failure (0.777325, the
    issue's value) under --energy-formula thesis, at d = 0 under the corrected one."""
    (res,) = api.indent(rho=1, r0=1.7, stop_on_energy=True, energy_formula=formula, tol=1e-5)
    assert res.stop.reason == "energy_failure" and res.stop.d_bar == pytest.approx(d_stop, abs=2e-6)
    assert res.failure[formula] == {"mode": "energy", "d_bar": pytest.approx(d_stop, abs=2e-6)}


@pytest.fixture(scope="module")
def main_to_03():
    """The main case to d/(2 r0) = 0.3 with an exact profile at 0.15 (tol 1e-6)."""
    (res,) = api.indent(until=0.3, profiles_at=[0.15])
    return res


def test_result_repr_frame_and_failure(main_to_03):
    """A short repr naming the stop and the failures, a DataFrame of the rows, .failure per formula."""
    from membrane_cli.core.results import ALL_COLUMNS

    res = main_to_03
    text = repr(res)
    assert len(text) < 250 and "end_reached at d/(2 r0) = 0.3" in text and "energy at 0 (corrected E_p)" in text
    df = res.to_frame()
    assert list(df.columns) == list(ALL_COLUMNS) and len(df) == len(res.rows) and df["d_bar"].iloc[-1] == 0.3
    assert res.failure == {"corrected": {"mode": "energy", "d_bar": 0.0}, "thesis": {"mode": "none", "d_bar": None}}
    # the core's records print short too: their rows stay out of the repr
    assert "'F_bar'" not in repr(res.stop) and len(repr(res.stop)) < 120
    assert all("'F_bar'" not in repr(e) and len(repr(e)) < 150 for e in res.events)
    core = CoreIndentResult(**{f.name: getattr(res, f.name) for f in dataclasses.fields(CoreIndentResult)})
    assert len(repr(core)) < 250 and "stop end_reached at d_bar=0.3" in repr(core)


def test_profile_on_demand_matches_an_exact_one(main_to_03):
    """profile(d_bar) between two kept states (one solve) agrees with the exact --profiles-at state."""
    res = main_to_03
    exact = res.profiles[0.15]
    res_profiles, res.profiles = res.profiles, {}  # force the on-demand solve
    try:
        got = res.profile(0.15)
    finally:
        res.profiles = res_profiles
    assert got.attrs["d_bar"] == 0.15 and list(got.columns)[:3] == ["phi", "u", "h"]
    assert np.max(np.abs(got["u"].to_numpy() - np.asarray(exact["u"]))) < 1e-5
    stop = res.profile_at_stop()
    assert stop["h"].iloc[0] == pytest.approx(2 * 1.5 * (1 - 0.3), abs=1e-9)  # the tip at h_d
    with pytest.raises(ValueError, match="'d_bar' must be in \\[0, 0.3\\]"):
        res.profile(0.5)


def test_plot_into_a_given_axes(main_to_03):
    """plot and plot_shape draw into the Axes given and return it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2)
    assert main_to_03.plot("E_over_Ep", ax=a) is a and a.get_yscale() == "linear" and a.lines
    assert main_to_03.plot_shape(ax=b) is b and b.collections
    assert "E/E_p" in a.get_ylabel() and "corrected" in a.get_ylabel()
    plt.close(fig)


def test_default_shape_figure(invoke, tmp_path):
    """Without --profiles-at a run draws shapes_<case> and writes the profiles of its states (about 1/3 and
    2/3 of the stop's displacement, and the stop), each listed in the manifest."""
    r = invoke("indent", "--until", "0.12", "--tol", "1e-4", "--out", tmp_path)
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path)
    assert (run / "figures" / "shapes_J15_rho0.5_r1.5.png").is_file()
    shapes = json.loads((run / "manifest.json").read_text())["cases"][0]["shapes"]
    assert [s["tag"] for s in shapes] == ["", "", "end reached (stop)"] and shapes[-1]["d_bar"] == 0.12
    assert 0.02 < shapes[0]["d_bar"] < 0.06 and 0.06 < shapes[1]["d_bar"] < 0.1
    assert all((run / s["table"]).is_file() for s in shapes)
    assert not (run / "figures" / "fig4_13_volume_ratio.png").exists()  # volume-controlled: 4.11, 4.12 only


def test_api_frames_concatenate_and_keep_float_columns():
    """Two results of a command concatenate (pandas compares their attrs: a DataFrame there
    raised 'truth value ... ambiguous'), and a column without values is float NaN, not object."""
    import pandas as pd

    from membrane_cli import api

    a, b = api.critical_inflation(J0=[2, 3]), api.critical_inflation(J0=[4, 5])
    both = pd.concat([a, b])
    assert len(both) == 4 and both.attrs["formula"] == "corrected"
    assert pd.DataFrame(a.attrs["pressure_table"]).shape[0] > 0
    m1 = api.failure_map(J0=5, rho=0.5, r0=[2.5], workers=1)  # r0 > sqrt(J0): fails at inflation, no solve
    m2 = api.failure_map(J0=5, rho=0.1, r0=[2.5], workers=1)
    assert len(pd.concat([m1, m2])) == 2
    assert m1["d_wrinkle_bar"].dtype == float and m1["d_energy_thesis_bar"].dtype == float


def test_plot_rejects_an_axes_or_a_column_it_does_not_have(fake_core):
    import matplotlib
    import matplotlib.pyplot as plt

    from membrane_cli import api

    (res,) = api.indent(J0=15, rho=0.5)
    fig, ax = plt.subplots()
    with pytest.raises(TypeError, match="ax=ax"):
        res.plot(ax)
    with pytest.raises(ValueError, match="no column 'nonsense'"):
        res.plot("nonsense")
    with pytest.raises(TypeError, match="ax="):
        res.plot_shape(ax)
    with pytest.raises(ValueError, match="color_by"):
        res.plot_shape(color_by="xx")
    plt.close(fig)
    backend = matplotlib.get_backend()
    plt.switch_backend("svg")  # a session on another backend than the run's figures' Agg
    try:
        fig, ax = plt.subplots()
        res.plot("F_bar", ax=ax)
        res.plot_shape(ax=ax)
        assert matplotlib.get_backend() == "svg"  # the session's backend stays
        plt.close(fig)
    finally:
        plt.switch_backend(backend)
