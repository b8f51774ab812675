"""Errata a reader can check: the paper's equation verbatim, display-only notation, the residual printed - derived,
and an exact example point in physically meaningful ranges."""

from __future__ import annotations

import random
from pathlib import Path

import pytest
import sympy as sp

from toolkit.proof import Proof
from toolkit.proof.claims import Status
from toolkit.proof.document import paper_form, residual
from toolkit.proof.markdown import errata_table, render

DERIVATIONS = sorted((Path(__file__).resolve().parent.parent / "derivations").glob("[0-9]*.py"))


def _small_proof(notation: dict | None = None) -> tuple[Proof, dict]:
    """A proof with a known erratum: a row of printed kinematics uses omega_l where the derivation has omega_f."""
    pf = Proof("errata test")
    th, lam = pf.inputs("theta_f lambda")
    c, L = pf.parameters("c L")
    wf, wl, vf = pf.inputs("omega_f omega_l v_f")
    pf.notation({lam + th: r"\theta_l"}, v_f="v_{fi}")
    printed = sp.Matrix([vf * sp.cos(lam + th), L * sp.sin(lam) - c * wl])
    derived = sp.Matrix([vf * sp.cos(lam + th), L * sp.sin(lam) - c * wf])
    claim = pf.printed("(12)", printed, derived, as_printed=r"\begin{bmatrix} v_{fi}\cos\theta_l \\ "
                       r"L\sin\lambda - c\omega_l \end{bmatrix}", notation=notation, note="omega_l for omega_f")
    pf.check()
    return pf, {"claim": claim, "printed": printed, "derived": derived, "c": c, "wf": wf, "wl": wl, "th": th,
                "lam": lam}


def test_as_printed_passes_through_to_the_erratum_and_json():
    pf, _ = _small_proof()
    (e,) = pf.errata
    assert e.as_printed_latex.startswith(r"\begin{bmatrix} v_{fi}\cos\theta_l")
    j = e.to_json()
    for key in ("equation", "printed", "derived", "printed_latex", "derived_latex", "note", "file",
                "counterexample", "as_printed_latex", "derived_paper_latex", "residual", "residual_latex", "example"):
        assert key in j
    assert j["as_printed_latex"] == e.as_printed_latex


def test_notation_is_display_only():
    pf, d = _small_proof()
    (e,) = pf.errata
    assert r"\theta_{l}" in e.derived_paper_latex and "v_{fi}" in e.derived_paper_latex
    assert r"\theta_{l}" not in e.derived_latex and "lambda" in e.derived  # the checked form is unchanged
    # a notation that shows omega_l and omega_f as the same symbol makes the displayed sides equal ...
    same = {d["wl"]: r"\omega", d["wf"]: r"\omega"}
    pf2, d2 = _small_proof(notation=same)
    shown = pf2.paper_form(d2["printed"], d2["claim"]), pf2.paper_form(d2["derived"], d2["claim"])
    assert shown[0] == shown[1]
    # ... but the verdict is computed on the unsubstituted expressions: still an erratum
    (res,) = pf2.results.values()
    assert res.status is Status.ERRATUM
    assert len(pf2.errata) == 1


def test_notation_never_changes_a_verified_claim():
    pf = Proof("verified stays verified")
    x, y = pf.inputs("x y")
    pf.notation({x: "y"})
    pf.printed("(1)", x + y, y + x, as_printed="x + y")
    (res,) = pf.check()
    assert res.status is Status.VERIFIED and not pf.errata


def _parse(text: str, symbols: list[sp.Symbol]) -> sp.Basic:
    return sp.sympify(text, locals={str(s): s for s in symbols})


def test_residual_is_printed_minus_derived():
    pf, d = _small_proof()
    (e,) = pf.errata
    syms = sorted(d["printed"].free_symbols | d["derived"].free_symbols, key=str)
    back = _parse(e.residual, syms)
    want = d["printed"] - d["derived"]
    assert isinstance(back, sp.MatrixBase) and back.shape == want.shape
    assert back[0] == 0  # the correct row stays 0
    assert all(sp.simplify(a - b) == 0 for a, b in zip(back, want, strict=True))
    assert sp.simplify(back[1] - d["c"] * (d["wf"] - d["wl"])) == 0
    rng = random.Random(3)
    for _ in range(5):
        point = {s: sp.Rational(rng.randint(-90, 90), rng.randint(1, 9)) for s in syms}
        assert (back.xreplace(point) - want.xreplace(point)).applyfunc(sp.simplify) == sp.zeros(2, 1)
    assert r"\omega_{f}" in e.residual_latex and "0" in e.residual_latex


