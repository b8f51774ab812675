"""toolkit.symbolic.trig: the trigonometric normal form against numerical evaluation and SymPy's trigsimp."""

from __future__ import annotations

import random

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from toolkit.symbolic.trig import trig_normal_form

a, b, x, y = sp.symbols("a b x y", real=True)
ANGLES = (a, b, a + b, a - b, 2 * a)
LEAVES = [x, y, sp.Integer(2), sp.Rational(-1, 3), *(f(u) for u in ANGLES for f in (sp.sin, sp.cos))]


@st.composite
def trig_polynomials(draw, depth: int = 3) -> sp.Expr:
    if depth == 0 or draw(st.booleans()):
        return draw(st.sampled_from(LEAVES))
    left, right = draw(trig_polynomials(depth - 1)), draw(trig_polynomials(depth - 1))
    op = draw(st.sampled_from(["+", "*", "-", "**2"]))
    return {"+": left + right, "*": left * right, "-": left - right, "**2": left**2}[op]


def _values(seed: int) -> dict[sp.Symbol, sp.Float]:
    rng = random.Random(seed)
    return {s: sp.Float(rng.uniform(-3, 3), 30) for s in (a, b, x, y)}


def _max_cosine_power(expr: sp.Expr) -> int:
    return max((p.exp for p in expr.atoms(sp.Pow) if isinstance(p.base, sp.cos) and p.exp.is_Integer), default=1)


@settings(max_examples=60, deadline=None)
@given(trig_polynomials(), st.integers(0, 2**32 - 1))
def test_normal_form_is_equal_and_of_degree_one_in_each_cosine(expr, seed):
    nf = trig_normal_form(expr)
    at = _values(seed)
    assert abs(sp.N((expr - nf).subs(at), 30)) < 1e-20
    assert _max_cosine_power(nf) <= 1


@settings(max_examples=40, deadline=None)
@given(trig_polynomials(), trig_polynomials(), st.integers(0, 2**32 - 1))
def test_an_expression_independent_of_an_angle_comes_out_free_of_it(f, g, seed):
    """``f(x, y) + g * (sin^2 a + cos^2 a - 1)`` does not depend on ``a`` once ``f`` does not: neither may its
    normal form (the property the elimination of the follower's heading rests on)."""
    f = f.subs({a: x, b: y})  # free of the angles
    expr = f + g * (sp.sin(a) ** 2 + sp.cos(a) ** 2 - 1)
    nf = trig_normal_form(expr)
    assert a not in nf.free_symbols and b not in nf.free_symbols
    assert sp.expand(nf - trig_normal_form(f)) == 0


def test_quotients_and_what_it_leaves_alone():
    q = (sp.cos(a) ** 3 + x) / (1 + y**2)
    assert sp.expand(trig_normal_form(q) * (1 + y**2) - (sp.cos(a) - sp.cos(a) * sp.sin(a) ** 2 + x)) == 0
    inside = sp.sqrt(sp.cos(a)) * sp.cos(a) ** 2
    assert sp.simplify(trig_normal_form(inside) - inside) == 0  # returned as it is (expanded), still equal
    assert trig_normal_form(x**2 + 1) == x**2 + 1
    assert trig_normal_form(sp.cos(a) ** 2 + sp.sin(a) ** 2) == 1


@pytest.mark.parametrize("convention_name", ["LEADER_AXLE_CENTRE", "AHEAD_OF_LEADER_POINT"])
def test_the_error_dynamics_equal_sympys_trigsimp(convention_name):
    """The derived Eq. (13) in the paper's variables equals what SymPy's trigsimp (the former path) gives."""
    from toolkit.symbolic import error_dynamics as ed
    from toolkit.symbolic.formation import Convention

    dyn = ed._derive_error_dynamics(Convention[convention_name], 2, False)
    v = dyn.variables
    xf, yf, thf = ed.POSE_SYMBOLS
    pose = {dyn.follower.x: xf, dyn.follower.y: yf, dyn.follower.theta: thf,
            dyn.leader.theta: v.lam + thf, dyn.alpha_of_t: v.gam - v.lam}
    xd, yd = (q.subs(pose).subs(dyn.l_of_t, v.l) for q in dyn.desired)
    inverse = {
        dyn.leader.x: sp.solve(sp.Eq(xd - xf, sp.cos(thf) * v.e_x - sp.sin(thf) * v.e_y), dyn.leader.x)[0],
        dyn.leader.y: sp.solve(sp.Eq(yd - yf, sp.sin(thf) * v.e_x + sp.cos(thf) * v.e_y), dyn.leader.y)[0],
    }
    for derived, world in zip(dyn.rates, dyn.rates_world, strict=True):
        r = world.subs(dyn.to_paper_variables()).subs(pose).subs(dyn.l_of_t, v.l).subs(inverse)
        reference = sp.trigsimp(sp.simplify(sp.expand_trig(sp.expand(r))))
        assert not reference.free_symbols & {xf, yf, thf}
        assert sp.expand(derived - reference) == 0
