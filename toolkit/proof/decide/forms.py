"""Proofs from the form of a sign claim: signed terms, Sylvester's minors, and the zero sets of definite claims.

* :func:`term_forms`: rewrites of f >= 0 (> 0) into terms whose signs the kernel's sign rules see: the terms as
  written and expanded, cosines completed to ``c (1 - cos x)``, a division ``f = q g + r`` by a constraint
  ``g > 0``, f factored or cancelled as one term (:class:`~toolkit.proof.certificates.Terms`);
  :func:`_signed_factors` splits off the factors of strict sign.
* :func:`_sylvester`: a quadratic form x^T Q x (:func:`quadratic_matrix`) with its leading principal minors > 0
  (definite) or all its principal minors >= 0 (semidefinite), each minor itself signed terms
  (:class:`~toolkit.proof.certificates.Sylvester`).
* :func:`_definite`: signed terms with a zero set (:class:`~toolkit.proof.certificates.Definite`): separators
  ``c g^(2k)`` among the terms (``1 - cos a`` read as ``2 sin(a/2)^2``; a quadratic part completed to squares,
  :func:`_completed_squares`) whose common zeros are only the origin, shown by blocks of states: linear (a minor
  of strict sign) or one bounded state (interval boxes by bisection, :func:`_boxes`).
* :func:`_form_proofs`: these in the order every caller tries them.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Iterator, Sequence

import sympy as sp

from toolkit.proof import certificates as cert
from toolkit.proof import kernel
from toolkit.proof.decide.sampling import _signs


def term_forms(e: sp.Expr, env, strict: bool) -> Iterator[cert.Terms]:
    """:class:`Terms` certificates that ``e >= 0`` (``> 0``) from rewrites whose signs the kernel's rules see: the
    expanded terms, the terms with cosines completed to ``c (1 - cos x)``, and ``e`` itself, factored or cancelled,
    as one term."""
    rules = _signs(env)

    def ok(terms) -> bool:
        signs = [rules.sign(t) for t in terms]
        return all(s <= kernel.NONNEG for s in signs) and (not strict or any(s == kernel.POS for s in signs))

    as_written = sp.Add.make_args(e)  # before expanding: sums of squares keep their squares
    if len(as_written) > 1 and ok(as_written):
        yield cert.Terms(tuple(as_written), strict)
    expanded = sp.expand(e)
    terms = sp.Add.make_args(expanded)
    if ok(terms):
        yield cert.Terms(tuple(terms), strict)
    completed = _complete_cosines(expanded, rules)
    if completed is not None and ok(completed):
        yield cert.Terms(tuple(completed), strict)
    for c in getattr(env, "constraints", ()):  # e = q g + r for a constraint g > 0: terms q g and r
        for q, r in _divisions(expanded, c.expr):
            head = sp.Mul(q, c.expr, evaluate=False) if q != 1 else c.expr
            for parts in ([head, *sp.Add.make_args(r)], [head, r]):  # the remainder's terms, or itself
                parts = [p for p in parts if p != 0]
                if ok(parts):
                    yield cert.Terms(tuple(parts), strict)
                    break
    forms = [e]
    for rewrite in (sp.factor, sp.cancel, lambda x: sp.factor(sp.cancel(x))):
        try:
            forms.append(rewrite(e))
        except (sp.PolynomialError, NotImplementedError, TypeError):  # pragma: no cover - SymPy refusals
            continue
    for form in forms:
        if ok([form]):
            yield cert.Terms((form,), strict)
            return


def _completed_squares(e: sp.Expr, rules: kernel.Signs) -> list[sp.Expr] | None:
    """``e`` as d_k (x_k + sum_i l_ik x_i)^2 terms of its quadratic part in the states (symmetric elimination, in
    the states' order or reversed, each pivot of strict sign by the sign rules) plus its other terms with cosines
    completed: x^T P x / 2 + a (1 - cos x1) with a cross term; None when there is no such part."""
    states = sorted((s for s in e.free_symbols if s in rules.env and rules.env[s].is_state), key=str)
    if not 2 <= len(states) <= 4:
        return None
    terms = sp.Add.make_args(e)
    if len(terms) > 24:
        return None
    quadratic, rest = [], []
    for term in terms:
        try:
            poly = sp.Poly(term, *states)
        except sp.PolynomialError:
            rest.append(term)
            continue
        if poly.is_homogeneous and poly.total_degree() == 2:
            quadratic.append(term)
        else:
            rest.append(term)
    if all(t.is_polynomial(*states) for t in rest):
        return None  # a polynomial: Sylvester's minors and the SDP see its quadratic part
    if not any(sum(1 for s in states if s in t.free_symbols) == 2 for t in quadratic):
        return None  # no cross term: the plain terms already show their signs
    Q = quadratic_matrix(sp.Add(*quadratic), states)
    if Q is None:
        return None
    completed = _complete_cosines(sp.Add(*rest), rules) if rest else []
    others = completed if completed is not None else list(sp.Add.make_args(sp.Add(*rest)))
    for order in (list(range(len(states))), list(reversed(range(len(states))))):
        M = sp.Matrix(Q).extract(order, order)
        xs = [states[i] for i in order]
        n = len(xs)
        L = sp.eye(n)
        d = []
        for k in range(n):
            dk = sp.cancel(M[k, k] - sum(L[k, j] ** 2 * d[j] for j in range(k)))
            if dk == 0 or rules.sign(sp.factor(dk)) != kernel.POS:
                break
            d.append(sp.factor(dk))
            for i in range(k + 1, n):
                L[i, k] = sp.cancel((M[i, k] - sum(L[i, j] * L[k, j] * d[j] for j in range(k))) / dk)
        else:
            terms = [d[k] * (xs[k] + sum(L[i, k] * xs[i] for i in range(k + 1, n))) ** 2 for k in range(n)]
            return terms + [t for t in others if t != 0]
    return None


def _divide(e: sp.Expr, g: sp.Expr, gens: Sequence[sp.Symbol] | None = None) -> tuple[sp.Expr | None, sp.Expr]:
    """Polynomial division e = q g + r in g's variables, in the order ``gens`` (None when they are not
    polynomials)."""
    gens = list(gens) if gens is not None else sorted(g.free_symbols, key=str)
    if not gens:
        return None, e
    try:
        q, r = sp.div(sp.Poly(e, *gens), sp.Poly(g, *gens))
    except (sp.PolynomialError, sp.GeneratorsNeeded, sp.CoercionFailed):
        return None, e
    return sp.factor(q.as_expr()), r.as_expr()


def _divisions(e: sp.Expr, g: sp.Expr) -> Iterator[tuple[sp.Expr, sp.Expr]]:
    """The divisions e = q g + r (q != 0) in each order of g's variables (up to three; the leading term decides what
    is divided out), each once."""
    gens = sorted(g.free_symbols, key=str)
    orders = itertools.permutations(gens) if len(gens) <= 3 else [gens]
    seen = set()
    for order in orders:
        q, r = _divide(e, g, order)
        if q is None or q == 0 or (q, r) in seen:
            continue
        seen.add((q, r))
        yield q, r


def signed_form(e: sp.Expr, env, strict: bool) -> cert.Terms | None:
    """The first of :func:`term_forms`, or None."""
    return next(term_forms(e, env, strict), None)


def _complete_cosines(e: sp.Expr, rules: kernel.Signs) -> list[sp.Expr] | None:
    """Rewrite ``sum q_i cos(a_i) + rest`` as ``sum (-q_i)(1 - cos a_i) + (rest + sum q_i)``: the form in which
    ``c (1 - cos x)`` terms show their sign."""
    cos_terms, rest = [], []
    for term in sp.Add.make_args(e):
        cs = [f for f in sp.Mul.make_args(term) if f.func is sp.cos]
        if len(cs) == 1:
            q = term / cs[0]
            if not q.has(sp.cos) and not q.has(sp.sin):
                cos_terms.append((q, cs[0]))
                continue
        rest.append(term)
    if not cos_terms:
        return None
    out = [-q * (1 - c) for q, c in cos_terms]
    remainder = sp.expand(sp.Add(*rest) + sp.Add(*(q for q, _ in cos_terms)))
    if remainder != 0:
        out.extend(sp.Add.make_args(remainder))
    return out


def quadratic_matrix(expr: sp.Expr, states: Sequence[sp.Symbol]) -> sp.ImmutableMatrix | None:
    """The symmetric Q with ``expr == x^T Q x``, or None if ``expr`` is not a quadratic form in ``states``."""
    expr = sp.expand(expr)
    try:
        poly = sp.Poly(expr, *states)
    except sp.PolynomialError:
        return None
    if poly.is_zero or any(sum(m) != 2 for m in poly.monoms()):
        return None
    return sp.ImmutableMatrix(sp.hessian(expr, states) / 2)


def _sylvester(g: sp.Expr, states, env, definite: bool) -> cert.Sylvester | None:
    Q = quadratic_matrix(g, states)
    if Q is None:
        return None
    n = len(states)
    sets = [tuple(range(k)) for k in range(1, n + 1)] if definite else \
        [idx for k in range(1, n + 1) for idx in itertools.combinations(range(n), k)]
    minors = []
    for idx in sets:
        m = sp.Matrix(Q).extract(list(idx), list(idx)).det(method="berkowitz")
        mc = signed_form(m, env, strict=definite)
        if mc is None:
            return None
        minors.append(mc)
    return cert.Sylvester(Q, tuple(minors))


def _signed_factors(form: sp.Expr | None, rules: kernel.Signs) -> tuple[sp.Expr, sp.Expr] | None:
    """(c, h) with form = c h and c the product of the factors of ``form`` of strict sign by the sign rules (a
    negative one negated, and h with it), or None."""
    if form is None or not form.is_Mul:
        return None
    chosen, rest, flip = [], [], 1
    for q in form.args:
        s = rules.sign(q) if not q.is_number and rules.real(q) else None
        if s == kernel.POS:
            chosen.append(q)
        elif s == kernel.NEG:
            chosen.append(-q)
            flip = -flip
        else:
            rest.append(q)
    if not chosen:
        return None
    return sp.Mul(*chosen), flip * sp.Mul(*rest)


def _factor(e: sp.Expr) -> sp.Expr | None:
    try:
        return sp.factor(e)
    except (sp.PolynomialError, NotImplementedError, TypeError):  # pragma: no cover - SymPy refusals
        return None


def _separator(index: int, term: sp.Expr, rules: kernel.Signs) -> list[tuple[cert.Separator, sp.Expr]]:
    """Ways to read ``term`` as coefficient * g**(2k) with coefficient > 0 (and the rewritten term); a factor
    ``1 - cos(a)`` is read as ``2 sin(a/2)**2``."""
    out = []
    for form, as_written in ((term, False), (sp.factor(term), False), (term, True)):
        factors = sp.Mul.make_args(form)
        chosen = [f for f in factors if rules.sign(f) == kernel.POS and not (f.is_Pow and f.exp.is_even)]
        coeff = sp.Mul(*chosen)
        # cancelled, or the other factors as written (cancel expands b^2 (x1 + x2/b)^2)
        rest = sp.Mul(*(f for f in factors if f not in chosen)) if as_written else sp.cancel(form / coeff)
        if rest.is_Pow and rest.exp.is_Integer and rest.exp.is_even and rest.exp > 0:
            out.append((cert.Separator(index, coeff, rest.base, int(rest.exp)), term))
            break
        squares = sp.Mul.make_args(rest)
        if len(squares) > 1 and all(f.is_Pow and f.exp == 2 for f in squares):
            out.append((cert.Separator(index, coeff, sp.Mul(*(f.base for f in squares)), 2), term))
            break
        half = sp.expand(rest)
        cosines = [a for a in half.atoms(sp.cos)]
        if len(cosines) == 1 and sp.expand(half - (1 - cosines[0])) == 0:
            g = sp.sin(cosines[0].args[0] / 2)
            out.append((cert.Separator(index, 2 * coeff, g, 2), 2 * coeff * g**2))
            break
    return out


def _boxes(g: sp.Expr, x: sp.Symbol, lo: sp.Expr, hi: sp.Expr, depth: int = 14):
    """Boxes covering [lo, hi] (exact ends) that the kernel's interval block accepts, by bisection; None if
    ``depth`` bisections do not get there."""
    dg = sp.diff(g, x)
    done, todo = [], [(lo, hi, 0)]
    while todo:
        a, b, d = todo.pop()
        ball = kernel._enclose_box(g, x, a, b)
        if ball is not None and not ball.contains(0):
            done.append((a, b))
            continue
        slope = kernel._enclose_box(dg, x, a, b)
        monotone = slope is not None and not slope.contains(0)
        if monotone and (bool(a <= 0 <= b) or (a == lo and g.xreplace({x: a}) == 0)
                         or (b == hi and g.xreplace({x: b}) == 0)):
            done.append((a, b))
            continue
        if d >= depth:
            return None
        mid = sp.Integer(0) if bool(a < 0 < b) and d == 0 else (a + b) / 2
        todo.extend([(a, mid, d + 1), (mid, b, d + 1)])
    return tuple(sorted(done, key=lambda box: float(sp.N(box[0], 30))))


def _definite(g: sp.Expr, states, env) -> Iterator[cert.Definite]:
    rules = _signs(env)
    for terms in term_forms(g, env, strict=False):
        found = _zero_set(terms, states, env, rules)
        if found is not None:
            yield found
            return
    squares = _completed_squares(sp.expand(g), rules)
    if squares is not None and all(rules.sign(t) <= kernel.NONNEG for t in squares):
        found = _zero_set(cert.Terms(tuple(squares)), states, env, rules)
        if found is not None:
            yield found


def _zero_set(terms: cert.Terms, states, env, rules) -> cert.Definite | None:
    """Separators among the terms and a partition of the states into linear or interval blocks, or None."""
    seps: list[cert.Separator] = []
    new_terms = list(terms.terms)
    for i, term in enumerate(terms.terms):
        options = _separator(i, term, rules)
        if options:
            sep, rewritten = options[-1]
            seps.append(sep)
            new_terms[i] = rewritten
    terms = cert.Terms(tuple(new_terms))
    linear = [sep for sep in seps if _is_linear(sep.g, states)]
    for chosen in (linear, seps) if linear and len(linear) < len(seps) else (seps,):
        found = _blocks(terms, chosen, states, env)
        if found is not None:
            return found
    return None


def _is_linear(g, states) -> bool:
    try:
        return sp.Poly(sp.expand(g), *states).total_degree() <= 1
    except sp.PolynomialError:
        return False


def _blocks(terms, seps, states, env) -> cert.Definite | None:
    groups: list[tuple[set, list[cert.Separator]]] = []  # separators sharing states belong together
    for sep in seps:
        sts = {s for s in sep.g.free_symbols if s in states}
        if not sts:
            continue
        merged = [grp for grp in groups if grp[0] & sts]
        new = (set(sts), [sep])
        for grp in merged:
            new[0].update(grp[0])
            new[1].extend(grp[1])
            groups.remove(grp)
        groups.append(new)
    blocks = []
    covered: set = set()
    for sts, group in groups:
        block_states = tuple(sorted(sts, key=str))
        block = _linear_block(block_states, group, env) or _interval_block(block_states, group, env)
        if block is None:
            return None
        blocks.append(block)
        covered |= sts
    if covered != set(states):
        return None
    return cert.Definite(terms, tuple(seps), tuple(blocks))


def _linear_block(states, group, env) -> cert.LinearBlock | None:
    rows = []
    for sep in group:
        g = sp.expand(sep.g)
        try:
            poly = sp.Poly(g, *states)
        except sp.PolynomialError:
            return None
        if poly.total_degree() > 1:
            return None
        rows.append([poly.coeff_monomial(s) for s in states])
    n = len(states)
    for chosen in itertools.combinations(range(len(rows)), n):
        M = sp.Matrix([rows[r] for r in chosen])
        det = M.det(method="berkowitz")
        for sign in (1, -1):
            det_terms = signed_form(sign * det, env, strict=True)
            if det_terms is not None:
                return cert.LinearBlock(states, tuple(s.index for s in group), chosen, sign, det_terms)
    return None


def _interval_block(states, group, env) -> cert.IntervalBlock | None:
    if len(states) != 1:
        return None
    (x,) = states
    v = env[x]
    if v.lower is None or v.upper is None:
        return None
    for sep in group:
        if sep.g.free_symbols == {x}:
            boxes = _boxes(sep.g, x, v.lower, v.upper)
            if boxes is not None:
                return cert.IntervalBlock(x, sep.index, boxes)
    return None


def _form_proofs(g: sp.Expr, raw: sp.Expr, states: Sequence[sp.Symbol], env, definite: bool,
                 between: Callable[[], Iterable[cert.Certificate]] = tuple) -> Iterator[cert.Certificate]:
    """The proofs that the form of a sign claim gives, in the order every caller tries them: Sylvester's minors of
    ``g`` (``raw`` expanded), then whatever ``between()`` yields (the exact null directions of the quadratic form,
    for :func:`toolkit.proof.decide.sign_candidates`), then ``raw`` as signed terms, with a zero set for a definite
    claim (:func:`_definite`), else as a sum of terms of one sign (:func:`signed_form`).

    One sequence for :func:`toolkit.proof.decide.sign_candidates`, :func:`toolkit.proof.decide.combined.proofs` and
    the semidefinite instances of an indefinite claim, so that they cannot drift apart.
    """
    syl = _sylvester(g, states, env, definite)
    if syl is not None:
        yield syl
    yield from between()
    if definite:
        yield from _definite(raw, states, env)
    else:
        t = signed_form(raw, env, strict=False)
        if t is not None:
            yield t
