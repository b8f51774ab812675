"""SymPy expressions as data: a node table that crosses a process boundary and is read back through a whitelist.

A proof file is code; the judge that decides its claims must never run any of it (:mod:`toolkit.proof.judge`).
What the file states therefore crosses to the judge as plain JSON: every expression becomes a row of one shared
**node table**, children before parents, each row naming its kind and the rows of its arguments::

    x**2 + 1   ->   [["sym", "x", {"real": true}], ["int", "2"], ["op", "Pow", 0, 1], ["int", "1"],
                     ["op", "Add", 2, 3]]            (the expression is row 4)

:func:`decode` builds the rows back bottom up, without recursion, calling only the SymPy constructors named in
:data:`OPERATIONS` (and Symbol, Dummy, Integer, Rational, Float, the named constants, undefined functions and
dense matrices).  There is no ``eval`` and no unpickling: a row naming anything else is a :class:`WireError` that
names it.  Rows are rebuilt *evaluated* (SymPy's canonical form of the same arguments), except the matrix
expressions of :data:`UNEVALUATED`, which exist only to show what the user wrote (``A^T P + P A``).

Limits: at most :data:`MAX_NODES` rows, names of at most :data:`MAX_NAME` printable characters, integers of at most
:data:`MAX_DIGITS` digits (Python's own limit on converting text to int), assumptions among SymPy's own names.

Also :func:`encode`, for the side that states claims; an expression built from a class outside the whitelist
raises :class:`Unencodable` there, so that the claim can end as an error of the file that names the class.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import sympy as sp
from sympy.core.assumptions import _assume_defined
from sympy.core.function import AppliedUndef, UndefinedFunction
from sympy.core.symbol import Str
from sympy.functions.elementary.piecewise import ExprCondPair

from toolkit.core.errors import ToolkitValueError


def undefined_functions(expr: sp.Basic) -> list[AppliedUndef]:
    """The applications of undefined functions in ``expr`` (``f(l)`` for ``f = sympy.Function("f")``), sorted by
    name. They have no numeric meaning, and a numeric printer (``lambdify``) writes their names as calls: an
    expression from a user's file that holds one is refused before it is printed."""
    return sorted((f for f in expr.atoms(AppliedUndef)), key=lambda f: str(f.func))

#: Version of the format: a reader refuses a table of another version.
FORMAT = 1
MAX_NODES = 5_000_000
MAX_NAME = 200
MAX_DIGITS = 4300

#: The constructors the reader may call, by name: SymPy's own classes and functions, nothing else.
OPERATIONS: dict[str, type] = {cls.__name__: cls for cls in (
    sp.Add, sp.Mul, sp.Pow,
    sp.sin, sp.cos, sp.tan, sp.cot, sp.sec, sp.csc, sp.asin, sp.acos, sp.atan, sp.acot, sp.asec, sp.acsc, sp.atan2,
    sp.sinh, sp.cosh, sp.tanh, sp.coth, sp.sech, sp.csch, sp.asinh, sp.acosh, sp.atanh, sp.acoth,
    sp.exp, sp.log, sp.Abs, sp.sign, sp.Max, sp.Min, sp.Heaviside, sp.DiracDelta, sp.floor, sp.ceiling,
    sp.Piecewise, ExprCondPair,
    sp.Eq, sp.Ne, sp.StrictGreaterThan, sp.GreaterThan, sp.StrictLessThan, sp.LessThan, sp.And, sp.Or, sp.Not,
    sp.Tuple, sp.Derivative, sp.Subs,
    sp.MatAdd, sp.MatMul, sp.MatPow, sp.Transpose, sp.Inverse, sp.MatrixSymbol,
)}
#: Matrix expressions rebuilt as written (display forms), not evaluated.
UNEVALUATED = frozenset({"MatAdd", "MatMul", "MatPow", "Transpose", "Inverse"})

_CONSTANTS: dict[str, sp.Basic] = {
    "pi": sp.pi, "E": sp.E, "oo": sp.oo, "-oo": -sp.oo, "zoo": sp.zoo, "nan": sp.nan, "I": sp.I,
    "true": sp.true, "false": sp.false, "EulerGamma": sp.EulerGamma, "Catalan": sp.Catalan,
    "GoldenRatio": sp.GoldenRatio,
}
_CONSTANT_NAME = {id(v): k for k, v in _CONSTANTS.items()}
_ASSUMPTIONS = frozenset(_assume_defined)


class WireError(ToolkitValueError):
    """A node table that the reader refuses: names the row and what is wrong with it."""


class Unencodable(ToolkitValueError):
    """An expression built from something outside the whitelist (names the class)."""


def allowed() -> str:
    """The whitelist in words, for messages."""
    return ", ".join(sorted(OPERATIONS))


# ------------------------------------------------------------------------------------------------------- encoding


