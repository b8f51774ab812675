"""Tests of the safe expression parser (toolkit.core.expressions)."""

from __future__ import annotations

import math
import pickle
import re
import time
from fractions import Fraction

import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import toolkit.core.expressions as expressions
from toolkit.core.expressions import (
    ALLOWED_FUNCTIONS,
    MAX_LENGTH,
    ExpressionError,
    T,
    TimeFunction,
    derivative,
    parse_constant,
    parse_number_or_expression,
    parse_time_expression,
    time_function,
)

KEY = "followers[0].l"


def parse(text: str) -> sp.Expr:
    return parse_time_expression(text, key=KEY)


# --------------------------------------------------------------------------------------------------
# Valid expressions
# --------------------------------------------------------------------------------------------------

VALID = [
    ("80*sin(0.2*t) + 300", 80 * sp.sin(sp.Rational(1, 5) * T) + 300),
    ("3*pi/2", 3 * sp.pi / 2),
    (
        "1 - 2.15*cos(t)*cos(3*t)*sin(t/5)",
        1 - sp.Rational(43, 20) * sp.cos(T) * sp.cos(3 * T) * sp.sin(T / 5),
    ),
    ("20", sp.Integer(20)),
    ("0.5", sp.Rational(1, 2)),
    ("-t", -T),
    ("+t", T),
    ("t**2 - 3*t + 1e-3", T**2 - 3 * T + sp.Rational(1, 1000)),
    (
        "tan(t) + asin(t/10) + acos(t/10) + atan(t)",
        sp.tan(T) + sp.asin(T / 10) + sp.acos(T / 10) + sp.atan(T),
    ),
    ("atan2(sin(t), 2 + cos(t))", sp.atan2(sp.sin(T), 2 + sp.cos(T))),
    ("sinh(t) * cosh(t) / (1 + tanh(t)**2)", sp.sinh(T) * sp.cosh(T) / (1 + sp.tanh(T) ** 2)),
    ("exp(-t/4) + log(2 + t**2) + sqrt(1 + t**2)", sp.exp(-T / 4) + sp.log(2 + T**2) + sp.sqrt(1 + T**2)),
    ("abs(sin(t))", sp.Abs(sp.sin(T))),
    ("exp(1)", sp.E),
    ("  (t + 1) * (t - 1)  ", (T + 1) * (T - 1)),
]


@pytest.mark.parametrize(("text", "expected"), VALID, ids=[text for text, _ in VALID])
def test_valid_expression_equals_hand_built_sympy(text: str, expected: sp.Expr) -> None:
    result = parse(text)
    assert result.free_symbols <= {T}
    for t_value in (-3.7, -1.0, 0.0, 0.3, 1.0, 2.5, 7.25):
        got = complex(result.subs(T, t_value).evalf(30))
        want = complex(expected.subs(T, t_value).evalf(30))
        assert got == pytest.approx(want, rel=1e-25, abs=1e-25)
    assert sp.simplify(result - expected) == 0


def test_case_a_distance_is_exactly_the_sympy_construction() -> None:
    assert parse("80*sin(0.2*t) + 300") == 80 * sp.sin(sp.Rational(1, 5) * T) + 300


def test_time_symbol_is_real_and_named_t() -> None:
    assert T.name == "t"
    assert T.is_real is True
    assert parse("t") is T


def test_float_literals_become_exact_rationals() -> None:
    assert parse("0.2") == sp.Rational(1, 5)
    assert parse("2.15") == sp.Rational(43, 20)
    assert parse("1e-3") == sp.Rational(1, 1000)
    assert parse("2.5e2") == sp.Integer(250)


@pytest.mark.parametrize(
    ("text", "expected"),
    [("-2**2", -4), ("2**3**2", 512), ("2**-1", sp.Rational(1, 2)), ("(-2)**2", 4), ("1 - 2 - 3", -4)],
)
def test_operator_precedence_follows_python(text: str, expected: int | sp.Rational) -> None:
    assert parse(text) == expected


