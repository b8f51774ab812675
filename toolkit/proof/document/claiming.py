"""Stating claims: identities, sign claims, derivatives along dynamics, printed equations; and the paper's notation.

:class:`Claims` is the part of :class:`~toolkit.proof.document.Proof` that states the labelled claims (their meaning
is :mod:`toolkit.proof.semantics`): each is checked for hygiene as it is made (every symbol declared, with the
declared assumptions; no ``zoo`` or ``nan``; scalars where scalars belong), and one that cannot be stated ends as
an ``error`` with the reason while the file's other claims are still checked.  It also keeps the display-only
substitutions into the paper's notation and the ranges of the errata's example points, which no verdict sees.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

import sympy as sp

from toolkit.core.errors import ToolkitTypeError, ToolkitValueError
from toolkit.proof import kernel
from toolkit.proof.claimdata import fingerprint
from toolkit.proof.claims import SignKind
from toolkit.proof.document.claim import _KINDS, Claim, _alternatives
from toolkit.proof.document.errata import paper_form
from toolkit.proof.document.registry import _REGISTRY, ProofBase, ProofError, _caller, _Malformed, _register
from toolkit.proof.domain import Declared, Role, exact
from toolkit.proof.domain import as_sympy as _sym
from toolkit.symbolic.variables import t


class Claims(ProofBase):
    """The claims of a :class:`~toolkit.proof.document.Proof`, and its notation for display."""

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
                example_ranges: Mapping | None = None, transcription: str = "", inherits: str = "",
                reading: str = "") -> Claim:
        """Check the paper's printed ``equation`` (transcribed as ``printed``) against the derivation.

        Ends ``verified`` or ``erratum`` (a finding, not a failure).  ``correction`` is the minimal edit of the
        printed form that ``note`` describes; it must equal the derivation, and if it does not, that is a
        failure of ours.  ``as_printed`` is the equation verbatim as the paper prints it (LaTeX in the paper's own
        symbols and layout, its errors included), shown to the reader beside the transcription.  ``notation``
        maps symbols or expressions to the paper's symbols (``{lam + theta_f: r"\theta_l"}``; a string is a LaTeX
        symbol) for display only, on top of the proof's :meth:`notation`: the verdict is computed on the
        unsubstituted expressions.  ``example_ranges`` overrides the proof's :meth:`example_ranges` for this
        claim's example point (a case study at another scale, say).

        How an erratum is counted (display only; the verdict never reads these): ``transcription`` says what the
        transcription restored from the source text (dots lost in recovering it from the PDF), which is no error
        of the paper and is shown apart from ``note``; ``inherits`` names the equation (``"(12)"``) whose error this
        one repeats, so it is counted once, at its origin; ``reading`` states the reading under which the printed
        equation holds (a convention the paper uses elsewhere): the finding is then an inconsistency between the
        paper's readings, not an erratum.
        """
        file, line = _caller()
        if as_printed is not None and not isinstance(as_printed, str):
            raise ProofError("as_printed must be a LaTeX string", file, line)
        for name, text in (("transcription", transcription), ("inherits", inherits), ("reading", reading)):
            if not isinstance(text, str):
                raise ProofError(f"{name} must be a string, not {type(text).__name__}", file, line)
        if inherits and reading:
            raise ProofError("an erratum either inherits another's error or holds under another reading, not both",
                             file, line)
        try:
            pairs = tuple(self._notation_pairs(notation or {}))
            ranges = tuple(self._ranges(example_ranges or {}).items())
        except (TypeError, ValueError, sp.SympifyError) as exc:
            raise ProofError(f"bad notation or example range: {exc}", file, line) from None
        return self._claim(file, line, label=label or f"Eq. {equation} as printed", kind="printed",
                           lhs=_sym(printed), rhs=_sym(derived), equation=equation,
                           correction=None if correction is None else _sym(correction), note=note, own=False,
                           id=id, as_printed=as_printed, notation=pairs, ranges=ranges,
                           transcription=transcription, inherits=inherits, reading=reading)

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
