"""Assumptions on parameters (``pf.assume``) and regions of the states (``region=``) in every claim kind: they enter
the quantified statement, the certificates may use them, and every counterexample satisfies them (re-checked here
in exact rationals, independently of the checker)."""

from __future__ import annotations

from fractions import Fraction

import pytest
import sympy as sp

from toolkit.proof import Proof, ProofError, Status


def _point(res) -> dict[str, Fraction]:
    return {k: Fraction(v) for k, v in res.counterexample_exact.items()}


def test_a_gain_condition_decides_a_quadratic_form():
    pf = Proof("k > 1")
    x, y = pf.states("x y")
    (k,) = pf.parameters("k")
    pf.assume(k > 1)
    pf.sign("(k - 1) x^2 + y^2 > 0 for k > 1", (k - 1) * x**2 + y**2, "positive definite")
    pf.sign("(k - 2) x^2 + y^2 > 0 for k > 1 (false at k = 3/2)", (k - 2) * x**2 + y**2, "positive definite")
    true, false = pf.check()
    assert true.status is Status.VERIFIED and "with k - 1 > 0" in true.statement
    assert false.status is Status.REFUTED
    p = _point(false)
    # the counterexample satisfies the assumption and violates the claim, in exact arithmetic
    assert p["k"] > 1 and (p["k"] - 2) * p["x"] ** 2 + p["y"] ** 2 <= 0 and (p["x"], p["y"]) != (0, 0)


def test_a_product_of_parameters_is_used_as_stated():
    pf = Proof("Kp > m g l")
    q, p_ = pf.states("q p")
    Kp, m, g, l = pf.parameters("K_p m g l")
    pf.assume(Kp > m * g * l)
    pf.sign("robot PD energy", (Kp - m * g * l) * q**2 / 2 + p_**2 / 2, "positive definite")
    (res,) = pf.check()
    assert res.status is Status.VERIFIED


def test_identity_and_derivative_counterexamples_respect_assumptions_and_regions():
    pf = Proof("refutations in the allowed set")
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.assume(k > 5)
    pf.identity("k x = 5 x (false for k > 5)", k * x, 5 * x)
    pf.identity("x = 1 on x > 2 (false)", x, 1, region=x > 2)
    pf.derivative("d(x^2)/dt = -2 x^2 along x' = -k x (false for k > 5)", x**2, {x: -k * x}, equals=-2 * x**2)
    pf.derivative("on the region x > 3", x**2, {x: -k * x}, equals=-2 * k * x**2, region=x > 3)
    r1, r2, r3, r4 = pf.check()
    assert r1.status is Status.REFUTED and _point(r1)["k"] > 5 and _point(r1)["x"] != 0
    assert r2.status is Status.REFUTED and _point(r2)["x"] > 2
    assert r3.status is Status.REFUTED and _point(r3)["k"] > 5
    assert r4.status is Status.VERIFIED and "on the region x - 3 > 0" in r4.statement


def test_a_region_makes_a_local_claim_true():
    pf = Proof("regions")
    x, y = pf.states("x y")
    pf.sign("500 - x^2 - y^2 >= 0 on the disk", 500 - x**2 - y**2, "positive semidefinite",
            region=x**2 + y**2 < 500)
    pf.sign("... but not off it", 500 - x**2 - y**2, "positive semidefinite")
    pf.sign("x^2 - x^4/10^4 > 0 on |x| < 100", x**2 - x**4 / 10**4, "positive definite", states=[x],
            region=x**2 < 10**4)
    pf.sign("x y takes both signs on the unit disk", x * y, "indefinite", region=x**2 + y**2 < 1)
    on, off, local, indefinite = pf.check()
    assert on.status is Status.VERIFIED and "on the region" in on.statement
    assert off.status is Status.REFUTED
    assert local.status is Status.VERIFIED
    assert indefinite.status is Status.VERIFIED


def test_symbolic_and_infinite_bounds():
    pf = Proof("bounds")
    (a,) = pf.parameters("a")
    (z,) = pf.states("z", bounds={"z": (-a, a)})
    pf.sign("a^2 - z^2 >= 0 for |z| < a", a**2 - z**2, "positive semidefinite")
    pf2 = Proof("(1, oo)")
    (w,) = pf2.states("w", bounds={"w": (1, sp.oo)})
    pf2.sign("w - 1 >= 0 for w > 1", w - 1, "positive semidefinite")
    pf2.sign("log(w) >= 0 for w > 1", sp.log(w), "positive semidefinite")
    (r,) = pf.check()
    assert r.status is Status.VERIFIED and "a + z > 0" in r.statement
    assert [x.status for x in pf2.check()] == [Status.VERIFIED, Status.VERIFIED]


def test_contradictory_assumptions_never_verify():
    pf = Proof("empty")
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.assume(k > 2, k < 1)
    pf.sign("anything, vacuously", -(x**2), "positive semidefinite")
    (res,) = pf.check()
    assert res.status is Status.INCONCLUSIVE and "contradictory" in res.method


def test_assumption_mistakes_are_named():
    pf = Proof("mistakes")
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    with pytest.raises(ProofError, match="involves the state"):
        pf.assume(x > 1)
    with pytest.raises(ProofError, match="relation"):
        pf.assume(sp.Eq(k, 1))
    with pytest.raises(ProofError, match="always false"):
        pf.assume(k < 0)  # SymPy already knows k > 0
    q = sp.Symbol("q", positive=True)
    with pytest.raises(ProofError, match="undeclared symbol 'q'"):
        pf.assume(k > q)
    pf.sign("a region that is not a relation", x**2, "positive semidefinite", region=x)
    (res,) = pf.check()
    assert res.status is Status.ERROR and "relation" in res.method


def test_a_simplified_derivative_value_feeds_the_next_claim():
    # the chain rule leaves sin^2 + cos^2 - 1 terms; .value carries the claimed, simpler form once it is shown equal
    pf = Proof("value")
    x, th = pf.states("x th")
    (k,) = pf.parameters("k")
    V = x**2 * (sp.sin(th) ** 2 + sp.cos(th) ** 2)
    dV = pf.derivative("dV/dt", V, {x: -k * x, th: 1}, equals=-2 * k * x**2)
    assert dV.value == -2 * k * x**2
    pf.sign("dV/dt <= 0", dV.value, "negative semidefinite")
    assert [r.status for r in pf.check()] == [Status.VERIFIED, Status.VERIFIED]
