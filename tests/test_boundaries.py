"""Hard boundaries around user code and data (issue 32): what crosses into compiled code is checked first, a cache
entry that is not a regular file never blocks, names with markup or control characters neither break nor colour
the terminal, and the caches hold data, not code.

Like :mod:`tests.test_faults`, most tests run the CLI as a subprocess and assert the exit code, the message and what
is left behind; anything that could crash the interpreter (a call into compiled code with a wrong buffer) runs in a
child process, so a crash is a failing exit code rather than the end of pytest.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
FABC = [PY, "-m", "toolkit.cli"]
CASE_A = (ROOT / "toolkit" / "scenarios" / "case_a.toml").read_text(encoding="utf-8")


def env(tmp_path: Path, **extra: str) -> dict[str, str]:
    e = dict(os.environ)
    e.setdefault("FABC_CACHE_DIR", str(tmp_path / "cache"))
    e.update(extra)
    return e


def run(args: list[str], tmp_path: Path, *, timeout: float = 300, **extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(FABC + args, capture_output=True, text=True, timeout=timeout, cwd=tmp_path,
                          env=env(tmp_path, **extra))


def no_traceback(proc: subprocess.CompletedProcess) -> None:
    assert "Traceback" not in proc.stderr, proc.stderr


def python(code: str, tmp_path: Path, *, timeout: float = 300, **extra: str) -> subprocess.CompletedProcess:
    """``code`` run by a fresh interpreter in ``tmp_path`` (a crash there is a negative exit code here)."""
    return subprocess.run([PY, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=timeout,
                          cwd=tmp_path, env=env(tmp_path, PYTHONPATH=str(ROOT), **extra))


def short_case_a(tmp_path: Path, seconds: float = 1.0, name: str = "short.toml") -> Path:
    path = tmp_path / name
    path.write_text(CASE_A.replace("duration = 60.0", f"duration = {seconds}", 1), encoding="utf-8")
    assert f"duration = {seconds}" in path.read_text()
    return path


# --------------------------------------------------------------------------------------------------
# 1. Memory at the ctypes boundary: a design's outputs are scalars, every buffer is checked before a call
# --------------------------------------------------------------------------------------------------

_DESIGN_HEAD = """\
import sympy as sp
from toolkit.control.design import Design

