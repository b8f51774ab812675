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
:mod:`toolkit.proof.kernel` alone.  This module builds the kernel's goals from the declarations and rejects
malformed claims with a message naming the symbol and the claim; such a claim ends as an ``error`` while the
file's other claims are still checked.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import random
import re
import sys
import threading
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import sympy as sp

from toolkit.core.errors import ToolkitError, ToolkitTypeError, ToolkitValueError
from toolkit.proof import certificates as cert
from toolkit.proof import decide, kernel
from toolkit.proof.claimdata import fingerprint
from toolkit.proof.claims import ClaimResult, Erratum, SignKind, Status
from toolkit.proof.domain import Declared, Role, exact, exact_bound
from toolkit.proof.domain import as_sympy as _sym
from toolkit.proof.semantics import statement
from toolkit.symbolic.trig import trig_normal_form
from toolkit.symbolic.variables import t

#: The one registry of the process that runs a proof file (set by :func:`collect` in that process only): every
#: Proof made there, in any thread, executor, function or class, or copied (``copy``, ``deepcopy``, pickle), is
#: registered, whatever name it is bound to.  A module-level object rather than a context variable, because a new
#: thread starts with an empty context and its Proofs would be lost.
_REGISTRY: list[_Registry] = []

#: The environment variable naming the file where a Proof made in another process (a fork or a spawned child of
#: the proof file's process, which cannot be collected) leaves its site, so that the file ends as an error.
STRAYS_ENV = "FABC_PROOF_STRAYS"

#: While the judge replays a statement: the file and line the claim or declaration was stated at.
_SITE: contextvars.ContextVar[tuple[str, int] | None] = contextvars.ContextVar("proof_site", default=None)

#: Seconds a decision procedure may spend on one claim before it is left inconclusive.
CLAIM_BUDGET_S = 30.0


class ProofError(ToolkitError, ValueError):
    """A malformed proof: names the file, the line and the claim."""

    def __init__(self, message: str, file: str, line: int, claim: str | None = None):
        where = f"{file}:{line}"
        what = f" (claim '{claim}')" if claim else ""
        super().__init__(f"{where}{what}: {message}")
        self.file, self.line, self.claim, self.reason = file, line, claim, message


class _Malformed(Exception):
    """A claim that cannot be stated (raised while building it; recorded as the claim's error)."""


class _Registry:
    """The Proofs of one proof file's process, in the order they were made."""

    def __init__(self) -> None:
        self.pid = os.getpid()
        self.lock = threading.Lock()
        self.proofs: list[Proof] = []


def _register(proof: Proof) -> None:
    """Register ``proof`` with the registry of this process; one made in another process leaves its site in the
    strays file (:data:`STRAYS_ENV`), since it can never reach the judge."""
    registry = _REGISTRY[0] if _REGISTRY else None
    if registry is not None and registry.pid == os.getpid():
        with registry.lock:
            if not any(p is proof for p in registry.proofs):
                if registry.proofs:
                    proof.used_ids = registry.proofs[0].used_ids
                registry.proofs.append(proof)
        return
    strays = os.environ.get(STRAYS_ENV)
    if strays:
        file, line = _caller()
        with contextlib.suppress(OSError), open(strays, "a", encoding="utf-8") as fh:
            fh.write(f"{file}:{line}\n")


def _caller() -> tuple[str, int]:
    """File and line of the first frame outside this package: the proof file's line that made the call (while the
    judge replays a statement, the site the statement gives)."""
    site = _SITE.get()
    if site is not None:
        return site
    here = Path(__file__).resolve().parent
    frame = sys._getframe(1)
    while frame is not None and (Path(frame.f_code.co_filename).resolve().parent == here
                                 # the __init__ that dataclasses generates for Proof, which calls __post_init__
                                 or (frame.f_code.co_filename == "<string>" and frame.f_code.co_name == "__init__"
                                     and isinstance(frame.f_locals.get("self"), Proof))):
        frame = frame.f_back
    if frame is None:  # pragma: no cover
        return "<unknown>", 0
    return frame.f_code.co_filename, frame.f_lineno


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


_KINDS = ("verified", "refuted")


