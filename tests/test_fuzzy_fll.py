"""toolkit.fuzzy.fll: FLL (fuzzylite) files read into and written from MamdaniSystem, and the toolkit's
``evaluation="fuzzylite"`` compared with pyfuzzylite itself, run in a virtual environment of its own
(tests/fuzzylite_env.py: ``$FABC_FUZZYLITE_PYTHON``; skipped without it outside CI, failed in CI)."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import random
import re

import numpy as np
import pytest
from fuzzylite_env import ENV_VAR, EXPECTED_VERSION, oracle_python, oracle_version, run_oracle, run_oracle_cases
from hypothesis import given, settings
from hypothesis import strategies as st
from needs import require

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy import Curve, MamdaniSystem, PiecewiseLinear, Rule, Term, Trap, Tri, Variable, evaluate
from toolkit.fuzzy.fll import (
    FUZZYLITE_DEFAULT_RESOLUTION,
    load_fll,
    read_fll,
    save_fll,
    write_fll,
)
from toolkit.fuzzy.system import DEFAULT_POINTS
from toolkit.paper.files import DATA_DIR
from toolkit.sim.scenario import builtin_scenario, load_scenario

TOL = 1e-9

# ------------------------------------------------------------------------------------------------------------------
# Hand-written files

#: fuzzylite's classic example (examples/mamdani/ObstacleAvoidance.fll, as pyfuzzylite 8 writes it).
OBSTACLE = """\
Engine: ObstacleAvoidance
InputVariable: obstacle
  enabled: true
  range: 0.000 1.000
  lock-range: false
  term: left Ramp 1.000 0.000
  term: right Ramp 0.000 1.000
OutputVariable: mSteer
  enabled: true
  range: 0.000 1.000
  lock-range: false
  aggregation: Maximum
  defuzzifier: Centroid 100
  default: nan
  lock-previous: false
  term: left Ramp 1.000 0.000
  term: right Ramp 0.000 1.000
RuleBlock: mamdani
  enabled: true
  conjunction: none
  disjunction: none
  implication: AlgebraicProduct
  activation: General
  rule: if obstacle is left then mSteer is right
  rule: if obstacle is right then mSteer is left
"""

#: Every curve of the vocabulary, and a point list, on inputs and output.
CURVES = """\
# curves: Gaussian, Bell, Sigmoid and the rest
Engine: Curves
  description: a mix of curved terms
InputVariable: temp
  enabled: true
  range: -10.0 40.0
  lock-range: false
  term: cold ZShape -5.0 10.0
  term: mild Gaussian 15.0 5.0
  term: warm Bell 25.0 6.0 2.5
  term: hot Sigmoid 30.0 0.8
  term: band SigmoidDifference 0.0 0.7 0.7 20.0
InputVariable: hum
  enabled: true
  range: 0.0 100.0
  lock-range: true
  term: humid SShape 10.0 60.0
  term: dry ZShape 10.0 60.0
  term: ok PiShape 20.0 40.0 60.0 80.0
  term: wet GaussianProduct 70.0 8.0 85.0 5.0
  term: pts Discrete 0.0 0.0 30.0 0.4 50.0 1.0 100.0 0.2
OutputVariable: fan
  enabled: true
  range: 0.0 10.0
  lock-range: false
  aggregation: Maximum
  defuzzifier: Centroid 200
  default: 0.5
  lock-previous: false
  term: low Gaussian 1.0 1.5
  term: mid Bell 5.0 2.0 3.0
  term: high Sigmoid 7.5 2.0
  term: bump SigmoidProduct 2.0 3.0 -3.0 6.0
  term: pi PiShape 3.0 4.0 6.0 9.0
  term: tri Triangle 0.0 5.0 10.0
RuleBlock: rules
  enabled: true
  conjunction: Minimum
  disjunction: Maximum
  implication: Minimum
  activation: General
  rule: if temp is cold then fan is low
  rule: if temp is mild and hum is ok then fan is mid
  rule: if temp is warm or hum is wet then fan is high
  rule: if temp is hot then fan is pi
  rule: if temp is band and hum is pts then fan is bump
  rule: if hum is dry and temp is mild then fan is tri with 0.6
"""

#: Two inputs, NOT, weights, product AND, probabilistic-sum OR, and shoulders written with infinite feet.
TWO_INPUTS = """\
Engine: TwoInputs
InputVariable: e
  enabled: true
  range: -1.0 1.0
  lock-range: false
  term: neg Trapezoid -inf -inf -0.5 0.0
  term: zero Triangle -0.5 0.0 0.5
  term: pos Triangle 0.0 0.5 inf
  term: all Rectangle -2.0 2.0
InputVariable: de
  enabled: true
  range: -5.0 5.0
  lock-range: false
  term: n Ramp 2.0 -5.0
  term: z Trapezoid -3.0 -1.0 1.0 3.0
  term: p Ramp -2.0 5.0
OutputVariable: u
  enabled: true
  range: -2.0 2.0
  lock-range: false
  aggregation: Maximum
  defuzzifier: Centroid 100
  default: nan
  lock-previous: false
  term: nb Triangle -2.0 -2.0 -1.0
  term: ns Triangle -2.0 -1.0 0.0
  term: ze Triangle -1.0 0.0 1.0
  term: ps Trapezoid 0.0 1.0 1.2 2.0
  term: pb Triangle 1.0 2.0 2.0
