"""Errata of printed equations: the residual printed - derived, its form in the paper's notation, an example point.

A printed claim that the kernel refutes ends as an :class:`~toolkit.proof.claims.Erratum` (a finding, not a
failure).  :class:`Errata`, a part of :class:`~toolkit.proof.document.Proof`, builds it: the residual
(:func:`residual`, the shortest of a few equal forms), its display in the paper's notation (:func:`paper_form`),
and an example point in physically meaningful ranges where the two sides differ (readable values, confirmed by the
kernel as a counterexample, evaluated exactly).  All of it is display: no verdict depends on it.
"""

from __future__ import annotations

import random
from collections.abc import Mapping, Sequence

import sympy as sp

from toolkit.core.errors import ToolkitValueError
from toolkit.proof import certificates as cert
from toolkit.proof import kernel
from toolkit.proof.claims import ClaimResult, Erratum
from toolkit.proof.document.claim import Claim
from toolkit.proof.document.registry import ProofBase
from toolkit.symbolic.trig import trig_normal_form
from toolkit.symbolic.variables import t


class Errata(ProofBase):
    """The errata of a :class:`~toolkit.proof.document.Proof`'s printed claims."""

    def _erratum(self, claim: Claim, res: ClaimResult) -> Erratum:
        """The erratum record of a printed claim the kernel refuted, with its display-only paper-notation forms,
        the residual printed - derived and an example point in physically meaningful ranges."""
        derived = claim.correction if claim.correction is not None else claim.rhs
        try:
            diff = residual(claim.lhs, claim.rhs)
            res_str, res_tex = str(diff), sp.latex(self.paper_form(diff, claim))
        except Exception as exc:  # a display aid must not lose the erratum
            res_str, res_tex = f"(not computed: {type(exc).__name__}: {exc})", ""
        try:
            example = self._example(claim)
        except Exception:  # no example is better than a wrong one
            example = None
        return Erratum(claim.equation or "", str(claim.lhs), str(derived), sp.latex(claim.lhs), sp.latex(derived),
                       claim.note, claim.file, res.counterexample, as_printed_latex=claim.as_printed,
                       derived_paper_latex=sp.latex(self.paper_form(derived, claim)), residual=res_str,
                       residual_latex=res_tex, example=example, transcription=claim.transcription,
                       inherits=claim.inherits, reading=claim.reading)

    # ------------------------------------------------------------------ example points of errata
    def _candidates(self, var: kernel.Variable, angle: bool, claim: Claim) -> list[sp.Expr]:
        """Readable exact values for one variable, most typical first, within its declared bounds."""
        lo, hi = var.lower, var.upper
        given = None
        for table in (dict(claim.ranges), self.example_bounds):
            for key in (var.origin, var.symbol):
                if given is None and key is not None:
                    given = table.get(key)
        if given is not None:
            values = _nice_in(*given)
        elif angle:
            values = [k * sp.pi / 12 for k in _ANGLE_TWELFTHS]
        elif lo is not None and hi is not None:
            values = _nice_in(lo, hi)
        elif var.sign in ("positive", "nonnegative"):
            values = [sp.Integer(x) for x in (100, 50, 200, 20, 300, 150, 30, 400, 80, 10, 500, 250)]
        else:
            values = [sp.Rational(x) for x in ("1", "-1", "2", "1/2", "-2", "3/2", "-1/2", "3/4", "-3/2", "1/4")]
        if var.sign == "positive":
            values = [x for x in values if x.is_positive]
        elif var.sign == "nonnegative":
            values = [x for x in values if x.is_nonnegative]
        values = [x for x in values if (lo is None or (x - lo).is_positive) and (hi is None or (hi - x).is_positive)]
        if not values and lo is not None and hi is not None:
            values = [(lo + hi) / 2]
        return values

    def _example(self, claim: Claim, tries: int = 400) -> dict[str, object] | None:
        """A point in physically meaningful ranges where the printed and derived sides differ, confirmed by the
        kernel (a counterexample certificate of the claim's goal) and evaluated exactly with SymPy."""
        goal = self.goal(claim)
        env = goal.env()
        lhs, rhs = kernel.atomize(claim.lhs), kernel.atomize(claim.rhs)
        diff = goal.expr
        entries = list(diff) if isinstance(diff, sp.MatrixBase) else [diff]
        syms = sorted(lhs.free_symbols | rhs.free_symbols | diff.free_symbols
                      | {s for c in goal.constraints for s in c.expr.free_symbols}, key=str)
        angles = _angle_symbols(lhs) | _angle_symbols(rhs)
        options = {s: self._candidates(env[s], s in angles, claim) if s in env else [sp.Integer(1)] for s in syms}
        if any(not v for v in options.values()):
            return None
        rng = random.Random(20240601)
        for n in range(tries):
            if n == 0:
                point = {s: v[0] for s, v in options.items()}
            else:
                width = 3 if n < tries // 2 else None  # the most typical values first
                point = {s: rng.choice(v[:width] if width else v) for s, v in options.items()}
            for k, entry in enumerate(entries):
                if entry == 0 or not _differs_numerically(entry, point):
                    continue
                certificate = cert.Counterexample(tuple(sorted(point.items(), key=lambda kv: str(kv[0]))), k)
                try:
                    kernel.check(goal, certificate)
                except kernel.Rejected:
                    continue
                exact_diff = sp.simplify(entry.xreplace(point))
                if exact_diff == 0:  # pragma: no cover - the kernel excluded 0 rigorously
                    continue
                return {"point": {str(s): str(v) for s, v in point.items()},
                        "printed": _value(lhs, point), "derived": _value(rhs, point),
                        "difference": _value(diff, point), "entry": k + 1 if len(entries) > 1 else None}
        return None


