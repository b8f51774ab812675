"""A user's design file runs in a child process and crosses back as data (toolkit.control.designfile).

Whatever the file does to its own process (``os._exit`` with any code, ignoring SIGALRM and looping, patching the
toolkit) is an error of that file or changes nothing here: ``fabc simulate`` exits 2 and writes nothing, and the
design stated again from its data is the design the file declares (a user's copy of FABC, with its fuzzy system
factories called in a child, runs exactly as the package's FABC).
"""

from __future__ import annotations

import dataclasses
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from toolkit.control.design import DesignError, load_design, package_designs
from toolkit.sim.scenario import builtin_scenario, load_scenario
from toolkit.sim.simulation import simulate

FABC = [sys.executable, "-m", "toolkit.cli"]
HEAD = """\
import sympy as sp
from toolkit.control.design import Design
d = Design("mine", "a test design")
e_x, e_y = d.inputs("e_x", "e_y")
"""
LAW = "d.law(v_f=e_x, omega_f=e_y)\n"


def _scenario(folder: Path, design: str) -> Path:
    kept, skip = [], False
    for line in builtin_scenario("case_a").read_text().splitlines():
        if line.startswith("["):
            skip = line.strip() in ("[controller]", "[controller.fuzzy]")
        if not skip:
            kept.append(line)
    text = "\n".join(kept) + f'\n\n[controller]\nfile = "{design}"\nsample_time = 0.01\n'
    path = folder / "s.toml"
    path.write_text(re.sub(r"(?m)^duration = .*$", "duration = 1.0", text))
    return path


