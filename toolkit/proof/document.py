"""A proof (or derivation) as a document: declarations, prose, displayed equations and labelled claims.

A proof file builds one :class:`Proof`; the checker (``fabc check``) evaluates its claims and writes the document as
Markdown beside the file.  Example (the shape of ``derivations/kanayama_1990.py``)::

    pf = Proof("Kanayama tracking controller")
    ex, ey, eth = pf.states("e_x e_y e_theta", bounds={"e_theta": (-pi, pi)})
    vr, wr = pf.inputs("v_r omega_r", positive=("v_r",))
    Kx, Ky, Kth = pf.parameters("K_x K_y K_theta")          # positive by default
    V = (ex**2 + ey**2) / 2 + (1 - cos(eth)) / Ky
    pf.sign("V is positive definite", V, "positive definite")
    dV = pf.derivative("dV/dt along the closed loop", V, {ex: ..., ey: ..., eth: ...}, equals=...)
    pf.sign("dV/dt <= 0", dV.value, "negative semidefinite")
"""

from __future__ import annotations

import re
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import sympy as sp

from toolkit.proof.claims import ClaimResult, Decision, Erratum, SignKind, Status
from toolkit.proof.decide import decide_identity, decide_sign
from toolkit.proof.domain import Declared, Role, atomize
from toolkit.symbolic.variables import t


class ProofError(ValueError):
    """A malformed proof: names the file, the line and the claim."""

    def __init__(self, message: str, file: str, line: int, claim: str | None = None):
        where = f"{file}:{line}"
        what = f" (claim '{claim}')" if claim else ""
        super().__init__(f"{where}{what}: {message}")
        self.file, self.line, self.claim, self.reason = file, line, claim, message


def _caller() -> tuple[str, int]:
    """File and line of the first frame outside this package: the proof file's line that made the call."""
    here = Path(__file__).resolve().parent
    frame = sys._getframe(1)
    while frame is not None and Path(frame.f_code.co_filename).resolve().parent == here:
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
    lhs: sp.Expr | sp.Matrix
    rhs: sp.Expr | sp.Matrix | None = None
    sign: SignKind | None = None
    states: tuple[sp.Symbol, ...] = ()
    #: For a derivative claim: the computed derivative (also available to later claims as ``.value``).
    value: sp.Expr | None = None
    #: For a printed-equation check: the paper's equation number, its proposed correction and a note.
    equation: str | None = None
    correction: sp.Expr | sp.Matrix | None = None
    note: str = ""
    own: bool = True


