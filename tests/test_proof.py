"""The proof checker as a user meets it: true claims verify, false ones are refuted with counterexamples that really
violate them (re-checked here in plain floats or exact rationals, independently of the checker), and each way the
old checker could be talked into a false "verified" now fails to verify."""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from toolkit.proof import Proof, ProofError, Status
from toolkit.proof.loader import run_file, run_files

ROOT = Path(__file__).resolve().parents[1]


def _only(pf: Proof):
    (res,) = pf.check()
    return res


def _exact_point(res) -> dict[str, sp.Rational]:
    return {k: sp.Rational(v) for k, v in res.counterexample_exact.items()}


def test_false_quadratic_claim_is_refuted_with_a_real_counterexample():
    pf = Proof("t")
    x, y = pf.states("x y")
    (k,) = pf.parameters("k")
    pf.sign("not definite", k * x**2 - 3 * x * y + y**2, "positive definite")
    res = _only(pf)
    assert res.status is Status.REFUTED
    p = _exact_point(res)
    # the rational point the kernel checked: k > 0 and the form is <= 0 there, exactly
    assert p["k"] > 0 and p["k"] * p["x"] ** 2 - 3 * p["x"] * p["y"] + p["y"] ** 2 <= 0


def test_false_trig_identity_is_refuted():
    pf = Proof("t")
    (a,) = pf.states("a")
    pf.identity("double angle, wrongly", sp.sin(2 * a), 2 * sp.sin(a))
    res = _only(pf)
    assert res.status is Status.REFUTED
    assert abs(math.sin(2 * res.counterexample["a"]) - 2 * math.sin(res.counterexample["a"])) > 1e-6


def test_true_trig_claims_verify():
    pf = Proof("t")
    a, b = pf.states("a b")
    pf.identity("cos addition", sp.cos(a + b), sp.cos(a) * sp.cos(b) - sp.sin(a) * sp.sin(b))
    pf.identity("Pythagoras", sp.sin(a) ** 2 + sp.cos(a) ** 2, 1)
    pf.identity("half angle", sp.sin(a / 2) ** 2, (1 - sp.cos(a)) / 2)
    pf.identity("tan and sec", sp.tan(a) ** 2 + 1, sp.sec(a) ** 2)
    pf.sign("1 - cos a >= 0", 1 - sp.cos(a), "positive semidefinite", states=[a])
    assert [r.status for r in pf.check()] == [Status.VERIFIED] * 5


def test_an_identity_of_logarithms_is_never_refuted_by_rounding_noise():
    # old bug: a 50-digit evaluation of an exact zero (0.e-113) counted as a sign
    pf = Proof("t")
    a, b = pf.parameters("a b")
    pf.identity("log of a product", sp.log(a * b) - sp.log(a), sp.log(b))
    pf.identity("exp of a sum", sp.exp(a + 2 * b), sp.exp(a) * sp.exp(b) ** 2)
    statuses = [r.status for r in pf.check()]
    assert Status.REFUTED not in statuses
    assert statuses[1] is Status.VERIFIED


def test_missing_state_refutes_definiteness():
    pf = Proof("t")
    x, _y = pf.states("x y")
    pf.sign("x^2 is not definite in (x, y)", x**2, "positive definite")
    res = _only(pf)
    assert res.status is Status.REFUTED
    assert res.counterexample["y"] != 0 and res.counterexample["x"] == 0


def test_singular_form_counterexample_is_an_exact_zero_not_4e_minus_32():
    pf = Proof("t")
    x, y = pf.states("x y")
    pf.sign("singular, not definite", (x - 3 * y) ** 2, "positive definite")
    res = _only(pf)
    assert res.status is Status.REFUTED
    p = _exact_point(res)
    # x != 0 or y != 0 and the value is exactly zero (<= 0), computed here in rationals
    assert (p["x"], p["y"]) != (0, 0) and (p["x"] - 3 * p["y"]) ** 2 == 0


