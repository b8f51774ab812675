"""scikit-fuzzy's vocabulary in the engine (toolkit.fuzzy.membership curves and point lists, NOT, rule weights) and
systems built from scikit-fuzzy objects (toolkit.fuzzy.from_skfuzzy), against scikit-fuzzy itself: its membership
functions and ``ControlSystemSimulation.compute()`` on random systems; the CasADi path and compiled C against numpy."""

from __future__ import annotations

import subprocess

import casadi as ca
import numpy as np
import pytest
import skfuzzy as fuzz
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from skfuzzy import control as ctrl

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy import MamdaniSystem, Rule, Term, Tri, Variable, casadi_function, evaluate
from toolkit.fuzzy.from_skfuzzy import from_skfuzzy
from toolkit.fuzzy.membership import CURVES, Curve, PiecewiseLinear

# the curve's parameters, drawn inside the constraints scikit-fuzzy states (or needs to stay in [0, 1])
_P = st.floats(-5, 5)
_W = st.floats(0.3, 4)


@st.composite
def curves(draw) -> tuple[str, tuple[float, ...]]:
    kind = draw(st.sampled_from(sorted(CURVES)))
    if kind == "gaussmf":
        return kind, (draw(_P), draw(_W))
    if kind == "gauss2mf":
        m1, m2 = sorted((draw(_P), draw(_P)))
        return kind, (m1, draw(_W), m2, draw(_W))
    if kind == "gbellmf":
        return kind, (draw(_W), draw(st.floats(0.5, 4)), draw(_P))
    if kind == "sigmf":
        return kind, (draw(_P), draw(st.floats(-4, 4)))
    if kind in ("dsigmf", "psigmf"):  # a bump: rising then falling, inside [0, 1]
        b1, b2 = sorted((draw(_P), draw(_P)))
        c1, c2 = draw(st.floats(0.5, 4)), draw(st.floats(0.5, 4))
        return kind, ((b1, c1, b2, c2) if kind == "dsigmf" else (b1, c1, b2, -c2))
    if kind == "pimf":
        a, b, c, d = sorted(draw(st.lists(_P, min_size=4, max_size=4, unique=True)))
        return kind, (a, b, c, d)
    a, b = sorted(draw(st.lists(_P, min_size=2, max_size=2, unique=True)))
    return kind, (a, b)


def _skfuzzy_mf(kind: str, params: tuple[float, ...], x: np.ndarray) -> np.ndarray:
    y = getattr(fuzz, kind)(x, *params)
    # scikit-fuzzy's dsigmf is the signed difference; MATLAB's dsigmf.m (the toolkit's curve) its absolute value
    return np.abs(y) if kind == "dsigmf" else y


@settings(max_examples=200, deadline=None)
@given(curves())
def test_curves_are_skfuzzys_functions(curve):
    kind, params = curve
    x = np.linspace(-8, 8, 97)
    assert Curve(kind, params).sample(x) == pytest.approx(_skfuzzy_mf(kind, params, x), abs=1e-12)


#: Every scikit-fuzzy system and simulation made by the random test, kept alive (see there).
_KEEP: list = []


