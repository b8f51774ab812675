"""Sum-of-squares certificates for polynomial sign claims (untrusted; the kernel re-checks the result exactly).

For f(x) >= 0 on {g_j(x) > 0} (a Putinar-style certificate) a semidefinite program (cvxpy with Clarabel) finds Gram
matrices G_0, G_j >= 0 with f = z^T G_0 z + sum_j (z_j^T G_j z_j) g_j.  The floating-point solution is rounded to
rationals and projected exactly onto the coefficient equations (Peyrl and Parrilo's rounding), and each Gram matrix
is factored exactly as L D L^T with D >= 0.  The result is a :class:`~toolkit.proof.certificates.Terms` whose terms
are d (l . z)^2 and (sum of such) * g_j, which the kernel checks by its sign rules and the normal form.  For a
definite claim, f - eps * sum x_i^(2m) is decomposed and the eps x_i^(2m) terms separate the origin.

Only polynomials in the states with rational coefficients are handled (no symbolic parameters).
"""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import flint
import numpy as np
import sympy as sp

from toolkit.proof import certificates as cert

#: Largest Gram matrix (monomials in the basis) attempted.
MAX_BASIS = 40
#: Seconds Clarabel may spend on one program.
SOLVER_TIME_S = 5.0


def _monomials(states, lo: int, hi: int) -> list[tuple[int, ...]]:
    n = len(states)
    out = []
    for d in range(lo, hi + 1):
        for combo in itertools.combinations_with_replacement(range(n), d):
            e = [0] * n
            for i in combo:
                e[i] += 1
            out.append(tuple(e))
    return out


def _poly_dict(e: sp.Expr, states) -> dict[tuple[int, ...], Fraction] | None:
    try:
        p = sp.Poly(sp.expand(e), *states)
    except sp.PolynomialError:
        return None
    out = {}
    for mon, c in p.terms():
        if not c.is_Rational:
            return None
        out[tuple(mon)] = Fraction(int(c.p), int(c.q))
    return out


def _add(a, b):
    return tuple(x + y for x, y in zip(a, b, strict=True))


def certificate(f: sp.Expr, states: tuple, constraints, definite: bool):
    """A Terms (semidefinite) or Definite certificate for f >= 0 (> 0 away from 0) on the region, or None."""
    if f.free_symbols - set(states):
        return None
    fp = _poly_dict(f, states)
    if not fp:
        return None
    regions = []
    for c in constraints:
        if c.expr.free_symbols and c.expr.free_symbols <= set(states):
            gp = _poly_dict(c.expr, states)
            if gp is None:
                continue
            regions.append((c, gp))
    degree = max(sum(m) for m in fp)
    half = math.ceil(degree / 2)
    eps_terms: dict[tuple[int, ...], Fraction] = {}
    if definite:
        low = min(sum(m) for m in fp)
        if low % 2 or low == 0:
            return None
        for eps in (Fraction(1, 100), Fraction(1, 10000)):
            eps_terms = {tuple(low * (i == k) for i in range(len(states))): eps for k in range(len(states))}
            target = dict(fp)
            for m, c in eps_terms.items():
                target[m] = target.get(m, Fraction(0)) - c
            found = _solve(target, states, regions, half)
            if found is not None:
                return _definite(found, eps_terms, states, low)
        return None
    found = _solve(fp, states, regions, half)
    return None if found is None else cert.Terms(tuple(found))


def _definite(terms, eps_terms, states, low):
    eps_exprs = []
    for m, c in eps_terms.items():
        i = m.index(low)
        eps_exprs.append(sp.Rational(c.numerator, c.denominator) * states[i] ** low)
    allterms = tuple(terms) + tuple(eps_exprs)
    base = len(terms)
    seps = tuple(cert.Separator(base + k, eps_exprs[k] / states[m.index(low)] ** low, states[m.index(low)], low)
                 for k, m in enumerate(eps_terms))
    block = cert.LinearBlock(tuple(states), tuple(range(base, base + len(seps))), tuple(range(len(states))), 1,
                             cert.Terms((sp.Integer(1),), True))
    # LinearBlock rows are indexed within its separators, in order: the identity matrix on the states
    return cert.Definite(cert.Terms(allterms), seps, (block,))


