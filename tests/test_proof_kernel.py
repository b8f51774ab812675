"""The trusted kernel on its own: hand-made certificates, true and false.  A bogus certificate must be rejected
whatever it claims, so these tests feed the kernel goals and certificates no decision procedure would produce
(several are the reproducers of an adversarial review)."""

from __future__ import annotations

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from toolkit.proof import certificates as cert
from toolkit.proof import kernel

x, y, z, p, t = sp.symbols("x y z p t", real=True)
ONE = sp.Integer(1)
#: Exactly 0, but SymPy does not simplify it on its own.
HIDDEN_ZERO = sp.sin(sp.pi / 7) ** 2 + sp.cos(sp.pi / 7) ** 2 - 1


def var(s, role="state", sign="real", lo=None, hi=None, origin=None):
    return kernel.Variable(s, role, sign, lo, hi, origin)


def verdict(goal, certificate):
    try:
        return kernel.check(goal, certificate).status
    except kernel.Rejected:
        return "rejected"


# ----------------------------------------------------------------------------------------------------- identities


@pytest.mark.parametrize("expr", [
    sp.sin(2 * x) - 2 * sp.sin(x) * sp.cos(x),
    sp.cos(x + y) - sp.cos(x) * sp.cos(y) + sp.sin(x) * sp.sin(y),
    sp.tan(x) - sp.sin(x) / sp.cos(x),
    sp.exp(x + y) - sp.exp(x) * sp.exp(y),
    sp.cosh(x) ** 2 - sp.sinh(x) ** 2 - 1,
    sp.sin(x / 2) ** 2 - (1 - sp.cos(x)) / 2,
    sp.sin(sp.sin(2 * x)) - sp.sin(2 * sp.sin(x) * sp.cos(x)),
    (x**2 - 1) / (x - 1) - (x + 1),
    sp.sin(x) ** 4 - sp.cos(x) ** 4 - sp.sin(x) ** 2 + sp.cos(x) ** 2,
])
def test_normal_form_proves_true_identities(expr):
    # for all real x, y: expr = 0 wherever defined (each a textbook identity)
    assert kernel.is_zero(expr)


@pytest.mark.parametrize("expr", [sp.sin(2 * x) - 2 * sp.sin(x), sp.cos(x) ** 2 - sp.sin(x) ** 2 - 1,
                                  sp.exp(2 * x) - 2 * sp.exp(x)])
def test_normal_form_never_proves_false_identities(expr):
    assert not kernel.is_zero(expr)


def test_floats_are_refused_by_the_kernel():
    goal = kernel.Goal("sign", (var(x),), sp.Float(0.25) * x**2, "positive semidefinite", (x,))
    assert verdict(goal, cert.Terms((sp.Float(0.25) * x**2,))) == "rejected"


def test_counterexample_must_really_differ_and_lie_in_the_domain():
    goal = kernel.Goal("identity", (var(x, lo=sp.Integer(0), hi=sp.Integer(1)),), sp.sin(x) - x)
    assert verdict(goal, cert.Counterexample(((x, sp.Rational(1, 2)),))) == "refuted"
    assert verdict(goal, cert.Counterexample(((x, sp.Integer(2)),))) == "rejected"  # outside (0, 1)
    assert verdict(goal, cert.Counterexample(((x, sp.Integer(0)),))) == "rejected"  # on the open bound, and 0 there


def test_a_true_identity_is_not_refuted_through_complex_intermediates():
    # review H1: sqrt(x) sqrt(y) = sqrt(xy) where both are real; at (-1, -1) SymPy computes I*I = -1
    goal = kernel.Goal("identity", (var(x), var(y)), sp.sqrt(x) * sp.sqrt(y) - sp.sqrt(x * y))
    assert verdict(goal, cert.Counterexample(((x, -ONE), (y, -ONE)))) == "rejected"


