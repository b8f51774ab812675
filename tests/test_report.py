"""The report (toolkit.report): inputs, the self-contained HTML in a real headless Chromium, the PDF, atomicity.

Chromium is driven over the DevTools protocol on a pipe (``--remote-debugging-pipe``: JSON messages separated by NUL
bytes on file descriptors 3 and 4), so no port is opened and no websocket library is needed.  The page's console
messages, uncaught exceptions, browser log entries and network requests are collected while it loads; a page that
logs an error on purpose checks that the collection works.  Without Chromium (or poppler-utils / WeasyPrint for the
PDF) these tests are skipped, unless the environment variable CI is set: there they fail.
"""

from __future__ import annotations

import base64
import dataclasses
import datetime as dt
import io
import json
import logging
import os
import re
import shutil
import subprocess
import warnings
import xml.etree.ElementTree as ET
from html.parser import HTMLParser
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from devtools import Chromium
from needs import require as _require

from toolkit.proof.claims import ClaimResult, Erratum, Status
from toolkit.report import (
    ExtraSection,
    ReportFigure,
    ReportTable,
    load_inputs,
    provenance,
    render_html,
    run_sections,
    summary,
    write_report,
)
from toolkit.report.mathsvg import render_latex
from toolkit.report.pdf import find_chromium
from toolkit.runs.evaluation import metrics_document
from toolkit.runs.rundir import RunDirError
from toolkit.sim.results import write_run
from toolkit.sim.scenario import builtin_scenario, load_scenario
from toolkit.sim.simulation import simulate

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
POPPLER = shutil.which("pdftoppm") and shutil.which("pdftotext") and shutil.which("pdfinfo")


def _weasyprint_available() -> bool:
    try:
        import weasyprint  # noqa: F401
    except (ImportError, OSError):
        return False
    return True


# Paper values of Table 3 (Nourizadeh et al., case A), as printed.
PAPER = {"left": ("-14.4", "-8.0", "44"), "right": ("28.0", "13.8", "51")}


# --------------------------------------------------------------------------------------------------
# Inputs made here: short runs of both paper scenarios, and a check payload of real claim objects
# --------------------------------------------------------------------------------------------------


def _short(name: str, duration: float):
    sc = load_scenario(builtin_scenario(name))
    return dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=duration))


@pytest.fixture(scope="session")
def run_dirs(tmp_path_factory) -> list[Path]:
    root = tmp_path_factory.mktemp("runs")
    dirs = []
    for name, duration in (("case_a", 5.0), ("case_b", 2.0)):
        sc = _short(name, duration)
        for kind in ("bc", "fabc"):
            result = simulate(sc.with_controller(kind), kind)
            write_run(root / name / kind, result, metrics_document(result), scenario_text=sc.source_text)
            dirs.append(root / name / kind)
    return dirs


BROKEN_LATEX = r"\frac{x_{f}}{"
#: A word longer than any column of an A4 page: it must wrap inside its cell, in the HTML and in the PDF.
LONG_TOKEN = "sha256:" + "0123456789abcdef" * 12
AS_PRINTED = r"\dot{x} = l \sin\gamma + \dot\theta_f"


def _eq12() -> tuple[sp.Matrix, sp.Matrix]:
    """A made-up erratum, printed and derived, as column vectors."""
    t, gamma, c = sp.symbols("t gamma c")
    l_, theta = sp.Function("l")(t), sp.Function("theta_f")(t)
    printed = sp.Matrix([l_ * sp.sin(gamma) + sp.Derivative(theta, t), sp.Rational(1, 2) - c])
    derived = sp.Matrix([-l_ * sp.sin(gamma) + sp.Derivative(theta, t) / c, sp.Rational(1, 2)])
    return printed, derived


@pytest.fixture(scope="session")
def check() -> dict:
    printed, derived = _eq12()
    claims = [
        ClaimResult("kinematics", "Kinematics of the point ahead of the axle", "printed", Status.VERIFIED,
                    "expansion", "/x/derivations/01_kinematics.py", 27, own=False),
        ClaimResult("v2-negative", "dV2/dt <= 0 along the closed loop", "sign", Status.VERIFIED, "SOS",
                    "/x/derivations/03_backstepping.py", 88),
        ClaimResult("eq-12", "Eq. (12) <as printed>", "printed", Status.ERRATUM, "substitution",
                    "/x/derivations/02_error_dynamics.py", 40, counterexample={"c": 0.5, "gamma": 1.25},
                    value_at_counterexample=-0.75, own=False),
    ]
    errata = [
        Erratum("(12)", "printed", "derived", sp.latex(printed), sp.latex(derived),
                "subscript: -c omega_l must be -c omega_f", "/x/derivations/02_error_dynamics.py",
                {"c": 0.5, "gamma": 1.25}, as_printed_latex=AS_PRINTED, derived_paper_latex=sp.latex(derived),
                residual=str(sp.simplify(printed - derived)), residual_latex=sp.latex(sp.simplify(printed - derived))),
        Erratum("(99)", "broken", "broken", BROKEN_LATEX, sp.latex(sp.Symbol("e_x") ** 2),
                f"an erratum whose printed LaTeX cannot be parsed, with a token no line can hold: {LONG_TOKEN}",
                "/x/derivations/09.py"),
    ]
    return {"ok": True, "files": [{"path": "/x/derivations/01_kinematics.py", "error": None, "seconds": 0.25},
                                  {"path": f"/x/{LONG_TOKEN}/02.py", "error": f"ImportError: {LONG_TOKEN}",
                                   "seconds": 0.5}],
            "claims": [c.to_json() for c in claims], "errata": [e.to_json() for e in errata]}


