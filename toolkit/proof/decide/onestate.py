"""One state carries a sign claim: its interval split into pieces, each proved on its own (interval analysis).

:func:`_one_state` proves g >= 0 (> 0, or without the origin for a definite claim) for x in its interval: by the
sign rules on the whole interval, or by a case split at 0 and at a few cut points
(:class:`~toolkit.proof.certificates.Cases`), within a shared budget of piece attempts (:class:`_Effort`).  Each
piece (:func:`_piece_proof`) is proved by the sign rules, by interval boxes (:func:`_taylor_or_enclosure_boxes`:
ball enclosures by bisection, and Taylor boxes of the first non-vanishing order at the zeros the claim allows,
:class:`~toolkit.proof.certificates.Boxes`), by a factor of strict sign, or by monotonicity from a finite end
(:class:`~toolkit.proof.certificates.Monotone`: the derivative's sign, itself proved by a one-state analysis).
"""

from __future__ import annotations

import itertools

import sympy as sp

from toolkit.proof import certificates as cert
from toolkit.proof import kernel
from toolkit.proof.decide.forms import _signed_factors, signed_form
from toolkit.proof.decide.sampling import Space, _signs


def _first_nonzero_derivative(g: sp.Expr, x: sp.Symbol, c: sp.Expr, top: int = 8) -> int | None:
    for m in range(top + 1):
        try:
            if not kernel.is_zero(sp.diff(g, x, m).xreplace({x: c})):
                return m
        except Exception:  # a rejection or a SymPy refusal: no Taylor box here
            return None
    return None


def _is_zero(e: sp.Expr) -> bool:
    try:
        return kernel.is_zero(e)
    except Exception:  # a rejection or a SymPy refusal (PolynomialError): not shown to be 0
        return False


_BOX_BUDGET = 400


def _taylor_or_enclosure_boxes(g, x, lo, hi, strict: bool, excluded: set, depth: int = 10):
    """Boxes for :class:`~toolkit.proof.certificates.Boxes` on [lo, hi] by bisection: plain enclosures, and Taylor
    boxes at the zeros of g that the claim allows (0 when it is excluded or the claim is weak, and the piece's
    ends), of the first non-vanishing order there."""
    centers = []
    for c in ({sp.Integer(0), lo, hi} if not g.atoms(*kernel.JUMPS) else ()):  # Taylor boxes need g continuous
        if bool(sp.N(lo - c, 30) <= 0) and bool(sp.N(hi - c, 30) >= 0) and _is_zero(g.xreplace({x: c})):
            m = _first_nonzero_derivative(g, x, c)
            if m:
                centers.append((c, m))
    todo, done, spent = [(lo, hi, 0)], [], 0
    while todo:
        a, b, d = todo.pop()
        spent += 1
        if spent > _BOX_BUDGET:
            return None
        ball = kernel._enclose_box(g, x, a, b)
        if ball is not None and (ball > 0 or (not strict and ball >= 0)):
            done.append((a, b, 0, sp.Integer(0)))
            continue
        placed = False
        for c, m in centers:
            if not (bool(sp.N(a - c, 30) <= 0) and bool(sp.N(b - c, 30) >= 0)):
                continue
            if m % 2 == 1 and c != a and c != b:
                continue
            slope = kernel._enclose_box(sp.diff(g, x, m), x, a, b)
            if slope is None:
                continue
            side = slope if (m % 2 == 0 or c == a) else -slope
            if side > 0 or (not strict and side >= 0):
                done.append((a, b, m, c))
                placed = True
                break
        if placed:
            continue
        if d >= depth:
            return None
        holds0 = bool(sp.N(a, 30) < 0 < sp.N(b, 30))
        mid = sp.Integer(0) if holds0 else (a + b) / 2
        todo.extend([(a, mid, d + 1), (mid, b, d + 1)])
    return tuple(sorted(done, key=lambda box: float(sp.N(box[0], 30))))


class _Effort:
    """What one one-state analysis may still spend: piece attempts (each a few SymPy rewrites and enclosures)."""

    def __init__(self, pieces: int = 80):
        self.pieces = pieces

    def spend(self) -> bool:
        self.pieces -= 1
        return self.pieces >= 0


