"""MATLAB ``.fis`` files (toolkit.fuzzy.fis): MathWorks' printed evalfis outputs of its tipper example, every
membership type against scikit-fuzzy's function with MATLAB's parameter order mapped by hand here, every method
against the documented algorithms (tests/test_fuzzy_sampled.reference), exact round trips, and named errors."""

from __future__ import annotations

import numpy as np
import pytest
import skfuzzy as fuzz
from hypothesis import given, settings
from hypothesis import strategies as st
from test_fuzzy_sampled import reference

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy import MamdaniSystem, Rule, Term, Tri, Variable, evaluate
from toolkit.fuzzy.fis import load_fis, read_fis, save_fis, write_fis
from toolkit.fuzzy.membership import PiecewiseLinear

# MATLAB's shipped tipper.fis (Fuzzy Logic Toolbox), typed in from its documented definition
TIPPER = """[System]
Name='tipper'
Type='mamdani'
Version=2.0
NumInputs=2
NumOutputs=1
NumRules=3
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='service'
Range=[0 10]
NumMFs=3
MF1='poor':'gaussmf',[1.5 0]
MF2='good':'gaussmf',[1.5 5]
MF3='excellent':'gaussmf',[1.5 10]

[Input2]
Name='food'
Range=[0 10]
NumMFs=2
MF1='rancid':'trapmf',[0 0 1 3]
MF2='delicious':'trapmf',[7 9 10 10]

[Output1]
Name='tip'
Range=[0 30]
NumMFs=3
MF1='cheap':'trimf',[0 5 10]
MF2='average':'trimf',[10 15 20]
MF3='generous':'trimf',[20 25 30]

[Rules]
1 1, 1 (1) : 2
2 0, 2 (1) : 1
3 2, 3 (1) : 2
"""


@pytest.mark.parametrize(("service", "food", "printed"), [
    (2, 1, 7.0169), (4, 5, 14.4585), (7, 8, 20.3414),  # MathWorks' evalfis reference page
    (1, 2, 5.5586),  # MathWorks' "Build Fuzzy Systems at the Command Line" (evalfis([1 2], fis))
])
def test_the_tipper_gives_matlabs_printed_outputs(service, food, printed):
    system = read_fis(TIPPER)
    assert float(evaluate(system, {"service": service, "food": food})) == pytest.approx(printed, abs=5e-5)


def test_the_tipper_round_trips_exactly(tmp_path):
    system = read_fis(TIPPER)
    assert system.evaluation == "matlab" and system.fallback == 15.0
    assert [r.connective for r in system.rules] == ["or", "and", "or"]
    assert write_fis(system) == TIPPER
    save_fis(system, tmp_path / "t.fis")
    assert load_fis(tmp_path / "t.fis") == system


# MATLAB membership type, its parameters in MATLAB's order, and scikit-fuzzy's call for them
_TYPES = [
    ("trimf", [1, 4, 7], lambda x: fuzz.trimf(x, [1, 4, 7])),
    ("trapmf", [1, 3, 5, 8], lambda x: fuzz.trapmf(x, [1, 3, 5, 8])),
    ("gaussmf", [1.5, 4], lambda x: fuzz.gaussmf(x, 4, 1.5)),
    ("gauss2mf", [1, 3, 2, 6], lambda x: fuzz.gauss2mf(x, 3, 1, 6, 2)),
    ("gbellmf", [2, 3, 5], lambda x: fuzz.gbellmf(x, 2, 3, 5)),
    ("sigmf", [2, 4], lambda x: fuzz.sigmf(x, 4, 2)),
    ("dsigmf", [5, 2, 5, 7], lambda x: fuzz.dsigmf(x, 2, 5, 7, 5)),
    ("psigmf", [2, 3, -5, 8], lambda x: fuzz.psigmf(x, 3, 2, 8, -5)),
    ("pimf", [1, 4, 5, 10], lambda x: fuzz.pimf(x, 1, 4, 5, 10)),
    ("smf", [1, 8], lambda x: fuzz.smf(x, 1, 8)),
    ("zmf", [3, 7], lambda x: fuzz.zmf(x, 3, 7)),
]


