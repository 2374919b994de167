"""`membrane collect`: one table of every case's summary row from indent and failure-map run folders."""

from __future__ import annotations

import csv
import io
import json

import pytest

from membrane_cli.commands.collect import COLUMNS, collect, to_csv
from membrane_cli.errors import SpecError
from membrane_cli.summary import SUMMARY_COLUMNS

MAP_HEADER = ("J0,rho,r0,d_local_bar,d_energy_bar,d_energy_thesis_bar,d_fail_bar,mode,stop_reason,stop_d_bar,"
              "n_solves,time_s,stop_message\n")


def _folder(tmp_path, name, command, status="COMPLETED", cases=()):
    run = tmp_path / name
    (run / "tables").mkdir(parents=True)
    (run / "manifest.json").write_text(json.dumps({"command": command, "status": status, "cases": list(cases)}))
    return run


def _indent_run(tmp_path, name="indent-a"):
    run = _folder(tmp_path, name, "indent")
    rows = [{"case": "J15_rho0.5_r1.5", "J0": 15, "rho": 0.5, "r0": 1.5, "pressure": "volume", "material": "varga",
             "stop_reason": "local_failure", "stop_d_bar": 0.664031, "mode_corrected": "energy",
             "d_fail_corrected_bar": 0.0, "mode_thesis": "local", "d_fail_thesis_bar": 0.664031}]
    with open(run / "tables" / "summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=SUMMARY_COLUMNS)
        w.writeheader()
        w.writerows(rows)
    return run


def test_indent_and_map_folders_in_one_table(tmp_path):
    """Rows in the order of the folders given, each with run_dir, command and status in front."""
    a = _indent_run(tmp_path)
    m = _folder(tmp_path, "map", "failure-map")
    (m / "tables" / "failure_map.csv").write_text(
        MAP_HEADER + "5,0.5,1.1,0.97,0.3,,0.3,energy,local_failure,0.97,12,1.5,\n"
        "5,0.5,1.2,0.9,0.2,0.8,0.2,energy,local_fail")  # a line torn by a crash
    rows = collect([a, m])
    assert [r["command"] for r in rows] == ["indent", "failure-map"]
    assert rows[0]["run_dir"] == str(a) and rows[0]["mode_corrected"] == "energy" and rows[0]["d_fail_corrected_bar"] == 0.0
    assert rows[1]["case"] == "J5_rho0.5_r1.1" and rows[1]["mode_thesis"] == "local"
    assert rows[1]["d_fail_thesis_bar"] == 0.97
    table = list(csv.DictReader(io.StringIO(to_csv(rows))))
    assert tuple(table[0]) == COLUMNS and len(table) == 2


def test_old_indent_folder_read_from_its_manifest(tmp_path):
    """A folder without tables/summary.csv: stops and events from the manifest, failure by the core's rule."""
    case = {"id": "J15_rho0.5_r1.5", "J0": 15.0, "rho": 0.5, "r0": 1.5, "pressure": "volume", "material": "varga",
            "stop": {"reason": "local_failure", "d_bar": 0.664, "message": ""},
            "events": [{"kind": "energy_failure", "formula": "corrected", "d_bar": 0.0},
                       {"kind": "local_failure", "formula": None, "d_bar": 0.664}]}
    partial = {"id": "J15_rho0.5_r2", "stop": None, "partial": True}
    run = _folder(tmp_path, "old", "indent", status="INTERRUPTED", cases=[case, partial])
    notes = []
    (row,) = collect([run], note=notes.append)
    assert row["status"] == "INTERRUPTED" and row["mode_corrected"] == "energy" and row["mode_thesis"] == "local"
    assert "1 unfinished case" in notes[0]


def test_other_commands_are_left_out_and_non_folders_rejected(tmp_path):
    """A penetration-energy folder is noted and skipped; a path without manifest.json is bad input."""
    a = _indent_run(tmp_path)
    pe = _folder(tmp_path, "pe", "penetration-energy")
    notes = []
    assert len(collect([a, pe], note=notes.append)) == 1 and "has no cases" in notes[0]
    with pytest.raises(SpecError, match="'RUN_DIR' must be a run folder"):
        collect([a, tmp_path / "nothing"])


def test_collect_says_when_a_finished_runs_table_is_short_and_never_writes_over_it(fake_core, invoke, tmp_path):
    from conftest import run_folders

    r = invoke("indent", "--rho", "0.1,0.2", "--no-figures", "--out", tmp_path / "runs")
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path / "runs")
    summary = run / "tables" / "summary.csv"
    summary.write_text(summary.read_text().splitlines()[0] + "\n")  # the header alone
    from membrane_cli.commands.collect import collect

    notes = []
    assert collect([run], note=notes.append) == []
    assert any("has 0 of the run's 2 cases" in n for n in notes), notes
    before = summary.read_text()
    r = invoke("collect", run, "--out", summary)
    assert r.exit_code == 2
    assert summary.read_text() == before