def test_floor_and_ceiling_are_not_evaluated_exactly_at_irrational_points():
    # review H2: SymPy guesses ceiling(HIDDEN_ZERO + pi 10^-200) = 0; the identity ceiling(x) = 1 holds on (0, 1)
    goal = kernel.Goal("identity", (var(x, lo=sp.Integer(0), hi=ONE),), sp.ceiling(x) - 1)
    assert verdict(goal, cert.Counterexample(((x, HIDDEN_ZERO + sp.pi / 10**200),))) == "rejected"


RADICAND = x**2 + y + 1  # not a rational number: its roots are generators of the sparse ring


def _ring_says_zero(e: sp.Expr) -> bool:
    num, _den, bases = kernel._fraction(kernel._rewrite(sp.sympify(e)))
    return kernel._ring_zero(num, bases)


@pytest.mark.parametrize("expr", [
    sp.sqrt(RADICAND) * (x + 1) * sp.sqrt(RADICAND + 0 * x) - RADICAND * (x + 1),
    sp.sqrt(sp.sqrt(RADICAND) + 2) ** 4 - RADICAND - 4 * sp.sqrt(RADICAND) - 4,  # a root inside a radicand
    sp.cbrt(RADICAND) ** 3 * sp.cos(x) ** 2 + RADICAND * sp.sin(x) ** 2 - RADICAND,
    (x + y) ** 5 - sp.expand((x + y) ** 5),
])
def test_the_sparse_ring_proves_identities_through_roots(expr):
    assert _ring_says_zero(expr) and kernel.is_zero(expr)


@pytest.mark.parametrize("expr", [
    RADICAND ** sp.Rational(-1, 2) * RADICAND ** sp.Rational(-1, 2) * RADICAND ** 2 - RADICAND**2,  # 1/R R^2 = R
    sp.sqrt(RADICAND) - RADICAND,
    sp.sqrt(sp.sqrt(RADICAND) + 2) ** 2 - sp.sqrt(RADICAND),
    sp.cos(x) ** 2 - 1,
])
def test_the_sparse_ring_never_proves_a_false_identity(expr):
    assert not _ring_says_zero(expr) and not kernel.is_zero(expr)


_ATOMS = [x, y, sp.sqrt(RADICAND), sp.sin(x), sp.cos(x), (y**2 + 2) ** sp.Rational(3, 2), sp.exp(y), sp.Rational(3, 7)]
_trees = st.recursive(st.sampled_from(_ATOMS), lambda sub: st.one_of(
    st.tuples(sub, sub).map(lambda ab: ab[0] + ab[1]), st.tuples(sub, sub).map(lambda ab: ab[0] * ab[1]),
    sub.map(lambda a: a**2), sub.map(lambda a: a - 2)), max_leaves=12)


@settings(max_examples=60, deadline=None)
@given(tree=_trees, atom=st.sampled_from(_ATOMS[:-1]), num=st.integers(-9, 9).filter(bool), den=st.integers(1, 9))
def test_the_sparse_ring_agrees_with_sympys_expansion_and_sees_any_perturbation(tree, atom, num, den):
    # tree - expand(tree) is 0 (SymPy's own algebra is the reference); adding (num/den) atom, nonzero at x = 7/5,
    # y = 2/3 (checked with 30 digits), must never be proved 0
    diff = tree - sp.expand(tree)
    assert _ring_says_zero(diff) and kernel.is_zero(diff)
    wrong = diff + sp.Rational(num, den) * atom
    assert abs(sp.N(wrong.xreplace({x: sp.Rational(7, 5), y: sp.Rational(2, 3)}), 30)) > 1e-3
    assert not _ring_says_zero(wrong) and not kernel.is_zero(wrong)


# ---------------------------------------------------------------------------------------------------- sign claims


def test_terms_certificate_checks_signs_and_the_sum():
    k = sp.Symbol("k", positive=True)
    env = (var(x), var(k, "parameter", "positive"))
    goal = kernel.Goal("sign", env, k * x**2 + 2 * k, "positive semidefinite", (x,))
    assert verdict(goal, cert.Terms((k * x**2, 2 * k))) == "verified"
    assert verdict(goal, cert.Terms((k * x**2, k))) == "rejected"  # does not add up
    bad = kernel.Goal("sign", env, k * x**2 - 2 * k, "positive semidefinite", (x,))
    assert verdict(bad, cert.Terms((k * x**2, -2 * k))) == "rejected"  # -2k has no sign >= 0


