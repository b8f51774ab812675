"""Tests of toolkit.codegen: SymPy -> CasADi -> C, against SymPy's own evaluation and scikit-fuzzy.

Reference values come from SymPy (``evalf`` at 30 digits with the exact binary value of each input) and, for the
fuzzy gains, from scikit-fuzzy's ``ControlSystemSimulation`` built natively from the problem statement (as in
``tests/test_fuzzy.py``).  Tolerance for the SymPy comparisons: ``1e-12`` relative to the *magnitude* of the
expression, i.e. the value with every sum replaced by the sum of the magnitudes of its terms (:func:`magnitude`);
that is the scale of the rounding error of any double evaluation, so a result near zero by cancellation is still
held to 1e-12 of its terms.
"""

from __future__ import annotations

import functools
import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from hypothesis import example, given, settings
from hypothesis import strategies as st
from skfuzzy import control as ctrl
from skfuzzy_oracle import paper_params, sk_paper_system

from toolkit.codegen import (
    BuildError,
    CompilerNotFound,
    UnsupportedExpressionError,
    bc_law_function,
    build_example,
    build_shared,
    fabc_law_function,
    fuzzy_gain_functions,
    generate_c,
    load,
    lyapunov_function,
    shared_library_path,
    to_casadi,
    wheels_function,
)
from toolkit.codegen.c_code import CFLAGS, SHARED_FLAGS, find_compiler
from toolkit.fuzzy import output_grid
from toolkit.paper.fuzzy_systems import FabcFuzzyRanges, kappa1_system, kappa23_system
from toolkit.symbolic import derive_error_dynamics
from toolkit.symbolic.kinematics import wheel_speeds
from toolkit.symbolic.laws import backstepping_law, closed_loop_rates, lyapunov_v2

RTOL = 1e-12
FUZZY_TOL = 1e-9
SETTINGS = settings(max_examples=30, deadline=None, database=None)

DYN = derive_error_dynamics()
LAW = backstepping_law(DYN)
V = LAW.variables
ARGS = LAW.inputs()
RANGES = FabcFuzzyRanges(1.0, 2.0, 0.5, 3.0, 0.5, 4.0, 1.0, 2.0)
RANGES_B = FabcFuzzyRanges(0.3, 0.7, 1.7, 0.05, 2.0, 2.5, 0.1, 10.0)
SAMPLES_B = 21  # evenly spaced output grid for the second library


def _real(lo: float, hi: float) -> st.SearchStrategy[float]:
    # "+ 0.0" turns -0.0 into 0.0: SymPy has no signed zero (atan2(-0.0, -1) is -pi in C, pi in SymPy).
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False).map(lambda v: v + 0.0)


# ----------------------------------------------------------------------------------------------------------
# SymPy reference evaluation


def _exact(values: dict[sp.Symbol, float]) -> dict[sp.Symbol, sp.Float]:
    return {s: sp.Float(v, 40) for s, v in values.items()}  # the exact binary value of each double


def sympy_value(expr: sp.Expr, values: dict[sp.Symbol, float]) -> float:
    # Substituting 40-digit Floats first (rather than evalf(subs=...)) lets floor/ceiling of an exact integer
    # evaluate instead of exhausting evalf's precision.
    return float(sp.N(expr.subs(_exact(values)), 30))


def magnitude(expr: sp.Expr, values: dict[sp.Symbol, float]) -> float:
    """Value of ``expr`` with every Add/Mul/integer-power node evaluated on the magnitudes of its operands."""
    if isinstance(expr, sp.Add):
        return sum(magnitude(a, values) for a in expr.args)
    if isinstance(expr, sp.Mul):
        return math.prod(magnitude(a, values) for a in expr.args)
    if isinstance(expr, sp.Pow) and isinstance(expr.exp, sp.Integer) and expr.exp > 0:
        return magnitude(expr.base, values) ** int(expr.exp)
    return abs(sympy_value(expr, values))


def assert_close(got: float, expr: sp.Expr, values: dict[sp.Symbol, float], what: str = "") -> None:
    ref = sympy_value(expr, values)
    scale = max(abs(ref), magnitude(expr, values))
    # RTOL of the scale, but never less than a few ulps: for subnormal values RTOL * scale underflows to 0
    tol = max(RTOL * scale, 4 * math.ulp(scale))
    assert math.isfinite(got), f"{what}: got {got}, SymPy {ref}"
    assert abs(got - ref) <= tol, f"{what}: got {got!r}, SymPy {ref!r}, |diff| {abs(got - ref):.3g} > {tol:.3g}"