@pytest.fixture(scope="session")
def extra() -> ExtraSection:
    return ExtraSection("Code generation <benchmark>", ("Generated C runs in <1 us & compiles.",),
                        (ReportTable("Timings", ("target", "ns per call"), (("C", 55.0), ("CasADi", 45000.0))),),
                        (ReportFigure("A blank figure", base64.b64encode(
                            b'<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"/>').decode()),))


@pytest.fixture(scope="session")
def inputs(run_dirs, check, extra):
    return load_inputs(run_dirs, check, "Test report", extra_sections=[extra])


@pytest.fixture(scope="session")
def html(inputs) -> str:
    return render_html(inputs)


class _Page(HTMLParser):
    """The parts of a report page the tests look at: per ``<section id>`` its text and its ``<img>``s."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.section = "top"
        self.text: dict[str, list[str]] = {"top": []}
        self.imgs: dict[str, list[dict[str, str | None]]] = {"top": []}
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.style = ""
        self._in_style = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append((tag, a))
        if tag == "section":
            self.section = a.get("id") or "?"
            self.text.setdefault(self.section, [])
            self.imgs.setdefault(self.section, [])
        elif tag == "img":
            self.imgs[self.section].append(a)
        self._in_style = tag == "style"

    def handle_endtag(self, tag):
        self._in_style = False

    def handle_data(self, data):
        if self._in_style:
            self.style += data
        else:
            self.text[self.section].append(data)

    def section_text(self, section: str) -> str:
        return " ".join(" ".join(self.text[section]).split())


@pytest.fixture(scope="session")
def page(html) -> _Page:
    parsed = _Page()
    parsed.feed(html)
    return parsed


def _metrics(run_dir: Path) -> dict:
    return json.loads((run_dir / "metrics.json").read_text(encoding="utf-8"))["followers"]["follower_1"]


def _table3_expected(run_dirs: list[Path], scenario: str) -> dict[str, tuple[str, str, str]]:
    """Table 3 cells of a scenario from its metrics.json files: peaks with 2 decimals, decrease with 1."""
    bc = _metrics(next(d for d in run_dirs if d.parent.name == scenario and d.name == "bc"))
    fabc = _metrics(next(d for d in run_dirs if d.parent.name == scenario and d.name == "fabc"))
    out = {}
    for wheel in ("left", "right"):
        b, f = bc[f"peak_wheel_{wheel}_rad_s"], fabc[f"peak_wheel_{wheel}_rad_s"]
        out[wheel] = (f"{b:.2f}", f"{f:.2f}", f"{100 * (1 - abs(f) / abs(b)):.1f}")
    return out


# --------------------------------------------------------------------------------------------------
# Inputs and provenance
# --------------------------------------------------------------------------------------------------


def test_runs_are_grouped_by_scenario_and_labelled_by_controller(inputs, run_dirs):
    assert set(inputs.runs) == {"case_a", "case_b"}
    for scenario, runs in inputs.runs.items():
        assert set(runs) == {"BC", "FABC"}
        for label, (result, doc) in runs.items():
            assert result.info["scenario"] == scenario
            assert result.info["controller"] == label.lower()
            assert doc["followers"]["follower_1"] == _metrics(run_dirs[0].parent.parent / scenario / label.lower())
    with pytest.raises(dataclasses.FrozenInstanceError):
        inputs.title = "changed"  # type: ignore[misc]


def test_runs_of_the_same_scenario_and_controller_get_distinct_labels(run_dirs, tmp_path):
    fabc = next(d for d in run_dirs if d.parent.name == "case_a" and d.name == "fabc")
    for folder in ("fast", "slow", "a/fabc", "b/fabc"):
        shutil.copytree(fabc, tmp_path / folder)
    by_name = load_inputs([tmp_path / "fast", tmp_path / "slow"], None, "t")
    assert set(by_name.runs["case_a"]) == {"FABC (fast)", "FABC (slow)"}
    by_parent = load_inputs([tmp_path / "a" / "fabc", tmp_path / "b" / "fabc", tmp_path / "fast"], None, "t")
    assert set(by_parent.runs["case_a"]) == {"FABC (a/fabc)", "FABC (b/fabc)", "FABC (fast)"}


def test_load_inputs_refuses_nothing_and_missing_folders(tmp_path):
    with pytest.raises(ValueError, match="at least one"):
        load_inputs([], None, "t")
    with pytest.raises(RunDirError, match="nowhere: no such run folder"):
        load_inputs([tmp_path / "nowhere"], None, "t")


def test_provenance_records_versions_commit_date_and_scenario_hashes(inputs, run_dirs):
    prov = inputs.provenance
    assert prov["toolkit_version"] == metadata.version("fabc-toolkit")
    for name in ("sympy", "numpy", "scipy", "casadi", "control", "scikit-fuzzy", "matplotlib", "jinja2"):
        assert prov["packages"][name] == metadata.version(name)
    assert prov["git_commit"] is None or re.fullmatch(r"[0-9a-f]{40}", prov["git_commit"])
    date = dt.datetime.fromisoformat(prov["date_utc"])
    assert date.utcoffset() == dt.timedelta(0)
    assert abs((dt.datetime.now(dt.UTC) - date).total_seconds()) < 3600
    hashes = {f["scenario"]: f["sha256"] for f in prov["scenario_files"]}
    for d in run_dirs:
        info = json.loads((d / "metrics.json").read_text(encoding="utf-8"))["info"]
        assert hashes[info["scenario"]] == info["scenario_sha256"]
    assert {r["folder"] for r in prov["runs"]} == {str(d.resolve()) for d in run_dirs}
    json.dumps(prov, allow_nan=False)


def test_provenance_without_git(monkeypatch):
    monkeypatch.setenv("PATH", "")
    prov = provenance()
    assert prov["git_commit"] is None and prov["git_dirty"] is None
    assert prov["scenario_files"] == []


# --------------------------------------------------------------------------------------------------
# Mathematics
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("latex", [
    r"\left[\begin{matrix}- c \cos{\left(\theta_{f}{\left(t \right)} \right)}\\\frac{1}{2} - c\end{matrix}\right]",
    r"\frac{\dot{\alpha} l \cos{\left(\gamma \right)} + e_{\theta} \kappa_{3}}{c}",
    r"\dot{x}_{f} + \sin{\left(\gamma \right)}",
    r"\frac{d}{d t} \kappa_{3}{\left(t \right)}",
])
def test_sympy_latex_renders_to_svg_the_size_ziamath_gives_it(latex):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # ziamath's use of importlib.resources.path
        import ziamath

    r = render_latex(latex)
    assert r.ok and r.error is None
    root = ET.fromstring(base64.b64decode(r.svg_base64))
    assert root.tag.endswith("svg") and len(list(root.iter("{http://www.w3.org/2000/svg}path"))) > 0
    # the rows spliced for speed lay out as ziamath lays out the unchanged LaTeX
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # ziamath's use of importlib.resources.path
        width, height = ziamath.Latex(latex, size=15).getsize()
    assert r.width_px == pytest.approx(width, rel=0.05) and r.height_px == pytest.approx(height, rel=0.05)


@pytest.mark.parametrize("latex", [BROKEN_LATEX, r"\nosuchmacro{x}", "", r"\begin{matrix}1"])
def test_latex_that_cannot_be_rendered_gives_a_reason_not_an_exception(latex):
    r = render_latex(latex)
    assert not r.ok and r.svg_base64 is None and r.error


# --------------------------------------------------------------------------------------------------
# HTML
# --------------------------------------------------------------------------------------------------


def test_html_has_no_external_resource_and_no_script(page, html):
    assert not [t for t, _ in page.tags if t in ("script", "link", "iframe", "object", "embed", "base")]
    for tag, attrs in page.tags:
        for name in ("src", "href", "srcset", "poster", "data", "action"):
            value = attrs.get(name)
            if value is None:
                continue
            if name == "href":
                assert value.startswith("#"), f"<{tag} href={value[:60]!r}>"
            else:
                assert value.startswith("data:image/svg+xml;base64,"), f"<{tag} {name}={value[:60]!r}>"
    assert "url(" not in page.style and "@import" not in page.style
    assert not re.search(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", html, re.IGNORECASE)


def test_every_embedded_image_is_an_svg_document(page):
    imgs = [a for section in page.imgs.values() for a in section]
    assert imgs
    for a in imgs:
        root = ET.fromstring(base64.b64decode(a["src"].split(",", 1)[1]))
        assert root.tag == "{http://www.w3.org/2000/svg}svg"


def test_each_scenario_has_the_papers_figures(page):
    a, b = page.section_text("scenario-case_a"), page.section_text("scenario-case_b")
    for fig in ("Fig. 6", "Fig. 7", "Fig. 8", "Fig. 9"):
        assert f"Paper {fig}." in a
    for fig in ("Fig. 10", "Fig. 11 (left)", "Fig. 11 (right)", "Fig. 12 (left)", "Fig. 12 (right)", "Fig. 13",
                "Fig. 14"):
        assert f"Paper {fig}." in b
    # the scenario's section holds the paper's figures (4 for case A, 7 for case B); the figures the paper does not
    # have are in Appendix E, with a line in the section that says so
    for section, n in (("scenario-case_a", 4), ("scenario-case_b", 7)):
        plots_ = [i for i in page.imgs[section] if i.get("class") == "plot"]
        assert len(plots_) == n
        assert all(i["alt"].startswith("Trajectories") or "(not" not in i["alt"] for i in plots_)
        assert "Appendix E" in page.section_text(section)
    further = page.section_text("further-figures")
    for caption in ("Tracking errors (not shown in the paper for case A)",
                    "Angular velocities of the follower's wheels (not a figure of the paper for case B)"):
        assert caption in further


def _wheel(run_dir: Path, wheel: str) -> tuple[np.ndarray, np.ndarray]:
    """``t`` and the wheel's speed of follower 1, read from the run's timeseries.csv (not from the report)."""
    import csv

    with (run_dir / "timeseries.csv").open(encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    head = rows[0]
    data = np.array(rows[1:], dtype=float)
    return data[:, head.index("t")], data[:, head.index(f"wheel_{wheel}_1")]


def test_table3_beside_the_paper_for_case_a_only(page, run_dirs):
    a, b = page.section_text("scenario-case_a"), page.section_text("scenario-case_b")
    for scenario, text in (("case_a", a), ("case_b", b)):
        for wheel, (bc, fabc, dec) in _table3_expected(run_dirs, scenario).items():
            # the pair line keeps the paper's layout: BC, FABC, decrease
            assert re.search(rf"{wheel} wheel {re.escape(bc)} {re.escape(fabc)} {re.escape(dec)}\b", text), wheel
    for wheel, (bc, fabc, pct) in PAPER.items():
        ours_bc, ours_fabc, ours_dec = _table3_expected(run_dirs, "case_a")[wheel]
        # one row per run: signed peak, min, max, decrease, source, the paper's value and decrease
        assert re.search(rf"BC {wheel} wheel {re.escape(ours_bc)} \S+ \S+ — fitted {re.escape(bc)} —", a), wheel
        assert re.search(rf"FABC {wheel} wheel {re.escape(ours_fabc)} \S+ \S+ {re.escape(ours_dec)} prediction "
                         rf"{re.escape(fabc)} {pct}\b", a), wheel
    assert "paper decrease" in a and "paper decrease" not in b


def test_peaks_are_reported_as_min_and_max_whole_and_at_start_up(page, run_dirs):
    """Min and max separately, over the run and over t < 2 s, against numpy on the run's own CSV."""
    text = page.section_text("scenario-case_a")
    for d in (x for x in run_dirs if x.parent.name == "case_a"):
        label = d.name.upper()
        for wheel in ("left", "right"):
            t, x = _wheel(d, wheel)
            start = x[(t - t[0]) < 2.0]
            k_min, k_max = int(np.argmin(x)), int(np.argmax(x))
            row = (f"{label} 1 {wheel} {x.min():.2f} {t[k_min] - t[0]:.3g} {x.max():.2f} {t[k_max] - t[0]:.3g} "
                   f"{start.min():.2f} {start.max():.2f}")
            assert row in text, row


