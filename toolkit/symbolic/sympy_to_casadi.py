"""Mechanical translation of SymPy expression trees into CasADi expressions.

This is the bridge that lets the law whose Lyapunov proof was checked symbolically (Eq. 17, 22, built in
:mod:`toolkit.symbolic.laws`) run as generated C without being retyped: :func:`to_casadi` walks the SymPy tree node
by node and emits the corresponding CasADi operation.  Every node type has one explicit rule below; anything else
raises :class:`UnsupportedExpressionError` (a ``TypeError``) naming the node, so a new construct in the symbolic
core can never be silently mistranslated.

Numerical conventions (chosen to keep the rounding close to a straightforward double evaluation):

* ``Mul`` is evaluated as ``numerator / denominator``: factors with a negative integer exponent are collected in
  the denominator, so ``(a + b)/c`` is one division, not a multiplication by a rounded ``1/c``;
* integer powers become products (CasADi's ``constpow`` expands them by squaring), ``x**(1/2)`` becomes ``sqrt``,
  other exponents ``pow``;
* SymPy's exact numbers become the nearest double (``float(number)``).

Real-valued semantics only: where SymPy's principal value is complex (``sqrt`` of a negative number, ``log`` of a
negative number, a fractional power of a negative base, ``asin`` outside ``[-1, 1]``) the C/CasADi result is NaN.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import casadi as ca
import sympy as sp
from sympy.logic import boolalg

from toolkit.core.errors import ToolkitError, ToolkitTypeError, ToolkitValueError

__all__ = ["UnsupportedExpressionError", "to_casadi"]

CasadiExpr = ca.SX | ca.MX


class UnsupportedExpressionError(ToolkitError, TypeError):
    """A SymPy node that :func:`to_casadi` has no translation rule for."""


#: One-argument functions with a CasADi counterpart of identical real semantics.
_UNARY: dict[type[sp.Basic], Callable[[Any], Any]] = {
    sp.sin: ca.sin,
    sp.cos: ca.cos,
    sp.tan: ca.tan,
    sp.asin: ca.asin,
    sp.acos: ca.acos,
    sp.atan: ca.atan,
    sp.sinh: ca.sinh,
    sp.cosh: ca.cosh,
    sp.tanh: ca.tanh,
    sp.asinh: ca.asinh,
    sp.acosh: ca.acosh,
    sp.atanh: ca.atanh,
    sp.exp: ca.exp,
    sp.log: ca.log,  # SymPy writes log(x, b) as log(x)/log(b), so only the one-argument form occurs
    sp.Abs: ca.fabs,
    sp.sign: ca.sign,  # both give 0 at 0
    sp.floor: ca.floor,
    sp.ceiling: ca.ceil,
    sp.erf: ca.erf,
}

#: Relations, translated to CasADi comparisons (1.0 for true, 0.0 for false).
_RELATIONS: dict[type[sp.Basic], Callable[[Any, Any], Any]] = {
    sp.StrictLessThan: lambda a, b: a < b,
    sp.LessThan: lambda a, b: a <= b,
    sp.StrictGreaterThan: lambda a, b: a > b,
    sp.GreaterThan: lambda a, b: a >= b,
    sp.Equality: lambda a, b: a == b,
    sp.Unequality: lambda a, b: a != b,
}


def _is_mx(mapping: Mapping[sp.Symbol, Any]) -> bool:
    kinds = {type(v) for v in mapping.values() if isinstance(v, ca.SX | ca.MX)}
    if kinds == {ca.SX, ca.MX}:
        raise ToolkitTypeError("to_casadi: the mapping mixes casadi.SX and casadi.MX values; use one kind")
    return kinds == {ca.MX}


class _Translator:
    """Recursive translation with memoisation: equal SymPy subtrees become one shared CasADi node."""

    def __init__(self, mapping: Mapping[sp.Symbol, Any]) -> None:
        self.mapping = mapping
        self.cache: dict[sp.Basic, Any] = {}

    def __call__(self, expr: sp.Basic) -> Any:
        try:
            return self.cache[expr]
        except KeyError:
            pass
        out = self._translate(expr)
        self.cache[expr] = out
        return out

    def _translate(self, e: sp.Basic) -> Any:
        if isinstance(e, sp.Symbol):
            if e not in self.mapping:
                raise ToolkitValueError(
                    f"to_casadi: symbol {e.name!r} (assumptions {e.assumptions0}) has no entry in the mapping"
                )
            return self.mapping[e]
        if isinstance(e, sp.Number):
            if isinstance(e, sp.Integer | sp.Rational | sp.Float) or e in (sp.oo, -sp.oo):
                return float(e)
            raise UnsupportedExpressionError(f"to_casadi: unsupported number {e!r} ({type(e).__name__})")
        if isinstance(e, sp.NumberSymbol):  # pi, E, EulerGamma, GoldenRatio, Catalan
            return float(e)
        if e is sp.I or isinstance(e, sp.core.numbers.ImaginaryUnit):
            raise UnsupportedExpressionError("to_casadi: complex numbers (ImaginaryUnit) are not supported")
        if isinstance(e, sp.Add):
            terms = [self(a) for a in e.args]
            out = terms[0]
            for t in terms[1:]:
                out = out + t
            return out
        if isinstance(e, sp.Mul):
            return self._mul(e)
        if isinstance(e, sp.Pow):
            base, expo = e.args
            if isinstance(expo, sp.Integer) and expo < 0:
                return 1.0 / self._power(base, -expo)
            return self._power(base, expo)
        if isinstance(e, sp.atan2):
            y, x = e.args
            return ca.atan2(self(y), self(x))
        if isinstance(e, sp.Min | sp.Max):
            op = ca.fmin if isinstance(e, sp.Min) else ca.fmax
            vals = [self(a) for a in e.args]
            out = vals[0]
            for v in vals[1:]:
                out = op(out, v)
            return out
        if isinstance(e, sp.Mod):
            a, b = (self(x) for x in e.args)
            return a - b * ca.floor(a / b)  # SymPy's Mod takes the sign of the divisor (floor division)
        if isinstance(e, sp.Piecewise):
            return self._piecewise(e)
        if type(e) in _UNARY and len(e.args) == 1:
            return _UNARY[type(e)](self(e.args[0]))
        if isinstance(e, boolalg.Boolean):
            return self._boolean(e)
        if isinstance(e, sp.core.function.AppliedUndef):
            raise UnsupportedExpressionError(
                f"to_casadi: unsupported SymPy node: undefined function {type(e).__name__} in {e} (it has no numeric "
                "meaning; substitute it first)"
            )
        raise UnsupportedExpressionError(f"to_casadi: unsupported SymPy node {type(e).__name__} in {e}")

    def _mul(self, e: sp.Mul) -> Any:
        num: list[Any] = []
        den: list[Any] = []
        for f in e.args:
            if isinstance(f, sp.Pow) and isinstance(f.args[1], sp.Integer) and f.args[1] < 0:
                den.append(self._power(f.args[0], -f.args[1]))
            elif isinstance(f, sp.Rational) and not isinstance(f, sp.Integer):
                if f.p != 1:
                    num.append(float(f.p))
                den.append(float(f.q))
            else:
                num.append(self(f))
        out: Any = num[0] if num else 1.0
        for f in num[1:]:
            out = out * f
        if den:
            d = den[0]
            for f in den[1:]:
                d = d * f
            out = out / d
        return out

    def _power(self, base: sp.Expr, expo: sp.Expr) -> Any:
        b = self(base)
        if isinstance(expo, sp.Integer):
            n = int(expo)
            if n == 0:  # SymPy folds x**0 to 1; kept for hand-built trees
                return 1.0
            if n == 1:
                return b
            if n == 2:
                return b * b
            return ca.constpow(b, n) if isinstance(b, ca.SX | ca.MX) else float(b) ** n
        if isinstance(expo, sp.Rational):
            if expo == sp.S.Half:
                return ca.sqrt(b)
            if expo == -sp.S.Half:
                return 1.0 / ca.sqrt(b)
            return ca.power(b, float(expo))
        if base is sp.E:
            return ca.exp(self(expo))
        return ca.power(b, self(expo))

    def _piecewise(self, e: sp.Piecewise) -> Any:
        pieces = list(e.args)
        # Branches after an always-true condition are unreachable.
        for i, (_, cond) in enumerate(pieces):
            if cond is sp.true:
                pieces = pieces[: i + 1]
                break
        *init, (last_expr, last_cond) = pieces
        # SymPy's value where no condition holds is undefined (nan).
        out = self(last_expr) if last_cond is sp.true else ca.if_else(self(last_cond), self(last_expr), math.nan)
        for expr, cond in reversed(init):
            out = ca.if_else(self(cond), self(expr), out)
        return out

    def _boolean(self, e: boolalg.Boolean) -> Any:
        if e is sp.true:
            return 1.0
        if e is sp.false:
            return 0.0
        if type(e) in _RELATIONS:
            a, b = (self(x) for x in e.args)
            return _RELATIONS[type(e)](a, b)
        if isinstance(e, sp.And | sp.Or):
            op = ca.logic_and if isinstance(e, sp.And) else ca.logic_or
            vals = [self(a) for a in e.args]
            out = vals[0]
            for v in vals[1:]:
                out = op(out, v)
            return out
        if isinstance(e, sp.Not):
            return ca.logic_not(self(e.args[0]))
        raise UnsupportedExpressionError(f"to_casadi: unsupported SymPy boolean node {type(e).__name__} in {e}")


def to_casadi(expr: sp.Basic | sp.MatrixBase, mapping: Mapping[sp.Symbol, CasadiExpr]) -> CasadiExpr:
    """Translate the SymPy expression (or matrix) ``expr`` into a CasADi expression.

    Parameters
    ----------
    expr : sympy.Expr or sympy.MatrixBase
        The expression.  Supported nodes: ``Add``, ``Mul``, ``Pow`` (integer, rational including ``sqrt``, and
        general exponents), integers, rationals, floats, ``pi``, ``E`` and the other number symbols, ``oo``;
        ``sin cos tan asin acos atan atan2 sinh cosh tanh asinh acosh atanh exp log Abs sign floor ceiling erf Mod``,
        ``Min``/``Max``; ``Piecewise`` with relational/``And``/``Or``/``Not`` conditions (value NaN where no
        condition holds, as SymPy's is undefined there).  A matrix is translated elementwise.
    mapping : Mapping[sympy.Symbol, casadi.SX | casadi.MX]
        The CasADi value of every free symbol of ``expr`` (all SX or all MX; plain floats are accepted too).

    Returns
    -------
    casadi.SX or casadi.MX
        Of the kind of the mapping's values (SX when it has none); a matrix keeps its shape.

    Raises
    ------
    UnsupportedExpressionError
        (a ``TypeError``) naming the first node without a translation rule, e.g. an undefined function
        ``f(x)``, a ``Derivative``, ``Integral``, ``I``, ``zoo`` or ``nan``.
    ValueError
        If a free symbol of ``expr`` is missing from ``mapping``.
    """
    kind = ca.MX if _is_mx(mapping) else ca.SX
    translate = _Translator(mapping)
    if isinstance(expr, sp.MatrixBase):
        rows, cols = expr.shape
        if rows == 0 or cols == 0:
            return kind(rows, cols)
        return ca.vertcat(*(ca.horzcat(*(kind(translate(expr[i, j])) for j in range(cols))) for i in range(rows)))
    if not isinstance(expr, sp.Basic):
        expr = sp.sympify(expr)
    value = translate(expr)
    return value if isinstance(value, ca.SX | ca.MX) else kind(value)
