"""Safe parsing of user-written expressions in the time ``t``.

Scenario files give the leader's speeds ``v(t)``, ``omega(t)`` and each follower's desired distance
``l(t)`` and bearing ``alpha(t)`` as short formulas.  ``sympy.sympify`` would evaluate such a string as
Python code, so it is never used on user text.  Instead :func:`parse_time_expression` parses the string
with :mod:`ast` (``mode="eval"``), walks the tree against a whitelist and builds the SymPy expression
itself.

What an expression may contain
------------------------------
* numbers: ``int`` and ``float`` literals (``300``, ``0.2``, ``1e-3``), finite only;
* the variable ``t`` (the real SymPy symbol :data:`T`) and the constant ``pi``;
* the operators ``+ - * / **``, unary ``+`` and ``-``, and parentheses;
* the functions ``sin cos tan asin acos atan atan2(y, x) sinh cosh tanh exp log sqrt abs``
  (``log`` is the natural logarithm, one argument only).

Decisions (deliberately rejected)
---------------------------------
* ``^`` is rejected with the hint "use ** for powers" (in Python it is XOR, and silently meaning
  power here would make the same text mean two things).
* ``e`` is not a name: write ``exp(1)``.  A lone letter ``e`` is too easily a typo or a variable.
* ``sign``, ``min``, ``max``, ``floor`` and the like are not offered: the toolkit differentiates every
  expression symbolically and feeds the derivative to the controller, so only functions that are
  smooth (``abs``: smooth almost everywhere, derivative ``sign(u)*u'``) are allowed.
* Everything else is rejected: other names, attribute access, subscripts, calls of anything but the
  functions above, keyword or starred arguments, lambdas, comprehensions, strings, ``True``/``False``,
  complex literals, comparisons, conditionals, ``//``, ``%``, ``@`` and bit operators.
* Input longer than :data:`MAX_LENGTH` characters or nested deeper than :data:`MAX_DEPTH` is rejected,
  as are numeric exponents larger than :data:`MAX_EXPONENT` and constants whose exact value would need
  more than :data:`MAX_BITS` bits (SymPy computes integer powers exactly, so ``(2*t)**(10**30)``
  would otherwise never finish).

Float literals are converted to exact rationals through their shortest decimal form (``0.2`` becomes
``1/5``), so symbolic derivations and generated code see the number the user wrote.  Constant parts
must evaluate to finite real numbers (``1/0``, ``sqrt(-1)``, ``log(0)`` and ``exp(1000)`` are errors).

Every rejection raises :class:`ExpressionError` (a :class:`ValueError`) whose message names the key
(for example ``followers[0].l``), quotes the offending piece and says what is allowed.

:func:`time_function` turns an expression into fast NumPy callables of ``t`` for the expression and its
symbolic time derivative.
"""

from __future__ import annotations

import ast
import difflib
import math
from collections.abc import Callable
from fractions import Fraction
from typing import Any, Final, overload

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike, NDArray

from toolkit.core.errors import ToolkitError

__all__ = [
    "ALLOWED_FUNCTIONS",
    "ALLOWED_NAMES",
    "ALLOWED_SUMMARY",
    "MAX_BITS",
    "MAX_DEPTH",
    "MAX_EXPONENT",
    "MAX_LENGTH",
    "ExpressionError",
    "T",
    "TimeFunction",
    "derivative",
    "parse_constant",
    "parse_number_or_expression",
    "parse_time_expression",
    "time_function",
]

T: Final = sp.Symbol("t", real=True)
"""The time variable of every expression (a real SymPy symbol named ``t``)."""

MAX_LENGTH: Final = 500
"""Longest accepted expression text, in characters."""

MAX_DEPTH: Final = 50
"""Deepest accepted nesting of the syntax tree (each operator or call is one level)."""

MAX_EXPONENT: Final = 1000
"""Largest magnitude of a numeric exponent (``x**n``, and ``n`` in ``exp(n*log(x))``)."""