# ----------------------------------------------------------------------------------------------------------
# to_casadi on a set of expressions covering every supported node

x, y, z = sp.symbols("x y z", real=True)
EXPRESSIONS = {
    "add-rational": x + 2 * y - z / 3 + sp.Rational(5, 7),
    "mul-div": x * y**2 / (1 + z**2) - 3 * x / (2 + y**2),
    "int-powers": x**5 - 2 * y**3 * z + (1 + y**2) ** -3 + x**2 * z**4,
    "sqrt": sp.sqrt(1 + x**2) + 1 / sp.sqrt(2 + y**2) + z * sp.sqrt(3 + z**2) ** 3,
    "rational-powers": (1 + z**2) ** sp.Rational(1, 3) + (2 + x**2) ** sp.Rational(-3, 2) + (1 + y**4) ** 1.25,
    "general-powers": (1 + x**2) ** y + 2**x - sp.E ** (y / 2),
    "trig": sp.sin(x) * sp.cos(y) + sp.tan(z / 4) - sp.cos(x * y),
    "inverse-trig": sp.asin(sp.tanh(x)) + sp.acos(y / (1 + sp.Abs(y))) + sp.atan(z) + sp.atan2(y, x),
    "hyperbolic-exp-log": sp.sinh(x) + sp.cosh(y) - sp.tanh(z) + sp.exp(x) * sp.log(1 + y**2) + sp.log(4 + z, 3),
    "abs-sign-min-max": sp.Abs(x) * sp.sign(y) + sp.Min(x, y, z) - sp.Max(x, 2 * y) + sp.sign(z - 1),
    "piecewise": sp.Piecewise(
        (x**2, x < y), (y - z, sp.And(y >= z, x > 0)), (sp.sin(z), sp.Or(z > 1, x < -1)), (z, True)
    ),
    "constants": sp.pi * x + sp.E - sp.Float("0.1") * y + sp.GoldenRatio * z + sp.Integer(-4),
    "floor-ceiling": sp.floor(x) + sp.ceiling(y) * z,
    "bc-law-v_f": LAW.v_f,  # the whole BC law is also covered by test_bc_law_four_ways
}


@functools.cache
def _compiled(label: str) -> tuple[list[sp.Symbol], ca.Function, ca.Function, object]:
    """SX and MX CasADi Functions and the lambdified (numpy) form of ``EXPRESSIONS[label]``."""
    expr = EXPRESSIONS[label]
    syms = sorted(expr.free_symbols, key=lambda s: s.name)
    functions = []
    for kind in (ca.SX, ca.MX):
        xs = [kind.sym(s.name) for s in syms]
        functions.append(ca.Function("f", xs, [to_casadi(expr, dict(zip(syms, xs, strict=True)))]))
    return syms, functions[0], functions[1], sp.lambdify(syms, expr, modules="numpy")


@pytest.mark.parametrize("label", list(EXPRESSIONS))
@SETTINGS
@given(data=st.data())
def test_to_casadi_matches_sympy(label: str, data: st.DataObject) -> None:
    expr = EXPRESSIONS[label]
    syms, f_sx, f_mx, numeric = _compiled(label)
    values = {s: data.draw(_real(0.1, 5.0) if s.is_positive else _real(-3.0, 3.0), label=s.name) for s in syms}
    if label == "inverse-trig" and values[x] == 0.0 and values[y] == 0.0:
        values[x] = 1.0  # atan2(0, 0) is undefined in SymPy (nan) and 0 in C
    point = list(values.values())
    assert_close(float(f_sx(*point)), expr, values, f"{label} (SX)")
    assert_close(float(f_mx(*point)), expr, values, f"{label} (MX)")
    assert_close(float(numeric(*point)), expr, values, f"{label} (lambdify)")