def test_assumptions_stronger_than_the_declared_sign_are_refused():
    # review H4: a positive Symbol declared "real" would let SymPy turn Abs(x) into x
    xp = sp.Symbol("x", positive=True)
    goal = kernel.Goal("sign", (var(xp), var(z, "parameter")), xp, "positive semidefinite", (xp,))
    junk = sp.sin(z) ** 2 + sp.cos(z) ** 2 - 1
    assert verdict(goal, cert.Terms((sp.Abs(xp + junk),))) == "rejected"


def test_sylvester_requires_a_defined_expression():
    # review H5: f(0) = 0/0 is not 0
    f = x**2 + (sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1) / x
    goal = kernel.Goal("sign", (var(x),), f, "positive definite", (x,))
    assert verdict(goal, cert.Sylvester(sp.ImmutableMatrix([[1]]), (cert.Terms((ONE,), True),))) == "rejected"


def test_sylvester_decides_definiteness_and_rejects_wrong_minors():
    goal = kernel.Goal("sign", (var(x), var(y)), x**2 + x * y + y**2, "positive definite", (x, y))
    Q = sp.ImmutableMatrix([[1, sp.Rational(1, 2)], [sp.Rational(1, 2), 1]])
    good = cert.Sylvester(Q, (cert.Terms((ONE,), True), cert.Terms((sp.Rational(3, 4),), True)))
    assert verdict(goal, good) == "verified"
    wrong_q = cert.Sylvester(sp.ImmutableMatrix([[1, 0], [0, 1]]), good.minors)
    assert verdict(goal, wrong_q) == "rejected"
    false = kernel.Goal("sign", (var(x), var(y)), x**2 + 3 * x * y + y**2, "positive definite", (x, y))
    Q3 = sp.ImmutableMatrix([[1, sp.Rational(3, 2)], [sp.Rational(3, 2), 1]])
    assert verdict(false, cert.Sylvester(Q3, (cert.Terms((ONE,), True), cert.Terms((sp.Rational(5, 4),), True)))) \
        == "rejected"


def test_duplicated_states_are_refused():
    # review H6: with the vector (x, x), x^T Q x says nothing about Q's signs
    goal = kernel.Goal("sign", (var(x),), 6 * x**2, "indefinite", (x, x))
    c = cert.QuadraticIndefinite(sp.ImmutableMatrix([[1, 2], [2, 1]]), 0, 1, cert.Terms((3 * ONE,), True))
    assert verdict(goal, c) == "rejected"


def test_witnesses_respect_the_declared_sign():
    # review H7: x > 0 never takes negative values
    goal = kernel.Goal("sign", (var(x, sign="positive"),), x, "indefinite", (x,))
    c = cert.Witnesses(((x, ONE),), ((x, -ONE),), cert.Terms((ONE,), True), cert.Terms((ONE,), True))
    assert verdict(goal, c) == "rejected"


def test_an_empty_domain_proves_nothing():
    # review H10: a positive k below a negative upper bound
    k = sp.Symbol("k", positive=True)
    upper = sp.asin(sp.Rational(1, 3)) - 1
    goal = kernel.Goal("sign", (var(x), var(k, "parameter", "positive", upper - 4, upper)), x**2 - k,
                       "positive semidefinite", (x,))
    assert verdict(goal, cert.Terms((x**2 - k,))) == "rejected"


def test_origin_is_the_literal_origin():
    # review H3: f = ceiling(x) - floor(x) is 0 at 0 and 1 elsewhere on (-1, 1); HIDDEN_ZERO is 0 written otherwise
    goal = kernel.Goal("sign", (var(x, lo=-ONE, hi=ONE),), sp.ceiling(x) - sp.floor(x), "positive definite", (x,))
    assert verdict(goal, cert.Counterexample(((x, HIDDEN_ZERO),))) == "rejected"


