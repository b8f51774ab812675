"""A scikit-fuzzy control system as a :class:`~toolkit.fuzzy.system.MamdaniSystem` that computes what scikit-fuzzy
computes.

scikit-fuzzy evaluates every term through its array sampled on the variable's universe array: an input's membership
is ``interp_membership(universe, term.mf, x)``, the linear interpolant of the samples, and the output's aggregate is
built on the universe array plus the cut crossings of those interpolants.  Each term therefore becomes a
:class:`~toolkit.fuzzy.membership.PiecewiseLinear` through ``(universe, term.mf)``, whatever function produced the
array and whether the array holds its vertices or not.  (Re-typing a ``trimf`` with a vertex between two samples as
an exact :class:`~toolkit.fuzzy.membership.Tri` would differ from scikit-fuzzy by up to about 1e-2.)

Rules: the antecedent tree of ``&``, ``|`` and ``~`` is put in disjunctive normal form (De Morgan for ``~`` of an
aggregate: ``1 - min(a, b) = max(1 - a, 1 - b)``), one toolkit rule per conjunction, which max aggregation makes
equal to the tree; a consequent weight (``term % w``) multiplies the firing strength, as scikit-fuzzy does.  The
engine's AND is ``min`` or the product (``and_func=np.multiply`` on every rule; then only conjunctions, since an OR
does not distribute over a product), its OR and accumulation ``max``; its defuzzifier the consequent's
``defuzzify_method`` (centroid, bisector, mom, som or lom; the last four by scikit-fuzzy's own arithmetic on its
upsampled universe, :mod:`toolkit.fuzzy.upsampled`): a rule or variable that sets other functions is refused with
its name.

Where no rule fires scikit-fuzzy raises (centroid, bisector) or returns the mean, smallest or largest point of the
upsampled universe (mom, som, lom); the converted system returns ``fallback`` (by default the middle of the output
universe), on every path (numpy, CasADi, C).  The AND, OR and NOT of the rules are scikit-fuzzy's to the bit (a product
AND keeps the tree's grouping, ``a * (b * c)``), but for a double negation ``~~a``, which the conversion takes as ``a``
and scikit-fuzzy as ``1 - (1 - a)``, and a product of two aggregates, ``(a & b) & (c & d)``, which is no
left-to-right product: there the cut can differ by an ulp, which only a tie of mom, som or lom can tell.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy.membership import PiecewiseLinear
from toolkit.fuzzy.system import DEFUZZIFIERS, MamdaniSystem, Rule, Term, Variable

__all__ = ["from_skfuzzy"]

Literal = tuple[str, str, bool]  # (variable label, term label, negated)


def _variable(var: Any) -> Variable:
    universe = np.asarray(var.universe, dtype=float)
    if universe.ndim != 1 or universe.size < 2 or np.any(np.diff(universe) <= 0):
        raise ToolkitValueError(f"scikit-fuzzy variable '{var.label}': its universe must be a strictly increasing "
                                "array of at least 2 points")
    terms = []
    for label, term in var.terms.items():
        mf = np.asarray(term.mf, dtype=float)
        if mf.shape != universe.shape:
            raise ToolkitValueError(f"scikit-fuzzy term '{label}' of '{var.label}': its membership array has shape "
                                    f"{mf.shape}, the universe {universe.shape}")
        try:
            terms.append(Term(str(label), PiecewiseLinear(tuple(universe.tolist()), tuple(mf.tolist()))))
        except ToolkitValueError as exc:
            raise ToolkitValueError(f"scikit-fuzzy term '{label}' of '{var.label}': {exc}") from None
    return Variable(str(var.label), float(universe[0]), float(universe[-1]), tuple(terms))


def _dnf(node: Any, negate: bool = False) -> list[list[Literal]]:
    """The antecedent tree as a list of conjunctions of literals (``negate``: of its complement)."""
    from skfuzzy.control.term import Term as SkTerm
    from skfuzzy.control.term import TermAggregate

    if isinstance(node, SkTerm):
        return [[(str(node.parent.label), str(node.label), negate)]]
    if not isinstance(node, TermAggregate):
        raise ToolkitValueError(f"scikit-fuzzy antecedent {node!r}: expected a term or a combination with &, |, ~")
    if node.kind == "not":
        return _dnf(node.term1, not negate)
    a, b = _dnf(node.term1, negate), _dnf(node.term2, negate)
    conjunction = (node.kind == "and") != negate  # De Morgan: the complement of an AND is an OR, and back
    return [x + y for x in a for y in b] if conjunction else a + b


def _product_order(node: Any) -> list[Literal]:
    """The literals of a conjunction tree (``and_func=np.multiply``) in an order whose left-to-right product is the
    tree's, operation for operation: ``a & (b & c)`` is ``a * (b * c)``, so ``[b, c, a]`` (a product of two is
    commutative in floating point, not a product of three).  A node with an aggregate on each side (``(a & b) &
    (c & d)``) is no left-to-right product: its sides are concatenated (equal to rounding)."""
    from skfuzzy.control.term import TermAggregate

    if not isinstance(node, TermAggregate) or node.kind == "not":
        return _dnf(node)[0]
    left, right = _product_order(node.term1), _product_order(node.term2)
    return right + left if len(left) == 1 < len(right) else left + right


def from_skfuzzy(control_system: Any, output: str | None = None, *, name: str = "imported",
                 fallback: float | None = None) -> MamdaniSystem:
    """``control_system`` (a ``skfuzzy.control.ControlSystem``) as a MISO system for its consequent ``output``
    (needed when it has several); ``fallback`` where no rule fires (default: the middle of the output universe).

    Raises ToolkitValueError naming what the engine cannot express (an AND other than ``fmin`` or ``multiply``, an OR
    or an accumulation other than ``fmax``, an unknown defuzzifier, a universe that is not increasing).
    """
    rules = list(control_system.rules)
    if not rules:
        raise ToolkitValueError("the scikit-fuzzy control system has no rules")
    consequents = {str(c.label): c for r in rules for c in (w.term.parent for w in r.consequent)}
    if output is None:
        if len(consequents) != 1:
            raise ToolkitValueError(f"the control system has the outputs {', '.join(sorted(consequents))}: choose "
                                    "one with output=")
        output = next(iter(consequents))
    if output not in consequents:
        raise ToolkitValueError(f"no consequent '{output}' (outputs: {', '.join(sorted(consequents))})")
    out_var = consequents[output]
    method = str(getattr(out_var, "defuzzify_method", "centroid")).lower()
    if method not in DEFUZZIFIERS:
        raise ToolkitValueError(f"consequent '{output}': defuzzify_method '{method}' is not supported (one of "
                                f"{', '.join(DEFUZZIFIERS)})")
    from skfuzzy.control.antecedent_consequent import accumulation_max

    if getattr(out_var, "accumulation_method", np.fmax) not in (np.fmax, accumulation_max):
        raise ToolkitValueError(f"consequent '{output}': accumulation_method "
                                f"{getattr(out_var.accumulation_method, '__name__', out_var.accumulation_method)} "
                                "is not supported (the maximum only)")
    inputs: dict[str, Any] = {}
    converted = []
    ands = {getattr(r.and_func, "__name__", repr(r.and_func)) for r in rules}
    if not ands <= {"fmin", "multiply"} or len(ands) > 1:
        raise ToolkitValueError(f"the rules' and_func are {', '.join(sorted(ands))}: one of fmin or multiply, the "
                                "same for every rule, is supported")
    and_method = "prod" if ands == {"multiply"} else "min"
    for i, rule in enumerate(rules):
        if rule.or_func is not np.fmax:
            raise ToolkitValueError(f"rule {i} ({rule.label}): or_func {getattr(rule.or_func, '__name__', '?')} is "
                                    "not supported (fmax only)")
        if and_method == "prod" and _has_or_or_not(rule.antecedent):
            raise ToolkitValueError(f"rule {i} ({rule.label}): with and_func multiply only conjunctions of terms are "
                                    "supported (no | or ~ of an aggregate: they do not distribute over a product)")
        weights = [w.weight for w in rule.consequent if str(w.term.parent.label) == output]
        terms = [str(w.term.label) for w in rule.consequent if str(w.term.parent.label) == output]
        if not terms:
            continue
        for conj in ([_product_order(rule.antecedent)] if and_method == "prod" else _dnf(rule.antecedent)):
            for label, _, _ in conj:
                if label not in inputs:
                    inputs[label] = next(t.parent for t in _antecedent_terms(rule.antecedent)
                                         if str(t.parent.label) == label)
            for term, weight in zip(terms, weights, strict=True):
                converted.append(Rule(tuple((v, t) for v, t, _ in conj), term, tuple(n for _, _, n in conj),
                                      float(weight)))
    if not converted:
        raise ToolkitValueError(f"no rule concludes on '{output}'")
    out = _variable(out_var)
    middle = 0.5 * (out.universe_min + out.universe_max)
    return MamdaniSystem(name, tuple(_variable(v) for v in inputs.values()), out, tuple(converted),
                         middle if fallback is None else fallback, and_method, defuzzifier=method)


def _has_or_or_not(node: Any) -> bool:
    from skfuzzy.control.term import TermAggregate

    if not isinstance(node, TermAggregate):
        return False
    if node.kind == "or" or (node.kind == "not" and isinstance(node.term1, TermAggregate)):
        return True
    return _has_or_or_not(node.term1) or (node.term2 is not None and _has_or_or_not(node.term2))


def _antecedent_terms(node: Any) -> list[Any]:
    from skfuzzy.control.term import Term as SkTerm

    if isinstance(node, SkTerm):
        return [node]
    return _antecedent_terms(node.term1) + ([] if node.term2 is None else _antecedent_terms(node.term2))
