"""Declared dependencies: the start-up version check (toolkit/core/versions.py), the floors script (.ci/floors.py), and
the solvers that the proof checker uses only through fallbacks (a broken one would pass every other test)."""

from __future__ import annotations

import importlib.metadata
import re
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest
import sympy as sp
from packaging.requirements import Requirement

from toolkit.core.versions import DIST_NAME, DependencyVersionError, check_versions

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
FLOORS = ROOT / ".ci" / "floors.py"


def _declared() -> list[str]:
    """The requirements as the installed metadata states them: dependencies, then each extra with its marker."""
    project = PYPROJECT["project"]
    reqs = list(project["dependencies"])
    for extra, items in project["optional-dependencies"].items():
        reqs += [f'{r}; extra == "{extra}"' for r in items]
    return reqs


def _spec(name: str) -> str:
    req = next(Requirement(r) for r in PYPROJECT["project"]["dependencies"] if Requirement(r).name == name)
    return f"{req.name}{req.specifier}"


@pytest.fixture
def declared(monkeypatch):
    """``requires`` answers from pyproject.toml, so the tests hold whether or not the package is installed."""
    monkeypatch.setattr(importlib.metadata, "requires", lambda dist: _declared() if dist == DIST_NAME else None)


def _versions(monkeypatch, **fake):
    """Patch ``importlib.metadata.version``: ``fake`` maps names to versions (None: not installed)."""
    real = importlib.metadata.version

    def version(name):
        if name in fake:
            if fake[name] is None:
                raise importlib.metadata.PackageNotFoundError(name)
            return fake[name]
        return real(name)

    monkeypatch.setattr(importlib.metadata, "version", version)


def test_the_distribution_name_is_the_one_in_pyproject():
    assert PYPROJECT["project"]["name"] == DIST_NAME


def test_the_check_passes_in_this_environment():
    check_versions()


def test_the_check_passes_for_the_declared_requirements_here(declared):
    check_versions()


def test_a_too_old_version_names_the_package_and_the_needed_spec(declared, monkeypatch):
    _versions(monkeypatch, numpy="1.26.4")
    with pytest.raises(DependencyVersionError) as err:
        check_versions()
    need = _spec("numpy")
    assert str(err.value) == f"numpy 1.26.4 is installed, {DIST_NAME} needs {need}; run: pip install '{need}'"
    assert isinstance(err.value, RuntimeError) and err.value.requirements == (need,)


def test_every_violated_requirement_is_in_one_message(declared, monkeypatch):
    _versions(monkeypatch, numpy="1.26.4", scipy="1.11.0", rich=None)
    with pytest.raises(DependencyVersionError) as err:
        check_versions()
    msg = str(err.value)
    assert msg.startswith("3 dependencies do not meet their requirements:\n")
    assert f"numpy 1.26.4 is installed, {DIST_NAME} needs {_spec('numpy')}" in msg
    assert f"scipy 1.11.0 is installed, {DIST_NAME} needs {_spec('scipy')}" in msg
    assert f"rich is not installed, {DIST_NAME} needs {_spec('rich')}" in msg
    assert msg.splitlines()[-1] == f"run: pip install '{_spec('numpy')}' '{_spec('scipy')}' '{_spec('rich')}'"
    assert len(err.value.problems) == 3


def test_a_missing_package_is_reported_as_missing(declared, monkeypatch):
    _versions(monkeypatch, **{"z3-solver": None})
    with pytest.raises(DependencyVersionError, match=re.escape(f"z3-solver is not installed, {DIST_NAME} needs "
                                                               f"{_spec('z3-solver')}; run: pip install")):
        check_versions()


def test_silent_without_the_distributions_metadata(monkeypatch):
    def requires(dist):
        raise importlib.metadata.PackageNotFoundError(dist)

    monkeypatch.setattr(importlib.metadata, "requires", requires)
    _versions(monkeypatch, numpy="1.0")
    check_versions()
    monkeypatch.undo()
    check_versions("no-such-distribution-for-fabc-tests")


def test_extras_and_markers_that_do_not_apply_are_skipped(monkeypatch):
    reqs = ["numpy>=2.0", 'distributed>=2024.1; extra == "dask"', 'rich>=13; python_version < "3"',
            'packaging>=23; python_version >= "3"']
    monkeypatch.setattr(importlib.metadata, "requires", lambda dist: reqs)
    _versions(monkeypatch, numpy="2.0.0", distributed="2023.1.0", rich="1.0", packaging="24.0")
    check_versions()
    with pytest.raises(DependencyVersionError, match=r"^distributed 2023\.1\.0 is installed, fabc-toolkit needs "
                                                     r"distributed>=2024\.1; run: pip install 'distributed>=2024\.1'$"):
        check_versions(extras=["dask"])
    _versions(monkeypatch, packaging="22.0")
    with pytest.raises(DependencyVersionError, match=r"packaging 22\.0 is installed"):
        check_versions()