@pytest.mark.parametrize("what, match", [
    ("binary map table", "unreadable tables/failure_map.csv"),
    ("map cell not a number", "cell that is not a number"),
    ("binary summary table", "unreadable tables/summary.csv"),
    ("cases not a list", "'cases' is not a list of objects"),
])
def test_a_corrupt_run_folder_is_bad_input_naming_it(tmp_path, what, match, invoke):
    """Tables and manifests that are not what the project writes (a fuzzing session's cases, each
    a traceback and exit 1 before): bad input, exit 2, one line naming the folder."""
    if what.startswith("map"):
        run = _folder(tmp_path, "map", "failure-map")
        (run / "tables" / "failure_map.csv").write_text("J0,rho,r0\nx,y,z\n")
    elif what == "binary map table":
        run = _folder(tmp_path, "map", "failure-map")
        (run / "tables" / "failure_map.csv").write_bytes(b"garbage\n\x00\xff")
    elif what == "binary summary table":
        run = _indent_run(tmp_path)
        (run / "tables" / "summary.csv").write_bytes(b"\xff\xfe\x00")
    else:
        run = _indent_run(tmp_path)
        (run / "manifest.json").write_text(json.dumps({"command": "indent", "status": "COMPLETED",
                                                       "cases": "notalist"}))
    with pytest.raises(SpecError, match=match):
        collect([run])
    r = invoke("collect", run, "--out", tmp_path / "all.csv")
    assert r.exit_code == 2 and match in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert str(run) in r.stderr and not (tmp_path / "all.csv").exists()


def test_a_map_manifest_whose_record_is_not_an_object_still_collects(tmp_path):
    """The manifest's failure_map record only says how many cases to expect; one that is not an
    object (an edited manifest) leaves the count out, not the table."""
    run = _folder(tmp_path, "map", "failure-map")
    manifest = json.loads((run / "manifest.json").read_text())
    (run / "manifest.json").write_text(json.dumps({**manifest, "failure_map": [1, 2]}))
    (run / "tables" / "failure_map.csv").write_text(MAP_HEADER + "5,0.5,1.1,0.97,0.3,,0.3,energy,local_failure,0.97,12,1.5,\n")
    assert [r["case"] for r in collect([run])] == ["J5_rho0.5_r1.1"]


def test_a_summary_table_of_other_columns_is_said_not_collected_as_empty_rows(tmp_path):
    """A summary.csv with none of the summary columns gave an empty row and no word: now its rows
    are not cases, and the note says the table has 0 of the run's cases."""
    run = _folder(tmp_path, "indent-x", "indent", cases=[{"id": "J15_rho0.5_r1.5"}])
    (run / "tables" / "summary.csv").write_text("x,y\n1,2\n")
    notes = []
    assert collect([run], note=notes.append) == []
    assert any("has 0 of the run's 1 cases" in n for n in notes), notes