def test_to_casadi_edge_values() -> None:
    """Boundaries of Piecewise/Min/Max/sign/Mod, and NaN where no Piecewise condition holds (SymPy: undefined)."""
    X = ca.SX.sym("x")
    Y = ca.SX.sym("y")
    cases = [
        (sp.Piecewise((x, x < y), (2 * y, True)), [(1.0, 1.0), (0.5, 1.0), (2.0, 1.0)]),
        (sp.Min(x, y) + sp.Max(x, y) + sp.sign(x) + sp.Abs(y), [(0.0, 0.0), (-1.0, 1.0), (2.0, -3.0)]),
        (sp.Mod(x, y), [(7.0, 3.0), (-7.0, 3.0), (7.0, -3.0), (6.0, 3.0)]),
        (sp.Piecewise((x, sp.Eq(x, y)), (y, sp.Ne(x, 2 * y)), (0, True)), [(1.0, 1.0), (2.0, 1.0), (3.0, 1.0)]),
    ]
    for expr, points in cases:
        f = ca.Function("f", [X, Y], [to_casadi(expr, {x: X, y: Y})])
        for a, b in points:
            assert float(f(a, b)) == float(expr.subs({x: a, y: b})), (expr, a, b)
    partial = ca.Function("p", [X], [to_casadi(sp.Piecewise((x, x > 0)), {x: X})])
    assert float(partial(2.0)) == 2.0
    assert math.isnan(float(partial(-1.0)))
    assert float(to_casadi(sp.Integer(3), {})) == 3.0  # a constant still comes back as a CasADi value
    assert isinstance(to_casadi(sp.Integer(3), {}), ca.SX)


def test_to_casadi_matrix_elementwise() -> None:
    rates = closed_loop_rates(DYN, LAW)
    for kind in (ca.SX, ca.MX):
        xs = [kind.sym(s.name) for s in ARGS]
        out = to_casadi(rates, dict(zip(ARGS, xs, strict=True)))
        assert isinstance(out, kind)
        assert out.shape == (3, 1)
        f = ca.Function("rates", xs, [out])
        point = (0.3, -0.2, 0.1, 0.4, -1.1, 0.7, 0.2, 1.5, 0.1, -0.3, 0.25, 1.0, 2.0, 3.0)
        got = np.array(f(*point)).ravel()
        values = dict(zip(ARGS, point, strict=True))
        for i in range(3):
            assert_close(float(got[i]), rates[i], values, f"rate {i}")
    m = sp.Matrix([[x, 1], [sp.sin(y), x * y]])
    X, Y = ca.SX.sym("x"), ca.SX.sym("y")
    out = ca.Function("m", [X, Y], [to_casadi(m, {x: X, y: Y})])(0.5, 2.0)
    np.testing.assert_array_equal(np.array(out), np.array(m.subs({x: 0.5, y: 2.0}), dtype=float))


f_undef = sp.Function("f")


@pytest.mark.parametrize(
    ("expr", "node"),
    [
        (f_undef(x) + 1, "undefined function f"),
        (sp.Derivative(f_undef(x), x), "Derivative"),
        (sp.Integral(x**2, (x, 0, y)), "Integral"),
        (sp.I * x, "ImaginaryUnit"),
        (sp.zoo * x, "ComplexInfinity"),
        (sp.gamma(x), "gamma"),
        (sp.besselj(0, x), "besselj"),
        (sp.Heaviside(x), "Heaviside"),
        (sp.Sum(x**y, (y, 0, 3)) + sp.Symbol("q"), "Sum"),
    ],
)
def test_unsupported_nodes_raise_type_error(expr: sp.Expr, node: str) -> None:
    mapping = {s: ca.SX.sym(s.name) for s in expr.free_symbols}
    with pytest.raises(UnsupportedExpressionError, match=re.escape(node)) as info:
        to_casadi(expr, mapping)
    assert isinstance(info.value, TypeError)


def test_missing_symbol_and_mixed_kinds_are_rejected() -> None:
    with pytest.raises(ValueError, match=r"symbol 'y' .* no entry in the mapping"):
        to_casadi(x + y, {x: ca.SX.sym("x")})
    with pytest.raises(TypeError, match=r"mixes casadi\.SX and casadi\.MX"):
        to_casadi(x + y, {x: ca.SX.sym("x"), y: ca.MX.sym("y")})


# ----------------------------------------------------------------------------------------------------------
# Named CasADi Functions


