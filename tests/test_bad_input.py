"""Bad input of issue 7 through the CLI: exit 2, one line naming parameter, rule and value, no work.

Every command (``indent``, ``penetration-energy``, ``critical-inflation``, ``run SPEC``) is driven
through typer's CliRunner with the solver replaced by a tripwire: bad input must be rejected before
a run folder exists, so nothing can be left marked COMPLETED and the solver is never called.
"""

from __future__ import annotations

import json
import os

import pytest

from conftest import run_folders


@pytest.fixture
def tripwire(monkeypatch):
    """Calls that reached the solver (every entry is a failure of validation)."""
    calls = []

    def solver(*args, **kwargs):
        calls.append(kwargs)
        raise AssertionError("bad input reached the solver")

    monkeypatch.setattr("membrane_cli.api._run_indentation", solver)
    monkeypatch.setattr("membrane_cli.core.continuation.run_indentation", solver)
    return calls


def _rejected(r, out, fragment, calls):
    assert r.exit_code == 2, (r.exit_code, r.stdout, r.stderr)
    assert fragment in r.stderr, r.stderr
    assert r.stderr.startswith("membrane: error: ") and r.stderr.count("\n") == 1, r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""
    assert run_folders(out) == [] and calls == []


# -- flags, every command ----------------------------------------------------------------------