def test_metrics_appendix_names_each_metric_and_its_key(page, run_dirs):
    text = page.section_text("metrics")
    bc = _metrics(next(d for d in run_dirs if d.parent.name == "case_a" and d.name == "bc"))
    fabc = _metrics(next(d for d in run_dirs if d.parent.name == "case_a" and d.name == "fabc"))
    for human, key in (("largest |v|", "peak_abs_v"), ("control effort", "control_effort"),
                       ("total variation of ω", "total_variation_omega")):
        # the unit, or the scenarios' units side by side ("mm/s / m/s") where one table holds both
        assert re.search(rf"{re.escape(human)} \S+(?: / \S+)* {re.escape(f'{bc[key]:.4g}')} "
                         rf"{re.escape(f'{fabc[key]:.4g}')} .*? {key}\b", text), key
    iae_bc, iae_fabc = f"{bc['iae']['e_x']:.4g}", f"{fabc['iae']['e_x']:.4g}"
    assert re.search(rf"IAE \(e_x\) mm·s(?: / \S+)* {re.escape(iae_bc)} {re.escape(iae_fabc)}", text)
    assert "iae.e_x" in text


def test_proof_section_lists_every_claim_with_its_verdict(page, check):
    # the fixture's two errata are errors of their own: 2 refuted, 2 distinct
    assert "passed" in page.section_text("proof") and "2 refuted (2 distinct" in page.section_text("proof")
    text = page.section_text("claims")
    for c in check["claims"]:
        assert re.search(re.escape(c["label"]) + r".*?" + c["status"], text)
    assert "counterexample: c = 0.5, gamma = 1.25" in text


