"""The toolkit's TOML form of a fuzzy system and the format dispatch (toolkit.fuzzy.files), and the CLI's
``fabc fuzzy convert`` / ``fabc fuzzy eval``."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace

import pytest
from hypothesis import HealthCheck, given, settings
from test_fuzzy_fis import TIPPER
from test_fuzzy_sampled import systems

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy import evaluate
from toolkit.fuzzy.files import load_system, read_toml, save_system, write_toml
from toolkit.fuzzy.fis import read_fis
from toolkit.fuzzy.membership import PiecewiseLinear
from toolkit.fuzzy.system import Term, Variable
from toolkit.paper.files import paper_systems
from toolkit.sim.scenario import builtin_scenario, load_scenario


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(systems())
def test_random_systems_round_trip_through_toml_exactly(system):
    assert read_toml(write_toml(system)) == system


def test_the_papers_system_and_a_point_list_round_trip(tmp_path):
    system = paper_systems(load_scenario(builtin_scenario("case_a")).controller.fuzzy)[0]
    assert read_toml(write_toml(system)) == system
    x = Variable("x", 0, 1, (Term("p", PiecewiseLinear((0.0, 0.3, 1.0), (0.0, 1.0, 0.2))),))
    with_points = replace(system, inputs=(x, system.inputs[1]),
                          rules=tuple(replace(r, antecedent=(("x", "p"), r.antecedent[1])) for r in system.rules))
    save_system(with_points, tmp_path / "p.toml")
    assert load_system(tmp_path / "p.toml") == with_points


@pytest.mark.parametrize(("edit", "message"), [
    (lambda t: t.replace('name = "tipper"', 'nmae = "tipper"'), r"unknown key 'nmae'"),
    (lambda t: t.replace("fallback = 15.0\n", ""), r"'fallback' is missing"),
    (lambda t: t.replace('mf = "gaussmf", params = [0.0, 1.5]', 'mf = "gaussian", params = [0.0, 1.5]'),
     r"inputs\[0\].terms\[0\]: mf 'gaussian' is not one of trimf, trapmf, points, gaussmf"),
    (lambda t: t.replace("range = [0.0, 10.0]", "range = [0.0]", 1), r"inputs\[0\].range must be \[min, max\]"),
    (lambda t: t.replace('then = "cheap"', 'then = "free"'), r"unknown term 'free' of output 'tip'"),
    (lambda t: t.replace('defuzzifier = "centroid"', 'defuzzifier = "middle"'),
     r"defuzzifier must be one of 'centroid', 'bisector', 'mom', 'som', 'lom', got 'middle'"),
    (lambda t: t.replace("fallback = 15.0", "fallback = [15.0"), r"not valid TOML"),
])
def test_bad_toml_is_named(edit, message):
    text = write_toml(read_fis(TIPPER))
    with pytest.raises(ToolkitValueError, match=message):
        read_toml(edit(text), source="tipper.toml")


def _fabc(*args: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "toolkit.cli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120)


def test_fabc_fuzzy_convert_and_eval(tmp_path):
    (tmp_path / "tipper.fis").write_text(TIPPER)
    done = _fabc("fuzzy", "convert", "tipper.fis", "tipper.toml", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "wrote tipper.toml" in done.stdout
    assert load_system(tmp_path / "tipper.toml") == read_fis(TIPPER)
    assert _fabc("fuzzy", "convert", "tipper.toml", "again.fis", cwd=tmp_path).returncode == 0
    assert (tmp_path / "again.fis").read_text() == TIPPER
    done = _fabc("fuzzy", "eval", "tipper.toml", "--input", "service=2", "--input", "food=1", "--json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    want = float(evaluate(read_fis(TIPPER), {"service": 2.0, "food": 1.0}))
    assert json.loads(done.stdout) == {"tip": want}
    assert want == pytest.approx(7.0169, abs=5e-5)  # MathWorks' printed evalfis(fis, [2 1])
    done = _fabc("fuzzy", "eval", "tipper.fis", "--input", "service=12", "--input", "food=1", cwd=tmp_path)
    assert done.returncode == 0 and done.stdout.startswith("tip = ")
    assert "input service = 12 is outside its range [0, 10]; it is clipped" in done.stderr


@pytest.mark.parametrize(("args", "message"), [
    (("eval", "tipper.fis", "--input", "service=2"), r"--input: no value for food"),
    (("eval", "tipper.fis", "--input", "service=2", "--input", "drink=1", "--input", "food=1"),
     r"--input drink: the system tipper has no such input \(inputs: service, food\)"),
    (("eval", "tipper.fis", "--input", "service=nan", "--input", "food=1"), r"--input service: must be a finite"),
    (("eval", "tipper.fis", "--input", "service", "--input", "food=1"), r"must be NAME=VALUE"),
    (("convert", "tipper.fis", "out.xlsx"), r"unknown fuzzy-system format '.xlsx'"),
    (("convert", "missing.fis", "out.toml"), r"missing.fis: no such file"),
    (("convert", ".", "out.toml"), r"unknown fuzzy-system format"),
])
def test_fabc_fuzzy_refuses_bad_input_with_exit_2(tmp_path, args, message):
    (tmp_path / "tipper.fis").write_text(TIPPER)
    done = _fabc("fuzzy", *args, cwd=tmp_path)
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert __import__("re").search(message, done.stderr), done.stderr
    assert not (tmp_path / "out.xlsx").exists() and not (tmp_path / "out.toml").exists()


def test_the_cli_offers_every_evaluation():
    from toolkit.cli import build_parser
    from toolkit.fuzzy.system import EVALUATIONS

    args = build_parser().parse_args(["fuzzy", "convert", "a.fis", "b.fll", "--as", "fuzzylite"])
    assert args.evaluation == "fuzzylite"
    fuzzy = next(a for a in build_parser()._subparsers._group_actions[0].choices["fuzzy"]._subparsers._group_actions)
    convert = fuzzy.choices["convert"]
    assert next(a for a in convert._actions if a.dest == "evaluation").choices == EVALUATIONS


def test_fis_to_fll_and_back_needs_the_evaluation_said(tmp_path):
    (tmp_path / "tipper.fis").write_text(TIPPER)
    done = _fabc("fuzzy", "convert", "tipper.fis", "tipper.fll", cwd=tmp_path)
    assert done.returncode == 2 and "evaluation" in done.stderr and not (tmp_path / "tipper.fll").exists()
    done = _fabc("fuzzy", "convert", "tipper.fis", "tipper.fll", "--as", "fuzzylite", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    fll = load_system(tmp_path / "tipper.fll")
    assert fll.evaluation == "fuzzylite" and fll.rules == read_fis(TIPPER).rules
    done = _fabc("fuzzy", "convert", "tipper.fll", "back.fis", "--as", "matlab", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "back.fis").read_text() == TIPPER


def test_a_conversion_the_target_cannot_hold_writes_nothing(tmp_path):
    system = replace(read_fis(TIPPER), fallback=3.0)
    save_system(system, tmp_path / "odd.toml")
    done = _fabc("fuzzy", "convert", "odd.toml", "odd.fis", cwd=tmp_path)
    assert done.returncode == 2 and "fallback 3: evalfis returns the middle" in done.stderr
    assert not (tmp_path / "odd.fis").exists()