BAD_FLAGS = [
    # indent: the numbers of the case
    ("indent", ["--J0", "1"], "'J0' must be > 1: 1"),
    ("indent", ["--J0", "-3"], "'J0' must be > 1: -3"),
    ("indent", ["--rho", "0"], "'rho' must be > 0: 0"),
    ("indent", ["--J0", "1.2", "--rho", "0.3"], "'rho' must be <= min(J0 - 1, 1) = 0.2 for J0 = 1.2: 0.3"),
    ("indent", ["--r0", "1"], "'r0' must be > 1 (an uninflated membrane is slack): 1"),
    ("indent", ["--r0", "0.99"], "'r0' must be > 1 (an uninflated membrane is slack): 0.99"),
    # far beyond any membrane, and where the closed forms overflow (J0^2, lam^2 past 1.3e154:
    # NaN energies with exit 0, an OverflowError)
    ("indent", ["--J0", "1e300"], "'J0' must be <= 1e6 (a million-fold area: beyond any membrane): 1e+300"),
    ("indent", ["--r0", "1e155"], "'r0' must be <= 1e3 (a thousand-fold radius: beyond any membrane): 1e+155"),
    ("penetration-energy", ["--J0", "1e154"], "'J0' must be <= 1e6"),
    ("critical-inflation", ["--pressure-J0", "1e300"], "'pressure_J0' must be <= 1e6"),
    ("critical-inflation", ["--r0", "1e300"], "'r0' must be <= 1e3"),
    ("failure-map", ["--J0", "1e200", "--rho", "0.5"], "'J0' must be <= 1e6"),
    # two values the case ids write alike (12 digits): one table overwrote the other
    ("indent", ["--r0", "1.5,1.5000000000001"],
     "'r0' values must differ in their first 12 significant digits (the case ids write them alike): "
     "1.5 and 1.5000000000001"),
    ("indent", ["--rho", "0.5,0.5000000000001"], "'rho' values must differ in their first 12 significant digits"),
    ("indent", ["--r0", "1_0"], "'r0' must be a number: '1_0'"),  # float() would read 10
    ("indent", ["--J0", "nan"], "'J0' must be a finite number: 'nan'"),
    ("indent", ["--rho", "-inf"], "'rho' must be a finite number: '-inf'"),
    ("indent", ["--r0", "1.5x"], "'r0' must be a number: '1.5x'"),
    ("indent", ["--tol", ""], "'tol' must be a number: ''"),
    ("indent", ["--until", "inf"], "'until' must be a finite number: 'inf'"),
    ("indent", ["--profiles-at", "0.1,nan"], "'profiles_at' must be a finite number: 'nan'"),
    # ranges: zero, negative and wrong-direction steps, and ranges too long to expand
    ("indent", ["--r0", "1.1:2:0"], "'r0' range step must be > 0: '1.1:2:0'"),
    ("indent", ["--J0", "2:5:-1"], "'J0' range step must be > 0: '2:5:-1'"),
    ("indent", ["--rho", "0.5:0.1:0.1"], "'rho' range must have stop >= start: '0.5:0.1:0.1'"),
    ("indent", ["--rho", "0:1e308:1e-308"], "'rho' range must have at most"),
    ("indent", ["--rho", "0.1:0.2:0.1:0.3"], "'rho' range must be start:stop:step"),
    # d / (2 r0) outside (0, 1), tol outside (0, 0.1]
    ("indent", ["--until", "0"], "'until' must be in (0, 1) (it is d/(2 r0)): 0"),
    ("indent", ["--until", "-0.2"], "'until' must be in (0, 1) (it is d/(2 r0)): -0.2"),
    ("indent", ["--until", "1"], "'until' must be in (0, 1) (it is d/(2 r0)): 1"),
    # degenerate values inside the old ranges, which solved for 16 s and 40 s and then failed
    ("indent", ["--until", "1e-12"], "'until' must be >= 1e-06 (the path's first state lies at d/(2 r0)"),
    ("indent", ["--tol", "1e-300"], "'tol' must be >= 1e-10 (double precision"),
    ("failure-map", ["--tol", "1e-11", "--rho", "0.5"], "'tol' must be >= 1e-10"),
    # a scheduler address Dask cannot parse, and one where nothing listens (port 1): each left a
    # FAILED run folder (an internal error, and exit 2 after 20 s)
    ("failure-map", ["--rho", "0.5", "--scheduler", "foo"],
     "'scheduler' must be an address [scheme://]host:port such as tcp://host:8786: 'foo'"),
    ("failure-map", ["--rho", "0.5", "--scheduler", "tcp://h:99999"], "'scheduler' must be an address"),
    ("failure-map", ["--rho", "0.5", "--scheduler", "tcp://127.0.0.1:1"],
     "'scheduler' must be a reachable Dask scheduler: 'tcp://127.0.0.1:1': nothing accepts connections"),
    ("indent", ["--profiles-at", "0.2,1.5"], "'profiles_at' must be in (0, 1) (it is d/(2 r0)): 1.5"),
    ("indent", ["--profiles-at", "0"], "'profiles_at' must be in (0, 1) (it is d/(2 r0)): 0"),
    ("indent", ["--tol", "0"], "'tol' must be in (0, 0.1]: 0"),
    ("indent", ["--tol", "-1e-6"], "'tol' must be in (0, 0.1]: -1e-06"),
    ("indent", ["--tol", "0.2"], "'tol' must be in (0, 0.1]: 0.2"),
    ("indent", ["--tol", "1e-400"], "'tol' is too small for a float (below 5e-324): '1e-400'"),  # underflows to 0
    # penetration-energy: rho = 0 is its limit (2.233), so only rho < 0 is out
    ("penetration-energy", ["--J0", "1"], "'J0' must be > 1: 1"),
    ("penetration-energy", ["--J0", "inf"], "'J0' must be a finite number: 'inf'"),
    ("penetration-energy", ["--rho", "-0.01"], "'rho' must be >= 0 (0 is the limit rho -> 0): -0.01"),
    ("penetration-energy", ["--J0", "1.5", "--rho", "0.6"], "'rho' must be <= min(J0 - 1, 1) = 0.5 for J0 = 1.5: 0.6"),
    ("penetration-energy", ["--rho", "nan"], "'rho' must be a finite number: 'nan'"),
    ("penetration-energy", ["--rho", "small"], "'rho' must be a number: 'small'"),
    ("penetration-energy", ["--rho", "0:1:0"], "'rho' range step must be > 0"),
    ("penetration-energy", ["--J0", "5:2:1"], "'J0' range must have stop >= start"),
    # critical-inflation
    ("critical-inflation", ["--J0", "0.5"], "'J0' must be > 1: 0.5"),
    ("critical-inflation", ["--J0", "1.1:2:-0.1"], "'J0' range step must be > 0"),
    ("critical-inflation", ["--rho", "-0.1"], "'rho' must be >= 0 (0 is the limit rho -> 0): -0.1"),
    ("critical-inflation", ["--J0", "1.5", "--rho", "0.8"], "'rho' must be <= min(J0 - 1, 1) = 0.5 for J0 = 1.5: 0.8"),
    ("critical-inflation", ["--r0", "0.5"], "'r0' must be >= 1: 0.5"),
    ("critical-inflation", ["--r0", "text"], "'r0' must be a number: 'text'"),
    ("critical-inflation", ["--pressure-J0", "1"], "'pressure_J0' must be > 1: 1"),
    ("critical-inflation", ["--pressure-J0", "nan"], "'pressure_J0' must be a finite number: 'nan'"),
]