MAX_BITS: Final = 4096
"""Largest bit length of the numerator or denominator of any exact number inside an expression."""

# name -> (SymPy constructor, number of arguments, how it is written in messages)
_FUNCTIONS: Final[dict[str, tuple[Callable[..., sp.Expr], int, str]]] = {
    "sin": (sp.sin, 1, "sin(x)"),
    "cos": (sp.cos, 1, "cos(x)"),
    "tan": (sp.tan, 1, "tan(x)"),
    "asin": (sp.asin, 1, "asin(x)"),
    "acos": (sp.acos, 1, "acos(x)"),
    "atan": (sp.atan, 1, "atan(x)"),
    "atan2": (sp.atan2, 2, "atan2(y, x)"),
    "sinh": (sp.sinh, 1, "sinh(x)"),
    "cosh": (sp.cosh, 1, "cosh(x)"),
    "tanh": (sp.tanh, 1, "tanh(x)"),
    "exp": (sp.exp, 1, "exp(x)"),
    "log": (sp.log, 1, "log(x)"),
    "sqrt": (sp.sqrt, 1, "sqrt(x)"),
    "abs": (sp.Abs, 1, "abs(x)"),
}
_NAMES: Final[dict[str, sp.Expr]] = {"t": T, "pi": sp.pi}

ALLOWED_FUNCTIONS: Final[tuple[str, ...]] = tuple(_FUNCTIONS)
ALLOWED_NAMES: Final[tuple[str, ...]] = tuple(_NAMES)
ALLOWED_SUMMARY: Final = (
    "allowed: numbers, the variable t, the constant pi, + - * / ** (powers), unary + and -, "
    "parentheses, and the functions " + ", ".join(spec[2] for spec in _FUNCTIONS.values())
)

# Common spellings from other languages, with what to write instead.
_NAME_HINTS: Final[dict[str, str]] = {
    "e": "for Euler's number write exp(1)",
    "E": "for Euler's number write exp(1)",
    "PI": "write pi",
    "Pi": "write pi",
    "nan": "numbers must be finite",
    "inf": "numbers must be finite",
    "ln": "use log (the natural logarithm)",
    "sine": "use sin",
    "cosine": "use cos",
    "arcsin": "use asin",
    "arccos": "use acos",
    "arctan": "use atan",
    "arctan2": "use atan2",
    "fabs": "use abs",
    "pow": "use ** for powers",
    "power": "use ** for powers",
}

_OPERATOR_TEXT: Final[dict[type[ast.AST], str]] = {
    ast.FloorDiv: "//",
    ast.Mod: "%",
    ast.MatMult: "@",
    ast.BitAnd: "&",
    ast.BitOr: "|",
    ast.LShift: "<<",
    ast.RShift: ">>",
    ast.Invert: "~",
    ast.Not: "not",
}

_NODE_TEXT: Final[dict[type[ast.AST], str]] = {
    ast.Attribute: "attribute access",
    ast.Subscript: "subscripts",
    ast.Lambda: "lambda functions",
    ast.ListComp: "comprehensions",
    ast.SetComp: "comprehensions",
    ast.DictComp: "comprehensions",
    ast.GeneratorExp: "comprehensions",
    ast.Compare: "comparisons",
    ast.BoolOp: "'and'/'or'",
    ast.IfExp: "conditional expressions",
    ast.List: "lists",
    ast.Tuple: "tuples",
    ast.Set: "sets",
    ast.Dict: "dicts",
    ast.Starred: "starred arguments",
    ast.NamedExpr: "assignments (:=)",
    ast.JoinedStr: "strings",
    ast.FormattedValue: "strings",
    ast.Await: "await",
    ast.Yield: "yield",
    ast.YieldFrom: "yield",
    ast.Slice: "slices",
}


_TOO_LARGE_EXPONENT: Final = f"exponent larger than {MAX_EXPONENT} in magnitude in {{piece}}"


