"""A proof (or derivation) as a document: declarations, prose, displayed equations and labelled claims.

A proof file builds one or more :class:`Proof` objects; the checker (``fabc check``) evaluates their claims and
writes the document as Markdown beside the file.  Example (the shape of ``derivations/kanayama_1990.py``)::

    pf = Proof("Kanayama tracking controller")
    ex, ey, eth = pf.states("e_x e_y e_theta", bounds={"e_theta": (-pi, pi)})
    vr, wr = pf.inputs("v_r omega_r", positive=("v_r",))
    Kx, Ky, Kth = pf.parameters("K_x K_y K_theta")          # positive by default
    V = (ex**2 + ey**2) / 2 + (1 - cos(eth)) / Ky
    pf.sign("V is positive definite", V, "positive definite")
    dV = pf.derivative("dV/dt along the closed loop", V, {ex: ..., ey: ..., eth: ...}, equals=...)
    pf.sign("dV/dt <= 0", dV.value, "negative semidefinite")

What each claim means is :mod:`toolkit.proof.semantics`; what may be reported as verified is decided by
:mod:`toolkit.proof.kernel` alone.  This package builds the kernel's goals from the declarations and rejects
malformed claims with a message naming the symbol and the claim; such a claim ends as an ``error`` while the
file's other claims are still checked.

Modules
-------
:class:`Proof` is defined here, from parts that each hold one concern (mixins), and every name of this package is
importable from here:

* :mod:`~toolkit.proof.document.registry`: the registry of a proof file's process (:func:`collect`), the site of
  each call, :class:`ProofError`;
* :mod:`~toolkit.proof.document.claim`: :class:`Claim`, and regions given as unions;
* :mod:`~toolkit.proof.document.declarations`: states, inputs, parameters, assumptions, prose;
* :mod:`~toolkit.proof.document.claiming`: the claims and their hygiene, the paper's notation;
* :mod:`~toolkit.proof.document.checking`: the kernel's goals and the verdicts (:meth:`Proof.check`);
* :mod:`~toolkit.proof.document.errata`: the errata of printed equations (:func:`residual`, :func:`paper_form`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from toolkit.proof import kernel
from toolkit.proof.claims import ClaimResult, Erratum
from toolkit.proof.document.checking import CLAIM_BUDGET_S, Checking
from toolkit.proof.document.claim import MAX_ALTERNATIVES, Claim, Union
from toolkit.proof.document.claiming import Claims
from toolkit.proof.document.declarations import Declarations
from toolkit.proof.document.errata import Errata, paper_form, residual
from toolkit.proof.document.registry import _REGISTRY as _REGISTRY
from toolkit.proof.document.registry import _SITE as _SITE
from toolkit.proof.document.registry import STRAYS_ENV, ProofError, _caller, _register, collect, stop_collecting
from toolkit.proof.domain import Declared

__all__ = ["CLAIM_BUDGET_S", "MAX_ALTERNATIVES", "STRAYS_ENV", "Claim", "Proof", "ProofError", "Union", "collect",
           "paper_form", "residual", "stop_collecting"]


@dataclass
class Proof(Declarations, Claims, Checking, Errata):
    """A sequence of labelled claims over declared states, inputs and parameters.

    Parameters
    ----------
    title
        Heading of the written document.
    paper_section
        Where in the paper this part lives (shown under the title).

    Examples
    --------
    >>> import sympy as sp
    >>> pf = Proof("a Lyapunov function", "an example")
    >>> x, y = pf.states("x y")
    >>> k, = pf.parameters("k")
    >>> V = (x**2 + y**2) / 2
    >>> _ = pf.sign("V is positive definite", V, "positive definite")
    >>> _ = pf.derivative("dV/dt along x' = -k x, y' = -k y", V, {x: -k * x, y: -k * y}, equals=-k * (x**2 + y**2))
    >>> _ = pf.identity("a false identity", (x + y)**2, x**2 + y**2, expect="refuted")
    >>> [r.status.value for r in pf.check()]
    ['verified', 'verified', 'refuted']
    """

    title: str
    paper_section: str = ""
    blocks: list[tuple[str, object]] = field(default_factory=list)
    declared: dict[sp.Expr, Declared] = field(default_factory=dict)
    claims: list[Claim] = field(default_factory=list)
    results: dict[str, ClaimResult] = field(default_factory=dict)
    errata: list[Erratum] = field(default_factory=list)
    #: Claim ids already used in this file (shared by every Proof of one file, so ids are unique across them).
    used_ids: set[str] = field(default_factory=set)
    #: Relations on the non-state symbols (:meth:`assume`), in every claim of this proof.
    assumptions: list[kernel.Constraint] = field(default_factory=list)
    #: Symbolic state bounds, as region constraints of the state they bound.
    bound_constraints: dict[sp.Expr, list[kernel.Constraint]] = field(default_factory=dict)
    #: Display-only substitutions into the paper's notation (:meth:`notation`): never part of a verdict.
    display_notation: dict[sp.Expr, sp.Expr] = field(default_factory=dict)
    #: Ranges for the errata's example points (:meth:`example_ranges`), by symbol.
    example_bounds: dict[sp.Expr, tuple[sp.Expr, sp.Expr]] = field(default_factory=dict)
    #: The erratum of each printed claim that ended as one, by claim id (filled by :meth:`check`).
    erratum_of: dict[str, Erratum] = field(default_factory=dict)

    #: Every declaration as it was made: (symbol, role, sign, lower, upper, file, line), in order; what the judge
    #: replays (:mod:`toolkit.proof.statement`).
    declarations: list[tuple] = field(default_factory=list)
    #: The site (file, line) of each assumption, beside :attr:`assumptions`.
    assumption_sites: list[tuple[str, int]] = field(default_factory=list)
    #: Where this Proof was made (file, line).
    site: tuple[str, int] = ("", 0)
    #: A fingerprint of each claim as it was made, by id: a claim changed afterwards is shown so.
    fingerprints: dict[str, str] = field(default_factory=dict)

    def __new__(cls, *args: object, **kwargs: object) -> Proof:
        # registered as soon as it exists, even when a subclass's own __post_init__ (or __init__) never calls
        # Proof's; __post_init__ registers again (a no-op) and shares the file's claim ids
        obj = super().__new__(cls)
        _register(obj)
        return obj

    def __post_init__(self) -> None:
        self.site = _caller()
        _register(self)

    def __setstate__(self, state: dict) -> None:
        # copy.copy, copy.deepcopy and pickle all rebuild a Proof through here, never through __init__: the copy is
        # registered like any Proof made in the file, so that its claims are checked too
        self.__dict__.update(state)
        _register(self)