def test_residual_of_trigonometric_scalars_and_shapes():
    a, b = sp.symbols("a b", real=True)
    r = residual(sp.sin(a) ** 2 + sp.cos(a) ** 2 + b, b + 1)
    assert r == 0
    with pytest.raises(ValueError):
        residual(sp.Matrix([a, b]), sp.Matrix([[a, b]]))


def test_example_point_differs_exactly_in_physical_ranges():
    pf, d = _small_proof()
    (e,) = pf.errata
    ex = e.example
    assert ex is not None
    point = {s: sp.sympify(ex["point"][str(s)]) for s in d["printed"].free_symbols | d["derived"].free_symbols}
    for s, v in point.items():
        if s in (d["th"], d["lam"]):
            assert -sp.pi < v <= sp.pi  # an angle
        if s == d["c"]:
            assert 10 <= v <= 500  # a positive length
    p, q = d["printed"].xreplace(point), d["derived"].xreplace(point)
    diff = (p - q).applyfunc(sp.simplify)
    assert diff != sp.zeros(2, 1)
    assert any(x != 0 and x.is_nonzero for x in diff)
    assert [sp.simplify(sp.sympify(x) - y) for x, y in zip(ex["printed"], p, strict=True)] == [0, 0]
    assert [sp.simplify(sp.sympify(x) - y) for x, y in zip(ex["derived"], q, strict=True)] == [0, 0]


def test_example_respects_declared_ranges():
    pf = Proof("ranges")
    (c,) = pf.parameters("c")
    (w,) = pf.inputs("omega")
    pf.example_ranges(c=(sp.Rational(1, 20), sp.Rational(1, 2)), omega=(-1, 1))
    pf.printed("(35)", c * w + 1, 1)
    pf.check()
    (e,) = pf.errata
    point = {k: sp.sympify(v) for k, v in e.example["point"].items()}
    assert sp.Rational(1, 20) < point["c"] < sp.Rational(1, 2) and -1 < point["omega"] < 1
    assert sp.sympify(e.example["printed"]) - sp.sympify(e.example["derived"]) == point["c"] * point["omega"] != 0


def test_paper_form_dots_rates_and_drops_time():
    t = sp.Symbol("t", real=True)
    x = sp.Function("x_f", real=True)(t)
    shown = paper_form(x.diff(t) + x, [(x, sp.Symbol("x_{fi}"))])
    assert sp.latex(shown) in (r"x_{fi} + \dot{x_{fi}}", r"\dot{x_{fi}} + x_{fi}")


def test_markdown_shows_as_printed_derived_and_residual():
    pf, _ = _small_proof()
    table = errata_table(pf.errata)
    assert "as printed" in table and "printed − derived" in table and r"v_{fi}\cos\theta_l" in table
    doc = render(pf, "test.py")
    assert "As printed in the paper:" in doc and "Printed − derived:" in doc and "Example (exact" in doc


@pytest.mark.parametrize("path", DERIVATIONS, ids=lambda p: p.name)
def test_every_erratum_of_the_derivations_has_the_paper_equation(path: Path, paper_check):
    _, out = paper_check  # the session's `fabc check --json` of derivations/ (tests/conftest.py)
    (entry,) = [f for f in out["files"] if Path(f["path"]).name == path.name]
    assert entry["error"] is None
    errata = [e for e in out["errata"] if Path(e["file"]).name == path.name]
    for e in errata:
        assert e["as_printed_latex"] and e["as_printed_latex"].strip(), e["equation"]
        assert e["residual"] and e["residual_latex"] and e["derived_paper_latex"], e["equation"]
        assert e["example"] is not None, e["equation"]


# --------------------------------------------------------------------------------------------------
# Errata counted honestly (issue 35, item 6): distinct errors, repeats, inconsistencies, the source text
# --------------------------------------------------------------------------------------------------


def _counting_proof() -> Proof:
    """Four printed claims, each refuted by a wrong term, declared as: an error of its own, a repeat of it, one that
    holds under another reading, and one whose transcription restored the source text's lost dots."""
    pf = Proof("counting")
    a, b = pf.inputs("a b")
    pf.printed("(12)", a + 2 * b, a + b, note="2b for b")
    pf.printed("(13)", sp.Matrix([a + 2 * b, a]), sp.Matrix([a + b, a]), note="as Eq. (12)", inherits="(12)")
    pf.printed("(3)", a - b, a + b, note="sign of b", reading="b measured the other way")
    pf.printed("(17)", 3 * a, a, note="3a for a", transcription="the recovered text lost a dot")
    pf.check()
    return pf