@st.composite
def skfuzzy_systems(draw, double_negation: bool = True):
    """A random scikit-fuzzy system: 1-2 inputs on universe arrays that rarely hold the vertices, terms of every
    kind, rules with &, |, ~ and weights; with the inputs to evaluate it at.  ``double_negation=False``: no ``~``
    over a subtree that holds one already (scikit-fuzzy's ``1 - (1 - a)`` is ``a`` only to rounding)."""
    def variable(make, label):
        lo = draw(st.floats(-5, 0))
        hi = lo + draw(st.floats(2, 10))
        var = make(np.linspace(lo, hi, draw(st.integers(5, 40))), label)
        for j in range(draw(st.integers(2, 3))):
            span = hi - lo
            pick = draw(st.sampled_from(["trimf", "trapmf", "curve"]))
            if pick == "trimf":
                a, b, c = sorted(draw(st.lists(st.floats(lo - 0.3 * span, hi + 0.3 * span), min_size=3,
                                               max_size=3)))
                mf = fuzz.trimf(var.universe, [a, b, c])
            elif pick == "trapmf":
                a, b, c, d = sorted(draw(st.lists(st.floats(lo - 0.3 * span, hi + 0.3 * span), min_size=4,
                                                  max_size=4)))
                mf = fuzz.trapmf(var.universe, [a, b, c, d])
            else:
                kind, params = draw(curves())
                # the curve drawn on [-5, 5], moved to this universe
                x = (var.universe - lo) / span * 10 - 5
                mf = _skfuzzy_mf(kind, params, x)
            var[f"t{j}"] = np.clip(mf, 0.0, 1.0)
        return var

    inputs = [variable(ctrl.Antecedent, f"x{i}") for i in range(draw(st.integers(1, 2)))]
    out = variable(ctrl.Consequent, "y")
    literals = [v[t] for v in inputs for t in v.terms]

    def antecedent(depth=0):
        node, negated = draw(st.sampled_from(literals)), False
        if depth < 2 and draw(st.booleans()):
            other, negated = antecedent(depth + 1)
            node = (node & other) if draw(st.booleans()) else (node | other)
        if draw(st.integers(0, 3)) == 0 and (double_negation or not negated):
            return ~node, True
        return node, negated

    rules = []
    for _ in range(draw(st.integers(2, 5))):
        term = out[draw(st.sampled_from(list(out.terms)))]
        weight = draw(st.sampled_from([1.0, 0.5, 0.8]))
        rules.append(ctrl.Rule(antecedent()[0], term if weight == 1.0 else term % weight))
    points = [[draw(st.floats(float(v.universe[0]) - 1, float(v.universe[-1]) + 1)) for v in inputs]
              for _ in range(4)]
    return ctrl.ControlSystem(rules), [v.label for v in inputs], points


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(skfuzzy_systems())
def test_converted_systems_compute_what_skfuzzy_computes(case):
    cs, names, points = case
    mine = from_skfuzzy(cs)
    f = casadi_function(mine)
    order = mine.input_names
    used = {str(a.label) for a in cs.antecedents}  # an input no rule reads is not an input of either system
    assert set(order) == used
    compared = 0
    _KEEP.append(cs)  # scikit-fuzzy keys its state by id(control system): no later system may reuse this address
    for point in points:
        sim = ctrl.ControlSystemSimulation(cs)
        _KEEP.append(sim)
        for name, value in zip(names, point, strict=True):
            if name in used:
                sim.input[name] = value
        try:
            sim.compute()
            ref = sim.output["y"]
        except (ValueError, KeyError, AssertionError):  # scikit-fuzzy's "no rule fired" (or a zero area)
            continue
        from skfuzzy.control.controlsystem import CrispValueCalculator

        xs, agg, _ = CrispValueCalculator(next(iter(cs.consequents)), sim).find_memberships()
        if np.trapezoid(agg, xs) < 1e-9 or not np.isfinite(ref):  # it divides by max(area, eps): noise there
            continue
        given_ = dict(zip(names, point, strict=True))
        got = float(evaluate(mine, {n: np.array([given_[n]]) for n in order})[0])
        # the centroid is moment/area: where the aggregate is low its rounding grows as 1/(its peak)
        span = float(xs[-1] - xs[0])
        assert got == pytest.approx(ref, abs=1e-9 * max(1.0, abs(ref)) + 1e-14 * span / float(agg.max()))
        assert float(f(*(given_[n] for n in order))) == pytest.approx(got, abs=1e-12 * max(1.0, abs(got)))
        compared += 1
    assume(compared > 0)


def _tipping():
    q = ctrl.Antecedent(np.arange(0, 26, 1), "quality")
    tip = ctrl.Consequent(np.arange(0, 26, 1), "tip")
    q["low"] = fuzz.trimf(q.universe, [0, 0, 12.5])
    q["high"] = fuzz.trimf(q.universe, [12.5, 25, 25])
    tip["low"] = fuzz.trimf(tip.universe, [0, 0, 12.5])
    tip["high"] = fuzz.trimf(tip.universe, [12.5, 25, 25])
    return ctrl.ControlSystem([ctrl.Rule(q["low"], tip["low"]), ctrl.Rule(q["high"], tip["high"])])


def test_vertices_off_the_array_match_where_exact_triangles_do_not():
    """The issue's example: trimf on np.arange(0, 26, 1) with a vertex at 12.5.  The converted system (the sampled
    arrays) equals scikit-fuzzy; the same triangles typed in exactly differ by about 1e-2."""
    cs = _tipping()
    sim = ctrl.ControlSystemSimulation(cs)
    sim.input["quality"] = 12.2
    sim.compute()
    ref = sim.output["tip"]
    converted = float(evaluate(from_skfuzzy(cs), {"quality": np.array([12.2])})[0])
    exact = MamdaniSystem("exact", (Variable("quality", 0, 25, (Term("low", Tri(0, 0, 12.5)),
                                                                Term("high", Tri(12.5, 25, 25)))),),
                          Variable("tip", 0, 25, (Term("low", Tri(0, 0, 12.5)), Term("high", Tri(12.5, 25, 25))),
                                   samples=26),
                          (Rule((("quality", "low"),), "low"), Rule((("quality", "high"),), "high")), 12.5)
    typed = float(evaluate(exact, {"quality": np.array([12.2])})[0])
    assert converted == pytest.approx(ref, abs=1e-12)
    assert abs(typed - ref) > 1e-3