def _solve(target, states, regions, half):
    """Exact terms of an SOS decomposition of ``target`` (on the regions), or None."""
    try:
        import cvxpy as cp
    except ImportError:  # pragma: no cover - cvxpy is a dependency
        return None
    lowest = min(sum(m) for m in target)
    basis0 = _monomials(states, lowest // 2, half)
    blocks = [(None, basis0)]
    for c, gp in regions:
        gdeg = max(sum(m) for m in gp)
        top = (2 * half - gdeg) // 2
        if top >= 0:
            blocks.append(((c, gp), _monomials(states, 0, top)))
    if any(len(b) > MAX_BASIS for _, b in blocks):
        return None
    # the unknowns: upper-triangle entries of each Gram matrix; coefficient equations A u = b
    index = []
    for k, (_, basis) in enumerate(blocks):
        for i in range(len(basis)):
            for j in range(i, len(basis)):
                index.append((k, i, j))
    rows: dict[tuple[int, ...], dict[int, Fraction]] = {}
    for col, (k, i, j) in enumerate(index):
        region, basis = blocks[k]
        mult = 1 if i == j else 2
        mono = _add(basis[i], basis[j])
        if region is None:
            rows.setdefault(mono, {})[col] = rows.get(mono, {}).get(col, Fraction(0)) + mult
        else:
            for gm, gc in region[1].items():
                m2 = _add(mono, gm)
                rows.setdefault(m2, {})[col] = rows.setdefault(m2, {}).get(col, Fraction(0)) + mult * gc
    monos = sorted(set(rows) | set(target))
    if any(m not in rows for m in target):
        return None
    A = np.zeros((len(monos), len(index)))
    b = np.zeros(len(monos))
    for r, m in enumerate(monos):
        for col, v in rows.get(m, {}).items():
            A[r, col] = float(v)
        b[r] = float(target.get(m, Fraction(0)))
    grams = [cp.Variable((len(basis), len(basis)), symmetric=True) for _, basis in blocks]
    t = cp.Variable()
    u = cp.hstack([grams[k][i, j] for k, i, j in index])
    cons = [A @ u == b, t <= 1]
    cons += [G - t * np.eye(G.shape[0]) >> 0 for G in grams]
    prob = cp.Problem(cp.Maximize(t), cons)
    try:
        prob.solve(solver=cp.CLARABEL, time_limit=SOLVER_TIME_S)
    except (cp.error.SolverError, ValueError, ArithmeticError):
        return None
    if prob.status not in ("optimal", "optimal_inaccurate") or t.value is None or t.value < 1e-9:
        return None
    u_float = np.array([grams[k].value[i, j] for k, i, j in index])
    exact_u = _project(u_float, rows, monos, target, len(index))
    if exact_u is None:
        return None
    terms = []
    for k, (region, basis) in enumerate(blocks):
        size = len(basis)
        G = [[Fraction(0)] * size for _ in range(size)]
        for col, (kk, i, j) in enumerate(index):
            if kk == k:
                G[i][j] = G[j][i] = exact_u[col]
        squares = _ldl_squares(G, [sp.Mul(*(s**e for s, e in zip(states, m, strict=True))) for m in basis])
        if squares is None:
            return None
        if region is None:
            terms.extend(squares)
        elif squares:
            terms.append(sp.Mul(sp.Add(*squares), region[0].expr, evaluate=False))
    return terms if terms else None


def _project(u, rows, monos, target, size) -> list[Fraction] | None:
    """Round u to rationals and correct it exactly onto A u = b (least-norm correction in exact arithmetic)."""
    ur = [Fraction(round(v * 2**24), 2**24) for v in u]
    A = flint.fmpq_mat(len(monos), size)
    for r, m in enumerate(monos):
        for col, v in rows.get(m, {}).items():
            A[r, col] = flint.fmpq(v.numerator, v.denominator)
    resid = flint.fmpq_mat(len(monos), 1)
    for r, m in enumerate(monos):
        acc = Fraction(0)
        for col, v in rows.get(m, {}).items():
            acc += v * ur[col]
        d = target.get(m, Fraction(0)) - acc
        resid[r, 0] = flint.fmpq(d.numerator, d.denominator)
    AAt = A * A.transpose()
    try:
        y = AAt.solve(resid)
    except ZeroDivisionError:
        return None
    corr = A.transpose() * y
    out = []
    for col in range(size):
        c = corr[col, 0]
        out.append(ur[col] + Fraction(int(c.p), int(c.q)))
    return out


def _ldl_squares(G: list[list[Fraction]], z: list[sp.Expr]) -> list[sp.Expr] | None:
    """z^T G z as a list of d_k (l_k . z)^2 with d_k > 0 (exact), or None if G is not PSD."""
    n = len(G)
    A = [row[:] for row in G]
    L = [[Fraction(int(i == j)) for j in range(n)] for i in range(n)]
    D = [Fraction(0)] * n
    for k in range(n):
        p = A[k][k]
        if p < 0:
            return None
        if p == 0:
            if any(A[k][j] != 0 for j in range(k + 1, n)):
                return None
            continue
        D[k] = p
        for i in range(k + 1, n):
            f = A[i][k] / p
            L[i][k] = f
            for j in range(k, n):
                A[i][j] -= f * A[k][j]
        for i in range(k + 1, n):
            for j in range(k + 1, n):
                A[j][i] = A[i][j]
    out = []
    for k in range(n):
        if D[k] == 0:
            continue
        lin = sp.Add(*(sp.Rational(L[i][k].numerator, L[i][k].denominator) * z[i] for i in range(k, n)))
        out.append(sp.Rational(D[k].numerator, D[k].denominator) * lin**2)
    return out