def test_parse_number_or_expression_accepts_numbers_and_strings() -> None:
    assert parse_number_or_expression(20, key="leader.v") == 20
    assert parse_number_or_expression(0.5, key="leader.omega") == sp.Rational(1, 2)
    assert parse_number_or_expression("3*pi/2", key="followers[0].alpha") == 3 * sp.pi / 2


@pytest.mark.parametrize("value", [True, float("nan"), float("inf"), -float("inf"), None, [1], {"a": 1}])
def test_parse_number_or_expression_rejects_non_numbers(value: object) -> None:
    with pytest.raises(ExpressionError, match=r"^leader\.v: ") as info:
        parse_number_or_expression(value, key="leader.v")
    assert info.value.key == "leader.v"


def test_parse_constant() -> None:
    assert parse_constant("pi/2", key="leader.theta0") == pytest.approx(math.pi / 2, abs=1e-15)
    assert parse_constant(-50, key="leader.x0") == -50.0
    with pytest.raises(ExpressionError, match=r"^leader\.theta0: must be a constant.*depends on t"):
        parse_constant("pi/2 + t", key="leader.theta0")


# --------------------------------------------------------------------------------------------------
# The derivative: case B of the paper (Eq. 34)
# --------------------------------------------------------------------------------------------------

CASE_B_L = parse_time_expression("1 - 2.15*cos(t)*cos(3*t)*sin(t/5)", key="followers[0].l")
_, CASE_B_LDOT = time_function(CASE_B_L, key="followers[0].l")


def paper_ldot(t: float) -> float:
    """The paper's printed l-dot of case B (Eq. 34)."""
    return 2.15 * (
        math.sin(t) * math.cos(3 * t) * math.sin(t / 5)
        + 3 * math.cos(t) * math.sin(3 * t) * math.sin(t / 5)
        - (1 / 5) * math.cos(t) * math.cos(3 * t) * math.cos(t / 5)
    )


@given(st.floats(min_value=-200.0, max_value=200.0, allow_nan=False, allow_infinity=False))
def test_case_b_derivative_equals_paper_eq_34(t: float) -> None:
    assert CASE_B_LDOT(t) == pytest.approx(paper_ldot(t), rel=1e-12, abs=1e-12)


def test_case_b_derivative_symbolically_equals_paper_eq_34() -> None:
    printed = sp.Rational(43, 20) * (
        sp.sin(T) * sp.cos(3 * T) * sp.sin(T / 5)
        + 3 * sp.cos(T) * sp.sin(3 * T) * sp.sin(T / 5)
        - sp.Rational(1, 5) * sp.cos(T) * sp.cos(3 * T) * sp.cos(T / 5)
    )
    assert sp.simplify(derivative(CASE_B_L) - printed) == 0


def test_derivative_of_abs_is_sign_times_inner_derivative() -> None:
    assert derivative(parse("abs(sin(t))")) == sp.sign(sp.sin(T)) * sp.cos(T)
    rate = derivative(parse("abs(asin(t/2))"))
    assert not rate.has(sp.re, sp.im, sp.Derivative)
    assert rate == sp.sign(sp.asin(T / 2)) / (2 * sp.sqrt(1 - T**2 / 4))


# --------------------------------------------------------------------------------------------------
# time_function
# --------------------------------------------------------------------------------------------------


def test_time_function_values_and_shapes() -> None:
    f, fdot = time_function(parse("80*sin(0.2*t) + 300"))
    assert isinstance(f(1.0), float)
    assert f(0.0) == pytest.approx(300.0)
    assert fdot(0.0) == pytest.approx(16.0)
    times = np.linspace(0.0, 10.0, 7)
    np.testing.assert_allclose(f(times), 80 * np.sin(0.2 * times) + 300, rtol=1e-14)
    np.testing.assert_allclose(fdot(times), 16 * np.cos(0.2 * times), rtol=1e-14)


def test_time_function_constants_broadcast_to_the_shape_of_t() -> None:
    f, fdot = time_function(parse("3*pi/2"))
    grid = np.zeros((4, 3))
    assert f(grid).shape == (4, 3)
    np.testing.assert_allclose(f(grid), 3 * np.pi / 2)
    assert fdot(grid).shape == (4, 3)
    np.testing.assert_array_equal(fdot(grid), 0.0)
    assert f(2.0) == pytest.approx(3 * math.pi / 2)
    assert fdot(np.arange(5.0)).shape == (5,)


