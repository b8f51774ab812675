"""The sampled evaluations (MATLAB's ``evalfis``, fuzzylite) of ``toolkit.fuzzy.inference``: every operator and
defuzzifier against a reference written here from the documented algorithms, on scikit-fuzzy's membership
functions and plain numpy (random systems, hypothesis); CasADi and compiled C against numpy."""

from __future__ import annotations

import subprocess
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
import skfuzzy as fuzz
from hypothesis import HealthCheck, assume, given, reject, settings
from hypothesis import strategies as st
from test_fuzzy_vocabulary import curves

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy import MamdaniSystem, NoRuleFiresWarning, Rule, Term, Tri, Variable, casadi_function, evaluate
from toolkit.fuzzy.inference import output_points
from toolkit.fuzzy.membership import Curve, Trap
from toolkit.fuzzy.system import AGGREGATIONS, DEFUZZIFIERS, IMPLICATIONS

LO, HI = -5.0, 5.0


def _sk(mf, x: np.ndarray) -> np.ndarray:
    """The membership of a toolkit term by scikit-fuzzy's own function (the reference's fuzzification)."""
    if isinstance(mf, Tri):
        return fuzz.trimf(x, [mf.a, mf.b, mf.c])
    if isinstance(mf, Trap):
        return fuzz.trapmf(x, [mf.a, mf.b, mf.c, mf.d])
    y = getattr(fuzz, mf.kind)(x, *mf.params)
    # scikit-fuzzy's dsigmf is the signed difference; MATLAB's dsigmf.m and fuzzylite take its absolute value
    return np.abs(y) if mf.kind == "dsigmf" else y


def reference(system: MamdaniSystem, values: dict[str, float]) -> tuple[float, bool]:
    """``(output, ambiguous)``, computed from the documented algorithms (MATLAB's ``evalfis``/``defuzz``;
    fuzzylite's points): ``ambiguous`` where a rounding-level change of the aggregate would change a discontinuous
    defuzzifier's answer (a near-tie at the maximum, a running sum at half the total)."""
    xs = output_points(system)
    by_var = {v.name: v for v in system.inputs}
    strengths = []
    for rule in system.rules:
        lits = []
        for i, (var, term) in enumerate(rule.antecedent):
            v = by_var[var]
            x = np.clip(values[var], v.universe_min, v.universe_max)
            mu = float(_sk(v.term(term).mf, np.array([x]))[0])
            lits.append(1.0 - mu if rule.negated and rule.negated[i] else mu)
        if rule.connective == "or":
            w = lits[0]
            for lit in lits[1:]:
                w = w + lit - w * lit if system.or_method == "probor" else max(w, lit)
        else:
            w = float(np.prod(lits)) if system.and_method == "prod" else min(lits)
        strengths.append(w * rule.weight)
    parts = []
    for rule, w in zip(system.rules, strengths, strict=True):
        m = np.clip(_sk(system.output.term(rule.consequent).mf, xs), 0.0, 1.0)
        parts.append(np.minimum(w, m) if system.implication == "min" else w * m)
    if system.aggregation == "max":
        agg = np.maximum.reduce(parts)
    elif system.aggregation == "sum":
        agg = np.sum(parts, axis=0)
    else:
        agg = parts[0]
        for p in parts[1:]:
            agg = agg + p - agg * p
    total = agg.sum()
    if total <= 1e-9:  # the fallback's side of a zero total is a rounding question below this
        return system.fallback, total > 0
    d = system.defuzzifier
    if d == "centroid":
        return float((xs * agg).sum() / total), False
    if d == "bisector" and system.evaluation == "fuzzylite":  # pyfuzzylite 8's Bisector (divides by cumsum[-1])
        running = np.cumsum(agg)
        dist = np.abs(running / running[-1] - 0.5)
        low = dist == dist.min()
        return float(xs[low].mean()), bool(np.any((dist <= dist.min() + 1e-9) != low))
    if d == "bisector":  # MATLAB's defuzz
        running = np.cumsum(agg)
        k = int(np.argmax(running >= total / 2))
        return float(xs[k]), bool(np.any(np.abs(running - total / 2) <= 1e-9 * total))
    top = agg.max()
    ambiguous = bool(np.any((agg != top) & (agg >= top - 1e-9)))
    return float(fuzz.defuzz(xs, agg, d)), ambiguous


def _vertices(n: int) -> st.SearchStrategy[list[float]]:
    """``n`` increasing vertices at least 0.01 apart (steeper edges are a different test's business)."""
    return st.tuples(st.floats(LO - 2, HI), st.lists(st.floats(0.01, 4), min_size=n - 1, max_size=n - 1)).map(
        lambda t: list(np.cumsum([t[0], *t[1]])))


