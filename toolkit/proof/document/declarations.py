"""The declarations of a proof: states, inputs, parameters, time-varying parameters, assumptions; and its prose.

:class:`Declarations` is the part of :class:`~toolkit.proof.document.Proof` that declares the symbols a proof's
claims range over (each with its role, sign and exact open bounds, a symbolic bound of a state kept as a region
constraint), states the assumptions on the non-state symbols (in every claim of the proof), and adds paragraphs
and displayed equations to the document.  A malformed declaration raises :class:`ProofError` naming the file and
the line.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import sympy as sp

from toolkit.core.errors import ToolkitValueError
from toolkit.proof import kernel
from toolkit.proof.document.registry import ProofBase, ProofError, _caller, _Malformed, _register
from toolkit.proof.domain import Declared, Role, exact, exact_bound
from toolkit.symbolic.variables import t


class Declarations(ProofBase):
    """The declarations and the prose of a :class:`~toolkit.proof.document.Proof`."""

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
