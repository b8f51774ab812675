"""A claim as declared (:class:`Claim`), and its region: alternatives of a union, and what was judged.

A :class:`Claim` records what is asserted, where, and how it was shown, not whether it holds.  A region given as a
union (``sympy.Or``, or a :class:`Union` that the judge replays) is multiplied out into alternatives
(:func:`_alternatives`), each a conjunction of relations on which the claim is made.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from toolkit.proof import kernel
from toolkit.proof.claims import SignKind
from toolkit.proof.document.registry import _Malformed


@dataclass(frozen=True)
class Claim:
    """A labelled claim as declared: what is asserted, not yet whether it holds."""

    id: str
    label: str
    kind: str
    file: str
    line: int
    lhs: sp.Expr | sp.Matrix | None
    rhs: sp.Expr | sp.Matrix | None = None
    sign: SignKind | None = None
    states: tuple[sp.Symbol, ...] = ()
    #: For a derivative claim: the derivative by the chain rule (also available to later claims as ``.value``).
    value: sp.Expr | None = None
    V: sp.Expr | None = None
    dynamics: tuple[tuple[sp.Expr, sp.Expr], ...] = ()
    #: For a printed-equation check: the paper's equation number, its proposed correction and a note.
    equation: str | None = None
    correction: sp.Expr | sp.Matrix | None = None
    note: str = ""
    own: bool = True
    expect: str = "verified"
    #: Why the claim could not be stated (undeclared symbol, matrix for a scalar, ...): it ends as an error.
    error: str | None = None
    #: The two sides as the user wrote them (unevaluated matrix expressions such as A^T P + P A), for display.
    shown: tuple = ()
    #: Region constraints of this claim (relations on the states, ``region=``).
    region: tuple = ()
    #: A region that is a union (``sympy.Or``): its alternatives, each a tuple of constraints like ``region``; the
    #: claim is made on each (``region`` is then empty).
    union: tuple = ()
    #: For a printed-equation check: the equation verbatim as the paper prints it (LaTeX, the paper's notation).
    as_printed: str | None = None
    #: Display-only substitutions (expression, paper symbol) of this claim, applied after the proof's.
    notation: tuple = ()
    #: Ranges (symbol, (lo, hi)) for this claim's erratum example, over the proof's :meth:`Proof.example_ranges`.
    ranges: tuple = ()
    #: For a printed-equation check, how an erratum is counted (display only: the verdict never reads them):
    #: what the transcription restored from the source text (dots lost in recovering it: no error of the paper),
    #: the equation whose error this one repeats (an erratum inherited, counted once, at its origin), and the
    #: reading under which the printed equation holds (an inconsistency between readings, not an erratum).
    transcription: str = ""
    inherits: str = ""
    reading: str = ""


_KINDS = ("verified", "refuted")


#: The most alternatives a region may expand to (``Or`` of ``And`` multiplied out).
MAX_ALTERNATIVES = 16


class Union(tuple):
    """A region given as its alternatives, each a sequence of relations (what the judge replays for ``Or``)."""


def _alternatives(region: object) -> list[list]:
    """``region`` as a union of conjunctions: a list of alternatives, each a list of relations (``Or`` multiplied
    out over ``And`` and lists; at most :data:`MAX_ALTERNATIVES`)."""
    if isinstance(region, Union):
        out = [list(a) for a in region]
    elif isinstance(region, sp.Or):
        out = [alt for arg in region.args for alt in _alternatives(arg)]
    elif isinstance(region, (sp.And, list, tuple)) and not isinstance(region, kernel.Constraint):
        out = [[]]
        for part in (region.args if isinstance(region, sp.And) else region):
            out = [a + b for a in out for b in _alternatives(part)]
            if len(out) > MAX_ALTERNATIVES:
                break
    else:
        out = [[region]]
    if len(out) > MAX_ALTERNATIVES:
        raise _Malformed(f"the region is a union of more than {MAX_ALTERNATIVES} parts: state the claim on fewer")
    return out


def _judged(claim: Claim) -> str | None:
    """What was judged, in SymPy's notation (the JSON's ``judged``): the sides, the function, or V and its rates."""
    try:
        if claim.kind in ("identity", "printed"):
            return f"{claim.lhs} = {claim.rhs}"
        if claim.kind == "sign":
            return f"{claim.lhs} is {claim.sign.value} in ({', '.join(map(str, claim.states))})"
        if claim.kind == "derivative":
            rates = ", ".join(f"d{a}/dt = {r}" for a, r in claim.dynamics)
            return f"V = {claim.V}; along {rates or 'no rates'}: dV/dt = {claim.rhs}"
    except Exception:  # a display aid
        return None
    return None