def _one_term(kind: str, params: list[float], methods: str = "", extra_rules: str = "") -> str:
    return f"""[System]
Name='one'
Type='mamdani'
NumInputs=1
NumOutputs=1
NumRules=1
{methods}
[Input1]
Name='x'
Range=[0 10]
NumMFs=1
MF1='t':'{kind}',[{' '.join(map(str, params))}]

[Output1]
Name='y'
Range=[0 1]
NumMFs=1
MF1='a':'trimf',[0 1 1]

[Rules]
1, 1 (1) : 1
{extra_rules}"""


@pytest.mark.parametrize(("kind", "params", "skfuzzy"), _TYPES)
def test_each_membership_type_is_matlabs_function(kind, params, skfuzzy):
    """The input term's firing at x is the cut level of the output 'a' (rising 0 -> 1 on [0, 1]): with lom
    defuzzification the output is the largest point of the 101 where the aggregate reaches that level."""
    system = read_fis(_one_term(kind, params))
    var = system.inputs[0]
    from toolkit.fuzzy.diagnostics import rule_firing

    x = np.linspace(0, 10, 201)
    np.testing.assert_allclose(rule_firing(system, {"x": x})[0], skfuzzy(x), rtol=0, atol=1e-12)
    assert var.terms[0].name == "t"


@settings(max_examples=40, deadline=None)
@given(methods=st.tuples(st.sampled_from(["min", "prod"]), st.sampled_from(["max", "probor"]),
                         st.sampled_from(["min", "prod"]), st.sampled_from(["max", "sum", "probor"]),
                         st.sampled_from(["centroid", "bisector", "mom", "som", "lom"])),
       point=st.tuples(st.floats(0, 10), st.floats(0, 10)))
def test_every_method_of_a_file_evaluates_as_documented(methods, point):
    and_m, or_m, imp, agg, defuzz = methods
    text = TIPPER.replace("AndMethod='min'", f"AndMethod='{and_m}'").replace("OrMethod='max'", f"OrMethod='{or_m}'")
    text = text.replace("ImpMethod='min'", f"ImpMethod='{imp}'").replace("AggMethod='max'", f"AggMethod='{agg}'")
    text = text.replace("DefuzzMethod='centroid'", f"DefuzzMethod='{defuzz}'").replace("2 0, 2 (1) : 1",
                                                                                       "2 -1, 2 (0.5) : 1")
    system = read_fis(text)
    assert (system.and_method, system.or_method, system.implication, system.aggregation, system.defuzzifier) == \
        methods
    assert system.rules[1].negated == (False, True) and system.rules[1].weight == 0.5
    values = {"service": point[0], "food": point[1]}
    want, ambiguous = reference(system, values)
    if not ambiguous:
        assert float(evaluate(system, values)) == pytest.approx(want, abs=1e-9)
    assert read_fis(write_fis(system)) == system


@pytest.mark.parametrize(("edit", "message"), [
    (lambda t: t.replace("Type='mamdani'", "Type='sugeno'"), r":3: Type 'sugeno' is not supported"),
    (lambda t: t.replace("NumOutputs=1", "NumOutputs=2"), r":6: NumOutputs=2: only single-output"),
    (lambda t: t.replace("'gaussmf',[1.5 0]", "'linsmf',[0 3]"), r":18: \[Input1\]: MF1 'poor': membership type "
                                                                  r"'linsmf' is not supported"),
    (lambda t: t.replace("'gaussmf',[1.5 0]", "'gaussmf',[1.5]"), r"gaussmf takes 2 parameters \[sigma c\], got 1"),
    (lambda t: t.replace("1 1, 1 (1) : 2", "1 1, -1 (1) : 2"), r":38: output term index -1"),
    (lambda t: t.replace("1 1, 1 (1) : 2", "1, 1 (1) : 2"), r":38: a rule needs 2 input indices"),
    (lambda t: t.replace("NumRules=3", "NumRules=4"), r":7: NumRules=4 but \[Rules\] holds 3 rules"),
    (lambda t: t.replace("Name='service'", "Name='the service'"), r"Variable name must be an identifier"),
    (lambda t: t.replace("DefuzzMethod='centroid'", "DefuzzMethod='wtaver'"), r"DefuzzMethod 'wtaver' is not "
                                                                              r"supported"),
    (lambda t: t.replace("Version=2.0", "Version=2.0\nNumSamplePoints=51"), r":5: \[System\]: unknown key "
                                                                            r"NumSamplePoints"),
    (lambda t: t.replace("3 2, 3 (1) : 2", "3 4, 3 (1) : 2"), r"input 'food': term index 4 beyond its 2 terms"),
    (lambda t: t.replace("(1) : 1", "(1) : 3"), r"connection 3: must be 1 \(AND\) or 2 \(OR\)"),
    (lambda t: t.replace("(1) : 1", "(1.5) : 1"), r"Rule weight must lie in \[0, 1\], got 1.5"),
])
def test_what_the_engine_cannot_hold_is_named_with_its_line(edit, message):
    with pytest.raises(ToolkitValueError, match=message):
        read_fis(edit(TIPPER), source="tipper.fis")