def test_time_function_pickles_by_expression() -> None:
    f, _ = time_function(parse("1 - 2.15*cos(t)*cos(3*t)*sin(t/5)"))
    clone = pickle.loads(pickle.dumps(f))
    assert isinstance(clone, TimeFunction)
    assert clone.expr == f.expr
    assert clone(1.3) == f(1.3)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [("log(t)", "log(t) is -inf at t = 0"), ("1/t", "at t = 0"), ("sqrt(t) + 1", "time derivative")],
)
def test_time_function_rejects_non_finite_at_zero(text: str, fragment: str) -> None:
    with pytest.raises(ExpressionError, match=r"^leader\.v: ") as info:
        time_function(parse(text), key="leader.v")
    assert fragment in str(info.value)


def test_time_function_rejects_other_symbols() -> None:
    with pytest.raises(ExpressionError, match="other than t"):
        time_function(T + sp.Symbol("x"), key="leader.v")


# --------------------------------------------------------------------------------------------------
# Rejections
# --------------------------------------------------------------------------------------------------

REJECTED = [
    ("__import__('os')", "unknown function '__import__'"),
    ("__import__('os').system('true')", "only the listed functions may be called"),
    ("t.foo", "attribute access not allowed: 't.foo'"),
    ("sin(t).__class__", "attribute access"),
    ("(lambda: 1)()", "only the listed functions may be called"),
    ("lambda: 1", "lambda functions not allowed"),
    ("'300'", "strings not allowed"),
    ("x", "unknown name 'x'"),
    ("x + t", "unknown name 'x'"),
    ("2^3", "use ** for powers"),
    ("nan", "unknown name 'nan'"),
    ("inf * t", "unknown name 'inf'"),
    ("1e999", "not finite"),
    ("e**t", "exp(1)"),
    ("[t][0]", "subscripts not allowed"),
    ("t[0]", "subscripts not allowed"),
    ("[x for x in (1, 2)]", "comprehensions not allowed"),
    ("sin(x=t)", "keyword arguments not allowed"),
    ("sin(*t)", "starred arguments not allowed"),
    ("sin(t, 2)", "sin takes 1 argument"),
    ("atan2(t)", "atan2 takes 2 arguments"),
    ("log(t, 10)", "log takes 1 argument"),
    ("t(2)", "'t' is not a function"),
    ("sin", "function 'sin' must be called"),
    ("Sin(t)", "did you mean 'sin'?"),
    ("ln(t)", "use log"),
    ("sign(t)", "unknown function 'sign'"),
    ("min(t, 1)", "unknown function 'min'"),
    ("t // 2", "operator '//' is not allowed"),
    ("t % 2", "operator '%' is not allowed"),
    ("t < 1", "comparisons not allowed"),
    ("t and 1", "'and'/'or' not allowed"),
    ("not t", "operator 'not' is not allowed"),
    ("1 if t else 2", "conditional expressions not allowed"),
    ("True", "True/False not allowed"),
    ("2j", "complex numbers not allowed"),
    ("(t, 1)", "tuples not allowed"),
    ("{}", "dicts not allowed"),
    ("(y := 2)", "assignments (:=) not allowed"),
    ("f'{t}'", "strings not allowed"),
    ("1/0", "division by zero"),
    ("t/(t - t)", "division by zero"),
    ("log(0)", "not finite"),
    ("sqrt(-1)", "not a real number"),
    ("asin(2)", "not a real number"),
    ("exp(1000)", "finite number"),
    ("10**400", "too large"),
    ("0**-1", "zero to a negative power"),
    ("atan2(0, 0)", "undefined"),
    ("", "empty expression"),
    ("   ", "empty expression"),
    ("sin(", "cannot parse"),
    ("t +", "cannot parse"),
    ("import os", "cannot parse"),
    ("t = 1", "cannot parse"),
    ("1; 2", "cannot parse"),
    ("t\x00", "cannot parse"),
]