#: Angles tried for an example point, in twelfths of pi, in (-pi, pi]: 30, 45, 60 degrees first.
_ANGLE_TWELFTHS = (2, 3, 4, -2, -3, 6, -4, 8, 1, -6, 9, 5, -8, 10, -1, 7, -9, 12, -5, 11, -10, -7, -11)


def _round(x: sp.Expr, digits: int) -> sp.Rational:
    """``x`` rounded to ``digits`` significant decimal digits, as an exact rational."""
    return sp.Rational(f"{float(x):.{digits}g}")


def _nice_in(lo: sp.Expr, hi: sp.Expr) -> list[sp.Expr]:
    """Readable values strictly inside (lo, hi) (ranges given by the user are used open at the ends): points at
    fixed fractions of the range, rounded to one or two significant digits when that stays inside."""
    out: list[sp.Expr] = []
    for frac in ("3/4", "1/4", "3/5", "2/5", "9/10", "1/10", "4/5", "1/5", "2/3", "1/3", "1/2"):
        x = lo + (hi - lo) * sp.Rational(frac)
        for candidate in (_round(x, 1), _round(x, 2), x):
            if (candidate - lo).is_positive and (hi - candidate).is_positive:
                if candidate not in out:
                    out.append(candidate)
                break
    return out


def _angle_symbols(expr: sp.Basic) -> set[sp.Symbol]:
    """The symbols that occur in the argument of a trigonometric function: angles."""
    out: set[sp.Symbol] = set()
    for f in sp.sympify(expr).atoms(sp.sin, sp.cos, sp.tan, sp.cot, sp.sec, sp.csc):
        out |= f.args[0].free_symbols
    return out


def _differs_numerically(entry: sp.Expr, point: Mapping) -> bool:
    """A cheap filter before the kernel: the entry is far from 0 at the point, in 30-digit floating point."""
    try:
        value = complex(sp.N(entry.xreplace(point), 30))
    except (TypeError, ValueError, ZeroDivisionError):
        return False
    return abs(value.imag) < 1e-20 and abs(value.real) > 1e-12


