"""The proof checker: true claims verify, false ones are refuted with counterexamples that really violate them
(checked here with plain floating point, independently of the checker), malformed proofs give clear errors."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from toolkit.proof import Proof, ProofError, Status
from toolkit.proof.loader import run_file

ROOT = Path(__file__).resolve().parents[1]


def _only(pf: Proof):
    (res,) = pf.check()
    return res


def test_false_quadratic_claim_is_refuted_with_a_real_counterexample():
    pf = Proof("t")
    x, y = pf.states("x y")
    (k,) = pf.parameters("k")
    pf.sign("not definite", k * x**2 - 3 * x * y + y**2, "positive definite")
    res = _only(pf)
    assert res.status is Status.REFUTED
    p = res.counterexample
    assert p["k"] > 0
    assert p["k"] * p["x"] ** 2 - 3 * p["x"] * p["y"] + p["y"] ** 2 <= 0


def test_false_trig_identity_is_refuted():
    pf = Proof("t")
    (a,) = pf.states("a")
    pf.identity("double angle, wrongly", sp.sin(2 * a), 2 * sp.sin(a))
    res = _only(pf)
    assert res.status is Status.REFUTED
    assert abs(math.sin(2 * res.counterexample["a"]) - 2 * math.sin(res.counterexample["a"])) > 1e-6


def test_true_trig_claims_verify():
    pf = Proof("t")
    a, b = pf.states("a b")
    pf.identity("cos addition", sp.cos(a + b), sp.cos(a) * sp.cos(b) - sp.sin(a) * sp.sin(b))
    pf.identity("Pythagoras", sp.sin(a) ** 2 + sp.cos(a) ** 2, 1)
    pf.sign("1 - cos a >= 0", 1 - sp.cos(a), "positive semidefinite", states=[a])
    assert [r.status for r in pf.check()] == [Status.VERIFIED] * 3


def test_missing_state_refutes_definiteness():
    pf = Proof("t")
    x, _y = pf.states("x y")
    pf.sign("x^2 is not definite in (x, y)", x**2, "positive definite")
    res = _only(pf)
    assert res.status is Status.REFUTED
    assert res.counterexample["y"] != 0 and res.counterexample["x"] == 0


def test_indefinite_needs_both_signs():
    pf = Proof("t")
    x, y = pf.states("x y")
    pf.sign("xy takes both signs", x * y, "indefinite")
    pf.sign("x^2 + y^2 does not", x**2 + y**2, "indefinite")
    a, b = pf.check()
    assert a.status is Status.VERIFIED
    assert b.status is Status.INCONCLUSIVE


def test_time_varying_parameter_enters_the_derivative():
    pf = Proof("t")
    (x,) = pf.states("x")
    (k,) = pf.time_varying("k")
    dV = pf.derivative("dV/dt", k * x**2, {x: -x}, equals=sp.diff(k, sp.Symbol("t", real=True)) * x**2 - 2 * k * x**2)
    pf.sign("not <= 0 when k grows", dV.value, "negative semidefinite")
    a, b = pf.check()
    assert a.status is Status.VERIFIED
    assert b.status is Status.REFUTED
    rate = next(v for name, v in b.counterexample.items() if name.startswith("d/dt"))
    assert rate > 0


symmetric = st.lists(st.integers(-5, 5), min_size=6, max_size=6)


@settings(max_examples=40, deadline=None)
@given(symmetric)
def test_definiteness_agrees_with_eigenvalues(entries):
    a, b, c, d, e, f = entries
    Q = np.array([[a, b, c], [b, d, e], [c, e, f]], dtype=float)
    lo = np.linalg.eigvalsh(Q)[0]
    if abs(lo) < 1e-9:
        return  # singular: not definite, covered by test_missing_state_refutes_definiteness
    pf = Proof("t")
    xs = sp.Matrix(pf.states("x y z"))
    pf.sign("Q", sp.expand((xs.T * sp.Matrix(Q.astype(int)) * xs)[0]), "positive definite")
    res = _only(pf)
    assert res.status is (Status.VERIFIED if lo > 0 else Status.REFUTED)


def test_kanayama_example_verifies():
    rep = run_file(ROOT / "derivations" / "kanayama_1990.py", write=False)
    assert rep.error is None
    assert rep.results and all(r.status is Status.VERIFIED for r in rep.results)


def _write(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "my_proof.py"
    p.write_text(textwrap.dedent(body))
    return p


def test_file_that_raises_names_file_and_line(tmp_path):
    p = _write(tmp_path, """\
        from toolkit.proof import Proof
        pf = Proof("x")
        1 / 0
        """)
    rep = run_file(p, write=False)
    assert rep.failed
    assert f"{p}:3" in rep.error and "ZeroDivisionError" in rep.error


def test_undeclared_symbol_names_file_line_and_claim(tmp_path):
    p = _write(tmp_path, """\
        import sympy as sp
        from toolkit.proof import Proof
        pf = Proof("x")
        (x,) = pf.states("x")
        q = sp.Symbol("q")
        pf.identity("uses q", x + q, q + x)
        """)
    rep = run_file(p, write=False)
    assert f"{p}:6" in rep.error and "claim 'uses q'" in rep.error and "undeclared symbol(s) q" in rep.error


def test_claim_about_undeclared_state(tmp_path):
    p = _write(tmp_path, """\
        from toolkit.proof import Proof
        pf = Proof("x")
        (x,) = pf.states("x")
        (k,) = pf.parameters("k")
        pf.derivative("V along k", x**2, {k: -k}, equals=0)
        """)
    rep = run_file(p, write=False)
    assert f"{p}:5" in rep.error and "'k', which is not a declared state" in rep.error


def test_sign_claim_with_non_state_and_unknown_kind():
    pf = Proof("x")
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    with pytest.raises(ProofError, match="'k' is not a declared state"):
        pf.sign("bad", x**2, "positive definite", states=[k])
    with pytest.raises(ProofError, match="unknown sign kind 'positive'"):
        pf.sign("bad", x**2, "positive")


def test_file_without_a_proof(tmp_path):
    rep = run_file(_write(tmp_path, "x = 1\n"), write=False)
    assert "defines no Proof" in rep.error


def test_markdown_written_whole_beside_the_file(tmp_path):
    p = _write(tmp_path, """\
        from toolkit.proof import Proof
        pf = Proof("Tiny")
        (x,) = pf.states("x")
        pf.sign("x^2 >= 0", x**2, "positive semidefinite")
        """)
    rep = run_file(p)
    md = (tmp_path / "my_proof.md").read_text()
    assert rep.written == (str(tmp_path / "my_proof.md"),)
    assert md.startswith("# Tiny") and "verified" in md and "x^{2}" in md
    assert not list(tmp_path.glob(".*.tmp"))
