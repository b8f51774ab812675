"""Checking a proof's claims: the kernel's goals, the decision procedures' proposals, the verdicts.

:class:`Checking` is the part of :class:`~toolkit.proof.document.Proof` that reduces each claim to the kernel's
:class:`~toolkit.proof.kernel.Goal` (the declarations as variables, the assumptions, the region and the symbolic
bounds as constraints, a witness point of the constraints), hands the candidates of :mod:`toolkit.proof.decide` to
:func:`toolkit.proof.kernel.check` within a time budget per claim (:data:`CLAIM_BUDGET_S`), and reports the first
one the kernel accepts: verified, refuted, an erratum of a printed equation, or inconclusive with the residual.
What may be reported as verified is decided by :mod:`toolkit.proof.kernel` alone.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import replace

import sympy as sp

from toolkit.proof import decide, kernel
from toolkit.proof.claims import ClaimResult, SignKind, Status
from toolkit.proof.document.claim import Claim, _judged
from toolkit.proof.document.registry import ProofBase
from toolkit.proof.semantics import statement
from toolkit.symbolic.variables import t

#: Seconds a decision procedure may spend on one claim before it is left inconclusive.
CLAIM_BUDGET_S = 30.0


class Checking(ProofBase):
    """The goals and the verdicts of a :class:`~toolkit.proof.document.Proof`'s claims."""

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