def _value(expr: sp.Basic, point: Mapping) -> str | list[str]:
    """The exact value of ``expr`` (a matrix: its entries) at ``point``, simplified, as SymPy strings."""
    if isinstance(expr, sp.MatrixBase):
        return [str(sp.simplify(e.xreplace(point))) for e in expr]
    return str(sp.simplify(expr.xreplace(point)))


def _shortest(expr: sp.Expr) -> sp.Expr:
    """The shortest of ``expr`` simplified, factored, trig-simplified, in the trigonometric normal form and expanded
    (by operation count, then length): all are equal to ``expr``, only their form differs."""
    forms = [expr]
    # simplify and trigsimp cost seconds on the large entries of the error dynamics: they are tried on small
    # residuals only (display only: any of these forms is equal to ``expr``)
    small = sp.count_ops(expr) <= 40
    transforms = [sp.expand, lambda e: sp.factor(sp.expand(e)), trig_normal_form]
    if small:
        transforms += [sp.simplify, lambda e: sp.trigsimp(sp.expand(e)), lambda e: sp.factor(sp.simplify(e))]
    for transform in transforms:
        try:
            forms.append(transform(expr))
        except (sp.PolynomialError, TypeError, ValueError, NotImplementedError, RecursionError):
            continue
    return min(forms, key=lambda e: (sp.count_ops(e), len(str(e))))


def residual(printed: sp.Basic, derived: sp.Basic) -> sp.Basic:
    """``printed - derived`` simplified to its shortest form (elementwise for matrices; zero entries stay 0, so a
    reader sees which row is wrong)."""
    if isinstance(printed, sp.MatrixBase) or isinstance(derived, sp.MatrixBase):
        a, b = sp.ImmutableMatrix(printed), sp.ImmutableMatrix(derived)
        if a.shape != b.shape:
            raise ToolkitValueError(f"shapes differ: {a.shape} vs {b.shape}")
        return sp.ImmutableMatrix(a.shape[0], a.shape[1], [_shortest(x - y) for x, y in zip(a, b, strict=True)])
    return _shortest(sp.sympify(printed) - sp.sympify(derived))


def paper_form(expr: sp.Basic, notation: Sequence[tuple[sp.Expr, sp.Expr]] = ()) -> sp.Basic:
    """``expr`` for display in the paper's notation: each rate ``d f(t)/dt`` as a dotted symbol, then the
    ``notation`` substitutions (larger expressions first, so that ``lambda + theta_f -> theta_l`` applies before
    ``theta_f -> theta_fi``), then every remaining function of time ``f(t)`` as its bare name.  For display only:
    the result is never checked."""
    if isinstance(expr, sp.MatrixBase):
        return sp.ImmutableMatrix(expr).applyfunc(lambda e: paper_form(e, notation))
    expr = sp.sympify(expr)
    table = dict(notation)

    def name(f: sp.Expr) -> str:
        shown = table.get(f)
        if shown is not None:
            return sp.latex(shown)
        return sp.latex(sp.Symbol(str(f.func))) if isinstance(f, sp.core.function.AppliedUndef) else sp.latex(f)

    rates = {}
    for d in expr.atoms(sp.Derivative):
        if d in table or set(d.variables) != {t} or not isinstance(d.expr, sp.core.function.AppliedUndef):
            continue
        n = d.derivative_count
        accent = {1: r"\dot", 2: r"\ddot", 3: r"\dddot"}.get(n)
        rates[d] = sp.Symbol(rf"{accent}{{{name(d.expr)}}}" if accent else rf"{name(d.expr)}^{{({n})}}", real=True)
    expr = expr.xreplace(rates)
    for key, value in sorted(table.items(), key=lambda kv: -sp.count_ops(kv[0])):
        expr = expr.xreplace({key: value}) if key.is_Atom or isinstance(key, sp.core.function.AppliedUndef) \
            else expr.subs(key, value)
    bare = {f: sp.Symbol(str(f.func), real=True) for f in expr.atoms(sp.core.function.AppliedUndef)}
    return expr.xreplace(bare)
