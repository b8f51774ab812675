"""Certificates combined from proofs of sub-goals: separable sums, positive factors and sign splits.

:func:`proofs` gives the proof certificates (no refutations) of a definite or semidefinite sign goal, cheapest
first; the combined certificates below take the first of them that the kernel accepts for each part
(:func:`_first_proof`), and the kernel checks the whole again.

* :func:`separable`: f's terms grouped by the states they share, each group a part in its own states
  (:class:`~toolkit.proof.certificates.Separable`).
* :func:`_positive_factor`: f = c h with c > 0 by the sign rules, and a proof for h
  (:class:`~toolkit.proof.certificates.PositiveFactor`).
* :func:`sign_split` and :func:`identity_split`: a case split on the sign of a non-smooth function's argument
  (:func:`split_points`), each case with the non-smooth functions decided there
  (:class:`~toolkit.proof.certificates.SignSplit`).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence
from dataclasses import replace

import flint
import sympy as sp

from toolkit.proof import certificates as cert
from toolkit.proof import kernel
from toolkit.proof.decide.forms import _factor, _form_proofs, _signed_factors
from toolkit.proof.decide.onestate import _is_zero, _one_state
from toolkit.proof.decide.sampling import _space


def proofs(goal: kernel.Goal, budget_check=lambda: None, depth: int = 2) -> Iterator[cert.Certificate]:
    """Proof certificates (no refutations) for a definite or semidefinite sign goal, cheapest first: Sylvester's
    minors, signed terms (with a zero set for a definite claim), a one-state case split, a positive factor, a sign
    split of a non-smooth function (semidefinite), a separable sum.  Used for the parts of a combined certificate,
    where searching for counterexamples again would only cost time."""
    env = _space(goal)
    states = tuple(goal.states)
    sign = -1 if goal.sign.startswith("negative") else 1
    definite = goal.sign.endswith(" definite")
    raw = sign * goal.expr
    g = sp.expand(raw)
    yield from _form_proofs(g, raw, states, env, definite)
    budget_check()
    carriers = [x for x in states if x in g.free_symbols]
    if len(carriers) <= 1:
        x = carriers[0] if carriers else states[0]
        one = _one_state(g, x, env, strict=definite, without_origin=definite)
        if one is not None:
            yield one
    if depth <= 0:
        return
    budget_check()
    if len(carriers) > 1:  # a one-state case split already takes factors of strict sign piece by piece
        found = _positive_factor(goal, budget_check, depth - 1)
        if found is not None:
            yield found
    if not definite:
        found = sign_split(goal, budget_check, depth - 1)
        if found is not None:
            yield found
    found = separable(goal, budget_check, depth - 1)
    if found is not None:
        yield found


def _accepts(goal: kernel.Goal, candidate: cert.Certificate, rules: kernel.Signs) -> bool:
    """Whether the kernel's check of a sign sub-goal (a part, a case: its rules given, its goal not re-checked for
    well-formedness, since its constraints may be a case's) accepts ``candidate``, at the kernel's precision."""
    old = flint.ctx.prec
    flint.ctx.prec = 200
    try:
        kernel._check_sign_goal(goal, candidate, rules)
    except Exception:  # a rejection, or a certificate the kernel cannot even read: not accepted
        return False
    finally:
        flint.ctx.prec = old
    return True


def _first_proof(goal: kernel.Goal, budget_check, depth: int, rules: kernel.Signs | None = None):
    """The first of :func:`proofs` that the kernel accepts for ``goal`` (over the rules it will check with)."""
    rules = rules if rules is not None else goal.rules()
    for candidate in proofs(goal, budget_check, depth):
        if _accepts(goal, candidate, rules):
            return candidate
        budget_check()
    return None


def _state_groups(terms: Sequence[sp.Expr], states: Sequence[sp.Symbol]) -> list[tuple[list, list]]:
    """The terms grouped by the states they involve, merged while they share a state (union-find): a list of
    (states, terms) in order of first appearance; the terms free of the states are the last group, with no
    states."""
    parent = {x: x for x in states}

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    claimed = set(states)
    for term in terms:
        sts = [x for x in states if x in term.free_symbols]
        for a, b in itertools.pairwise(sts):
            parent[find(a)] = find(b)
    groups: dict = {}
    order = []
    free = []
    for term in terms:
        sts = [x for x in states if x in term.free_symbols]
        if not sts:
            free.append(term)
            continue
        root = find(sts[0])
        if root not in groups:
            groups[root] = []
            order.append(root)
        groups[root].append(term)
    out = []
    for root in order:
        members = [x for x in states if find(x) == root]
        out.append((members, groups[root]))
    unused = [x for x in states if x in claimed and all(x not in m for m, _ in out)]
    if unused:  # states that occur in no term: a part of their own (0, which is never definite)
        out.append((unused, []))
    out.append(([], free))
    return out


def separable(goal: kernel.Goal, budget_check=lambda: None, depth: int = 1) -> cert.Separable | None:
    """A :class:`~toolkit.proof.certificates.Separable` certificate: the expanded terms of f grouped by the states
    they share (union-find), each group minus its value at the origin of its states a part (the first part takes
    the terms free of the states and the others' values at their origins, so that the parts add up to f), and a
    proof of the claim for each part in its own states (checked by the kernel, which checks the whole again)."""
    if goal.sign not in ("positive definite", "positive semidefinite", "negative definite", "negative semidefinite"):
        return None
    states = tuple(goal.states)
    f = goal.expr
    for terms in (sp.Add.make_args(f), sp.Add.make_args(sp.expand(f))):
        groups = _state_groups(terms, states)
        parts_of = [(sts, sp.Add(*ts)) for sts, ts in groups if sts]
        if len(parts_of) < 2:
            continue
        free = sp.Add(*groups[-1][1])
        at_origin = []
        for sts, T in parts_of:
            with sp.evaluate(False):
                at = T.xreplace(dict.fromkeys(sts, sp.Integer(0)))
            value = T.xreplace(dict.fromkeys(sts, sp.Integer(0)))
            if value.has(sp.zoo, sp.nan, sp.oo, -sp.oo) or not kernel.Signs(goal.env()).real(at):
                value = None
            at_origin.append(value)
        if any(v is None for v in at_origin[1:]):
            continue
        exprs = [T - v for (_sts, T), v in zip(parts_of[1:], at_origin[1:], strict=True)]
        first = parts_of[0][1] + free + sp.Add(*at_origin[1:])
        exprs.insert(0, first)
        parts = []
        for (sts, _T), e in zip(parts_of, exprs, strict=True):
            budget_check()
            e = sp.expand(e) if e.is_Add and any(term.is_number for term in sp.Add.make_args(e)) else e
            sub = replace(goal, expr=e, states=tuple(sts))
            proof = _first_proof(sub, budget_check, depth)
            if proof is None:
                break
            parts.append(cert.Part(tuple(sts), e, proof))
        else:
            return cert.Separable(tuple(parts))
    return None


def _positive_factor(goal: kernel.Goal, budget_check=lambda: None, depth: int = 1) -> cert.PositiveFactor | None:
    """f = c h with c the product of f's factors that the sign rules show > 0 (after factoring), and a proof of the
    claim for h."""
    if goal.sign == "indefinite":
        return None
    rules = goal.rules()
    f = goal.expr
    small = len(sp.Add.make_args(sp.expand(f))) <= 12  # factoring a large polynomial costs seconds
    for form in (f, sp.factor_terms(f), _factor(f) if small else None):
        split = _signed_factors(form, rules)
        if split is None:
            continue
        factor, rest = split
        if not rest.free_symbols & set(goal.states):
            continue
        budget_check()
        proof = _first_proof(replace(goal, expr=rest), budget_check, depth)
        if proof is not None:
            return cert.PositiveFactor(factor, rest, proof)
    return None


#: How many split expressions a sign split tries at each level.
SPLIT_TRIES = 4


def split_points(exprs: Sequence[sp.Expr], prefer: Sequence[sp.Expr] = ()) -> list[sp.Expr]:
    """Expressions whose sign decides a non-smooth function of ``exprs``: the arguments of sign, Abs and Heaviside,
    the differences of Max/Min arguments, a Piecewise condition's lhs - rhs, atan2's x then y; with ``prefer``,
    those found in it first and then the others in order of appearance, else the simplest first; each once up to
    its sign."""
    found: list[sp.Expr] = []
    for e in (*prefer, *exprs):
        for a in sp.preorder_traversal(e):
            func = getattr(a, "func", None)
            if func in (sp.sign, sp.Abs, sp.Heaviside):
                found.append(a.args[0])
            elif func in (sp.Max, sp.Min):
                found.extend(p - q for p, q in itertools.combinations(a.args, 2))
            elif func is sp.Piecewise:
                found.extend(r.lhs - r.rhs for _b, c in a.args for r in kernel._relations(c))
            elif func is sp.atan2:
                found.extend([a.args[1], a.args[0]])
    out: list[sp.Expr] = []
    seen: set = set()
    for u in found:
        u = sp.expand(u)
        if not u.free_symbols or u in seen or -u in seen:
            continue
        seen.add(u)
        out.append(u)
    return out if prefer else sorted(out, key=sp.count_ops)


def _solve_symbol(u: sp.Expr) -> sp.Symbol | None:
    """A symbol that ``u`` is linear in with a nonzero rational coefficient (the case u = 0 solved for it)."""
    for x in sorted(u.free_symbols, key=str):
        a = sp.expand(sp.diff(u, x))
        if a.is_Rational and a != 0 and x not in sp.expand(u - a * x).free_symbols:
            return x
    return None


def _cases_of(goal: kernel.Goal, u: sp.Expr, rules: kernel.Signs) -> list[int] | None:
    """The signs of u that a split must cover (None: u is not a defined real on the domain)."""
    if not rules.real(u):
        return None
    possible = rules.sign(u)
    excluded_zero = goal.kind == "derivative" and any(
        kk.kind == "equal" and (sp.expand(u - (kk.lhs - kk.rhs)) == 0 or sp.expand(u + (kk.lhs - kk.rhs)) == 0)
        for kk in kernel.derivative_kinks(goal))
    return [s for s in (1, -1, 0) if s in possible and not (s == 0 and excluded_zero)]


def identity_split(goal: kernel.Goal, entries: Sequence[sp.Expr], rules: kernel.Signs | None = None,
                   depth: int = 2, budget_check=lambda: None) -> cert.SignSplit | None:
    """A :class:`~toolkit.proof.certificates.SignSplit` for identity entries: a split expression whose every case,
    with the non-smooth functions decided there (:func:`toolkit.proof.kernel._decided`), reduces the entries to 0
    in the normal form, or splits again (``depth`` levels)."""
    rules = rules if rules is not None else goal.rules()
    entries = [e for e in entries if sp.expand(e) != 0]
    if not entries:
        return None
    for u in split_points(entries)[:SPLIT_TRIES]:
        budget_check()
        signs = _cases_of(goal, u, rules)
        if signs is None:
            continue
        solve_for = _solve_symbol(u)
        cases = []
        for s in signs:
            extra = kernel._case_constraints(u, s, goal.env())
            inner = rules.with_constraints(extra)
            try:
                decided = [kernel._decided(e, inner) for e in entries]
            except kernel._UndefinedHere:
                if goal.kind != "identity":
                    break
                cases.append((s, cert.NormalForm()))
                continue
            except kernel.Rejected:
                break
            if s == 0 and solve_for is not None:
                try:
                    decided = [kernel._solved(e, u, solve_for) for e in decided]
                except kernel.Rejected:
                    break
            if all(_is_zero(e) for e in decided):
                cases.append((s, cert.NormalForm()))
                continue
            nested = identity_split(replace(goal, constraints=goal.constraints + extra), decided, inner, depth - 1,
                                    budget_check) if depth > 1 else None
            if nested is None:
                break
            cases.append((s, nested))
        else:
            return cert.SignSplit(u, tuple(cases), solve_for)
    return None


def sign_split(goal: kernel.Goal, budget_check=lambda: None, depth: int = 1) -> cert.SignSplit | None:
    """A :class:`~toolkit.proof.certificates.SignSplit` for a semidefinite claim: the arguments of the non-smooth
    terms the sign rules cannot bound (those with the claim's wrong sign first), each case's expression with its
    non-smooth functions decided there and proved by :func:`proofs`."""
    if goal.sign not in ("positive semidefinite", "negative semidefinite"):
        return None
    f = goal.expr
    if not f.atoms(*kernel.NONSMOOTH):
        return None
    sign = -1 if goal.sign.startswith("negative") else 1
    rules = goal.rules()
    wrong = [t for t in sp.Add.make_args(sp.expand(sign * f)) if t.as_coeff_Mul()[0] < 0]
    for u in split_points([f], prefer=wrong)[:SPLIT_TRIES]:
        budget_check()
        signs = _cases_of(goal, u, rules)
        if signs is None:
            continue
        cases = []
        for s in signs:
            extra = kernel._case_constraints(u, s, goal.env())
            inner = rules.with_constraints(extra)
            try:
                decided = kernel._decided(f, inner)
            except (kernel._UndefinedHere, kernel.Rejected):
                break
            sub = replace(goal, expr=decided, constraints=goal.constraints + extra)
            proof = _first_proof(sub, budget_check, depth, inner)
            if proof is None:
                break
            cases.append((s, proof))
        else:
            return cert.SignSplit(u, tuple(cases))
    return None