@pytest.mark.parametrize(("text", "fragment"), REJECTED, ids=[repr(text) for text, _ in REJECTED])
def test_rejected_construct_names_the_key_and_the_problem(text: str, fragment: str) -> None:
    with pytest.raises(ExpressionError) as info:
        parse(text)
    message = str(info.value)
    assert message.startswith(f"{KEY}: ")
    assert fragment in message
    assert info.value.key == KEY
    assert "\n" not in message
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("text", ["x + 1", "sinn(t)", "t.real", "2^3", "sin("])
def test_messages_for_unknown_pieces_list_what_is_allowed(text: str) -> None:
    with pytest.raises(ExpressionError) as info:
        parse(text)
    message = str(info.value)
    assert repr(text) in message, "the offending text is quoted"
    for name in ALLOWED_FUNCTIONS:
        assert f"{name}(" in message
    assert "the variable t" in message
    assert "pi" in message


def test_syntax_error_is_not_a_raw_syntax_error() -> None:
    with pytest.raises(ExpressionError) as info:
        parse("80*sin(0.2*t")
    assert not isinstance(info.value, SyntaxError)
    assert info.value.__cause__ is None
    assert "was never closed" in str(info.value)


def test_too_long_input_is_rejected() -> None:
    text = "+".join(["t"] * 300)
    assert len(text) > MAX_LENGTH
    with pytest.raises(ExpressionError, match=rf"^{re.escape(KEY)}: .*at most 500"):
        parse(text)
    parse(" + ".join(["t"] * 40))  # long but reasonable input is fine


@pytest.mark.parametrize("text", ["sin(" * 60 + "t" + ")" * 60, "-" * 200 + "t", "t" + "**t" * 120])
def test_too_deep_nesting_is_rejected(text: str) -> None:
    with pytest.raises(ExpressionError, match="nest"):
        parse(text)


@pytest.mark.parametrize(
    "text",
    [
        "exp(10**30*log(2*t))",
        "exp(1)**(10**30*log(2*t))",
        "(((((2*t)**99)**99)**99)**99)**99",
        "(2*t)**(10**30)",
        "2**(10**30)",
        "0.5**(10**30)",
        "9**9**9",
    ],
)
def test_exponent_explosions_are_rejected_quickly(text: str) -> None:
    start = time.perf_counter()
    with pytest.raises(ExpressionError, match=r"too large|larger than"):
        parse(text)
    assert time.perf_counter() - start < 5.0


def test_not_a_string_is_rejected() -> None:
    with pytest.raises(ExpressionError, match="expected an expression string"):
        parse_time_expression(3, key=KEY)  # type: ignore[arg-type]


def test_documented_lists_match_the_whitelist() -> None:
    doc = expressions.__doc__ or ""
    for name in ALLOWED_FUNCTIONS:
        assert name in doc
    assert set(expressions.ALLOWED_NAMES) == {"t", "pi"}
    assert set(ALLOWED_FUNCTIONS) == {
        "sin", "cos", "tan", "asin", "acos", "atan", "atan2",
        "sinh", "cosh", "tanh", "exp", "log", "sqrt", "abs",
    }  # fmt: skip


# --------------------------------------------------------------------------------------------------
# Property tests: random trees of allowed pieces against Python's own evaluation
# --------------------------------------------------------------------------------------------------

# A tree is ("num", text) | ("t",) | ("pi",) | ("neg", a) | ("pos", a) | ("bin", op, a, b)
# | ("call", name, args).  Rendered with full parentheses.

_DYADIC = st.integers(-40, 40).map(lambda n: f"({n / 4:.2f})")
_INTEGER = st.integers(-20, 20).map(lambda n: f"({n})")


def _render(tree: tuple) -> str:
    kind = tree[0]
    if kind == "num":
        return tree[1]
    if kind in ("t", "pi"):
        return kind
    if kind == "neg":
        return f"(-{_render(tree[1])})"
    if kind == "pos":
        return f"(+{_render(tree[1])})"
    if kind == "bin":
        return f"({_render(tree[2])} {tree[1]} {_render(tree[3])})"
    return f"{tree[1]}({', '.join(_render(arg) for arg in tree[2])})"


