"""Definitions of a Mamdani fuzzy system: terms, variables, rules and the system itself.

All classes are frozen dataclasses validated in ``__post_init__``; they hold no evaluation state (compare
scikit-fuzzy's split between ``ControlSystem`` and ``ControlSystemSimulation``).  Evaluation is in
:mod:`toolkit.fuzzy.inference`.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Sequence
from dataclasses import dataclass

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy.membership import (
    Curve,
    MembershipFunction,
    PiecewiseLinear,
    Trap,
    Tri,
    _fmt,
    check_shape,
    inner_vertical_edge,
)

__all__ = [
    "AGGREGATIONS",
    "AND_METHODS",
    "DEFAULT_POINTS",
    "DEFUZZIFIERS",
    "EVALUATIONS",
    "IMPLICATIONS",
    "OR_METHODS",
    "MamdaniSystem",
    "Rule",
    "Term",
    "Variable",
]

_NAME_RE = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


def _check_identifier(value: object, what: str) -> None:
    """Names of systems and variables become CasADi (and later C) identifiers."""
    if not isinstance(value, str) or not _NAME_RE.match(value):
        raise ToolkitValueError(
            f"{what} must be an identifier (a letter followed by letters, digits or '_'; it becomes a "
            f"CasADi/C name), got {value!r}"
        )


def _finite_real(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
        raise ToolkitValueError(f"{what} must be a finite real number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Term:
    """A linguistic term: a name and its membership function.

    Parameters
    ----------
    name : str
        Non-empty label, unique within its variable (e.g. ``"ps"``).
    mf : Tri or Trap
        Membership function.
    """

    name: str
    mf: MembershipFunction

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ToolkitValueError(f"Term name must be a non-empty string, got {self.name!r}")
        from toolkit.core.labels import check_label

        check_label(self.name, "Term name")  # printed by fabc fuzzy and in reports: no control characters
        if not isinstance(self.mf, Tri | Trap | PiecewiseLinear | Curve):
            raise ToolkitValueError(f"Term '{self.name}': mf must be Tri, Trap, PiecewiseLinear or Curve, got "
                                    f"{type(self.mf).__name__}")


@dataclass(frozen=True)
class Variable:
    """A fuzzy variable: a closed universe ``[universe_min, universe_max]`` and its terms.

    Parameters
    ----------
    name : str
        Identifier (letters, digits, ``_``; starts with a letter), unique within a system.  It is the
        input/output name of :func:`~toolkit.fuzzy.inference.casadi_function`.
    universe_min, universe_max : float
        Finite bounds, ``universe_min < universe_max``.  Crisp inputs are clipped to this interval; the
        output is defuzzified over it.
    terms : tuple of Term
        At least one term; names unique.  Each membership function must satisfy its ordering (see
        :func:`~toolkit.fuzzy.membership.check_shape`).  Vertices outside the universe are allowed; a vertical edge
        inside it is a step (MATLAB's ``trimf``/``trapmf``), which only a sampled evaluation of the system takes
        (:func:`~toolkit.fuzzy.membership.inner_vertical_edge`).
    samples : int or None, optional
        Only used when the variable is a system's *output*.  The defuzzifier integrates the aggregated
        membership linearly interpolated between the points of a grid, plus each output term's cut-crossing
        points, exactly as scikit-fuzzy does on its universe array.  The grid always holds the universe ends
        and every term vertex inside the universe; ``samples=n`` adds ``np.linspace(universe_min,
        universe_max, n)`` (scikit-fuzzy's ``Consequent(np.linspace(lo, hi, n))``).  ``None`` (default)
        means vertices and ends only.  See :func:`~toolkit.fuzzy.inference.infer` for why the grid matters.
        For an input variable it has no effect (memberships of inputs are evaluated exactly), except that a curve
        term is sampled on its universe array.  Under a sampled evaluation (``MamdaniSystem(evaluation="matlab")``
        or ``"fuzzylite"``) the output's ``samples`` is the number of output points and curves are exact.
    """

    name: str
    universe_min: float
    universe_max: float
    terms: tuple[Term, ...]
    samples: int | None = None

    def __post_init__(self) -> None:
        _check_identifier(self.name, "Variable name")
        lo = _finite_real(self.universe_min, f"Variable '{self.name}': universe_min")
        hi = _finite_real(self.universe_max, f"Variable '{self.name}': universe_max")
        if not lo < hi:
            raise ToolkitValueError(
                f"Variable '{self.name}': empty universe, need universe_min < universe_max, "
                f"got ({_fmt(lo)}, {_fmt(hi)})"
            )
        object.__setattr__(self, "universe_min", lo)
        object.__setattr__(self, "universe_max", hi)
        if not isinstance(self.terms, Sequence) or isinstance(self.terms, str):
            raise ToolkitValueError(f"Variable '{self.name}': terms must be a sequence of Term")
        terms = tuple(self.terms)
        object.__setattr__(self, "terms", terms)
        if not terms:
            raise ToolkitValueError(f"Variable '{self.name}': terms must contain at least one Term")
        seen: set[str] = set()
        for term in terms:
            if not isinstance(term, Term):
                raise ToolkitValueError(f"Variable '{self.name}': terms must be Term objects, got {term!r}")
            if term.name in seen:
                raise ToolkitValueError(f"Variable '{self.name}': duplicate term name '{term.name}'")
            seen.add(term.name)
            where = f"{type(term.mf).__name__} '{term.name}' of variable '{self.name}'"
            check_shape(term.mf, where, lo, hi)
        if self.samples is not None and (
            isinstance(self.samples, bool) or not isinstance(self.samples, numbers.Integral) or self.samples < 2
        ):
            raise ToolkitValueError(f"Variable '{self.name}': samples must be None or an integer >= 2, got "
                                    f"{self.samples!r}")
        if self.samples is not None:
            object.__setattr__(self, "samples", int(self.samples))
        for term in terms:
            if isinstance(term.mf, Curve):
                term.mf.check_range(lo, hi)  # values outside [0, 1] are named here

    def effective(self, term: Term) -> MembershipFunction:
        """What the engine evaluates for ``term``: its membership function, or a curve sampled on the universe
        array ``np.linspace(universe_min, universe_max, samples)`` (:meth:`~toolkit.fuzzy.membership.Curve.on`)."""
        if isinstance(term.mf, Curve):
            return term.mf.on(self.universe_min, self.universe_max, self.samples)
        return term.mf

    @property
    def term_names(self) -> tuple[str, ...]:
        """Names of the terms, in definition order."""
        return tuple(t.name for t in self.terms)

    def term(self, name: str) -> Term:
        """Return the term called ``name`` (``KeyError`` if absent)."""
        for t in self.terms:
            if t.name == name:
                return t
        raise KeyError(name)


@dataclass(frozen=True)
class Rule:
    """``IF v1 is t1 AND v2 is t2 ... THEN output is consequent``.

    Parameters
    ----------
    antecedent : tuple of (variable name, term name)
        Non-empty; AND (minimum) of the listed memberships.  An OR rule ``A or B -> C`` is written as the
        two rules ``A -> C`` and ``B -> C`` (identical under max aggregation).
    consequent : str
        Name of a term of the system's output variable.
    negated : tuple of bool, optional
        Per antecedent entry, ``True`` for NOT (membership ``1 - mu``, scikit-fuzzy's ``~term``); empty: none.
    weight : float, optional
        In ``[0, 1]``: the firing strength is multiplied by it (scikit-fuzzy's ``term % w``, MATLAB's rule
        weight).
    connective : {"and", "or"}, optional
        How the antecedent's literals combine: ``"and"`` (default; the system's ``and_method``) or ``"or"`` (its
        ``or_method``), as a MATLAB ``.fis`` rule's connection ``1`` or ``2``.
    """

    antecedent: tuple[tuple[str, str], ...]
    consequent: str
    negated: tuple[bool, ...] = ()
    weight: float = 1.0
    connective: str = "and"

    def __post_init__(self) -> None:
        try:
            antecedent = tuple((v, t) for v, t in self.antecedent)
        except (TypeError, ValueError):
            raise ToolkitValueError(
                f"Rule antecedent must be a sequence of (variable name, term name) pairs, got {self.antecedent!r}"
            ) from None
        if not antecedent:
            raise ToolkitValueError("Rule antecedent must contain at least one (variable name, term name) pair")
        for v, t in antecedent:
            if not (isinstance(v, str) and v and isinstance(t, str) and t):
                raise ToolkitValueError(f"Rule antecedent entries must be pairs of non-empty strings, got {(v, t)!r}")
        if not isinstance(self.consequent, str) or not self.consequent:
            raise ToolkitValueError(f"Rule consequent must be a non-empty term name, got {self.consequent!r}")
        object.__setattr__(self, "antecedent", antecedent)
        try:
            negated = tuple(self.negated)
        except TypeError:
            raise ToolkitValueError(f"Rule negated must be a sequence of bool, got {self.negated!r}") from None
        if negated and (len(negated) != len(antecedent) or not all(isinstance(n, bool) for n in negated)):
            raise ToolkitValueError(f"Rule negated must be empty or one bool per antecedent entry ({len(antecedent)}),"
                                    f" got {self.negated!r}")
        object.__setattr__(self, "negated", negated if any(negated) else ())
        w = _finite_real(self.weight, "Rule weight")
        if not 0.0 <= w <= 1.0:
            raise ToolkitValueError(f"Rule weight must lie in [0, 1], got {_fmt(w)}")
        object.__setattr__(self, "weight", w)
        if self.connective not in ("and", "or"):
            raise ToolkitValueError(f"Rule connective must be 'and' or 'or', got {self.connective!r}")


#: The operators a :class:`MamdaniSystem` may name, per field (MATLAB's names; fuzzylite's in
#: :mod:`toolkit.fuzzy.fll`).
AND_METHODS = ("min", "prod")
OR_METHODS = ("max", "probor")
IMPLICATIONS = ("min", "prod")
AGGREGATIONS = ("max", "sum", "probor")
DEFUZZIFIERS = ("centroid", "bisector", "mom", "som", "lom")
#: How the output membership is defuzzified (see :class:`MamdaniSystem`).
EVALUATIONS = ("interpolant", "matlab", "fuzzylite")
#: The default number of output points of the sampled evaluations: MATLAB's ``NumSamplePoints`` and fuzzylite's
#: integral defuzzifier resolution (1000 since fuzzylite 7 and in pyfuzzylite 8; fuzzylite 6 had 100).
DEFAULT_POINTS = {"matlab": 101, "fuzzylite": 1000}


@dataclass(frozen=True)
class MamdaniSystem:
    """A multi-input single-output Mamdani system (by default min AND, min implication, max aggregation, centroid).

    Parameters
    ----------
    name : str
        Identifier; default name of the generated CasADi function.
    inputs : tuple of Variable
        At least one; names unique and different from the output's.
    output : Variable
        The output variable; its ``samples`` sets the defuzzification grid.
    rules : tuple of Rule
        At least one.  Every antecedent must name an input variable and one of its terms; every consequent
        a term of ``output``.
    fallback : float
        Value returned where no rule fires (aggregated output membership identically zero).  Must lie in
        ``[output.universe_min, output.universe_max]``.
    and_method : {"min", "prod"}
        The AND of a rule's antecedent: the minimum (default; scikit-fuzzy's ``np.fmin``, MATLAB's ``min``) or the
        product (``np.multiply``, MATLAB's ``prod``).
    or_method : {"max", "probor"}
        The OR of an ``"or"`` rule's antecedent: the maximum (default) or the probabilistic sum ``a + b - a b``.
    implication : {"min", "prod"}
        How a rule's firing strength shapes its output term: cut (default) or scaled.
    aggregation : {"max", "sum", "probor"}
        How the rules' shaped output terms combine.
    defuzzifier : {"centroid", "bisector", "mom", "som", "lom"}
        Centroid (default); bisector of the area; mean, smallest or largest of the maximizing points.
    evaluation : {"interpolant", "matlab", "fuzzylite"}
        ``"interpolant"`` (default): scikit-fuzzy's ``ControlSystemSimulation``: the output membership is the
        piecewise-linear interpolant through the output grid and the cut crossings, integrated exactly for the
        centroid (:func:`~toolkit.fuzzy.inference.infer`), or its nodes defuzzified by scikit-fuzzy's bisector,
        mom, som and lom with scikit-fuzzy's arithmetic (:mod:`toolkit.fuzzy.upsampled`); it takes only min
        implication and max aggregation, and curves are sampled on their variable's universe array.
        ``"matlab"``: the output membership at ``np.linspace(lo, hi, n)``, ``n`` the output's ``samples`` or 101,
        and MATLAB's discrete defuzzifiers (``evalfis``); ``"fuzzylite"``: at the
        midpoints ``lo + (i + 1/2)(hi - lo)/n``, ``n`` the output's ``samples`` or 1000 (fuzzylite's resolution),
        and fuzzylite's defuzzifiers.  In both, every membership is its exact formula (curves included).
        In every evaluation the crisp inputs are clipped to their universes (MATLAB and fuzzylite evaluate an input
        outside its range as it is; MATLAB warns).
    """

    name: str
    inputs: tuple[Variable, ...]
    output: Variable
    rules: tuple[Rule, ...]
    fallback: float
    and_method: str = "min"
    or_method: str = "max"
    implication: str = "min"
    aggregation: str = "max"
    defuzzifier: str = "centroid"
    evaluation: str = "interpolant"

    def __post_init__(self) -> None:
        _check_identifier(self.name, "MamdaniSystem name")
        sys_ = f"MamdaniSystem '{self.name}'"
        if not isinstance(self.inputs, Sequence) or isinstance(self.inputs, str):
            raise ToolkitValueError(f"{sys_}: inputs must be a sequence of Variable")
        inputs = tuple(self.inputs)
        object.__setattr__(self, "inputs", inputs)
        if not inputs:
            raise ToolkitValueError(f"{sys_}: inputs must contain at least one Variable")
        if not all(isinstance(v, Variable) for v in inputs):
            raise ToolkitValueError(f"{sys_}: inputs must be Variable objects")
        if not isinstance(self.output, Variable):
            raise ToolkitValueError(f"{sys_}: output must be a Variable, got {type(self.output).__name__}")
        names = [v.name for v in inputs]
        if len(set(names)) != len(names):
            raise ToolkitValueError(f"{sys_}: duplicate input variable names in {names}")
        if self.output.name in names:
            raise ToolkitValueError(f"{sys_}: output name '{self.output.name}' is also an input name")
        if not isinstance(self.rules, Sequence) or isinstance(self.rules, str):
            raise ToolkitValueError(f"{sys_}: rules must be a sequence of Rule")
        rules = tuple(self.rules)
        object.__setattr__(self, "rules", rules)
        if not rules:
            raise ToolkitValueError(f"{sys_}: rules must contain at least one Rule")
        by_name = {v.name: v for v in inputs}
        for i, rule in enumerate(rules):
            if not isinstance(rule, Rule):
                raise ToolkitValueError(f"{sys_}: rule {i} must be a Rule, got {type(rule).__name__}")
            for var_name, term_name in rule.antecedent:
                if var_name not in by_name:
                    raise ToolkitValueError(
                        f"{sys_}: rule {i}: unknown input variable '{var_name}' (inputs: {', '.join(names)})"
                    )
                var = by_name[var_name]
                if term_name not in var.term_names:
                    raise ToolkitValueError(
                        f"{sys_}: rule {i}: unknown term '{term_name}' of input '{var_name}' "
                        f"(terms: {', '.join(var.term_names)})"
                    )
            if rule.consequent not in self.output.term_names:
                raise ToolkitValueError(
                    f"{sys_}: rule {i}: unknown term '{rule.consequent}' of output '{self.output.name}' "
                    f"(terms: {', '.join(self.output.term_names)})"
                )
        fallback = _finite_real(self.fallback, f"{sys_}: fallback")
        lo, hi = self.output.universe_min, self.output.universe_max
        if not lo <= fallback <= hi:
            raise ToolkitValueError(
                f"{sys_}: fallback {_fmt(fallback)} outside the output universe [{_fmt(lo)}, {_fmt(hi)}] "
                f"of '{self.output.name}'"
            )
        object.__setattr__(self, "fallback", fallback)
        for field, allowed in (("and_method", AND_METHODS), ("or_method", OR_METHODS), ("implication", IMPLICATIONS),
                               ("aggregation", AGGREGATIONS), ("defuzzifier", DEFUZZIFIERS),
                               ("evaluation", EVALUATIONS)):
            value = getattr(self, field)
            if value not in allowed:
                raise ToolkitValueError(f"{sys_}: {field} must be one of {', '.join(map(repr, allowed))}, got "
                                        f"{value!r}")
        if self.evaluation == "interpolant":
            for field, only in (("implication", "min"), ("aggregation", "max")):
                if getattr(self, field) != only:
                    raise ToolkitValueError(
                        f"{sys_}: {field} {getattr(self, field)!r} needs a sampled evaluation ('matlab' or "
                        f"'fuzzylite'); the 'interpolant' evaluation (scikit-fuzzy's) takes only "
                        f"{field} {only!r}")
            for var in (*inputs, self.output):
                for term in var.terms:
                    edge = inner_vertical_edge(term.mf, f"{type(term.mf).__name__} '{term.name}' of variable "
                                                        f"'{var.name}'", var.universe_min, var.universe_max)
                    if edge is not None:
                        raise ToolkitValueError(edge)
                    if isinstance(term.mf, Curve) and var.samples is None:
                        raise ToolkitValueError(
                            f"Variable '{var.name}': term '{term.name}' is a {term.mf.kind} curve, sampled on the "
                            "universe array: give samples= (its number of points, as scikit-fuzzy's np.linspace "
                            "universe or MATLAB's 101), or use a sampled evaluation ('matlab' or 'fuzzylite'), where "
                            "curves are exact")

    @property
    def input_names(self) -> tuple[str, ...]:
        """Names of the input variables, in definition order."""
        return tuple(v.name for v in self.inputs)
