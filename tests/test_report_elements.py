"""The report's elements a referee found broken (issue 35, point 7), each on a report made here that holds every
scenario the reproduction holds (case A and B, and the variants shown beside them: the Table 3 fit, the tuned and the
saturated ones), with short runs:

* every in-page link (``href="#..."``) names an element of the page, and the summary's rows point to the table that
  holds their numbers;
* the PDF's contents show every entry whole, its number included (two-digit ones were clipped at the page's edge);
* the realism chapter prints the wheel-speed limit of each saturated variant (from its scenario file);
* at 390 px the summary scrolls sideways instead of breaking its words;
* no page of the PDF is nearly blank;
* a figure's caption that points to a table links to it, where it is.

The browser tests drive a headless Chromium (tests/devtools.py); the PDF is printed by Chromium, the engine
``fabc reproduce`` uses when it finds one, and read back by poppler.  Without them the tests are skipped, except in
CI (tests/needs.py).
"""

from __future__ import annotations

import dataclasses
import re
import shutil
import subprocess
import tomllib
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from devtools import Chromium
from needs import require

from toolkit.proof.claims import ClaimResult, Erratum, Status
from toolkit.report import load_inputs, render_html, write_report
from toolkit.report.pdf import find_chromium
from toolkit.runs.evaluation import metrics_document
from toolkit.sim.results import write_run
from toolkit.sim.scenario import builtin_scenario, load_scenario
from toolkit.sim.simulation import simulate

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
POPPLER = shutil.which("pdftoppm") and shutil.which("pdftotext")

#: The scenarios of ``fabc reproduce``, and the controllers it runs on each (the tuned variant: FABC only).
SCENARIOS = {"case_a": ("bc", "fabc"), "case_b": ("bc", "fabc"), "case_a_table3_fit": ("fabc",),
             "case_a_tuned": ("fabc",), "case_a_saturated": ("bc", "fabc"), "case_b_saturated": ("bc", "fabc")}

#: A page is nearly blank when the band from its top-most to its bottom-most ink (the page number's bottom margin
#: left out) is shorter than this fraction of the page's height.  Measured on the reproduction's PDF before the fix:
#: its nearly blank pages (a summary's last three lines, the appendices' one-paragraph introduction) had 5-6 %, the
#: benchmark's (a title block alone, the contents' last line alone) 1-6 %; every other page, partly filled ones at the
#: end of a chapter included, 20 % or more.  The ink is measured, not the words, because the figures' text is drawn as
#: paths: a page of figures has fewer words for pdftotext than a nearly blank page of text.
NEARLY_BLANK = 0.15
#: The bottom page margin (report.css, ``@page``), where the page number is.
BOTTOM_MARGIN_MM = 18.0


# --------------------------------------------------------------------------------------------------
# The report: short runs of every scenario of the reproduction, and a check payload
# --------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def run_dirs(tmp_path_factory) -> list[Path]:
    root = tmp_path_factory.mktemp("element-runs")
    dirs = []
    for name, kinds in SCENARIOS.items():
        sc = load_scenario(builtin_scenario(name))
        sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=3.0))
        for kind in kinds:
            result = simulate(sc.with_controller(kind), kind)
            write_run(root / name / kind, result, metrics_document(result), scenario_text=sc.source_text)
            dirs.append(root / name / kind)
    return dirs


@pytest.fixture(scope="module")
def check() -> dict:
    """The claims the summary's rows link to (Theorem 1 for BC and FABC, the initial errors) and one erratum."""
    claims = [ClaimResult("theorem-1", "Theorem 1 for BC", "sign", Status.VERIFIED, "SOS", "/x/03.py", 8),
              ClaimResult("fabc-nd", "Theorem 1 for FABC", "sign", Status.VERIFIED, "SOS", "/x/04.py", 9),
              ClaimResult("case-a-initial-errors-of-eq-33", "Eq. (33)", "printed", Status.ERRATUM, "substitution",
                          "/x/05.py", 3, own=False),
              ClaimResult("case-b-initial-errors-of-eq-35", "Eq. (35)", "printed", Status.VERIFIED, "substitution",
                          "/x/05.py", 9, own=False)]
    errata = [Erratum("(33)", "printed", "derived", "e_y = 10", "e_y = 150", "e_y0 is 150 mm", "/x/05.py")]
    return {"ok": True, "files": [], "claims": [c.to_json() for c in claims], "errata": [e.to_json() for e in errata]}