class ExpressionError(ToolkitError, ValueError):
    """A user expression was rejected.

    ``str(error)`` is ``"<key>: <detail>"``; :attr:`key` and :attr:`detail` are kept separately so that
    callers (the scenario loader) can put the key into their own message format.
    """

    def __init__(self, key: str, detail: str) -> None:
        super().__init__(f"{key}: {detail}")
        self.key = key
        self.detail = detail


def _quote(text: str, limit: int = 60) -> str:
    """Quote a piece of user text for a message, shortened to ``limit`` characters."""
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return repr(text)


def _rational_from_float(value: float) -> sp.Rational:
    """The exact rational of a float's shortest decimal representation (``0.2`` -> ``1/5``)."""
    fraction = Fraction(repr(value))
    return sp.Rational(fraction.numerator, fraction.denominator)


def _number_to_sympy(value: int | float) -> sp.Rational | None:
    """Convert a finite int or float to an exact SymPy number, or ``None`` if it is not finite."""
    if isinstance(value, int):
        try:
            float(value)
        except OverflowError:
            return None
        return sp.Integer(value)
    if not math.isfinite(value):
        return None
    return _rational_from_float(value)


class _Builder:
    """Walk an ``ast`` tree against the whitelist and build the SymPy expression."""

    def __init__(self, text: str, key: str) -> None:
        self.text = text
        self.key = key

    def fail(self, template: str, node: ast.AST | None, *, hint: bool = True) -> ExpressionError:
        """An error whose ``template`` has ``{piece}`` replaced by the quoted offending text."""
        whole = _quote(self.text)
        piece = self.piece(node) if node is not None else whole
        detail = template.format(piece=piece)
        if piece != whole or "{piece}" not in template:
            detail += f" in {whole}"
        if hint:
            detail += f"; {ALLOWED_SUMMARY}"
        return ExpressionError(self.key, detail)

    def piece(self, node: ast.AST) -> str:
        segment = ast.get_source_segment(self.text, node)
        return _quote(segment if segment is not None else ast.unparse(node))

    def build(self, node: ast.AST, depth: int) -> sp.Expr:
        if depth > MAX_DEPTH:
            raise self.fail(f"nesting deeper than {MAX_DEPTH} levels", None, hint=False)
        result = self._build(node, depth)
        self._check_result(result, node)
        return result

    def _build(self, node: ast.AST, depth: int) -> sp.Expr:
        if isinstance(node, ast.Constant):
            return self._constant(node)
        if isinstance(node, ast.Name):
            return self._name(node)
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return -self.build(node.operand, depth + 1)
            if isinstance(node.op, ast.UAdd):
                return self.build(node.operand, depth + 1)
            op = _OPERATOR_TEXT.get(type(node.op), type(node.op).__name__)
            raise self.fail(f"operator {op!r} is not allowed (in {{piece}})", node)
        if isinstance(node, ast.BinOp):
            return self._binop(node, depth)
        if isinstance(node, ast.Call):
            return self._call(node, depth)
        what = _NODE_TEXT.get(type(node), f"{type(node).__name__} syntax")
        raise self.fail(f"{what} not allowed: {{piece}}", node)

    def _constant(self, node: ast.Constant) -> sp.Expr:
        value = node.value
        if isinstance(value, bool):
            raise self.fail("True/False not allowed: {piece}", node)
        if isinstance(value, str | bytes):
            raise self.fail("strings not allowed: {piece}", node)
        if isinstance(value, complex):
            raise self.fail("complex numbers not allowed: {piece}", node)
        if isinstance(value, int | float):
            number = _number_to_sympy(value)
            if number is None:
                raise self.fail("number {piece} is not finite (numbers must be finite)", node, hint=False)
            return number
        raise self.fail("{piece} is not allowed", node)

    def _name(self, node: ast.Name) -> sp.Expr:
        if node.id in _NAMES:
            return _NAMES[node.id]
        if node.id in _FUNCTIONS:
            usage = _FUNCTIONS[node.id][2]
            raise self.fail(f"function {{piece}} must be called, as in {usage}", node)
        raise self.fail(f"unknown name {{piece}}{self._suggest(node.id, ALLOWED_NAMES)}", node)

    @staticmethod
    def _suggest(name: str, choices: tuple[str, ...]) -> str:
        if name in _NAME_HINTS:
            return f" ({_NAME_HINTS[name]})"
        close = difflib.get_close_matches(name, choices, n=1)
        if close:
            return f" (did you mean {close[0]!r}?)"
        if choices is ALLOWED_NAMES:
            return " (the only variable is t)"
        return ""

    def _binop(self, node: ast.BinOp, depth: int) -> sp.Expr:
        if isinstance(node.op, ast.BitXor):
            raise self.fail("'^' is not a power operator here, use ** for powers (in {piece})", node)
        if not isinstance(node.op, ast.Add | ast.Sub | ast.Mult | ast.Div | ast.Pow):
            op = _OPERATOR_TEXT.get(type(node.op), type(node.op).__name__)
            raise self.fail(f"operator {op!r} is not allowed (in {{piece}})", node)
        left = self.build(node.left, depth + 1)
        right = self.build(node.right, depth + 1)
        if isinstance(node.op, ast.Add):
            return left + right
        if isinstance(node.op, ast.Sub):
            return left - right
        if isinstance(node.op, ast.Mult):
            return left * right
        if isinstance(node.op, ast.Div):
            if right.is_zero:
                raise self.fail("division by zero in {piece}", node, hint=False)
            return left / right
        self._check_power(left, right, node)
        if left == sp.E:
            self._check_exp_argument(right, node)
        return left**right

    def _check_power(self, base: sp.Expr, exponent: sp.Expr, node: ast.AST) -> None:
        if not exponent.is_number:
            return
        if base.is_number:
            if base.is_zero:
                if _as_float(exponent) < 0:
                    raise self.fail("zero to a negative power in {piece}", node, hint=False)
                return
            magnitude = abs(_as_float(base))
            if magnitude != 1.0 and abs(_as_float(exponent) * math.log10(magnitude)) > 330:
                raise self.fail("{piece} is too large or too small a number", node, hint=False)
            return
        if abs(_as_float(exponent)) > MAX_EXPONENT:
            raise self.fail(_TOO_LARGE_EXPONENT, node, hint=False)

    def _check_exp_argument(self, argument: sp.Expr, node: ast.AST) -> None:
        # SymPy rewrites exp(n*log(x)) as x**n, which expands n-th powers of exact numbers.
        for term in sp.Add.make_args(argument):
            coefficient, rest = term.as_coeff_Mul()
            has_log = any(isinstance(factor, sp.log) for factor in sp.Mul.make_args(rest))
            if has_log and abs(_as_float(coefficient)) > MAX_EXPONENT:
                raise self.fail(_TOO_LARGE_EXPONENT, node, hint=False)

    def _call(self, node: ast.Call, depth: int) -> sp.Expr:
        if not isinstance(node.func, ast.Name):
            raise self.fail("only the listed functions may be called, not {piece}", node)
        name = node.func.id
        if name not in _FUNCTIONS:
            if name in _NAMES:
                raise self.fail(f"{name!r} is not a function (in {{piece}})", node)
            raise self.fail(f"unknown function {name!r}{self._suggest(name, ALLOWED_FUNCTIONS)}", node)
        if node.keywords:
            raise self.fail("keyword arguments not allowed (in {piece})", node)
        if any(isinstance(arg, ast.Starred) for arg in node.args):
            raise self.fail("starred arguments not allowed (in {piece})", node)
        constructor, arity, usage = _FUNCTIONS[name]
        if len(node.args) != arity:
            plural = "s" if arity != 1 else ""
            raise self.fail(
                f"{name} takes {arity} argument{plural}, as in {usage}, not {len(node.args)} (in {{piece}})",
                node,
                hint=False,
            )
        args = [self.build(arg, depth + 1) for arg in node.args]
        if name == "exp":
            self._check_exp_argument(args[0], node)
        if name == "atan2" and args[0].is_zero and args[1].is_zero:
            raise self.fail("atan2(0, 0) is undefined (in {piece})", node, hint=False)
        return constructor(*args)

    def _check_result(self, result: sp.Expr, node: ast.AST) -> None:
        if result.has(sp.zoo, sp.oo, sp.nan):
            raise self.fail("{piece} is not finite (division by zero, log(0) or the like)", node, hint=False)
        for atom in result.atoms(sp.Rational):
            if atom.p.bit_length() > MAX_BITS or atom.q.bit_length() > MAX_BITS:
                raise self.fail("numbers grow too large in {piece}", node, hint=False)
        if result.is_number:
            try:
                value = complex(result.evalf(30))
            except (OverflowError, TypeError, ValueError):
                value = complex(math.nan)
            if not (math.isfinite(value.real) and math.isfinite(value.imag)):
                raise self.fail("{piece} does not evaluate to a finite number", node, hint=False)
            if abs(value.imag) > 1e-12 * max(1.0, abs(value.real)):
                raise self.fail("{piece} is not a real number", node, hint=False)