def test_prereleases_and_exact_floors_meet_the_requirement(monkeypatch):
    monkeypatch.setattr(importlib.metadata, "requires", lambda dist: ["numpy>=2.0", "control>=0.10.2"])
    _versions(monkeypatch, numpy="2.1.0rc1", control="0.10.2")
    check_versions()
    _versions(monkeypatch, numpy="2.0.0rc1")  # a pre-release of 2.0 comes before 2.0
    with pytest.raises(DependencyVersionError, match=r"numpy 2\.0\.0rc1 is installed"):
        check_versions()


def test_the_check_imports_none_of_the_packages_it_checks():
    names = [Requirement(r).name for r in PYPROJECT["project"]["dependencies"]]
    modules = {"python-flint": "flint", "z3-solver": "z3", "scikit-fuzzy": "skfuzzy"}
    code = textwrap.dedent(f"""\
        import sys
        from toolkit.core.versions import check_versions
        check_versions()
        wanted = {[modules.get(n, n) for n in names if n != "packaging"]!r}
        print(sorted(m for m in wanted if m in sys.modules))
    """)
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


# --------------------------------------------------------------------------------------------------
# .ci/floors.py: every floor is a '>=' floor, and the constraints pin each one
# --------------------------------------------------------------------------------------------------


def test_floors_pins_every_declared_floor():
    out = subprocess.run([sys.executable, str(FLOORS)], capture_output=True, text=True, check=True).stdout
    lines = [ln for ln in out.splitlines() if ln and not ln.startswith("#")]
    pins = {}
    for ln in lines:
        m = re.fullmatch(r"([A-Za-z0-9._-]+)==([0-9][0-9A-Za-z.]*)", ln)
        assert m, ln
        pins[m.group(1)] = m.group(2)
    expected = {}
    project = PYPROJECT["project"]
    for text in project["dependencies"] + [r for rs in project["optional-dependencies"].values() for r in rs]:
        req = Requirement(text)
        specs = list(req.specifier)
        assert [s.operator for s in specs] == [">="], f"{text!r}: every floor is one '>=' bound"
        expected[req.name] = specs[0].version
    assert pins == expected
    assert len(lines) == len(pins)  # a package listed twice (dask and test) is pinned once


def test_floors_refuses_a_requirement_without_a_floor(tmp_path):
    bad = tmp_path / "pyproject.toml"
    bad.write_text('[project]\nname = "x"\ndependencies = ["numpy>=2.0", "scipy"]\n'
                   '[project.optional-dependencies]\ntest = ["pytest>=8", "numpy>=2.1"]\n')
    run = subprocess.run([sys.executable, str(FLOORS), str(bad)], capture_output=True, text=True)
    assert run.returncode == 1 and run.stdout == ""
    assert "'scipy': needs exactly one '>=' floor, has 0" in run.stderr
    assert "numpy has the floor 2.0 elsewhere" in run.stderr


# --------------------------------------------------------------------------------------------------
# The solvers behind the proof checker's decision procedures.  The checker treats a solver that fails as "no
# certificate found" (the claim stays inconclusive), so without these a z3, cvxpy or Clarabel release that does not
# work with the toolkit would pass the rest of the suite; the floors smoke run (.ci/floors-smoke.txt) needs them.
# --------------------------------------------------------------------------------------------------


def test_z3_finds_the_counterexample():
    from toolkit.proof import kernel, realsearch

    x = sp.Symbol("x", real=True)
    goal = kernel.Goal(kind="sign", variables=(kernel.Variable(x, "state"),), expr=(x - 1) ** 2 - sp.Rational(1, 100),
                       sign="positive semidefinite", states=(x,))
    found = list(realsearch.counterexamples(goal))
    assert found, "z3 found no point where (x - 1)^2 < 1/100"
    point = dict(found[0].point)
    assert (point[x] - 1) ** 2 < sp.Rational(1, 100)


def test_cvxpy_and_clarabel_find_a_sum_of_squares():
    from toolkit.proof import sos

    x, y = sp.symbols("x y", real=True)
    f = 2 * x**4 + 2 * x**3 * y - x**2 * y**2 + 5 * y**4 + x**2 + y**2
    found = sos.certificate(f, (x, y), (), definite=False)
    assert found is not None, "no SOS certificate: cvxpy with Clarabel failed"
    assert sp.expand(sum(found.terms) - f) == 0
