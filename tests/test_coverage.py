"""The report section on what the paper's proof covers (toolkit.report.coverage)."""

from __future__ import annotations

import base64
import re

import pytest

from toolkit.report.coverage import COVERAGE_CLAIMS, coverage_data, coverage_section


@pytest.fixture(scope="module")
def data():
    return coverage_data()


def test_the_section_reports_the_kernels_verdicts_and_the_sampled_limits(paper_check, data):
    _, payload = paper_check  # fabc check --json of the repository's derivations (tests/conftest.py)
    section = coverage_section(payload, data)
    claims, sampled, gains, _ = section.tables
    by_id = {row[1]: row for row in claims.rows}
    assert set(by_id) == {cid for cid, _ in COVERAGE_CLAIMS}
    for cid in ("centroid-above-a", "centroid-below-b", "fabc-rate", "fabc-rate-case-a", "fabc-nd"):
        assert by_id[cid][2] == "verified" and by_id[cid][3] != "-"
    for cid in ("fabc-eq25-arbitrary-gains", "fabc-kappa-zero"):
        assert by_id[cid][2] == "refuted"
    rows = {row[0]: row for row in sampled.rows}
    # the paper's 100 Hz loop is inside every limit; the circle of case B needs a faster loop than the line
    for label, row in rows.items():
        assert float(row[1]) > 0.01 and float(row[4]) < 1, label
    assert float(rows["case B circle, BC"][1]) < float(rows["case A line, BC"][1])
    # the kernel-checked bracket (derivations/07) on the line holds the numerical T_max; the circle has none
    for label in ("case A line, BC", "case A line, FABC"):
        lo, hi = (float(v) for v in re.match(r"\[([\d.]+), ([\d.]+)\]: \d+ claims verified$", rows[label][2]).groups())
        assert lo <= float(rows[label][1]) * (1 + 1e-3) and float(rows[label][1]) * (1 - 1e-3) <= hi, label
    for label in ("case B circle, BC", "case B circle, FABC"):
        assert rows[label][2].startswith("none: no exact equilibrium"), label
    svg = base64.b64decode(section.figures[0].svg_base64)
    assert svg.startswith(b"<?xml") and b"<svg" in svg
    sweep = dict(gains.rows)
    assert float(sweep["3, 3, 4"]) == pytest.approx(float(rows_of(sampled)["case A line, BC"][1]), rel=1e-3)
    assert float(sweep["30, 30, 30"]) < float(sweep["3, 3, 4"]) < float(sweep["1, 1, 1"])  # faster gains, faster loop
    roa = {row[0]: row for row in section.tables[3].rows}
    assert roa["case_a_saturated, BC"][3] == "no"  # the paper's start lies outside the certified region
    assert roa["case_a_saturated, BC"][4].startswith("certified: ")
    assert roa["case_b_saturated, BC"][1] == "none"
    basin = next(p for p in section.paragraphs if p.startswith("Against the empirical basin"))
    assert re.search(r"no run of the \d+ starting inside the certified region asked for more than the limit", basin)
    assert len(section.figures) == 2


def rows_of(table):
    return {row[0]: row for row in table.rows}


def test_without_a_check_the_claims_say_so(data):
    section = coverage_section(None, data)
    assert all(row[2] == "not checked" for row in section.tables[0].rows)
    assert all(row[2].endswith(", not checked") or row[2].startswith("none: ") for row in section.tables[1].rows)
    assert [row[4] for row in section.tables[3].rows if row[1] != "none"] == ["not checked"] * 2


def test_a_failed_claim_is_shown_against_its_bracket_and_region(paper_check, data):
    """The verdicts come from the check handed in, not from the computations: the same data, another check."""
    _, payload = paper_check
    failed = {**payload, "claims": [{**c, "status": "inconclusive"} if c["id"].startswith("sampled-case_a-bc-")
                                    or str(c.get("file", "")).endswith("toolkit/analysis/roa.py") else c
                                    for c in payload["claims"]]}
    section = coverage_section(failed, data)
    assert "NOT CERTIFIED (inconclusive)" in rows_of(section.tables[1])["case A line, BC"][2]
    assert "claims verified" in rows_of(section.tables[1])["case A line, FABC"][2]
    assert rows_of(section.tables[3])["case_a_saturated, BC"][4] == "not certified: inconclusive"