def test_function_signatures() -> None:
    bc = bc_law_function()
    expected_bc = [
        "e_x",
        "e_y",
        "e_theta",
        "lambda",
        "gamma",
        "v_l",
        "omega_l",
        "l",
        "ldot",
        "alphadot",
        "c",
        "kappa_1",
        "kappa_2",
        "kappa_3",
    ]
    assert bc.name() == "bc_law"
    assert bc.name_in() == expected_bc == [s.name for s in ARGS]
    assert bc.name_out() == ["v_f", "omega_f", "omega_d"]
    lyap = lyapunov_function()
    assert lyap.name_in() == expected_bc
    assert lyap.name_out() == ["V2", "V2_dot"]
    k1, k23 = fuzzy_gain_functions(RANGES)
    assert (k1.name_in(), k1.name_out()) == (["e_x", "e_theta_dot"], ["kappa1"])
    assert (k23.name_in(), k23.name_out()) == (["e_tilde", "e_tilde_dot"], ["kappa23"])
    fabc = fabc_law_function(RANGES)
    assert fabc.name_in() == [*expected_bc[:11], "e_theta_dot", "e_tilde_dot"]
    assert fabc.name_out() == ["v_f", "omega_f", "omega_d", "kappa_1", "kappa_2", "kappa_3"]
    wheels = wheels_function()
    assert wheels.name_in() == ["v", "omega", "wheel_radius", "half_axle"]
    assert wheels.name_out() == ["omega_wheel_left", "omega_wheel_right"]
    for f in (bc, lyap, k1, k23, fabc, wheels):
        assert all(f.sparsity_in(i).is_scalar() for i in range(f.n_in()))
        assert all(f.sparsity_out(i).is_scalar() for i in range(f.n_out()))
    # a follower's law is named after its own symbols
    assert bc_law_function(derive_error_dynamics(index=2)).name_in()[:3] == ["e_x_2", "e_y_2", "e_theta_2"]


# ----------------------------------------------------------------------------------------------------------
# Generated C: one library with every function (plus one with an evenly spaced fuzzy output grid)


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("ctl")
    functions = [
        bc_law_function(),
        lyapunov_function(),
        *fuzzy_gain_functions(RANGES),
        fabc_law_function(RANGES),
        wheels_function(),
    ]
    sources = generate_c(functions, out, "ctl")
    lib = build_shared(out, "ctl")
    exe = build_example(out, "ctl")
    out_b = tmp_path_factory.mktemp("fuzzy_b")
    generate_c(fuzzy_gain_functions(RANGES_B, output_samples=SAMPLES_B), out_b, "fuzzy_b")
    lib_b = build_shared(out_b, "fuzzy_b")
    c = {f.name(): load(lib, f.name()) for f in functions}
    c_b = {name: load(lib_b, name) for name in ("kappa1", "kappa23")}
    return {
        "out": out,
        "sources": sources,
        "lib": lib,
        "exe": exe,
        "functions": {f.name(): f for f in functions},
        "c": c,
        "c_b": c_b,
    }


NUMERIC_BC = sp.lambdify(ARGS, [LAW.v_f, LAW.omega_f, LAW.omega_d], modules="numpy")
BC_POINT = st.tuples(
    *[_real(-2.0, 2.0)] * 3,  # e_x, e_y, e_theta
    *[_real(-math.pi, math.pi)] * 2,  # lambda, gamma
    _real(-2.0, 2.0),  # v_l
    _real(-2.0, 2.0),  # omega_l
    _real(-3.0, 3.0),  # l
    _real(-1.0, 1.0),  # ldot
    _real(-1.0, 1.0),  # alphadot
    _real(0.02, 1.0),  # c > 0
    *[_real(0.05, 10.0)] * 3,  # gains > 0
)