def test_what_a_fis_cannot_hold_is_refused_when_writing():
    base = read_fis(TIPPER)
    from dataclasses import replace

    with pytest.raises(ToolkitValueError, match=r"fallback 3: evalfis returns the middle of the output range \(15\)"):
        write_fis(replace(base, fallback=3.0))
    with pytest.raises(ToolkitValueError, match=r"51 output points: a .fis holds no number of points"):
        write_fis(replace(base, output=replace(base.output, samples=51)))
    with pytest.raises(ToolkitValueError, match=r"evaluation 'fuzzylite' is not MATLAB's.*--as matlab"):
        write_fis(replace(base, evaluation="fuzzylite"))
    tri = MamdaniSystem("t", (Variable("x", 0, 1, (Term("t", Tri(0, 0.5, 1)),)),),
                        Variable("y", 0, 1, (Term("a", Tri(0, 0.5, 1)),)), (Rule((("x", "t"),), "a"),), 0.5)
    with pytest.raises(ToolkitValueError, match=r"evaluation 'interpolant' is not MATLAB's.*--as matlab"):
        write_fis(tri)
    assert read_fis(write_fis(replace(tri, evaluation="matlab"))) == replace(tri, evaluation="matlab")
    twice = replace(base, rules=(Rule((("food", "rancid"), ("food", "delicious")), "cheap"),))
    with pytest.raises(ToolkitValueError, match=r"rule 0 names input 'food' twice"):
        write_fis(twice)
    points = MamdaniSystem("p", (Variable("x", 0, 1, (Term("t", PiecewiseLinear((0, 1), (0, 1))),)),),
                           Variable("y", 0, 1, (Term("a", Tri(0, 0.5, 1)),)), (Rule((("x", "t"),), "a"),), 0.5,
                           evaluation="matlab")
    with pytest.raises(ToolkitValueError, match=r"term 't' of 'x' is a point list"):
        write_fis(points)


def test_the_papers_systems_are_in_the_repo_as_fis():
    from toolkit.paper.files import DATA_DIR, paper_fis
    from toolkit.sim.scenario import builtin_scenario, load_scenario

    for name, text in paper_fis(load_scenario(builtin_scenario("case_a")).controller.fuzzy).items():
        path = __import__("pathlib").Path(__file__).parents[1] / "toolkit" / "paper" / "data" / f"{name}.fis"
        assert path == DATA_DIR / f"{name}.fis"
        assert path.read_text() == text, f"{path} is stale: run python scripts/write_paper_files.py"
        system = read_fis(text)
        assert system.evaluation == "matlab" and len(system.rules) == 25


def test_the_docs_tipper_example_is_shipped_and_prints_what_the_docs_say(tmp_path):
    """examples/tipper.fis is MATLAB's tipper as this file's TIPPER, and so is the tipper.fis docs/fuzzy-files.md has
    the reader save; its ``fabc fuzzy eval`` line prints the value the page gives after it (its output block)."""
    import re
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    assert (root / "examples" / "tipper.fis").read_text() == TIPPER
    page = (root / "docs" / "fuzzy-files.md").read_text(encoding="utf-8")
    saved = re.search(r"<!-- file: tipper\.fis -->\s*```text\n(.*?)\n```\n", page, flags=re.S).group(1) + "\n"
    assert saved == TIPPER
    (tmp_path / "tipper.fis").write_text(saved)
    found = re.search(r"^(fabc fuzzy eval tipper\.fis --input [^#\n]*?)\s*#[^\n]*\n```\s*<!-- output -->\s*```text\n"
                      r"tip = (\S+)\n```", page, flags=re.M)
    command, expected = found.group(1), found.group(2)
    proc = subprocess.run([sys.executable, "-m", "toolkit.cli", *command.split()[1:]], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == f"tip = {expected}", proc.stdout + proc.stderr