def _as_float(number: sp.Expr) -> float:
    """Float value of a constant SymPy expression (real part; ``inf`` when too large)."""
    try:
        return float(sp.re(number.evalf(30)))
    except (OverflowError, TypeError):
        return math.inf


def parse_time_expression(text: str, *, key: str) -> sp.Expr:
    """Parse ``text`` into a SymPy expression in :data:`T` without evaluating any Python code.

    ``key`` names where the text came from (for example ``"followers[0].l"``) and starts every error
    message.  Raises :class:`ExpressionError` for anything outside the whitelist in the module
    docstring, for syntax errors, for input longer than :data:`MAX_LENGTH` characters and for constant
    parts that are not finite real numbers.
    """
    if not isinstance(text, str):
        raise ExpressionError(key, f"expected an expression string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(
            key, f"expression is {len(text)} characters long, at most {MAX_LENGTH} are allowed"
        )
    if not text.strip():
        raise ExpressionError(key, f"empty expression; {ALLOWED_SUMMARY}")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        where = f" at column {exc.offset}" if exc.offset else ""
        raise ExpressionError(
            key, f"cannot parse {_quote(text)}: {exc.msg}{where}; {ALLOWED_SUMMARY}"
        ) from None
    except (ValueError, RecursionError, MemoryError):
        raise ExpressionError(key, f"cannot parse {_quote(text)}; {ALLOWED_SUMMARY}") from None
    builder = _Builder(text.strip(), key)
    try:
        return builder.build(tree.body, 1)
    except RecursionError:
        raise ExpressionError(key, f"{_quote(text)} is nested too deeply") from None