@SETTINGS
@given(point=BC_POINT)
@example(point=(0.0,) * 10 + (0.1, 1.0, 1.0, 1.0))
@example(point=(1.0, -1.0, 0.5, math.pi / 2, math.pi, 1.0, 0.5, 2.0, 0.3, -0.2, 0.2, 2.0, 3.0, 4.0))
def test_bc_law_four_ways(built: dict, point: tuple[float, ...]) -> None:
    """Generated C (casadi.external), the CasADi Function, numpy (lambdify) and SymPy evalf agree."""
    values = dict(zip(ARGS, point, strict=True))
    in_c = [float(v) for v in built["c"]["bc_law"](*point)]
    in_casadi = [float(v) for v in built["functions"]["bc_law"](*point)]
    in_numpy = [float(v) for v in NUMERIC_BC(*point)]
    for i, expr in enumerate((LAW.v_f, LAW.omega_f, LAW.omega_d)):
        name = ("v_f", "omega_f", "omega_d")[i]
        assert_close(in_c[i], expr, values, f"{name} (C)")
        assert_close(in_casadi[i], expr, values, f"{name} (CasADi)")
        assert_close(in_numpy[i], expr, values, f"{name} (numpy)")
    assert in_c == in_casadi  # same operations in the same order


@SETTINGS
@given(point=BC_POINT)
def test_lyapunov_monitor_in_c(built: dict, point: tuple[float, ...]) -> None:
    """V2 (Eq. 19, 24) and dV2/dt in C against SymPy; dV2/dt against Eq. (25) as printed, and it is <= 0."""
    values = dict(zip(ARGS, point, strict=True))
    V2, V2_dot = (float(v) for v in built["c"]["lyapunov"](*point))
    assert_close(V2, lyapunov_v2(V), values, "V2")
    eq25 = -V.k1 * V.e_x**2 - V.k2 * V.e_y**2 - V.k3**2 / V.k2 * V.e_theta**2
    assert_close(V2_dot, eq25, values, "V2_dot")
    assert V2 >= 0.0
    assert V2_dot <= 0.0


# --- fuzzy gains: C against scikit-fuzzy


@functools.cache
def sk_fuzzy(which: str, b: bool) -> ctrl.ControlSystemSimulation:
    """scikit-fuzzy version of a FABC system from the problem statement's formulas and Table 1 as text."""
    r, samples = (RANGES_B, SAMPLES_B) if b else (RANGES, None)
    system = (kappa1_system if which == "kappa1" else kappa23_system)(r, output_samples=samples)
    return sk_paper_system(which, r, output_grid(system))


def sk_value(which: str, b: bool, e: float, edot: float) -> float:
    sim = sk_fuzzy(which, b)
    e_name, edot_name, out_name, *_ = paper_params(which, RANGES_B if b else RANGES)
    sim.input[e_name] = e
    sim.input[edot_name] = edot
    sim.compute()
    return float(sim.output[out_name])


unit = _real(-1.5, 1.5)  # in units of the universe half-width: a third of the range is clipped


@pytest.mark.parametrize("b", [False, True], ids=["vertices-grid", "21-point-grid"])
@pytest.mark.parametrize("which", ["kappa1", "kappa23"])
@settings(max_examples=20, deadline=None, database=None)
@given(u=unit, v=unit)
@example(u=0.0, v=0.0)
@example(u=1.0, v=-1.0)
@example(u=-1.4, v=1.3)
def test_fuzzy_gains_in_c_match_skfuzzy(built: dict, which: str, b: bool, u: float, v: float) -> None:
    _, _, _, e_max, edot_max, _, _ = paper_params(which, RANGES_B if b else RANGES)
    e, edot = u * e_max, v * edot_max
    got = float(built["c_b" if b else "c"][which](e, edot))
    assert abs(got - sk_value(which, b, e, edot)) <= FUZZY_TOL


FABC_ARGS = tuple(s for s in ARGS if s not in V.gains)


@settings(max_examples=20, deadline=None, database=None)
@given(point=BC_POINT, rates=st.tuples(_real(-3.0, 3.0), _real(-4.0, 4.0)))
def test_fabc_law_in_c(built: dict, point: tuple[float, ...], rates: tuple[float, float]) -> None:
    """FABC in C: gains = scikit-fuzzy's F1(e_x, e_theta_dot), F2(e_theta - e_y, e_tilde_dot); law = SymPy's BC."""
    base = point[:11]
    out = [float(v) for v in built["c"]["fabc_law"](*base, *rates)]
    v_f, omega_f, omega_d, k1, k2, k3 = out
    values = dict(zip(FABC_ARGS, base, strict=True))
    e_x, e_y, e_theta = base[:3]
    assert abs(k1 - sk_value("kappa1", False, e_x, rates[0])) <= FUZZY_TOL
    assert abs(k2 - sk_value("kappa23", False, e_theta - e_y, rates[1])) <= FUZZY_TOL
    assert k2 == k3
    values.update({V.k1: k1, V.k2: k2, V.k3: k3})
    for got, expr, name in ((v_f, LAW.v_f, "v_f"), (omega_f, LAW.omega_f, "omega_f"), (omega_d, LAW.omega_d, "w_d")):
        assert_close(got, expr, values, f"FABC {name}")