class Encoder:
    """Builds one node table for many expressions; equal subexpressions share a row.

    >>> enc = Encoder()
    >>> x = sp.Symbol("x", real=True)
    >>> root = enc.ref(x**2 + 1)
    >>> decode_one(enc.table(), root) == x**2 + 1
    True
    """

    def __init__(self) -> None:
        self.nodes: list[list] = []
        self._memo: dict[tuple, int] = {}

    def table(self) -> dict[str, object]:
        return {"format": FORMAT, "nodes": self.nodes}

    def ref(self, expr: object) -> int:
        """The row of ``expr`` (a SymPy object, int, bool or float), adding it and its arguments."""
        root = _basic(expr)
        # iterative post-order: deep expressions never meet Python's recursion limit
        stack: list[tuple[sp.Basic, bool]] = [(root, False)]
        while stack:
            e, expanded = stack.pop()
            key = _key(e)
            if key in self._memo:
                continue
            children = _children(e)
            if not expanded and children:
                stack.append((e, True))
                stack.extend((c, False) for c in reversed(children) if _key(c) not in self._memo)
                continue
            # the row first: an expression that cannot be encoded (Unencodable) must leave no memo entry behind,
            # or a later expression sharing it would be given the row that happens to come next
            row = self._row(e, [self._memo[_key(c)] for c in children])
            self._memo[key] = len(self.nodes)
            self.nodes.append(row)
        return self._memo[_key(root)]

    def _row(self, e: sp.Basic, refs: list[int]) -> list:
        if isinstance(e, sp.MatrixBase):
            return ["matrix", e.rows, e.cols, *refs]
        if isinstance(e, AppliedUndef):
            return ["app", _undef(e.func), *refs]
        if id(e) in _CONSTANT_NAME:
            return ["const", _CONSTANT_NAME[id(e)]]
        if isinstance(e, sp.Integer):
            return ["int", str(int(e))]
        if isinstance(e, sp.Rational):
            return ["rat", str(e.p), str(e.q)]
        if isinstance(e, sp.Float):
            q = sp.Rational(e)  # the exact binary value
            return ["float", str(q.p), str(q.q), int(e._prec)]
        if isinstance(e, sp.Dummy):
            return ["dummy", e.name, int(e.dummy_index), _assumptions(e._assumptions_orig)]
        if isinstance(e, sp.Symbol):
            return ["sym", e.name, _assumptions(e._assumptions_orig)]
        if isinstance(e, sp.MatrixSymbol):
            return ["op", "MatrixSymbol", *refs]
        if isinstance(e, Str):
            return ["str", e.name]
        name = type(e).__name__
        if OPERATIONS.get(name) is not type(e):
            raise Unencodable(f"'{name}' ({type(e).__module__}) is not among the functions the toolkit reads as "
                              f"data; it reads {allowed()}")
        return ["op", name, *refs]


def _basic(expr: object) -> sp.Basic:
    if isinstance(expr, bool):
        return sp.true if expr else sp.false
    if isinstance(expr, (int, float)):
        return sp.sympify(expr)
    if isinstance(expr, sp.MatrixBase):
        return sp.ImmutableMatrix(expr)
    if isinstance(expr, sp.Basic):
        return expr
    raise Unencodable(f"{type(expr).__name__} is not a SymPy expression")


def _key(e: sp.Basic) -> tuple:
    # type first: Float(1) and Integer(1), or a matrix and a tuple, never share a row
    return (type(e), e, getattr(e, "_prec", None))


def _children(e: sp.Basic) -> list[sp.Basic]:
    if isinstance(e, sp.MatrixBase):
        return [_basic(x) for x in sp.ImmutableMatrix(e)]
    if isinstance(e, (sp.Symbol, sp.Number, Str)) or id(e) in _CONSTANT_NAME:
        return []
    if isinstance(e, (sp.logic.boolalg.BooleanAtom,)):
        return []
    return list(e.args)


def _assumptions(items: dict) -> dict[str, bool]:
    return {str(k): bool(v) for k, v in sorted(items.items()) if v is not None}


def _undef(func: UndefinedFunction) -> list:
    return [func.__name__, _assumptions(getattr(func, "_kwargs", {}))]


# ------------------------------------------------------------------------------------------------------- decoding


def _text(value: object, what: str, row: int) -> str:
    if not isinstance(value, str) or not value or len(value) > MAX_NAME or not value.isprintable():
        raise WireError(f"row {row}: {what} must be a printable name of 1 to {MAX_NAME} characters")
    return value


def _int(value: object, row: int) -> int:
    if not isinstance(value, str) or len(value.lstrip("-")) > MAX_DIGITS:
        raise WireError(f"row {row}: an integer must be given as text of at most {MAX_DIGITS} digits")
    try:
        return int(value)
    except ValueError:
        raise WireError(f"row {row}: {value[:40]!r} is not an integer") from None