def _piece_proof(g, x, space: Space, lo, hi, lo_closed, hi_closed, strict, excluded, depth, effort: _Effort):
    """A proof that g >= 0 (> 0) on the piece: sign rules, interval boxes, or monotonicity from a finite end."""
    if not effort.spend():
        return None
    inner = space.restricted(x, lo, hi)
    terms = signed_form(g, inner, strict)
    if terms is not None and _ends_ok(g, x, space, lo, hi, lo_closed, hi_closed, strict, excluded):
        return terms
    if depth <= 0:
        return None
    if lo is not None and hi is not None and g.free_symbols == {x}:
        boxes = _taylor_or_enclosure_boxes(g, x, lo, hi, strict, excluded)
        if boxes is not None:
            return cert.Boxes(boxes)
    # g = c h with c of strict sign on the piece: h's sign there (and g's own at the closed ends)
    split = _signed_factors(sp.factor_terms(g), _signs(inner))  # common factors only: factor() costs too much here
    if split is not None and split[1].free_symbols and \
            _ends_ok(g, x, space, lo, hi, lo_closed, hi_closed, strict, excluded):
        factor, rest = split
        sub = _piece_proof(rest, x, space, lo, hi, False, False, strict, excluded, depth - 1, effort)
        if sub is not None:
            return cert.PositiveFactor(factor, rest, sub)
    if g.atoms(*kernel.JUMPS):  # monotonicity integrates g', which the kernel refuses for a g that may jump
        return None
    for anchor_is_lower, anchor in ((True, lo), (False, hi)):
        if anchor is None or not _in_closure(anchor, space[x]):
            continue
        at = g.xreplace({x: anchor})
        rules = _signs(space)
        s_at = rules.sign(at)
        if not s_at <= kernel.NONNEG:
            continue
        slope = (1 if anchor_is_lower else -1) * sp.diff(g, x)
        if not slope.atoms(*kernel.NONSMOOTH):  # SymPy's simplify writes sign(x) as a Piecewise
            slope = sp.simplify(slope)
        else:
            slope = slope.replace(lambda m: m.is_Mul, _tanh_factors)  # d log cosh u = tanh u du
        strict_slope = strict and s_at != kernel.POS
        path = Space(inner, [c for c in inner.constraints if x not in c.expr.free_symbols])  # as the kernel checks
        sub = _one_state(slope, x, path, strict_slope, False, depth - 1, effort)
        if sub is not None:
            return cert.Monotone(anchor_is_lower, sub)
    return None


def _tanh_factors(m: sp.Expr) -> sp.Expr:
    """A product with sinh(u) and 1/cosh(u) written with tanh(u) (the form the sign rules bound)."""
    factors = list(m.args)
    for f in list(factors):
        if f.func is sp.sinh:
            den = sp.cosh(f.args[0]) ** -1
            if den in factors:
                factors.remove(f)
                factors.remove(den)
                factors.append(sp.tanh(f.args[0]))
    return sp.Mul(*factors)


def _in_closure(e, v) -> bool:
    lo_ok = v.lower is None or bool(sp.N(e - v.lower, 30) >= 0)
    hi_ok = v.upper is None or bool(sp.N(v.upper - e, 30) >= 0)
    return lo_ok and hi_ok


def _ends_ok(g, x, space, lo, hi, lo_closed, hi_closed, strict, excluded) -> bool:
    rules = _signs(space)
    v = space[x]
    for end, closed in ((lo, lo_closed), (hi, hi_closed)):
        if not closed or end is None or end in excluded:
            continue
        if (v.lower is not None and not bool(sp.N(end - v.lower, 30) > 0)) or (
                v.upper is not None and not bool(sp.N(v.upper - end, 30) > 0)):
            continue  # the end lies outside the declared interval: not part of the claim
        s_end = rules.sign(g.xreplace({x: end}))
        if not (s_end == kernel.POS or (not strict and s_end <= kernel.NONNEG)):
            return False
    return True


def _one_state(g, x, space: Space, strict: bool, without_origin: bool, depth: int = 3,
               effort: _Effort | None = None):
    """A certificate that g >= 0 (> 0; without the origin for a definite claim) for x in its interval: the sign
    rules on the whole interval, or a case split at 0 (and at a few cut points) proved piece by piece, within a
    shared budget of piece attempts."""
    effort = effort or _Effort()
    whole = signed_form(g, space, strict)
    if whole is not None and not without_origin:
        return whole
    v = space[x]
    L, H = v.lower, v.upper
    excluded = {sp.Integer(0)} if without_origin else set()
    zero_inside = (L is None or bool(sp.N(L, 30) < 0)) and (H is None or bool(sp.N(H, 30) > 0))
    cuts = [sp.Integer(0)] if zero_inside else []
    layouts = [cuts]
    for r in (1, 2, 5, 10, 100):
        extra = [c for c in (-r, r) if (L is None or sp.N(L, 30) < c) and (H is None or sp.N(H, 30) > c)]
        layouts.append(sorted({*cuts, *map(sp.Integer, extra)}, key=float))
    for cut_points in layouts:
        ends = [L, *cut_points, H]
        pieces = []
        for a, b in itertools.pairwise(ends):
            lo_closed = a is not None and not (a == 0 and without_origin) and a != L
            hi_closed = b is not None and not (b == 0 and without_origin) and b != H
            proof = _piece_proof(g, x, space, a, b, lo_closed, hi_closed, strict, excluded, depth, effort)
            if proof is None:
                break
            pieces.append(cert.Piece(a, b, lo_closed, hi_closed, proof))
        else:
            if len(pieces) == 1 and isinstance(pieces[0].proof, cert.Terms) and not without_origin:
                return pieces[0].proof
            return cert.Cases(x, tuple(pieces))
    return None
