"""Run plans (toolkit.sim.runplan): a repeated ``fabc simulate`` runs from its stored plan without SymPy or CasADi,
writes the same bytes as the first run, and runs the cold way whenever anything the plan rests on has changed."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from toolkit.sim import runplan

#: Runs ``fabc simulate`` in a child and reports which heavy modules it imported (a cold run needs SymPy).
PROBE = """
import json, sys
from toolkit.cli import main
rc = main(sys.argv[1:])
print(json.dumps({"rc": rc, "sympy": "sympy" in sys.modules, "casadi": "casadi" in sys.modules}))
"""


def _simulate(tmp_path: Path, out: str, *args: str, cache: Path, cwd: Path | None = None) -> dict:
    env = {**os.environ, "FABC_CACHE_DIR": str(cache), "MPLBACKEND": "Agg"}
    env.pop("FABC_SYMBOLIC_CACHE_DIR", None)
    proc = subprocess.run([sys.executable, "-c", PROBE, "simulate", *args, "--out", str(tmp_path / out)],
                          capture_output=True, text=True, env=env, cwd=cwd or tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    """One compile and symbolic cache for the module (the commands differ by their folders, so do their plans)."""
    return tmp_path_factory.mktemp("plans-cache")


def _short_scenario(tmp_path: Path, duration: float = 3.0, name: str = "short.toml") -> Path:
    from toolkit.scenarios import scenario_argument

    text = scenario_argument("case_a").read_text()
    assert "duration = " in text
    lines = [f"duration = {duration}" if ln.strip().startswith("duration =") else ln for ln in text.splitlines()]
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if not p.name.startswith(".")}


def test_a_repeated_run_needs_neither_sympy_nor_casadi_and_writes_the_same_bytes(tmp_path, cache):
    scenario = _short_scenario(tmp_path, 1.0)
    first = _simulate(tmp_path, "a", str(scenario), "--controller", "fabc", cache=cache)
    second = _simulate(tmp_path, "b", str(scenario), "--controller", "fabc", cache=cache)
    assert first == {"rc": 0, "sympy": True, "casadi": True}
    assert second == {"rc": 0, "sympy": False, "casadi": False}
    assert _files(tmp_path / "a") == _files(tmp_path / "b")


def test_another_controller_or_an_edited_scenario_is_another_command(tmp_path, cache):
    scenario = _short_scenario(tmp_path)
    assert _simulate(tmp_path, "a", str(scenario), "--controller", "fabc", cache=cache)["sympy"] is True
    # another controller is another command: a cold run, and a plan of its own
    assert _simulate(tmp_path, "c", str(scenario), "--controller", "bc", cache=cache)["sympy"] is True
    assert _simulate(tmp_path, "e", str(scenario), "--controller", "bc", cache=cache)["sympy"] is False
    # the scenario edited: cold again, and its outputs are its own
    scenario.write_text(scenario.read_text().replace("duration = 3.0", "duration = 2.0"))
    edited = _simulate(tmp_path, "d", str(scenario), "--controller", "fabc", cache=cache)
    assert edited["sympy"] is True
    assert len((tmp_path / "d" / "timeseries.csv").read_text().splitlines()) < \
        len((tmp_path / "a" / "timeseries.csv").read_text().splitlines())


def test_an_edited_design_file_or_a_damaged_library_runs_cold_with_the_right_result(tmp_path, cache):
    from toolkit.control.design import resolve_design

    scenario = _short_scenario(tmp_path)
    design = tmp_path / "my_bc.py"
    text = resolve_design("bc").read_text()
    assert 'Design("bc", ' in text
    design.write_text(text.replace('Design("bc", ', 'Design("my_bc", '))
    args = (str(scenario), "--controller", str(design))
    assert _simulate(tmp_path, "a", *args, cache=cache)["sympy"] is True
    assert _simulate(tmp_path, "b", *args, cache=cache)["sympy"] is False
    design.write_text(design.read_text() + "\n# an edit\n")
    assert _simulate(tmp_path, "c", *args, cache=cache)["sympy"] is True  # the design file is a dependency
    assert _simulate(tmp_path, "d", *args, cache=cache)["sympy"] is False
    (lib,) = cache.glob("rollout_my_bc_*/lib*.so")  # this design's (the module's other tests run bc and fabc)
    data = bytearray(lib.read_bytes())
    data[-1] ^= 0xFF  # no longer the library the compile cache recorded (its trailing bytes: it still loads)
    lib.write_bytes(bytes(data))
    assert _simulate(tmp_path, "e", *args, cache=cache)["sympy"] is True
    csv = {k: (tmp_path / k / "timeseries.csv").read_bytes() for k in "abcde"}
    assert len(set(csv.values())) == 1  # the design's edit was a comment: the same run, every way


def test_a_relative_design_file_in_another_folder_is_another_command(tmp_path, cache):
    from toolkit.control.design import resolve_design

    scenario = _short_scenario(tmp_path)
    text = resolve_design("bc").read_text().replace('Design("bc", ', 'Design("my_bc", ')
    for folder, extra in (("one", ""), ("two", "\n# another file of the same name\n")):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "my_bc.py").write_text(text + extra)
    args = (str(scenario), "--controller", "my_bc.py")
    assert _simulate(tmp_path, "a", *args, cache=cache, cwd=tmp_path / "one")["sympy"] is True
    assert _simulate(tmp_path, "b", *args, cache=cache, cwd=tmp_path / "two")["sympy"] is True
    assert _simulate(tmp_path, "c", *args, cache=cache, cwd=tmp_path / "one")["sympy"] is False
    assert (tmp_path / "a" / "timeseries.csv").read_bytes() == (tmp_path / "c" / "timeseries.csv").read_bytes()


def test_switched_off_with_the_symbolic_cache(tmp_path, monkeypatch, cache):
    scenario = _short_scenario(tmp_path)
    _simulate(tmp_path, "a", str(scenario), "--controller", "bc", cache=cache)  # keeps a plan
    plans = set((cache / "plans").glob("*.plan"))
    monkeypatch.setenv("FABC_SYMBOLIC_CACHE", "off")
    assert _simulate(tmp_path, "b", str(scenario), "--controller", "bc", cache=cache)["sympy"] is True  # not used
    assert set((cache / "plans").glob("*.plan")) == plans  # and none written


def _plan(tmp_path: Path) -> runplan.RunPlan:
    n = 4
    sig = np.asfortranarray(np.tile(np.arange(9.0)[:, None], (1, n)))
    return runplan.RunPlan(
        t=np.arange(n) * 0.1, leader=np.zeros((n, 3)), signals=(sig,), initial_states=(np.array([1.0, 2.0, 0.5]),),
        params=np.zeros(5), output_names=("wheel_left", "wheel_right", "v", "omega", "e_x", "e_y", "e_theta"),
        state_names=(), columns=("x", "y", "theta", "v", "omega", "wheel_left", "wheel_right", "e_x", "e_y",
                                 "e_theta", "l", "alpha", "l_actual"),
        c=0.5, l_actual=runplan.expression_data("numpy.hypot(x_f - x_l, y_f - y_l) + 0*alpha + 0*c"),
        divergence_bound=10.0,
        info={"scenario": "unit"}, library_path=str(tmp_path / "none.so"), library_name="none")


def test_run_builds_the_columns_and_leaves_the_success_path_on_trouble(tmp_path):
    plan = _plan(tmp_path)
    n = len(plan.t)

    def rollout(outs):
        return lambda s0, sig, par: (np.vstack([np.full(n, 1.5), np.full(n, 2.5), np.full(n, 0.7)]), outs)

    fine = np.ones((7, n))
    res = runplan.run(plan, rollout(fine))
    f = res.followers[0]
    np.testing.assert_array_equal(f["x"], [1.0, 1.5, 1.5, 1.5])  # the pose before each sample
    np.testing.assert_array_equal(f["l_actual"], np.hypot(f["x"] - 0.0, f["y"] - 1.0))  # x_l = 0, y_l = 1
    assert res.info == {"scenario": "unit", "engine": "compiled"}
    for bad in (np.where(np.arange(7)[:, None] == 2, np.nan, fine), fine * 11.0):  # not finite; beyond the bound
        with pytest.raises(runplan.PlanNotApplicable):
            runplan.run(plan, rollout(bad))


def test_a_stored_plan_holds_only_while_its_dependencies_and_versions_do(tmp_path, monkeypatch):
    monkeypatch.setenv("FABC_CACHE_DIR", str(tmp_path / "cache"))
    dep = tmp_path / "law.py"
    dep.write_text("K = 1\n")
    plan = _plan(tmp_path)
    runplan.store("k" * 64, plan, [str(dep)])
    got = runplan.lookup("k" * 64)
    assert dataclasses.replace(got, t=plan.t, leader=plan.leader, signals=plan.signals,
                               initial_states=plan.initial_states, params=plan.params) == plan
    np.testing.assert_array_equal(got.signals[0], plan.signals[0])
    assert runplan.lookup("j" * 64) is None  # another command
    dep.write_text("K = 2\n")
    assert runplan.lookup("k" * 64) is None
    dep.write_text("K = 1\n")
    assert runplan.lookup("k" * 64) is not None
    real = runplan.versions()
    monkeypatch.setattr(runplan, "versions", lambda: {**real, "sympy": "0.0"})
    assert runplan.lookup("k" * 64) is None
    monkeypatch.setattr(runplan, "versions", lambda: real)
    (entry,) = (tmp_path / "cache" / "plans").glob("*.plan")
    entry.write_bytes(entry.read_bytes()[:-3])  # cut short: its own SHA-256 no longer matches
    assert runplan.lookup("k" * 64) is None and not entry.exists()


def test_the_dependencies_are_the_toolkit_and_what_is_not_installed(tmp_path):
    import toolkit.sim.simulation  # noqa: F401 - imports most of the toolkit

    extra = tmp_path / "design.py"
    extra.write_text("")
    files = runplan.source_files([extra])
    own = Path(runplan.__file__).resolve().parent
    assert str(Path(runplan.__file__).resolve()) in files and str(extra.resolve()) in files
    assert str((own / "simulation.py").resolve()) in files
    assert not any("site-packages" in f and not f.startswith(str(own)) for f in files)
    assert not any(f.endswith(("/json/__init__.py", "/numpy/__init__.py")) for f in files)