def test_errata_show_printed_and_derived_as_mathematics_with_a_fallback(page, check, html):
    text = page.section_text("errata")
    alts = [i["alt"] for i in page.imgs["errata"] if i.get("class") == "math"]
    first, second = check["errata"]
    # (12): the paper's equation as printed, then each row of the derivation and of the residual on its own
    # (a column vector split by rows, so that no row shrinks); the SymPy transcription only as LaTeX source
    printed, derived = _eq12()
    rows = [sp.latex(x) for x in sp.simplify(printed - derived)]
    assert AS_PRINTED in alts and all(r in alts for r in rows)
    assert first["printed_latex"] not in alts and first["printed_latex"] in text  # the source, in <details>
    assert sum(a not in (AS_PRINTED, *rows) for a in alts) >= 2  # the derived rows
    # (99) has no transcription of the paper: its printed LaTeX is broken, shown as source with a reason
    assert second["derived_latex"] in alts
    assert "could not be rendered" in text and BROKEN_LATEX in text
    for e in check["errata"]:
        assert f"Eq. {e['equation']}" in text and e["note"] in text
    summary_rows = page.section_text("proof")
    assert all(f"Eq. {e['equation']}" in summary_rows for e in check["errata"])


def test_assumptions_come_from_the_runs_and_the_scenario_file(page):
    text = page.section_text("assumptions")
    case_a = load_scenario(builtin_scenario("case_a"))
    fuzzy = case_a.controller.fuzzy
    assert f"e_tilde_dot_max {fuzzy.e_tilde_dot_max:.4g}" in text
    assert f"k1 range [{fuzzy.k1_min:g}, {fuzzy.k1_max:g}]" in text
    assert f"half axle {case_a.robot.half_axle:g} mm" in text
    assert "LEADER_AXLE_CENTRE" in text or "convention" in text
    assert "matches the runs" in text