def _small(value: object, row: int, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 10**9:
        raise WireError(f"row {row}: {what} must be an integer in [0, 1e9]")
    return value


def _read_assumptions(value: object, row: int) -> dict[str, bool]:
    if not isinstance(value, dict) or len(value) > len(_ASSUMPTIONS):
        raise WireError(f"row {row}: assumptions must be an object of SymPy assumption names")
    out = {}
    for k, v in value.items():
        if k not in _ASSUMPTIONS or not isinstance(v, bool):
            raise WireError(f"row {row}: '{str(k)[:40]}' is not a SymPy assumption (or its value is not true/false)")
        out[k] = v
    return out


def _refs(row: Sequence, start: int, index: int, built: list) -> list:
    out = []
    for r in row[start:]:
        if isinstance(r, bool) or not isinstance(r, int) or not 0 <= r < index:
            raise WireError(f"row {index}: argument {r!r} is not an earlier row")
        out.append(built[r])
    return out


def decode(table: object) -> list[sp.Basic]:
    """Every row of a node table built back, in order (row i of the result is the expression of row i).

    Raises
    ------
    WireError
        A table of another format, too many rows, a row of an unknown kind or naming a class outside
        :data:`OPERATIONS`, an argument that is not an earlier row, or a constructor that refuses its arguments.
    """
    if not isinstance(table, dict) or table.get("format") != FORMAT or not isinstance(table.get("nodes"), list):
        raise WireError(f"not a node table of format {FORMAT}")
    nodes = table["nodes"]
    if len(nodes) > MAX_NODES:
        raise WireError(f"{len(nodes)} rows: at most {MAX_NODES} are read")
    built: list = []
    for i, row in enumerate(nodes):
        if not isinstance(row, list) or not row or not isinstance(row[0], str):
            raise WireError(f"row {i}: not a list starting with its kind")
        try:
            built.append(_build(row, i, built))
        except WireError:
            raise
        except Exception as exc:  # a SymPy constructor refusing its arguments: the table is bad, not the reader
            raise WireError(f"row {i} ({row[0]} {row[1] if len(row) > 1 else ''}): {type(exc).__name__}: "
                            f"{str(exc)[:200]}") from None
    return built


def _build(row: list, i: int, built: list) -> object:
    kind = row[0]
    if kind == "int" and len(row) == 2:
        return sp.Integer(_int(row[1], i))
    if kind == "rat" and len(row) == 3:
        q = _int(row[2], i)
        if q <= 0:
            raise WireError(f"row {i}: a denominator must be positive")
        return sp.Rational(_int(row[1], i), q)
    if kind == "float" and len(row) == 4:
        q = _int(row[2], i)
        if q <= 0:
            raise WireError(f"row {i}: a denominator must be positive")
        return sp.Float(sp.Rational(_int(row[1], i), q), precision=_small(row[3], i, "a precision") or 53)
    if kind == "const" and len(row) == 2:
        if row[1] not in _CONSTANTS:
            raise WireError(f"row {i}: unknown constant {str(row[1])[:40]!r}")
        return _CONSTANTS[row[1]]
    if kind == "sym" and len(row) == 3:
        return sp.Symbol(_text(row[1], "a symbol's name", i), **_read_assumptions(row[2], i))
    if kind == "dummy" and len(row) == 4:
        return sp.Dummy(_text(row[1], "a symbol's name", i), dummy_index=_small(row[2], i, "a dummy index"),
                        **_read_assumptions(row[3], i))
    if kind == "str" and len(row) == 2:
        return Str(_text(row[1], "a string", i))
    if kind == "app" and len(row) >= 2:
        spec = row[1]
        if not isinstance(spec, list) or len(spec) != 2:
            raise WireError(f"row {i}: an applied function needs [name, assumptions]")
        func = sp.Function(_text(spec[0], "a function's name", i), **_read_assumptions(spec[1], i))
        return func(*_refs(row, 2, i, built))
    if kind == "matrix" and len(row) >= 3:
        r, c = _small(row[1], i, "a row count"), _small(row[2], i, "a column count")
        entries = _refs(row, 3, i, built)
        if len(entries) != r * c:
            raise WireError(f"row {i}: a {r}x{c} matrix needs {r * c} entries, not {len(entries)}")
        return sp.ImmutableMatrix(r, c, entries)
    if kind == "op" and len(row) >= 2:
        name = row[1]
        cls = OPERATIONS.get(name) if isinstance(name, str) else None
        if cls is None:
            raise WireError(f"row {i}: '{str(name)[:40]}' is not among the functions the toolkit reads; it reads "
                            f"{allowed()}")
        args = _refs(row, 2, i, built)
        if name in UNEVALUATED:
            return cls(*args, evaluate=False) if name != "Transpose" else cls(*args)
        return cls(*args)
    raise WireError(f"row {i}: unknown row kind {str(kind)[:40]!r} with {len(row) - 1} fields")


def decode_one(table: object, ref: int) -> sp.Basic:
    """The expression of row ``ref`` of ``table``."""
    built = decode(table)
    return at(built, ref)


def at(built: Sequence, ref: object) -> object:
    """Row ``ref`` of a decoded table (None stays None)."""
    if ref is None:
        return None
    if isinstance(ref, bool) or not isinstance(ref, int) or not 0 <= ref < len(built):
        raise WireError(f"reference {ref!r} is not a row of the table")
    return built[ref]


def refs(enc: Encoder, values: Iterable[object]) -> list[int]:
    """The rows of several expressions."""
    return [enc.ref(v) for v in values]