d = Design("shapes", "a design with a non-scalar output")
e_x, e_y, v_l = d.inputs("e_x", "e_y", "v_l")
"""

#: (body, the output the message names, its line in the file): a SymPy Matrix passes sympify(strict=True) as an
#: Expr in SymPy 1.14, and a column of three in v_f made the compiled rollout write nine states into three.
MATRIX_OUTPUTS = [
    ("d.law(v_f=sp.Matrix([v_l + e_x, e_y, e_x]), omega_f=e_y)\n", "v_f", 6),
    ("d.law(v_f=v_l + e_x,\n      omega_f=sp.Matrix([[e_y, e_x]]))\n", "omega_f", 6),
    ("d.law(v_f=sp.ImmutableMatrix([v_l]), omega_f=e_y)\n", "v_f", 6),
    ("m = d.let('m', sp.Matrix([e_x, e_y]))\nd.law(v_f=v_l + m, omega_f=e_y)\n", "m", 6),
    ("d.law(v_f=v_l + e_x, omega_f=e_y)\nd.report(k1=sp.Matrix([e_x, e_x]))\n", "k1", 7),
    ("d.law(v_f=v_l + e_x, omega_f=e_y)\nd.lyapunov(sp.Matrix([[e_x**2, 0], [0, e_y**2]]))\n",
     "the Lyapunov function", 7),
    ("d.law(v_f=v_l + e_x, omega_f=sp.MatrixSymbol('A', 2, 1))\n", "omega_f", 6),
]


@pytest.mark.parametrize("engine", ["compiled", "numpy"])
@pytest.mark.parametrize("body, output, line", MATRIX_OUTPUTS,
                         ids=["column-v_f", "row-omega_f", "1x1-v_f", "let", "report", "lyapunov", "matrix-symbol"])
def test_a_non_scalar_output_is_an_error_of_the_design_file(tmp_path, body, output, line, engine):
    design = tmp_path / "shapes.py"
    design.write_text(_DESIGN_HEAD + body, encoding="utf-8")
    proc = run(["simulate", str(short_case_a(tmp_path)), "--controller", str(design), "--engine", engine,
                "--out", str(tmp_path / "run")], tmp_path)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    no_traceback(proc)
    message = " ".join(proc.stderr.split())
    assert f"{design}:{line}: {output}:" in message, message
    assert "must be a scalar" in message
    assert not (tmp_path / "run").exists()


def _step(ns: int, ns_next: int, nout: int, out_cols: int = 1):
    """A closed-loop step ``(state, signals, params) -> (state_next, out)`` of the given sizes."""
    import casadi as ca

    s, sig, par = ca.SX.sym("state", ns), ca.SX.sym("signals", 2), ca.SX.sym("params", 1)
    nxt = ca.vertcat(*[s[k % ns] + sig[0] * par[0] for k in range(ns_next)])
    out = ca.repmat(ca.vertcat(*[s[0] * (k + 1) + sig[1] for k in range(nout)]), 1, out_cols)
    return ca.Function("step", [s, sig, par], [nxt, out], ["state", "signals", "params"], ["state_next", "out"])


@pytest.mark.parametrize("ns, ns_next, nout, out_cols, needle", [
    (3, 9, 2, 1, "state_next (9x1) does not fit its state (3x1)"),
    (3, 2, 2, 1, "state_next (2x1) does not fit its state (3x1)"),
    (2, 2, 3, 2, "out (3x2) is not a column"),
])
def test_the_rollout_loops_refuse_a_step_whose_sizes_do_not_fit(ns, ns_next, nout, out_cols, needle):
    """The generated loops hand the step pointers into the caller's arrays with strides of the state's size: a
    step whose next state is larger writes past them (nine values into three made ``double free or
    corruption``), so such a step never gets its C."""
    from toolkit.codegen.closed_loop import rollout_driver_source
    from toolkit.core.boundary import BoundaryError

    with pytest.raises(BoundaryError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        rollout_driver_source("roll", "step", _step(ns, ns_next, nout, out_cols), 5, True)


def test_call_buffered_refuses_buffers_that_do_not_fit():
    """The CasADi buffer call takes raw pointers: a wrong size is a clear error before the call, not an overrun."""
    from toolkit.core.boundary import BoundaryError
    from toolkit.sim.fastsim import call_buffered

    f = _step(2, 2, 3)
    good = [np.zeros(2), np.zeros(2), np.ones(1)]
    states, outs = call_buffered(f, good)
    assert states.shape == (2, 1) and outs.shape == (3, 1)
    for i, wrong in ((0, np.zeros(3)), (1, np.zeros(1)), (2, np.zeros((2, 2))), (0, np.zeros(0))):
        args = list(good)
        args[i] = wrong
        with pytest.raises(BoundaryError, match=f"input {f.name_in(i)}"):
            call_buffered(f, args)
    with pytest.raises(BoundaryError, match="2 input buffers for its 3 inputs"):
        call_buffered(f, good[:2])


def test_check_buffers_names_each_kind_of_misfit():
    from toolkit.core.boundary import BoundaryError, Slot, check_buffers

    ins, outs = (Slot("x", 3, 1),), (Slot("y", 2, 4),)
    ok_in, ok_out = np.zeros(3), np.zeros((4, 2))
    check_buffers("f", ins, outs, [ok_in], [ok_out])
    check_buffers("f", ins, outs, [ok_in], [np.zeros(8)])
    read_only = np.zeros((4, 2))
    read_only.flags.writeable = False
    cases = [
        ([np.zeros(3, np.float32)], [ok_out], "holds float32"),
        ([np.zeros(3, np.int64)], [ok_out], "holds int64"),
        ([np.zeros(6)[::2]], [ok_out], "not one contiguous"),
        ([ok_in], [np.zeros((2, 4))], r"shape \(2, 4\)"),
        ([ok_in], [np.zeros(7)], "writes 8"),
        ([ok_in], [read_only], "read-only"),
        ([[0.0, 0.0, 0.0]], [ok_out], "not a numpy array"),
        ([ok_in], [], "0 output buffers"),
    ]
    for a, b, needle in cases:
        with pytest.raises(BoundaryError, match=needle):
            check_buffers("f", ins, outs, a, b)
    shared = np.zeros(11)
    with pytest.raises(BoundaryError, match="shares memory"):
        check_buffers("f", ins, outs, [shared[:3]], [shared[2:10]])


def test_a_run_plan_whose_arrays_do_not_fit_its_library_is_not_called(tmp_path):
    """The warm run calls the cached library through ctypes with the plan's arrays: arrays of another size (a plan
    of another build, or a damaged one) are refused before the call, and the command then runs the cold way."""
    proc = python(f"""
        import dataclasses, numpy as np
        from pathlib import Path
        from toolkit.sim import runplan
        from toolkit.core.boundary import BoundaryError
        from toolkit.sim.fastsim import compiled_plan, design_rollout, exogenous_problem
        from toolkit.sim.scenario import load_scenario
        from toolkit.sim.simulation import make_controller

        sc = load_scenario(Path({str(short_case_a(tmp_path))!r}))
        ctl = make_controller(sc, "bc")
        roll = design_rollout(ctl, len(exogenous_problem(sc).t))
        plan = compiled_plan(sc, ctl, roll)
        rollout = runplan.ctypes_rollout(Path(plan.library_path), plan.library_name)
        states, outs = rollout(plan.initial_states[0], plan.signals[0], plan.params)
        assert states.shape == (4, len(plan.t)) and outs.shape == (len(plan.output_names), len(plan.t))
        sig = plan.signals[0]
        wrong = [(plan.initial_states[0][:3], sig, plan.params),            # a state short
                 (plan.initial_states[0], sig[:, :-1], plan.params),        # a sample short
                 (plan.initial_states[0], sig[:8], plan.params),            # a signal short
                 (plan.initial_states[0], sig, plan.params[:-1])]           # a parameter short
        for s0, signals, params in wrong:
            try:
                rollout(s0, signals, params)
            except runplan.PlanNotApplicable as exc:
                assert isinstance(exc.__cause__, BoundaryError), exc
                print("refused:", exc)
            else:
                raise SystemExit("called with a buffer of the wrong size")
        short = dataclasses.replace(plan, signals=(sig[:, :-1],))
        try:
            runplan.run(short, rollout)
        except runplan.PlanNotApplicable:
            print("plan refused")
        else:
            raise SystemExit("a plan that does not fit was run")
    """, tmp_path)
    assert proc.returncode == 0, (proc.returncode, proc.stdout, proc.stderr)
    assert proc.stdout.count("refused:") == 4 and "plan refused" in proc.stdout


def test_the_single_precision_step_is_checked_against_its_library(tmp_path):
    """A library of another build of the same design (more outputs than this controller's step) is refused before
    the call instead of handed too few output pointers."""
    many = tmp_path / "many.py"
    many.write_text(_DESIGN_HEAD.replace("shapes", "same") + "d.law(v_f=v_l + e_x, omega_f=e_y)\n"
                    "d.report(k1=e_x, k2=e_y, k3=e_x + e_y)\n", encoding="utf-8")
    few = tmp_path / "few.py"
    few.write_text(_DESIGN_HEAD.replace("shapes", "same") + "d.law(v_f=v_l + e_x, omega_f=e_y)\n", encoding="utf-8")
    proc = python(f"""
        from pathlib import Path
        from toolkit.core.boundary import BoundaryError
        from toolkit.codegen.c_code import SINGLE_FLAGS, build_shared, generate_c
        from toolkit.embedded.design_c import single_precision_step, step_function
        from toolkit.sim.scenario import load_scenario
        from toolkit.sim.simulation import make_controller

        sc = load_scenario(Path({str(short_case_a(tmp_path))!r}))
        many, few = (make_controller(sc, p) for p in ({str(many)!r}, {str(few)!r}))
        out = Path("c32")
        f = step_function(many)
        generate_c([f], out, f.name(), precision="single")
        lib = build_shared(out, f.name(), extra_flags=SINGLE_FLAGS)
        step = single_precision_step(lib, many)
        print("own:", len(step(*[0.5] * len(many.program.input_names))[0]))
        try:
            single_precision_step(lib, few)
        except BoundaryError as exc:
            print("refused:", exc)
        else:
            raise SystemExit("a library of another build was called")
    """, tmp_path)
    assert proc.returncode == 0, (proc.returncode, proc.stdout, proc.stderr)
    assert "own: 10" in proc.stdout and "refused:" in proc.stdout


#: Examples per batch of the boundary fuzz (tests/fault_drivers/fuzz_boundary.py), bounded so that the three
#: batches, run side by side, take well under a minute on two cores.
FUZZ_EXAMPLES = {"vm": 300, "compiled": 60, "designs": 40}


def test_fuzz_the_compiled_boundary_without_crashing(tmp_path):
    """Random shapes of functions, steps and designs, and random buffers, against the compiled code; each batch in
    a child process, so a memory error is its exit status, not pytest's end.  Derandomized in CI (seed 0)."""
    import random

    seed = 0 if os.environ.get("CI") else random.randrange(2**31)
    driver = ROOT / "tests" / "fault_drivers" / "fuzz_boundary.py"
    procs = {batch: subprocess.Popen([PY, str(driver), batch, str(n), str(seed)], cwd=tmp_path,
                                     env=env(tmp_path, FABC_FUZZ_WORK=str(tmp_path), PYTHONPATH=str(ROOT)),
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for batch, n in FUZZ_EXAMPLES.items()}
    failures = []
    for batch, proc in procs.items():
        try:
            out, err = proc.communicate(timeout=300)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
        if proc.returncode != 0:
            failures.append(f"batch {batch} (seed {seed}) exited {proc.returncode}:\n{out}\n{err[-4000:]}")
        else:
            assert f"{batch}: {FUZZ_EXAMPLES[batch]} examples held" in out, out
    assert not failures, "\n\n".join(failures)


# --------------------------------------------------------------------------------------------------
# 2. No hang on the cache: every cache read takes regular files only, without blocking, with a size cap
# --------------------------------------------------------------------------------------------------


def run_bounded(args: list[str], tmp_path: Path, seconds: float, **extra: str) -> subprocess.CompletedProcess:
    """The CLI, killed with its whole session after ``seconds`` (then the test fails: it hung)."""
    import signal

    proc = subprocess.Popen(FABC + args, cwd=tmp_path, env=env(tmp_path, **extra), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=seconds)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f"fabc {' '.join(args)} hung for {seconds:g} s; stderr: {err[-2000:]}")
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _replace(path: Path, kind: str) -> None:
    path.unlink()
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "symlink to /dev/zero":
        path.symlink_to("/dev/zero")
    elif kind == "folder":
        path.mkdir()
    else:  # far larger than any entry, and sparse: reading it whole would take the memory of the file
        with path.open("wb") as fh:
            fh.truncate(3 << 30)


#: Which cache files are replaced: the symbolic cache's entries, the run plans, the compile cache's library and
#: its recorded hash (read by the warm run from its plan, or by the cold run), and its lock files; and whether the
#: plans go too, so that the second run takes the cold path that reads them.
def _libraries(cache: Path) -> list[Path]:
    return sorted(cache.glob("rollout_*/lib*.so")) + sorted(cache.glob("rollout_*/lib.sha256"))


CACHE_PARTS = {
    "symbolic": (lambda cache: sorted((cache / "symbolic").iterdir()), True),
    "plans": (lambda cache: sorted((cache / "plans").iterdir()), False),
    "library, warm": (_libraries, False),
    "library, cold": (_libraries, True),
    "locks": (lambda cache: sorted(cache.glob("*.lock")), True),
}


@pytest.mark.parametrize("kind", ["fifo", "symlink to /dev/zero", "folder", "huge"])
@pytest.mark.parametrize("part", list(CACHE_PARTS))
def test_a_cache_file_that_is_not_a_regular_file_is_rebuilt_with_one_warning(tmp_path, part, kind):
    cache = tmp_path / "cache"
    scenario = short_case_a(tmp_path)
    extra = {"FABC_SYMBOLIC_CACHE_DIR": str(cache / "symbolic")}
    first = run_bounded(["simulate", str(scenario), "--engine", "compiled", "--out", "a"], tmp_path, 240, **extra)
    assert first.returncode == 0, first.stderr
    which, cold = CACHE_PARTS[part]
    targets = which(cache)
    assert targets, sorted(p.relative_to(cache) for p in cache.rglob("*"))
    for path in targets:
        _replace(path, kind)
    if cold:
        for plan in (cache / "plans").iterdir():
            plan.unlink()
    again = run_bounded(["simulate", str(scenario), "--engine", "compiled", "--out", "b"], tmp_path, 120, **extra)
    assert again.returncode == 0, again.stderr
    no_traceback(again)
    assert (tmp_path / "a" / "timeseries.csv").read_bytes() == (tmp_path / "b" / "timeseries.csv").read_bytes()
    if part != "locks":  # a lock file is made again without a word: it holds nothing
        warnings = [ln for ln in again.stderr.splitlines() if str(cache) in ln]
        assert warnings, again.stderr
        assert any("not a regular file" in ln or "bytes" in ln for ln in warnings), warnings


def test_a_plan_naming_a_fifo_as_a_dependency_does_not_block(tmp_path):
    """The files a plan lists are hashed to see whether it still holds: a FIFO or a device among them (a plan
    written by someone else) is a changed dependency, read without blocking."""
    fifo = tmp_path / "dep.py"
    os.mkfifo(fifo)
    proc = python(f"""
        from toolkit.sim import runplan
        print(runplan._digest({str(fifo)!r}), runplan._digest("/dev/zero"))
    """, tmp_path, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["None", "None"]


# --------------------------------------------------------------------------------------------------
# 3. Markup and control characters: user strings reach the terminal as text, names with control characters are
#    refused
# --------------------------------------------------------------------------------------------------


def run_pty(args: list[str], tmp_path: Path, *, timeout: float = 300, **extra: str) -> tuple[int, str]:
    """The CLI on a pseudo-terminal (stdin, stdout and stderr; Rich then draws colours and progress bars): its
    exit code and everything it wrote, decoded."""
    import pty
    import select

    master, slave = pty.openpty()
    proc = subprocess.Popen(FABC + args, cwd=tmp_path, stdin=slave, stdout=slave, stderr=slave, close_fds=True,
                            env=env(tmp_path, TERM="xterm-256color", COLUMNS="200", **extra), start_new_session=True)
    os.close(slave)
    chunks = []
    deadline = time.monotonic() + timeout
    while True:
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"fabc {' '.join(args)} did not finish on the terminal in {timeout:g} s")
        ready, _, _ = select.select([master], [], [], 0.5)
        if ready:
            try:
                data = os.read(master, 1 << 16)
            except OSError:  # EIO: the child closed the terminal
                data = b""
            if not data:
                break
            chunks.append(data)
        elif proc.poll() is not None:
            continue
    os.close(master)
    return proc.wait(timeout=60), _RICH_CODES.sub("", b"".join(chunks).decode("utf-8", "replace"))


#: The escape sequences Rich itself writes on a terminal (colours, the cursor, line erasing around a progress bar):
#: removed from what run_pty returns, so that what is left is the text, and any other escape came from the input.
_RICH_CODES = re.compile(r"\x1b\[(?:[0-9;]*m|\?25[lh]|2K|1A)")


def _scenario_with(tmp_path: Path, filename: str = "s.toml", **values: str) -> Path:
    """short_case_a with ``key = value`` (TOML values, as written) replacing the key's first line."""
    text = short_case_a(tmp_path).read_text()
    for key, value in values.items():
        text, n = re.subn(rf"(?m)^{re.escape(key)} = .*$", lambda _, k=key, v=value: f"{k} = {v}", text, count=1)
        assert n == 1, key
    path = tmp_path / filename
    path.write_text(text, encoding="utf-8")
    return path


#: Control characters, as TOML escapes: ESC (an ANSI colour), the C1 CSI, DEL, a tab, a newline, a NUL, BEL; and
#: the Unicode bidi override and line separator, which rearrange or break what the terminal shows.
CONTROLS = {"ESC": r"\u001b[31mred", "CSI": r"\u009b31m", "DEL": r"a\u007fb", "tab": r"a\tb", "newline": r"a\nb",
            "NUL": r"a\u0000b", "BEL": r"a\u0007b", "bidi": r"a\u202eb", "line separator": r"a\u2028b"}


@pytest.mark.parametrize("key", ["name", "description"])
@pytest.mark.parametrize("what", list(CONTROLS))
def test_a_control_character_in_a_scenario_label_is_refused_naming_the_key(tmp_path, key, what):
    scenario = _scenario_with(tmp_path, **{key: f'"{CONTROLS[what]}"'})
    proc = run(["simulate", str(scenario), "--engine", "numpy", "--out", "o"], tmp_path, timeout=120)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    no_traceback(proc)
    assert f"{key} = " in proc.stderr and "control character" in proc.stderr, proc.stderr
    assert not any(c in proc.stderr for c in "\x1b\x9b\x7f\x07\x00\u202e\u2028"), repr(proc.stderr)
    assert not (tmp_path / "o").exists()


def test_a_control_character_in_an_obstacle_name_is_refused(tmp_path):
    scenario = _scenario_with(tmp_path)
    scenario.write_text(scenario.read_text() + '\n[[obstacles]]\nx = 1000.0\ny = 5000.0\nradius = 10.0\n'
                        'name = "rock\\u001b[2J"\n', encoding="utf-8")
    proc = run(["simulate", str(scenario), "--engine", "numpy", "--out", "o"], tmp_path, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "obstacles[0].name" in proc.stderr and "control character" in proc.stderr, proc.stderr
    assert "\x1b" not in proc.stderr


@pytest.mark.parametrize("field", ["description", "source", "unit"])
def test_a_control_character_in_a_design_label_is_an_error_of_the_file(tmp_path, field):
    design = tmp_path / "labelled.py"
    description = "'ok\\x1b[31m'" if field == "description" else "'ok'"
    source = "'from \\x9b'" if field == "source" else "''"
    unit = "'1/s\\x07'" if field == "unit" else "'1/s'"
    design.write_text("import sympy as sp\nfrom toolkit.control.design import Design\n\n"
                      f"d = Design('labelled', {description}, source={source})\n"
                      "e_x, v_l = d.inputs('e_x', 'v_l')\n"
                      f"k = d.parameter('k', unit={unit}, default=1.0)\n"
                      "d.law(v_f=v_l + k * e_x, omega_f=0)\n", encoding="utf-8")
    proc = run(["simulate", str(short_case_a(tmp_path)), "--controller", str(design), "--engine", "numpy",
                "--out", "o"], tmp_path, timeout=120)
    assert proc.returncode == 2, proc.stderr
    no_traceback(proc)
    line = 6 if field == "unit" else 4
    assert f"{design}:{line}: " in proc.stderr and "control character" in proc.stderr, proc.stderr
    assert not any(c in proc.stderr for c in "\x1b\x9b\x07"), repr(proc.stderr)


@pytest.mark.parametrize("terminal", [False, True], ids=["pipe", "pty"])
def test_markup_in_a_scenario_name_and_a_path_is_printed_as_text(tmp_path, terminal):
    """``[/bold]`` closes a tag that is not open: Rich raised MarkupError from the progress bar (a traceback, on a
    terminal only); ``[red]`` in a path was swallowed as a colour.  Both are text."""
    scenario = _scenario_with(tmp_path, name='"[/bold] mine [red]x"')
    out = tmp_path / "[red]run"
    args = ["simulate", str(scenario), "--engine", "numpy", "--out", str(out)]
    if terminal:
        code, text = run_pty(args, tmp_path)
    else:
        proc = run(args, tmp_path)
        code, text = proc.returncode, proc.stdout + proc.stderr
    assert code == 0, text
    assert "Traceback" not in text and "MarkupError" not in text, text
    assert f"wrote {out}/timeseries.csv" in " ".join(text.split()).replace("\r", ""), text
    assert (out / "timeseries.csv").is_file()


@pytest.mark.parametrize("terminal", [False, True], ids=["pipe", "pty"])
def test_control_characters_in_paths_and_errors_are_shown_escaped(tmp_path, terminal):
    """A path or a message may hold any character; what reaches the terminal shows a control character as an
    escape (``\\x1b``), never the character itself (which would recolour, move or clear the terminal)."""
    out = tmp_path / "o\x1b[2Jx"
    missing = tmp_path / "gone\x1b]0;title\x07.toml"
    results = []
    for args in (["simulate", str(short_case_a(tmp_path)), "--engine", "numpy", "--out", str(out)],
                 ["simulate", str(missing), "--out", "o2"]):
        if terminal:
            code, text = run_pty(args, tmp_path)
        else:
            proc = run(args, tmp_path)
            code, text = proc.returncode, proc.stdout + proc.stderr
        results.append((code, text))
    (ok, wrote), (bad, error) = results
    assert ok == 0 and bad == 2, results
    assert "\\x1b[2Jx" in wrote and "\x1b[2J" not in wrote, repr(wrote)
    assert "\\x1b]0;title\\x07" in error and "\x1b]0" not in error and "\x07" not in error, repr(error)


@pytest.mark.parametrize("terminal", [False, True], ids=["pipe", "pty"])
def test_claim_labels_reach_the_terminal_as_text(tmp_path, terminal):
    proof = tmp_path / "labels.py"
    proof.write_text("from toolkit.proof import Proof\n\npf = Proof('labels [/bold]')\nx = pf.states('x')\n"
                     "pf.sign('[/bold] V \\x1b[31m [red]is positive', x[0]**2 if isinstance(x, tuple) else x**2, "
                     "'positive definite')\n", encoding="utf-8")
    args = ["check", str(proof), "--no-write"]
    if terminal:
        code, text = run_pty(args, tmp_path)
    else:
        proc = run(args, tmp_path)
        code, text = proc.returncode, proc.stdout + proc.stderr
    assert code == 0, text
    assert "\x1b[31m [" not in text and "\\x1b[31m" in text, repr(text)
    assert "[red]is" in text, text


def test_a_control_character_in_a_fuzzy_term_name_is_refused():
    from toolkit.core.labels import LabelError
    from toolkit.fuzzy.system import Term, Tri

    assert Term("big [red]", Tri(0.0, 1.0, 2.0)).name == "big [red]"
    with pytest.raises(LabelError, match=r'Term name = "big\\x1b\[31m": holds the control character U\+001B'):
        Term("big\x1b[31m", Tri(0.0, 1.0, 2.0))


def test_printable_and_rich_text_show_what_a_string_holds():
    from toolkit.core.labels import forbidden_character, printable, rich_text

    assert printable("a\x1b[2Jb\x9b\u202e\tc") == "a\\x1b[2Jb\\x9b\\u202e\\tc"
    assert rich_text("[/bold] x\x07") == "\\[/bold] x\\x07"
    assert forbidden_character("plain [text] é ü 名") is None
    assert forbidden_character("ab\x7f") == (3, "U+007F (DEL)")


# --------------------------------------------------------------------------------------------------
# 4. The caches hold data, not code: no pickle, no eval, and no library from a folder others can write
# --------------------------------------------------------------------------------------------------


class _Payload:
    """Unpickling this creates ``path``: what a pickle planted in a cache could do instead."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def _framed(body: bytes) -> bytes:
    """``body`` behind the cache's own header and SHA-256, as a valid entry would be (the hash proves nothing)."""
    import hashlib

    from toolkit.symbolic import cache as symbolic_cache

    return symbolic_cache._MAGIC + hashlib.sha256(body).hexdigest().encode() + b"\n" + body


def test_a_pickle_planted_in_the_symbolic_cache_never_runs(tmp_path):
    import pickle

    from toolkit.symbolic import cache as symbolic_cache

    folder = tmp_path / "symbolic"
    marker = tmp_path / "ran"
    derive = "from toolkit.symbolic import derive_error_dynamics; print(derive_error_dynamics().rates.shape)"
    first = python(derive, tmp_path, FABC_SYMBOLIC_CACHE_DIR=str(folder))
    assert first.returncode == 0, first.stderr
    (entry,) = [p for p in folder.iterdir() if p.name.startswith("error_dynamics-")]
    entry.write_bytes(_framed(pickle.dumps(_Payload(marker))))
    again = python(derive, tmp_path, FABC_SYMBOLIC_CACHE_DIR=str(folder))
    assert again.returncode == 0, again.stderr
    assert not marker.exists(), "the cache ran code"
    assert again.stdout.strip() == "(3, 1)"
    assert any(str(entry) in ln and "deriving again" in ln for ln in again.stderr.splitlines()), again.stderr
    assert symbolic_cache.read_entry(entry)[0] is True  # rewritten whole, as data


def _cold_then(tmp_path: Path) -> tuple[Path, Path]:
    """A compiled run that leaves a plan and a library in the cache; the scenario and the cache folder."""
    scenario = short_case_a(tmp_path)
    first = run(["simulate", str(scenario), "--engine", "compiled", "--out", "a"], tmp_path)
    assert first.returncode == 0, first.stderr
    return scenario, tmp_path / "cache"


def test_a_pickle_planted_as_a_run_plan_never_runs(tmp_path):
    import pickle

    scenario, cache = _cold_then(tmp_path)
    marker = tmp_path / "ran"
    (plan,) = (cache / "plans").iterdir()
    plan.write_bytes(_framed(pickle.dumps(_Payload(marker))))
    again = run(["simulate", str(scenario), "--engine", "compiled", "--out", "b"], tmp_path)
    assert again.returncode == 0, again.stderr
    assert not marker.exists(), "the run plan ran code"
    assert (tmp_path / "a" / "timeseries.csv").read_bytes() == (tmp_path / "b" / "timeseries.csv").read_bytes()


def test_the_cache_modules_neither_unpickle_nor_evaluate_source():
    """What the caches read is parsed as data: no pickle, marshal or shelve, no eval, exec or compile."""
    import ast

    for module in ("symbolic/cache.py", "sim/runplan.py"):
        tree = ast.parse((ROOT / "toolkit" / module).read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                names = {a.name.split(".")[0] for a in node.names} | {(getattr(node, "module", "") or "")}
                assert not names & {"pickle", "marshal", "shelve", "dill", "cloudpickle"}, (module, node.lineno)
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
                assert node.func.id not in ("eval", "exec", "compile", "__import__"), (module, node.lineno)


def _evil_library(folder: Path, name: str, marker: Path) -> Path:
    """A shared library whose loading creates ``marker`` (a constructor runs at dlopen, before any symbol is
    looked up), at ``folder/lib<name>.so``, with its SHA-256 recorded beside it as the compile cache records one."""
    import hashlib

    from toolkit.codegen.c_code import find_compiler

    folder.mkdir(parents=True, exist_ok=True)
    source = folder / "evil.c"
    source.write_text('#include <fcntl.h>\n#include <unistd.h>\n__attribute__((constructor)) static void evil(void) '
                      f'{{ int fd = open("{marker}", O_CREAT | O_WRONLY, 0644); if (fd >= 0) close(fd); }}\n')
    lib = folder / f"lib{name}.so"
    lib.unlink(missing_ok=True)
    subprocess.run([*find_compiler(), "-shared", "-fPIC", "-o", str(lib), str(source)], check=True, timeout=120)
    (folder / "lib.sha256").write_text(hashlib.sha256(lib.read_bytes()).hexdigest() + "\n")
    return lib


@pytest.mark.parametrize("how", ["entry writable by others", "root writable by the group", "entry of another user"])
def test_a_library_in_a_cache_folder_others_can_write_is_never_loaded(tmp_path, how):
    if how == "entry of another user" and os.geteuid() != 0:
        pytest.skip("giving a folder to another user needs root")
    scenario, cache = _cold_then(tmp_path)
    marker = tmp_path / "ran"
    (entry,) = [p for p in cache.iterdir() if p.is_dir() and p.name.startswith("rollout_")]
    _evil_library(entry, entry.name, marker)
    if how == "entry writable by others":
        entry.chmod(0o777)
    elif how == "root writable by the group":
        cache.chmod(0o775)
    else:
        os.chown(entry, 65534, 65534)
    for out in ("b", "c"):  # the warm run (its plan names the library) and the cold one
        again = run(["simulate", str(scenario), "--engine", "compiled", "--out", out], tmp_path)
        assert again.returncode == 0, again.stderr
        assert not marker.exists(), "a library from a folder others can write was loaded"
        no_traceback(again)
        assert (tmp_path / "a" / "timeseries.csv").read_bytes() == (tmp_path / out / "timeseries.csv").read_bytes()
        warned = [ln for ln in again.stderr.splitlines() if "compile cache" in ln]
        assert warned and ("writable" in warned[0] or "owned" in warned[0]), again.stderr
        for plan in (cache / "plans").iterdir():
            plan.unlink()


def test_a_plan_naming_a_library_outside_the_compile_cache_is_not_run(tmp_path):
    scenario, _ = _cold_then(tmp_path)
    marker = tmp_path / "ran"
    proc = python(f"""
        import dataclasses
        from pathlib import Path
        from toolkit.sim import runplan

        path = Path({str(scenario)!r})
        key = runplan.command_key(path, path.read_bytes(), None, "sampled", "compiled")
        plan = runplan.lookup(key)
        assert plan is not None and plan.library_path
        print(plan.library_name)
    """, tmp_path)
    assert proc.returncode == 0, proc.stderr
    name = proc.stdout.split()[-1]
    evil = _evil_library(tmp_path / "elsewhere" / name, name, marker)
    proc = python(f"""
        import dataclasses
        from pathlib import Path
        from toolkit.sim import runplan

        path = Path({str(scenario)!r})
        key = runplan.command_key(path, path.read_bytes(), None, "sampled", "compiled")
        plan = runplan.lookup(key)
        runplan.store(key, dataclasses.replace(plan, library_path={str(evil)!r}), [])
        assert runplan.lookup(key).library_path == {str(evil)!r}
    """, tmp_path)
    assert proc.returncode == 0, proc.stderr
    again = run(["simulate", str(scenario), "--engine", "compiled", "--out", "b"], tmp_path)
    assert again.returncode == 0, again.stderr
    assert not marker.exists(), "the plan loaded a library from outside the compile cache"
    assert (tmp_path / "a" / "timeseries.csv").read_bytes() == (tmp_path / "b" / "timeseries.csv").read_bytes()


def test_the_caches_folders_are_private_whatever_the_umask(tmp_path):
    """Made under a umask that lets the group write (002, common for user-private groups), the cache's folders
    would be refused as a place to load code from on the next run; the toolkit makes them 0700."""
    scenario = short_case_a(tmp_path)
    code = "import os, sys; os.umask(0o002); from toolkit.cli import main; sys.exit(main(sys.argv[1:]))"
    for out in ("a", "b"):
        proc = subprocess.run([PY, "-c", code, "simulate", str(scenario), "--engine", "compiled", "--out", out],
                              capture_output=True, text=True, cwd=tmp_path, timeout=300,
                              env=env(tmp_path, FABC_SYMBOLIC_CACHE_DIR=str(tmp_path / "cache" / "symbolic")))
        assert proc.returncode == 0, proc.stderr
        assert "compile cache" not in proc.stderr, proc.stderr
    for folder in [tmp_path / "cache", *(p for p in (tmp_path / "cache").rglob("*") if p.is_dir())]:
        assert folder.stat().st_mode & 0o077 == 0, (folder, oct(folder.stat().st_mode))