def test_extra_sections_are_escaped_and_shown(page, html):
    (section,) = [k for k in page.text if k.startswith("extra-")]
    text = page.section_text(section)
    assert "Code generation <benchmark>" in text and "runs in <1 us & compiles" in text
    assert "<benchmark>" not in html and "&lt;benchmark&gt;" in html
    assert "C 55" in text and "CasADi 4.5e+04" in text
    assert len(page.imgs[section]) == 1


def test_a_scenario_of_the_users_with_two_followers(tmp_path):
    import tomllib

    from toolkit.sim.scenario import parse_scenario

    data = tomllib.loads(builtin_scenario("case_a").read_text(encoding="utf-8"))
    data["name"] = "two_followers"
    data["followers"].append({"x0": -500.0, "y0": -150.0, "theta0": "pi/2", "l": "250", "alpha": "pi/2"})
    data["simulation"]["duration"] = 2.0
    sc = parse_scenario(data, "two followers")
    dirs = []
    for kind in ("bc", "fabc"):
        result = simulate(sc.with_controller(kind), kind)
        write_run(tmp_path / kind, result, metrics_document(result))
        dirs.append(tmp_path / kind)
    parsed = _Page()
    parsed.feed(render_html(load_inputs(dirs, None, "two followers")))
    text = parsed.section_text("scenario-two_followers")
    assert "Paper Fig." not in text and "paper BC" not in text
    assert "prints Table 3 for case A only" in text
    for follower in (1, 2):
        assert f"two_followers, follower {follower}: BC against FABC" in text
        m_bc = json.loads((tmp_path / "bc" / "metrics.json").read_text())["followers"][f"follower_{follower}"]
        assert f"{m_bc['peak_wheel_right_rad_s']:.2f}" in text
    assert len([i for i in parsed.imgs["scenario-two_followers"] if i.get("class") == "plot"]) >= 7
    assert "proof" not in parsed.text  # no check payload: no proof section
    assert "scenario text not stored with the run" in parsed.section_text("assumptions")


def test_write_report_html_is_the_rendered_page(inputs, html, tmp_path):
    path = write_report(inputs, tmp_path / "sub" / "report.html")
    assert path.read_text(encoding="utf-8") == html
    assert sorted(p.name for p in path.parent.iterdir()) == ["report.html"]
    with pytest.raises(ValueError, match=r"\.html or \.pdf"):
        write_report(inputs, tmp_path / "report.txt")
    assert not (tmp_path / "report.txt").exists()