def _depth(tree: tuple) -> int:
    children = [part for part in tree[1:] if isinstance(part, tuple)]
    if tree[0] == "call":
        children = list(tree[2])
    return 1 + max((_depth(child) for child in children), default=0)


def _power_product(tree: tuple) -> int:
    """Largest product of |integer exponents| along a path (how far SymPy multiplies exponents)."""
    if tree[0] == "bin" and tree[1] == "**":
        return max(1, abs(int(tree[3][1].strip("()")))) * _power_product(tree[2])
    children = [part for part in tree[1:] if isinstance(part, tuple)]
    return max((_power_product(child) for child in children), default=1)


def _rational_trees() -> st.SearchStrategy[tuple]:
    leaves = st.one_of(
        st.tuples(st.just("num"), st.one_of(_INTEGER, _DYADIC)),
        st.just(("t",)),
    )

    def extend(children: st.SearchStrategy[tuple]) -> st.SearchStrategy[tuple]:
        return st.one_of(
            st.tuples(st.just("neg"), children),
            st.tuples(st.just("pos"), children),
            st.tuples(st.just("bin"), st.sampled_from(["+", "-", "*", "/"]), children, children),
            st.tuples(
                st.just("bin"), st.just("**"), children, st.integers(-2, 2).map(lambda n: ("num", f"({n})"))
            ),
        )

    return st.recursive(leaves, extend, max_leaves=12)


def _eval_fraction(tree: tuple, t: Fraction) -> Fraction:
    kind = tree[0]
    if kind == "num":
        return Fraction(tree[1].strip("()"))
    if kind == "t":
        return t
    if kind == "neg":
        return -_eval_fraction(tree[1], t)
    if kind == "pos":
        return +_eval_fraction(tree[1], t)
    op, a, b = tree[1], _eval_fraction(tree[2], t), _eval_fraction(tree[3], t)
    if op == "+":
        return a + b
    if op == "-":
        return a - b
    if op == "*":
        return a * b
    if op == "/":
        return a / b
    result = a ** int(b)
    assert isinstance(result, Fraction)
    return result


@settings(deadline=None, max_examples=200)
@given(_rational_trees(), st.fractions(min_value=-10, max_value=10, max_denominator=50))
def test_random_rational_trees_equal_python_exact_arithmetic(tree: tuple, t: Fraction) -> None:
    assume(_depth(tree) <= expressions.MAX_DEPTH and _power_product(tree) <= 64)
    text = _render(tree)
    try:
        expected = _eval_fraction(tree, t)
    except ZeroDivisionError:
        assume(False)
        return
    expr = parse(text)
    value = expr.subs(T, sp.Rational(t.numerator, t.denominator))
    assert value == sp.Rational(expected.numerator, expected.denominator), text


_ONE_ARG = ["sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh", "exp", "log", "sqrt", "abs"]
_MP_FUNCTIONS = {
    "sin": mpmath.sin,
    "cos": mpmath.cos,
    "tan": mpmath.tan,
    "asin": mpmath.asin,
    "acos": mpmath.acos,
    "atan": mpmath.atan,
    "sinh": mpmath.sinh,
    "cosh": mpmath.cosh,
    "tanh": mpmath.tanh,
    "exp": mpmath.exp,
    "log": mpmath.log,
    "sqrt": mpmath.sqrt,
    "abs": abs,
    "atan2": mpmath.atan2,
}


def _function_trees() -> st.SearchStrategy[tuple]:
    leaves = st.one_of(
        st.tuples(st.just("num"), st.one_of(_INTEGER, _DYADIC)),
        st.just(("t",)),
        st.just(("pi",)),
    )

    def extend(children: st.SearchStrategy[tuple]) -> st.SearchStrategy[tuple]:
        return st.one_of(
            st.tuples(st.just("neg"), children),
            st.tuples(st.just("bin"), st.sampled_from(["+", "-", "*", "/", "**"]), children, children),
            st.tuples(st.just("call"), st.sampled_from(_ONE_ARG), st.tuples(children)),
            st.tuples(st.just("call"), st.just("atan2"), st.tuples(children, children)),
        )

    return st.recursive(leaves, extend, max_leaves=8)