def test_indefinite_means_both_signs_for_every_parameter_value():
    pf = Proof("t")
    x, y = pf.states("x y")
    (a,) = pf.parameters("a", positive=False)
    pf.sign("xy takes both signs", x * y, "indefinite")
    pf.sign("x^2 + y^2 does not", x**2 + y**2, "indefinite")
    # old bug: verified from two witnesses at different a; for a = 0 the form is x^2 >= 0, never negative
    pf.sign("x^2 + a y^2 is not indefinite for every a", x**2 + a * y**2, "indefinite")
    r1, r2, r3 = pf.check()
    assert r1.status is Status.VERIFIED
    assert r2.status is not Status.VERIFIED
    assert r3.status is Status.REFUTED


def test_time_varying_parameter_enters_the_derivative():
    pf = Proof("t")
    (x,) = pf.states("x")
    (k,) = pf.time_varying("k")
    t = sp.Symbol("t", real=True)
    dV = pf.derivative("dV/dt", k * x**2, {x: -x}, equals=sp.diff(k, t) * x**2 - 2 * k * x**2)
    pf.sign("not <= 0 when k grows", dV.value, "negative semidefinite")
    a, b = pf.check()
    assert a.status is Status.VERIFIED
    assert b.status is Status.REFUTED
    rate = next(v for name, v in b.counterexample.items() if name.startswith("d/dt"))
    assert rate > 0


def test_time_varying_real_is_real_not_nonpositive():
    # old bug: positive=False was read as "nonpositive"; k(t) real makes k x^2 indefinite in sign
    pf = Proof("t")
    (x,) = pf.states("x")
    (k,) = pf.time_varying("k", positive=False)
    pf.sign("k x^2 <= 0 (false: k may be positive)", k * x**2, "negative semidefinite")
    res = _only(pf)
    assert res.status is Status.REFUTED
    assert res.counterexample["k(t)"] > 0


def test_an_input_in_V_needs_its_rate():
    # old bug: a reference r(t) in V was held constant, refuting the true tracking claim and verifying a false one
    pf = Proof("t")
    (x,) = pf.states("x")
    r, rdot = pf.inputs("r rdot")
    (k,) = pf.parameters("k")
    V = (x - r) ** 2 / 2
    bad = pf.derivative("r held constant", V, {x: -k * (x - r) + rdot}, equals=-k * (x - r) ** 2)
    good = pf.derivative("tracking", V, {x: -k * (x - r) + rdot, r: rdot}, equals=-k * (x - r) ** 2)
    res_bad, res_good = pf.check()
    assert bad.value is None and res_bad.status is Status.ERROR and "input 'r'" in res_bad.method
    assert good.value is not None and res_good.status is Status.VERIFIED


def test_dynamics_must_cover_every_state_of_V():
    pf = Proof("t")
    x, y = pf.states("x y")
    pf.derivative("y's rate missing", x**2 + y**2, {x: -x}, equals=-2 * x**2)
    res = _only(pf)
    assert res.status is Status.ERROR and "state 'y'" in res.method


def test_floats_are_exact_not_snapped():
    # old bug: factor() rounded 1 - 1e-14 to 1 and declared the form a perfect square
    pf = Proof("t")
    x, y = pf.states("x y")
    pf.sign("not a square", x**2 - 2 * x * y + (1 - 1e-14) * y**2, "positive semidefinite")
    pf.sign("a square plus a little", x**2 - 2 * x * y + (1 + 1e-14) * y**2, "positive semidefinite")
    low, high = pf.check()
    assert low.status is Status.REFUTED
    p = _exact_point(low)
    c = sp.Rational(1 - 1e-14)  # the float's exact value, as the claim was decided
    assert p["x"] ** 2 - 2 * p["x"] * p["y"] + c * p["y"] ** 2 < 0
    assert high.status is Status.VERIFIED