@pytest.mark.parametrize("command, args, fragment", BAD_FLAGS,
                         ids=[f"{c} {' '.join(a)}" for c, a, _ in BAD_FLAGS])
def test_bad_flags_exit_2_before_any_work(tripwire, invoke, tmp_path, command, args, fragment):
    """Each bad flag: exit 2, one line naming parameter, rule and value; no folder, no solve."""
    out = tmp_path / "runs"
    r = invoke(command, *args, "--out", out, "--no-figures")
    _rejected(r, out, fragment, tripwire)


@pytest.mark.parametrize("command", ["indent", "penetration-energy", "critical-inflation"])
def test_out_that_cannot_be_written(tripwire, invoke, tmp_path, command):
    """--out that is a file, or below one, is bad input (exit 2) for every command."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for out in (blocker, blocker / "sub"):
        r = invoke(command, "--out", out, "--no-figures", "--J0", "15")
        assert r.exit_code == 2 and "'out' must be a directory that can be written" in r.stderr, r.stderr
        assert r.stderr.count("\n") == 1 and str(blocker) in r.stderr
    assert blocker.read_text() == "x" and tripwire == []


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs procfs")
def test_out_where_no_file_can_be_written(tripwire, invoke):
    """--out /proc (a directory that exists, but holds no file a run could write: also as root,
    where a read-only mode bit would not stop the probe): exit 2, and the message says that no
    file can be written there, not only the probe's "No such file or directory"."""
    r = invoke("indent", "--out", "/proc", "--no-figures")
    assert r.exit_code == 2, r.stderr
    assert "no file can be written in '/proc'" in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert tripwire == []


@pytest.mark.parametrize("command", ["indent", "penetration-energy", "critical-inflation"])
def test_an_empty_out_is_bad_input(tripwire, invoke, tmp_path, monkeypatch, command):
    """--out '' named no directory, and the run folder landed in the working directory."""
    monkeypatch.chdir(tmp_path)
    for out in ("", "  "):
        r = invoke(command, "--out", out, "--no-figures", "--J0", "15")
        assert r.exit_code == 2 and "'out' must name a directory (default: runs)" in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == [] and tripwire == []


# -- spec files (membrane run SPEC, and --spec) --------------------------------------------------