RuleBlock: rules
  enabled: true
  conjunction: AlgebraicProduct
  disjunction: AlgebraicSum
  implication: Minimum
  activation: General
  rule: if e is neg and de is n then u is nb
  rule: if e is neg and de is not n then u is ns
  rule: if e is zero and de is z then u is ze with 0.8
  rule: if e is not zero and de is z then u is ze with 0.3
  rule: if e is pos or de is p then u is ps
  rule: if e is pos and de is p then u is pb
  rule: if (e is zero or de is n) or e is neg then u is ns with 0.5
  rule: if e is all then u is ze with 0.05
"""

BASES = {"obstacle": OBSTACLE, "curves": CURVES, "two_inputs": TWO_INPUTS}
DEFUZZIFIERS = ("Centroid", "Bisector", "MeanOfMaximum", "SmallestOfMaximum", "LargestOfMaximum")
AGGREGATIONS = ("Maximum", "AlgebraicSum", "UnboundedSum")
IMPLICATIONS = ("Minimum", "AlgebraicProduct")


def variant(text: str, *, defuzzifier: str | None = None, aggregation: str | None = None,
            implication: str | None = None, resolution: int | None = None) -> str:
    """``text`` with its defuzzifier (keeping the resolution unless given), aggregation or implication replaced."""
    if defuzzifier is not None or resolution is not None:
        def repl(m: re.Match) -> str:
            cls = defuzzifier or m.group(1)
            res = m.group(2) if resolution is None else f" {resolution}"
            return f"defuzzifier: {cls}{res or ''}"
        text = re.sub(r"defuzzifier: (\w+)((?: \d+)?)", repl, text)
    if aggregation is not None:
        text = re.sub(r"aggregation: \w+", f"aggregation: {aggregation}", text)
    if implication is not None:
        text = re.sub(r"implication: \w+", f"implication: {implication}", text)
    return text


def canonical(system: MamdaniSystem) -> MamdaniSystem:
    """``system`` as ``read_fll(write_fll(system))`` gives it back (fll's docstring: what FLL does not hold)."""
    out = system.output
    if out.samples == DEFAULT_POINTS["fuzzylite"]:
        out = dataclasses.replace(out, samples=None)
    inputs = tuple(dataclasses.replace(v, samples=None) for v in system.inputs)
    rules = tuple(dataclasses.replace(r, connective="and") if len(r.antecedent) == 1 else r for r in system.rules)
    return dataclasses.replace(system, inputs=inputs, output=out, rules=rules)


# ------------------------------------------------------------------------------------------------------------------
# Random systems (for round trips with hypothesis, and for the oracle with a seeded generator)


def _random_mf(rnd: random.Random, lo: float, hi: float) -> object:
    w = hi - lo

    def u(a: float = lo - 0.2 * w, b: float = hi + 0.2 * w) -> float:
        return rnd.uniform(a, b)

    def increasing(k: int, a: float = lo - 0.2 * w, b: float = hi + 0.2 * w) -> list[float]:
        """``k`` sorted values at least ``w / 100`` apart (hypothesis shrinks its randoms to equal values)."""
        values = sorted(u(a, b) for _ in range(k))
        for i in range(1, k):
            values[i] = max(values[i], values[i - 1] + 0.01 * w)
        return values

    kind = rnd.choice(("tri", "trap", "left", "right", "pl", "gaussmf", "gbellmf", "sigmf", "gauss2mf", "dsigmf",
                       "psigmf", "smf", "zmf", "pimf"))
    if kind == "tri":
        return Tri(*increasing(3))
    if kind == "trap":
        return Trap(*increasing(4))
    if kind == "left":
        edge = rnd.choice((lo, lo - rnd.uniform(0, w)))
        b, c = increasing(2, lo + 0.01 * w, hi)
        return rnd.choice((Tri(edge, edge, c), Trap(edge, edge, b, c)))
    if kind == "right":
        edge = rnd.choice((hi, hi + rnd.uniform(0, w)))
        b, c = increasing(2, lo, hi - 0.03 * w)
        return rnd.choice((Tri(b, edge, edge), Trap(b, c, edge, edge)))
    if kind == "pl":
        xs = increasing(rnd.randint(2, 5))
        return PiecewiseLinear(tuple(xs), tuple(rnd.random() for _ in xs))
    if kind == "gaussmf":
        return Curve("gaussmf", (u(lo, hi), rnd.choice((1, -1)) * w * rnd.uniform(0.03, 0.5)))
    if kind == "gbellmf":
        return Curve("gbellmf", (w * rnd.uniform(0.03, 0.5), rnd.uniform(0.3, 4.0), u(lo, hi)))
    if kind == "sigmf":
        return Curve("sigmf", (u(lo, hi), rnd.choice((1, -1)) * rnd.uniform(0.5, 30.0) / w))
    if kind == "gauss2mf":
        m1, m2 = sorted((u(lo, hi), u(lo, hi)))
        return Curve("gauss2mf", (m1, w * rnd.uniform(0.03, 0.4), m2, w * rnd.uniform(0.03, 0.4)))
    if kind == "dsigmf":  # the same slope and b1 < b2: a - b >= 0, where fuzzylite's |a - b| agrees
        b1, b2 = sorted((u(lo, hi), u(lo, hi)))
        c = rnd.uniform(0.5, 30.0) / w
        return Curve("dsigmf", (b1, c, b2, c))
    if kind == "psigmf":
        b1, b2 = sorted((u(lo, hi), u(lo, hi)))
        return Curve("psigmf", (b1, rnd.uniform(0.5, 30.0) / w, b2, -rnd.uniform(0.5, 30.0) / w))
    if kind in ("smf", "zmf"):
        return Curve(kind, tuple(increasing(2)))
    return Curve("pimf", tuple(increasing(4)))


def _random_variable(rnd: random.Random, name: str, n_terms: int, samples: int | None = None) -> Variable:
    lo = rnd.uniform(-20, 20)
    hi = lo + rnd.choice((rnd.uniform(0.5, 5), rnd.uniform(5, 60)))
    terms = tuple(Term(f"t{k}", _random_mf(rnd, lo, hi)) for k in range(n_terms))
    return Variable(name, lo, hi, terms, samples)


def random_system(rnd: random.Random, defuzzifier: str | None = None) -> MamdaniSystem:
    """A random valid system with ``evaluation="fuzzylite"`` (every construct FLL can hold)."""
    inputs = tuple(_random_variable(rnd, f"x{i}", rnd.randint(1, 4), rnd.choice((None, None, 11)))
                   for i in range(rnd.randint(1, 3)))
    output = _random_variable(rnd, "y", rnd.randint(1, 5), rnd.choice((None, 2, 7, 50, 100, 257, 1000)))
    rules = []
    for _ in range(rnd.randint(1, 8)):
        used = rnd.sample(inputs, rnd.randint(1, len(inputs)))
        antecedent = tuple((v.name, rnd.choice(v.term_names)) for v in used)
        negated = tuple(rnd.random() < 0.25 for _ in used)
        weight = rnd.choice((1.0, 1.0, rnd.random(), 0.5))
        rules.append(Rule(antecedent, rnd.choice(output.term_names), negated, weight, rnd.choice(("and", "or"))))
    return MamdaniSystem(
        "random", inputs, output, tuple(rules), rnd.uniform(output.universe_min, output.universe_max),
        and_method=rnd.choice(("min", "prod")), or_method=rnd.choice(("max", "probor")),
        implication=rnd.choice(("min", "prod")), aggregation=rnd.choice(("max", "sum", "probor")),
        defuzzifier=defuzzifier or rnd.choice(("centroid", "bisector", "mom", "som", "lom")), evaluation="fuzzylite")


# ------------------------------------------------------------------------------------------------------------------
# Reading: the mapping


def test_obstacle_avoidance_maps_ramps_to_shoulders() -> None:
    s = read_fll(OBSTACLE)
    assert s.name == "ObstacleAvoidance" and s.evaluation == "fuzzylite"
    (obstacle,) = s.inputs
    assert (obstacle.universe_min, obstacle.universe_max) == (0.0, 1.0)
    assert [t.mf for t in obstacle.terms] == [Tri(0.0, 0.0, 1.0), Tri(0.0, 1.0, 1.0)]  # Ramp 1 0, Ramp 0 1
    assert s.output.samples == (None if DEFAULT_POINTS["fuzzylite"] == 100 else 100)  # Centroid 100
    assert (s.implication, s.aggregation, s.defuzzifier) == ("prod", "max", "centroid")
    assert s.fallback == 0.5  # default: nan -> the middle of the range
    assert s.rules == (Rule((("obstacle", "left"),), "right"), Rule((("obstacle", "right"),), "left"))


def test_curves_map_to_the_toolkit_vocabulary() -> None:
    s = read_fll(CURVES)
    temp, hum = s.inputs
    assert [t.mf for t in temp.terms] == [
        Curve("zmf", (-5.0, 10.0)), Curve("gaussmf", (15.0, 5.0)), Curve("gbellmf", (6.0, 2.5, 25.0)),
        Curve("sigmf", (30.0, 0.8)), Curve("dsigmf", (0.0, 0.7, 20.0, 0.7))]
    assert [t.mf for t in hum.terms] == [
        Curve("smf", (10.0, 60.0)), Curve("zmf", (10.0, 60.0)), Curve("pimf", (20.0, 40.0, 60.0, 80.0)),
        Curve("gauss2mf", (70.0, 8.0, 85.0, 5.0)), PiecewiseLinear((0.0, 30.0, 50.0, 100.0), (0.0, 0.4, 1.0, 0.2))]
    assert [t.mf for t in s.output.terms][3] == Curve("psigmf", (2.0, 3.0, 6.0, -3.0))
    assert s.output.samples == 200 and s.fallback == 0.5
    assert s.rules[1].connective == "and" and s.rules[2].connective == "or" and s.rules[5].weight == 0.6


def test_infinite_feet_rectangles_and_ramps_become_shoulders_exact_on_the_range() -> None:
    s = read_fll(TWO_INPUTS)
    e, de = s.inputs
    assert [t.mf for t in e.terms] == [Trap(-1.0, -1.0, -0.5, 0.0), Tri(-0.5, 0.0, 0.5), Trap(0.0, 0.5, 1.0, 1.0),
                                       Trap(-2.0, -2.0, 2.0, 2.0)]
    assert [t.mf for t in de.terms] == [Tri(-5.0, -5.0, 2.0), Trap(-3.0, -1.0, 1.0, 3.0), Tri(-2.0, 5.0, 5.0)]
    assert (s.and_method, s.or_method) == ("prod", "probor")
    assert s.rules[1].negated == (False, True) and s.rules[2].weight == 0.8
    assert s.rules[6] == Rule((("e", "zero"), ("de", "n"), ("e", "neg")), "ns", (), 0.5, "or")


@pytest.mark.parametrize(("line", "expected"), [
    ("Ramp 0.0 1.0", Tri(0.0, 1.0, 1.0)),        # rising, end at the range's end
    ("Ramp 0.0 0.5", Trap(0.0, 0.5, 1.0, 1.0)),  # rising, plateau to the range's end
    ("Ramp 1.0 0.0", Tri(0.0, 0.0, 1.0)),        # falling
    ("Ramp 0.5 0.2", Trap(0.0, 0.0, 0.2, 0.5)),
    ("Ramp -3.0 -2.0", Trap(-3.0, -2.0, 1.0, 1.0)),  # all left of the range: 1 on it
    ("Triangle -inf 0.5 0.8", Trap(0.0, 0.0, 0.5, 0.8)),
    ("Triangle -inf -0.5 0.8", Trap(-0.5, -0.5, -0.5, 0.8)),
    ("Triangle 0.2 0.5 inf", Trap(0.2, 0.5, 1.0, 1.0)),
    ("Triangle -inf 0.5 inf", Trap(0.0, 0.0, 1.0, 1.0)),
    ("Trapezoid -inf -inf 0.3 0.6", Trap(0.0, 0.0, 0.3, 0.6)),
    ("Trapezoid -inf 0.1 0.3 0.6", Trap(0.0, 0.0, 0.3, 0.6)),
    ("Trapezoid 0.1 0.3 inf inf", Trap(0.1, 0.3, 1.0, 1.0)),
    ("Trapezoid 0.1 0.3 1.4 inf", Trap(0.1, 0.3, 1.0, 1.0)),  # 1 from b on
    ("Rectangle 2.0 -1.0", Trap(-1.0, -1.0, 2.0, 2.0)),
    ("Rectangle -inf inf", Trap(0.0, 0.0, 1.0, 1.0)),
    ("Triangle 0.0 0.5 1.0 1.0", Tri(0.0, 0.5, 1.0)),  # height 1 is accepted
    ("Discrete 0.0 0.0 1.0 1.0 1.0", PiecewiseLinear((0.0, 1.0), (0.0, 1.0))),
    ("Bell 0.5 0.2 2.0", Curve("gbellmf", (0.2, 2.0, 0.5))),
])
def test_term_mapping(line: str, expected: object) -> None:
    text = OBSTACLE.replace("term: left Ramp 1.000 0.000\n  term: right Ramp 0.000 1.000\nOutputVariable",
                            f"term: left {line}\n  term: right Ramp 0.000 1.000\nOutputVariable")
    assert read_fll(text).inputs[0].terms[0].mf == expected


def test_resolution_default_and_explicit() -> None:
    default = read_fll(variant(OBSTACLE, defuzzifier="Centroid").replace("Centroid 100", "Centroid"))
    expected = None if DEFAULT_POINTS["fuzzylite"] == FUZZYLITE_DEFAULT_RESOLUTION else FUZZYLITE_DEFAULT_RESOLUTION
    assert default.output.samples == expected  # pyfuzzylite 8: 1000
    assert read_fll(variant(OBSTACLE, resolution=37)).output.samples == 37
    assert read_fll(variant(OBSTACLE, resolution=DEFAULT_POINTS["fuzzylite"])).output.samples is None
    for d, name in zip(DEFUZZIFIERS, ("centroid", "bisector", "mom", "som", "lom"), strict=True):
        assert read_fll(variant(OBSTACLE, defuzzifier=d)).defuzzifier == name
    for a, name in zip(AGGREGATIONS, ("max", "probor", "sum"), strict=True):
        assert read_fll(variant(OBSTACLE, aggregation=a)).aggregation == name


def test_defaults_comments_descriptions_activation_and_unused_norms() -> None:
    text = OBSTACLE.replace("default: nan", "default: 0.25  # where no rule fires")
    assert read_fll(text).fallback == 0.25
    clipped = text.replace("default: 0.25", "default: 7.0").replace(
        "lock-range: false\n  aggregation", "lock-range: true\n  aggregation")
    assert read_fll(clipped).fallback == 1.0  # fuzzylite clips the default to the range under lock-range
    lenient = OBSTACLE.replace("  activation: General\n", "")
    lenient = lenient.replace("conjunction: none", "conjunction: DrasticProduct")
    assert read_fll(lenient) == read_fll(OBSTACLE)  # no rule has two literals: the norms have no effect
    assert read_fll("# a comment line\n" + OBSTACLE.replace("Engine: ObstacleAvoidance",
                                                            "Engine: ObstacleAvoidance\n  description: x")) \
        == read_fll(OBSTACLE)


# ------------------------------------------------------------------------------------------------------------------
# Errors: each unsupported construct names itself, its line and what is allowed

ERRORS = [
    # (old, new, pattern of the message, line of the replaced text)
    ("rule: if obstacle is left", "rule: if obstacle is very left", r"hedge 'very'.*allowed: none, or a single 'not'"),
    ("rule: if obstacle is left", "rule: if obstacle is not not left", r"hedge 'not not'"),
    ("rule: if obstacle is left then mSteer is right", "rule: if obstacle is any then mSteer is right",
     r"hedge 'any'"),
    ("rule: if obstacle is left then mSteer is right", "rule: if obstacle is left then mSteer is very right",
     r"hedge in the consequent \(very\)"),
    ("term: left Ramp 1.000 0.000\n  term: right Ramp 0.000 1.000\nOutputVariable",
     "term: left Cosine 0.5 0.2\n  term: right Ramp 0.000 1.000\nOutputVariable",
     r"term class Cosine is fuzzylite's, but not the toolkit's; allowed: Triangle, Trapezoid"),
    ("term: right Ramp 0.000 1.000\nRuleBlock", "term: right Constant 0.7\nRuleBlock",
     r"Constant is a Takagi-Sugeno term"),
    ("term: right Ramp 0.000 1.000\nRuleBlock", "term: right Linear 0.7 0.0\nRuleBlock", r"Linear is a Takagi-Sugeno"),
    ("term: right Ramp 0.000 1.000\nRuleBlock", "term: right Triangle 0.0 0.5 1.0 0.5\nRuleBlock",
     r"height 0.5 is not supported.*allowed: no height, or 1"),
    ("term: right Ramp 0.000 1.000\nRuleBlock", "term: right Discrete 0 0 1 1 0.9\nRuleBlock", r"height 0.9"),
    ("term: right Ramp 0.000 1.000\nRuleBlock", "term: right Triangle 0.0 0.5\nRuleBlock",
     r"takes 3 parameters \(or 4 with the height\), got 2"),
    ("term: right Ramp 0.000 1.000\nRuleBlock", "term: right Ramp 0.5 0.5\nRuleBlock", r"Ramp 0.5 0.5: start == end"),
    ("term: right Ramp 0.000 1.000\nRuleBlock", "term: right Ramp -inf 0.5\nRuleBlock", r"must be finite"),
    ("term: right Ramp 0.000 1.000\nRuleBlock", "term: right Triangle 0 inf inf\nRuleBlock", r"infinite peak"),
    ("term: right Ramp 0.000 1.000\nRuleBlock", "term: right SShape 0.6 0.4\nRuleBlock",
     r"term 'right' \(SShape 0.6 0.4\) of 'mSteer': needs start < end \(fuzzylite's formula then differs"),
    ("term: right Ramp 0.000 1.000\nRuleBlock", "term: right Triangle 0.6 0.5 1.0\nRuleBlock", r"need a <= b <= c"),
    ("term: right Ramp 0.000 1.000\nRuleBlock", "term: right GaussianProduct 0.6 0 0.4 0.1\nRuleBlock",
     r"\(GaussianProduct 0.6 0 0.4 0.1\) of 'mSteer': needs standardDeviationA, standardDeviationB != 0"),
    ("term: right Ramp 0.000 1.000\nRuleBlock", "term: right Bell 0.5 0 2\nRuleBlock",
     r"\(Bell 0.5 0 2\) of 'mSteer': needs width != 0, slope > 0"),
    ("term: right Ramp 0.000 1.000\nRuleBlock", "term: right Triangle 0 x 1\nRuleBlock", r"expected a number"),
    ("term: right Ramp 0.000 1.000\nRuleBlock", "term: if Ramp 0 1\nRuleBlock", r"term name 'if' is a keyword"),
    ("term: right Ramp 0.000 1.000\nRuleBlock", "term: right Ramp 0.000 1.000\n  term: right Ramp 0 1\nRuleBlock",
     r"term 'right' of 'mSteer' defined twice"),
    ("RuleBlock: mamdani", "OutputVariable: other\n  range: 0 1\n  aggregation: Maximum\n  defuzzifier: Centroid\n"
     "  term: a Triangle 0 0.5 1\nRuleBlock: mamdani", r"several output variables"),
    ("activation: General", "activation: Highest 2", r"activation Highest 2 is fuzzylite's, but not the toolkit's; "
                                                      r"allowed: General"),
    ("rule: if obstacle is left then mSteer is right",
     "rule: if obstacle is left and obstacle is right or obstacle is left then mSteer is right",
     r"mixes 'and' and 'or'.*allowed: only 'and' or only 'or'"),
    ("rule: if obstacle is left then mSteer is right", "rule: if obstacle is left then mSteer is right and mSteer "
                                                       "is left", r"several conclusions"),
    ("rule: if obstacle is left then mSteer is right", "rule: if mSteer is left then mSteer is right",
     r"proposition on the output variable 'mSteer'"),
    ("rule: if obstacle is left then mSteer is right", "rule: if speed is left then mSteer is right",
     r"unknown input variable 'speed'; inputs: obstacle"),
    ("rule: if obstacle is left then mSteer is right", "rule: if obstacle is middle then mSteer is right",
     r"unknown term 'middle' of 'obstacle'; terms: left, right"),
    ("rule: if obstacle is left then mSteer is right", "rule: if obstacle is left then mSteer is up",
     r"unknown term 'up' of 'mSteer'"),
    ("rule: if obstacle is left then mSteer is right", "rule: if obstacle is left then mSteer is right with 1.5",
     r"rule weight 1.5: must lie in \[0, 1\]"),
    ("rule: if obstacle is left then mSteer is right", "rule: if (obstacle is left then mSteer is right",
     r"unbalanced '\('"),
    ("rule: if obstacle is left then mSteer is right", "rule: obstacle is left then mSteer is right",
     r"expected 'if \.\.\. then \.\.\.'"),
    ("defuzzifier: Centroid 100", "defuzzifier: WeightedAverage", r"WeightedAverage is a Takagi-Sugeno / Tsukamoto"),
    ("defuzzifier: Centroid 100", "defuzzifier: Centroid 100.5", r"resolution must be an integer >= 2"),
    ("defuzzifier: Centroid 100", "defuzzifier: none", r"needs a defuzzifier"),
    ("aggregation: Maximum", "aggregation: BoundedSum",
     r"BoundedSum is fuzzylite's, but not the toolkit's \(BoundedSum is min\(1, a \+ b\); the toolkit's 'sum' is "
     r"UnboundedSum"),
    ("aggregation: Maximum", "aggregation: EinsteinSum", r"aggregation EinsteinSum.*allowed: Maximum, AlgebraicSum, "
                                                         r"UnboundedSum"),
    ("implication: AlgebraicProduct", "implication: none", r"needs 'implication'"),
    ("implication: AlgebraicProduct", "implication: HamacherProduct", r"implication HamacherProduct"),
    ("lock-previous: false", "lock-previous: true", r"lock-previous: true is not supported"),
    ("default: nan", "default: 3.0", r"default 3.0 lies outside the range.*lock-range: true"),
    ("range: 0.000 1.000\n  lock-range: false\n  term: left", "range: 0 inf\n  lock-range: false\n  term: left",
     r"range 0 inf: must be finite"),
    ("range: 0.000 1.000\n  lock-range: false\n  term: left", "range: 1 0\n  lock-range: false\n  term: left",
     r"need min < max"),
    ("InputVariable: obstacle\n  enabled: true", "InputVariable: obstacle\n  enabled: false",
     r"enabled: false is not supported"),
    ("RuleBlock: mamdani\n  enabled: true", "RuleBlock: mamdani\n  enabled: false", r"RuleBlock: enabled: false"),
    ("Engine: ObstacleAvoidance", "Engine: Obstacle Avoidance", r"Engine name 'Obstacle Avoidance' must be an ident"),
    ("lock-previous: false", "lock-previous: false\n  accumulation: Maximum", r"'accumulation' is FLL 5's name"),
    ("lock-previous: false", "lock-previous: false\n  colour: red", r"'colour' is not a key of OutputVariable"),
    ("lock-previous: false", "lock-previous: false\n  default: 0.3", r"'default' given twice.*first on line 14"),
    ("lock-previous: false", "lock-previous: false\n  just words", r"expected 'key: value'"),
]


@pytest.mark.parametrize(("old", "new", "pattern"), ERRORS, ids=[e[2][:40] for e in ERRORS])
def test_unsupported_constructs_name_themselves_and_their_line(old: str, new: str, pattern: str) -> None:
    assert old in OBSTACLE
    text = OBSTACLE.replace(old, new, 1)
    changed = next(i for i, (a, b) in enumerate(zip(OBSTACLE.splitlines(), text.splitlines(), strict=False), 1)
                   if a != b)
    with pytest.raises(ToolkitValueError, match=pattern) as info:
        read_fll(text, source="obstacle.fll")
    line = int(re.match(r"obstacle\.fll:(\d+): ", str(info.value)).group(1))
    assert changed <= line <= changed + new.count("\n"), str(info.value)


def test_structural_errors() -> None:
    rb = OBSTACLE.index("RuleBlock")
    with pytest.raises(ToolkitValueError, match=r"several rule blocks"):
        read_fll(OBSTACLE + OBSTACLE[rb:].replace("mamdani", "second"))
    with pytest.raises(ToolkitValueError, match=r"no RuleBlock"):
        read_fll(OBSTACLE[:rb])
    with pytest.raises(ToolkitValueError, match=r"<fll>:1: 'range' before any block"):
        read_fll("range: 0 1\n" + OBSTACLE)
    with pytest.raises(ToolkitValueError, match=r"no 'Engine: name' line"):
        read_fll(OBSTACLE.replace("Engine: ObstacleAvoidance\n", ""))
    two = TWO_INPUTS.replace("conjunction: AlgebraicProduct", "conjunction: none")
    with pytest.raises(ToolkitValueError, match=r"needs 'conjunction'"):
        read_fll(two)


# ------------------------------------------------------------------------------------------------------------------
# Writing and round trips


@pytest.mark.parametrize("name", BASES)
def test_round_trip_of_hand_written_files(name: str) -> None:
    s = read_fll(BASES[name])
    text = write_fll(s)
    assert read_fll(text) == s
    assert write_fll(read_fll(text)) == text


@settings(max_examples=80)
@given(st.randoms(use_true_random=False))
def test_round_trip_of_random_systems(rnd: random.Random) -> None:
    s = random_system(rnd)
    assert read_fll(write_fll(s)) == canonical(s)


def test_floats_are_written_with_repr_precision() -> None:
    awkward = (0.1 + 0.2, 1 / 3, 2 / 3 + 1e-15, 1e-300, 123456789.123456789)
    s = MamdaniSystem("f", (Variable("x", -1e-300, 1.0, (Term("a", Tri(*awkward[:3])),)),),
                      Variable("y", 0.0, 1e9, (Term("b", Tri(awkward[3], awkward[4], 1e9)),), samples=3),
                      (Rule((("x", "a"),), "b", weight=0.1 + 0.7),), fallback=math.pi, evaluation="fuzzylite")
    text = write_fll(s)
    assert "0.30000000000000004" in text and "with 0.7999999999999999" in text and "default: 3.141592653589793" in text
    assert read_fll(text) == s


def test_writer_refuses_other_evaluations_and_names_fuzzylite_cannot_hold() -> None:
    s = read_fll(OBSTACLE)
    with pytest.raises(ToolkitValueError, match=r"evaluation 'matlab' is not fuzzylite's.*dataclasses.replace"):
        write_fll(dataclasses.replace(s, evaluation="matlab"))
    out = dataclasses.replace(s.output, terms=(Term("to the right", s.output.terms[1].mf), s.output.terms[0]))
    bad = dataclasses.replace(s, output=out, rules=(Rule((("obstacle", "left"),), "to the right"),))
    with pytest.raises(ToolkitValueError, match=r"term of 'mSteer' 'to the right' cannot be written to FLL"):
        write_fll(bad)
    with pytest.raises(ToolkitValueError, match=r"input variable 'not' cannot be written"):
        write_fll(dataclasses.replace(s, inputs=(dataclasses.replace(s.inputs[0], name="not"),),
                                      rules=(Rule((("not", "left"),), "right"),)))


def test_written_text_is_fuzzylites_layout(tmp_path) -> None:
    s = read_fll(TWO_INPUTS)
    text = write_fll(s)
    assert text.splitlines()[:5] == ["Engine: TwoInputs", "InputVariable: e", "  enabled: true", "  range: -1.0 1.0",
                                     "  lock-range: true"]
    assert "  defuzzifier: Centroid 100\n  default: 0.0\n  lock-previous: false\n" in text
    assert "  rule: if e is neg and de is not n then u is ns\n" in text
    assert "  rule: if e is zero or de is n or e is neg then u is ns with 0.5\n" in text
    path = tmp_path / "two.fll"
    save_fll(s, path)
    assert path.read_text() == text and load_fll(path) == s
    path.write_bytes(b"\xff\xfe")
    with pytest.raises(ToolkitValueError, match=r"not UTF-8"):
        load_fll(path)


def test_committed_paper_files_equal_the_generated_text() -> None:
    from toolkit.paper.files import paper_fll_texts

    texts = paper_fll_texts(load_scenario(builtin_scenario("case_a")).controller.fuzzy)
    assert sorted(texts) == ["kappa1.fll", "kappa23.fll"]
    for name, text in texts.items():
        committed = (DATA_DIR / name).read_text(encoding="utf-8")
        assert committed == text, f"{name} is stale: run python scripts/write_paper_files.py"
        s = load_fll(DATA_DIR / name)
        assert s.evaluation == "fuzzylite" and s.name == name.removesuffix(".fll")
        assert "lock-range: true" in text and len(s.rules) == 25


def test_pyfuzzylite_is_not_in_the_toolkit_environment() -> None:
    assert importlib.util.find_spec("fuzzylite") is None, (
        "pyfuzzylite pins numpy < 2: it belongs in its own environment ($FABC_FUZZYLITE_PYTHON), not the toolkit's")


# ------------------------------------------------------------------------------------------------------------------
# The oracle: pyfuzzylite's Engine.process() against toolkit.fuzzy.evaluate(evaluation="fuzzylite")


@pytest.fixture(scope="module")
def oracle() -> str:
    require(oracle_python(), f"the pyfuzzylite oracle (${ENV_VAR}: a python with pyfuzzylite {EXPECTED_VERSION})")
    return oracle_python()  # type: ignore[return-value]


def test_oracle_is_the_expected_pyfuzzylite(oracle: str) -> None:
    assert oracle_version() == EXPECTED_VERSION


def points_for(system: MamdaniSystem, n: int, seed: int, *, outside: bool = False) -> list[dict[str, float]]:
    """``n`` random inputs inside the ranges (or, with ``outside``, up to half a range beyond them), plus the
    range ends and every term vertex inside the range, for each input."""
    rng = np.random.default_rng(seed)
    columns = {}
    for v in system.inputs:
        lo, hi = v.universe_min, v.universe_max
        pad = 0.5 * (hi - lo) if outside else 0.0
        special = [lo, hi, 0.5 * (lo + hi)]
        for t in v.terms:
            special += [x for x in getattr(t.mf, "vertices", ()) if lo <= x <= hi]
        special = special[: n // 2]
        columns[v.name] = np.concatenate([rng.permutation(np.resize(special, n // 2)),
                                          rng.uniform(lo - pad, hi + pad, n - n // 2)])
    return [{k: float(c[i]) for k, c in columns.items()} for i in range(n)]


def compare(system: MamdaniSystem, points: list[dict[str, float]], expected: list[float | None], what: str,
            fallback_for_none: float | None = None) -> None:
    """The toolkit's outputs at ``points`` equal the oracle's to TOL (``None``: the oracle's nan, then the toolkit
    must return ``fallback_for_none``); a failure lists the first disagreements with their inputs."""
    names = system.input_names
    got = evaluate(system, {n: np.array([p[n] for p in points]) for n in names})
    bad, seen = [], set()
    for i, (p, e) in enumerate(zip(points, expected, strict=True)):
        want = fallback_for_none if e is None else e
        if (want is None or not abs(float(got[i]) - want) <= TOL) and str(p) not in seen:
            seen.add(str(p))
            bad.append(f"  {p}: toolkit {float(got[i])!r}, fuzzylite {e!r}")
    assert not bad, (f"{what}: {len(bad)} distinct inputs of {len(points)} disagree beyond {TOL}; first ones:\n"
                     + "\n".join(bad[:8]))


@pytest.mark.parametrize("defuzzifier", DEFUZZIFIERS)
def test_oracle_hand_written_files(oracle: str, defuzzifier: str) -> None:
    """Each hand-written file with every aggregation and implication, as written by hand (inputs in range, nan
    where no rule fires -> the middle of the range) and as the toolkit writes it (inputs beyond the ranges too)."""
    cases, checks = [], []
    for base, text in BASES.items():
        for aggregation in AGGREGATIONS:
            for implication in IMPLICATIONS:
                fll_text = variant(text, defuzzifier=defuzzifier, aggregation=aggregation, implication=implication)
                s = read_fll(fll_text)
                inside = points_for(s, 120, seed=len(cases))
                outside = points_for(s, 60, seed=len(cases) + 1, outside=True)
                cases += [(fll_text, inside), (write_fll(s), outside)]
                what = f"{base} {defuzzifier} {aggregation} {implication}"
                checks += [(s, inside, what, s.fallback), (s, outside, what + " (written, beyond the ranges)", None)]
    results = run_oracle_cases(cases)
    failures = []
    for (s, points, what, fallback), expected in zip(checks, results, strict=True):
        try:
            compare(s, points, expected, what, fallback)
        except AssertionError as exc:
            failures.append(str(exc))
    assert not failures, "\n".join(failures)


@pytest.mark.filterwarnings("ignore::toolkit.fuzzy.NoRuleFiresWarning")  # random points may fall in a gap
@pytest.mark.parametrize("defuzzifier", ("centroid", "bisector", "mom", "som", "lom"))
def test_oracle_random_systems(oracle: str, defuzzifier: str) -> None:
    """Forty random systems (every term kind, operator and rule form FLL holds) at random inputs, beyond the ranges
    too, through write_fll."""
    rnd = random.Random(f"fll-{defuzzifier}")
    systems = [random_system(rnd, defuzzifier) for _ in range(40)]
    points = [points_for(s, 60, seed=k, outside=k % 2 == 1) for k, s in enumerate(systems)]
    results = run_oracle_cases([(write_fll(s), p) for s, p in zip(systems, points, strict=True)])
    failures = []
    for k, (s, p, expected) in enumerate(zip(systems, points, results, strict=True)):
        try:
            compare(s, p, expected, f"random system {k} ({defuzzifier})")
        except AssertionError as exc:
            failures.append(f"{exc}\n{write_fll(s)}")
    assert not failures, "\n".join(failures[:3]) + f"\n({len(failures)} of {len(systems)} systems disagree)"


def test_oracle_paper_systems(oracle: str) -> None:
    cases, checks = [], []
    for name in ("kappa1.fll", "kappa23.fll"):
        text = (DATA_DIR / name).read_text(encoding="utf-8")
        s = read_fll(text)
        points = points_for(s, 250, seed=7, outside=False) + points_for(s, 50, seed=8, outside=True)
        cases.append((text, points))
        checks.append((s, points, name))
    for (s, points, what), expected in zip(checks, run_oracle_cases(cases), strict=True):
        compare(s, points, expected, what)


def test_run_oracle_single_request(oracle: str) -> None:
    assert run_oracle(OBSTACLE, [{"obstacle": 0.0}, {"obstacle": 0.5}])[0] == pytest.approx(2 / 3, abs=1e-2)


#: Found by the random systems (and shrunk): at this input fuzzylite's maximum is a tie that the engine's
#: PiecewiseLinear arithmetic breaks.  x0's Discrete term is np.interp in fuzzylite, ``slope * (x - x_j) + y_j``;
#: the engine sums the segments' rises ``y_0 + sum_i s_i (clip(x, x_i, x_i+1) - x_i)``: 4 ulps apart here, so the
#: probabilistic sums of rule 2 round to 0.5 in one and 0.5 - 1 ulp in the other, and the plateaus tie differently.
PIECEWISE_TIE = """\
Engine: PiecewiseTie
InputVariable: x0
  range: 12.895933421259315 15.945209996284671
  lock-range: true
  term: t1 Discrete 14.77229420057678 0.46822890236569037 14.837127986869142 0.6224252255723347 \
15.209085120799077 0.2297396522240045 15.337082950563836 0.06067852199316681 15.742048672055944 0.19225666117561635
InputVariable: x1
  range: -5.045414110709361 -0.15915829101258705
  lock-range: true
  term: t3 Discrete -5.234823214941248 0.06945103737153191 -4.814652701199708 0.9460783315425991 \
-0.9055202322673663 0.4953651049426059 -0.38974137444082846 0.7421211906542523 0.4293691870626146 0.7343263238089097
InputVariable: x2
  range: 7.642461312318616 49.44107773572908
  lock-range: true
  term: t3 ZShape 32.644666756005606 40.892047464268245
OutputVariable: y
  range: -9.204539759527549 47.62089709689018
  aggregation: AlgebraicSum
  defuzzifier: MeanOfMaximum 1000
  default: 43.36856590835734
  term: t1 Trapezoid -9.204539759527549 -9.204539759527549 10.244196857604722 45.21555451302353
  term: t2 Trapezoid 4.1287844364716495 41.77922066268895 99.01055365744492 99.01055365744492
RuleBlock: rules
  conjunction: Minimum
  disjunction: AlgebraicSum
  implication: Minimum
  activation: General
  rule: if x2 is t3 then y is t1
  rule: if x0 is t1 or x1 is t3 then y is t1 with 0.5
  rule: if x1 is t3 then y is t2 with 0.9544710145862346
"""


def test_oracle_piecewise_linear_tie(oracle: str) -> None:
    """A tie of the maximum that holds only with np.interp's own arithmetic for point lists (fuzzylite's
    Discrete); a sum of segment rises is ulps away and moved the mean of maximum from 0.029 to 8.03."""
    s = read_fll(PIECEWISE_TIE)
    point = {"x0": 15.328934504263774, "x1": -0.3083196846937115, "x2": 31.68319824836971}
    (expected,) = run_oracle(PIECEWISE_TIE, [point])
    assert expected == pytest.approx(0.0292407766163789, abs=TOL)  # pyfuzzylite 8.0.6
    compare(s, [point], [expected], "PiecewiseTie")