def test_a_curve_term_in_a_toolkit_system_is_sampled_as_skfuzzy_samples_it():
    """Curve terms written in the toolkit's own form, against the same system in scikit-fuzzy objects."""
    lo, hi, n = -3.0, 3.0, 31
    x = ctrl.Antecedent(np.linspace(lo, hi, n), "x")
    y = ctrl.Consequent(np.linspace(0, 1, 21), "y")
    x["neg"], x["pos"] = fuzz.zmf(x.universe, -2, 1), fuzz.gbellmf(x.universe, 1.5, 2, 1)
    y["small"], y["big"] = fuzz.gaussmf(y.universe, 0.2, 0.15), fuzz.sigmf(y.universe, 0.6, 12)
    cs = ctrl.ControlSystem([ctrl.Rule(x["neg"], y["small"]), ctrl.Rule(~x["neg"] & x["pos"], y["big"] % 0.6)])
    mine = MamdaniSystem("own", (Variable("x", lo, hi, (Term("neg", Curve("zmf", (-2, 1))),
                                                        Term("pos", Curve("gbellmf", (1.5, 2, 1)))), samples=n),),
                         Variable("y", 0, 1, (Term("small", Curve("gaussmf", (0.2, 0.15))),
                                              Term("big", Curve("sigmf", (0.6, 12)))), samples=21),
                         (Rule((("x", "neg"),), "small"),
                          Rule((("x", "neg"), ("x", "pos")), "big", negated=(True, False), weight=0.6)), 0.5)
    for value in np.linspace(-3.5, 3.5, 29):
        sim = ctrl.ControlSystemSimulation(cs)
        sim.input["x"] = value
        sim.compute()
        assert float(evaluate(mine, {"x": np.array([value])})[0]) == pytest.approx(sim.output["y"], abs=1e-9)


def test_a_converted_system_compiles_to_c(tmp_path):
    from toolkit.codegen.c_code import CompilerNotFound, find_compiler

    try:
        cc = find_compiler()
    except CompilerNotFound:  # the CasADi path is tested above
        pytest.skip("no C compiler")
    system = from_skfuzzy(_tipping(), name="tipping")
    f = casadi_function(system)
    gen = ca.CodeGenerator("tipping.c")
    gen.add(f)
    gen.generate(str(tmp_path) + "/")
    lib = tmp_path / "libtipping.so"
    subprocess.run([*cc, "-shared", "-fPIC", "-O2", "-o", str(lib), str(tmp_path / "tipping.c")], check=True,
                   capture_output=True)
    compiled = ca.external(f.name(), str(lib))
    for value in np.linspace(-1, 26, 55):
        want = float(evaluate(system, {"quality": np.array([value])})[0])
        assert float(compiled(value)) == pytest.approx(want, abs=1e-12)


