"""MATLAB definitions the toolkit once refused (issue 37, point 4), each against an independent reference: MATLAB's
formulas typed in here from the Fuzzy Logic Toolbox documentation pages (trimf, trapmf, pimf, gauss2mf, smf, zmf,
dsigmf, psigmf) and, where a page leaves a case open, from MATLAB's own ``.m`` files (revisions of 2002); and
scikit-fuzzy's membership functions wherever scikit-fuzzy defines the case.  Also: messages in the file's order,
errors naming the file, a byte-order mark, and the warning where no rule fires (evalfis's)."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
import skfuzzy as fuzz
from fuzzylite_env import oracle_python, run_oracle
from hypothesis import given, settings
from hypothesis import strategies as st

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy import Curve, NoRuleFiresWarning, casadi_function, evaluate
from toolkit.fuzzy.files import load_system
from toolkit.fuzzy.fis import read_fis
from toolkit.fuzzy.fll import read_fll, write_fll
from toolkit.fuzzy.inference import membership_values

LO, HI = -10.0, 14.0
X = np.unique(np.concatenate([np.linspace(LO, HI, 2401), [1, 2, 3, 5, 8, 10]]))  # every edge itself included


# ------------------------------------------------------------------------------------------------------------------
# MATLAB's formulas, typed in from the documentation (the .m files where a page leaves a case open)


def sig(x, a, c):
    """sigmf page: f(x; a, c) = 1 / (1 + exp(-a (x - c)))."""
    return 1.0 / (1.0 + np.exp(-a * (x - c)))


def trimf(x, a, b, c):
    """trimf page: max(min((x-a)/(b-a), (c-x)/(c-b)), 0); trimf.m: 0 where x <= a or x >= c, the slopes on the
    open intervals, then y(x == b) = 1."""
    y = np.zeros_like(x)
    if a != b:
        m = (a < x) & (x < b)
        y[m] = (x[m] - a) / (b - a)
    if b != c:
        m = (b < x) & (x < c)
        y[m] = (c - x[m]) / (c - b)
    y[x == b] = 1.0
    return y


def trapmf(x, a, b, c, d):
    """trapmf page: max(min((x-a)/(b-a), 1, (d-x)/(d-c)), 0); trapmf.m: y1 = 1 for x >= b, y2 = 1 for x <= c."""
    y1 = np.where(x >= b, 1.0, 0.0)
    if a != b:
        m = (a <= x) & (x < b)
        y1[m] = (x[m] - a) / (b - a)
    y2 = np.where(x <= c, 1.0, 0.0)
    if c != d:
        m = (c < x) & (x <= d)
        y2[m] = (d - x[m]) / (d - c)
    return np.minimum(y1, y2)


def smf(x, a, b):
    """smf page's spline; smf.m: "When X0 >= X1, SMF becomes a step function which jumps from 0 to 1 at
    (X0+X1)/2" (y = x >= (x0+x1)/2)."""
    if a >= b:
        return (x >= (a + b) / 2).astype(float)
    m = (a + b) / 2
    return np.select([x <= a, x <= m, x <= b], [0.0, 2 * ((x - a) / (b - a)) ** 2, 1 - 2 * ((x - b) / (b - a)) ** 2],
                     1.0)


def zmf(x, a, b):
    """zmf page's spline; zmf.m: for X1 >= X0 "a reverse step function which jumps from 1 to 0 at (X0+X1)/2"."""
    if a >= b:
        return (x <= (a + b) / 2).astype(float)
    m = (a + b) / 2
    return np.select([x <= a, x <= m, x <= b], [1.0, 1 - 2 * ((x - a) / (b - a)) ** 2, 2 * ((x - b) / (b - a)) ** 2],
                     0.0)


def pimf(x, a, b, c, d):
    """pimf page: "the product of an smf function and a zmf function"."""
    return smf(x, a, b) * zmf(x, c, d)


def gauss2mf(x, s1, c1, s2, c2):
    """gauss2mf page / gauss2mf.m: y1 = gauss(s1, c1) for x <= c1 else 1, y2 = gauss(s2, c2) for x >= c2 else 1,
    y = y1 .* y2 ("when c1 > c2, the maximum value is less than one")."""
    y1 = np.where(x <= c1, np.exp(-(x - c1) ** 2 / (2 * s1**2)), 1.0)
    y2 = np.where(x >= c2, np.exp(-(x - c2) ** 2 / (2 * s2**2)), 1.0)
    return y1 * y2


def dsigmf(x, a1, c1, a2, c2):
    """dsigmf page: f1 - f2; dsigmf.m: y = abs(sigmf(x, params(1:2)) - sigmf(x, params(3:4)))."""
    return np.abs(sig(x, a1, c1) - sig(x, a2, c2))


