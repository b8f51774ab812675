"""Exact real-algebra search (z3's nonlinear real arithmetic) for counterexamples of polynomial and trigonometric
claims.  Untrusted: a model becomes a :class:`~toolkit.proof.certificates.Counterexample` that the kernel confirms;
"unsat" proves nothing here and only means the search found no counterexample.

Trigonometric claims are handled when each angle symbol appears only inside sin/cos of its integer multiples:
the angle is replaced by a point (s, c) of the unit circle, and a model's angle is atan2(s, c).
"""

from __future__ import annotations

from collections.abc import Iterator

import sympy as sp

from toolkit.proof import certificates as cert
from toolkit.proof import kernel

#: z3's time limit for one query, in milliseconds.
TIMEOUT_MS = 2000


class _Untranslatable(Exception):
    pass


def _rational(x: sp.Expr) -> sp.Rational:
    return sp.Rational(x) if x.is_Rational else sp.Rational(str(sp.N(x, 30)))


class _Translator:
    def __init__(self, z3):
        self.z3 = z3
        self.vars: dict[sp.Symbol, object] = {}
        self.circle: dict[sp.Symbol, tuple[object, object]] = {}

    def var(self, s: sp.Symbol):
        if s not in self.vars:
            self.vars[s] = self.z3.Real(str(s))
        return self.vars[s]

    def angle(self, s: sp.Symbol):
        if s not in self.circle:
            self.circle[s] = (self.z3.Real(f"sin({s})"), self.z3.Real(f"cos({s})"))
        return self.circle[s]

    def trig(self, f, arg):
        q, m = arg.as_coeff_Mul()
        if not (m.is_Symbol and q.is_Integer and m in self.angles):
            raise _Untranslatable(f"{f}({arg})")
        s, c = self.angle(m)
        n = int(q)
        sn, cn = 0, 1
        for _ in range(abs(n)):
            sn, cn = sn * c + cn * s, cn * c - sn * s
        if n < 0:
            sn = -sn
        return sn if f is sp.sin else cn

    def __call__(self, e: sp.Expr):
        z3 = self.z3
        if e.is_Rational:
            return z3.RealVal(f"{e.p}/{e.q}")
        if e.is_Symbol:
            if e in self.angles:
                raise _Untranslatable(f"{e} outside sin/cos")
            return self.var(e)
        if e.is_Add:
            out = self(e.args[0])
            for a in e.args[1:]:
                out = out + self(a)
            return out
        if e.is_Mul:
            out = self(e.args[0])
            for a in e.args[1:]:
                out = out * self(a)
            return out
        if e.is_Pow and e.exp.is_Integer and e.exp >= 0:
            base = self(e.base)
            out = z3.RealVal(1)
            for _ in range(int(e.exp)):
                out = out * base
            return out
        if e.func in (sp.sin, sp.cos):
            return self.trig(e.func, e.args[0])
        raise _Untranslatable(str(e.func))


def _angles(exprs, env) -> set[sp.Symbol]:
    """Symbols that occur only inside sin/cos (of integer multiples): those become points of the unit circle."""
    inside, outside = set(), set()
    for e in exprs:
        for f in e.atoms(sp.sin, sp.cos):
            inside |= f.args[0].free_symbols
        stripped = e.replace(lambda a: a.func in (sp.sin, sp.cos), lambda a: sp.Integer(0))
        outside |= stripped.free_symbols
    return inside - outside


def counterexamples(goal: kernel.Goal) -> Iterator[cert.Counterexample]:
    """A z3 model of "the claim fails somewhere in the domain", as a counterexample for the kernel."""
    try:
        import z3
    except ImportError:  # pragma: no cover - z3-solver is a dependency
        return
    env = goal.env()
    if goal.kind == "sign":
        if goal.sign == "indefinite":
            return
        f = kernel._scalar(goal.expr)
        sign = -1 if goal.sign.startswith("negative") else 1
        definite = goal.sign.endswith(" definite")
        target = [sign * f]
    else:
        try:
            diff = kernel._identity_difference(goal)
        except kernel.Rejected:
            return
        target = list(diff) if isinstance(diff, sp.MatrixBase) else [diff]
        definite = None
    cons = list(goal.constraints)
    exprs = target + [c.expr for c in cons]
    tr = _Translator(z3)
    tr.angles = _angles(exprs, env)
    for k, expr in enumerate(target):
        num, den = sp.fraction(sp.together(expr))
        solver = z3.Solver()
        solver.set("timeout", TIMEOUT_MS)
        try:
            n, d = tr(sp.expand(num)), tr(sp.expand(den))
            for c in cons:
                cn, cd = sp.fraction(sp.together(c.expr))
                g = tr(sp.expand(cn)) * tr(sp.expand(cd))
                solver.add(g > 0 if c.strict else g >= 0)
        except _Untranslatable:
            return
        for s, zv in tr.vars.items():
            v = env.get(s)
            if v is None:
                return
            if v.sign == "positive":
                solver.add(zv > 0)
            elif v.sign == "nonnegative":
                solver.add(zv >= 0)
            if v.lower is not None:
                solver.add(zv > z3.RealVal(str(_rational(v.lower + sp.Rational(1, 10**12)))))
            if v.upper is not None:
                solver.add(zv < z3.RealVal(str(_rational(v.upper - sp.Rational(1, 10**12)))))
        for s_, c_ in tr.circle.values():
            solver.add(s_ * s_ + c_ * c_ == 1)
        solver.add(d != 0)
        if goal.kind == "sign" and definite:
            states = [tr.vars.get(x) for x in goal.states if x in tr.vars]
            moved = [zv != 0 for zv in states] + [s_ != 0 for x, (s_, _c) in tr.circle.items() if x in goal.states]
            if not moved:
                return
            solver.add(z3.Or(*moved))
            solver.add(n * d <= 0)
        elif goal.kind == "sign":
            solver.add(n * d < 0)
        else:
            solver.add(n != 0)
        if solver.check() != z3.sat:
            continue
        model = solver.model()
        point = {}
        for s, zv in tr.vars.items():
            point[s] = _value(model, zv)
        for s, (zs, zc) in tr.circle.items():
            sv, cv = _value(model, zs), _value(model, zc)
            point[s] = 2 * sp.atan(sv / (1 + cv)) if cv != -1 else sp.pi  # the angle of (s, c): atan2(s, c)
        for x in goal.states:
            point.setdefault(x, sp.Integer(0))
        for s in {s for e in exprs for s in e.free_symbols} - set(point):
            point[s] = sp.Integer(1) if env[s].sign == "positive" else sp.Integer(0)
        yield cert.Counterexample(tuple(sorted(point.items(), key=lambda kv: str(kv[0]))), k if definite is None else 0)


def _value(model, zv) -> sp.Rational:
    val = model.eval(zv, model_completion=True)
    if hasattr(val, "as_fraction"):
        try:
            fr = val.as_fraction()
            return sp.Rational(fr.numerator, fr.denominator)
        except Exception:  # an algebraic number: a close rational
            pass
    approx = val.approx(30) if hasattr(val, "approx") else val
    return sp.Rational(approx.as_fraction().numerator, approx.as_fraction().denominator)