@pytest.mark.parametrize(("make", "message"), [
    (lambda: Curve("gaussian", (0, 1)), r"unknown membership function 'gaussian'; allowed: gaussmf"),
    (lambda: Curve("gaussmf", (0, 0)), r"Curve gaussmf: parameters \(mean=0, sigma=0\) must satisfy sigma != 0"),
    (lambda: Curve("smf", (1,)), r"Curve smf: needs 2 parameters \(a, b\), got 1"),
    (lambda: MamdaniSystem("s", (Variable("x", 0, 1, (Term("g", Curve("gaussmf", (0.5, 0.1))),)),),
                           Variable("y", 0, 1, (Term("a", Tri(0, 0.5, 1)),)), (Rule((("x", "g"),), "a"),), 0.5),
     r"term 'g' is a gaussmf curve.*samples=.*or use a sampled evaluation"),
    (lambda: MamdaniSystem("s", (Variable("x", 0, 1, (Term("g", Tri(0, 0.5, 1)),)),),
                           Variable("y", 0, 1, (Term("a", Tri(0, 0.5, 1)),)), (Rule((("x", "g"),), "a"),), 0.5,
                           aggregation="sum"), r"aggregation 'sum' needs a sampled evaluation"),
    (lambda: MamdaniSystem("s", (Variable("x", 0, 1, (Term("g", Tri(0, 0.5, 1)),)),),
                           Variable("y", 0, 1, (Term("a", Tri(0, 0.5, 1)),)), (Rule((("x", "g"),), "a"),), 0.5,
                           defuzzifier="median"), r"defuzzifier must be one of 'centroid', 'bisector', 'mom', 'som', "
                                                  r"'lom', got 'median'"),
    (lambda: MamdaniSystem("s", (Variable("x", 0, 1, (Term("g", Tri(0, 0.5, 1)),)),),
                           Variable("y", 0, 1, (Term("a", Tri(0, 0.5, 1)),)), (Rule((("x", "g"),), "a"),), 0.5,
                           aggregation="mean"), r"aggregation must be one of 'max', 'sum', 'probor', got 'mean'"),
    (lambda: Rule((("x", "a"),), "b", connective="xor"), r"Rule connective must be 'and' or 'or', got 'xor'"),
    (lambda: Curve("gbellmf", (0, 2, 1)), r"Curve gbellmf: parameters \(a=0, b=2, c=1\) must satisfy a != 0, b > 0"),
    (lambda: Rule((("x", "a"),), "b", weight=1.5), r"Rule weight must lie in \[0, 1\], got 1.5"),
    (lambda: PiecewiseLinear((0.0, 5e-324), (0.0, 1.0)), r"from x = 0.0 to 5e-324 is too steep"),
    (lambda: PiecewiseLinear((0.0, 1.0, 0.5), (0.0, 1.0, 0.0)), r"xs must be strictly increasing"),
    (lambda: Rule((("x", "a"),), "b", negated=(True, False)), r"one bool per antecedent entry"),
    (lambda: Rule((("x", "a"),), "b", negated=True), r"Rule negated must be a sequence of bool, got True"),
])
def test_bad_vocabulary_is_named(make, message):
    with pytest.raises(ToolkitValueError, match=message):
        make()


def test_unsupported_skfuzzy_settings_are_named():
    cs = _tipping()
    rules = list(cs.rules)
    rules[0].and_func = np.multiply
    with pytest.raises(ToolkitValueError, match=r"the rules' and_func are fmin, multiply: one of fmin or multiply"):
        from_skfuzzy(cs)
    cs = _tipping()
    next(iter(cs.rules)).or_func = np.add
    with pytest.raises(ToolkitValueError, match=r"rule 0 .*or_func add is not supported \(fmax only\)"):
        from_skfuzzy(cs)
    cs = _tipping()
    next(iter(cs.consequents)).defuzzify_method = "median"
    with pytest.raises(ToolkitValueError, match=r"defuzzify_method 'median' is not supported \(one of centroid, "
                                                r"bisector, mom, som, lom\)"):
        from_skfuzzy(cs)


def test_product_and_is_skfuzzys_multiply():
    x = ctrl.Antecedent(np.linspace(0, 10, 23), "x")
    y = ctrl.Antecedent(np.linspace(0, 5, 14), "y")
    out = ctrl.Consequent(np.linspace(0, 1, 17), "out")
    x["a"], x["b"] = fuzz.gaussmf(x.universe, 3, 2), fuzz.trimf(x.universe, [4, 8, 10])
    y["a"], y["b"] = fuzz.trapmf(y.universe, [0, 0, 1.7, 3.3]), fuzz.smf(y.universe, 1, 4)
    out["lo"], out["hi"] = fuzz.trimf(out.universe, [0, 0, 0.6]), fuzz.trimf(out.universe, [0.3, 1, 1])
    rules = [ctrl.Rule(x["a"] & y["a"], out["lo"], and_func=np.multiply),
             ctrl.Rule(x["b"] & ~y["a"], out["hi"], and_func=np.multiply),
             ctrl.Rule(x["a"] & y["b"], out["hi"] % 0.4, and_func=np.multiply)]
    cs = ctrl.ControlSystem(rules)
    mine = from_skfuzzy(cs)
    assert mine.and_method == "prod"
    compared = 0
    for a, b in np.random.default_rng(3).uniform([0, 0], [10, 5], size=(40, 2)):
        sim = ctrl.ControlSystemSimulation(cs)
        sim.input["x"], sim.input["y"] = a, b
        try:
            sim.compute()
        except ValueError:
            continue
        got = float(evaluate(mine, {"x": np.array([a]), "y": np.array([b])})[0])
        assert got == pytest.approx(sim.output["out"], abs=1e-9)
        assert float(casadi_function(mine)(a, b)) == pytest.approx(got, abs=1e-12)
        compared += 1
    assert compared >= 30
    bad = [ctrl.Rule(x["a"] | y["a"], out["lo"], and_func=np.multiply)]
    with pytest.raises(ToolkitValueError, match=r"with and_func multiply only conjunctions"):
        from_skfuzzy(ctrl.ControlSystem(bad))