def test_interval_zero_set_with_an_open_end():
    # 1 - cos q = 2 sin(q/2)^2 vanishes on (-2 pi, 2 pi) only at 0: boxes up to the excluded ends
    q = sp.Symbol("q", real=True)
    env = (var(q, lo=-2 * sp.pi, hi=2 * sp.pi),)
    f = 1 - sp.cos(q)
    terms = cert.Terms((2 * sp.sin(q / 2) ** 2,))
    sep = cert.Separator(0, sp.Integer(2), sp.sin(q / 2), 2)
    half = [(-2 * sp.pi, -sp.pi), (-sp.pi, -sp.pi / 2), (-sp.pi / 2, 0), (0, sp.pi / 2), (sp.pi / 2, sp.pi),
            (sp.pi, 2 * sp.pi)]
    good = cert.Definite(terms, (sep,), (cert.IntervalBlock(q, 0, tuple(
        (sp.sympify(a), sp.sympify(b)) for a, b in [(-2 * sp.pi, -3 * sp.pi / 2), (-3 * sp.pi / 2, -sp.pi / 2),
                                                    (-sp.pi / 2, sp.pi / 2), (sp.pi / 2, 3 * sp.pi / 2),
                                                    (3 * sp.pi / 2, 2 * sp.pi)])),))
    goal = kernel.Goal("sign", env, f, "positive definite", (q,))
    assert verdict(goal, good) == "verified"
    # the same boxes on (-3 pi, 3 pi) do not cover, and wider boxes would hold the zero at 2 pi
    wide = kernel.Goal("sign", (var(q, lo=-3 * sp.pi, hi=3 * sp.pi),), f, "positive definite", (q,))
    assert verdict(wide, good) == "rejected"
    gap = cert.Definite(terms, (sep,), (cert.IntervalBlock(q, 0, tuple(
        (sp.sympify(a), sp.sympify(b)) for a, b in half[:2] + half[3:])),))
    assert verdict(goal, gap) == "rejected"


# ----------------------------------------------------------------------------------------------------- chain rule


def test_chain_rule_refuses_rates_for_constants_and_time():
    # review H9: "dt/dt = 0" and "dp/dt = 5" for a constant p must not verify
    zero, five = sp.Integer(0), sp.Integer(5)
    assert verdict(kernel.Goal("derivative", (var(t, "time"),), V=t, rates=((t, zero),), equals=zero, time=t),
                   cert.ChainRule()) == "rejected"
    assert verdict(kernel.Goal("derivative", (var(p, "parameter"),), V=p, rates=((p, five),), equals=five, time=t),
                   cert.ChainRule()) == "rejected"
    r = sp.Symbol("d/dt k(t)", real=True)
    assert verdict(kernel.Goal("derivative", (var(r, "rate"),), V=r, rates=(), equals=sp.Integer(0), time=t),
                   cert.ChainRule()) == "rejected"


def test_chain_rule_refuses_a_state_or_input_without_rate_and_a_derivative_inside_V():
    u = sp.Symbol("u", real=True)
    env = (var(x), var(u, "input"))
    assert verdict(kernel.Goal("derivative", env, V=x * u, rates=((x, -x),), equals=-x * u, time=t),
                   cert.ChainRule()) == "rejected"
    assert verdict(kernel.Goal("derivative", env, V=x * u, rates=((x, -x), (u, sp.Integer(0))), equals=-x * u, time=t),
                   cert.ChainRule()) == "verified"
    X = sp.Function("X", real=True)(t)
    Xs = sp.Symbol("X(t)", real=True)
    goal = kernel.Goal("derivative", (var(Xs, "input", origin=X),), V=sp.Derivative(X, t), rates=((X, -X),),
                       equals=X, time=t)
    assert verdict(goal, cert.Counterexample(((Xs, ONE),))) == "rejected"  # review H8