def test_float_bound_near_two_pi_is_not_taken_as_two_pi():
    # old bug: a bound of 6.2831854 became 2*pi, hiding the zero of 1 - cos x at 2*pi inside the interval
    pf = Proof("t")
    (x,) = pf.states("x", bounds={"x": (-6.2831854, 6.2831854)})
    pf.sign("1 - cos x > 0 away from 0 (false: 2 pi is inside)", 1 - sp.cos(x), "positive definite")
    pf2 = Proof("t2")
    (y,) = pf2.states("y", bounds={"y": (-6, 6)})
    pf2.sign("1 - cos y > 0 away from 0 on (-6, 6)", 1 - sp.cos(y), "positive definite")
    assert _only(pf).status is not Status.VERIFIED
    assert _only(pf2).status is Status.VERIFIED


def test_a_vanishing_factor_is_not_lost():
    # old bug: solveset divided out (b - 1)^2 and (1 - cos y), missing their zeros
    pf = Proof("t")
    x, y = pf.states("x y")
    (b,) = pf.parameters("b", positive=False)
    pf.sign("(b - 1)^2 x^2 + y^2 is not definite for every b", (b - 1) ** 2 * x**2 + y**2, "positive definite")
    pf.sign("x^2 + (1 - cos y) is not definite on the whole line", x**2 + 1 - sp.cos(y), "positive definite")
    statuses = [r.status for r in pf.check()]
    assert Status.VERIFIED not in statuses


symmetric = st.lists(st.integers(-5, 5), min_size=6, max_size=6)


@settings(max_examples=40, deadline=None)
@given(symmetric)
def test_definiteness_agrees_with_eigenvalues(entries):
    a, b, c, d, e, f = entries
    Q = np.array([[a, b, c], [b, d, e], [c, e, f]], dtype=float)
    lo = np.linalg.eigvalsh(Q)[0]
    pf = Proof("t")
    xs = sp.Matrix(pf.states("x y z"))
    pf.sign("Q", sp.expand((xs.T * sp.Matrix(Q.astype(int)) * xs)[0]), "positive definite")
    res = _only(pf)
    # for every integer Q: verified exactly when numpy's smallest eigenvalue is clearly positive, refuted otherwise
    if abs(lo) < 1e-9:
        assert res.status is Status.REFUTED  # singular: an exact null vector
    else:
        assert res.status is (Status.VERIFIED if lo > 0 else Status.REFUTED)


def test_kanayama_example_verifies():
    rep = run_file(ROOT / "derivations" / "kanayama_1990.py", write=False)
    assert rep.error is None
    assert rep.results and all(r.status is Status.VERIFIED for r in rep.results)


def test_every_verdict_carries_a_statement_and_a_certificate():
    pf = Proof("t")
    x, y = pf.states("x y")
    (k,) = pf.parameters("k")
    pf.sign("k x^2 + y^2 > 0", k * x**2 + y**2, "positive definite")
    res = _only(pf)
    assert res.status is Status.VERIFIED and res.certificate == "Sylvester's criterion"
    assert res.statement == "for all k > 0: f(0) = 0 and f > 0 at every state vector != 0 with x real, y real"


# ------------------------------------------------------------------------------------------------ declarations


def test_declaration_hygiene():
    pf = Proof("t")
    with pytest.raises(ProofError, match=r"state .x. carries assumptions"):
        pf.states(sp.Symbol("x", positive=True))
    with pytest.raises(ProofError, match="bounds of 'y' are empty"):
        pf.states("y", bounds={"y": (1, -1)})
    with pytest.raises(ProofError, match="declared twice"):
        pf.states("z")
        pf.parameters("z")