@dataclass
class Proof:
    """A sequence of labelled claims over declared states, inputs and parameters.

    Parameters
    ----------
    title
        Heading of the written document.
    paper_section
        Where in the paper this part lives (shown under the title).
    """

    title: str
    paper_section: str = ""
    blocks: list[tuple[str, object]] = field(default_factory=list)
    declared: dict[sp.Expr, Declared] = field(default_factory=dict)
    claims: list[Claim] = field(default_factory=list)
    results: dict[str, ClaimResult] = field(default_factory=dict)
    errata: list[Erratum] = field(default_factory=list)

    # ------------------------------------------------------------------ declarations
    def _declare(self, items, role: Role, bounds: Mapping[str, tuple[float, float]] | None,
                 assumptions: dict[str, bool], time_varying: bool = False) -> tuple:
        file, line = _caller()
        bounds = dict(bounds or {})
        out = []
        for item in self._items(items):
            if isinstance(item, str):
                if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", item):
                    raise ProofError(f"'{item}' is not a valid symbol name", file, line)
                sym = sp.Function(item, **assumptions)(t) if time_varying else sp.Symbol(item, **assumptions)
            elif isinstance(item, sp.Symbol | sp.core.function.AppliedUndef):
                sym = item
            else:
                raise ProofError(f"cannot declare {item!r}: give a name or a SymPy symbol", file, line)
            name = str(sym.func) if time_varying or isinstance(sym, sp.core.function.AppliedUndef) else str(sym)
            lo, hi = bounds.pop(name, (None, None))
            self.declared[sym] = Declared(sym, role, None if lo is None else float(lo),
                                          None if hi is None else float(hi))
            out.append(sym)
        if bounds:
            raise ProofError(f"bounds given for undeclared names {sorted(bounds)}", file, line)
        return tuple(out)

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

    def states(self, *items, bounds: Mapping[str, tuple[float, float]] | None = None) -> tuple:
        """Declare the states (real); ``bounds`` restricts some to an open interval, e.g. ``(-pi, pi)``."""
        return self._declare(items, Role.STATE, bounds, {"real": True})

    def inputs(self, *items, positive: Sequence[str] = (), bounds=None) -> tuple:
        """Declare exogenous inputs (real; those named in ``positive`` are > 0)."""
        out = []
        for item in self._items(items):
            pos = isinstance(item, str) and item in positive
            out.extend(self._declare([item], Role.INPUT, None, {"positive": True} if pos else {"real": True}))
        if bounds:
            for s in out:
                if str(s) in bounds:
                    lo, hi = bounds[str(s)]
                    self.declared[s] = Declared(s, Role.INPUT, float(lo), float(hi))
        return tuple(out)

    def parameters(self, *items, positive: bool = True) -> tuple:
        """Declare constant parameters (positive unless ``positive=False``)."""
        return self._declare(items, Role.PARAMETER, None, {"positive": True} if positive else {"real": True})

    def time_varying(self, *items, positive: bool = True) -> tuple:
        """Declare time-varying parameters ``k(t)`` (e.g. fuzzy-tuned gains): derivatives see ``dk/dt``."""
        return self._declare(items, Role.PARAMETER, None, {"positive": True} if positive else {"real": True},
                             time_varying=True)

    # ------------------------------------------------------------------ prose
    def text(self, markdown: str) -> None:
        """A paragraph of the document (Markdown; ``$...$`` for inline mathematics)."""
        self.blocks.append(("text", markdown.strip()))

    def equation(self, lhs: sp.Basic | str, rhs: sp.Basic | None = None, *, tag: str | None = None) -> None:
        """A displayed equation ``lhs = rhs`` (or a single expression), optionally tagged like ``(13)``."""
        self.blocks.append(("equation", (lhs, rhs, tag)))

    # ------------------------------------------------------------------ claims
    def _claim(self, **kw) -> Claim:
        file, line = _caller()
        label = kw["label"]
        cid = kw.pop("id", None) or re.sub(r"[^a-z0-9]+", "-", label.lower()).strip("-")[:60]
        if any(c.id == cid for c in self.claims):
            cid = f"{cid}-{len(self.claims) + 1}"
        claim = Claim(id=cid, file=file, line=line, **kw)
        self._check_symbols(claim)
        self.claims.append(claim)
        self.blocks.append(("claim", claim))
        return claim

    def _check_symbols(self, claim: Claim) -> None:
        parts = [claim.lhs, claim.rhs, claim.correction]
        known = set(self.declared) | {t}
        for part in parts:
            if part is None:
                continue
            expr = sp.sympify(part)
            free = set(expr.free_symbols) - known
            funcs = {f for f in expr.atoms(sp.core.function.AppliedUndef) if f not in known}
            undeclared = sorted(map(str, free | funcs))
            # Symbols that only appear inside a declared function's arguments (t) are fine.
            undeclared = [u for u in undeclared if u != "t"]
            if undeclared and claim.own:
                raise ProofError(f"undeclared symbol(s) {', '.join(undeclared)}: declare them with "
                                 "states(), inputs(), parameters() or time_varying()", claim.file, claim.line,
                                 claim.label)
        for s in claim.states:
            d = self.declared.get(s)
            if d is None or d.role is not Role.STATE:
                raise ProofError(f"'{s}' is not a declared state", claim.file, claim.line, claim.label)

    def identity(self, label: str, lhs: sp.Basic, rhs: sp.Basic, *, id: str | None = None) -> Claim:
        """Claim ``lhs == rhs`` identically (scalars or matrices)."""
        return self._claim(label=label, kind="identity", lhs=sp.sympify(lhs), rhs=sp.sympify(rhs), id=id)

    def sign(self, label: str, expr: sp.Basic, kind: str | SignKind, *, states: Sequence[sp.Symbol] | None = None,
             id: str | None = None) -> Claim:
        """Claim that ``expr`` is positive/negative (semi)definite (or indefinite) in ``states``.

        ``states`` defaults to every declared state; all other symbols range over their declared domains.
        """
        file, line = _caller()
        try:
            sk = SignKind(kind)
        except ValueError:
            raise ProofError(f"unknown sign kind '{kind}'; allowed: {[k.value for k in SignKind]}", file, line,
                             label) from None
        sts = tuple(states) if states is not None else tuple(
            s for s, d in self.declared.items() if d.role is Role.STATE)
        return self._claim(label=label, kind="sign", lhs=sp.sympify(expr), sign=sk, states=sts, id=id)

    def derivative(self, label: str, V: sp.Basic, dynamics: Mapping[sp.Symbol, sp.Basic], equals: sp.Basic, *,
                   id: str | None = None) -> Claim:
        """Claim :math:`\\dot V = \\sum_i \\partial V/\\partial x_i\\, f_i + \\partial V/\\partial t` equals ``equals``.

        ``dynamics`` maps each declared state to its rate.  The explicit time derivative covers time-varying
        parameters inside ``V`` (declared with :meth:`time_varying`).  The computed derivative is the claim's
        ``.value``.
        """
        file, line = _caller()
        for s in dynamics:
            d = self.declared.get(s)
            if d is None or d.role is not Role.STATE:
                raise ProofError(f"dynamics given for '{s}', which is not a declared state", file, line, label)
        V = sp.sympify(V)
        value = sum((sp.diff(V, s) * sp.sympify(f) for s, f in dynamics.items()), sp.Integer(0)) + sp.diff(V, t)
        return self._claim(label=label, kind="derivative", lhs=value, rhs=sp.sympify(equals),
                           value=sp.expand(value), states=tuple(dynamics), id=id)

    def printed(self, equation: str, printed: sp.Basic, derived: sp.Basic, *, label: str | None = None,
                correction: sp.Basic | None = None, note: str = "", id: str | None = None) -> Claim:
        """Check the paper's printed ``equation`` (transcribed as ``printed``) against the derivation.

        Ends ``verified`` or ``erratum`` (a finding, not a failure).  ``correction`` is the minimal edit of the
        printed form that ``note`` describes; it must equal the derivation, and if it does not, that is a
        failure of ours.
        """
        return self._claim(label=label or f"Eq. {equation} as printed", kind="printed", lhs=sp.sympify(printed),
                           rhs=sp.sympify(derived), equation=equation,
                           correction=None if correction is None else sp.sympify(correction), note=note,
                           own=False, id=id)

    # ------------------------------------------------------------------ checking
    def _decide_identity(self, lhs, rhs) -> Decision:
        lhs, rhs = sp.sympify(lhs), sp.sympify(rhs)
        if isinstance(lhs, sp.MatrixBase) or isinstance(rhs, sp.MatrixBase):
            lhs, rhs = sp.Matrix(lhs), sp.Matrix(rhs)
            if lhs.shape != rhs.shape:
                return Decision(Status.REFUTED, f"shapes differ: {lhs.shape} vs {rhs.shape}")
            decisions = []
            for k, (a, b) in enumerate(zip(lhs, rhs, strict=True)):
                d = self._decide_identity(a, b)
                if d.status is not Status.VERIFIED:
                    return Decision(d.status, f"row {k + 1}: {d.method}", d.counterexample,
                                    d.value_at_counterexample, d.residual)
                decisions.append(d.method)
            return Decision(Status.VERIFIED, ", ".join(sorted(set(decisions))))
        diff, info = atomize(lhs - rhs, self.declared)
        return decide_identity(diff, info)

    def _decide(self, claim: Claim) -> Decision:
        if claim.kind == "sign":
            expr, info = atomize(claim.lhs, self.declared)
            states = [atomize(s, self.declared)[0] for s in claim.states]
            for s in states:
                info.setdefault(s, self.declared.get(s) or Declared(s, Role.STATE))
            return decide_sign(expr, claim.sign, states, info)
        if claim.kind == "printed":
            d = self._decide_identity(claim.lhs, claim.rhs)
            if d.status is Status.REFUTED:
                if claim.correction is not None:
                    fix = self._decide_identity(claim.correction, claim.rhs)
                    if fix.status is not Status.VERIFIED:
                        return Decision(Status.ERROR, f"the stated correction does not match the derivation "
                                        f"({fix.method})", fix.counterexample, fix.value_at_counterexample,
                                        fix.residual)
                return Decision(Status.ERRATUM, d.method, d.counterexample, d.value_at_counterexample)
            return d
        return self._decide_identity(claim.lhs, claim.rhs)

    def check(self) -> list[ClaimResult]:
        """Decide every claim, in order; fills :attr:`results` and :attr:`errata`."""
        self.results.clear()
        self.errata.clear()
        for claim in self.claims:
            try:
                d = self._decide(claim)
            except Exception as exc:  # a bug or malformed claim is reported on the claim, not as a traceback
                d = Decision(Status.ERROR, f"checker failed: {type(exc).__name__}: {exc}")
            own = claim.own or d.status is Status.ERROR
            res = ClaimResult(claim.id, claim.label, claim.kind, d.status, d.method, claim.file, claim.line,
                              d.counterexample, d.value_at_counterexample,
                              None if d.residual is None else str(d.residual), own)
            self.results[claim.id] = res
            if d.status is Status.ERRATUM:
                derived = claim.correction if claim.correction is not None else claim.rhs
                self.errata.append(Erratum(claim.equation or "", str(claim.lhs), str(derived),
                                           sp.latex(claim.lhs), sp.latex(derived), claim.note,
                                           claim.file, d.counterexample))
        return list(self.results.values())