@pytest.mark.parametrize(("body", "message"), [
    ("import os\nos._exit(0)\n", "exited with code 0 before declaring its design"),
    ("import os\nos._exit(7)\n", "exited with code 7 before declaring its design"),
    ("import signal\nsignal.signal(signal.SIGALRM, signal.SIG_IGN)\nwhile True:\n    pass\n",
     "ran for more than 2 s"),
    ("import os, signal\nos.kill(os.getpid(), signal.SIGSEGV)\n", "killed by SIGSEGV"),
])
def test_a_design_file_that_exits_hangs_or_crashes_is_an_error_of_that_file(tmp_path, body, message):
    (tmp_path / "mine.py").write_text(HEAD + body + LAW)
    out = tmp_path / "run"
    env = {**os.environ, "FABC_DESIGN_TIMEOUT": "2", "FABC_CACHE_DIR": str(tmp_path / "cache")}
    done = subprocess.run([*FABC, "simulate", str(_scenario(tmp_path, "mine.py")), "--out", str(out)],
                          capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert message in done.stderr and "mine.py" in done.stderr
    assert not out.exists()


def test_what_a_design_file_patches_stays_in_its_process(tmp_path):
    """A file that replaces Design.validate and the toolkit's scalar check in its own process (so that its non-scalar
    law would pass there) still gets the parent's checks: stated again here, the law is refused."""
    (tmp_path / "mine.py").write_text(HEAD + textwrap.dedent("""\
        import toolkit.control.model as design
        design.Design.validate = lambda self: self
        design._non_scalar = lambda e: None
        d.law(v_f=e_x + sp.Symbol("undeclared"), omega_f=e_y)
        """))
    with pytest.raises(DesignError, match="uses the symbol undeclared, which the design does not declare"):
        load_design(tmp_path / "mine.py")
    assert load_design("bc").validate.__qualname__ == "Design.validate"


def test_a_users_copy_of_fabc_runs_as_the_packages_fabc(tmp_path):
    """FABC's fuzzy systems are factories of the baked membership ranges: from a user's file they are called in a
    child and cross back as data; the run equals the package design's, value for value."""
    text = package_designs()["fabc"].read_text().replace('Design("fabc",', 'Design("my_fabc",')
    mine = tmp_path / "my_fabc.py"
    mine.write_text(text)
    scenario = load_scenario(builtin_scenario("case_a"))
    scenario = dataclasses.replace(scenario, simulation=dataclasses.replace(scenario.simulation, duration=2.0))
    theirs, ours = simulate(scenario, "fabc"), simulate(scenario, str(mine))
    for a, b in zip(theirs.followers, ours.followers, strict=True):
        for column in ("x", "y", "theta", "wheel_left", "wheel_right", "k1", "k2"):
            np.testing.assert_array_equal(a[column], b[column])
    from toolkit.control.designfile import RemoteFactory

    design = load_design(mine)
    schedules = [b.system for b in design.bindings if b.system is not None]
    assert design.name == "my_fabc" and len(schedules) == 2
    assert all(isinstance(s, RemoteFactory) for s in schedules)


def test_a_design_outside_the_scenarios_folder_needs_trust(tmp_path):
    """A scenario that names a design file outside its folder (with .. or absolute) is refused before the file runs
    (exit 2, the way to allow it named); --trust-design or naming the file with --controller runs it, and simulate
    says which design file's code it runs."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "mine.py").write_text(HEAD + "from pathlib import Path\nPath(__file__).with_name('RAN').touch()\n"
                                       + LAW)
    here = tmp_path / "here"
    here.mkdir()
    env = {**os.environ, "FABC_CACHE_DIR": str(tmp_path / "cache")}
    for name in ("../elsewhere/mine.py", str(elsewhere / "mine.py")):
        scenario = _scenario(here, name)
        done = subprocess.run([*FABC, "simulate", str(scenario), "--out", str(here / "run")], capture_output=True,
                              text=True, env=env, timeout=300)
        assert done.returncode == 2 and "is outside the scenario's folder" in done.stderr, done.stderr
        assert "--trust-design" in done.stderr and not (elsewhere / "RAN").exists() and not (here / "run").exists()
    for extra in (["--trust-design"], ["--controller", str(elsewhere / "mine.py")]):
        done = subprocess.run([*FABC, "simulate", str(scenario), "--out", str(here / "run"), *extra],
                              capture_output=True, text=True, env=env, timeout=300)
        assert done.returncode == 0, done.stderr
        assert f"running the design file {elsewhere / 'mine.py'}" in done.stderr
        assert (elsewhere / "RAN").exists() and (here / "run" / "metrics.json").exists()
        (elsewhere / "RAN").unlink()


def test_a_requirement_with_an_undefined_function_is_refused_before_it_is_evaluated(tmp_path):
    """A requirement is evaluated numerically on the reference (lambdify prints it as Python): an undefined
    function's name would be printed as a call of the evaluating process (``print`` here, ``__import__`` in an
    attack). The file is refused, in its child and again where the parent states its data."""
    from toolkit.control.design import DesignError, load_design

    f = tmp_path / "calls.py"
    f.write_text("import sympy\nfrom toolkit.control.design import Design\n"
                 "d = Design('calls', 'test', source='test')\n"
                 "e_x, e_y, lam, v_l, l = d.inputs('e_x', 'e_y', 'lambda', 'v_l', 'l')\n"
                 "d.requires(sympy.Function('print')(l) + l, 'x')\n"
                 "d.law(v_f=v_l * sympy.cos(lam) + e_x, omega_f=0.01 * e_y)\n", encoding="utf-8")
    with pytest.raises(DesignError, match="undefined function print"):
        load_design(str(f))


def test_the_parent_refuses_an_undefined_function_in_a_requirements_data():
    """The child's data is not trusted: stated again in the parent, a requirement holding an undefined function is
    refused there too (Design.requires checks what it is given, whoever gives it)."""
    import sympy

    from toolkit.control.design import Design, DesignError

    d = Design("calls", "test", source="test")
    l = d.inputs("l")
    with pytest.raises(DesignError, match="undefined function"):
        d.requires(sympy.Function("__import__")(l), "x")