def test_claim_hygiene_errors_name_the_symbol_and_keep_the_other_claims():
    pf = Proof("t")
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    t = sp.Symbol("t", real=True)
    pf.sign("wrong x", sp.Symbol("x", positive=True) ** 2, "positive definite")
    pf.sign("undeclared t", x**2 * t, "positive semidefinite")
    pf.sign("a matrix", sp.Matrix([x, x]), "positive definite")
    pf.identity("zoo", x / sp.Integer(0), 1)
    pf.sign("no states", k, "positive semidefinite", states=[])
    pf.sign("not a state", x**2, "positive definite", states=[k])
    pf.sign("bad kind", x**2, "positive")
    pf.sign("fine", x**2, "positive definite")
    results = pf.check()
    assert [r.status for r in results] == [Status.ERROR] * 7 + [Status.VERIFIED]
    messages = [r.method for r in results]
    assert "symbol 'x'" in messages[0] and "declared as a state" in messages[0]
    assert "undeclared symbol 't'" in messages[1]
    assert "matrix" in messages[2]
    assert "zoo" in messages[3]
    assert "at least one state" in messages[4]
    assert "'k' is not a declared state" in messages[5]
    assert "unknown sign kind 'positive'" in messages[6]


def test_definite_claim_needs_the_origin_inside_the_bounds():
    pf = Proof("t")
    (x,) = pf.states("x", bounds={"x": (1, 2)})
    pf.sign("origin outside", x**2, "positive definite")
    res = _only(pf)
    assert res.status is Status.ERROR and "origin" in res.method


def test_expected_refutation():
    pf = Proof("t")
    x, y = pf.states("x y")
    pf.sign("the paper's claim, which fails", x**2 - y**2, "positive semidefinite", expect="refuted")
    pf.sign("a true claim expected to fail", x**2 + y**2, "positive semidefinite", expect="refuted")
    fails, holds = pf.check()
    assert fails.status is Status.REFUTED and fails.as_expected
    assert holds.status is Status.VERIFIED and not holds.as_expected


# ----------------------------------------------------------------------------------------------------- files


def _write(tmp_path: Path, body: str, name: str = "my_proof.py") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(body))
    return p


def test_file_that_raises_names_file_and_line_and_keeps_earlier_claims(tmp_path):
    p = _write(tmp_path, """\
        from toolkit.proof import Proof
        pf = Proof("x")
        (x,) = pf.states("x")
        pf.sign("x^2 >= 0", x**2, "positive semidefinite")
        1 / 0
        """)
    rep = run_file(p, write=False)
    assert rep.failed
    assert f"{p}:5" in rep.error and "ZeroDivisionError" in rep.error
    assert [r.status for r in rep.results] == [Status.VERIFIED]


def test_undeclared_symbol_names_file_line_and_claim(tmp_path):
    p = _write(tmp_path, """\
        import sympy as sp
        from toolkit.proof import Proof
        pf = Proof("x")
        (x,) = pf.states("x")
        q = sp.Symbol("q")
        pf.identity("uses q", x + q, q + x)
        """)
    rep = run_file(p, write=False)
    (res,) = rep.results
    assert rep.failed and res.status is Status.ERROR
    assert (res.file, res.line, res.label) == (str(p), 6, "uses q") and "undeclared symbol 'q'" in res.method


def test_claim_about_a_parameter_rate(tmp_path):
    p = _write(tmp_path, """\
        from toolkit.proof import Proof
        pf = Proof("x")
        (x,) = pf.states("x")
        (k,) = pf.parameters("k")
        pf.derivative("V along k", x**2, {k: -k}, equals=0)
        """)
    (res,) = run_file(p, write=False).results
    assert res.line == 5 and res.status is Status.ERROR and "'k', which is a parameter (constant)" in res.method


def test_file_without_a_proof(tmp_path):
    rep = run_file(_write(tmp_path, "x = 1\n"), write=False)
    assert "defines no Proof" in rep.error