@dataclass
class Proof:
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

    # ------------------------------------------------------------------ declarations
    def _declare(self, items, role: Role, bounds: Mapping[str, tuple] | None, sign: str,
                 time_varying: bool = False) -> tuple:
        file, line = _caller()
        if not self.site[0]:  # a subclass that skipped __post_init__: where it was first used
            self.site = (file, line)
        _register(self)
        bounds = dict(bounds or {})
        out = []
        for item in self._items(items):
            sym = self._symbol(item, role, sign, time_varying, file, line)
            name = str(sym.func) if isinstance(sym, sp.core.function.AppliedUndef) else str(sym)
            for other in self.declarations:
                other_name = str(other[0].func) if isinstance(other[0], sp.core.function.AppliedUndef) \
                    else str(other[0])
                if other_name == name:
                    # whatever the assumptions: a second declaration would rebind the claims made before it
                    raise ProofError(f"'{name}' is declared twice in this proof: first at {other[5]}:{other[6]}, "
                                     f"again here; declare each name once", file, line)
            lo, hi = bounds.pop(name, (None, None))
            given = (lo, hi)
            symbolic = []
            try:
                if lo is not None and exact(lo).free_symbols:
                    if role is not Role.STATE:
                        raise ToolkitValueError(f"bound {lo} of '{name}' is symbolic: state it with assume()")
                    symbolic.append(kernel.Constraint(sym - exact(lo), True, "region"))
                    lo = None
                if hi is not None and exact(hi).free_symbols:
                    if role is not Role.STATE:
                        raise ToolkitValueError(f"bound {hi} of '{name}' is symbolic: state it with assume()")
                    symbolic.append(kernel.Constraint(exact(hi) - sym, True, "region"))
                    hi = None
                lo, hi = exact_bound(lo, name) if lo is not None else None, \
                    exact_bound(hi, name) if hi is not None else None
            except (ValueError, TypeError, sp.SympifyError) as exc:
                raise ProofError(str(exc), file, line) from None
            if symbolic:
                self.bound_constraints[sym] = symbolic
            if lo is not None and hi is not None and not (hi - lo).is_positive:
                raise ProofError(f"bounds of '{name}' are empty: ({lo}, {hi})", file, line)
            if sign == "positive" and hi is not None and not hi.is_positive:
                raise ProofError(f"'{name}' is positive but its upper bound is {hi}", file, line)
            self.declared[sym] = Declared(sym, role, sign, lo, hi)
            self.declarations.append((sym, role.value, sign, *(None if g is None else exact(g) for g in given),
                                      file, line))
            out.append(sym)
        if bounds:
            raise ProofError(f"bounds given for names not declared here: {sorted(bounds)}", file, line)
        return tuple(out)

    @staticmethod
    def _symbol(item, role: Role, sign: str, time_varying: bool, file: str, line: int) -> sp.Expr:
        if isinstance(item, str):
            # any identifier, Unicode letters included (theta or θ, ε_1)
            if not item.isidentifier():
                raise ProofError(f"'{item}' is not a valid symbol name", file, line)
            kw = {"positive": True} if sign == "positive" else {"real": True}
            return sp.Function(item, **kw)(t) if time_varying else sp.Symbol(item, **kw)
        kw = {"positive": True} if sign == "positive" else {"real": True}
        need = "positive" if sign == "positive" else "real, with no other assumption"
        if isinstance(item, sp.Symbol):
            if role is Role.STATE and item.assumptions0 != sp.Symbol("_", real=True).assumptions0:
                raise ProofError(f"state '{item}' carries assumptions {item.assumptions0}; states are real with no "
                                 "sign or integer assumption: restrict them with bounds instead", file, line)
            if item.assumptions0 != sp.Symbol("_", **kw).assumptions0:
                raise ProofError(f"symbol '{item}' has assumptions {item.assumptions0} but is declared {need} "
                                 "(SymPy would simplify with them; give the name as a string)", file, line)
            return item
        if isinstance(item, sp.core.function.AppliedUndef):
            if item.args != (t,):
                raise ProofError(f"'{item}' must be a function of t alone", file, line)
            if role is Role.STATE:
                raise ProofError(f"state '{item}' must be a symbol, not a function of time", file, line)
            if item.assumptions0 != sp.Function("_", **kw)(t).assumptions0:
                raise ProofError(f"function '{item}' has assumptions {item.assumptions0} but is declared {need}",
                                 file, line)
            return item
        raise ProofError(f"cannot declare {item!r}: give a name or a SymPy symbol", file, line)

    @staticmethod
    def _items(items) -> list:
        flat: list = []
        for item in items:
            if isinstance(item, str):
                flat.extend(item.replace(",", " ").split())
            elif isinstance(item, Iterable) and not isinstance(item, sp.Basic):
                flat.extend(item)
            else:
                flat.append(item)
        return flat

    def states(self, *items, bounds: Mapping[str, tuple] | None = None) -> tuple:
        """Declare the states (real); ``bounds`` restricts some to an open interval, e.g. ``(-pi, pi)``
        (exact numbers; floats are taken at their exact binary value; ``sympy.oo`` for none)."""
        return self._declare(items, Role.STATE, bounds, "real")

    def inputs(self, *items, positive: Sequence[str] = (), bounds: Mapping[str, tuple] | None = None) -> tuple:
        """Declare exogenous inputs, functions of time: real, or > 0 for those named in ``positive``.

        In a derivative claim an input that V depends on needs its rate in ``dynamics``.
        """
        out = []
        bounds = dict(bounds or {})
        for item in self._items(items):
            name = item if isinstance(item, str) else str(getattr(item, "func", item))
            pos = name in positive or (isinstance(item, sp.Basic) and bool(item.is_positive))
            b = {name: bounds.pop(name)} if name in bounds else None
            out.extend(self._declare([item], Role.INPUT, b, "positive" if pos else "real"))
        if bounds:
            file, line = _caller()
            raise ProofError(f"bounds given for names not declared here: {sorted(bounds)}", file, line)
        return tuple(out)

    def parameters(self, *items, positive: bool = True, bounds: Mapping[str, tuple] | None = None) -> tuple:
        """Declare constant parameters: positive unless ``positive=False`` (then real), optionally bounded."""
        return self._declare(items, Role.PARAMETER, bounds, "positive" if positive else "real")

    def time_varying(self, *items, positive: bool = True, bounds: Mapping[str, tuple] | None = None) -> tuple:
        """Declare time-varying parameters ``k(t)`` (e.g. fuzzy-tuned gains): positive unless ``positive=False``
        (then real).  In a derivative claim their rates ``dk/dt`` are arbitrary reals unless ``dynamics`` gives
        them."""
        return self._declare(items, Role.TIME_VARYING, bounds, "positive" if positive else "real",
                             time_varying=True)

    def assume(self, *relations) -> None:
        """Assume relations on the non-state symbols, e.g. ``pf.assume(k > 1)`` or ``pf.assume(Kp > m*g*l)``.

        Every claim of this proof then quantifies only over the values that satisfy them (and the statement says
        so); ``<``, ``<=``, ``>``, ``>=`` and ``sympy.And`` of these are accepted.  For states, use ``region=``.
        """
        file, line = _caller()
        for c in self._relations(relations, "assumption", file, line):
            bad = [str(s) for s in c.expr.free_symbols if s in self.declared
                   and self.declared[s].role is Role.STATE]
            if bad:
                raise ProofError(f"assumption {c.expr} > 0 involves the state(s) {', '.join(bad)}: give a region= on "
                                 "the claim instead", file, line)
            try:
                self._check_expr(c.expr, "the assumption")
            except _Malformed as exc:
                raise ProofError(str(exc), file, line) from None
            self.assumptions.append(c)
            self.assumption_sites.append((file, line))

    @staticmethod
    def _relations(relations, kind: str, file: str, line: int) -> list[kernel.Constraint]:
        out = []
        flat = []
        for r in relations:
            if isinstance(r, (list, tuple)):
                flat.extend(r)
            elif isinstance(r, sp.And):
                flat.extend(r.args)
            else:
                flat.append(r)
        for r in flat:
            if isinstance(r, kernel.Constraint):  # a relation already in the kernel's form (``expr > 0``)
                try:
                    expr = exact(r.expr)
                except (sp.SympifyError, TypeError) as exc:
                    raise ProofError(f"a {kind} must be a relation: {exc}", file, line) from None
                if isinstance(expr, sp.MatrixBase) or not isinstance(expr, sp.Expr):
                    raise ProofError(f"a {kind} must be a scalar relation", file, line)
                out.append(kernel.Constraint(expr, bool(r.strict), kind))
                continue
            if r is sp.true or r is True:
                raise ProofError(f"the {kind} is always true (SymPy evaluated it): nothing to assume", file, line)
            if r is sp.false or r is False:
                raise ProofError(f"the {kind} is always false: nothing satisfies it", file, line)
            if not isinstance(r, (sp.StrictGreaterThan, sp.GreaterThan, sp.StrictLessThan, sp.LessThan)):
                raise ProofError(f"a {kind} must be a relation <, <=, > or >= (not {r!r})", file, line)
            lhs, rhs = exact(r.lhs), exact(r.rhs)
            expr = lhs - rhs if isinstance(r, (sp.StrictGreaterThan, sp.GreaterThan)) else rhs - lhs
            out.append(kernel.Constraint(expr, isinstance(r, (sp.StrictGreaterThan, sp.StrictLessThan)), kind))
        return out

    # ------------------------------------------------------------------ prose
    def text(self, markdown: str) -> None:
        """A paragraph of the document (Markdown; ``$...$`` for inline mathematics)."""
        self.blocks.append(("text", markdown.strip()))

    def equation(self, lhs: sp.Basic | str, rhs: sp.Basic | None = None, *, tag: str | None = None) -> None:
        """A displayed equation ``lhs = rhs`` (or a single expression), optionally tagged like ``(13)``."""
        self.blocks.append(("equation", (lhs, rhs, tag)))

    # ------------------------------------------------------------------ claims
    def _new_id(self, label: str, given: str | None) -> str:
        cid = given or re.sub(r"[^a-z0-9]+", "-", label.lower()).strip("-")[:60] or "claim"
        base, k = cid, 2
        while cid in self.used_ids:
            cid, k = f"{base}-{k}", k + 1
        self.used_ids.add(cid)
        return cid

    def _claim(self, file: str, line: int, **kw) -> Claim:
        _register(self)  # a Proof that states a claim is checked, however it was made
        label = kw["label"]
        expect = kw.pop("expect", "verified")
        cid = self._new_id(label, kw.pop("id", None))
        build = kw.pop("build", None)
        region = kw.pop("region", None)
        error = None
        if expect not in _KINDS:
            error = f"expect must be one of {list(_KINDS)}, not {expect!r}"
        else:
            try:
                if region is not None:
                    alternatives = []
                    for alternative in _alternatives(region):
                        try:
                            parsed = self._relations(alternative, "region", file, line)
                        except ProofError as exc:
                            raise _Malformed(exc.reason) from None
                        for c in parsed:
                            self._check_expr(c.expr, "the region")
                            if not any(s in self.declared and self.declared[s].role is Role.STATE
                                       for s in c.expr.free_symbols):
                                raise _Malformed(f"the region {c.expr} > 0 involves no state: state it with "
                                                 "assume()")
                        alternatives.append(tuple(parsed))
                    if len(alternatives) == 1:
                        kw["region"] = alternatives[0]
                    else:
                        kw["union"] = tuple(alternatives)
                if build is not None:
                    kw.update(build())
                self._hygiene(kw)
            except _Malformed as exc:
                error = str(exc)
        claim = Claim(id=cid, file=file, line=line, expect=expect, error=error, **kw)
        self.claims.append(claim)
        self.blocks.append(("claim", claim))
        if _REGISTRY:  # in the proof file's process: remember the claim as made, to show a later change
            self.fingerprints[cid] = fingerprint(claim)
        return claim

    def stated_error(self, file: str, line: int, kind: str, label: str, id: str | None, expect: str,
                     message: str) -> Claim:
        """A claim that could not be stated as data (the judge's replay): it ends as an error with ``message``."""
        claim = Claim(id=self._new_id(label, id), label=label, kind=kind, file=file, line=line, lhs=None,
                      expect=expect if expect in _KINDS else "verified", error=message, own=kind != "printed")
        self.claims.append(claim)
        self.blocks.append(("claim", claim))
        return claim

    # -- hygiene: every symbol declared, with the declared assumptions; no zoo/nan; scalars where scalars belong
    def _known(self) -> dict[str, Declared]:
        return {d.name: d for d in self.declared.values()}

    def _check_expr(self, e, what: str, *, allow_t: bool = False) -> None:
        if e is None:
            return
        for a in sp.preorder_traversal(e):
            if a in (sp.zoo, sp.nan, sp.oo, -sp.oo) or a is sp.I:
                raise _Malformed(f"{what} contains {a}")
        known = self._known()
        for f in sorted(e.atoms(sp.core.function.AppliedUndef), key=str):
            if f in self.declared:
                continue
            d = known.get(str(f.func))
            if d is not None:
                raise _Malformed(f"'{f}' in {what} has assumptions {f.func.__dict__.get('_kwargs', {})} or "
                                 f"arguments different from the declared {d.role.value} {d.symbol}")
            raise _Malformed(f"undeclared function of time '{f}' in {what}: declare it with inputs() or "
                             "time_varying()")
        atoms = {kernel.atom_symbol(f) for f in self.declared if isinstance(f, sp.core.function.AppliedUndef)}
        for s in sorted(kernel.atomize(e).free_symbols, key=str):
            if s in self.declared or s in atoms or str(s).startswith(("d/dt ", "d^")):
                continue
            if s == t and allow_t:
                continue
            d = known.get(str(s))
            if d is not None:
                raise _Malformed(f"symbol '{s}' in {what} has assumptions {s.assumptions0}, but '{s}' is declared "
                                 f"as a {d.role.value} ({d.sign}); use the declared symbol")
            hint = " (time: declare it with inputs(t) to quantify over it)" if s == t else ""
            raise _Malformed(f"undeclared symbol '{s}' in {what}{hint}: declare it with states(), inputs(), "
                             "parameters() or time_varying()")

    def _hygiene(self, kw: dict) -> None:
        kind = kw["kind"]
        for part in ("lhs", "rhs", "correction", "V"):
            if kw.get(part) is not None:
                kw[part] = exact(kw[part])
        if kind in ("sign", "derivative"):
            for part in ("lhs", "V", "rhs"):
                if isinstance(kw.get(part), sp.MatrixBase):
                    raise _Malformed(f"a matrix was given where a scalar expression is expected ({part})")
        if kind in ("identity", "printed") and kw["rhs"] is not None:
            lm, rm = isinstance(kw["lhs"], sp.MatrixBase), isinstance(kw["rhs"], sp.MatrixBase)
            if lm != rm:
                raise _Malformed("one side is a matrix and the other a scalar")
        for part in ("lhs", "rhs", "correction"):
            if kind != "derivative" or part != "lhs":
                # a derivative claim may involve time itself (V, the rates and dV/dt may depend on t)
                self._check_expr(kw.get(part), {"lhs": "the claim", "rhs": "the right-hand side",
                                                "correction": "the correction"}[part],
                                 allow_t=kind == "derivative")

    def identity(self, label: str, lhs: sp.Basic, rhs: sp.Basic, *, id: str | None = None,
                 expect: str = "verified", region=None) -> Claim:
        """Claim ``lhs == rhs`` identically (scalars or matrices), wherever both sides are defined.

        Parameters
        ----------
        label : str
            What the claim says, in words (the document's heading of the claim).
        lhs, rhs : sympy.Basic
            The two sides, in declared symbols only.
        id : str, optional
            A stable identifier (default: from the label).
        expect : {"verified", "refuted", "inconclusive"}
            The outcome the author expects; ``fabc check`` fails when a claim ends otherwise.
        region : relation or list of relations, optional
            Relations on the states; the claim is made on that region only.

        Returns
        -------
        Claim
            The declared claim (checked by :meth:`check`).

        Raises
        ------
        ProofError
            A symbol that is not declared, or an argument of the wrong kind (names the file and line).
        """
        file, line = _caller()
        return self._claim(file, line, label=label, kind="identity", lhs=_sym(lhs), rhs=_sym(rhs), id=id,
                           expect=expect, shown=(lhs, rhs), region=region)

    def sign(self, label: str, expr: sp.Basic, kind: str | SignKind, *, states: Sequence[sp.Symbol] | None = None,
             id: str | None = None, expect: str = "verified", region=None) -> Claim:
        """Claim that ``expr`` is positive/negative (semi)definite (or indefinite) in ``states``.

        ``states`` defaults to every declared state; all other symbols range over their declared domains (see
        :mod:`toolkit.proof.semantics` for the exact statement).  ``region``: relations on the states (a disk
        ``x**2 + y**2 < 2``, a sublevel set ``V < c``, or a list of them); the claim is then made on the region.
        """
        file, line = _caller()

        def build():
            try:
                sk = SignKind(kind)
            except ValueError:
                raise _Malformed(f"unknown sign kind '{kind}'; allowed: {[k.value for k in SignKind]}") from None
            sts = tuple(states) if states is not None else tuple(
                s for s, d in self.declared.items() if d.role is Role.STATE)
            for s in sts:
                d = self.declared.get(s)
                if d is None or d.role is not Role.STATE:
                    raise _Malformed(f"'{s}' is not a declared state")
            if len(set(sts)) != len(sts):
                raise _Malformed("a state is listed twice in states=")
            if not sts:
                raise _Malformed("a sign claim needs at least one state (declare them with states())")
            if sk.definite:
                for s in sts:
                    d = self.declared[s]
                    if (d.lower is not None and not d.lower.is_negative) or (
                            d.upper is not None and not d.upper.is_positive):
                        raise _Malformed(f"a definite claim needs the origin inside the bounds of '{s}'")
            return {"sign": sk, "states": sts}

        return self._claim(file, line, label=label, kind="sign", lhs=_sym(expr), id=id, expect=expect, build=build,
                           region=region)

    def derivative(self, label: str, V: sp.Basic, dynamics: Mapping[sp.Expr, sp.Basic], equals: sp.Basic, *,
                   id: str | None = None, expect: str = "verified", region=None) -> Claim:
        """Claim :math:`\\dot V` equals ``equals`` along ``dynamics``, by the chain rule.

        ``dynamics`` maps each state that V depends on to its rate, and may give the rates of inputs (required for
        every input V depends on) and of time-varying parameters (otherwise arbitrary).  The computed derivative is
        the claim's ``.value``.
        """
        file, line = _caller()
        V = _sym(V)

        def build():
            if isinstance(V, sp.MatrixBase):
                raise _Malformed("V must be a scalar expression, not a matrix")
            Vx = exact(V)
            self._check_expr(Vx, "V", allow_t=True)
            if Vx.atoms(sp.Derivative):
                raise _Malformed("V contains a derivative: state V as a function of the states and inputs")
            rates = []
            for a, r in dynamics.items():
                d = self.declared.get(a)
                if d is None or d.role not in (Role.STATE, Role.INPUT, Role.TIME_VARYING):
                    what = "undeclared" if d is None else f"a {d.role.value} (constant)"
                    raise _Malformed(f"dynamics given for '{a}', which is {what}: give rates of states, inputs "
                                     "and time-varying parameters")
                r = exact(_sym(r))
                if isinstance(r, sp.MatrixBase):
                    raise _Malformed(f"the rate of '{a}' is a matrix")
                self._check_expr(r, f"the rate of '{a}'", allow_t=True)
                rates.append((a, r))
            given = {a for a, _ in rates}
            for s in sorted(Vx.free_symbols | Vx.atoms(sp.core.function.AppliedUndef), key=str):
                d = self.declared.get(s)
                if d is not None and d.role is Role.STATE and s not in given:
                    raise _Malformed(f"V depends on the state '{s}', but the dynamics give no rate for it")
                if d is not None and d.role is Role.INPUT and s not in given:
                    raise _Malformed(f"V depends on the input '{s}' (a function of time), but its rate is not "
                                     "given: add it to dynamics, or declare it with parameters() if it is constant")
            eq = exact(_sym(equals))
            if isinstance(eq, sp.MatrixBase):
                raise _Malformed("equals must be a scalar expression")
            self._check_expr(eq, "equals", allow_t=True)
            goal = kernel.Goal("derivative", self._variables(), V=Vx, rates=tuple(rates), equals=eq, time=t)
            try:
                value = sp.expand(kernel.time_derivative(goal))
            except kernel.Rejected as exc:
                raise _Malformed(str(exc)) from None
            # the claimed form, when the kernel's normal form already shows it equal and no denominator can vanish:
            # later claims (a sign claim on .value) then see the simplified expression, not an identically-zero rest
            difference = kernel.atomize(value - eq)
            try:
                if not sp.fraction(sp.together(difference))[1].free_symbols and kernel.is_zero(difference):
                    value = eq
            except kernel.Rejected:
                pass
            return {"lhs": value, "rhs": eq, "value": value, "V": Vx, "dynamics": tuple(rates),
                    "states": tuple(a for a, _ in rates if a in self.declared
                                    and self.declared[a].role is Role.STATE)}

        return self._claim(file, line, label=label, kind="derivative", lhs=None, id=id, expect=expect,
                           build=build, region=region)

    def printed(self, equation: str, printed: sp.Basic, derived: sp.Basic, *, label: str | None = None,
                correction: sp.Basic | None = None, note: str = "", id: str | None = None,
                as_printed: str | None = None, notation: Mapping | None = None,
                example_ranges: Mapping | None = None) -> Claim:
        """Check the paper's printed ``equation`` (transcribed as ``printed``) against the derivation.

        Ends ``verified`` or ``erratum`` (a finding, not a failure).  ``correction`` is the minimal edit of the
        printed form that ``note`` describes; it must equal the derivation, and if it does not, that is a
        failure of ours.  ``as_printed`` is the equation verbatim as the paper prints it (LaTeX in the paper's own
        symbols and layout, its errors included), shown to the reader beside the transcription.  ``notation``
        maps symbols or expressions to the paper's symbols (``{lam + theta_f: r"\theta_l"}``; a string is a LaTeX
        symbol) for display only, on top of the proof's :meth:`notation`: the verdict is computed on the
        unsubstituted expressions.  ``example_ranges`` overrides the proof's :meth:`example_ranges` for this
        claim's example point (a case study at another scale, say).
        """
        file, line = _caller()
        if as_printed is not None and not isinstance(as_printed, str):
            raise ProofError("as_printed must be a LaTeX string", file, line)
        try:
            pairs = tuple(self._notation_pairs(notation or {}))
            ranges = tuple(self._ranges(example_ranges or {}).items())
        except (TypeError, ValueError, sp.SympifyError) as exc:
            raise ProofError(f"bad notation or example range: {exc}", file, line) from None
        return self._claim(file, line, label=label or f"Eq. {equation} as printed", kind="printed",
                           lhs=_sym(printed), rhs=_sym(derived), equation=equation,
                           correction=None if correction is None else _sym(correction), note=note, own=False,
                           id=id, as_printed=as_printed, notation=pairs, ranges=ranges)

    # ------------------------------------------------------------------ display in the paper's notation
    def _resolve(self, key: object) -> sp.Expr:
        """A notation key: a SymPy expression, or the name of a declared symbol (or function of time)."""
        if isinstance(key, str):
            d = self._known().get(key)
            if d is None:
                raise ToolkitValueError(f"'{key}' is not a declared name (give the SymPy expression instead)")
            return d.symbol
        if isinstance(key, sp.MatrixBase) or not isinstance(key, (sp.Basic, int, float)):
            raise ToolkitTypeError(f"a notation key must be a SymPy expression or a declared name, not {key!r}")
        return exact(key)

    def _notation_pairs(self, mapping: Mapping) -> list[tuple[sp.Expr, sp.Expr]]:
        out = []
        for key, value in mapping.items():
            k = self._resolve(key)
            if isinstance(value, str):
                if not value.strip():
                    raise ToolkitValueError(f"empty paper symbol for {key}")
                v = sp.Symbol(value, real=True)
            elif isinstance(value, sp.Basic):
                v = value
            else:
                raise ToolkitTypeError(f"a paper symbol must be a LaTeX string or a SymPy expression, not {value!r}")
            out.append((k, v))
        return out

    def notation(self, mapping: Mapping | None = None, /, **names: str) -> None:
        """Display the claims of this proof in the paper's notation: ``mapping`` sends symbols or expressions to the
        paper's symbols (LaTeX strings or SymPy expressions), ``names`` does the same by declared name, e.g.
        ``pf.notation({lam + theta_f: r"\theta_l"}, v_f=r"v_{fi}")``.

        Only the paper-notation forms of the errata (``derived_paper_latex``, ``residual_latex``) and the Markdown
        use it; the checks never see it.
        """
        file, line = _caller()
        try:
            pairs = self._notation_pairs({**(mapping or {}), **names})
        except (TypeError, ValueError, sp.SympifyError) as exc:
            raise ProofError(f"bad notation: {exc}", file, line) from None
        self.display_notation.update(pairs)

    def example_ranges(self, ranges: Mapping | None = None, /, **names: tuple) -> None:
        """Ranges ``(lo, hi)`` of physically meaningful values for the errata's example points (lengths at the
        scenario's scale, speeds, rates), by symbol or declared name; e.g. ``pf.example_ranges(c=(10, 200))``.

        Symbols without a range use their declared bounds, else: angles (arguments of sin/cos) in (-pi, pi],
        positive symbols in [10, 500], other reals in [-2, 2].  Used only to choose a readable point.
        """
        file, line = _caller()
        try:
            self.example_bounds.update(self._ranges({**(ranges or {}), **names}))
        except (TypeError, ValueError, sp.SympifyError) as exc:
            raise ProofError(f"bad example range: {exc}", file, line) from None

    def _ranges(self, ranges: Mapping) -> dict[sp.Expr, tuple[sp.Expr, sp.Expr]]:
        out = {}
        for key, rng in ranges.items():
            sym = self._resolve(key)
            lo, hi = (exact(x) for x in rng)
            if not (lo.is_number and hi.is_number and (hi - lo).is_positive):
                raise ToolkitValueError(f"empty or non-numeric range {rng!r} for {key}")
            out[sym] = (lo, hi)
            out[kernel.atomize(sym)] = (lo, hi)  # the kernel's plain symbol for k(t) or dk/dt
        return out

    def paper_form(self, expr: sp.Basic, claim: Claim | None = None) -> sp.Basic:
        """``expr`` rewritten in the paper's notation, for display only (see :func:`paper_form`)."""
        pairs = list(self.display_notation.items()) + list(claim.notation if claim is not None else ())
        return paper_form(expr, pairs)

    # ------------------------------------------------------------------ goals
    def _variables(self, extra: Iterable[sp.Symbol] = ()) -> tuple[kernel.Variable, ...]:
        """The kernel's variables: every declaration, plus the rates of functions of time (any real) and time."""
        out = [d.variable() for d in self.declared.values()]
        known = {v.symbol for v in out}
        for s in sorted(extra, key=str):
            if s in known:
                continue
            if s == t:
                out.append(kernel.Variable(s, "time", "real"))
            elif str(s).startswith(("d/dt ", "d^")):
                out.append(kernel.Variable(s, "rate", "real"))
            known.add(s)
        return tuple(out)

    def _relevant(self, *exprs) -> tuple[kernel.Variable, ...]:
        free: set = set()
        for e in exprs:
            if e is not None:
                free |= e.free_symbols
        return tuple(v for v in self._variables(free) if v.symbol in free)

    def _constraints(self, claim: Claim, symbols: set) -> tuple[kernel.Constraint, ...]:
        """The assumptions, the claim's region, and the symbolic bounds of the states the claim involves."""
        out = [kernel.Constraint(kernel.atomize(c.expr), c.strict, c.kind) for c in self.assumptions]
        out += [kernel.Constraint(kernel.atomize(c.expr), c.strict, c.kind) for c in claim.region]
        involved = symbols | set(claim.states)
        for c in claim.region:
            involved |= c.expr.free_symbols
        for s, cs in self.bound_constraints.items():
            if s in involved:
                out += cs
        return tuple(out)

    def goal(self, claim: Claim, lhs=None, rhs=None) -> kernel.Goal:
        """The kernel's goal for ``claim`` (for printed claims, ``lhs``/``rhs`` select the sides compared)."""
        if claim.kind == "sign":
            f = kernel.atomize(claim.lhs)
            cons = self._constraints(claim, f.free_symbols)
            variables = self._relevant(f, *claim.states, *(c.expr for c in cons))
            return self._with_witness(kernel.Goal("sign", variables, f, claim.sign.value, tuple(claim.states),
                                                  constraints=cons))
        if claim.kind == "derivative":
            rates = claim.dynamics
            exprs = [kernel.atomize(claim.value), kernel.atomize(claim.rhs), kernel.atomize(claim.V),
                     *(kernel.atomize(r) for _, r in rates)]
            cons = self._constraints(claim, set().union(*(e.free_symbols for e in exprs)))
            variables = self._relevant(*exprs, *(c.expr for c in cons))
            return self._with_witness(kernel.Goal("derivative", variables, V=claim.V, rates=rates, equals=claim.rhs,
                                                  time=t, constraints=cons))
        lhs = claim.lhs if lhs is None else lhs
        rhs = claim.rhs if rhs is None else rhs
        diff = (sp.ImmutableMatrix(lhs) - sp.ImmutableMatrix(rhs)) if isinstance(lhs, sp.MatrixBase) else lhs - rhs
        if isinstance(lhs, sp.MatrixBase) and lhs.shape != rhs.shape:
            raise kernel.Rejected(f"shapes differ: {lhs.shape} vs {rhs.shape}")
        diff = kernel.atomize(diff)
        sides = (kernel.atomize(lhs), kernel.atomize(rhs))
        cons = self._constraints(claim, diff.free_symbols | sides[0].free_symbols | sides[1].free_symbols)
        return self._with_witness(kernel.Goal("identity", self._relevant(diff, *sides, *(c.expr for c in cons)), diff,
                                              constraints=cons))

    def _with_witness(self, goal: kernel.Goal) -> kernel.Goal:
        """The goal with a point that satisfies all its constraints (found by sampling, checked by the kernel)."""
        if not goal.constraints:
            return goal
        point = decide.witness_point(goal)
        return goal if point is None else replace(goal, witness=tuple(sorted(point.items(), key=lambda kv: str(kv[0]))))

    # ------------------------------------------------------------------ checking
    def _run_kernel(self, goal: kernel.Goal) -> tuple[kernel.Outcome | None, list[str]]:
        deadline = time.monotonic() + CLAIM_BUDGET_S
        rejected: list[str] = []

        def budget_check():
            if time.monotonic() > deadline:
                raise TimeoutError

        try:
            for candidate in decide.candidates(goal, budget_check):
                try:
                    return kernel.check(goal, candidate), rejected
                except kernel.Rejected as exc:
                    rejected.append(f"{candidate.kind}: {exc}")
                if time.monotonic() > deadline:
                    rejected.append(f"time budget of {CLAIM_BUDGET_S:g} s spent")
                    break
        except TimeoutError:
            rejected.append(f"time budget of {CLAIM_BUDGET_S:g} s spent")
        except Exception as exc:
            # a procedure that gives up or fails part-way (a PolynomialError, a derivative it cannot take) leaves
            # the claim undecided, with the reason, never decided
            rejected.append(f"a decision procedure stopped: {type(exc).__name__}: {exc}")
        return None, rejected

    def _result(self, claim: Claim, status: Status, method: str, goal: kernel.Goal | None,
                outcome: kernel.Outcome | None, started: float, residual: str | None = None) -> ClaimResult:
        detail = outcome.detail if outcome is not None else {}
        exact_point = detail.get("point")
        floats = None
        if exact_point:
            floats = {k: float(sp.sympify(v)) for k, v in exact_point.items()}
        value = detail.get("value", detail.get("difference"))
        value_f = None
        if value is not None:
            try:
                value_f = float(sp.sympify(str(value).strip("-()[] ").split("+/-")[0]))
                value_f = -value_f if str(value).startswith("-") else value_f
            except (sp.SympifyError, TypeError, ValueError):
                value_f = None
        own = claim.own or status is Status.ERROR
        return ClaimResult(
            claim.id, claim.label, claim.kind, status, method, claim.file, claim.line, floats, value_f, residual,
            own, statement(goal) if goal is not None else "", outcome.certificate if outcome else None,
            claim.expect, time.perf_counter() - started, self.title, exact_point,
            None if value is None else str(value), judged=_judged(claim))

    def _check_union(self, claim: Claim) -> ClaimResult:
        """A claim on a union of regions: it holds on the union iff it holds on each part (an indefiniteness claim:
        iff on some part, or across parts, which is left undecided); a counterexample in a part lies in the union."""
        started = time.perf_counter()
        parts = [self._check_one(replace(claim, region=alt, union=())) for alt in claim.union]
        n = len(parts)
        statement_ = f"on the union of {n} regions, on each: " + " | ".join(
            f"({k + 1}) {r.statement}" for k, r in enumerate(parts))
        if claim.kind == "sign" and claim.sign is SignKind.INDEFINITE:
            hit = next((r for r in parts if r.status is Status.VERIFIED), None)
            if hit is not None:
                return replace(hit, statement=statement_, seconds=time.perf_counter() - started,
                               method=f"{hit.method} (on region part {parts.index(hit) + 1} of {n})")
            return replace(parts[0], status=Status.INCONCLUSIVE, statement=statement_,
                           seconds=time.perf_counter() - started, counterexample=None, counterexample_exact=None,
                           method="not decided on any one part of the union (points of both signs may lie in "
                                  "different parts)")
        bad = next((r for r in parts if r.status in (Status.REFUTED, Status.ERROR)), None)
        if bad is not None:
            k = parts.index(bad) + 1
            return replace(bad, statement=statement_, seconds=time.perf_counter() - started,
                           method=f"{bad.method} (in region part {k} of {n})")
        open_ = [k + 1 for k, r in enumerate(parts) if r.status is not Status.VERIFIED]
        if open_:
            r = parts[open_[0] - 1]
            return replace(r, statement=statement_, seconds=time.perf_counter() - started,
                           method=f"not decided on region part(s) {', '.join(map(str, open_))} of {n}: {r.method}")
        return replace(parts[0], statement=statement_, seconds=time.perf_counter() - started,
                       method=f"verified on each of the {n} region parts: " + "; ".join(r.method for r in parts))

    def _check_one(self, claim: Claim) -> ClaimResult:
        started = time.perf_counter()
        if claim.error is not None:
            return self._result(claim, Status.ERROR, claim.error, None, None, started)
        if claim.union:
            return self._check_union(claim)
        try:
            goal = self.goal(claim)
        except kernel.Rejected as exc:
            return self._result(claim, Status.ERROR, str(exc), None, None, started)
        if goal.constraints and not goal.witness:
            return self._result(claim, Status.INCONCLUSIVE, "no point was found that satisfies all the assumptions "
                                "and the region: they may be contradictory (a claim over an empty set is never "
                                "reported verified)", goal, None, started)
        outcome, rejected = self._run_kernel(goal)
        why = "; ".join(rejected[-3:]) if rejected else "no certificate or counterexample found"
        if claim.kind != "printed":
            if outcome is None:
                return self._result(claim, Status.INCONCLUSIVE, f"not decided ({why})", goal, None, started,
                                    decide.residual(goal))
            status = Status.VERIFIED if outcome.status == "verified" else Status.REFUTED
            return self._result(claim, status, outcome.certificate, goal, outcome, started)
        if outcome is None:
            return self._result(claim, Status.INCONCLUSIVE, f"not decided ({why})", goal, None, started,
                                decide.residual(goal))
        if outcome.status == "verified":
            return self._result(claim, Status.VERIFIED, outcome.certificate, goal, outcome, started)
        if claim.correction is not None:
            fix_goal = self.goal(claim, claim.correction, claim.rhs)
            fix, fix_rejected = self._run_kernel(fix_goal)
            if fix is None or fix.status != "verified":
                what = "is refuted" if fix is not None else f"is not shown ({'; '.join(fix_rejected[-2:])})"
                return self._result(claim, Status.ERROR, f"the stated correction {what}", fix_goal, fix, started)
        return self._result(claim, Status.ERRATUM, outcome.certificate, goal, outcome, started)

    def check(self) -> list[ClaimResult]:
        """Decide every claim, in order; fills :attr:`results` and :attr:`errata`.

        Returns
        -------
        list of ClaimResult
            One per claim, in order: ``status`` (verified, refuted or inconclusive), the method, the certificate the
            kernel re-checked or the counterexample it confirmed, and the residual of an inconclusive claim.  A claim
            that raises while being decided ends as its own error, never as a traceback.
        """
        self.results.clear()
        self.errata.clear()
        self.erratum_of.clear()
        for claim in self.claims:
            try:
                res = self._check_one(claim)
            except Exception as exc:  # a bug of ours on one claim is that claim's error, not a traceback
                res = ClaimResult(claim.id, claim.label, claim.kind, Status.ERROR,
                                  f"checker failed: {type(exc).__name__}: {exc}", claim.file, claim.line,
                                  expected=claim.expect, proof=self.title)
            self.results[claim.id] = res
            if res.status is Status.ERRATUM:
                self.errata.append(self._erratum(claim, res))
                self.erratum_of[claim.id] = self.errata[-1]
        return list(self.results.values())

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
                       residual_latex=res_tex, example=example)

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


def collect() -> list[Proof]:
    """Start collecting every :class:`Proof` made from now on in this process, in any thread (used by the loader in
    the process that runs a proof file); returns the list they are collected in."""
    registry = _Registry()
    _REGISTRY[:] = [registry]
    return registry.proofs


def stop_collecting() -> None:
    _REGISTRY.clear()
