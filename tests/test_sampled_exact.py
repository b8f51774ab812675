"""The exact sampled loop (toolkit.analysis.sampled_exact): its certified T_max bracket against the independent
numerical
linearisation (CasADi's automatic derivative, LAPACK's eigenvalues, bisection: toolkit.analysis.sampled), its claims
through
the kernel (and a tampered bracket refuted), and its building blocks against SymPy's and numpy's own algebra."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from toolkit.analysis.sampled import frozen_formation, largest_stable_sample_time
from toolkit.analysis.sampled_exact import (
    cofactor_determinant,
    exact_sampled_loop,
    hurwitz_conditions,
    localise,
    sampled_proofs,
    schur_bracket,
)
from toolkit.core.errors import ToolkitValueError
from toolkit.proof.claims import Status
from toolkit.sim.scenario import builtin_scenario, load_scenario


@pytest.fixture(scope="module")
def case_a():
    return load_scenario(builtin_scenario("case_a"))


@pytest.fixture(scope="module", params=["bc", "fabc", "bounded_bc"])
def certified(request, case_a):
    loop = exact_sampled_loop(case_a, request.param)
    return request.param, loop, schur_bracket(loop)


def test_bracket_holds_the_numerical_t_max(certified, case_a):
    kind, loop, bracket = certified
    assert loop.jacobian is not None, loop.reason
    numeric = float(largest_stable_sample_time(frozen_formation(case_a), kind, rel_tol=1e-9))
    lower, upper = float(bracket.lower), float(bracket.upper)
    assert lower <= numeric <= upper
    assert upper / lower - 1 < 3e-6
    assert lower < float(bracket.t_star) < upper


def test_bc_t_star_is_the_root_of_a0(case_a):
    """BC on case A's line: J(T) is block triangular (the along-track error alone: 1 - k1 T); the first condition
    to fail is a_0 = p(-1)-type, an eigenvalue through -1, at a root of a quadratic in T."""
    loop = exact_sampled_loop(case_a, "bc")
    T = loop.T
    assert sp.expand(loop.jacobian[0, 0] - (1 - 3 * T)) == 0  # k1 = 3: e_x's own mode
    bracket = schur_bracket(loop)
    assert bracket.critical == "a_0"
    # an eigenvalue at -1 where a_0 vanishes: det(-I - J(T*)) = 0 (SymPy's own determinant, numerically at T*)
    at = loop.jacobian.subs(T, bracket.t_star).evalf(40)
    assert abs(complex((-sp.eye(4) - at).det())) < 1e-25


def test_the_claims_verify(certified):
    _kind, loop, bracket = certified
    results = [r for p in sampled_proofs(loop, bracket) for r in p.check()]
    assert len(results) >= 15
    bad = [(r.label, r.status, r.method) for r in results if r.status is not Status.VERIFIED]
    assert not bad


def test_a_bracket_above_t_star_is_refuted(case_a):
    """Soundness: claiming stability beyond T* must fail in the kernel (the critical condition's claim)."""
    loop = exact_sampled_loop(case_a, "bc")
    bracket = schur_bracket(loop)
    wrong = dataclasses.replace(bracket, lower=sp.Rational(57, 100))  # T* = 0.5634...
    stable = next(p for p in sampled_proofs(loop, wrong) if p.title.startswith("Stable"))
    results = {r.id: r for r in stable.check()}
    assert results["sampled-case_a-bc-a_0-stable"].status is Status.REFUTED
    assert results["sampled-case_a-bc-a_0-stable"].counterexample is not None


def test_circle_has_no_exact_certificate():
    loop = exact_sampled_loop(load_scenario(builtin_scenario("case_b")), "bc")
    assert loop.jacobian is None and "circle" in loop.reason
    with pytest.raises(ToolkitValueError, match="no exact Jacobian"):
        schur_bracket(loop)


def test_time_varying_leader_is_named(case_a):
    from toolkit.core.expressions import T as TIME

    moving = dataclasses.replace(case_a, leader=dataclasses.replace(case_a.leader, v=20 + sp.sin(TIME)))
    with pytest.raises(ToolkitValueError, match=r"leader\.v"):
        exact_sampled_loop(moving, "bc")


# ------------------------------------------------------------------------------------------------ building blocks
x, y = sp.symbols("x y", real=True)
T = sp.Symbol("T", positive=True)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(1, 5), st.data())
def test_cofactor_determinant_is_sympys(n, data):
    entries = data.draw(st.lists(st.integers(-4, 4), min_size=n * n, max_size=n * n))
    M = sp.Matrix(n, n, entries) + T * sp.eye(n)
    assert sp.expand(cofactor_determinant(M) - M.det()) == 0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-3, 3), st.floats(0, 3)), min_size=1, max_size=3), st.integers(0, 1))
def test_hurwitz_conditions_against_numpy_roots(pairs, real_root):
    """Build a polynomial from its roots; all conditions > 0 iff every root has Re < 0 (numpy's roots)."""
    roots = []
    for re, im in pairs:
        roots.extend([complex(re, im), complex(re, -im)] if im > 0.05 else [complex(re, 0)])
    if real_root:
        roots.append(-0.7)
    if any(abs(r.real) < 0.05 for r in roots):
        return  # too close to the axis for a float comparison
    coeffs = np.real(np.poly(roots))
    a = tuple(sp.Rational(repr(float(c))) for c in coeffs)
    conds = hurwitz_conditions(a, T)
    stable = all(float(c) > 0 for _, c, _, _ in conds)
    assert stable == all(r.real < 0 for r in np.roots(coeffs))


def test_localise_resolves_near_the_point():
    expr = sp.Max(x, 2 * y) + sp.floor(x + sp.Rational(1, 3)) + sp.Abs(y - 1) + sp.Piecewise((x**2, y > 0), (x, True))
    at = {x: sp.Rational(1, 5), y: sp.Rational(3, 7)}
    local = localise(expr, at, T)
    assert not local.has(sp.Max, sp.floor, sp.Abs, sp.Piecewise)
    f, g = sp.lambdify((x, y), expr), sp.lambdify((x, y), local)
    rng = np.random.default_rng(0)
    for dx, dy in rng.uniform(-1e-3, 1e-3, size=(50, 2)):
        assert f(0.2 + dx, 3 / 7 + dy) == pytest.approx(g(0.2 + dx, 3 / 7 + dy), abs=1e-12)


@pytest.mark.parametrize("expr", [sp.floor(x), sp.Abs(x - y), sp.Max(x, y), sp.Piecewise((x, x > y), (y, True))])
def test_localise_refuses_a_kink(expr):
    with pytest.raises(Exception, match=r"boundary|jumps|tie|kink"):
        localise(expr, {x: sp.Integer(1), y: sp.Integer(1)}, T)


def test_fabc_runs_inside_the_bracket_converge_and_beyond_it_grow(case_a):
    """Against simulation (the numpy engine with the fuzzy engine in the loop, not the frozen gains): a small offset
    from the fixed point decays at 0.9 T_lo and grows at 1.1 T_hi."""
    from test_sampled import _run

    bracket = schur_bracket(exact_sampled_loop(case_a, "fabc"))
    line = frozen_formation(case_a)
    below = _run(line, 0.9 * float(bracket.lower), 400, (0.01, 0.0, 0.0), "fabc")
    above = _run(line, 1.1 * float(bracket.upper), 400, (0.01, 0.0, 0.0), "fabc")
    assert below[-1] < 1e-3 * below[0]
    assert above[-1] > 10 * above[0]