def test_every_proof_is_checked_wherever_it_was_made(tmp_path):
    # old bug: only Proofs bound to module-level names were checked
    p = _write(tmp_path, """\
        from toolkit.proof import Proof

        def helper():
            pf = Proof("made in a function")
            (x,) = pf.states("x")
            pf.sign("false", -x**2, "positive definite")

        helper()
        for k in range(2):
            pf = Proof(f"made in a loop {k}")
            (y,) = pf.states("y")
            pf.sign("same label", y**2, "positive definite")
        """)
    rep = run_file(p, write=False)
    assert rep.proofs == ("made in a function", "made in a loop 0", "made in a loop 1")
    assert [r.status for r in rep.results] == [Status.REFUTED, Status.VERIFIED, Status.VERIFIED]
    assert len({r.id for r in rep.results}) == 3 and rep.failed


# The time limit applies to every file of the run: only the hanging file's case needs a short one, and it is long
# enough for the good file beside it to be judged on a loaded machine (2 s was not, under a full parallel suite).
@pytest.mark.parametrize(("body", "message", "timeout"), [
    ("import sys\nsys.exit(0)\n", "called sys.exit(0)", 120),
    ("import os\nos._exit(0)\n", "exited with code 0 before reporting", 120),
    ("import os, signal\nos.kill(os.getpid(), signal.SIGSEGV)\n", "killed by SIGSEGV", 120),
    ("while True:\n    pass\n", "timed out after 8 s", 8),
])
def test_a_file_that_exits_crashes_or_hangs_is_that_files_error(tmp_path, body, message, timeout):
    bad = _write(tmp_path, "from toolkit.proof import Proof\npf = Proof('x')\n" + body, "bad.py")
    good = _write(tmp_path, """\
        from toolkit.proof import Proof
        pf = Proof("good")
        (x,) = pf.states("x")
        pf.sign("x^2 >= 0", x**2, "positive semidefinite")
        """, "good.py")
    bad_rep, good_rep = run_files([bad, good], write=True, jobs=2, timeout=timeout)
    assert bad_rep.failed and message in bad_rep.error
    assert not good_rep.failed and [r.status for r in good_rep.results] == [Status.VERIFIED]
    assert (tmp_path / "good.md").is_file() and not (tmp_path / "bad.md").exists()
    assert not list(tmp_path.glob(".*.tmp"))


