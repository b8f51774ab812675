"""Fuzzy diagnostics (toolkit.fuzzy.diagnostics): rule firing against scikit-fuzzy's, the exact coverage gaps
against the engine's own firing at random points, and the control surface against point evaluations."""

from __future__ import annotations

import numpy as np
import pytest
import skfuzzy as fuzz
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from skfuzzy import control as ctrl

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy import (
    MamdaniSystem,
    PiecewiseLinear,
    Rule,
    Term,
    Trap,
    Tri,
    Variable,
    evaluate,
    kappa1_system,
    kappa23_system,
)
from toolkit.fuzzy.diagnostics import control_surface, coverage_gaps, rule_firing
from toolkit.sim.scenario import builtin_scenario, load_scenario


def test_rule_firing_is_skfuzzys_aggregate_firing():
    x = ctrl.Antecedent(np.linspace(0, 10, 21), "x")
    y = ctrl.Antecedent(np.linspace(-1, 1, 17), "y")
    out = ctrl.Consequent(np.linspace(0, 1, 11), "out")
    x["lo"], x["hi"] = fuzz.trimf(x.universe, [0, 0, 7]), fuzz.trapmf(x.universe, [3, 6, 10, 10])
    y["n"], y["p"] = fuzz.zmf(y.universe, -1, 0.5), fuzz.smf(y.universe, -0.5, 1)
    out["a"], out["b"] = fuzz.trimf(out.universe, [0, 0, 1]), fuzz.trimf(out.universe, [0, 1, 1])
    rules = [ctrl.Rule(x["lo"] & y["n"], out["a"]), ctrl.Rule(x["hi"] & ~y["n"], out["b"] % 0.5)]
    cs = ctrl.ControlSystem(rules)
    from toolkit.fuzzy.from_skfuzzy import from_skfuzzy

    mine = from_skfuzzy(cs)
    rng = np.random.default_rng(1)
    for a, b in rng.uniform([0, -1], [10, 1], size=(30, 2)):
        sim = ctrl.ControlSystemSimulation(cs)
        sim.input["x"], sim.input["y"] = a, b
        sim.compute()
        got = rule_firing(mine, {"x": np.array(a), "y": np.array(b)})
        for k, rule in enumerate(rules):
            weight = rule.consequent[0].weight
            assert got[k] == pytest.approx(rule.aggregate_firing[sim] * weight, abs=1e-12)


def _holey() -> MamdaniSystem:
    """Two inputs on [0, 10]; the rules leave x in (4, 6) with y above 5 uncovered (by hand)."""
    x = Variable("x", 0, 10, (Term("l", Tri(0, 0, 4)), Term("m", Tri(3, 5, 7)), Term("r", Tri(6, 10, 10))))
    y = Variable("y", 0, 10, (Term("lo", Trap(0, 0, 4, 5)), Term("hi", Trap(5, 6, 10, 10))))
    out = Variable("u", 0, 1, (Term("a", Tri(0, 0, 1)), Term("b", Tri(0, 1, 1))))
    rules = (Rule((("x", "l"),), "a"), Rule((("x", "r"),), "b"), Rule((("x", "m"), ("y", "lo")), "a"))
    return MamdaniSystem("holey", (x, y), out, rules, 0.5)


def test_a_hole_left_by_the_rules_is_found_exactly():
    gaps = coverage_gaps(_holey())
    # x in [4, 6] (neither l nor r fires there; m needs y in lo's support [0, 5)), y in [5, 10]
    assert len(gaps) == 1
    assert gaps[0].lower == pytest.approx((4.0, 5.0)) and gaps[0].upper == pytest.approx((6.0, 10.0))
    # a threshold widens it: l fires >= 0.5 only for x <= 2, r for x >= 8; m >= 0.5 for x in [4, 6], y <= 4.5
    weak = coverage_gaps(_holey(), 0.5)
    assert weak
    inside = [(3.0, 1.0), (7.0, 9.0), (5.0, 4.8)]
    assert all(any(b.contains(p) for b in weak) for p in inside)
    assert not any(b.contains((1.0, 9.0)) or b.contains((5.0, 2.0)) for b in weak)


@pytest.mark.parametrize("which", ["kappa1", "kappa23"])
def test_the_papers_rules_cover_their_universes(which):
    ranges = load_scenario(builtin_scenario("case_a")).controller.fuzzy
    system = kappa1_system(ranges) if which == "kappa1" else kappa23_system(ranges)
    assert coverage_gaps(system) == []


