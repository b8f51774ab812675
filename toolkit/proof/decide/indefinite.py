"""Proposals for an indefinite claim: a minor of negative determinant, witnesses of both signs, and refutations.

An indefinite claim holds when f takes both signs: a 2x2 principal minor of its quadratic form with negative
determinant (:class:`~toolkit.proof.certificates.QuadraticIndefinite`), or two witness points, one of each sign
(:func:`_witness`, :class:`~toolkit.proof.certificates.Witnesses`).  It is refuted by values of the other symbols
at which f is semidefinite in the states (:func:`_semidefinite_instances`,
:class:`~toolkit.proof.certificates.SemidefiniteAt`).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np
import sympy as sp

from toolkit.proof import certificates as cert
from toolkit.proof import kernel
from toolkit.proof.decide.forms import _form_proofs, quadratic_matrix, signed_form
from toolkit.proof.decide.sampling import SAMPLES, SEED, _evaluate, _inside, _rational_points, _space, points


def _indefinite(f, states, env) -> Iterator[cert.Certificate]:
    Q = quadratic_matrix(f, states)
    if Q is not None:
        n = len(states)
        for i, j in itertools.combinations(range(n), 2):
            minor = signed_form(-(Q[i, i] * Q[j, j] - Q[i, j] ** 2), env, strict=True)
            if minor is not None:
                yield cert.QuadraticIndefinite(Q, i, j, minor)
                break
    others = sorted((f.free_symbols | {s for c in getattr(env, "constraints", ()) for s in c.expr.free_symbols})
                    - set(states), key=str)
    pos, neg = _witness(f, states, env, others, 1), _witness(f, states, env, others, -1)
    if pos is not None and neg is not None:
        yield cert.Witnesses(pos[0], neg[0], pos[1], neg[1])
    yield from _semidefinite_instances(f, states, env, others)


def _witness(f, states, env, others, sign):
    """A point of the given sign: unit and diagonal directions (symbolic values certified for every parameter), or
    sampled rational points when there are no other symbols."""
    directions = []
    for k in range(1, min(len(states), 2) + 1):
        for idx in itertools.combinations(range(len(states)), k):
            for signs in itertools.product((1, -1), repeat=k):
                for scale in (1, sp.Rational(1, 2), 2):
                    w = [sp.Integer(0)] * len(states)
                    for i, s in zip(idx, signs, strict=True):
                        w[i] = s * scale
                    directions.append(w)
    for w in directions:
        point = dict(zip(states, w, strict=True))
        if not _inside(point, env):
            continue
        value = sp.expand(sign * f.xreplace(point))
        value_terms = signed_form(value, env, strict=True)
        if value_terms is not None:
            return tuple(point.items()), value_terms
    if not others:
        cols = points(env, list(states), SAMPLES, SEED + (1 if sign > 0 else 2))
        vals = _evaluate(f, list(states), cols) if states else np.array([])
        for i in np.flatnonzero(np.isfinite(vals) & (sign * vals > 0))[:3]:
            for p in _rational_points(cols, int(i)):
                value = sign * f.xreplace(p)
                return tuple(p.items()), cert.Terms((value,), True)
    return None


def _semidefinite_instances(f, states, env, others) -> Iterator[cert.SemidefiniteAt]:
    """Assignments of the non-state symbols (zeros of the real ones first) at which f is semidefinite (with no
    other symbols, the empty assignment: f semidefinite on the box and region)."""
    if not others:
        yield from _semidefinite_at({}, f, states, env)
        return
    simple = {}
    for s in others:
        v = env[s]
        if v.lower is not None or v.upper is not None or v.sign != "real":
            simple = None
            break
        simple[s] = sp.Integer(0)
    candidates = []
    base = {s: (sp.Integer(0) if env[s].sign == "real" and env[s].lower is None and env[s].upper is None
                else None) for s in others}
    cols = points(env, others, 8, SEED + 3)
    for i in range(8):
        p = next(_rational_points(cols, i))
        candidates.append({s: (base[s] if base[s] is not None else p[s]) for s in others})
        candidates.append(p)
    if simple:
        candidates.insert(0, simple)
    tried = set()
    for p in candidates:
        key = tuple(sorted((str(k), v) for k, v in p.items()))
        if key in tried:
            continue
        tried.add(key)
        if not _inside(p, env):
            continue
        yield from _semidefinite_at(p, f, states, env)


def _semidefinite_at(p: dict, f, states, env) -> Iterator[cert.SemidefiniteAt]:
    fp = sp.expand(f.xreplace(p))
    state_env = {s: env[s] for s in states}
    if not kernel.Signs(state_env).real(fp):  # the kernel needs the instance to be a defined real
        return
    region = tuple(kernel.Constraint(c.expr.xreplace(p), c.strict, c.kind)
                   for c in getattr(env, "constraints", ()) if c.expr.free_symbols & set(states))
    for kind in ("positive semidefinite", "negative semidefinite"):
        inner = kernel.Goal("sign", tuple(state_env.values()), fp, kind, tuple(states), constraints=region)
        c = _semidefinite_form(inner)
        if c is not None:
            yield cert.SemidefiniteAt(tuple(sorted(p.items(), key=lambda kv: str(kv[0]))), kind, c)


def _semidefinite_form(goal: kernel.Goal) -> cert.Sylvester | cert.Terms | None:
    """The first of the two certificates that :class:`~toolkit.proof.certificates.SemidefiniteAt` carries which
    :func:`sign_candidates` finds for a semidefinite goal: Sylvester's minors, else a signed form.  (Only these two
    are built: the sampling, the SDP and the z3 search that ``sign_candidates`` runs around them give nothing that
    the instance could carry.)"""
    env = _space(goal)
    raw = (-1 if goal.sign.startswith("negative") else 1) * goal.expr
    return next(_form_proofs(sp.expand(raw), raw, tuple(goal.states), env, False), None)