def psigmf(x, a1, c1, a2, c2):
    """psigmf page: the product f1 f2."""
    return sig(x, a1, c1) * sig(x, a2, c2)


MATLAB = {"trimf": trimf, "trapmf": trapmf, "smf": smf, "zmf": zmf, "pimf": pimf, "gauss2mf": gauss2mf,
          "dsigmf": dsigmf, "psigmf": psigmf}


def fis_text(kind: str, params: list[float], lo: float = LO, hi: float = HI) -> str:
    """A one-input system whose input's term 'm' is ``kind params`` (and 'all' covers the range)."""
    return f"""[System]
Name='defs'
Type='mamdani'
NumInputs=1
NumOutputs=1
NumRules=2
DefuzzMethod='centroid'

[Input1]
Name='x'
Range=[{lo:g} {hi:g}]
NumMFs=2
MF1='m':'{kind}',[{' '.join(f'{p:g}' for p in params)}]
MF2='all':'trimf',[{lo - 1:g} {(lo + hi) / 2:g} {hi + 1:g}]

[Output1]
Name='y'
Range=[0 10]
NumMFs=2
MF1='low':'trimf',[0 2 5]
MF2='high':'trapmf',[5 8 10 10]

[Rules]
1, 1 (1) : 1
2, 2 (0.5) : 1
"""


def toolkit_mf(kind: str, params: list[float]) -> np.ndarray:
    system = read_fis(fis_text(kind, params))
    var = system.inputs[0]
    return membership_values(var, var.term("m"), X, sampled=True)


# ------------------------------------------------------------------------------------------------------------------
# The cases the issue names, on the range [-10, 14]

CASES = [("trimf", [2, 2, 5]), ("trapmf", [1, 1, 2, 3]), ("trapmf", [5, 8, 10, 10]), ("trimf", [2, 5, 5]),
         ("trimf", [3, 3, 3]), ("pimf", [1, 6, 3, 9]), ("gauss2mf", [1, 6, 2, 2]), ("smf", [2, 2]), ("smf", [6, 2]),
         ("zmf", [3, 3]), ("dsigmf", [1, 3, 2, 6]), ("dsigmf", [5, 2, 5, 7]), ("psigmf", [2, 3, -5, 8])]


@pytest.mark.parametrize(("kind", "params"), CASES)
def test_a_refused_definition_is_matlabs_formula(kind: str, params: list[float]) -> None:
    got = toolkit_mf(kind, params)
    want = MATLAB[kind](X, *params)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    assert got.min() >= 0.0 and got.max() <= 1.0


def test_vertical_edges_are_one_at_the_edge_and_zero_beyond() -> None:
    left, falling, right = (toolkit_mf(*c) for c in CASES[:3])
    at = {v: int(np.flatnonzero(np.equal(X, v))[0]) for v in (1, 2, 10)}
    assert left[at[2]] == 1.0 and left[at[2] - 1] == 0.0 and left[at[2] + 1] < 1.0
    assert falling[at[1]] == 1.0 and falling[at[1] - 1] == 0.0
    assert right[at[10]] == 1.0 and right[at[10] + 1] == 0.0


@pytest.mark.parametrize(("kind", "params"), [c for c in CASES if c[0] in ("trimf", "trapmf")])
def test_vertical_edges_are_skfuzzys_trimf_and_trapmf(kind: str, params: list[float]) -> None:
    np.testing.assert_allclose(toolkit_mf(kind, params), getattr(fuzz, kind)(X, params), rtol=0, atol=1e-15)


def test_where_scikit_fuzzy_has_the_case_it_agrees() -> None:
    # smf / zmf as a step: scikit-fuzzy's is nan at x == a (0 / 0) and MATLAB's elsewhere
    for kind in ("smf", "zmf"):
        with np.errstate(invalid="ignore"):
            sk = getattr(fuzz, kind)(X, 2.0, 2.0)
        ok = X != 2.0
        np.testing.assert_array_equal(toolkit_mf(kind, [2, 2])[ok], sk[ok])
    # dsigmf below 0: scikit-fuzzy's signed difference, MATLAB's (and fuzzylite's) absolute value
    sk = fuzz.dsigmf(X, 3.0, 1.0, 6.0, 2.0)
    assert sk.min() < -1e-4  # the dip the toolkit refused
    np.testing.assert_allclose(toolkit_mf("dsigmf", [1, 3, 2, 6]), np.abs(sk), rtol=0, atol=1e-15)