BAD_FILES = [
    # malformed, each format (the parser's location is kept)
    ("s.toml", 'command = "indent"\nrho = [0.1,\n', "malformed TOML"),
    ("s.json", '{"command": "indent", "rho": }', "malformed JSON: Expecting value: line 1"),
    ("s.yaml", "command: indent\nrho: [0.1\n", "malformed YAML"),
    ("s.yaml", "command: indent\n\trho: 0.1\n", "malformed YAML"),
    ("s.json", "", "malformed JSON"),
    # a key given twice: TOML refuses it, and so must JSON and YAML (not keep the last one)
    ("s.toml", 'command = "indent"\nrho = 0.1\nrho = 0.2\n', "malformed TOML"),
    ("s.json", '{"command": "indent", "rho": 0.1, "rho": 0.2}', "malformed JSON: duplicate key 'rho'"),
    ("s.yaml", "command: indent\nrho: 0.1\nrho: 0.2\n", "found duplicate key 'rho'"),
    ("s.toml", 'command = "indent"\nenergy-formula = "thesis"\nenergy_formula = "corrected"\n',
     "'energy_formula' is given twice (as 'energy-formula' and 'energy_formula')"),
    # not a table of keys
    ("s.json", "[1, 2]", "a spec file must hold a table of keys, not list"),
    ("s.yaml", "", "a spec file must hold a table of keys, not NoneType"),
    # unknown keys
    ("s.toml", 'command = "indent"\nrhoo = 0.2\n', "unknown key 'rhoo' (known keys:"),
    ("s.yaml", "command: penetration-energy\ntol: 1e-6\n", "unknown key 'tol'"),
    # wrong types
    ("s.toml", 'command = "indent"\ntol = "small"\n', "'tol' must be a number: 'small'"),
    ("s.toml", 'command = "indent"\ntol = true\n', "'tol' must be a number: True"),
    ("s.toml", 'command = "indent"\ntol = 1979-05-27\n', "'tol' must be a number"),
    ("s.toml", 'command = "indent"\n[rho]\na = 1\n', "'rho' must be a number: {'a': 1}"),
    ("s.json", '{"command": "indent", "rho": [[0.1]]}', "'rho' must be a number: [0.1]"),
    ("s.json", '{"command": "indent", "rho": null}', "'rho' must be a number: None"),
    ("s.json", '{"command": "indent", "figures": "true"}', "'figures' must be true or false: 'true'"),
    ("s.json", '{"command": "penetration-energy", "formula": 3}', "'formula' must be one of"),
    ("s.json", '{"command": [1]}', "'command' must be one of"),
    ("s.json", '{"command": "Indent"}', "'command' must be one of"),
    ("s.toml", "rho = 0.1\n", "'command' is required"),
    # NaN and inf: every format can spell them
    ("s.toml", 'command = "indent"\ntol = nan\n', "'tol' must be a finite number: nan"),
    ("s.toml", 'command = "indent"\nJ0 = 1e400\n', "'J0' must be a finite number: inf"),
    ("s.json", '{"command": "indent", "r0": Infinity}', "'r0' must be a finite number: inf"),
    ("s.json", '{"command": "indent", "tol": NaN}', "'tol' must be a finite number: nan"),
    ("s.yaml", "command: indent\nrho: .inf\n", "'rho' must be a finite number: inf"),
    ("s.yaml", "command: critical-inflation\nJ0: .nan\n", "'J0' must be a finite number: nan"),
    # the rules apply to files as to flags
    ("s.yaml", "command: indent\nr0: 1.0\n", "'r0' must be > 1 (an uninflated membrane is slack): 1"),
    ("s.toml", 'command = "indent"\nuntil = 1.2\n', "'until' must be in (0, 1) (it is d/(2 r0)): 1.2"),
    ("s.json", '{"command": "indent", "rho": "0.1:0.5:0"}', "'rho' range step must be > 0"),
    ("s.toml", 'command = "critical-inflation"\nJ0 = "2:1:0.1"\n', "'J0' range must have stop >= start"),
    ("s.txt", "command = 'indent'\n", "spec file must end in .toml, .json, .yaml or .yml"),
]


@pytest.mark.parametrize("name, text, fragment", BAD_FILES, ids=[f"{n}:{t[:30]!r}" for n, t, _ in BAD_FILES])
def test_bad_spec_files_exit_2_before_any_work(tripwire, invoke, tmp_path, name, text, fragment):
    """`membrane run SPEC`: malformed files, repeated or unknown keys, wrong types, NaN: exit 2."""
    spec = tmp_path / name
    spec.write_text(text)
    out = tmp_path / "runs"
    r = invoke("run", spec, "--out", out)
    _rejected(r, out, fragment, tripwire)
    assert str(spec) in r.stderr  # the message says which file


def test_wrong_type_of_out_in_a_file(tripwire, invoke, tmp_path, monkeypatch):
    """A file's own 'out' must be text (without --out, which would override it)."""
    monkeypatch.chdir(tmp_path)
    spec = tmp_path / "s.json"
    spec.write_text('{"command": "indent", "out": 5}')
    _rejected(invoke("run", spec), tmp_path / "5", "'out' must be text: 5", tripwire)
    assert [p.name for p in tmp_path.iterdir()] == ["s.json"]


def test_unreadable_spec_files(tripwire, invoke, tmp_path):
    """A missing file, a directory and a file that is not UTF-8 text are exit 2 naming the path."""
    (tmp_path / "d.toml").mkdir()
    (tmp_path / "b.toml").write_bytes(b"\xff\xfe\x00")
    out = tmp_path / "runs"
    for name, fragment in (("missing.toml", "spec file not found"), ("d.toml", "spec file cannot be read"),
                           ("b.toml", "spec file cannot be read")):
        _rejected(invoke("run", tmp_path / name, "--out", out), out, fragment, tripwire)