def test_errata_are_counted_as_distinct_repeats_and_inconsistencies():
    from toolkit.proof.claims import errata_counts, errata_phrase, erratum_kind

    pf = _counting_proof()
    assert [r.status for r in pf.results.values()] == [Status.ERRATUM] * 4  # verdicts never read the counting
    records = [e.to_json() for e in pf.errata]
    assert [erratum_kind(r) for r in records] == ["erratum", "inherited", "inconsistency", "erratum"]
    assert errata_counts(records) == {"refuted": 4, "distinct": 2, "inherited": 1, "inconsistency": 1}
    assert errata_phrase(records) == "2 distinct, 1 repeating one of them, 1 holding under another reading"
    assert errata_phrase([]) == ""


def test_the_counting_fields_survive_json_and_an_older_record_reads_as_an_erratum():
    from toolkit.proof.claims import Erratum, erratum_text

    pf = _counting_proof()
    for e in pf.errata:
        assert Erratum.from_json(e.to_json()) == e
    old = {k: v for k, v in pf.errata[1].to_json().items() if k not in ("inherits", "reading", "transcription")}
    assert Erratum.from_json(old).kind == "erratum"
    text = erratum_text(pf.errata[3].to_json())
    # the source text's loss is said apart from what is wrong, and named as no error of the paper
    assert text.startswith("3a for a;") and "source text, not an error of the paper: the recovered text lost" in text
    assert "repeats the error of Eq. (12)" in erratum_text(pf.errata[1].to_json())
    assert "holds under another reading" in erratum_text(pf.errata[2].to_json())


def test_an_erratum_cannot_both_repeat_another_and_hold_under_another_reading():
    from toolkit.proof import ProofError

    pf = Proof("both")
    (a,) = pf.inputs("a")
    with pytest.raises(ProofError, match="not both"):
        pf.printed("(1)", 2 * a, a, inherits="(0)", reading="another")
    with pytest.raises(ProofError, match="inherits must be a string"):
        pf.printed("(2)", 2 * a, a, inherits=12)


def test_the_counting_fields_cross_to_the_judge(tmp_path):
    """A proof file's counting fields reach the judge's errata (the file runs in its own process, the judge replays
    its statement): the fields are part of the statement, not lost at the boundary."""
    from toolkit.proof.loader import run_files

    f = tmp_path / "counting.py"
    f.write_text("import sympy as sp\nfrom toolkit.proof import Proof\npf = Proof('counting')\n"
                 "a, b = pf.inputs('a b')\n"
                 "pf.printed('(12)', a + 2 * b, a + b, note='2b for b', transcription='a dot lost')\n"
                 "pf.printed('(13)', a + 2 * b, a + b, note='as (12)', inherits='(12)')\n"
                 "pf.printed('(3)', a - b, a + b, note='sign', reading='b the other way')\n", encoding="utf-8")
    (report,) = run_files([f], write=False, jobs=1)
    assert report.error is None
    got = [(e.equation, e.kind, e.transcription, e.inherits, e.reading) for e in report.errata]
    assert got == [("(12)", "erratum", "a dot lost", "", ""), ("(13)", "inherited", "", "(12)", ""),
                   ("(3)", "inconsistency", "", "", "b the other way")]


def test_the_papers_errata_are_counted_as_the_derivations_declare(paper_check):
    """The paper's refuted equations: Eq. (13) and (16) repeat Eq. (12)'s error; Eq. (3) and (35) hold under
    another reading of where l is measured from, and Eq. (25) for FABC under the paper's own design kappa_2 =
    kappa_3; no note of what is wrong speaks of the lost dots (they are the source text's, said apart)."""
    from toolkit.proof.claims import erratum_kind

    _, out = paper_check
    kinds = {e["equation"]: erratum_kind(e) for e in out["errata"]}
    assert {q for q, k in kinds.items() if k == "inherited"} == {"(13)", "(16)"}
    assert {q for q, k in kinds.items() if k == "inconsistency"} == {"(3)", "(35)", "(25), FABC"}
    assert all(e["inherits"] == "(12)" for e in out["errata"] if e["equation"] in ("(13)", "(16)"))
    assert not any("lost the dot" in e["note"] for e in out["errata"])
    assert sum("lost the dots" in e["transcription"] for e in out["errata"]) >= 5
