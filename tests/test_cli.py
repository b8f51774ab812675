"""``fabc check``: the paper's derivations, exit status and JSON."""

from __future__ import annotations

import json
import textwrap

from toolkit.cli import main


def test_check_all_derivations_json(paper_check):
    code, out = paper_check  # `fabc check --json --no-write` from the repository root (tests/conftest.py)
    assert code == 0 and out["ok"]
    claims = {c["id"]: c for c in out["claims"]}
    # Theorem 1 from the derived dynamics, not from the printed Eq. (12)
    assert claims["eq-25"]["status"] == "verified"
    assert claims["theorem-1"]["status"] == "verified"
    assert claims["fabc-nd"]["status"] == "verified"
    found = {e["equation"] for e in out["errata"]}
    # The errata found by hand-deriving the paper (see the issue notes): every one must be reported.
    assert {"(2)", "(3)", "(9)", "(11)", "(12)", "(13)", "(16)", "(17)", "(26)", "(33)", "(35)"} <= found
    # Equations that are right as printed must not be reported.
    assert not found & {"(1)", "(7)", "(8)", "(18)", "(20)", "(21)", "(22)", "(23)", "(25)", "(32)", "(34)"}
    assert all(e["counterexample"] is not None for e in out["errata"])
    # every verdict names the kernel's certificate and the exact quantified statement
    for c in out["claims"]:
        assert c["statement"] and (c["certificate"] or c["status"] not in ("verified", "refuted", "erratum"))
    # the paper's Theorem 1 under the printed law, and Eq. (25) for arbitrary fuzzy gains: stated as asserted,
    # refuted as expected (a counterexample the kernel confirmed)
    # the fuzzy gains' bounds from the defuzzifier's own formulas, and FABC's exponential rate from them (issue 10)
    for cid in ("centroid-above-a", "centroid-below-b", "fabc-v2-upper", "fabc-rate", "fabc-rate-case-a"):
        assert claims[cid]["status"] == "verified", cid
    assert claims["fabc-kappa-zero"]["status"] == "refuted" and claims["fabc-kappa-zero"]["expected"] == "refuted"
    for cid in ("theorem-1-printed-law", "fabc-eq25-arbitrary-gains"):
        assert claims[cid]["status"] == "refuted" and claims[cid]["expected"] == "refuted"
        assert claims[cid]["counterexample_exact"] and claims[cid]["enclosure"]


def test_refuted_claim_fails_the_check(tmp_path, capsys):
    p = tmp_path / "false.py"
    p.write_text(textwrap.dedent("""\
        from toolkit.proof import Proof
        pf = Proof("false")
        x, y = pf.states("x y")
        pf.sign("wrong", x**2 - y**2, "positive semidefinite")
        """))
    code = main(["check", str(p), "--json", "--no-write"])
    out = json.loads(capsys.readouterr().out)
    assert code == 1 and not out["ok"]
    (claim,) = out["claims"]
    assert claim["status"] == "refuted"
    assert claim["counterexample"]["x"] ** 2 - claim["counterexample"]["y"] ** 2 < 0


def test_erratum_alone_is_not_a_failure(tmp_path, capsys):
    p = tmp_path / "paper.py"
    p.write_text(textwrap.dedent("""\
        from toolkit.proof import Proof
        pf = Proof("paper")
        (x,) = pf.states("x")
        pf.printed("(1)", 2 * x, x + x + 1, note="off by one")
        """))
    code = main(["check", str(p), "--no-write"])
    text = capsys.readouterr().out
    assert code == 0 and "off by one" in text and "erratum" in text


def test_missing_path_is_a_clear_error(tmp_path, capsys):
    assert main(["check", str(tmp_path / "nope.py")]) == 2
    assert "no such proof file or folder" in capsys.readouterr().out


