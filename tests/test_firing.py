"""Rule-firing traces (toolkit.runs.firing, fabc simulate --firing).

Reference: the firing strengths of Table 1's rules recomputed here from the run's own timeseries (the FABC inputs
e_x, e~ = e_theta - e_y and their backward differences, as toolkit/designs/fabc.py defines them), with
scikit-fuzzy's trimf for the memberships and min for AND.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import skfuzzy as fuzz

from toolkit.cli import main
from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy import MamdaniSystem, Rule, Term, Tri, Variable
from toolkit.paper.fuzzy_systems import INPUT_TERMS, TABLE1
from toolkit.runs.firing import firing_columns, firing_traces, read_csv, rule_labels, traces_from_columns
from toolkit.runs.rundir import RunDirError, read_run_dir
from toolkit.sim.results import write_run_files
from toolkit.sim.scenario import builtin_scenario, load_scenario
from toolkit.sim.simulation import simulate


def _short(name: str, duration: float):
    sc = load_scenario(builtin_scenario(name))
    return dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=duration))


def _mu(x: np.ndarray, e_max: float) -> dict[str, np.ndarray]:
    e, h = e_max, e_max / 2
    x = np.clip(x, -e, e)
    feet = {"nb": (-e, -e, -h), "ns": (-e, -h, 0.0), "z": (-h, 0.0, h), "ps": (0.0, h, e), "pb": (h, e, e)}
    return {term: fuzz.trimf(x, list(abc)) for term, abc in feet.items()}


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def test_fabc_traces_equal_table1_recomputed_with_scikit_fuzzy():
    sc = _short("case_a", 3.0)
    (tr,) = firing_traces(sc, "fabc")
    run = simulate(sc, "fabc").followers[0]
    T = sc.controller.sample_time
    r = sc.controller.fuzzy
    e_tilde = run["e_theta"] - run["e_y"]
    d_theta = np.concatenate([[0.0], _wrap(np.diff(run["e_theta"])) / T])
    d_tilde = np.concatenate([[0.0], np.diff(e_tilde) / T])
    pairs = {"kappa1": (_mu(run["e_x"], r.e_x_max), _mu(d_theta, r.e_theta_dot_max)),
             "kappa23": (_mu(e_tilde, r.e_tilde_max), _mu(d_tilde, r.e_tilde_dot_max))}
    assert [s.schedule for s in tr.schedules] == ["kappa1", "kappa23"]
    for s in tr.schedules:
        mu_e, mu_d = pairs[s.schedule]
        want = np.array([np.minimum(mu_e[INPUT_TERMS[j]], mu_d[INPUT_TERMS[i]]) for i in range(5) for j in range(5)])
        np.testing.assert_allclose(s.strengths, want, rtol=0, atol=1e-9, err_msg=s.schedule)
        assert s.labels[0] == f"IF {s.system.input_names[0]} IS nb AND {s.system.input_names[1]} IS nb THEN " \
                              f"{s.system.output.name} IS {TABLE1[0][0]}"
    np.testing.assert_array_equal(tr.t, simulate(sc, "fabc").t)


def test_every_follower_gets_its_own_traces():
    sc = _short("case_a", 1.0)
    f = sc.followers[0]
    sc = dataclasses.replace(sc, followers=(f, dataclasses.replace(f, x0=f.x0 + 60.0, y0=f.y0 - 30.0)))
    traces = firing_traces(sc, "fabc")
    assert [t.follower for t in traces] == [0, 1]
    assert not np.array_equal(traces[0].schedules[0].strengths, traces[1].schedules[0].strengths)
    (alone,) = firing_traces(dataclasses.replace(sc, followers=sc.followers[1:]), "fabc")
    np.testing.assert_array_equal(traces[1].schedules[1].strengths, alone.schedules[1].strengths)
    cols = list(firing_columns(traces, traces[0].t))
    assert len(cols) == 50 * len(traces)
    with pytest.raises(ToolkitValueError, match=r"sample times are not the run's \(101 against 100 samples\)"):
        firing_columns(traces, traces[0].t[:-1])
    assert cols[0] == "kappa1.r1_1" and cols[-1] == f"kappa23.r25_{len(traces)}"


def test_rule_labels_show_not_or_and_weights():
    v = Variable("a", -1.0, 1.0, (Term("lo", Tri(-1.0, -1.0, 1.0)), Term("hi", Tri(-1.0, 1.0, 1.0))))
    w = Variable("b", -1.0, 1.0, (Term("lo", Tri(-1.0, -1.0, 1.0)), Term("hi", Tri(-1.0, 1.0, 1.0))))
    out = Variable("y", 0.0, 1.0, (Term("s", Tri(0.0, 0.0, 1.0)), Term("l", Tri(0.0, 1.0, 1.0))))
    system = MamdaniSystem("m", (v, w), out, (
        Rule((("a", "lo"), ("b", "hi")), "s", negated=(False, True), weight=0.5, connective="or"),
        Rule((("a", "hi"),), "l")), 0.5)
    assert rule_labels(system) == ("IF a IS lo OR b IS NOT hi THEN y IS s (weight 0.5)", "IF a IS hi THEN y IS l")


def test_simulate_firing_adds_checked_columns_to_the_timeseries(tmp_path):
    sc_path = tmp_path / "short.toml"
    text = builtin_scenario("case_a").read_text().replace("duration = 60.0", "duration = 2.0")
    sc_path.write_text(text)
    out, plain = tmp_path / "run", tmp_path / "plain"
    assert main(["simulate", str(sc_path), "--firing", "--out", str(out)]) == 0
    assert main(["simulate", str(sc_path), "--out", str(plain)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in plain.iterdir())  # no other file
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    base = (plain / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[:len(base)] == base and header[len(base):] == [f"{s}.r{k}_1" for s in ("kappa1", "kappa23")
                                                                 for k in range(1, 26)]
    rows = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(rows[:, :len(base)], np.loadtxt(plain / "timeseries.csv", delimiter=",",
                                                                  skiprows=1))  # the run's own columns unchanged
    run = read_run_dir(out)
    assert read_run_dir(plain).firing is None
    (tr,) = run.firing
    assert [s.schedule for s in tr.schedules] == ["kappa1", "kappa23"]
    np.testing.assert_array_equal(tr.schedules[1].strengths, rows[:, len(base) + 25:].T)
    raw = (out / "timeseries.csv").read_bytes()
    (out / "timeseries.csv").write_bytes(raw.replace(b"0.", b"1.", 1))
    with pytest.raises(RunDirError, match=r"timeseries\.csv was modified"):
        read_run_dir(out)


def _firing_result():
    """A short FABC run and its metrics (0.1 s: 11 samples)."""
    from toolkit.runs.evaluation import metrics_document

    result = simulate(_short("case_a", 0.1), "fabc")
    return result, metrics_document(result)


def _firing_run(tmp_path, columns: dict[str, tuple[float, ...]]):
    """A short run's folder with the rule columns ``columns`` appended, each its values on the first rows and then
    0.5 (written by write_run_files, so its files are listed as they are)."""
    result, metrics = _firing_result()
    cols = {}
    for name, head in columns.items():
        cols[name] = np.full(result.t.size, 0.5)
        cols[name][: len(head)] = head
    folder = tmp_path / "run"
    folder.mkdir()
    write_run_files(folder, result, metrics, None, cols)
    return folder


@pytest.mark.parametrize(("columns", "message"), [
    ({"k.r1_1": (), "k.r3_1": ()}, r"line 1: schedule k of follower 1 lacks rule columns \(it has 1, 3\)"),
    ({"k.r1_1": (0.5, 1.5)}, r"line 3, column k.r1_1: a firing strength is in \[0, 1\], got 1.5"),
])
def test_bad_rule_columns_are_refused_with_their_line(tmp_path, columns, message):
    with pytest.raises(RunDirError, match=r"timeseries\.csv: " + message):
        read_run_dir(_firing_run(tmp_path, columns))


def test_rule_columns_read_back_and_are_one_per_sample(tmp_path):
    folder = _firing_run(tmp_path, {"k.r1_1": (0.0, 1.0)})
    assert read_run_dir(folder).firing[0].schedules[0].strengths[0, :3].tolist() == [0.0, 1.0, 0.5]
    with pytest.raises(ToolkitValueError, match=r"the firing columns k\.r1_1 are not one value per sample"):
        write_run_files(tmp_path, *_firing_result(), None, {"k.r1_1": np.zeros(3)})
    with pytest.raises(ToolkitValueError, match=r"the firing columns e_x_1 repeat a column of the run"):
        result, metrics = _firing_result()
        write_run_files(tmp_path, result, metrics, None, {"e_x_1": result.t})


def test_simulate_firing_of_a_controller_without_schedules_is_refused(tmp_path, capsys):
    out = tmp_path / "bc"
    assert main(["simulate", "case_a", "--controller", "bc", "--firing", "--out", str(out)]) == 2
    assert "no gain schedule" in capsys.readouterr().err
    assert not out.exists()


def test_the_columns_read_back_exactly():
    sc = _short("case_a", 1.0)
    f = sc.followers[0]
    sc = dataclasses.replace(sc, followers=(f, dataclasses.replace(f, x0=f.x0 + 60.0)))
    traces = firing_traces(sc, "fabc")
    back = traces_from_columns(traces[0].t, firing_columns(traces))
    assert [t.follower for t in back] == [0, 1]
    for a, b in zip(traces, back, strict=True):
        np.testing.assert_array_equal(a.t, b.t)
        assert [s.schedule for s in a.schedules] == [s.schedule for s in b.schedules]
        for sa, sb in zip(a.schedules, b.schedules, strict=True):
            np.testing.assert_array_equal(sa.strengths, sb.strengths)
            assert sb.labels == tuple(f"rule {k}" for k in range(1, 26))


@pytest.mark.parametrize(("text", "message"), [
    ("", "line 1: the header must start with t"),
    ("t,kappa1.r1\n0,0.5\n", "column 'kappa1.r1' is not"),
    ("t,k.r1_1,k.r1_1\n0,0.5,0.5\n", "a column appears twice"),
    ("t,k.r1_1,k.r3_1\n0,0.5,0.5\n", "schedule k of follower 1 lacks rule columns"),
    ("t,k.r1_1\n0,0.5\n0.1,x\n", "line 3: not 2 comma-separated numbers"),
    ("t,k.r1_1\n0,0.5\n0.1,1.5\n", r"line 3, column k.r1_1: a firing strength is in \[0, 1\], got 1.5"),
    ("t,k.r1_1\n0,nan\n", "line 2, column k.r1_1"),
])
def test_a_bad_legacy_firing_csv_is_refused_with_its_line(text, message):
    """The firing.csv of a run folder written before the columns moved into timeseries.csv."""
    with pytest.raises(ToolkitValueError, match=message):
        read_csv(text, "run/firing.csv")


def test_fabc_report_draws_a_runs_traces(tmp_path):
    sc_path = tmp_path / "short.toml"
    sc_path.write_text(builtin_scenario("case_a").read_text().replace("duration = 60.0", "duration = 2.0"))
    run = tmp_path / "run"
    plain = tmp_path / "plain"
    assert main(["simulate", str(sc_path), "--firing", "--out", str(run)]) == 0
    assert main(["simulate", str(sc_path), "--controller", "bc", "--out", str(plain)]) == 0
    out = tmp_path / "r.html"
    assert main(["report", str(run), str(plain), "--out", str(out)]) == 0
    page = out.read_text()
    assert page.count("Rule firing: case_a, FABC") >= 1 and "Rule firing: case_a, BC" not in page
    assert "rules that ever fire" in page


def test_a_run_folder_with_the_older_firing_csv_is_still_read(tmp_path):
    """Before the rule columns moved into timeseries.csv, --firing wrote them to firing.csv, listed in metrics.json."""
    import hashlib
    import json

    folder = _firing_run(tmp_path, {})
    t = read_run_dir(folder).result.t
    text = "t,k.r1_1,k.r2_1\n" + "".join(f"{float(v)!r},0.25,{i / (t.size - 1)!r}\n" for i, v in enumerate(t))
    (folder / "firing.csv").write_text(text)
    doc = json.loads((folder / "metrics.json").read_text())
    doc["files"]["firing.csv"] = {"sha256": hashlib.sha256(text.encode()).hexdigest(), "bytes": len(text)}
    (folder / "metrics.json").write_text(json.dumps(doc))
    (tr,) = read_run_dir(folder).firing
    np.testing.assert_array_equal(tr.t, t)
    np.testing.assert_array_equal(tr.schedules[0].strengths[1], [i / (t.size - 1) for i in range(t.size)])
    (folder / "firing.csv").write_text(text.replace("0.25", "2.5", 1))
    with pytest.raises(RunDirError, match=r"firing\.csv"):
        read_run_dir(folder)
