"""Decision procedures: they *propose* certificates and counterexamples; the kernel decides.

Nothing here returns a verdict.  :func:`candidates` yields certificates for a goal, cheapest first; the caller
(:meth:`toolkit.proof.Proof.check`) hands each to :func:`toolkit.proof.kernel.check` and reports the first one the
kernel accepts.  The procedures may use heuristics, SymPy's simplifier, floating point and seeded random search,
because a wrong proposal is rejected by the kernel and at worst leaves the claim ``inconclusive``.

Modules
-------
This package holds the two entry points, :func:`sign_candidates` and :func:`identity_candidates` (with
:func:`candidates` choosing between them and :func:`residual` for the report); the procedures are in its modules,
by family, and every public name is importable from here as well:

* :mod:`~toolkit.proof.decide.sampling`: seeded numerical sampling of a goal's domain (:class:`Space`,
  :func:`points`, :func:`violations`);
* :mod:`~toolkit.proof.decide.forms`: proofs from a claim's form: signed terms, Sylvester's minors, zero sets of
  definite claims;
* :mod:`~toolkit.proof.decide.onestate`: one state carries the claim: interval case splits, Taylor and enclosure
  boxes, monotonicity;
* :mod:`~toolkit.proof.decide.combined`: certificates from proofs of sub-goals: separable sums, positive factors,
  sign splits of non-smooth functions;
* :mod:`~toolkit.proof.decide.kinks`: points at and off the kinks of non-smooth functions;
* :mod:`~toolkit.proof.decide.exactpoints`: exact points: witnesses of non-empty sets, and the counterexamples
  that sampling misses (thin sets, exact bounds, null directions, multiples of pi, far out);
* :mod:`~toolkit.proof.decide.indefinite`: indefinite claims.

Beside them, :mod:`toolkit.proof.sos` (sums of squares by SDP, rounded to exact rationals) and
:mod:`toolkit.proof.realsearch` (z3 models of a claim's negation).  The kernel imports none of this (an
import-linter contract in pyproject.toml).  A name is looked up in the module that defines it: to replace a
procedure, patch it there (the caller :mod:`toolkit.proof.document` looks up :func:`candidates`,
:func:`witness_point` and :func:`residual` here).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import sympy as sp

from toolkit.proof import certificates as cert
from toolkit.proof import kernel, realsearch, sos
from toolkit.proof.decide.combined import (
    SPLIT_TRIES,
    _positive_factor,
    identity_split,
    proofs,
    separable,
    sign_split,
    split_points,
)
from toolkit.proof.decide.exactpoints import (
    _HALF,
    BOUNDARY_OFFSETS,
    FAR_POINTS,
    THIN_FRACTIONS,
    _angle_counterexamples,
    _inside_value,
    _interval,
    _nullspace_counterexamples,
    _unit_counterexamples,
    boundary_counterexamples,
    constraint_point,
    far_counterexamples,
    nonpositive_direction,
    origin_counterexamples,
    thin_counterexamples,
    witness_point,
)
from toolkit.proof.decide.forms import _form_proofs, quadratic_matrix, signed_form, term_forms
from toolkit.proof.decide.indefinite import _indefinite
from toolkit.proof.decide.kinks import KINK_OFFSETS, KINK_TRIES, kink_points, regular_point
from toolkit.proof.decide.onestate import _one_state
from toolkit.proof.decide.sampling import SAMPLES, SEED, Space, _signs, _space, points, violations

__all__ = [
    "BOUNDARY_OFFSETS", "FAR_POINTS", "KINK_OFFSETS", "KINK_TRIES", "SAMPLES", "SEED", "SPLIT_TRIES",
    "THIN_FRACTIONS", "Space", "boundary_counterexamples", "candidates", "constant_candidates", "constraint_point",
    "far_counterexamples", "identity_candidates", "identity_split", "kink_points", "nonpositive_direction",
    "origin_counterexamples", "points", "proofs", "quadratic_matrix", "regular_point", "residual", "separable",
    "sign_candidates", "sign_split", "signed_form", "split_points", "term_forms", "thin_counterexamples",
    "violations", "witness_point",
]


def sign_candidates(goal: kernel.Goal, budget_check=lambda: None) -> Iterator[cert.Certificate]:
    """Certificates for a sign goal, then counterexamples (each checked by the kernel by the caller)."""
    env = _space(goal)
    f = goal.expr
    states = tuple(goal.states)
    if goal.sign == "indefinite":
        yield from _indefinite(f, states, env)
        return
    sign = -1 if goal.sign.startswith("negative") else 1
    definite = goal.sign.endswith(" definite")
    raw = sign * f  # as written: sums of squares keep their squares
    g = sp.expand(raw)
    every = set(f.free_symbols) | set(states)
    # cheap refutations first: a missing state, a sampled point, an exact null direction
    if definite:
        yield from _unit_counterexamples(g, states, env)
        yield from origin_counterexamples(g, states, env)
        yield from _angle_counterexamples(g, states, env)
    yield from violations(g, env, (lambda v: v <= 0) if definite else (lambda v: v < 0), symbols=every)
    yield from thin_counterexamples(g, states, env, every)
    yield from kink_points(g, env, every)
    budget_check()

    def null_directions() -> Iterator[cert.Counterexample]:  # between Sylvester's minors and the signed terms
        yield from _nullspace_counterexamples(g, states, env, definite)
        budget_check()

    yield from _form_proofs(g, raw, states, env, definite, null_directions)
    budget_check()
    # one state carries the claim: split its interval (monotonicity, Taylor and interval boxes)
    for x in states:
        if all(s == x or s not in g.free_symbols for s in states):
            one = _one_state(g, x, env, strict=definite, without_origin=definite)
            if one is not None:
                yield one
            break
    budget_check()
    # f = c h with c > 0: h carries the claim; a sum of parts in disjoint states: each part in its own; a split on
    # the sign of a non-smooth function's argument (every proof needs f defined on the whole domain)
    one_carrier = sum(1 for x in states if x in g.free_symbols) <= 1  # the case split took its factors already
    if _signs(env).real(f):
        for combined in (None if one_carrier else _positive_factor, separable, sign_split if not definite else None):
            found = combined(goal, budget_check) if combined is not None else None
            if found is not None:
                yield found
    budget_check()
    # counterexamples that sampling misses: just inside an exact bound, far out along one unbounded state
    yield from boundary_counterexamples(g, states, env, every)
    yield from far_counterexamples(g, states, env)
    budget_check()
    # a sum-of-squares decomposition (SDP, rounded to exact rationals) for polynomial claims
    if all(env[s].lower is None and env[s].upper is None for s in states):
        found = sos.certificate(raw, states, env.constraints, definite)
        if found is not None:
            yield found
    budget_check()
    # exact real algebra: a z3 model of the claim's negation (zeros that sampling never hits, such as b = 1)
    yield from realsearch.counterexamples(goal)


def identity_candidates(goal: kernel.Goal) -> Iterator[cert.Certificate]:
    """The normal-form certificate, then counterexamples of each differing entry: sampled points, then (for an
    identity) the kinks of its non-smooth functions."""
    if goal.kind == "derivative":
        try:
            kinks = kernel.derivative_kinks(goal)
        except kernel.Rejected:
            kinks = ()
        yield cert.ChainRule(regular_point(goal, kinks) if kinks else ())
    else:
        kinks = ()
        yield cert.NormalForm()
    try:
        diff = kernel._identity_difference(goal)
    except kernel.Rejected:
        return
    split_entries = list(diff) if isinstance(diff, sp.MatrixBase) else [diff]
    if any(e.atoms(*kernel.NONSMOOTH) for e in split_entries):
        try:
            split = identity_split(goal, split_entries)
        except kernel.Rejected:
            split = None
        if split is not None:
            yield (cert.ChainRule(regular_point(goal, kinks) if kinks else (), split) if goal.kind == "derivative"
                   else split)
    env = _space(goal)
    entries = list(diff) if isinstance(diff, sp.MatrixBase) else [diff]
    # a derivative claim is refuted only off its kinks: the point must give their symbols too
    at_kinks = set().union(*(kk.free_symbols for kk in kinks)) if kinks else set()
    for k, raw in enumerate(entries):
        entry = sp.expand(raw)
        if entry == 0:
            continue
        # a difference free of every symbol (exp(2x) - (exp(2x) + 1) is -1) is refuted at any point: give one for
        # the claim's states, so the counterexample names the point it was checked at
        where = (raw.free_symbols or {v.symbol for v in goal.variables if v.is_state}) | at_kinks
        for c in violations(entry, env, lambda v: np.abs(v) > 0, tries=3, symbols=where):
            yield cert.Counterexample(c.point, k)
        # at a kink of V or the rates a derivative claim says nothing (the kernel refuses such a point); the kinks of
        # the claimed value are points like any other
        for c in kink_points(entry, env, where):
            yield cert.Counterexample(c.point, k)
    if goal.kind == "identity" and len(entries) == 1:
        yield from constant_candidates(goal, entries[0])
    yield from realsearch.counterexamples(goal)


def constant_candidates(goal: kernel.Goal, d: sp.Expr) -> Iterator[cert.ConstantOnInterval]:
    """For an identity whose difference has no non-smooth function: each symbol of it, anchored at a simple point of
    its interval (1, 0, 2 or the middle of a bounded one), for the kernel's derivative-0 argument."""
    if d.atoms(*kernel.NONSMOOTH) or sp.expand(d) == 0:
        return
    env = goal.env()
    for x in sorted(d.free_symbols, key=str):
        if x not in env:
            continue
        found = _interval(x, env, [c for c in goal.constraints if x in c.expr.free_symbols], {})
        if found is None:
            continue
        lo, _a, hi, _b = found
        for anchor in (sp.Integer(1), sp.Integer(0), sp.Integer(2), _inside_value(lo, hi, _HALF, False)):
            if (lo is None or kernel.NUMBERS.sign(anchor - lo) == kernel.POS) and \
                    (hi is None or kernel.NUMBERS.sign(hi - anchor) == kernel.POS):
                yield cert.ConstantOnInterval(x, anchor)
                break


def candidates(goal: kernel.Goal, budget_check=lambda: None) -> Iterator[cert.Certificate]:
    """Everything worth handing to the kernel for ``goal``, cheapest first."""
    if goal.kind in ("identity", "derivative"):
        yield from identity_candidates(goal)
    else:
        yield from sign_candidates(goal, budget_check)


def residual(goal: kernel.Goal) -> str:
    """What was left undecided, for the report: the difference (identities) or the expression (sign claims)."""
    try:
        e = kernel._identity_difference(goal) if goal.kind != "sign" else goal.expr
    except kernel.Rejected as exc:
        return str(exc)
    return str(e if isinstance(e, sp.MatrixBase) else sp.expand(e))