def test_spec_flag_file_is_checked_like_run(tripwire, invoke, tmp_path):
    """--spec FILE gets the same checks, and a flag given with it is checked too."""
    spec = tmp_path / "s.yaml"
    spec.write_text("command: indent\nrho: 0.1\nrho: 0.2\n")
    out = tmp_path / "runs"
    _rejected(invoke("indent", "--spec", spec, "--out", out), out, "duplicate key 'rho'", tripwire)
    spec.write_text("command: indent\nrho: 0.1\n")
    _rejected(invoke("indent", "--spec", spec, "--tol", "0", "--out", out), out, "'tol' must be in (0, 0.1]: 0",
              tripwire)
    spec.write_text("command: penetration-energy\n")
    _rejected(invoke("indent", "--spec", spec, "--out", out), out, "but the file is used with 'indent'", tripwire)


def test_hyphenated_file_key_with_overriding_flag(fake_core, invoke, tmp_path):
    """A file key spelt with a hyphen is overridden by its flag, not reported as given twice."""
    spec = tmp_path / "s.toml"
    spec.write_text('command = "indent"\nenergy-formula = "thesis"\nfigures = false\n')
    r = invoke("indent", "--spec", spec, "--energy-formula", "corrected", "--out", tmp_path / "runs", "--json")
    assert r.exit_code == 0, r.stderr
    run = run_folders(tmp_path / "runs")[0]
    assert json.loads((run / "spec.json").read_text())["energy_formula"] == "corrected"


def test_run_out_that_cannot_be_written(tripwire, invoke, tmp_path):
    """`membrane run SPEC --out FILE` is exit 2 before anything is written."""
    spec = tmp_path / "s.toml"
    spec.write_text('command = "penetration-energy"\nJ0 = 5\n')
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = invoke("run", spec, "--out", blocker)
    assert r.exit_code == 2 and "'out' must be a directory that can be written" in r.stderr
    assert r.stderr.count("\n") == 1


# -- profiles beyond the end: a warning, not a failure (real solver) ---------------------------------


def test_profiles_beyond_the_stop_warn_with_the_real_solver(invoke, tmp_path):
    """A --profiles-at value beyond the case's physical stop warns; the run completes (exit 0)."""
    r = invoke("indent", "--J0", "5", "--rho", "0.2", "--r0", "1.01", "--tol", "1e-3", "--profiles-at", "0.01,0.9",
               "--out", tmp_path, "--no-figures", "--json")
    assert r.exit_code == 0, r.stderr
    obj = json.loads(r.stdout)
    case = obj["cases"][0]
    assert obj["status"] == "COMPLETED" and case["stop"]["d_bar"] < 0.9
    assert list(case["profiles"]) == ["0.01"]
    assert any("0.9" in w and "beyond the end of the run" in w for w in case["warnings"])
    assert "warning" in r.stderr and "0.9" in r.stderr


# -- admissible but questionable: warnings, not failures ---------------------------------------------


def test_r0_at_local_failure_or_past_the_pressure_maximum_warns(fake_core, invoke, tmp_path):
    """r0 >= sqrt(J0) (stops at d = 0) and, under constant pressure, r0 past the pressure maximum
    (an unstable inflated sphere) are warnings: the run goes ahead, exit 0."""
    r = invoke("indent", "--J0", "2,15", "--r0", "1.2,1.6,3", "--rho", "0.5", "--pressure", "constant",
               "--out", tmp_path, "--no-figures")
    assert r.exit_code == 0, r.stderr
    warnings = [line for line in r.stderr.splitlines() if line.startswith("warning: ")]
    assert any("'r0' >= sqrt(J0) = 1.41421 for J0 = 2: 1.6, 3" in w for w in warnings), warnings
    assert any("inflation-pressure maximum r0 = 1.52417 for J0 = 15: 1.6, 3" in w for w in warnings), warnings
    assert len(fake_core.calls) == 6
    (run,) = run_folders(tmp_path)
    assert len(json.loads((run / "manifest.json").read_text())["notes"]) == 2
    r = invoke("indent", "--J0", "15", "--r0", "1.6", "--out", tmp_path, "--no-figures")  # volume: stable
    assert r.exit_code == 0 and "warning" not in r.stderr