def parse_number_or_expression(value: object, *, key: str) -> sp.Expr:
    """Accept a finite number (int or float, not bool) or an expression string, as TOML gives them.

    Numbers become exact SymPy numbers (floats through their shortest decimal form); strings go through
    :func:`parse_time_expression`.
    """
    if isinstance(value, bool):
        raise ExpressionError(key, f"expected a number or an expression string in t, got {value!r}")
    if isinstance(value, int | float):
        number = _number_to_sympy(value)
        if number is None:
            raise ExpressionError(key, f"number {value!r} is not finite (numbers must be finite)")
        return number
    if isinstance(value, str):
        return parse_time_expression(value, key=key)
    raise ExpressionError(key, f"expected a number or an expression string in t, got {type(value).__name__}")


def parse_constant(value: object, *, key: str) -> float:
    """Accept a finite number or a constant expression string (``"pi/2"``) and return its float value.

    The expression must not contain ``t``.
    """
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        shown = repr(value) if isinstance(value, bool) else type(value).__name__
        raise ExpressionError(key, f'expected a number or a constant expression ("pi/2"), got {shown}')
    expr = parse_number_or_expression(value, key=key)
    if expr.has(T):
        raise ExpressionError(key, f"must be a constant, but {_quote(str(value))} depends on t")
    result = float(expr.evalf(30))
    if not math.isfinite(result):
        raise ExpressionError(key, f"{_quote(str(value))} is not finite")
    return result