_P = st.floats(-8, 12, allow_nan=False)
_S = st.floats(0.2, 5)


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(["gauss2mf", "pimf", "smf", "zmf", "dsigmf", "psigmf"]), st.data())
def test_random_parameters_are_matlabs_formula_and_scikit_fuzzys_where_it_has_them(kind, data) -> None:
    if kind == "gauss2mf":
        params = [data.draw(_S), data.draw(_P), data.draw(_S), data.draw(_P)]
    elif kind in ("dsigmf", "psigmf"):
        params = [data.draw(st.floats(-4, 4)), data.draw(_P), data.draw(st.floats(-4, 4)), data.draw(_P)]
    elif kind == "pimf":
        params = [data.draw(_P) for _ in range(4)]
    else:
        params = [data.draw(_P), data.draw(_P)]
    got = Curve(*_engine(kind, params)).sample(X)
    with np.errstate(all="ignore"):  # np.select and scikit-fuzzy compute every branch (a width of 1e-155 overflows)
        want, sk = MATLAB[kind](X, *params), _skfuzzy(kind, params)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)
    assert got.min() >= 0.0 and got.max() <= 1.0
    if sk is not None:
        np.testing.assert_allclose(got, sk, rtol=0, atol=1e-14)


def _engine(kind: str, p: list[float]) -> tuple[str, tuple[float, ...]]:
    """MATLAB's order to the engine's (scikit-fuzzy's), as toolkit.fuzzy.fis maps it, written out here."""
    if kind in ("gauss2mf", "dsigmf", "psigmf"):
        return kind, (p[1], p[0], p[3], p[2])
    return kind, tuple(p)


def _skfuzzy(kind: str, p: list[float]) -> np.ndarray | None:
    """scikit-fuzzy's function where it defines the case (its asserts), else ``None``."""
    if kind == "gauss2mf":
        return fuzz.gauss2mf(X, p[1], p[0], p[3], p[2]) if p[1] <= p[3] else None
    if kind == "pimf":
        return fuzz.pimf(X, *p) if p[0] < p[1] <= p[2] < p[3] else None
    if kind in ("smf", "zmf"):
        return getattr(fuzz, kind)(X, *p) if p[0] < p[1] else None
    if kind == "dsigmf":
        return np.abs(fuzz.dsigmf(X, p[1], p[0], p[3], p[2]))
    return fuzz.psigmf(X, p[1], p[0], p[3], p[2])


# ------------------------------------------------------------------------------------------------------------------
# Whole systems: evalfis's algorithm by hand, numpy = CasADi, the interpolant refuses a step, fuzzylite agrees


def evalfis_reference(x: float) -> float:
    """The documented evalfis (min AND, min implication, max aggregation, centroid of 101 points) of
    ``fis_text("trimf", [2, 2, 5])`` from MATLAB's formulas above."""
    xs = np.clip(np.array([x]), LO, HI)
    w_low = trimf(xs, 2, 2, 5)[0]
    w_high = 0.5 * trimf(xs, LO - 1, (LO + HI) / 2, HI + 1)[0]
    ys = np.linspace(0, 10, 101)
    agg = np.maximum(np.minimum(w_low, trimf(ys, 0, 2, 5)), np.minimum(w_high, trapmf(ys, 5, 8, 10, 10)))
    return float((ys * agg).sum() / agg.sum())


def test_a_system_with_a_step_is_evalfis_on_numpy_and_casadi() -> None:
    system = read_fis(fis_text("trimf", [2, 2, 5]))
    f = casadi_function(system)
    for x in (-3.0, 1.999, 2.0, 2.5, 4.0, 5.0, 13.0):
        want = evalfis_reference(x)
        assert float(evaluate(system, {"x": x})) == pytest.approx(want, abs=1e-12)
        assert float(f(x)) == pytest.approx(want, abs=1e-12)


def test_the_interpolant_evaluation_refuses_a_step_and_says_why() -> None:
    system = read_fis(fis_text("trapmf", [1, 1, 2, 3]))
    with pytest.raises(ToolkitValueError, match=r"Trap 'm' of variable 'x': vertical rising edge \(a == b == 1\) "
                                                r"inside the universe \[-10, 14\]; under the interpolant evaluation"):
        dataclasses.replace(system, evaluation="interpolant")