def test_markdown_written_whole_beside_the_file(tmp_path):
    p = _write(tmp_path, """\
        from toolkit.proof import Proof
        pf = Proof("Tiny")
        (x,) = pf.states("x")
        pf.sign("x^2 >= 0", x**2, "positive semidefinite")
        pf.derivative("dV/dt", x**2, {x: -x}, equals=-2 * x**2)
        """)
    rep = run_file(p)
    md = (tmp_path / "my_proof.md").read_text()
    assert rep.written == (str(tmp_path / "my_proof.md"),)
    assert md.startswith("# Tiny") and "verified" in md and "x^{2}" in md
    assert "Statement: f >= 0 at every state vector with x real." in md
    assert "V = x^{2}" in md and r"\dot{x} = - x" in md
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
def test_interrupting_fabc_check_ends_every_worker_and_writes_nothing(tmp_path, sig):
    import os
    import signal
    import subprocess
    import sys
    import time

    loop = _write(tmp_path, "from toolkit.proof import Proof\npf = Proof('x')\nwhile True:\n    pass\n", "loop.py")
    slow = _write(tmp_path, "import time\nfrom toolkit.proof import Proof\npf = Proof('y')\ntime.sleep(60)\n",
                  "slow.py")
    proc = subprocess.Popen([sys.executable, "-m", "toolkit.cli", "check", str(loop), str(slow)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)

    def workers() -> list[int]:
        found = []
        for pid in os.listdir("/proc"):
            if pid.isdigit() and int(pid) != proc.pid:
                try:
                    cmd = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
                    state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
                except OSError:
                    continue
                if str(loop) in cmd and state != "Z":
                    found.append(int(pid))
        return found

    deadline = time.monotonic() + 30
    while len(workers()) < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
    assert len(workers()) == 2, "both files should be running in their own workers"
    proc.send_signal(getattr(signal, sig))
    _out, err = proc.communicate(timeout=30)
    # the parent stops with the conventional code and one line; no worker outlives it; nothing is written
    assert proc.returncode == (143 if sig == "SIGTERM" else 130)
    assert "nothing was written" in err and "Traceback" not in err
    deadline = time.monotonic() + 10
    while workers() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert workers() == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["loop.py", "slow.py"]


def test_the_files_processes_inherit_one_fresh_derivation(tmp_path):
    """run_files derives the error dynamics once, in its own process with the disk cache off, while the first files
    run: each file started after finds it in its process's memo, under the fresh key (never a result from disk)."""
    body = """\
        import json, pathlib
        from toolkit.proof import Proof
        from toolkit.symbolic.error_dynamics import DEFAULT_CONVENTION, _derive_error_dynamics
        from toolkit.symbolic.cache import enabled
        info = _derive_error_dynamics.cache_info()
        _derive_error_dynamics(DEFAULT_CONVENTION, None, False)
        after = _derive_error_dynamics.cache_info()
        pathlib.Path(__file__).with_suffix(".json").write_text(json.dumps(
            {"held": info.currsize, "hits": after.hits - info.hits, "misses": after.misses - info.misses,
             "cache_on": enabled()}))
        pf = Proof("inherits")
        (x,) = pf.states("x")
        pf.sign("x^2 >= 0", x**2, "positive semidefinite")
        """
    files = [_write(tmp_path, body, f"f{i}.py") for i in range(3)]
    reports = run_files(files, write=False, jobs=1, timeout=120)
    assert all(not r.failed for r in reports)
    seen = [json.loads(f.with_suffix(".json").read_text()) for f in files]
    for s in seen[1:]:  # the first file started before the derivation: it derived on its own
        assert s == {"held": s["held"], "hits": 1, "misses": 0, "cache_on": False} and s["held"] >= 1


def test_a_region_may_be_a_union_and_the_claim_holds_on_each_part():
    """``region=Or(...)``: verified when every part verifies; refuted with a counterexample that lies in one part
    (re-checked here: it satisfies that part and violates the claim); an indefiniteness claim needs one part."""
    pf = Proof("union")
    (x,) = pf.states("x")
    pf.sign("x^2 - 1 >= 0 off (-1, 1)", x**2 - 1, "positive semidefinite", region=sp.Or(x > 1, x < -1))
    pf.sign("x - 1 >= 0 on x > 2 or x > 0 (false)", x - 1, "positive semidefinite",
            region=[sp.Or(x > 2, x > 0)], expect="refuted")
    pf.sign("x takes both signs on x < -1 or x > 1", x, "indefinite", region=sp.Or(x > 1, x < -1))
    ok, bad, indef = pf.check()
    assert ok.status is Status.VERIFIED and "on the union of 2 regions" in ok.statement
    assert bad.status is Status.REFUTED
    point = _exact_point(bad)["x"]
    assert point > 0 and point - 1 < 0  # in the part x > 0, and x - 1 < 0 there
    assert indef.status is Status.INCONCLUSIVE  # each part holds one sign only: not decided part by part


def test_time_may_appear_in_a_derivative_claim():
    from toolkit.symbolic.variables import t

    pf = Proof("time")
    (x,) = pf.states("x")
    pf.derivative("V = t x^2 along x' = -x", t * x**2, {x: -x}, equals=x**2 - 2 * t * x**2)
    pf.derivative("the same, with the dV/dt of V = x^2 (false)", t * x**2, {x: -x}, equals=-2 * t * x**2,
                  expect="refuted")
    good, wrong = pf.check()
    assert good.status is Status.VERIFIED and "t real" in good.statement
    assert wrong.status is Status.REFUTED
    p = _exact_point(wrong)
    assert p["x"] ** 2 != 0  # the missing term x^2 is nonzero there