@st.composite
def systems(draw):
    def mf(lo, hi):
        if draw(st.booleans()):
            a, b, c = sorted(draw(st.lists(st.floats(lo - 2, hi + 2), min_size=3, max_size=3).filter(
                lambda v: all(d == 0 or d > 1e-9 for d in np.diff(np.sort(v))))))
            if (a == b and lo < a <= hi) or (b == c and lo <= c < hi):  # a vertical edge inside: not allowed
                return Tri(lo - 1, 0.5 * (lo + hi), hi + 1)
            return Tri(a, b, c)
        xs = np.sort(draw(st.lists(st.floats(lo, hi), min_size=3, max_size=6, unique=True).filter(
            lambda v: np.min(np.diff(np.sort(v))) > 1e-9)))
        ys = draw(st.lists(st.floats(0, 1), min_size=len(xs), max_size=len(xs)))
        return PiecewiseLinear(tuple(xs), tuple(ys))

    inputs = tuple(Variable(f"x{i}", 0, 10, tuple(Term(f"t{j}", mf(0, 10)) for j in range(draw(st.integers(1, 3)))))
                   for i in range(2))
    out = Variable("u", 0, 1, (Term("a", Tri(0, 0, 1)), Term("b", Tri(0, 1, 1))))
    rules = []
    for _ in range(draw(st.integers(1, 4))):
        ante = tuple((v.name, draw(st.sampled_from(v.term_names))) for v in inputs if draw(st.booleans()))
        ante = ante or ((inputs[0].name, inputs[0].term_names[0]),)
        neg = tuple(draw(st.booleans()) for _ in ante)
        rules.append(Rule(ante, draw(st.sampled_from(["a", "b"])), neg, draw(st.sampled_from([1.0, 0.7])),
                          connective=draw(st.sampled_from(["and", "or"]))))
    threshold = draw(st.sampled_from([0.0, 0.2, 0.6]))
    or_method = draw(st.sampled_from(["max", "probor"])) if threshold == 0 else "max"  # probor: exact at 0 only
    return MamdaniSystem("random", inputs, out, tuple(rules), 0.5, or_method=or_method), threshold


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(systems())
def test_gaps_are_where_the_engine_fires_below_the_threshold(case):
    system, threshold = case
    gaps = coverage_gaps(system, threshold)
    pts = np.random.default_rng(0).uniform(0, 10, size=(400, 2))
    firing = rule_firing(system, {"x0": pts[:, 0], "x1": pts[:, 1]}).max(axis=0)
    for p, f in zip(pts, firing, strict=True):
        in_gap = any(b.contains(tuple(p)) for b in gaps)
        near_face = any(b.contains(tuple(p)) != b.contains(tuple(p), margin=1e-6) for b in gaps)
        if near_face:
            continue
        weak = f <= 0.0 if threshold == 0 else f < threshold
        if abs(f - threshold) < 1e-9:
            continue
        assert in_gap == weak, (p, f, gaps)


def test_control_surface_is_the_systems_output():
    system = _holey()
    X, Y, Z = control_surface(system, 9)
    assert X.shape == Y.shape == Z.shape == (9, 9)
    i, j = 3, 7
    assert Z[i, j] == float(evaluate(system, {"x": np.array([X[i, j]]), "y": np.array([Y[i, j]])})[0])
    with pytest.raises(ToolkitValueError, match="exactly two inputs"):
        control_surface(MamdaniSystem("one", system.inputs[:1], system.output, system.rules[:2], 0.5))
    with pytest.raises(ToolkitValueError, match=r"threshold must be a number in \[0, 1\]"):
        coverage_gaps(system, 2)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.floats(0, 10), min_size=2, max_size=12, unique=True).filter(
    lambda v: np.min(np.diff(np.sort(v))) > 1e-300), st.data())
def test_point_lists_evaluate_as_numpy_interp(xs, data):
    """Steep segments included (points 1e-100 apart): each value comes from its own segment."""
    xs = sorted(xs)
    if data.draw(st.booleans()):
        xs = sorted({*xs, xs[0] + 1e-100 * max(1.0, abs(xs[0]))} - {xs[0]} | {xs[0]})
    ys = data.draw(st.lists(st.floats(0, 1), min_size=len(xs), max_size=len(xs)))
    term = PiecewiseLinear(tuple(xs), tuple(ys))
    system = MamdaniSystem("pl", (Variable("x", 0, 10, (Term("t", term),)),),
                           Variable("u", 0, 1, (Term("a", Tri(0, 0, 1)),)), (Rule((("x", "t"),), "a"),), 0.5)
    pts = np.linspace(-1, 11, 241)
    got = rule_firing(system, {"x": pts})[0]
    assert got == pytest.approx(np.interp(np.clip(pts, 0, 10), xs, ys), abs=1e-12)


def test_product_and_coverage():
    import dataclasses

    prod = dataclasses.replace(_holey(), and_method="prod")
    gaps = coverage_gaps(prod)  # the supports do not depend on the AND: the same hole
    assert len(gaps) == 1 and gaps[0].lower == pytest.approx((4.0, 5.0))
    with pytest.raises(ToolkitValueError, match="is not a box"):
        coverage_gaps(prod, 0.3)
    pts = {"x": np.array([5.5]), "y": np.array([4.2])}
    m, lo = 1 - 0.5 / 2, 1 - 0.2  # Tri(3, 5, 7) at 5.5, Trap(0, 0, 4, 5) at 4.2
    assert rule_firing(prod, pts)[2, 0] == pytest.approx(m * lo)
    assert rule_firing(_holey(), pts)[2, 0] == pytest.approx(min(m, lo))