def test_wheels_in_c(built: dict) -> None:
    sv, sw, sr, sb = sp.symbols("v omega wheel_radius half_axle", real=True)
    left, right = wheel_speeds(sv, sw, sr, sb)
    for point in [(0.5, 0.2, 0.03, 0.1), (-1.0, 3.0, 0.05, 0.2), (0.0, 0.0, 0.1, 0.1)]:
        got = [float(v) for v in built["c"]["wheels"](*point)]
        values = dict(zip((sv, sw, sr, sb), point, strict=True))
        assert_close(got[0], left, values, "left")
        assert_close(got[1], right, values, "right")


# --- the C itself


def test_generated_c_compiles_warning_free_and_is_self_contained(built: dict, tmp_path: Path) -> None:
    src = built["sources"]
    cc = find_compiler()
    for files, flags in (([src.source], (*CFLAGS, *SHARED_FLAGS)), ([src.main, src.source], CFLAGS)):
        proc = subprocess.run(
            [*cc, *flags, *map(str, files), "-o", str(tmp_path / "a.out"), "-lm"],
            capture_output=True,
            text=True,
            check=False,
        )
        assert proc.returncode == 0
        assert proc.stderr == ""
    code = src.source.read_text()
    assert re.findall(r"#include\s*<([^>]+)>", code) == ["math.h"]
    assert not re.search(r"\b(malloc|calloc|realloc|free|alloca)\s*\(", code)
    assert not re.search(r"\b(malloc|calloc|realloc|free|alloca)\s*\(", src.main.read_text())
    # no temporary files left behind by the atomic writes
    assert not [p.name for p in built["out"].iterdir() if p.name.endswith(".tmp")]


def test_header_documents_the_layout_from_the_function_names(built: dict) -> None:
    header = built["sources"].header.read_text()
    block = header[: header.index("*/")]
    for f in built["functions"].values():
        section = block[block.index(f"\n * {f.name()}: ") :]
        lines = [ln for ln in section.splitlines() if re.match(r" \*\s+(arg|res)\[\d+\]", ln)]
        names = [f.name_in(i) for i in range(f.n_in())] + [f.name_out(i) for i in range(f.n_out())]
        kinds = [f"arg[{i}]" for i in range(f.n_in())] + [f"res[{i}]" for i in range(f.n_out())]
        for line, kind, name in zip(lines, kinds, names, strict=False):
            assert line.split()[1:3] == [kind, name]
            assert "[" in line.split(name, 1)[1]  # a unit in brackets follows
        assert len(lines) >= len(names)
        assert "unit not documented" not in section.split("work:")[0]
    assert "Eq. 17" in block and "Eq. 22" in block and "Eq. 25" in block
    assert "bc_law_SZ_ARG=14" in block


def _run_main(exe: Path, function: str, rows: list[tuple[float, ...]]) -> list[list[float]]:
    stdin = "\n".join(" ".join(repr(float(v)) for v in row) for row in rows) + "\n"
    proc = subprocess.run([str(exe), function], input=stdin, capture_output=True, text=True, check=True, timeout=30)
    assert proc.stderr == ""
    return [[float(t) for t in line.split()] for line in proc.stdout.splitlines()]