_terms_1d = st.one_of(
    _vertices(3).map(lambda p: Tri(*p)),
    _vertices(4).map(lambda p: Trap(*p)),
    curves().map(lambda c: Curve(*c)),
)


@st.composite
def systems(draw) -> MamdaniSystem:
    def variable(name: str, prefix: str, mfs: list, samples: int | None = None) -> Variable:
        try:
            return Variable(name, LO, HI, tuple(Term(f"{prefix}{j}", mf) for j, mf in enumerate(mfs)), samples)
        except ToolkitValueError:  # a curve leaving [0, 1] on the universe (named there, tested elsewhere)
            reject()

    n_in = draw(st.integers(1, 2))
    inputs = [variable(f"x{i}", "t", draw(st.lists(_terms_1d, min_size=1, max_size=3))) for i in range(n_in)]
    out_mfs = draw(st.lists(_terms_1d, min_size=1, max_size=3))
    output = variable("y", "o", out_mfs, draw(st.sampled_from([11, 51, 101])))  # None: 101 or 1000, tested below
    rules = []
    for _ in range(draw(st.integers(1, 5))):
        lits = draw(st.lists(st.tuples(st.integers(0, n_in - 1), st.integers(0, 2), st.booleans()), min_size=1,
                             max_size=3))
        ante = tuple((f"x{v}", inputs[v].terms[min(t, len(inputs[v].terms) - 1)].name) for v, t, _ in lits)
        rules.append(Rule(ante, f"o{draw(st.integers(0, len(out_mfs) - 1))}", negated=tuple(n for *_, n in lits),
                          weight=draw(st.sampled_from([1.0, 0.5, 0.8])),
                          connective=draw(st.sampled_from(["and", "or"]))))
    return MamdaniSystem("s", tuple(inputs), output, tuple(rules), draw(st.floats(LO, HI)),
                         and_method=draw(st.sampled_from(["min", "prod"])),
                         or_method=draw(st.sampled_from(["max", "probor"])),
                         implication=draw(st.sampled_from(IMPLICATIONS)),
                         aggregation=draw(st.sampled_from(AGGREGATIONS)),
                         defuzzifier=draw(st.sampled_from(DEFUZZIFIERS)),
                         evaluation=draw(st.sampled_from(["matlab", "fuzzylite"])))


@pytest.mark.filterwarnings("ignore::toolkit.fuzzy.NoRuleFiresWarning")  # random points may fall in a gap
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(systems(), st.lists(st.floats(LO - 1, HI + 1), min_size=2, max_size=2))
def test_random_systems_match_the_reference_on_numpy_and_casadi(system, point):
    values = {v.name: point[i] for i, v in enumerate(system.inputs)}
    want, ambiguous = reference(system, values)
    assume(not ambiguous)
    got = float(evaluate(system, values))
    assert got == pytest.approx(want, abs=1e-9)
    f = casadi_function(system)
    assert float(f(*(values[v.name] for v in system.inputs))) == pytest.approx(got, abs=1e-12)


def test_output_points_are_matlabs_linspace_and_fuzzylites_midpoints():
    out = Variable("y", 0.0, 30.0, (Term("a", Tri(0, 15, 30)),))
    base = MamdaniSystem("s", (Variable("x", 0, 1, (Term("t", Tri(0, 0.5, 1)),)),), out,
                         (Rule((("x", "t"),), "a"),), 15.0, evaluation="matlab")
    np.testing.assert_array_equal(output_points(base), np.linspace(0.0, 30.0, 101))
    mid = output_points(replace(base, evaluation="fuzzylite"))  # pyfuzzylite 8's default resolution, 1000
    assert mid.size == 1000 and mid[0] == pytest.approx(0.015, abs=1e-15)
    assert mid[-1] == pytest.approx(29.985, abs=1e-13)
    fine = replace(base, output=replace(out, samples=7))
    np.testing.assert_array_equal(output_points(fine), np.linspace(0.0, 30.0, 7))