def test_sections_drawn_before_the_check_give_the_same_report(inputs, html, run_dirs, monkeypatch):
    """``fabc reproduce`` draws the runs' sections while the check runs, then adds the check: the same page."""
    runs_only = load_inputs(run_dirs, None, "Test report")
    sections = run_sections(dataclasses.replace(inputs, check=None))
    assert sections.runs is inputs.runs
    from toolkit.report import plots

    def not_again(*args, **kwargs):
        raise AssertionError("a figure was drawn again")

    monkeypatch.setattr(plots, "figure_to_svg_base64", not_again)
    assert render_html(inputs, sections) == html
    with pytest.raises(ValueError, match="drawn from other runs"):
        render_html(inputs, dataclasses.replace(sections, runs=runs_only.runs))


# --------------------------------------------------------------------------------------------------
# Atomicity
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".html", ".pdf"])
def test_a_failing_figure_leaves_no_report_and_no_temporary_file(inputs, tmp_path, monkeypatch, suffix):
    from toolkit.report import plots

    def broken(*args, **kwargs):
        raise RuntimeError("figure failed")

    monkeypatch.setattr(plots, "plot_relative_distance", broken)
    target = tmp_path / "out" / f"report{suffix}"
    with pytest.raises(RuntimeError, match="figure failed"):
        write_report(inputs, target)
    assert not target.parent.exists() or list(target.parent.iterdir()) == []
    # an earlier report at the same path is kept as it was
    target.parent.mkdir(exist_ok=True)
    target.write_bytes(b"earlier report")
    with pytest.raises(RuntimeError, match="figure failed"):
        write_report(inputs, target)
    assert target.read_bytes() == b"earlier report"
    assert [p.name for p in target.parent.iterdir()] == [target.name]