@pytest.mark.skipif(oracle_python() is None, reason="the pyfuzzylite oracle ($FABC_FUZZYLITE_PYTHON) is not set")
def test_fuzzylite_computes_the_same_steps_and_curves() -> None:
    text = """Engine: steps
InputVariable: x
  enabled: true
  range: -10 14
  lock-range: true
  term: a Triangle 2 2 5
  term: b Trapezoid 5 8 10 10
  term: c Rectangle -4 0
  term: d GaussianProduct 6 1 2 2
  term: e SigmoidDifference 3 1 2 6
  term: f PiShape 1 6 3 9
OutputVariable: y
  enabled: true
  range: 0 10
  lock-range: false
  aggregation: Maximum
  defuzzifier: Centroid 1000
  default: nan
  lock-previous: false
  term: lo Triangle 0 2 5
  term: mid Triangle 2 5 8
  term: hi Trapezoid 5 8 10 10
RuleBlock: rules
  enabled: true
  conjunction: Minimum
  disjunction: Maximum
  implication: Minimum
  activation: General
  rule: if x is a then y is lo
  rule: if x is b then y is hi
  rule: if x is c then y is mid
  rule: if x is d then y is lo
  rule: if x is e then y is hi
  rule: if x is f then y is mid
"""
    system = read_fll(text)
    assert read_fll(write_fll(system)) == system
    points = [-10.0, -4.0, -2.0, 0.0, 0.5, 2.0, 3.3, 5.0, 7.0, 10.0, 10.5, 13.0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NoRuleFiresWarning)
        got = [float(evaluate(system, {"x": x})) for x in points]
    want = run_oracle(text, [{"x": x} for x in points])
    for x, g, w in zip(points, got, want, strict=True):
        assert w is not None and g == pytest.approx(w, abs=1e-12), x


# ------------------------------------------------------------------------------------------------------------------
# Messages, files, a byte-order mark, the warning where no rule fires


@pytest.mark.parametrize(("kind", "params", "pattern"), [
    ("gaussmf", [0, 1], r"MF1 'm' gaussmf \[0 1\]: needs sigma != 0"),
    ("gauss2mf", [1, 3, 0, 6], r"MF1 'm' gauss2mf \[1 3 0 6\]: needs sigma1, sigma2 != 0"),
    ("gbellmf", [0, 2, 6], r"MF1 'm' gbellmf \[0 2 6\]: needs a != 0, b > 0"),
    ("trimf", [3, 1, 5], r"MF1 'm' trimf \[3 1 5\]: need a <= b <= c, got \(3, 1, 5\)"),
])
def test_fis_messages_show_the_parameters_in_the_files_order(kind: str, params: list[float], pattern: str) -> None:
    with pytest.raises(ToolkitValueError, match=r"^<fis>:13: \[Input1\]: " + pattern):
        read_fis(fis_text(kind, params))


def test_dsigmf_1_3_2_6_is_read_and_shown_in_matlabs_order() -> None:
    system = read_fis(fis_text("dsigmf", [1, 3, 2, 6]))
    assert system.inputs[0].term("m").mf == Curve("dsigmf", (3.0, 1.0, 6.0, 2.0))  # the engine's order
    assert "MF1='m':'dsigmf',[1 3 2 6]" in __import__("toolkit.fuzzy.fis", fromlist=["write_fis"]).write_fis(system)


@pytest.mark.parametrize(("suffix", "text"), [
    (".fis", "[System]\nName='x'\n"),
    (".fis", fis_text("gaussmf", [0, 1])),
    (".fll", "Engine: e\nInputVariable: x\n  range: 0 1\n"),
    (".toml", "name = 'x'\n"),
    (".toml", "name = \n"),
])
def test_every_reading_error_names_the_file(tmp_path, suffix: str, text: str) -> None:
    path = tmp_path / f"bad{suffix}"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ToolkitValueError) as info:
        load_system(path)
    assert str(info.value).startswith(str(path)), str(info.value)


@pytest.mark.parametrize("suffix", [".fis", ".fll", ".toml"])
def test_a_byte_order_mark_is_accepted(tmp_path, suffix: str) -> None:
    from toolkit.fuzzy.files import dumps

    system = read_fis(fis_text("trimf", [2, 2, 5]))
    if suffix == ".fll":
        system = dataclasses.replace(system, evaluation="fuzzylite")
    plain, marked = tmp_path / f"plain{suffix}", tmp_path / f"marked{suffix}"
    plain.write_text(dumps(system, suffix), encoding="utf-8")
    marked.write_bytes(b"\xef\xbb\xbf" + dumps(system, suffix).encode("utf-8"))
    assert load_system(marked) == load_system(plain)


def test_no_rule_fires_warns_once_as_evalfis_and_returns_the_middle_of_the_range() -> None:
    text = fis_text("trimf", [2, 2, 5]).replace("NumRules=2", "NumRules=1").replace("2, 2 (0.5) : 1\n", "")
    system = read_fis(text)
    with pytest.warns(NoRuleFiresWarning, match=r"^defs: no rule fires at x=0; the output there is the fallback 5 "
                                                r"\(MATLAB's evalfis warns likewise") as record:
        assert float(evaluate(system, {"x": 0.0})) == 5.0  # evalfis: "set to its mean range value"
    assert len(record) == 1 and "\n" not in str(record[0].message)
    with pytest.warns(NoRuleFiresWarning, match=r"no rule fires at 2 of 3 points \(the first: x=-1\)"):
        evaluate(system, {"x": np.array([-1.0, 3.0, 9.0])})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        evaluate(system, {"x": np.array([2.0, 3.0])})  # a rule fires at each: no warning