def test_time_varying_rates_are_arbitrary_and_enter_the_derivative():
    k = sp.Function("k", positive=True)(t)
    ks, kd = sp.Symbol("k(t)", positive=True), sp.Symbol("d/dt k(t)", real=True)
    env = (var(x), var(ks, "time-varying", "positive", origin=k), var(kd, "rate"))
    goal = kernel.Goal("derivative", env, V=k * x**2, rates=((x, -x),), equals=sp.diff(k, t) * x**2 - 2 * k * x**2,
                       time=t)
    assert verdict(goal, cert.ChainRule()) == "verified"
    held = kernel.Goal("derivative", env, V=k * x**2, rates=((x, -x),), equals=-2 * k * x**2, time=t)
    assert verdict(held, cert.ChainRule()) == "rejected"


# ------------------------------------------------------------------------------------ constraints (second review)


def test_monotonicity_is_not_proved_through_a_region():
    # f = x^2 - 1/4 on x > -1 restricted to the region x > 0 is false at x = 1/4; the slope 2x is >= 0 only on the
    # region, not along the path from the anchor -1
    g = kernel.Goal("sign", (var(x, lo=-ONE),), x**2 - sp.Rational(1, 4), "positive semidefinite", (x,),
                    constraints=(kernel.Constraint(x, True, "region"),), witness=((x, ONE),))
    c = cert.Cases(x, (cert.Piece(-ONE, None, True, False, cert.Monotone(True, cert.Terms((2 * x,)))),))
    assert verdict(g, c) == "rejected"
    assert verdict(g, cert.Counterexample(((x, sp.Rational(1, 4)),))) == "refuted"


def test_a_region_is_a_neighbourhood_of_the_origin_only_where_it_is_defined():
    # sqrt(x) + sqrt(y) < 1 lies in the closed quadrant, where x y >= 0: not indefinite
    g = kernel.Goal("sign", (var(x), var(y)), x * y, "indefinite", (x, y),
                    constraints=(kernel.Constraint(1 - sp.sqrt(x) - sp.sqrt(y), True, "region"),),
                    witness=((x, sp.Rational(1, 9)), (y, sp.Rational(1, 9))))
    Q = sp.ImmutableMatrix([[0, sp.Rational(1, 2)], [sp.Rational(1, 2), 0]])
    assert verdict(g, cert.QuadraticIndefinite(Q, 0, 1, cert.Terms((sp.Rational(1, 4),), True))) == "rejected"


def test_a_witness_must_lie_where_the_region_is_defined():
    # the region 1 + x sqrt(x - 1) > 0 is x >= 1, where x - 1/2 > 0: the witness x = 0 (0*sqrt(-1)) is outside
    g = kernel.Goal("sign", (var(x),), x - sp.Rational(1, 2), "indefinite", (x,),
                    constraints=(kernel.Constraint(1 + x * sp.sqrt(x - 1), True, "region"),), witness=((x, 2 * ONE),))
    w = cert.Witnesses(((x, 2 * ONE),), ((x, sp.Integer(0)),), cert.Terms((sp.Rational(3, 2),), True),
                       cert.Terms((sp.Rational(1, 2),), True))
    assert verdict(g, w) == "rejected"


def test_a_region_without_a_state_and_the_internal_kind_are_refused():
    a = sp.Symbol("a", positive=True)
    g = kernel.Goal("sign", (var(x), var(a, "parameter", "positive")), x**2 - (a - 1), "indefinite", (x,),
                    constraints=(kernel.Constraint(a - 1, True, "region"),), witness=((a, 2 * ONE),))
    w = cert.Witnesses(((x, a + 1),), ((x, sp.Integer(0)),), cert.Terms((a**2 + a + 2,), True),
                       cert.Terms((a - 1,), True))
    assert verdict(g, w) == "rejected"
    inner = kernel.Goal("sign", (var(x),), x**2 + 1, "positive", (x,))
    assert verdict(inner, cert.Terms((x**2, ONE), True)) == "rejected"