def test_simulate_writes_timeseries_and_metrics(tmp_path, capsys):
    import csv
    import json as js

    out = tmp_path / "run"
    assert main(["simulate", "case_a", "--controller", "bc", "--out", str(out)]) == 0
    with open(out / "timeseries.csv") as fh:
        header = next(csv.reader(fh))
    assert header[0] == "t"
    for col in ("x_leader", "theta_leader", "x_1", "v_1", "omega_1", "wheel_left_1", "wheel_right_1", "e_x_1",
                "e_y_1", "e_theta_1", "k1_1", "k2_1", "k3_1", "l_1", "alpha_1"):
        assert col in header
    metrics = js.loads((out / "metrics.json").read_text())
    m = metrics["followers"]["follower_1"]
    assert round(m["peak_wheel_left_rad_s"], 1) == -14.4 and round(m["peak_wheel_right_rad_s"]) == 28
    assert metrics["info"]["controller"] == "bc" and metrics["info"]["scenario_sha256"]


def test_simulate_bad_scenario_is_one_clear_error_and_writes_nothing(tmp_path, capsys):
    from toolkit.sim.scenario import builtin_scenario

    bad = tmp_path / "bad.toml"
    bad.write_text(builtin_scenario("case_a").read_text().replace("k2 = 3.0", "k2 = -3.0"))
    out = tmp_path / "run"
    assert main(["simulate", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "controller.k2 = -3.0: must be > 0" in err and "Traceback" not in err
    assert not out.exists()


def test_simulate_diverging_run_writes_nothing(tmp_path, capsys):
    from toolkit.sim.scenario import builtin_scenario

    src = builtin_scenario("case_a").read_text().replace('l = "80*sin(0.2*t) + 300"', 'l = "exp(t/3)"')
    bad = tmp_path / "runaway.toml"
    bad.write_text(src)
    out = tmp_path / "run"
    assert main(["simulate", str(bad), "--controller", "bc", "--out", str(out)]) == 4  # the computation failed
    assert "diverged" in capsys.readouterr().err
    assert not (out / "timeseries.csv").exists() and not (out / "metrics.json").exists()


def test_compare_prints_table3_with_the_paper(capsys):
    assert main(["compare", "case_a"]) == 0
    text = capsys.readouterr().out
    assert "-14.41" in text and "28.01" in text and "paper BC" in text and "-8.0" in text


def test_codegen_writes_compiles_and_loads(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["codegen", "--controller", "bc", "--out", str(out)]) == 0
    for name in ("bc_step.c", "bc_step.h", "bc_step_main.c", "libbc_step.so", "bc_step_main", "bc_follower.c",
                 "bc_follower.h", "bc_follower_demo.c", "bc_follower_demo"):
        assert (out / name).exists(), name
    err = capsys.readouterr().err.replace("\n", " ")
    assert "loaded bc_controller_step back" in err and "C and Python agree on" in err
    mtime = (out / "libbc_step.so").stat().st_mtime_ns
    assert main(["codegen", "--controller", "bc", "--out", str(out)]) == 0
    assert (out / "libbc_step.so").stat().st_mtime_ns == mtime  # unchanged inputs: no rebuild
    # single precision into the same folder: the double-precision example is not left beside the float sources
    (out / "unrelated.txt").write_text("left by an earlier run")
    assert main(["codegen", "--controller", "bc", "--precision", "single", "--out", str(out)]) == 0
    assert not (out / "bc_step_main").exists() and not (out / "unrelated.txt").exists()
    assert "#define casadi_real float" in (out / "bc_step.c").read_text() and (out / "bc_follower_demo").is_file()


def test_codegen_without_a_compiler_keeps_the_sources(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    out = tmp_path / "c"
    assert main(["codegen", "--controller", "fabc", "--out", str(out)]) == 3
    assert "not compiled" in capsys.readouterr().err
    assert (out / "fabc_step.c").exists() and (out / "fabc_follower.c").exists()
    assert not (out / "libfabc_step.so").exists()


def test_sweep_writes_runs_and_summary(tmp_path, capsys, monkeypatch):
    import csv
    import json as js

    monkeypatch.setenv("FABC_CACHE_DIR", str(tmp_path / "cache"))
    out = tmp_path / "sweep"
    assert main(["sweep", "case_a", "--runs", "6", "--seed", "1", "--controller", "bc", "--workers", "1",
                 "--out", str(out)]) == 0
    with open(out / "runs.csv") as fh:
        rows = list(csv.DictReader(fh))
    summary = js.loads((out / "summary.json").read_text())
    assert len(rows) == 6 and summary["runs"] == 6 and summary["success_rate"] == 1.0
    assert {"x0", "y0", "theta0", "k1", "success", "peak_wheel_left_rad_s"} <= set(rows[0])


def test_reproduce_writes_html_and_pdf_with_table3(tmp_path, monkeypatch, capsys):
    """The README's main job, end to end (about 45 s); off a terminal it says each phase as it begins, with the time
    since it started (issue 36, item 4), and its last lines whole (not a display's frame cut to 80 columns)."""
    import re
    import shutil
    import subprocess
    from pathlib import Path

    monkeypatch.setenv("FABC_CACHE_DIR", str(tmp_path / "cache"))
    out = tmp_path / "reports"
    assert main(["reproduce", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    phases = [m[1] for m in map(re.compile(r"\[\d+\.\d s\] (.*)$").match, err.splitlines()) if m]
    runs = sorted(p.relative_to(out / "runs").parent for p in (out / "runs").glob("*/*/metrics.json"))
    # a line for each run it wrote, and for the check, and its end
    assert sorted(Path(p.split()[1]) / p.split()[3] for p in phases if p.startswith("simulating ")) == runs
    assert phases[0].startswith("proof check") and any(p.startswith("proof check done: ") for p in phases)
    assert "━" not in err and f"wrote {out / 'paper-reproduction.html'} and {out / 'paper-reproduction.pdf'}" in err
    html, pdf = out / "paper-reproduction.html", out / "paper-reproduction.pdf"
    assert html.stat().st_size > 100_000 and pdf.read_bytes().startswith(b"%PDF")
    page = html.read_text()
    assert "FABC&#39;s fuzzy systems: membership functions, control surfaces and rule coverage" in page
    assert "Boxes of the input universe where every rule fires below the threshold" in page
    metrics = json.loads((out / "runs" / "case_a" / "bc" / "metrics.json").read_text())
    peak = metrics["followers"]["follower_1"]["peak_wheel_left_rad_s"]
    assert f"{peak:.2f}" in html.read_text()
    if shutil.which("pdftotext"):
        text = subprocess.run(["pdftotext", str(pdf), "-"], capture_output=True, text=True, check=True).stdout
        assert f"{peak:.2f}" in text and "-14.4" in text and "13.8" in text
        # the referee's page limits (issue 35): at most 30 pages with the appendices, the main text at most 12 (the
        # pages before the one the appendices start on, with Appendix A)
        pages = text.split("\f")[:-1]
        first_appendix = next(k for k, p in enumerate(pages) if "Appendix A. Every claim and its verdict" in p)
        assert len(pages) <= 30 and first_appendix <= 12, (len(pages), first_appendix)


def test_reproduces_check_process_names_a_check_that_gave_no_document(tmp_path):
    """fabc reproduce runs the check in a child process; one that ends without its JSON document (here: no such
    folder, exit code 2) is an error that says so, with the child's own message."""
    import pytest

    from toolkit.cli import _check_process
    from toolkit.core.errors import ToolkitRuntimeError

    with _check_process(tmp_path / "no-such-folder") as result, \
            pytest.raises(ToolkitRuntimeError, match=r"(?s)exit code 2 and gave no JSON document.*no-such-folder"):
        result()


def test_an_interrupt_inside_an_extensions_import_is_an_interruption(tmp_path, capsys, monkeypatch):
    """Ctrl-C while a C extension initialises surfaces as its ImportError raised from the KeyboardInterrupt (seen
    with matplotlib's _image during fabc reproduce): the command ends as interrupted, in one line, not a traceback."""
    import toolkit.cli as cli

    def interrupted_import(args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise ImportError("initialization failed") from exc

    monkeypatch.setattr(cli, "_run_reproduce", interrupted_import)
    assert main(["reproduce", "--out", str(tmp_path / "out")]) == cli.EXIT_SIGINT
    err = capsys.readouterr().err
    assert "interrupted; nothing was written to" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()

    def plain_error(args):
        raise ImportError("no such module")

    monkeypatch.setattr(cli, "_run_reproduce", plain_error)
    import pytest

    with pytest.raises(ImportError, match="no such module"):
        main(["reproduce", "--out", str(tmp_path / "out")])


def test_report_from_runs(tmp_path, capsys):
    for kind in ("bc", "fabc"):
        assert main(["simulate", "case_a", "--controller", kind, "--engine", "numpy", "--out",
                     str(tmp_path / kind)]) == 0
    out = tmp_path / "cmp.html"
    assert main(["report", str(tmp_path / "bc"), str(tmp_path / "fabc"), "--out", str(out)]) == 0
    assert "FABC" in out.read_text() and "data:image/svg+xml;base64" in out.read_text()
    assert main(["report", str(tmp_path / "bc"), "--out", str(tmp_path / "cmp.docx")]) == 2
    assert not (tmp_path / "cmp.docx").exists()


def test_report_pdf_engine_is_chosen_and_named(tmp_path, capsys, monkeypatch):
    import pytest

    pytest.importorskip("weasyprint")
    run = tmp_path / "bc"
    assert main(["simulate", "case_a", "--controller", "bc", "--engine", "numpy", "--out", str(run)]) == 0
    capsys.readouterr()
    out = tmp_path / "cmp.pdf"
    assert main(["report", str(run), "--out", str(out), "--pdf-engine", "weasyprint"]) == 0
    assert out.read_bytes().startswith(b"%PDF-")
    assert f"wrote {out} (PDF by weasyprint)" in " ".join(capsys.readouterr().err.split())
    # asked for Chromium where there is none: a clear error, and no file written
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    missing = tmp_path / "none.pdf"
    assert main(["report", str(run), "--out", str(missing), "--pdf-engine", "chromium"]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "pdf engine 'chromium': no Chromium found on PATH" in err and not missing.exists()
    with pytest.raises(SystemExit):
        main(["report", str(run), "--out", str(missing), "--pdf-engine", "prince"])
    assert "invalid choice: 'prince'" in capsys.readouterr().err


def test_every_option_and_argument_of_every_command_has_help():
    """``fabc CMD --help`` explains each option and argument (issue 36: some had none)."""
    import argparse

    from toolkit.cli import build_parser

    missing = []

    def walk(parser: argparse.ArgumentParser, path: str) -> None:
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, f"{path} {name}")
            elif not isinstance(action, argparse._HelpAction | argparse._VersionAction) and not action.help:
                missing.append(f"{path} {'/'.join(action.option_strings) or action.dest}")

    walk(build_parser(), "fabc")
    assert missing == []


def test_reproduce_stops_soon_after_its_check_fails(tmp_path):
    """A check that fails at once (here: an empty ./derivations, no proof files) ends ``fabc reproduce`` at its next
    step, not after every simulation and figure (it used to work for about 230 s first); nothing is written."""
    import subprocess
    import sys
    import time

    (tmp_path / "derivations").mkdir()
    began = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "toolkit.cli", "reproduce", "--out", "out"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    elapsed = time.monotonic() - began
    assert proc.returncode not in (0, 1), proc.stderr[-2000:]
    assert "no proof files found" in proc.stderr and "gave no JSON document" in proc.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
    # the whole reproduction takes over a minute; stopping at the next step takes a few seconds (generous bound:
    # not a speed target, the difference between stopping and not)
    assert elapsed < 60, elapsed


def test_check_prints_its_progress_off_a_terminal():
    """Off a terminal (a log, CI) ``fabc check`` says what it starts and a line per file as each is judged, on
    standard error; standard output keeps the table (or the JSON) alone."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    files = [str(root / "derivations" / "01_kinematics_formation.py"), str(root / "derivations" / "kanayama_1990.py")]
    proc = subprocess.run([sys.executable, "-m", "toolkit.cli", "check", "--json", "--no-write", *files],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    import re

    lines = [re.match(r"\[(\d+\.\d) s\] (.*)$", line) for line in proc.stderr.splitlines()]
    assert all(lines), proc.stderr  # each line with the time since the command started
    assert lines[0][2] == "checking 2 files (2 at a time)"
    judged = [re.match(r"(\S+) \((\d)/2\): ", m[2]) for m in lines[1:]]
    assert sorted(j[1] for j in judged) == ["01_kinematics_formation.py", "kanayama_1990.py"]
    assert [j[2] for j in judged] == ["1", "2"]
    assert [float(m[1]) for m in lines] == sorted(float(m[1]) for m in lines)
    assert len(json.loads(proc.stdout)["claims"]) == 11