def test_matlabs_tipper_by_hand():
    """MATLAB's tipper (service gaussmf, food trapmf, three OR/AND rules) at service 3, food 8, evaluated as
    evalfis does: centroid of the aggregate on 101 points, computed here line by line."""
    svc = Variable("service", 0, 10, (Term("poor", Curve("gaussmf", (0, 1.5))),
                                      Term("good", Curve("gaussmf", (5, 1.5))),
                                      Term("excellent", Curve("gaussmf", (10, 1.5)))))
    food = Variable("food", 0, 10, (Term("rancid", Trap(-2, 0, 1, 3)), Term("delicious", Trap(7, 9, 10, 12))))
    tip = Variable("tip", 0, 30, (Term("cheap", Tri(0, 5, 10)), Term("average", Tri(10, 15, 20)),
                                  Term("generous", Tri(20, 25, 30))))
    rules = (Rule((("service", "poor"), ("food", "rancid")), "cheap", connective="or"),
             Rule((("service", "good"),), "average"),
             Rule((("service", "excellent"), ("food", "delicious")), "generous", connective="or"))
    system = MamdaniSystem("tipper", (svc, food), tip, rules, 15.0, evaluation="matlab")
    g = [np.exp(-((3.0 - c) ** 2) / (2 * 1.5**2)) for c in (0, 5, 10)]
    w = [max(g[0], 0.0), g[1], max(g[2], 0.5)]  # food 8 is rancid 0, delicious 0.5
    x = np.linspace(0, 30, 101)
    tri = [np.maximum(np.minimum((x - a) / 5, (a + 10 - x) / 5), 0) for a in (0, 10, 20)]
    agg = np.maximum.reduce([np.minimum(wi, t) for wi, t in zip(w, tri, strict=True)])
    assert float(evaluate(system, {"service": 3.0, "food": 8.0})) == pytest.approx((x * agg).sum() / agg.sum(),
                                                                                   abs=1e-12)


def test_no_rule_firing_gives_the_fallback_on_every_path():
    system = MamdaniSystem("s", (Variable("x", 0, 10, (Term("low", Tri(0, 1, 2)),)),),
                           Variable("y", 0, 1, (Term("a", Tri(0, 0.5, 1)),)), (Rule((("x", "low"),), "a"),), 0.25,
                           evaluation="matlab", defuzzifier="som")
    with pytest.warns(NoRuleFiresWarning, match=r"s: no rule fires at x=7; the output there is the fallback 0\.25"):
        assert float(evaluate(system, {"x": 7.0})) == 0.25
    assert float(casadi_function(system)(7.0)) == 0.25
    assert float(evaluate(system, {"x": 1.0})) == pytest.approx(0.5, abs=1e-12)


def test_a_sampled_system_compiles_to_c(tmp_path):
    from toolkit.codegen.c_code import CompilerNotFound, find_compiler

    try:
        cc = find_compiler()
    except CompilerNotFound:
        pytest.skip("no C compiler")
    system = MamdaniSystem(
        "sampled",
        (Variable("x", 0, 10, (Term("lo", Curve("gaussmf", (0, 2))), Term("hi", Curve("gbellmf", (3, 2, 10))))),),
        Variable("y", 0, 1, (Term("a", Tri(0, 0.2, 0.5)), Term("b", Trap(0.4, 0.6, 0.8, 1.0)))),
        (Rule((("x", "lo"),), "a"), Rule((("x", "hi"),), "b", weight=0.7), Rule((("x", "lo"),), "b", negated=(True,))),
        0.5, implication="prod", aggregation="probor", defuzzifier="bisector", evaluation="matlab")
    f = casadi_function(system)
    gen = ca.CodeGenerator("sampled.c")
    gen.add(f)
    gen.generate(str(tmp_path) + "/")
    lib = tmp_path / "libsampled.so"
    subprocess.run([*cc, "-shared", "-fPIC", "-O2", "-o", str(lib), str(tmp_path / "sampled.c"), "-lm"], check=True,
                   capture_output=True)
    compiled = ca.external(f.name(), str(lib))
    for value in np.linspace(-1, 11, 49):
        assert float(compiled(value)) == pytest.approx(float(evaluate(system, {"x": value})), abs=1e-12)


def test_operators_outside_the_interpolant_are_refused_there():
    base = dict(name="s", inputs=(Variable("x", 0, 1, (Term("t", Tri(0, 0.5, 1)),)),),
                output=Variable("y", 0, 1, (Term("a", Tri(0, 0.5, 1)),)), rules=(Rule((("x", "t"),), "a"),),
                fallback=0.5)
    for field, value in (("implication", "prod"), ("aggregation", "sum"), ("aggregation", "probor")):
        with pytest.raises(ToolkitValueError, match=rf"{field} '{value}' needs a sampled evaluation"):
            MamdaniSystem(**base, **{field: value})
        MamdaniSystem(**base, **{field: value}, evaluation="matlab")  # accepted there
    for value in ("bisector", "mom", "som", "lom"):  # scikit-fuzzy's, on its upsampled nodes (test_fuzzy_upsampled)
        assert MamdaniSystem(**base, defuzzifier=value).evaluation == "interpolant"