class _AbsForDerivative(sp.Function):
    """Stand-in for ``Abs`` while differentiating: d|u|/dt = sign(u) * du/dt (u real)."""

    def fdiff(self, argindex: int = 1) -> sp.Expr:
        return sp.sign(self.args[0])


def derivative(expr: sp.Expr) -> sp.Expr:
    """Symbolic time derivative ``d expr / dt``.

    ``abs(u)`` is differentiated as ``sign(u) * u'`` (its derivative for real ``u``), not with SymPy's
    general complex rule, which brings in ``re``, ``im`` and unevaluated derivatives.
    """
    stand_in = expr.replace(sp.Abs, _AbsForDerivative)
    result = sp.diff(stand_in, T)
    return result.replace(_AbsForDerivative, sp.Abs)


class TimeFunction:
    """A NumPy-evaluated function of ``t`` made from a SymPy expression.

    Called with a scalar it returns a ``float``; called with an array it returns a float array of the
    same shape (constants are broadcast).  Pickles by its expression.
    """

    __slots__ = ("_func", "expr")

    def __init__(self, expr: sp.Expr) -> None:
        self.expr: sp.Expr = sp.sympify(expr)
        self._func: Callable[[Any], Any] = sp.lambdify([T], self.expr, modules="numpy")

    @overload
    def __call__(self, t: float) -> float: ...

    @overload
    def __call__(self, t: NDArray[Any]) -> NDArray[np.float64]: ...

    def __call__(self, t: ArrayLike) -> float | NDArray[np.float64]:
        times = np.asarray(t, dtype=float)
        values = np.asarray(self._func(times), dtype=float)
        if values.shape != times.shape:
            values = np.broadcast_to(values, times.shape).copy()
        if times.ndim == 0:
            return float(values)
        return values

    def __reduce__(self) -> tuple[type[TimeFunction], tuple[sp.Expr]]:
        return (TimeFunction, (self.expr,))

    def __repr__(self) -> str:
        return f"TimeFunction({self.expr})"


def time_function(expr: sp.Expr, *, key: str = "expression") -> tuple[TimeFunction, TimeFunction]:
    """NumPy callables ``(f, fdot)`` of ``t`` for ``expr`` and its symbolic derivative.

    Raises :class:`ExpressionError` (starting with ``key``) if the expression has a symbol other than
    :data:`T`, if its derivative cannot be formed in closed form, or if either is not finite at t = 0.
    """
    expr = sp.sympify(expr)
    others = expr.free_symbols - {T}
    if others:
        names = ", ".join(sorted(str(symbol) for symbol in others))
        raise ExpressionError(key, f"expression {expr} has symbols other than t: {names}")
    rate = derivative(expr)
    if rate.has(sp.Derivative, sp.Subs):
        raise ExpressionError(key, f"the time derivative of {expr} has no closed form: {rate}")
    functions = (TimeFunction(expr), TimeFunction(rate))
    for label, function in zip(("value", "time derivative"), functions, strict=True):
        try:
            with np.errstate(all="ignore"):
                value = function(0.0)
        except (ArithmeticError, TypeError, ValueError) as exc:
            raise ExpressionError(key, f"cannot evaluate the {label} of {expr} at t = 0: {exc}") from None
        if not math.isfinite(value):
            what = f"{expr}" if label == "value" else f"its time derivative {rate}"
            raise ExpressionError(key, f"{what} is {value} at t = 0; it must be finite there")
    return functions