@pytest.fixture(scope="module")
def inputs(run_dirs, check):
    # three extra sections, as the reproduction has (coverage, fuzzy systems, code generation): the appendices'
    # contents then number past 9, where a two-digit number could be clipped
    from toolkit.report.sections import ExtraSection

    extras = [ExtraSection(f"Extra {k}", (f"Paragraph of extra section {k}.",)) for k in (1, 2, 3)]
    return load_inputs(run_dirs, check, "Elements report", extra_sections=extras)


@pytest.fixture(scope="module")
def html(inputs) -> str:
    return render_html(inputs)


class _Events(HTMLParser):
    """The page as a flat list of events: ``("start", tag, attrs)``, ``("end", tag, {})``, ``("text", data, {})``."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.events: list[tuple[str, str, dict[str, str | None]]] = []
        self._skip = 0

    def handle_starttag(self, tag, attrs):
        self.events.append(("start", tag, dict(attrs)))
        self._skip += tag in ("style", "script")

    def handle_startendtag(self, tag, attrs):
        self.events.append(("start", tag, dict(attrs)))
        self.events.append(("end", tag, {}))

    def handle_endtag(self, tag):
        self.events.append(("end", tag, {}))
        self._skip -= tag in ("style", "script")

    def handle_data(self, data):
        if not self._skip:
            self.events.append(("text", data, {}))

    def starts(self, tag: str | None = None) -> list[tuple[int, str, dict[str, str | None]]]:
        return [(k, t, a) for k, (kind, t, a) in enumerate(self.events) if kind == "start" and tag in (None, t)]

    def end_of(self, k: int) -> int:
        """The index of the end event of the element started at ``k``."""
        tag, depth = self.events[k][1], 0
        for j in range(k, len(self.events)):
            kind, t, _ = self.events[j]
            if t == tag and kind in ("start", "end"):
                depth += 1 if kind == "start" else -1
                if depth == 0:
                    return j
        raise AssertionError(f"<{tag}> at event {k} is never closed")

    def text(self, k: int) -> str:
        """The text of the element started at ``k``, whitespace collapsed."""
        return " ".join(" ".join(d for kind, d, _ in self.events[k:self.end_of(k)] if kind == "text").split())

    def ids(self) -> dict[str, int]:
        found: dict[str, int] = {}
        for k, _, a in self.starts():
            if a.get("id"):
                assert a["id"] not in found, f"id {a['id']!r} is given twice"
                found[str(a["id"])] = k
        return found


@pytest.fixture(scope="module")
def doc(html) -> _Events:
    parsed = _Events()
    parsed.feed(html)
    parsed.close()
    return parsed


def _section(doc: _Events, element_id: str) -> str:
    (k,) = [k for k, _, a in doc.starts() if a.get("id") == element_id]
    return doc.text(k)


def _scenario_limit(name: str) -> float:
    """The wheel-speed limit of a shipped scenario, read from its file."""
    return float(tomllib.loads(builtin_scenario(name).read_text(encoding="utf-8"))["robot"]["wheel_speed_limit_rad_s"])


# --------------------------------------------------------------------------------------------------
# Links, the realism chapter's numbers, captions
# --------------------------------------------------------------------------------------------------


def test_every_in_page_link_names_an_element_and_the_fit_rows_point_to_their_table(doc):
    ids = doc.ids()  # each id once: a link to a doubled id is ambiguous
    links = [(k, str(a["href"])[1:]) for k, _, a in doc.starts("a") if str(a.get("href") or "").startswith("#")]
    assert len(links) > 30
    assert [target for _, target in links if target not in ids] == []
    # the summary's FABC rows of Table 3, which hold case_a_table3_fit's results beside the rule's (the report must
    # hold them for this test to mean anything), point to the heading of the table that lists case_a_table3_fit's
    # peaks
    (summary,) = [k for k, _, a in doc.starts("section") if a.get("id") == "summary"]
    rows = [k for k, _, _ in doc.starts("tr") if summary < k < doc.end_of(summary)
            and doc.text(k).startswith("Table 3, FABC") and "(case_a_table3_fit)" in doc.text(k)]
    assert len(rows) == 2  # left and right wheel, FABC
    for row in rows:
        (target,) = [t for k, t in links if row < k < doc.end_of(row)]
        heading = ids[target]
        assert doc.events[heading][1].startswith("h")
        table = next(k for k, _, _ in doc.starts("table") if k > heading)
        assert "(case_a_table3_fit)" in doc.text(table)
        assert not [k for k, t, _ in doc.starts() if heading < k < table and t.startswith("h")]  # its own table


def test_the_realism_chapter_prints_each_saturated_variants_limit(doc):
    text = _section(doc, "realism")
    for name in ("case_a_saturated", "case_b_saturated"):
        found = re.findall(rf"Limited to ([0-9.]+) rad/s \({name}\)", text)
        assert found, text
        assert [float(x) for x in found] == [pytest.approx(_scenario_limit(name), rel=5e-3)]
        # and the variant's figure says what it is saturated at
        caption = _section(doc, f"scenario-{name}")
        assert re.search(rf"saturated at {re.escape(found[0])} rad/s", caption), caption
    everything = " ".join(" ".join(d for kind, d, _ in doc.events if kind == "text").split())
    assert "limit rad/s" not in everything


def test_captions_that_point_to_a_table_link_to_it_where_it_is(doc):
    ids = doc.ids()
    pointing = 0
    for fig, _, attrs in doc.starts("figure"):
        (cap,) = [k for k, _, _ in doc.starts("figcaption") if fig < k < doc.end_of(fig)]
        text = doc.text(cap)
        refs = [str(a["href"])[1:] for k, _, a in doc.starts("a") if cap < k < doc.end_of(cap)]
        wheels = str(attrs.get("id") or "").split("-")[-1] in ("wheels", "wheel_left", "wheel_right")
        if not (wheels or re.search(r"\b[Tt]able\b|\bpeaks\b", text)):
            continue
        pointing += 1
        assert refs, f"{attrs.get('id')}: {text}"
        for target in refs:
            heading = ids[target]
            table = next(k for k, _, _ in doc.starts("table") if k > heading)
            assert table < fig, f"{attrs.get('id')} links to a table after it"
            # "above" / "below" say where the table is
            assert "below" not in text and ("above" in text), text
    assert pointing >= 3  # case A's Figs. 7-8 and case B's wheel speeds


# --------------------------------------------------------------------------------------------------
# The summary on a narrow screen
# --------------------------------------------------------------------------------------------------

#: The words of the summary's tables split over two lines: each maximal run of non-space characters, cut after a
#: hyphen, dash or slash (where a line may end without breaking a word), whose text has client rectangles on more
#: than one line.
_BROKEN_WORDS = r"""(() => {
  const out = {tables: [], broken: []};
  for (const table of document.querySelectorAll('section.summary table')) {
    const wrap = table.parentElement, cs = getComputedStyle(wrap);
    out.tables.push({wrapper: wrap.tagName + '.' + wrap.className, overflowX: cs.overflowX,
                     scrollWidth: wrap.scrollWidth, clientWidth: wrap.clientWidth});
    const walker = document.createTreeWalker(table, NodeFilter.SHOW_TEXT);
    for (let n = walker.nextNode(); n; n = walker.nextNode()) {
      const style = getComputedStyle(n.parentElement);
      if (style.wordBreak === 'break-all' || style.overflowWrap === 'anywhere') {
        out.broken.push('rule on ' + n.parentElement.tagName + ': ' + style.wordBreak + ' ' + style.overflowWrap);
      }
      const re = /[^\s\-\u2010-\u2014\/]+[\-\u2010-\u2014\/]?/g;
      let m;
      while ((m = re.exec(n.data)) !== null) {
        const word = m[0].replace(/[\-\u2010-\u2014\/]$/, '');
        const r = document.createRange();
        r.setStart(n, m.index);
        r.setEnd(n, m.index + word.length);
        const lines = new Set(Array.from(r.getClientRects()).filter(q => q.width > 0).map(q => Math.round(q.top)));
        if (lines.size > 1) out.broken.push(word);
      }
    }
  }
  out.page = document.documentElement.scrollWidth;
  out.viewport = document.documentElement.clientWidth;
  return out;
})()"""


@pytest.fixture(scope="module")
def chromium():
    require(CHROMIUM, "chromium (apt-get install chromium)")
    browser = Chromium(str(CHROMIUM))
    try:
        yield browser
    finally:
        browser.close()


def test_the_summary_scrolls_sideways_at_390_px_and_breaks_no_word(chromium, html, tmp_path):
    path = tmp_path / "report.html"
    path.write_text(html, encoding="utf-8")
    session = chromium.open(path.as_uri(), width=390, height=900)
    assert chromium.problems(session) == []
    found = chromium.evaluate(_BROKEN_WORDS, session)
    assert found["tables"], "the summary has no table"
    for t in found["tables"]:
        assert t["wrapper"] == "DIV.scroll" and t["overflowX"] == "auto", t
        assert t["scrollWidth"] > t["clientWidth"], t  # wider than the screen: it scrolls, its words whole
    assert found["broken"] == [], found["broken"][:20]
    assert found["page"] <= found["viewport"]  # the page itself does not scroll sideways


# --------------------------------------------------------------------------------------------------
# The PDF: the contents, nearly blank pages
# --------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def pdf(inputs, tmp_path_factory) -> Path:
    require(find_chromium(), "chromium (apt-get install chromium)")
    require(POPPLER, "poppler-utils (apt-get install poppler-utils)")
    return write_report(inputs, tmp_path_factory.mktemp("element-pdf") / "report.pdf", pdf_engine="chromium")


def _page_texts(pdf: Path) -> list[str]:
    text = subprocess.run(["pdftotext", str(pdf), "-"], capture_output=True, text=True, check=True,
                          timeout=120).stdout
    return text.split("\f")[:-1]  # a form feed ends each page


def _toc(doc: _Events) -> list[tuple[str, str]]:
    """``(number, title)`` of every contents entry, numbered as an ordered list numbers it (``"10"``, ``"2"``)."""
    (nav,) = [k for k, _, a in doc.starts("nav") if a.get("id") == "contents"]
    out, counters, depth = [], [], 0
    for k in range(nav, doc.end_of(nav)):
        kind, tag, _ = doc.events[k]
        if tag == "ol":
            depth += 1 if kind == "start" else -1
            counters = counters[:depth] + [0] * (depth - len(counters))
        elif tag == "li" and kind == "start":
            counters[depth - 1] += 1
            link = next(j for j, t, _ in doc.starts("a") if j > k)
            out.append((str(counters[depth - 1]), doc.text(link)))
    return out


def test_the_pdfs_contents_show_every_entry_whole(pdf, doc):
    entries = _toc(doc)
    assert any(n == "10" for n, _ in entries)  # two-digit numbers (the appendices' list, with the extra sections)
    pages = _page_texts(pdf)
    # the contents pages: from the one headed "Contents" to the one before the first scenario's chapter
    first = next(k for k, p in enumerate(pages) if "Contents" in [line.strip() for line in p.splitlines()])
    last = next(k for k, p in enumerate(pages) if k > first and p.lstrip().startswith("Scenario case_a"))
    contents = " ".join(" ".join(pages[first:last]).split())
    # every entry's number and title (its first words: a long one wraps, which pdftotext may join differently)
    missing = [f"{n}. {title}" for n, title in entries
               if not re.search(rf"(?<![0-9]){n}\. {re.escape(' '.join(title.split()[:4]))}", contents)]
    assert missing == [], missing


def _ink_bands(pdf: Path, tmp: Path) -> list[float]:
    """Per page: the height of the band from its top-most to its bottom-most dark pixel, as a fraction of the page's
    height, the bottom margin (the page number) left out."""
    from PIL import Image

    dpi = 30
    subprocess.run(["pdftoppm", "-png", "-r", str(dpi), str(pdf), str(tmp / "page")], check=True, timeout=300)
    margin = int(np.ceil(BOTTOM_MARGIN_MM / 25.4 * dpi))
    bands = []
    for png in sorted(tmp.glob("page-*.png"), key=lambda p: int(p.stem.split("-")[-1])):
        ink = np.asarray(Image.open(png).convert("L")) < 200
        height = ink.shape[0]
        rows = np.flatnonzero(ink[:height - margin].any(axis=1))
        bands.append(float(rows[-1] - rows[0] + 1) / height if rows.size else 0.0)
    return bands


def nearly_blank_pages(pdf: Path, tmp: Path) -> list[tuple[int, float, int]]:
    """``(page, ink band, words)`` of every nearly blank page (:data:`NEARLY_BLANK`)."""
    words = [len(p.split()) for p in _page_texts(pdf)]
    bands = _ink_bands(pdf, tmp)
    assert len(words) == len(bands)
    return [(k, round(b, 3), w) for k, (b, w) in enumerate(zip(bands, words, strict=True), 1) if b < NEARLY_BLANK]


def test_no_page_of_the_report_is_nearly_blank(pdf, tmp_path):
    # no deliberate cover page: the title block shares the first page with the summary
    assert nearly_blank_pages(pdf, tmp_path) == []


# --------------------------------------------------------------------------------------------------
# The benchmark's report: nearly blank pages, the still frames' units
# --------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def benchmark_report(tmp_path_factory) -> dict:
    """The benchmark's HTML and PDF, ``fabc benchmark``'s controllers on its scenarios cut to 2 s (its sections,
    contents and headline), and the units and axis labels of every still-frames figure."""
    from toolkit.benchmark.suite import BENCHMARK_SCENARIOS, DEFAULT_CONTROLLERS, benchmark_scenario, run_benchmark
    from toolkit.report import animation
    from toolkit.report.benchmark import write_benchmark_reports

    require(find_chromium(), "chromium (apt-get install chromium)")
    require(POPPLER, "poppler-utils (apt-get install poppler-utils)")
    out = tmp_path_factory.mktemp("element-benchmark")
    files, units = [], {}
    for name in BENCHMARK_SCENARIOS:
        text = benchmark_scenario(name).read_text(encoding="utf-8")
        units[tomllib.loads(text)["name"]] = tomllib.loads(text)["units"]
        path = out / f"{name}.toml"
        path.write_text(re.sub(r"(?m)^duration = [0-9.]+", "duration = 2.0", text), encoding="utf-8")
        files.append(str(path))
    bench = run_benchmark(DEFAULT_CONTROLLERS, files, workers=1)
    stills = []
    original = animation.still_frames

    def spy(*args, **kwargs):
        fig = original(*args, **kwargs)
        stills.append({"units": kwargs.get("units"), "x": fig.axes[0].get_xlabel(), "y": fig.axes[0].get_ylabel(),
                       "legend": [t.get_text() for lg in fig.legends for t in lg.get_texts()]})
        return fig

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(animation, "still_frames", spy)
        write_benchmark_reports(bench, out / "benchmark.html", out / "benchmark.pdf", pdf_engine="chromium")
    return {"pdf": out / "benchmark.pdf", "stills": stills, "units": units, "scenarios": list(bench.cells)}


def test_no_page_of_the_benchmark_is_nearly_blank(benchmark_report, tmp_path):
    # no deliberate cover page: the title block shares the first page with the contents and the headline
    assert nearly_blank_pages(benchmark_report["pdf"], tmp_path) == []


def test_the_benchmarks_still_frames_are_in_the_scenarios_length_unit(benchmark_report):
    stills, units = benchmark_report["stills"], benchmark_report["units"]
    assert len(stills) == len(benchmark_report["scenarios"])  # one figure of still frames per scenario
    assert {s["units"] for s in stills} == set(units.values())  # mm and m: case B is in metres
    for s, name in zip(stills, benchmark_report["scenarios"], strict=True):
        u = units[name]
        assert (s["units"], s["x"], s["y"]) == (u, f"x ({u})", f"y ({u})"), (name, s)
        assert [t for t in s["legend"] if t.startswith("safety radius")] and all(
            t.endswith(f" {u}") for t in s["legend"] if t.startswith("safety radius")), s["legend"]


def _parsed(page: str) -> _Events:
    parsed = _Events()
    parsed.feed(page)
    parsed.close()
    return parsed


def test_a_report_of_ones_own_scenario_has_no_empty_summary(tmp_path):
    """A report of one BC run of a scenario of the user's own (not the paper's, no check, no trade-off against BC:
    nothing to sum up) has no summary section and no contents entry for one; the paper's report keeps both."""
    sc = load_scenario(builtin_scenario("case_a"))
    mine = dataclasses.replace(sc, name="my_scenario", source_path=None,
                               simulation=dataclasses.replace(sc.simulation, duration=2.0))
    result = simulate(mine, "bc")
    write_run(tmp_path / "mine", result, metrics_document(result), scenario_text=None)
    page = render_html(load_inputs([tmp_path / "mine"], None, "My runs"))
    ids = {a.get("id") for _, _, a in _parsed(page).starts()}
    assert "summary" not in ids and 'href="#summary"' not in page
    assert "scenario-my_scenario" in ids  # the run's own section is there


def test_the_reproductions_report_keeps_its_summary(doc, html):
    ids = {a.get("id") for _, _, a in doc.starts()}
    assert "summary" in ids and 'href="#summary"' in html
