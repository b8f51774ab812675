"""fuzzylite's FuzzyLite Language (FLL, https://fuzzylite.com/fll-fld/): read into and write from
:class:`~toolkit.fuzzy.system.MamdaniSystem`.

Semantics are pyfuzzylite 8's (``Engine.process()``), which a system read from FLL reproduces with
``evaluation="fuzzylite"``: the output membership at the midpoints ``lo + (i + 1/2)(hi - lo)/n`` of the output
range, each membership its exact formula, rules fired in order (General activation), degree = weight times the
antecedent, aggregation folded over the rules.

Mapping (fuzzylite -> toolkit; :func:`write_fll` writes the inverse)
--------------------------------------------------------------------
* ``Engine: name`` -> the system's name (an identifier).  ``description:`` lines are accepted and dropped.
* One ``InputVariable`` per input (``range: lo hi`` finite, ``lo < hi``; ``enabled: true``).  ``lock-range`` may be
  either: **the toolkit always clips a crisp input to its range**, fuzzylite only with ``lock-range: true``, so a
  file with ``lock-range: false`` agrees with fuzzylite only for inputs inside the range.  :func:`write_fll` writes
  ``lock-range: true`` for inputs, so that fuzzylite evaluates the written file as the toolkit does everywhere.
* Exactly one ``OutputVariable`` (``enabled: true``, ``lock-previous: false``).  ``aggregation``: ``Maximum`` ->
  ``"max"``, ``AlgebraicSum`` -> ``"probor"``, ``UnboundedSum`` -> ``"sum"`` (MATLAB's sum; fuzzylite's
  ``BoundedSum``, ``min(1, a + b)``, is not the toolkit's ``"sum"`` and is refused).  ``defuzzifier``:
  ``Centroid``, ``Bisector``, ``MeanOfMaximum``, ``SmallestOfMaximum``, ``LargestOfMaximum`` -> ``"centroid"``,
  ``"bisector"``, ``"mom"``, ``"som"``, ``"lom"``; its resolution is the output's ``samples``.  A missing
  resolution is pyfuzzylite 8's default, :data:`FUZZYLITE_DEFAULT_RESOLUTION` (1000; fuzzylite 6 used 100), and
  :func:`write_fll` always writes it, so the file means the same to every fuzzylite version.  A resolution equal to
  the toolkit's default (:data:`~toolkit.fuzzy.system.DEFAULT_POINTS` ``["fuzzylite"]``) reads as
  ``samples=None``.
* ``default:`` -> ``fallback``: fuzzylite returns ``default`` where the defuzzified value is nan (no rule fires).
  **``default: nan`` (fuzzylite's own default: the output is nan) maps to the middle of the output range**, as the
  toolkit's output is always finite.  A default outside the range is clipped to it if the output has
  ``lock-range: true`` (as fuzzylite does) and is an error otherwise.  The output's ``lock-range`` has no other
  effect (a defuzzified value of midpoints lies inside the range).
* Exactly one ``RuleBlock`` (``enabled: true``), ``activation: General`` (or absent, fuzzylite 6's default;
  pyfuzzylite 8 refuses to process a block without one).  ``conjunction``: ``Minimum`` / ``AlgebraicProduct`` ->
  ``and_method`` ``"min"`` / ``"prod"``; ``disjunction``: ``Maximum`` / ``AlgebraicSum`` -> ``or_method``
  ``"max"`` / ``"probor"``; ``implication``: ``Minimum`` / ``AlgebraicProduct`` -> ``"min"`` / ``"prod"``.  A
  norm no rule uses may be ``none``, absent or any other norm: it has no effect (then the toolkit's default).
* ``rule: if v1 is [not] t1 and|or v2 is [not] t2 ... then out is t [with w]``: one connective per rule (fuzzylite
  gives ``and`` precedence over ``or``; a rule mixing them is refused), ``not`` the only hedge (``1 - mu``),
  ``0 <= w <= 1``.  Parentheses are accepted in a one-connective rule: they only regroup a min/max (exact) or a
  product/probabilistic sum (the same to rounding).
* Terms (``term: name Class params [height]``; the height must be absent or 1):

  ===================================  =====================================================================
  ``Triangle a b c``                   ``Tri(a, b, c)``
  ``Trapezoid a b c d``                ``Trap(a, b, c, d)``
  ``Rectangle s e``                    ``Trap(s, s, e, e)`` (1 on ``[s, e]``, vertical edges included)
  ``Ramp s e``                         ``Tri(s, e, e)`` if ``e >= hi`` else ``Trap(s, e, hi, hi)`` (rising);
                                       ``Tri(e, e, s)`` if ``e <= lo`` else ``Trap(lo, lo, e, s)`` (falling)
  ``Gaussian m s``                     ``Curve("gaussmf", (m, s))``
  ``GaussianProduct m1 s1 m2 s2``      ``Curve("gauss2mf", (m1, s1, m2, s2))`` (the product of the two sides,
                                       as MATLAB's gauss2mf, also for ``m1 > m2``)
  ``Bell c w s``                       ``Curve("gbellmf", (w, s, c))``
  ``Sigmoid i s``                      ``Curve("sigmf", (i, s))``
  ``SigmoidDifference l r f rt``       ``Curve("dsigmf", (l, r, rt, f))`` (``|a - b|``, as MATLAB's dsigmf.m)
  ``SigmoidProduct l r f rt``          ``Curve("psigmf", (l, r, rt, f))``
  ``SShape s e`` / ``ZShape s e``      ``Curve("smf", (s, e))`` / ``Curve("zmf", (s, e))`` (``s < e``: for
                                       ``s >= e`` fuzzylite steps at ``s``, MATLAB at ``(s + e) / 2``)
  ``PiShape a b c d``                  ``Curve("pimf", (a, b, c, d))`` (``a < b``, ``c < d``; ``b > c`` is the
                                       product's bump, below 1, in both)
  ``Discrete x1 y1 ... xn yn``         ``PiecewiseLinear((x1, ..., xn), (y1, ..., yn))``
  ===================================  =====================================================================

  A vertical edge inside the range (``Triangle 2 2 5``, ``Trapezoid 5 8 10 10``) is a step with membership 1 at
  the edge, in fuzzylite as in MATLAB.  An error about a term shows its parameters as the file writes them.

  An infinite foot of a triangle or trapezoid (``Triangle -inf b c``, ``Trapezoid -inf -inf c d``, ``... c inf``)
  is fuzzylite's shoulder: it becomes a vertical edge at the range end (or at the plateau's end if that lies
  outside the range), which is the same function on the range.  Other infinite parameters are refused.

Refused with a :class:`~toolkit.core.errors.ToolkitValueError` naming the construct, its line and the alternatives:
other term classes (``Arc``, ``Binary``, ``Concave``, ``Cosine``, ``SemiEllipse``, ``Spike``, and the
Takagi-Sugeno ``Constant``, ``Linear``, ``Function``), a height other than 1, hedges other than ``not``, a
hedge in a consequent, several conclusions, other norms and activations, weighted defuzzifiers (Takagi-Sugeno /
Tsukamoto engines), several output variables or rule blocks, disabled components, ``lock-previous: true``.

Writing
-------
:func:`write_fll` writes a system whose ``evaluation`` is ``"fuzzylite"`` (another evaluation would change its
outputs under fuzzylite's semantics: it is refused; export ``dataclasses.replace(system, evaluation="fuzzylite")``),
floats as ``repr`` (shortest round-trip), every key fuzzylite writes, inputs with ``lock-range: true``.
``read_fll(write_fll(s)) == s`` except for what FLL has no place for and that does not change the outputs: an input
variable's ``samples`` (no effect under the fuzzylite evaluation) is dropped, an output ``samples`` equal to the
default reads back as ``None``, and a one-literal rule reads back with ``connective="and"``.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field, replace

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy.membership import CURVES, Curve, MembershipFunction, PiecewiseLinear, Trap, Tri, check_shape
from toolkit.fuzzy.system import DEFAULT_POINTS, MamdaniSystem, Rule, Term, Variable
from toolkit.fuzzy.textfile import read_text, strip_bom

__all__ = [
    "FUZZYLITE_DEFAULT_RESOLUTION",
    "load_fll",
    "read_fll",
    "save_fll",
    "write_fll",
]

#: pyfuzzylite 8's ``IntegralDefuzzifier.default_resolution`` (the resolution of ``defuzzifier: Centroid``).
FUZZYLITE_DEFAULT_RESOLUTION = 1000

_AND = {"Minimum": "min", "AlgebraicProduct": "prod"}
_OR = {"Maximum": "max", "AlgebraicSum": "probor"}
_IMPLICATION = {"Minimum": "min", "AlgebraicProduct": "prod"}
_AGGREGATION = {"Maximum": "max", "AlgebraicSum": "probor", "UnboundedSum": "sum"}
_DEFUZZIFIER = {"Centroid": "centroid", "Bisector": "bisector", "MeanOfMaximum": "mom", "SmallestOfMaximum": "som",
                "LargestOfMaximum": "lom"}
_TNORMS = ("Minimum", "AlgebraicProduct", "BoundedDifference", "DrasticProduct", "EinsteinProduct", "HamacherProduct",
           "NilpotentMinimum")
_SNORMS = ("Maximum", "AlgebraicSum", "BoundedSum", "UnboundedSum", "DrasticSum", "EinsteinSum", "HamacherSum",
           "NilpotentMaximum", "NormalizedSum")
_ACTIVATIONS = ("General", "First", "Last", "Highest", "Lowest", "Proportional", "Threshold")
_WEIGHTED = ("WeightedAverage", "WeightedSum")
_HEDGES = ("any", "extremely", "not", "seldom", "somewhat", "very")
_KEYWORDS = frozenset(("if", "is", "then", "and", "or", "with", *_HEDGES))
#: class -> number of parameters (without the height); Discrete takes pairs.
_TERM_ARITY = {"Triangle": 3, "Trapezoid": 4, "Rectangle": 2, "Ramp": 2, "Gaussian": 2, "GaussianProduct": 4,
               "Bell": 3, "Sigmoid": 2, "SigmoidDifference": 4, "SigmoidProduct": 4, "SShape": 2, "ZShape": 2,
               "PiShape": 4, "Discrete": None}
_OTHER_TERMS = ("Arc", "Binary", "Concave", "Cosine", "SemiEllipse", "Spike")
_TSK_TERMS = ("Constant", "Linear", "Function")
#: toolkit curve -> (FLL class, order of the curve's parameters in the FLL line).
_CURVE_TO_FLL = {"gaussmf": ("Gaussian", (0, 1)), "gauss2mf": ("GaussianProduct", (0, 1, 2, 3)),
                 "gbellmf": ("Bell", (2, 0, 1)), "sigmf": ("Sigmoid", (0, 1)),
                 "dsigmf": ("SigmoidDifference", (0, 1, 3, 2)), "psigmf": ("SigmoidProduct", (0, 1, 3, 2)),
                 "smf": ("SShape", (0, 1)), "zmf": ("ZShape", (0, 1)), "pimf": ("PiShape", (0, 1, 2, 3))}
_FLL_TO_CURVE = {cls: (kind, order) for kind, (cls, order) in _CURVE_TO_FLL.items()}
#: FLL class -> its parameters' constraint in fuzzylite's names, where the toolkit's curve has one
#: (:data:`~toolkit.fuzzy.membership.CURVES`: a division by zero), or where fuzzylite's formula is not MATLAB's
_FLL_RULES = {"Gaussian": "standardDeviation != 0", "GaussianProduct": "standardDeviationA, standardDeviationB != 0",
              "Bell": "width != 0, slope > 0", "SShape": "start < end", "ZShape": "start < end",
              "PiShape": "bottomLeft < topLeft, topRight < bottomRight"}
_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
_BLOCKS = ("Engine", "InputVariable", "OutputVariable", "RuleBlock")
_KEYS = {
    "Engine": ("description",),
    "InputVariable": ("description", "enabled", "range", "lock-range", "term"),
    "OutputVariable": ("description", "enabled", "range", "lock-range", "aggregation", "defuzzifier", "default",
                       "lock-previous", "term"),
    "RuleBlock": ("description", "enabled", "conjunction", "disjunction", "implication", "activation", "rule"),
}
_REPEATED = ("term", "rule")


# ----------------------------------------------------------------------------------------------------------------
# Reading


@dataclass
class _Block:
    kind: str
    name: str
    line: int
    entries: list[tuple[int, str, str]] = field(default_factory=list)

    def one(self, key: str) -> tuple[int, str] | None:
        found = [(n, v) for n, k, v in self.entries if k == key]
        return found[0] if found else None

    def many(self, key: str) -> list[tuple[int, str]]:
        return [(n, v) for n, k, v in self.entries if k == key]


class _Reader:
    def __init__(self, source: str) -> None:
        self.source = source

    def error(self, line: int | None, message: str) -> ToolkitValueError:
        where = f"{self.source}:{line}" if line is not None else self.source
        return ToolkitValueError(f"{where}: {message}")

    # -- lexical ------------------------------------------------------------------------------------------------

    def blocks(self, text: str) -> list[_Block]:
        blocks: list[_Block] = []
        for number, raw in enumerate(text.splitlines(), start=1):
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            if ":" not in line:
                raise self.error(number, f"expected 'key: value', got {line!r}")
            key, value = (part.strip() for part in line.split(":", 1))
            if key in _BLOCKS:
                blocks.append(_Block(key, value, number))
                continue
            if not blocks:
                raise self.error(number, f"'{key}' before any block; a file starts with 'Engine: name'")
            block = blocks[-1]
            if key == "accumulation":
                raise self.error(number, "'accumulation' is FLL 5's name (fuzzylite 5); FLL 6 and later say "
                                         "'aggregation' in the OutputVariable and 'implication' in the RuleBlock")
            if key not in _KEYS[block.kind]:
                raise self.error(number, f"'{key}' is not a key of {block.kind}; allowed: "
                                         f"{', '.join(_KEYS[block.kind])}")
            if key not in _REPEATED and block.one(key) is not None:
                raise self.error(number, f"'{key}' given twice in {block.kind} '{block.name}' (first on line "
                                         f"{block.one(key)[0]})")  # type: ignore[index]
            block.entries.append((number, key, value))
        return blocks

    def number(self, line: int, text: str, what: str) -> float:
        try:
            return float(text)
        except ValueError:
            raise self.error(line, f"{what}: expected a number, got {text!r}") from None

    def boolean(self, block: _Block, key: str, default: bool) -> tuple[int | None, bool]:
        entry = block.one(key)
        if entry is None:
            return None, default
        line, value = entry
        if value not in ("true", "false"):
            raise self.error(line, f"{key}: expected 'true' or 'false', got {value!r}")
        return line, value == "true"

    def identifier(self, line: int, name: str, what: str) -> str:
        if not _IDENTIFIER.match(name):
            raise self.error(line, f"{what} {name!r} must be an identifier (a letter, then letters, digits or '_')")
        if name in _KEYWORDS:
            raise self.error(line, f"{what} {name!r} is a keyword of FLL rules; rename it")
        return name

    # -- variables and terms ------------------------------------------------------------------------------------

    def universe(self, block: _Block) -> tuple[float, float]:
        entry = block.one("range")
        if entry is None:
            raise self.error(block.line, f"{block.kind} '{block.name}' has no 'range: min max' (the toolkit needs a "
                                         "finite range)")
        line, value = entry
        parts = value.split()
        if len(parts) != 2:
            raise self.error(line, f"range: expected two numbers 'min max', got {value!r}")
        lo, hi = (self.number(line, p, "range") for p in parts)
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise self.error(line, f"range {value}: must be finite (the toolkit's universes are closed intervals)")
        if not lo < hi:
            raise self.error(line, f"range {value}: need min < max")
        return lo, hi

    def term(self, line: int, value: str, lo: float, hi: float, variable: str) -> Term:
        parts = value.split()
        if len(parts) < 2:
            raise self.error(line, f"term: expected 'name Class parameters', got {value!r}")
        name, cls, texts = parts[0], parts[1], parts[2:]
        self.identifier(line, name, "term name")
        shown = f" {' '.join(texts)}" if texts and cls != "Discrete" else ""  # as the file writes them
        where = f"term '{name}' ({cls}{shown}) of '{variable}'"
        if cls in _TSK_TERMS:
            raise self.error(line, f"{where}: {cls} is a Takagi-Sugeno term; the toolkit has Mamdani systems only "
                                   f"(terms: {', '.join(_TERM_ARITY)})")
        if cls not in _TERM_ARITY:
            known = "fuzzylite's, but not the toolkit's" if cls in _OTHER_TERMS else "unknown"
            raise self.error(line, f"{where}: term class {cls} is {known}; allowed: {', '.join(_TERM_ARITY)}")
        values = [self.number(line, t, where) for t in texts]
        arity = _TERM_ARITY[cls]
        if arity is None:  # Discrete: pairs, an odd count ends with the height
            height = values.pop() if len(values) % 2 else 1.0
        elif len(values) == arity + 1:
            height = values.pop()
        elif len(values) == arity:
            height = 1.0
        else:
            raise self.error(line, f"{where}: takes {arity} parameters (or {arity + 1} with the height), got "
                                   f"{len(values)}")
        if height != 1.0:
            raise self.error(line, f"{where}: height {texts[-1]} is not supported (the toolkit's membership "
                                   "functions reach 1); allowed: no height, or 1")
        try:
            mf = self.membership(cls, values, lo, hi)
            check_shape(mf, where, lo, hi)
            if isinstance(mf, Curve):
                mf.check_range(lo, hi)
            return Term(name, mf)
        except ToolkitValueError as exc:
            text = str(exc)  # naming the term with its parameters as the file writes them
            raise self.error(line, text if text.startswith(where) else f"{where}: {text}") from None

    def membership(self, cls: str, p: list[float], lo: float, hi: float) -> MembershipFunction:
        if cls in ("Triangle", "Trapezoid", "Rectangle"):
            return self.linear(cls, p, lo, hi)
        if any(not math.isfinite(v) for v in p):
            raise ToolkitValueError(f"parameters {' '.join(map(repr, p))}: must be finite (only a triangle's or "
                                    "trapezoid's foot may be infinite: a shoulder)")
        if cls == "Ramp":
            s, e = p
            if s == e:
                raise ToolkitValueError(f"Ramp {s!r} {e!r}: start == end (fuzzylite's membership is nan)")
            if s < e:
                return Tri(s, e, e) if e >= hi else Trap(s, e, hi, hi)
            return Tri(e, e, s) if e <= lo else Trap(lo, lo, e, s)
        if cls == "Discrete":
            if len(p) < 4:
                raise ToolkitValueError(f"Discrete: needs at least two points, got {len(p) // 2}")
            return PiecewiseLinear(tuple(p[0::2]), tuple(p[1::2]))
        kind, order = _FLL_TO_CURVE[cls]
        params = [0.0] * len(order)
        for i, j in enumerate(order):
            params[j] = p[i]
        ordered = (cls not in ("SShape", "ZShape", "PiShape")
                   or (p[0] < p[1] and (cls != "PiShape" or p[2] < p[3])))
        if not (CURVES[kind][2](*params) and ordered):
            why = ("fuzzylite's formula then differs from MATLAB's, which the toolkit's curve computes" if not ordered
                   else "the formula divides by zero otherwise")
            raise ToolkitValueError(f"needs {_FLL_RULES[cls]} ({why})")
        return Curve(kind, tuple(params))

    def linear(self, cls: str, p: list[float], lo: float, hi: float) -> Tri | Trap:
        if any(math.isnan(v) for v in p):
            raise ToolkitValueError(f"parameters {' '.join(map(repr, p))}: nan")
        if cls == "Triangle":
            a, b, c = p
            if not math.isfinite(b):
                raise ToolkitValueError(f"Triangle: an infinite peak ({b!r}) is not a shoulder (fuzzylite's "
                                        "membership is then 0 or nan); write Trapezoid -inf -inf c d")
            if math.isfinite(a) and math.isfinite(c):
                return Tri(a, b, c)
            a, b, c, d = a, b, b, c
        elif cls == "Trapezoid":
            a, b, c, d = p
        else:
            a, d = sorted(p)
            b, c = a, d
        if not a <= b <= c <= d:
            raise ToolkitValueError(f"need a <= b <= c <= d, got ({' '.join(map(repr, p))})")
        # fuzzylite: a == -inf makes the membership 1 left of c (b too may be -inf), d == inf 1 right of b.
        if a == -math.inf:
            if not math.isfinite(c):
                a = b = lo
            else:
                a = b = min(lo, c)
        if d == math.inf:
            if not math.isfinite(b):
                c = d = hi
            else:
                c = d = max(hi, b)
        if not all(math.isfinite(v) for v in (a, b, c, d)):
            raise ToolkitValueError(f"parameters ({' '.join(map(repr, p))}): only the outer feet may be infinite")
        return Trap(a, b, c, d)

    def variable(self, block: _Block) -> Variable:
        name = self.identifier(block.line, block.name, f"{block.kind} name")
        line, enabled = self.boolean(block, "enabled", True)
        if not enabled:
            effect = "its propositions are then 0" if block.kind == "InputVariable" else "it is then not computed"
            raise self.error(line, f"{block.kind} '{name}': enabled: false is not supported (in fuzzylite {effect}); "
                                   "allowed: enabled: true")
        lo, hi = self.universe(block)
        terms = []
        seen: dict[str, int] = {}
        for line, value in block.many("term"):
            term = self.term(line, value, lo, hi, name)
            if term.name in seen:
                raise self.error(line, f"term '{term.name}' of '{name}' defined twice (first on line "
                                       f"{seen[term.name]})")
            seen[term.name] = line
            terms.append(term)
        if not terms:
            raise self.error(block.line, f"{block.kind} '{name}' has no terms")
        return Variable(name, lo, hi, tuple(terms))

    # -- output -------------------------------------------------------------------------------------------------

    def output(self, block: _Block) -> tuple[Variable, float, str, str]:
        base = self.variable(block)
        line, lock_previous = self.boolean(block, "lock-previous", False)
        if lock_previous:
            raise self.error(line, "lock-previous: true is not supported (the toolkit's systems hold no state); "
                                   "allowed: lock-previous: false")
        _, lock_range = self.boolean(block, "lock-range", False)
        lo, hi = base.universe_min, base.universe_max
        entry = self.named(block, "aggregation", _AGGREGATION, _SNORMS)
        aggregation = _AGGREGATION[entry]
        defuzzifier, samples = self.defuzzifier(block)
        fallback = 0.5 * (lo + hi)
        default = block.one("default")
        if default is not None:
            dline, dtext = default
            value = self.number(dline, dtext, "default")
            if not math.isnan(value):
                if lo <= value <= hi:
                    fallback = value
                elif lock_range:
                    fallback = min(max(value, lo), hi)
                else:
                    raise self.error(dline, f"default {dtext} lies outside the range [{lo!r}, {hi!r}] (the toolkit's "
                                            "fallback is inside it); allowed: a default inside the range, nan (the "
                                            "middle of the range), or lock-range: true (clips it)")
        return replace(base, samples=samples), fallback, aggregation, defuzzifier

    def named(self, block: _Block, key: str, mapping: dict[str, str], known: tuple[str, ...],
              required: bool = True) -> str | None:
        entry = block.one(key)
        if entry is None or entry[1] in ("", "none"):
            if required:
                raise self.error(entry[0] if entry else block.line,
                                 f"{block.kind} '{block.name}' needs '{key}'; allowed: {', '.join(mapping)}")
            return None
        line, value = entry
        if value not in mapping and not required:
            return None  # a norm no rule uses: it has no effect (the toolkit's default stands in)
        if value not in mapping:
            kind = "fuzzylite's, but not the toolkit's" if value in known else "unknown"
            extra = ""
            if value == "BoundedSum":
                extra = " (BoundedSum is min(1, a + b); the toolkit's 'sum' is UnboundedSum, a + b)"
            raise self.error(line, f"{key} {value} is {kind}{extra}; allowed: {', '.join(mapping)}")
        return value

    def defuzzifier(self, block: _Block) -> tuple[str, int | None]:
        entry = block.one("defuzzifier")
        if entry is None or entry[1] in ("", "none"):
            raise self.error(entry[0] if entry else block.line,
                             f"OutputVariable '{block.name}' needs a defuzzifier; allowed: {', '.join(_DEFUZZIFIER)}")
        line, value = entry
        parts = value.split()
        cls = parts[0]
        if cls in _WEIGHTED:
            raise self.error(line, f"defuzzifier {cls} is a Takagi-Sugeno / Tsukamoto one; the toolkit has Mamdani "
                                   f"systems only; allowed: {', '.join(_DEFUZZIFIER)}")
        if cls not in _DEFUZZIFIER:
            raise self.error(line, f"defuzzifier {cls} is unknown; allowed: {', '.join(_DEFUZZIFIER)}")
        if len(parts) > 2:
            raise self.error(line, f"defuzzifier: expected '{cls} [resolution]', got {value!r}")
        resolution = FUZZYLITE_DEFAULT_RESOLUTION
        if len(parts) == 2:
            if not re.fullmatch(r"[0-9]+", parts[1]) or int(parts[1]) < 2:
                raise self.error(line, f"defuzzifier {cls}: the resolution must be an integer >= 2, got {parts[1]!r}")
            resolution = int(parts[1])
        return _DEFUZZIFIER[cls], (None if resolution == DEFAULT_POINTS["fuzzylite"] else resolution)

    # -- rules --------------------------------------------------------------------------------------------------

    def rule(self, line: int, value: str, inputs: dict[str, Variable], output: Variable) -> Rule:
        tokens = value.replace("(", " ( ").replace(")", " ) ").split()
        if not tokens or tokens[0] != "if":
            raise self.error(line, f"rule: expected 'if ... then ...', got {value!r}")
        if "then" not in tokens:
            raise self.error(line, "rule: no 'then'")
        then = tokens.index("then")
        body, rest = tokens[1:then], tokens[then + 1:]
        weight = 1.0
        if "with" in rest:
            k = rest.index("with")
            if len(rest) != k + 2:
                raise self.error(line, "rule: expected one number after 'with'")
            weight = self.number(line, rest[k + 1], "rule weight")
            rest = rest[:k]
            if not 0.0 <= weight <= 1.0:
                raise self.error(line, f"rule weight {weight!r}: must lie in [0, 1] (the toolkit's rule "
                                       "weights)")
        antecedent, negated, connectives = self.antecedent(line, body, inputs, output)
        if len(connectives) > 1:
            raise self.error(line, "rule mixes 'and' and 'or' (fuzzylite: 'and' binds first); the toolkit's rule "
                                   "has one connective: allowed: only 'and' or only 'or' (split the rule)")
        consequent = self.consequent(line, rest, output)
        connective = connectives.pop() if connectives else "and"
        return Rule(tuple(antecedent), consequent, tuple(negated), weight, connective)

    def antecedent(self, line: int, body: list[str], inputs: dict[str, Variable],
                   output: Variable) -> tuple[list[tuple[str, str]], list[bool], set[str]]:
        antecedent, negated, connectives = [], [], set()
        depth, i, expect_literal = 0, 0, True
        while i < len(body):
            token = body[i]
            if token == "(":
                if not expect_literal:
                    raise self.error(line, "rule: '(' after a proposition")
                depth, i = depth + 1, i + 1
                continue
            if token == ")":
                if expect_literal or depth == 0:
                    raise self.error(line, "rule: unbalanced ')'")
                depth, i = depth - 1, i + 1
                continue
            if not expect_literal:
                if token not in ("and", "or"):
                    raise self.error(line, f"rule: expected 'and' or 'or', got {token!r}")
                connectives.add(token)
                expect_literal, i = True, i + 1
                continue
            if token == output.name:
                raise self.error(line, f"rule: proposition on the output variable '{token}' in the antecedent is not "
                                       "supported; allowed: input variables")
            if token not in inputs:
                raise self.error(line, f"rule: unknown input variable {token!r}; inputs: {', '.join(inputs)}")
            var = inputs[token]
            if i + 1 >= len(body) or body[i + 1] != "is":
                raise self.error(line, f"rule: expected 'is' after '{token}'")
            i += 2
            hedges = []
            while i < len(body) and body[i] in _HEDGES:
                hedges.append(body[i])
                i += 1
            if hedges not in ([], ["not"]):
                raise self.error(line, f"rule: hedge '{' '.join(hedges)}' on '{token}' is not supported; allowed: "
                                       "none, or a single 'not'")
            if i >= len(body):
                raise self.error(line, f"rule: no term after '{token} is'")
            term = body[i]
            if term not in var.term_names:
                raise self.error(line, f"rule: unknown term {term!r} of '{token}'; terms: {', '.join(var.term_names)}")
            antecedent.append((token, term))
            negated.append(bool(hedges))
            expect_literal, i = False, i + 1
        if expect_literal or depth:
            raise self.error(line, "rule: incomplete antecedent" if expect_literal else "rule: unbalanced '('")
        return antecedent, negated, connectives

    def consequent(self, line: int, rest: list[str], output: Variable) -> str:
        if "and" in rest:
            raise self.error(line, "rule: several conclusions ('and' after 'then') are not supported; allowed: one "
                                   "'output is term'")
        if len(rest) >= 2 and rest[0] == output.name and rest[1] == "is" and any(t in _HEDGES for t in rest[2:]):
            raise self.error(line, f"rule: hedge in the consequent ({' '.join(rest[2:-1])}) is not supported; "
                                   "allowed: 'then output is term'")
        if len(rest) != 3 or rest[1] != "is":
            raise self.error(line, f"rule: expected 'then {output.name} is term', got {' '.join(rest)!r}")
        if rest[0] != output.name:
            raise self.error(line, f"rule: the conclusion must be on the output variable '{output.name}', got "
                                   f"{rest[0]!r}")
        if rest[2] not in output.term_names:
            raise self.error(line, f"rule: unknown term {rest[2]!r} of '{output.name}'; terms: "
                                   f"{', '.join(output.term_names)}")
        return rest[2]

    # -- engine -------------------------------------------------------------------------------------------------

    def system(self, text: str) -> MamdaniSystem:
        blocks = self.blocks(text)
        by_kind: dict[str, list[_Block]] = {k: [b for b in blocks if b.kind == k] for k in _BLOCKS}
        for kind in ("Engine", "OutputVariable", "RuleBlock"):
            if len(by_kind[kind]) > 1:
                second = by_kind[kind][1]
                what = {"Engine": "several engines", "OutputVariable": "several output variables (the toolkit's "
                        "systems have one output; write one file per output)",
                        "RuleBlock": "several rule blocks; allowed: one (merge them)"}[kind]
                raise self.error(second.line, f"{kind} '{second.name}': {what}")
        if not by_kind["Engine"]:
            raise self.error(1, "no 'Engine: name' line")
        engine = by_kind["Engine"][0]
        name = self.identifier(engine.line, engine.name, "Engine name")
        if not by_kind["InputVariable"]:
            raise self.error(None, "no InputVariable")
        if not by_kind["OutputVariable"]:
            raise self.error(None, "no OutputVariable")
        if not by_kind["RuleBlock"]:
            raise self.error(None, "no RuleBlock")
        inputs: dict[str, Variable] = {}
        for block in by_kind["InputVariable"]:
            var = self.variable(block)
            if var.name in inputs:
                raise self.error(block.line, f"InputVariable '{var.name}' defined twice")
            inputs[var.name] = var
        out_block = by_kind["OutputVariable"][0]
        output, fallback, aggregation, defuzzifier = self.output(out_block)
        if output.name in inputs:
            raise self.error(out_block.line, f"OutputVariable '{output.name}' has an input's name")
        rb = by_kind["RuleBlock"][0]
        line, enabled = self.boolean(rb, "enabled", True)
        if not enabled:
            raise self.error(line, "RuleBlock: enabled: false is not supported (no rule would fire); allowed: true")
        activation = rb.one("activation")
        if activation is not None and activation[1] not in ("", "none", "General"):
            cls = activation[1].split()[0]
            kind = "fuzzylite's, but not the toolkit's" if cls in _ACTIVATIONS else "unknown"
            raise self.error(activation[0], f"activation {activation[1]} is {kind}; allowed: General (every rule)")
        rules = [self.rule(n, v, inputs, output) for n, v in rb.many("rule")]
        if not rules:
            raise self.error(rb.line, "RuleBlock has no rules")
        uses_and = any(r.connective == "and" and len(r.antecedent) > 1 for r in rules)
        uses_or = any(r.connective == "or" and len(r.antecedent) > 1 for r in rules)
        conj = self.named(rb, "conjunction", _AND, _TNORMS, required=uses_and)
        disj = self.named(rb, "disjunction", _OR, _SNORMS, required=uses_or)
        impl = self.named(rb, "implication", _IMPLICATION, _TNORMS)
        try:
            return MamdaniSystem(name, tuple(inputs.values()), output, tuple(rules), fallback,
                                 and_method=_AND[conj] if conj else "min", or_method=_OR[disj] if disj else "max",
                                 implication=_IMPLICATION[impl], aggregation=aggregation,  # type: ignore[index]
                                 defuzzifier=defuzzifier, evaluation="fuzzylite")
        except ToolkitValueError as exc:
            raise self.error(engine.line, str(exc)) from None


def read_fll(text: str, *, source: str = "<fll>") -> MamdaniSystem:
    """The :class:`~toolkit.fuzzy.system.MamdaniSystem` (``evaluation="fuzzylite"``) described by the FLL ``text``.

    Raises :class:`~toolkit.core.errors.ToolkitValueError` ``"<source>:<line>: ..."`` for anything the toolkit cannot
    express exactly (the module docstring lists the mapping and the deviations)."""
    if not isinstance(text, str):
        raise ToolkitValueError(f"{source}: FLL text must be a str, got {type(text).__name__}")
    return _Reader(source).system(strip_bom(text))


def load_fll(path: str | os.PathLike[str]) -> MamdaniSystem:
    """:func:`read_fll` of the UTF-8 file ``path`` (errors name the file and line)."""
    return read_fll(read_text(path), source=str(path))


# ----------------------------------------------------------------------------------------------------------------
# Writing


def _num(x: float) -> str:
    return repr(float(x))


def _fll_name(name: str, what: str) -> str:
    if not _IDENTIFIER.match(name) or name in _KEYWORDS:
        raise ToolkitValueError(f"{what} {name!r} cannot be written to FLL: names must be identifiers (a letter, then "
                                f"letters, digits or '_') other than the rule keywords {', '.join(sorted(_KEYWORDS))}")
    return name


def _term_line(term: Term, variable: str) -> str:
    name = _fll_name(term.name, f"term of '{variable}'")
    mf = term.mf
    if isinstance(mf, Tri):
        return f"term: {name} Triangle {_num(mf.a)} {_num(mf.b)} {_num(mf.c)}"
    if isinstance(mf, Trap):
        return f"term: {name} Trapezoid {_num(mf.a)} {_num(mf.b)} {_num(mf.c)} {_num(mf.d)}"
    if isinstance(mf, PiecewiseLinear):
        pairs = " ".join(f"{_num(x)} {_num(y)}" for x, y in zip(mf.xs, mf.ys, strict=True))
        return f"term: {name} Discrete {pairs}"
    if isinstance(mf, Curve):
        cls, order = _CURVE_TO_FLL[mf.kind]
        p = mf.params
        if (mf.kind in ("smf", "zmf", "pimf") and not p[0] < p[1]) or (mf.kind == "pimf" and not p[2] < p[3]):
            raise ToolkitValueError(f"term '{term.name}' of '{variable}': {mf.kind} {tuple(map(_num, p))} is a step "
                                    f"(MATLAB's {mf.kind} for a >= b), which fuzzylite's {cls} computes differently "
                                    "(a step at the start, not at the midpoint); FLL cannot hold it")
        return f"term: {name} {cls} {' '.join(_num(p[j]) for j in order)}"
    raise ToolkitValueError(f"term '{term.name}' of '{variable}': {type(mf).__name__} has no FLL form")


def _rule_line(rule: Rule, output: str) -> str:
    negated = rule.negated or (False,) * len(rule.antecedent)
    literals = [f"{v} is {'not ' if n else ''}{t}" for (v, t), n in zip(rule.antecedent, negated, strict=True)]
    text = f"rule: if {f' {rule.connective} '.join(literals)} then {output} is {rule.consequent}"
    return text + (f" with {_num(rule.weight)}" if rule.weight != 1.0 else "")


def _inverse(mapping: dict[str, str], value: str, what: str) -> str:
    for k, v in mapping.items():
        if v == value:
            return k
    raise ToolkitValueError(f"{what} {value!r} has no fuzzylite equivalent; allowed: {', '.join(mapping.values())}")


def write_fll(system: MamdaniSystem) -> str:
    """The FLL text of ``system``, which must have ``evaluation="fuzzylite"`` (see the module docstring: pyfuzzylite
    evaluates the text as the toolkit evaluates the system, inputs outside their ranges included)."""
    if not isinstance(system, MamdaniSystem):
        raise ToolkitValueError(f"write_fll: expected a MamdaniSystem, got {type(system).__name__}")
    if system.evaluation != "fuzzylite":
        raise ToolkitValueError(
            f"MamdaniSystem '{system.name}': evaluation {system.evaluation!r} is not fuzzylite's, so fuzzylite would "
            "compute other outputs from the FLL file; export dataclasses.replace(system, evaluation='fuzzylite') "
            "(its midpoint-sampled outputs are what the file means)")
    _fll_name(system.name, "MamdaniSystem name")
    out = system.output
    lines = [f"Engine: {system.name}"]
    for var in system.inputs:
        lines += [f"InputVariable: {_fll_name(var.name, 'input variable')}", "  enabled: true",
                  f"  range: {_num(var.universe_min)} {_num(var.universe_max)}",
                  "  lock-range: true"]  # the toolkit clips every crisp input to its range
        lines += [f"  {_term_line(t, var.name)}" for t in var.terms]
    resolution = out.samples if out.samples is not None else DEFAULT_POINTS["fuzzylite"]
    lines += [f"OutputVariable: {_fll_name(out.name, 'output variable')}", "  enabled: true",
              f"  range: {_num(out.universe_min)} {_num(out.universe_max)}", "  lock-range: false",
              f"  aggregation: {_inverse(_AGGREGATION, system.aggregation, 'aggregation')}",
              f"  defuzzifier: {_inverse(_DEFUZZIFIER, system.defuzzifier, 'defuzzifier')} {resolution}",
              f"  default: {_num(system.fallback)}", "  lock-previous: false"]
    lines += [f"  {_term_line(t, out.name)}" for t in out.terms]
    lines += ["RuleBlock: rules", "  enabled: true",
              f"  conjunction: {_inverse(_AND, system.and_method, 'and_method')}",
              f"  disjunction: {_inverse(_OR, system.or_method, 'or_method')}",
              f"  implication: {_inverse(_IMPLICATION, system.implication, 'implication')}",
              "  activation: General"]
    lines += [f"  {_rule_line(r, out.name)}" for r in system.rules]
    return "\n".join(lines) + "\n"


def save_fll(system: MamdaniSystem, path: str | os.PathLike[str]) -> None:
    """Write :func:`write_fll` of ``system`` to ``path`` (atomically)."""
    from toolkit.core.atomic import write_atomic

    write_atomic(path, write_fll(system))