_TINY = mpmath.mpf("1e-20")
_HUGE = mpmath.mpf("1e30")


class _NothingToCompareError(Exception):
    """The tree's value is not a moderate real number at this t: nothing to compare."""


def _eval_mp(tree: tuple, t: mpmath.mpf) -> mpmath.mpf:
    """Evaluate a tree with Python (mpmath at 50 digits), refusing complex, huge or near-singular values."""
    kind = tree[0]
    if kind == "num":
        value = mpmath.mpf(tree[1].strip("()"))
    elif kind == "t":
        value = t
    elif kind == "pi":
        value = +mpmath.pi
    elif kind == "neg":
        value = -_eval_mp(tree[1], t)
    elif kind == "bin":
        a, b = _eval_mp(tree[2], t), _eval_mp(tree[3], t)
        op = tree[1]
        if (op == "/" and abs(b) < _TINY) or (op == "**" and (abs(a) < _TINY or abs(b) > 50)):
            raise _NothingToCompareError
        if op == "+":
            value = a + b
        elif op == "-":
            value = a - b
        elif op == "*":
            value = a * b
        elif op == "/":
            value = a / b
        else:
            value = a**b
    else:
        args = [_eval_mp(arg, t) for arg in tree[2]]
        if tree[1] in ("log", "sqrt") and abs(args[0]) < _TINY:
            raise _NothingToCompareError
        if tree[1] == "atan2" and abs(args[0]) < _TINY and (args[1] < 0 or abs(args[1]) < _TINY):
            raise _NothingToCompareError
        if tree[1] in ("exp", "sinh", "cosh") and abs(args[0]) > 300:
            raise _NothingToCompareError
        if tree[1] == "tan" and abs(mpmath.cos(args[0])) < _TINY:
            raise _NothingToCompareError
        if tree[1] in ("asin", "acos") and abs(abs(args[0]) - 1) < _TINY:
            raise _NothingToCompareError
        value = _MP_FUNCTIONS[tree[1]](*args)
    if isinstance(value, mpmath.mpc) or not mpmath.isfinite(value) or abs(value) > _HUGE:
        raise _NothingToCompareError
    return value


@settings(deadline=None, max_examples=150)
@given(_function_trees(), st.integers(-400, 400).map(lambda n: n / 64))
def test_random_function_trees_equal_python_evaluation(tree: tuple, t: float) -> None:
    text = _render(tree)
    assume(len(text) <= MAX_LENGTH and _depth(tree) <= expressions.MAX_DEPTH)
    with mpmath.workdps(50):
        try:
            expected = _eval_mp(tree, mpmath.mpf(t))
        except (_NothingToCompareError, ZeroDivisionError):
            assume(False)
            return
        try:
            expr = parse(text)
        except ExpressionError as exc:
            # Only the documented size guards may refuse a tree that Python evaluates at this t.
            assert "too large" in str(exc) or "larger than" in str(exc), str(exc)
            assume(False)
            return
        got = complex(expr.subs(T, sp.Rational(t)).evalf(40))
        assert abs(got.imag) <= 1e-20 * max(1.0, abs(got.real)), text
        assert got.real == pytest.approx(float(expected), rel=1e-12, abs=1e-12), text


_VALID_FUNCTIONS = [(parse(text), *time_function(parse(text))) for text, _ in VALID]


@settings(deadline=None)  # every example evaluates all VALID expressions at 30 digits: 0.3 s on a loaded machine
@given(st.floats(min_value=-9.5, max_value=9.5, allow_nan=False))
def test_lambdified_values_match_symbolic_values(t: float) -> None:
    for expr, f, fdot in _VALID_FUNCTIONS:
        want = float(expr.subs(T, sp.Float(t, 30)).evalf(30))
        assert f(t) == pytest.approx(want, rel=1e-10, abs=1e-10), expr
        rate = float(derivative(expr).subs(T, sp.Float(t, 30)).evalf(30))
        assert fdot(t) == pytest.approx(rate, rel=1e-9, abs=1e-9), expr
