"""Reading run folders (toolkit.runs.rundir): every fault is refused with the file named, and the report never opens a
path taken from ``metrics.json``.

The run folders here are written by :func:`_write_folder`, which follows the format independently of the writer
(``toolkit.sim.results.write_run``); one test reads back what the writer itself wrote.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from toolkit.report import load_inputs, render_html
from toolkit.runs.evaluation import metrics_document
from toolkit.runs.metrics import FollowerMetrics
from toolkit.runs.rundir import RUN_FORMAT, RunDir, RunDirError, expected_header, read_run_dir
from toolkit.sim.results import SimulationResult
from toolkit.sim.scenario import builtin_scenario, load_scenario
from toolkit.sim.simulation import simulate

# --------------------------------------------------------------------------------------------------
# Run folders made here
# --------------------------------------------------------------------------------------------------


def _entry(raw: bytes) -> dict[str, object]:
    return {"sha256": hashlib.sha256(raw).hexdigest(), "bytes": len(raw)}


def _write_folder(folder: Path, result: SimulationResult, metrics: dict, scenario_text: str | None) -> Path:
    """A run folder in the format :mod:`toolkit.runs.rundir` reads, not written by ``toolkit.sim.results.write_run``."""
    folder.mkdir(parents=True)
    csv = result.to_csv().encode("utf-8")
    (folder / "timeseries.csv").write_bytes(csv)
    files = {"timeseries.csv": _entry(csv)}
    if scenario_text is not None:
        raw = scenario_text.encode("utf-8")
        (folder / "scenario.toml").write_bytes(raw)
        files["scenario.toml"] = _entry(raw)
    (folder / ".fabc-output").write_text(json.dumps({"kind": "run", "version": "0.1.0"}) + "\n")
    doc = {"format": RUN_FORMAT, "files": files, "info": result.info, **metrics}
    (folder / "metrics.json").write_text(json.dumps(doc, indent=2, allow_nan=False), encoding="utf-8")
    return folder


def _short_case_a(duration: float = 1.0):
    sc = load_scenario(builtin_scenario("case_a"))
    return dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=duration))


@pytest.fixture(scope="module")
def scenario():
    return _short_case_a()


@pytest.fixture(scope="module")
def simulated(scenario) -> SimulationResult:
    return simulate(scenario.with_controller("bc"), "bc")


@pytest.fixture(scope="module")
def base(tmp_path_factory, simulated, scenario) -> Path:
    return _write_folder(tmp_path_factory.mktemp("base") / "run", simulated, metrics_document(simulated),
                         scenario.source_text or builtin_scenario("case_a").read_text(encoding="utf-8"))


@pytest.fixture
def run(base, tmp_path) -> Path:
    """A fresh copy of a good run folder, to break."""
    return Path(shutil.copytree(base, tmp_path / "run"))


def _doc(d: Path) -> dict:
    return json.loads((d / "metrics.json").read_text(encoding="utf-8"))


def _save(d: Path, doc: dict) -> None:
    (d / "metrics.json").write_text(json.dumps(doc, indent=2), encoding="utf-8")


def _rehash(d: Path, name: str = "timeseries.csv") -> None:
    """Record the file's current hash in metrics.json: the change is then one the hash cannot see (a buggy or forged
    writer), so the content checks behind it are what is tested."""
    doc = _doc(d)
    doc["files"][name] = _entry((d / name).read_bytes())
    _save(d, doc)


def _edit_csv(d: Path, edit, rehash: bool = True) -> None:
    path = d / "timeseries.csv"
    lines = path.read_text(encoding="utf-8").split("\n")
    path.write_text("\n".join(edit(lines)), encoding="utf-8")
    if rehash:
        _rehash(d)


def _cells(lines: list[str], line_no: int, column: int, value: str) -> list[str]:
    """``lines`` with the cell at file line ``line_no`` (1 = header), ``column`` (1-based) set to ``value``."""
    row = lines[line_no - 1].split(",")
    row[column - 1] = value
    lines[line_no - 1] = ",".join(row)
    return lines


def _refused(d: Path, *fragments: str) -> str:
    with pytest.raises(RunDirError) as info:
        read_run_dir(d)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    assert isinstance(info.value, ValueError)
    return message


# --------------------------------------------------------------------------------------------------
# Good runs
# --------------------------------------------------------------------------------------------------


def test_a_good_run_is_read_whole(base, simulated, scenario):
    rd = read_run_dir(base)
    assert isinstance(rd, RunDir) and rd.path == base
    np.testing.assert_array_equal(rd.result.t, simulated.t)
    np.testing.assert_array_equal(rd.result.table(), simulated.table())
    assert rd.result.header() == simulated.header()
    assert rd.result.info == json.loads(json.dumps(simulated.info))
    assert rd.metrics["followers"] == json.loads(json.dumps(metrics_document(simulated)))["followers"]
    assert rd.scenario_text == builtin_scenario("case_a").read_text(encoding="utf-8")
    with pytest.raises(dataclasses.FrozenInstanceError):
        rd.path = Path("elsewhere")  # type: ignore[misc]


def test_a_run_written_by_write_run_is_read_back(tmp_path, simulated, scenario):
    from toolkit.sim.results import write_run

    write_run(tmp_path / "run", simulated, metrics_document(simulated), scenario_text=scenario.source_text)
    rd = read_run_dir(tmp_path / "run")
    np.testing.assert_array_equal(rd.result.table(), simulated.table())
    assert rd.scenario_text == scenario.source_text
    assert rd.metrics["format"] == RUN_FORMAT


def test_a_run_of_a_scenario_without_file_stores_no_text(tmp_path, simulated):
    d = _write_folder(tmp_path / "run", simulated, metrics_document(simulated), None)
    assert read_run_dir(d).scenario_text is None
    (d / "scenario.toml").write_text("not listed in files: not vouched for, so refused\n")
    with pytest.raises(RunDirError, match=r"scenario\.toml: not a file of this run"):
        read_run_dir(d)


def test_the_schema_knows_every_metric_and_the_header_follows_the_results_module(simulated):
    from toolkit.runs.rundir import _FollowerMetrics, _Info

    assert set(_FollowerMetrics.model_fields) == {f.name for f in dataclasses.fields(FollowerMetrics)}
    assert set(simulated.info) <= set(_Info.model_fields)
    assert expected_header(1) == simulated.header()
    assert len(expected_header(3)) == 6 + 3 * 19


# --------------------------------------------------------------------------------------------------
# The folder and its files
# --------------------------------------------------------------------------------------------------


def test_a_missing_folder_or_a_file_instead_is_refused(tmp_path):
    _refused(tmp_path / "nowhere", f"{tmp_path / 'nowhere'}: no such run folder")
    (tmp_path / "file").write_text("x")
    _refused(tmp_path / "file", f"{tmp_path / 'file'}: not a folder")
    (tmp_path / "empty").mkdir()
    _refused(tmp_path / "empty", f"{tmp_path / 'empty' / 'metrics.json'}: missing", "not a run folder")


@pytest.mark.parametrize("name", ["metrics.json", "timeseries.csv", ".fabc-output", "scenario.toml"])
def test_a_missing_file_is_named(run, name):
    (run / name).unlink()
    message = _refused(run, f"{run / name}: missing")
    assert message.startswith(str(run / name))


def test_the_marker_must_say_run(run):
    (run / ".fabc-output").write_text(json.dumps({"kind": "sweep", "version": "0.1.0"}))
    _refused(run, f"{run / '.fabc-output'}: kind: must be \"run\"")
    (run / ".fabc-output").write_text("{")
    _refused(run, f"{run / '.fabc-output'}: not valid JSON")


# --------------------------------------------------------------------------------------------------
# metrics.json
# --------------------------------------------------------------------------------------------------


def test_truncated_json_names_the_file_line_and_column(run):
    text = (run / "metrics.json").read_text(encoding="utf-8")
    (run / "metrics.json").write_text(text[: len(text) // 2], encoding="utf-8")
    message = _refused(run, f"{run / 'metrics.json'}: not valid JSON", "cut short")
    line = text[: len(text) // 2].count("\n") + 1
    assert re.search(rf"at line {line}, column \d+", message)


def test_json_that_is_not_utf8_names_the_byte(run):
    raw = (run / "metrics.json").read_bytes()
    (run / "metrics.json").write_bytes(raw[:40] + b"\xff" + raw[41:])
    _refused(run, f"{run / 'metrics.json'}: not UTF-8 text", "at byte 40")


@pytest.mark.parametrize(("text", "what"), [("[1, 2]", "an array"), ('"run"', "a string"), ("3", "a number"),
                                            ("null", "null")])
def test_json_that_is_not_an_object(run, text, what):
    (run / "metrics.json").write_text(text)
    _refused(run, f"{run / 'metrics.json'}: must hold a JSON object at the top level, not {what}")


def test_a_duplicate_key_is_refused(run):
    text = (run / "metrics.json").read_text(encoding="utf-8")
    (run / "metrics.json").write_text(text.replace('"units": ', '"units": "m", "units": ', 1), encoding="utf-8")
    _refused(run, f"{run / 'metrics.json'}: ", "'units' appears twice")


@pytest.mark.parametrize(("edit", "expected"), [
    (lambda d: d["info"].pop("units"), "info.units: required key is missing"),
    (lambda d: d.pop("followers"), "followers: required key is missing"),
    (lambda d: d["files"].pop("timeseries.csv"), "files.timeseries.csv: required key is missing"),
    (lambda d: d["followers"]["follower_1"].__setitem__("peak_abs_v", "3.0"),
     'followers.follower_1.peak_abs_v: must be a number, not "3.0"'),
    (lambda d: d["followers"]["follower_1"].__setitem__("peak_abs_v", True),
     "followers.follower_1.peak_abs_v: must be a number, not true"),
    (lambda d: d["followers"]["follower_1"]["iae"].pop("e_y"), "followers.follower_1.iae.e_y: required key"),
    (lambda d: d["followers"]["follower_1"]["iae"].__setitem__("e_z", 1.0),
     "followers.follower_1.iae.e_z: unknown key"),
    (lambda d: d["followers"]["follower_1"].__setitem__("new_metric", 1.0),
     "followers.follower_1.new_metric: unknown key"),
    (lambda d: d["files"]["timeseries.csv"].__setitem__("bytes", 1.5),
     "files.timeseries.csv.bytes: must be an integer"),
    (lambda d: d["files"]["timeseries.csv"].__setitem__("sha256", "abc"), "files.timeseries.csv.sha256: must be a "
     "SHA-256"),
    (lambda d: d["files"].__setitem__("../../etc/passwd", {"sha256": "0" * 64, "bytes": 0}),
     "files.../../etc/passwd: unknown key"),
    (lambda d: d["info"].__setitem__("controller", "../pid"), "info.controller: "),  # a name, not a path
    (lambda d: d["info"].__setitem__("sample_time", 0), "info.sample_time: must be > 0"),
    (lambda d: d["info"].__setitem__("gains", [1.0, 2.0]), "info.gains: must have 3 items, has 2"),
    (lambda d: d["info"].__setitem__("scenario_file", 7), "info.scenario_file: "),
    (lambda d: d.__setitem__("followers", {}), "followers: must list at least one follower"),
    (lambda d: d.__setitem__("extra", 1), "extra: unknown key"),
])
def test_a_missing_or_mistyped_key_is_named_with_its_path(run, edit, expected):
    doc = _doc(run)
    edit(doc)
    _save(run, doc)
    _refused(run, f"{run / 'metrics.json'}: ", expected)


def test_several_problems_are_listed_one_per_line(run):
    doc = _doc(run)
    doc["info"].pop("units")
    doc["info"]["duration"] = "long"
    _save(run, doc)
    message = _refused(run, f"{run / 'metrics.json'}: 2 problems:")
    assert "\n  - info.units: required key is missing" in message and "\n  - info.duration: must be a number" in message


def test_follower_keys_must_be_numbered_in_order(run):
    doc = _doc(run)
    doc["followers"] = {"follower_2": doc["followers"]["follower_1"]}
    _save(run, doc)
    _refused(run, f"{run / 'metrics.json'}: followers: the keys must be follower_1 in this order, not follower_2")


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_non_finite_numbers_in_metrics_are_refused_with_their_path(run, literal):
    text = (run / "metrics.json").read_text(encoding="utf-8")
    text, n = re.subn(r'("peak_wheel_left_rad_s": )[^,\n]+', rf"\g<1>{literal}", text)
    assert n == 1
    (run / "metrics.json").write_text(text, encoding="utf-8")
    message = _refused(run)
    assert message.startswith(f"{run / 'metrics.json'}: followers.follower_1.peak_wheel_left_rad_s: must be a finite "
                              "number")


def test_non_finite_numbers_in_extra_info_are_refused_too(run):
    text = (run / "metrics.json").read_text(encoding="utf-8")
    (run / "metrics.json").write_text(text.replace('"units": ', '"noise": [0.0, NaN], "units": ', 1), encoding="utf-8")
    _refused(run, f"{run / 'metrics.json'}: info.noise[1]: must be a finite number")


@pytest.mark.parametrize(("fmt", "expected"), [
    ("fabc-run/2", "format 'fabc-run/2' was written by a newer fabc; this one reads 'fabc-run/1' only"),
    ("csv-dump/7", "unknown format 'csv-dump/7'; this fabc reads 'fabc-run/1' only"),
    (1, "format: must be a string"),
])
def test_an_unknown_format_is_refused_by_name(run, fmt, expected):
    doc = _doc(run)
    doc["format"] = fmt
    _save(run, doc)
    _refused(run, f"{run / 'metrics.json'}: {expected}")


def test_a_run_written_before_the_format_is_refused_with_what_to_do(run):
    doc = _doc(run)
    legacy = {"info": doc["info"], "followers": doc["followers"]}  # what write_run wrote before
    _save(run, legacy)
    (run / ".fabc-output").unlink()
    (run / "scenario.toml").unlink()
    _refused(run, f"{run / 'metrics.json'}: written by an older fabc", "re-run `fabc simulate`")


# --------------------------------------------------------------------------------------------------
# The files' hashes
# --------------------------------------------------------------------------------------------------


def test_a_csv_with_one_digit_changed_is_refused_naming_the_file(run):
    path = run / "timeseries.csv"
    text = path.read_text(encoding="utf-8")
    k = text.index("\n", text.index("\n") + 1) + 5  # inside the second data row
    k = next(i for i in range(k, len(text)) if text[i].isdigit())
    path.write_text(text[:k] + str((int(text[k]) + 1) % 10) + text[k + 1:], encoding="utf-8")
    message = _refused(run, f"{path}: timeseries.csv was modified after fabc simulate wrote it (SHA-256 ")
    assert _doc(run)["files"]["timeseries.csv"]["sha256"] in message


def test_a_csv_cut_short_is_refused_by_its_size(run):
    path = run / "timeseries.csv"
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    _refused(run, f"{path}: timeseries.csv was modified after fabc simulate wrote it ({len(raw) // 2} bytes",
             "cut short")


def test_a_changed_scenario_toml_is_refused(run):
    path = run / "scenario.toml"
    path.write_text(path.read_text(encoding="utf-8").replace("101.3", "101.4"), encoding="utf-8")
    _refused(run, f"{path}: scenario.toml was modified after fabc simulate wrote it (SHA-256 ")


def test_a_stored_scenario_that_is_not_the_runs_is_refused(run):
    doc = _doc(run)
    doc["info"]["scenario_sha256"] = "0" * 64
    _save(run, doc)
    _refused(run, f"{run / 'metrics.json'}: files.scenario.toml.sha256", "is not info.scenario_sha256")


# --------------------------------------------------------------------------------------------------
# timeseries.csv (changed and re-hashed: what a buggy or forged writer would leave)
# --------------------------------------------------------------------------------------------------


def _drop_column(lines: list[str], k: int) -> list[str]:
    return [",".join(c for j, c in enumerate(line.split(",")) if j != k) if line else line for line in lines]


def test_a_missing_column_is_named(run):
    header = expected_header(1)
    _edit_csv(run, lambda lines: _drop_column(lines, header.index("wheel_left_1")))
    _refused(run, f"{run / 'timeseries.csv'}: line 1 (header): missing column wheel_left_1 ",
             "a run with 1 follower, as metrics.json lists")


def test_an_extra_column_is_named(run):
    _edit_csv(run, lambda lines: [line + (",extra" if k == 0 else ",1.0") if line else line
                                  for k, line in enumerate(lines)])
    _refused(run, f"{run / 'timeseries.csv'}: line 1 (header): unknown column 'extra'")


@pytest.mark.parametrize(("old", "new", "expected"), [
    ("y_leader", "x_leader", "line 1 (header): missing column y_leader; duplicate column x_leader"),
    ("x_leader,y_leader", "y_leader,x_leader",
     "line 1 (header): the columns are out of order: column 2 is y_leader, expected x_leader"),
])
def test_a_duplicate_or_misplaced_column_is_named(run, old, new, expected):
    def rename(lines):
        lines[0] = lines[0].replace(old, new)
        return lines

    _edit_csv(run, rename)
    _refused(run, f"{run / 'timeseries.csv'}: {expected}")


def test_a_csv_with_fewer_followers_than_the_metrics_list(run):
    doc = _doc(run)
    doc["followers"]["follower_2"] = doc["followers"]["follower_1"]
    _save(run, doc)
    _refused(run, f"{run / 'timeseries.csv'}: line 1 (header): missing columns x_2, y_2",
             "a run with 2 followers, as metrics.json lists, has the 44 columns")


def test_a_short_row_is_named_by_its_line(run):
    def short(lines):
        lines[4] = lines[4].rsplit(",", 1)[0]
        return lines

    _edit_csv(run, short)
    _refused(run, f"{run / 'timeseries.csv'}: line 5: 24 fields, the header has 25")


def test_an_empty_line_is_refused(run):
    _edit_csv(run, lambda lines: [*lines[:3], "", *lines[3:]])
    _refused(run, f"{run / 'timeseries.csv'}: line 4 is empty")


@pytest.mark.parametrize("cell", ["abc", "", "1_0", "0x10", '"1.0"', "1.0.0"])
def test_a_non_numeric_cell_is_named_by_line_and_column(run, cell):
    _edit_csv(run, lambda lines: _cells(lines, 4, 3, cell))
    _refused(run, f"{run / 'timeseries.csv'}: line 4, column 3 (y_leader): {json.dumps(cell)} is not a number")


@pytest.mark.parametrize("cell", ["nan", "inf", "-inf", "1e999"])
def test_a_non_finite_cell_is_named_by_line_and_column(run, cell):
    _edit_csv(run, lambda lines: _cells(lines, 7, 25, cell))
    _refused(run, f"{run / 'timeseries.csv'}: line 7, column 25 (V2_1): {cell} is not a finite number")


def test_t_must_increase_strictly(run):
    def repeat(lines):
        return _cells(lines, 6, 1, lines[4].split(",")[0])

    _edit_csv(run, repeat)
    _refused(run, f"{run / 'timeseries.csv'}: line 6: t = ", "does not come after t = ", "on line 5",
             "strictly increasing")


def test_a_run_needs_two_samples(run):
    _edit_csv(run, lambda lines: [*lines[:2], ""])
    _refused(run, f"{run / 'timeseries.csv'}: 1 data row; a run has at least 2 samples")


def test_carriage_returns_and_non_utf8_are_refused(run):
    _edit_csv(run, lambda lines: [line + "\r" if 2 <= k < 5 else line for k, line in enumerate(lines)])
    _refused(run, f"{run / 'timeseries.csv'}: line 3: carriage return")
    path = run / "timeseries.csv"
    raw = path.read_bytes().replace(b"\r", b"")
    path.write_bytes(raw[:300] + b"\xe9" + raw[301:])
    _rehash(run)
    _refused(run, f"{path}: not UTF-8 text", "at byte 300")


# --------------------------------------------------------------------------------------------------
# The report: every folder checked first, the scenario only from the stored text
# --------------------------------------------------------------------------------------------------


def test_load_inputs_checks_every_folder_before_anything_else(base, tmp_path, monkeypatch):
    import toolkit.report.inputs as inputs_module

    good1, good2 = shutil.copytree(base, tmp_path / "a"), shutil.copytree(base, tmp_path / "b")
    bad = shutil.copytree(base, tmp_path / "c")
    (Path(bad) / "timeseries.csv").write_text("t\n", encoding="utf-8")
    calls = []
    monkeypatch.setattr(inputs_module, "provenance", lambda *a, **k: calls.append("provenance") or {})
    with pytest.raises(RunDirError, match=re.escape(f"{bad}/timeseries.csv: timeseries.csv was modified")):
        load_inputs([good1, good2, bad], None, "t")
    assert calls == []


_WATCHED: list[str] = []
_OPENED: list[str] = []


def _audit(event: str, args: tuple) -> None:
    if _WATCHED and event == "open" and args and isinstance(args[0], str | bytes | os.PathLike):
        name = os.fsdecode(args[0])
        if any(name.startswith(w) for w in _WATCHED):
            _OPENED.append(name)


sys.addaudithook(_audit)


@pytest.fixture
def watch_opens():
    """Record every file opened under the given paths while the test runs (a Python audit hook)."""
    _OPENED.clear()
    yield lambda path: _WATCHED.append(str(path))
    _WATCHED.clear()


def _assumptions_text(html: str) -> str:
    section = html[html.index('id="assumptions"'):html.index('id="provenance"')]
    return re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", section))


def test_the_report_never_opens_the_scenario_file_a_run_names(run, tmp_path, watch_opens):
    stored = builtin_scenario("case_a").read_text(encoding="utf-8")
    other = tmp_path / "outside" / "case_a.toml"  # a valid scenario file with other values
    other.parent.mkdir()
    other.write_text(stored.replace("101.3", "77.7"), encoding="utf-8")
    doc = _doc(run)
    doc["info"]["scenario_file"] = str(other)
    _save(run, doc)
    watch_opens(other.parent)
    text = _assumptions_text(render_html(load_inputs([run], None, "t")))
    assert _OPENED == []
    assert "half axle 101.3 mm" in text and "77.7" not in text
    assert f"scenario file {other} , as stored with the run" in text and "matches the runs" in text

    doc["info"]["scenario_file"] = str(tmp_path / "does-not-exist.toml")
    _save(run, doc)
    text = _assumptions_text(render_html(load_inputs([run], None, "t")))
    assert "half axle 101.3 mm" in text and "does not exist" not in text


def test_the_report_says_when_no_scenario_text_is_stored(tmp_path, simulated):
    d = _write_folder(tmp_path / "run", simulated, metrics_document(simulated), None)
    text = _assumptions_text(render_html(load_inputs([d], None, "t")))
    assert "scenario text not stored with the run" in text
    assert "half axle 101.3 mm" not in text  # nothing from the file the run names


# --------------------------------------------------------------------------------------------------
# The command line
# --------------------------------------------------------------------------------------------------

FABC = Path(sys.executable).with_name("fabc")


def _report(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": "400"}
    return subprocess.run([str(FABC), "report", *args], capture_output=True, text=True, cwd=cwd, env=env,
                          timeout=300, check=False)


@pytest.mark.parametrize("fault", ["tampered csv", "truncated json", "legacy", "missing folder"])
def test_fabc_report_refuses_a_bad_folder_with_exit_2_and_no_traceback(base, tmp_path, fault):
    good = Path(shutil.copytree(base, tmp_path / "good"))
    bad = Path(shutil.copytree(base, tmp_path / "bad"))
    if fault == "tampered csv":
        path = bad / "timeseries.csv"
        raw = path.read_bytes()
        path.write_bytes(raw.replace(b"0.01,", b"0.02,", 1))
        named = str(path)
    elif fault == "truncated json":
        path = bad / "metrics.json"
        path.write_bytes(path.read_bytes()[:100])
        named = str(path)
    elif fault == "legacy":
        path = bad / "metrics.json"
        doc = _doc(bad)
        _save(bad, {"info": doc["info"], "followers": doc["followers"]})
        named = str(path)
    else:
        shutil.rmtree(bad)
        named = str(bad)
    out = tmp_path / "x.html"
    proc = _report(str(good), str(bad), "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    flat = re.sub(r"\s+", "", proc.stderr)
    assert re.sub(r"\s+", "", named) in flat, proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()
    assert proc.stdout == ""