def test_a_failing_write_leaves_no_temporary_file(inputs, tmp_path, monkeypatch):
    def no_rename(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", no_rename)
    with pytest.raises(OSError, match="disk full"):
        write_report(inputs, tmp_path / "report.html")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------------------------------
# Chromium over the DevTools protocol (pipe)
# --------------------------------------------------------------------------------------------------

@pytest.fixture(scope="session")
def chromium():
    _require(CHROMIUM, "chromium (apt-get install chromium)")
    browser = Chromium(str(CHROMIUM))
    try:
        yield browser
    finally:
        browser.close()


def test_the_console_check_catches_errors(chromium, tmp_path):
    bad = tmp_path / "bad.html"
    bad.write_text("<!DOCTYPE html><title>bad</title><script>console.error('deliberate')</script>"
                   f"<img src='{(tmp_path / 'missing.png').as_uri()}'><script>notDefined()</script>")
    session = chromium.open(bad.as_uri())
    found = chromium.problems(session)
    assert any("deliberate" in p for p in found)
    assert any(p.startswith("exception") and "notDefined" in p for p in found)
    assert any("missing.png" in p or "ERR_FILE_NOT_FOUND" in p for p in found)


def test_report_loads_in_chromium_without_errors_and_shows_its_figures(chromium, html, page, tmp_path):
    from PIL import Image

    path = tmp_path / "report.html"
    path.write_text(html, encoding="utf-8")
    session = chromium.open(path.as_uri())
    assert chromium.problems(session) == []
    assert all(url.startswith(("file:", "data:")) for url in chromium.requests(session))

    images = chromium.evaluate(
        "Array.from(document.images).map(i => ({src: i.src.slice(0, 40), ok: i.complete && i.naturalWidth > 0}))",
        session)
    n_html = sum(len(v) for v in page.imgs.values())
    assert len(images) == n_html
    assert all(i["ok"] for i in images), [i for i in images if not i["ok"]]
    figures = chromium.evaluate(
        "Array.from(document.querySelectorAll('section.scenario img.plot')).map(i => ({"
        " x: i.getBoundingClientRect().left + window.scrollX, y: i.getBoundingClientRect().top + window.scrollY,"
        " w: i.getBoundingClientRect().width, h: i.getBoundingClientRect().height}))", session)
    in_html = [i for k, v in page.imgs.items() if k.startswith("scenario-") for i in v if i.get("class") == "plot"]
    assert len(figures) == len(in_html) >= 11  # the paper's 4 + 7 figures (the others are in Appendix E)

    shot = chromium.call("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True},
                         session=session)
    png = Image.open(io.BytesIO(base64.b64decode(shot["data"]))).convert("L")
    pixels = np.asarray(png, dtype=float)
    assert pixels.std() > 10  # not a blank page
    for fig in figures:
        box = pixels[int(fig["y"]) + 2:int(fig["y"] + fig["h"]) - 2, int(fig["x"]) + 2:int(fig["x"] + fig["w"]) - 2]
        assert box.size > 0
        ink = (box < 200).mean()
        assert 0.005 < ink < 0.6, f"figure at y={fig['y']:.0f}: {ink:.4f} of its pixels are dark"


# --------------------------------------------------------------------------------------------------
# PDF
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("engine", ["weasyprint", "chromium"])
def test_pdf_renders_and_holds_the_table3_numbers(inputs, run_dirs, tmp_path, caplog, engine):
    from PIL import Image

    if engine == "weasyprint":
        _require(_weasyprint_available(), "weasyprint (pip)")
    else:
        _require(find_chromium(), "chromium (apt-get install chromium)")
    _require(POPPLER, "poppler-utils (apt-get install poppler-utils)")
    caplog.set_level(logging.WARNING, logger="weasyprint")
    used = []
    path = write_report(inputs, tmp_path / "report.pdf", pdf_engine=engine, on_pdf=used.append)
    assert [(r.engine, r.fallback) for r in used] == [(engine, None)]
    assert path.read_bytes().startswith(b"%PDF-")
    assert [r.getMessage() for r in caplog.records if r.name.startswith("weasyprint")] == []
    producer = "WeasyPrint" if engine == "weasyprint" else "Skia/PDF"

    info = subprocess.run(["pdfinfo", str(path)], capture_output=True, text=True, check=True, timeout=60).stdout
    pages = int(re.search(r"^Pages:\s+(\d+)", info, re.MULTILINE).group(1))
    assert pages >= 5
    assert re.search(rf"^Producer:\s+{re.escape(producer)}", info, re.MULTILINE), info
    assert re.search(r"^Page size:.*\(A4\)$", info, re.MULTILINE), info
    subprocess.run(["pdftoppm", "-png", "-r", "30", str(path), str(tmp_path / "page")], check=True, timeout=120)
    pngs = sorted(tmp_path.glob("page-*.png"))
    assert len(pngs) == pages
    ink = [(np.asarray(Image.open(p).convert("L")) < 200).mean() for p in pngs]
    assert all(x > 0 for x in ink)  # every page shows something
    assert sum(x > 0.02 for x in ink) >= 4  # pages of figures and tables

    text = subprocess.run(["pdftotext", "-layout", str(path), "-"], capture_output=True, text=True, check=True,
                          timeout=60).stdout
    rows = " | ".join(" ".join(line.split()) for line in text.splitlines() if "wheel" in line)
    for wheel, (bc, fabc, dec) in _table3_expected(run_dirs, "case_a").items():
        paper_bc, paper_fabc, paper_pct = PAPER[wheel]
        assert re.search(rf"BC {wheel} wheel {re.escape(bc)} \S+ \S+ — fitted {re.escape(paper_bc)} —", rows)
        assert re.search(rf"FABC {wheel} wheel {re.escape(fabc)} \S+ \S+ {re.escape(dec)} prediction "
                         rf"{re.escape(paper_fabc)} {paper_pct}", rows)
    for wheel, (_, fabc, dec) in _table3_expected(run_dirs, "case_b").items():
        assert re.search(rf"FABC {wheel} wheel {re.escape(fabc)} \S+ \S+ {re.escape(dec)}", rows)
    assert text.lstrip().splitlines()[0].strip() == "Test report" and "Summary" in text.split("Contents")[0]
    for printed in ("-14.4", "28.0", "-8.0", "13.8"):
        assert printed in text
    # nothing runs past the right margin (14 mm = 39.7 pt), long tokens included: they wrap inside their cells
    boxes = subprocess.run(["pdftotext", "-bbox", str(path), "-"], capture_output=True, text=True, check=True,
                           timeout=60).stdout
    past = []
    for number, (width, body) in enumerate(re.findall(r'<page width="([\d.]+)"[^>]*>(.*?)</page>', boxes, re.S), 1):
        words = re.findall(r'<word [^>]*xMax="([\d.]+)"[^>]*>([^<]*)<', body)
        past += [(number, word, float(x_max)) for x_max, word in words if float(x_max) > float(width) - 39.7 + 1.0]
    assert past == [], past[:10]
    assert LONG_TOKEN[:20] in text.replace("\n", "")


@pytest.mark.parametrize("width", [390, 1400])
def test_report_has_no_horizontal_overflow_outside_scroll_containers(chromium, html, tmp_path, width):
    path = tmp_path / "report.html"
    path.write_text(html, encoding="utf-8")
    session = chromium.open(path.as_uri(), width=width, height=900)
    assert chromium.problems(session) == []
    # every element's right edge within the viewport, except inside a scroll container (which scrolls itself)
    found = chromium.evaluate(
        "(() => { const w = document.documentElement.clientWidth; const bad = [];"
        " for (const el of document.body.querySelectorAll('*')) {"
        "   if (el.closest('div.scroll')) continue;"
        "   const r = el.getBoundingClientRect();"
        "   if (r.width > 0 && r.right > w + 1) bad.push(el.tagName + '.' + el.className + ' ' + Math.round(r.right));"
        " }"
        " return {page: document.documentElement.scrollWidth, width: w, bad: bad.slice(0, 10),"
        "  scrollers: document.querySelectorAll('div.scroll').length,"
        "  scrolling: Array.from(document.querySelectorAll('div.scroll')).filter("
        "    d => getComputedStyle(d).overflowX === 'auto').length}; })()", session)
    assert found["bad"] == [], found
    assert found["page"] <= found["width"], found
    assert found["scrollers"] > 5 and found["scrolling"] == found["scrollers"]


def test_summary_comes_first_and_every_link_resolves(page, html, check, run_dirs):
    ids = {a.get("id") for _, a in page.tags if a.get("id")}
    links = [a["href"][1:] for t, a in page.tags if t == "a" and (a.get("href") or "").startswith("#")]
    assert links and not [x for x in links if x not in ids]
    order = [a.get("id") for t, a in page.tags if t in ("section", "nav") and a.get("id")]
    assert order[0] == "summary" and order[1] == "contents"
    text = page.section_text("summary")
    # the passed line says what passing means, and that the paper has errata
    n = len(check["errata"])
    assert "The proof check passed" in text and f"{n} refuted ({n} distinct" in text
    # rows of the paper's claims: this report holds case_a and case_b
    for claim in ("Table 3, BC, left wheel", "Table 3, FABC, right wheel",
                  "FABC rectifies the velocity jump (case_a)", "FABC uses less energy (case_b)",
                  "BC is one minute faster (case_a)", "BC is slightly faster (case_b)", "Remark 3"):
        assert claim in text, claim
    verdicts = re.findall(r'class="verdict-cell v-([a-z-]+)">([a-z ]+)<', html)
    assert verdicts and all(v.replace("-", " ") == w for v, w in verdicts)
    assert {w for _, w in verdicts} <= set(summary.VERDICTS)
    # the tally line first, its total the number of rows
    assert re.search(rf"Of {len(verdicts)} claims of the paper: ", text)
    # BC's case-A peaks agree by construction: the geometry was fitted to them, and the row says so
    assert re.search(r"Table 3, BC, left wheel: -14.4 rad/s .*? fitted", text)


def test_each_time_figure_has_a_zoom_panel(inputs, monkeypatch):
    from toolkit.report import plots

    seen: list[tuple[str, list[str]]] = []
    for name in [n for n in plots.__all__ if n.startswith("plot_")]:
        original = getattr(plots, name)

        def wrapped(*args, _f=original, _n=name, **kwargs):
            fig = _f(*args, **kwargs)
            seen.append((_n, [ax.get_label() for ax in fig.axes]))
            return fig

        monkeypatch.setattr(plots, name, wrapped)
    render_html(inputs)
    timed = [(n, labels) for n, labels in seen if n != "plot_trajectories"]
    assert len(timed) >= 10
    for name, labels in timed:
        assert labels.count("zoom") == labels.count("full") >= 1, (name, labels)


def test_each_scenario_plays_its_run_on_screen_and_shows_still_frames_in_print(chromium, html, tmp_path):
    """The animation is SMIL in an inline SVG: seeking it moves a robot; print media (the PDF) hides it and shows
    the still frames instead."""
    path = tmp_path / "report.html"
    path.write_text(html, encoding="utf-8")
    session = chromium.open(path.as_uri())
    assert chromium.problems(session) == []
    moved = chromium.evaluate(
        "Array.from(document.querySelectorAll('figure.animation .anim-screen svg')).map(svg => {"
        " svg.pauseAnimations();"
        " const robot = svg.querySelector('g.fabc-anim-robot');"
        " svg.setCurrentTime(0.5); const a = robot.getBoundingClientRect();"
        " svg.setCurrentTime(6.0); const b = robot.getBoundingClientRect();"
        " return {shown: getComputedStyle(svg.parentElement).display !== 'none',"
        "         dx: Math.abs(b.left - a.left) + Math.abs(b.top - a.top)}; })", session)
    assert len(moved) >= 2  # case A and case B
    assert all(m["shown"] and m["dx"] > 2 for m in moved), moved
    stills_on_screen = chromium.evaluate(
        "Array.from(document.querySelectorAll('figure.animation img.anim-print'))"
        ".map(i => getComputedStyle(i).display)", session)
    assert stills_on_screen and all(d == "none" for d in stills_on_screen)
    chromium.call("Emulation.setEmulatedMedia", {"media": "print"}, session=session)
    printed = chromium.evaluate(
        "({stills: Array.from(document.querySelectorAll('figure.animation img.anim-print')).map(i => "
        "getComputedStyle(i).display), svgs: Array.from(document.querySelectorAll('figure.animation .anim-screen'))"
        ".map(d => getComputedStyle(d).display)})", session)
    assert all(d != "none" for d in printed["stills"]) and all(d == "none" for d in printed["svgs"])
