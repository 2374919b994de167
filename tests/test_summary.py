"""The governing failure said in words and tabulated: sentences, summary rows, number formatting."""

from __future__ import annotations

import pytest

from membrane_cli.summary import (
    SUMMARY_COLUMNS,
    clean_d_bar,
    failure_sentence,
    map_failure,
    map_summary_rows,
    num,
    summary_row,
)

MAIN_FAILURE = {"corrected": {"mode": "energy", "d_bar": 0.0}, "thesis": {"mode": "local", "d_bar": 0.6640311769}}
MAIN_STOP = {"reason": "local_failure", "d_bar": 0.6640311769}


def test_sentence_names_both_formulas_chosen_first():
    """The main case: energy failure at 0 (the sphere already stores 6.6 E_p) corrected, local printed."""
    s = failure_sentence(MAIN_FAILURE, MAIN_STOP, E0_over_Ep={"corrected": 6.63138, "thesis": 0.41})
    assert s == ("corrected E_p: energy failure at d/(2 r0) = 0 (the inflated membrane already stores 6.63138 E_p); "
                 "printed E_p: local failure at d/(2 r0) = 0.664031")
    t = failure_sentence(MAIN_FAILURE, MAIN_STOP, energy_formula="thesis")
    assert t.startswith("printed E_p: local failure at d/(2 r0) = 0.664031; corrected E_p: energy failure")


def test_sentence_without_failure_and_after_a_solver_failure():
    """mode none says where the run ended; unknown says the solver failed first."""
    stop = {"reason": "bottomed_out", "d_bar": 1.0000000000000004}
    none = {"corrected": {"mode": "none", "d_bar": None}, "thesis": {"mode": "none", "d_bar": None}}
    assert "no failure before the run ended (bottomed_out at d/(2 r0) = 1)" in failure_sentence(none, stop)
    unknown = {f: {"mode": "unknown", "d_bar": None} for f in ("corrected", "thesis")}
    assert "not known, the solver failed first" in failure_sentence(unknown, {"reason": "solver_failure", "d_bar": 0.2})
    assert "no failure criterion for the neo-hookean" in failure_sentence(none, stop, material="neo-hookean")


def test_numbers_are_formatted_alike_and_clipped():
    """Six significant digits everywhere; rounding noise outside [0, 1] is clipped, physics is not."""
    assert num(0.66403117694) == "0.664031" and num(9.42510009) == "9.4251" and num(None) == "-"
    assert num(float("nan")) == "-" and num(-0.0) == "0"
    assert clean_d_bar(1.000000000000002) == 1.0 and clean_d_bar(-1e-17) == 0.0
    assert clean_d_bar(0.5) == 0.5 and clean_d_bar(1.01) == 1.01 and clean_d_bar(None) is None


def test_summary_row_of_a_case_record():
    """One row per case with the stop and the failure per formula, d_bars clipped."""
    case = {"id": "J15_rho0.5_r1.5", "J0": 15.0, "rho": 0.5, "r0": 1.5, "pressure": "volume", "material": "varga",
            "stop": {"reason": "bottomed_out", "d_bar": 1.0000000000000002}, "failure": MAIN_FAILURE}
    row = summary_row(case)
    assert tuple(row) == SUMMARY_COLUMNS
    assert row["stop_d_bar"] == 1.0 and row["mode_corrected"] == "energy" and row["d_fail_corrected_bar"] == 0.0
    assert row["mode_thesis"] == "local" and row["d_fail_thesis_bar"] == pytest.approx(0.664031, abs=1e-6)


def test_failure_map_rows_get_the_cores_rule():
    """A map row's located failures give the same governing failure as the core's rule (local wins ties)."""
    row = {"J0": "5", "rho": "0.5", "r0": "1.1", "d_local_bar": "0.97", "d_energy_bar": "0.3",
           "d_energy_thesis_bar": "", "stop_reason": "local_failure", "stop_d_bar": "0.97"}
    assert map_failure(row) == {"corrected": {"mode": "energy", "d_bar": 0.3}, "thesis": {"mode": "local", "d_bar": 0.97}}
    tie = {**row, "d_energy_bar": "0.97"}
    assert map_failure(tie)["corrected"]["mode"] == "local"
    (s,) = map_summary_rows([row])
    assert s["case"] == "J5_rho0.5_r1.1" and s["pressure"] == "volume" and s["mode_thesis"] == "local"


def test_text_table_aligns_columns_under_their_names():
    """text_table: the title, the names, a rule as wide as each column, numbers right-aligned."""
    from membrane_cli.summary import text_table

    out = text_table("t", ("case", "d"), [("a", "0.5"), ("longer", "12.25")], right=("d",)).split("\n")
    assert out[0] == "t"
    assert out[1] == "case        d"
    assert out[2] == "------  -----"
    assert out[3] == "a         0.5" and out[4] == "longer  12.25"