def test_example_main_prints_what_python_computes(built: dict) -> None:
    rng = np.random.default_rng(3)
    n = 25
    bc_rows = [tuple(row) for row in np.column_stack([rng.uniform(-2, 2, (n, 11)), rng.uniform(0.1, 5, (n, 3))])]
    printed = _run_main(built["exe"], "bc_law", bc_rows)
    assert len(printed) == n
    for row, line in zip(bc_rows, printed, strict=True):
        assert line == [float(v) for v in built["c"]["bc_law"](*row)]  # %.17g round-trips exactly
        np.testing.assert_allclose(line, [float(v) for v in NUMERIC_BC(*row)], rtol=1e-11, atol=1e-12)
    fabc_rows = [tuple(row) for row in rng.uniform(-1, 1, (n, 13))]
    fabc_rows = [(*r[:10], 0.2, *r[11:]) for r in fabc_rows]  # c > 0
    printed = _run_main(built["exe"], "fabc_law", fabc_rows)
    for row, line in zip(fabc_rows, printed, strict=True):
        assert line == [float(v) for v in built["c"]["fabc_law"](*row)]
    # whitespace of any kind separates numbers; malformed input and unknown functions fail clearly
    proc = subprocess.run(
        [str(built["exe"]), "wheels"], input="1 2\n\t3 4 5 6 7 8\n", capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0
    assert [[float(t) for t in ln.split()] for ln in proc.stdout.splitlines()] == [[-7 / 3, 3.0], [-43 / 7, 53 / 7]]
    proc = subprocess.run([str(built["exe"]), "wheels"], input="1 2 x", capture_output=True, text=True, check=False)
    assert proc.returncode == 1
    assert "malformed input" in proc.stderr
    proc = subprocess.run([str(built["exe"]), "nope"], input="", capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    assert "usage" in proc.stderr and "bc_law: stdin: e_x e_y" in proc.stderr


# --- build caching, compiler discovery, warning policy


def test_unchanged_inputs_do_not_rebuild(tmp_path: Path) -> None:
    generate_c(wheels_function(), tmp_path, "w")
    lib = build_shared(tmp_path, "w")
    stamp = lib.with_name(lib.name + ".sha256")
    before = {p: p.stat().st_mtime_ns for p in (lib, stamp, tmp_path / "w.c", tmp_path / "w.h")}
    key = stamp.read_text()
    assert len(key.strip()) == 64
    generate_c(wheels_function(), tmp_path, "w")  # same content: files are not rewritten
    assert build_shared(tmp_path, "w") == lib == shared_library_path(tmp_path, "w")
    assert {p: p.stat().st_mtime_ns for p in before} == before
    assert stamp.read_text() == key
    # a different function set changes the sources, hence the hash: rebuilt
    generate_c([wheels_function(), wheels_function("wheels2")], tmp_path, "w")
    build_shared(tmp_path, "w")
    assert stamp.read_text() != key
    assert load(lib, "wheels2").name_out() == ["omega_wheel_left", "omega_wheel_right"]


def test_missing_compiler_is_a_clear_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    sources = generate_c(wheels_function(), tmp_path, "w")
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(CompilerNotFound, match=r"no-such-cc.*not found.*left in place"):
        build_shared(tmp_path, "w")
    monkeypatch.delenv("CC")
    empty = tmp_path / "empty-bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    with pytest.raises(CompilerNotFound, match=r"neither 'cc' nor 'gcc' is on PATH"):
        build_example(tmp_path, "w")
    assert all(p.is_file() for p in sources.paths)
    assert not shared_library_path(tmp_path, "w").exists()


def test_compiler_warnings_fail_the_build(tmp_path: Path) -> None:
    sources = generate_c(wheels_function(), tmp_path, "w")
    with sources.source.open("a") as fh:
        fh.write("\nint w_extra(int a) { int unused; return a; }\n")
    with pytest.raises(BuildError, match="emitted warnings") as info:
        build_shared(tmp_path, "w")
    assert "unused" in info.value.stderr
    assert not shared_library_path(tmp_path, "w").exists()
    assert not [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_cc_environment_variable_is_honoured(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = shutil.which("cc") or shutil.which("gcc")
    assert real is not None
    monkeypatch.setenv("CC", f"{real} -DTOOLKIT_TEST=1")
    assert find_compiler() == [real, "-DTOOLKIT_TEST=1"]
    generate_c(wheels_function(), tmp_path, "w")
    lib = build_shared(tmp_path, "w")
    assert float(load(lib, "wheels")(1.0, 0.0, 0.5, 0.1)[0]) == 2.0
    assert os.access(lib, os.R_OK)


def test_generate_c_rejects_bad_names(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="C identifier"):
        generate_c(wheels_function(), tmp_path, "bad-name")
    with pytest.raises(ValueError, match="duplicate function names"):
        generate_c([wheels_function(), wheels_function()], tmp_path, "w")
    with pytest.raises(ValueError, match="at least one"):
        generate_c([], tmp_path, "w")


def test_inline_min_and_max_keep_libm_meaning(tmp_path):
    """The generated C's min/max, written inline instead of calling libm (c_code._INLINE_HELPERS), against numpy's
    fmin/fmax (C's fmin/fmax: a NaN operand is ignored) on signed zeros, infinities, NaN and ordinary values."""
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    f = ca.Function("minmax", [x, y], [ca.fmin(x, y), ca.fmax(x, y), ca.fabs(x) * ca.fmin(y, 2.0)])
    out = generate_c([f], tmp_path, "minmax")
    source = out.source.read_text()
    assert "return fmin(x, y);" not in source and "static casadi_real casadi_fmin(" in source
    g = load(build_shared(tmp_path, "minmax"), "minmax")
    special = [0.0, -0.0, 1.0, -1.0, 1e-300, -1e300, math.inf, -math.inf, math.nan, 2.0, 3.5]
    for a in special:
        for b in special:
            lo, hi, other = (float(v) for v in g(a, b))
            with np.errstate(all="ignore"):  # inf * 0 and overflow alike on both sides
                wants = (np.fmin(a, b), np.fmax(a, b), abs(a) * np.fmin(b, 2.0))
            for got, want in zip((lo, hi, other), wants, strict=True):
                assert (math.isnan(got) and math.isnan(want)) or got == want, (a, b, got, want)


def test_trusted_pointers_drops_the_null_tests_of_one_flat_function_only(tmp_path):
    """c_code.trusted_pointers: the null tests of the named function's own body go, it becomes static and computes
    the same bits (called here through a loop of ours, with real arrays); a function that calls another generated
    function (which CasADi may hand null pointers) and C of another shape are left as they are."""
    from toolkit.codegen.c_code import trusted_pointers

    x, y = ca.SX.sym("x", 2), ca.SX.sym("y")
    flat = ca.Function("flat", [x, y], [ca.sin(x[0] - y) * ca.cos(x[0] - y) + x[1], ca.fmax(x[1], y)])
    source = generate_c([flat], tmp_path, "tp").source
    text = source.read_text()
    assert "arg[0]? arg[0][0] : 0" in text and "if (res[0]!=0)" in text  # CasADi's shape, as the rewrite expects
    trusted = trusted_pointers(text, "flat")
    body = trusted[trusted.index("static int casadi_f0("):trusted.index("static int flat(")]
    assert "? arg[" not in body and "!=0) res[" not in body and "CASADI_SYMBOL_EXPORT int flat(" not in trusted
    loop = """
CASADI_SYMBOL_EXPORT int calls_flat(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w,
                                    int mem) {
  return flat(arg, res, iw, w, mem);
}
"""
    source.write_text(trusted + loop)
    lib = build_shared(tmp_path, "tp")
    import ctypes

    c = ctypes.CDLL(str(lib))
    dp = ctypes.POINTER(ctypes.c_double)
    rng = np.random.default_rng(3)
    for _ in range(20):
        xv, yv = rng.normal(size=2), rng.normal(size=1)
        o = np.zeros(2)
        arg = (dp * 2)(xv.ctypes.data_as(dp), yv.ctypes.data_as(dp))
        res = (dp * 2)(o[:1].ctypes.data_as(dp), o[1:].ctypes.data_as(dp))
        assert c.calls_flat(arg, res, None, None, 0) == 0
        want = [float(v) for v in flat(xv, yv[0])]
        assert o.tolist() == want
    z = ca.MX.sym("z", 2)
    calling = ca.Function("calling", [z, ca.MX.sym("u")], [flat(z, z[0])[0] * 2])
    text2 = generate_c([calling, flat], tmp_path / "b", "tp2").source.read_text()
    assert "= flat(" in text2 and "casadi_f1(arg1, res1" in text2  # calling calls flat, with a NULL output
    assert trusted_pointers(text2, "calling") == text2
    assert trusted_pointers("int main(void) { return 0; }\n", "calling") == "int main(void) { return 0; }\n"
