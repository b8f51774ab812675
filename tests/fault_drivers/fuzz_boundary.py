"""Fuzz the boundary to compiled code, in a process of its own: ``fuzz_boundary.py BATCH EXAMPLES SEED``
(files, the compile cache among them, go to a new folder in ``$FABC_FUZZ_WORK``, else in the system's temporary
folder).

``tests/test_boundaries.py`` runs each batch as a child process, so that a call that corrupts memory is a failing
exit code (a signal, or glibc's abort) there instead of the end of pytest.  Each batch is a hypothesis test:

* ``vm``: CasADi Functions of random input and output shapes, called through
  :func:`toolkit.sim.fastsim.call_buffered` with arrays of random shapes and element types: every call either gives
  what CasADi's own evaluation gives or raises :class:`~toolkit.core.boundary.BoundaryError`.
* ``compiled``: closed-loop steps of random sizes (a next state of another size than the state, outputs that are
  not columns), rolled out as generated C (:func:`toolkit.sim.fastsim._compiled_step_rollout`): a step that does not
  fit is refused before any C; one that fits is compiled, agrees with CasADi's ``mapaccum`` of the same step, and
  is then called through ``call_buffered`` and the run plans' ``ctypes`` rollout with buffers of random sizes.
* ``designs``: design files with a random number of states, intermediate quantities and reported columns, one
  output of which may be a SymPy Matrix of random shape: a Matrix is the file's error naming the output and its
  line; a design of scalars runs on the compiled engine, and its rollout refuses buffers of the wrong size.

Exit 0: every example held.  Anything else (an assertion, an unexpected exception, a crash) is a failure.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

BATCH, EXAMPLES, SEED = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
#: How the examples ended, printed at the end (that the batch reached the compiled code it is meant to test).
SEEN: dict[str, int] = {}


def saw(what: str) -> None:
    SEEN[what] = SEEN.get(what, 0) + 1
WORK = Path(tempfile.mkdtemp(prefix="fuzz-boundary-", dir=os.environ.get("FABC_FUZZ_WORK")))
os.environ["FABC_CACHE_DIR"] = str(WORK / "cache")  # before the toolkit reads it

import casadi as ca  # noqa: E402

from toolkit.core.boundary import BoundaryError  # noqa: E402
from toolkit.sim import runplan  # noqa: E402
from toolkit.sim.fastsim import call_buffered  # noqa: E402

SETTINGS = settings(max_examples=EXAMPLES, deadline=None, database=None, print_blob=True,
                    suppress_health_check=list(HealthCheck))

dims = st.integers(0, 4)
shapes = st.tuples(dims, st.integers(1, 3))


def sparse_or_dense(rows: int, cols: int, sparse: bool) -> ca.Sparsity:
    if sparse and rows * cols > 1:
        return ca.Sparsity.diag(min(rows, cols), cols) if rows >= cols else ca.Sparsity.lower(rows)
    return ca.Sparsity.dense(rows, cols)


@st.composite
def wrong_arrays(draw, slots: list[tuple[int, int]]) -> list[np.ndarray]:
    """Arrays for the slots ``(rows, cols)``, some of a wrong size, shape or element type."""
    out = []
    for rows, cols in slots:
        kind = draw(st.sampled_from(["right", "right", "flat", "size", "transposed", "int", "float32", "empty"]))
        if kind == "right":
            a = np.asarray(draw(st.lists(st.floats(-2, 2), min_size=rows * cols, max_size=rows * cols)), float)
            a = a.reshape(rows, cols, order="F")
        elif kind == "flat":
            a = np.linspace(-1, 1, rows * cols)
        elif kind == "size":
            a = np.zeros(max(rows * cols + draw(st.sampled_from([-2, -1, 1, 3, 50])), 0))
        elif kind == "transposed":
            a = np.zeros((cols, rows))
        elif kind == "int":
            a = np.zeros((rows, cols), dtype=np.int64)
        elif kind == "float32":
            a = np.zeros((rows, cols), dtype=np.float32)
        else:
            a = np.zeros((0,))
        out.append(a)
    return out


def fits(arrays: list[np.ndarray], slots: list[tuple[int, int]]) -> bool:
    """Whether call_buffered must accept ``arrays`` (the shapes it documents; any numeric element type)."""
    for a, (rows, cols) in zip(arrays, slots, strict=True):
        allowed = {(rows, cols), (rows * cols,)} | ({()} if rows * cols == 1 else set())
        if a.shape not in allowed:
            return False
    return True


# ------------------------------------------------------------------------------------------------------ vm
@st.composite
def vm_case(draw):
    n_in, n_out = draw(st.integers(1, 3)), draw(st.integers(1, 3))
    ins = [draw(shapes) for _ in range(n_in)]
    sparse = draw(st.booleans())
    syms = [ca.SX.sym(f"x{i}", rows, cols) for i, (rows, cols) in enumerate(ins)]
    total = sum(ca.sum1(ca.sum2(s)) for s in syms if s.numel()) if any(s.numel() for s in syms) else ca.SX(0)
    outs = []
    for j in range(n_out):
        rows, cols = draw(shapes)
        sp = sparse_or_dense(rows, cols, sparse and j == 0)
        outs.append(ca.SX(sp, 1) * (total + j))
    f = ca.Function("fz", syms, outs)
    return f, ins, draw(wrong_arrays(ins))


@SETTINGS
@seed(SEED)
@given(vm_case())
def test_vm(case) -> None:
    f, ins, arrays = case
    dense = all(f.sparsity_out(j).is_dense() for j in range(f.n_out()))
    try:
        got = call_buffered(f, arrays)
    except BoundaryError:
        assert not (dense and fits(arrays, ins)), "a buffer that fits was refused"
        saw("refused")
        return
    saw("called")
    assert dense and fits(arrays, ins), "a buffer that does not fit was called"
    want = f(*[np.asarray(a, float).reshape(r, c, order="F") for a, (r, c) in zip(arrays, ins, strict=True)])
    want = [want] if f.n_out() == 1 else want
    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(g, np.array(ca.DM(w)).reshape(g.shape), rtol=1e-12, atol=1e-12)


# ---------------------------------------------------------------------------------------------- compiled
@st.composite
def step_case(draw):
    ns, nsig, npar = draw(st.integers(1, 4)), draw(st.integers(1, 3)), draw(st.integers(1, 2))
    ns_next = draw(st.sampled_from([ns, ns, ns, ns + draw(st.sampled_from([-1, 1, 2 * ns]))]))
    nout, out_cols = draw(st.integers(1, 4)), draw(st.sampled_from([1, 1, 1, 2]))
    n_steps, batch, with_states = draw(st.integers(1, 4)), draw(st.integers(1, 2)), draw(st.booleans())
    s, sig, par = ca.SX.sym("state", ns), ca.SX.sym("signals", nsig), ca.SX.sym("params", npar)
    nxt = ca.vertcat(*[0.5 * s[k % ns] + sig[k % nsig] * par[k % npar] for k in range(max(ns_next, 0))])
    out = ca.repmat(ca.vertcat(*[s[k % ns] * (k + 1) - sig[0] for k in range(nout)]), 1, out_cols)
    step = ca.Function("step", [s, sig, par], [nxt if ns_next else ca.SX(0, 1), out],
                       ["state", "signals", "params"], ["state_next", "out"])
    return step, (ns, nsig, npar, ns_next, nout, out_cols), (n_steps, batch, with_states), draw(st.data())


@SETTINGS
@seed(SEED)
@given(step_case())
def test_compiled(case) -> None:
    from toolkit.codegen.c_code import shared_library_path
    from toolkit.sim.fastsim import _compiled_step_rollout, cache_dir

    step, (ns, nsig, npar, ns_next, _, out_cols), (n_steps, batch, with_states), data = case
    try:
        roll = _compiled_step_rollout(step, "fuzz", n_steps, batch, with_states)
    except BoundaryError:
        assert ns_next != ns or out_cols != 1, "a step that fits was refused"
        saw("step refused")
        return
    saw("compiled")
    assert ns_next == ns and out_cols == 1, "a step that does not fit was compiled"
    acc = step.mapaccum("acc", n_steps, [0], [0])
    s0, sg = ca.MX.sym("s0", ns), ca.MX.sym("sig", nsig, n_steps)
    pr = ca.MX.sym("par", npar)
    states, outs = acc(s0, sg, ca.repmat(pr, 1, n_steps))
    ref = ca.Function("ref", [s0, sg, pr], [states, outs] if with_states else [outs])
    ref = ref.map("ref_map", "serial", batch, [1], []) if batch > 1 else ref
    slots = [(ns, batch), (nsig, n_steps), (npar, batch)]
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    good = [rng.uniform(-1, 1, shape) for shape in slots]
    got = call_buffered(roll, good)
    want = ref(*good)
    want = [want] if not isinstance(want, tuple) else want
    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(g, np.array(w), rtol=1e-12, atol=1e-12)
    arrays = data.draw(wrong_arrays(slots))
    try:
        call_buffered(roll, arrays)
    except BoundaryError:
        assert not fits(arrays, slots)
    else:
        assert fits(arrays, slots)
    if with_states and batch == 1:  # the run plans' ctypes path to the same library
        name = roll.name()
        rollout = runplan.ctypes_rollout(shared_library_path(cache_dir() / name, name), name)
        s0v, sigv, parv = (rng.uniform(-1, 1, n) for n in (ns, (nsig, n_steps), npar))
        for g, w in zip(rollout(s0v, sigv, parv), ref(s0v, sigv, parv), strict=True):
            np.testing.assert_allclose(g, np.array(w), rtol=1e-12, atol=1e-12)
        bad = data.draw(st.sampled_from(["state", "signals", "params"]))
        delta = data.draw(st.sampled_from([-1, 1, 7]))
        args = [s0v, sigv, parv]
        k = ["state", "signals", "params"].index(bad)
        args[k] = np.zeros(max(np.size(args[k]) + delta, 0)) if k != 1 else np.zeros((nsig, max(n_steps + delta, 0)))
        try:
            rollout(*args)
        except runplan.PlanNotApplicable as exc:
            assert isinstance(exc.__cause__, BoundaryError), exc
        else:
            raise AssertionError(f"a {bad} buffer of the wrong size was handed to the library")


# ----------------------------------------------------------------------------------------------- designs
SLOTS = ("v_f", "omega_f", "let", "report", "lyapunov", "update")


@st.composite
def design_case(draw):
    n_states, n_lets = draw(st.integers(0, 2)), draw(st.integers(0, 2))
    reports = draw(st.lists(st.sampled_from(["omega_d", "k1", "k2", "k3"]), unique=True, max_size=4))
    lyap = draw(st.booleans())
    bad = draw(st.none() | st.sampled_from(SLOTS))
    shape = (draw(st.integers(1, 3)), draw(st.integers(1, 3)))
    if bad == "let" and not n_lets:
        n_lets = 1
    if bad == "report" and not reports:
        reports = ["k1"]
    if bad == "update" and not n_states:
        n_states = 1
    if bad == "lyapunov":
        lyap = True
    return n_states, n_lets, reports, lyap, bad, shape


def design_text(n_states: int, n_lets: int, reports: list[str], lyap: bool, bad: str | None,
                shape: tuple[int, int]) -> tuple[str, int | None, str | None]:
    """A design file, the line of its Matrix (if ``bad``) and the output the error must name."""
    rows, cols = shape
    matrix = f"sp.Matrix({rows}, {cols}, lambda i, j: e_x + i - j)"
    lines = ["import sympy as sp", "from toolkit.control.design import Design", "",
             "d = Design('fuzzed', 'a design of random sizes')",
             "e_x, e_y, e_theta, v_l, omega_l = d.inputs('e_x', 'e_y', 'e_theta', 'v_l', 'omega_l')"]
    at: int | None = None
    names: str | None = None

    def add(line: str, is_bad: bool, name: str) -> None:
        nonlocal at, names
        lines.append(line)
        if is_bad:
            at, names = len(lines), name

    states = [f"s{i}" for i in range(n_states)]
    for s in states:
        lines.append(f"{s} = d.state('{s}', initial=0.1)")
    acc = "e_x"
    for i in range(n_lets):
        value = matrix if bad == "let" and i == n_lets - 1 else f"{acc} / 2 + e_y * {i + 1}"
        add(f"q{i} = d.let('q{i}', {value})", bad == "let" and i == n_lets - 1, f"q{i}")
        acc = f"q{i}"
    for k, s in enumerate(states):
        value = matrix if bad == "update" and k == 0 else f"0.9 * {s} + 0.01 * e_x"
        add(f"d.update({s}={value})", bad == "update" and k == 0, f"the update of {s}")
    v_f = matrix if bad == "v_f" else f"v_l * sp.cos(e_theta) + 0.5 * {acc}"
    w_f = matrix if bad == "omega_f" else "omega_l + 0.01 * e_y + sp.sin(e_theta)" + "".join(f" + {s}" for s in states)
    add(f"d.law(v_f={v_f}, omega_f={w_f})", bad in ("v_f", "omega_f"), bad or "")
    for k, name in enumerate(reports):
        value = matrix if bad == "report" and k == 0 else f"e_x * {k + 1}"
        add(f"d.report({name}={value})", bad == "report" and k == 0, name)
    if lyap:
        value = matrix if bad == "lyapunov" else "(e_x**2 + e_y**2) / 2"
        add(f"d.lyapunov({value})", bad == "lyapunov", "the Lyapunov function")
    return "\n".join(lines) + "\n", at, names


@SETTINGS
@seed(SEED)
@given(design_case(), st.data())
def test_designs(case, data) -> None:
    import dataclasses

    from toolkit.control.design import DesignError, load_design
    from toolkit.sim.fastsim import design_rollout, exogenous_problem, simulate_compiled
    from toolkit.sim.scenario import builtin_scenario, load_scenario
    from toolkit.sim.simulation import design_scenario, make_controller

    text, line, output = design_text(*case)
    path = Path(tempfile.mkdtemp(dir=WORK)) / "fuzzed.py"
    path.write_text(text)
    bad = case[4]
    try:
        load_design(path)
    except DesignError as exc:
        assert bad is not None, f"a design of scalars was refused: {exc}\n{text}"
        assert f"{path}:{line}: {output}: must be a scalar expression" in str(exc), (str(exc), text)
        saw(f"refused ({bad})")
        return
    saw("simulated")
    assert bad is None, f"a design with a Matrix in {bad} was accepted:\n{text}"
    sc = load_scenario(builtin_scenario("case_a"))
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=0.2))
    result = simulate_compiled(sc, str(path))
    n = len(result.t)
    assert all(np.isfinite(result.followers[0][c]).all() and result.followers[0][c].shape == (n,)
               for c in ("wheel_left", "v", "e_x"))
    ctl = make_controller(design_scenario(sc, str(path)))
    roll = design_rollout(ctl, len(exogenous_problem(sc).t))
    slots = [(roll.size1_in(i), roll.size2_in(i)) for i in range(3)]
    arrays = data.draw(wrong_arrays(slots))
    try:
        call_buffered(roll, arrays)
    except BoundaryError:
        assert not fits(arrays, slots)
    else:
        assert fits(arrays, slots)


if __name__ == "__main__":
    {"vm": test_vm, "compiled": test_compiled, "designs": test_designs}[BATCH]()
    print(f"{BATCH}: {EXAMPLES} examples held;", ", ".join(f"{k} {v}" for k, v in sorted(SEEN.items())))
