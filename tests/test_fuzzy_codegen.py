"""Fuzzy-system files as C (``toolkit.codegen.fuzzy_c``, ``fabc fuzzy codegen``, ``fabc fuzzy eval --engine c``) and
``fabc fuzzy convert --samples``.

The C of a ``.fis``, ``.fll`` and ``.toml`` file with each defuzzifier equals the toolkit's numpy evaluation to 1e-12
in double precision at random points (hypothesis), and within :data:`SINGLE_TOL` of the output range in single
precision; and, independently of the toolkit's engine, a ``.fis`` file's C equals the documented evalfis algorithm
on scikit-fuzzy's membership functions (``test_fuzzy_sampled.reference``) and a ``.fll`` file's C equals pyfuzzylite
(in its own virtual environment, ``tests/fuzzylite_env.py``; skipped without it outside CI).
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fuzzylite_env import oracle_python, run_oracle_cases
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from needs import require
from test_fuzzy_fis import TIPPER
from test_fuzzy_fll import CURVES, TWO_INPUTS, variant
from test_fuzzy_sampled import reference

from toolkit.cli import main
from toolkit.codegen.c_code import CompilerNotFound, build_example, find_compiler
from toolkit.codegen.fuzzy_c import build_library, c_name, convert, load_evaluator, write_c
from toolkit.fuzzy import evaluate
from toolkit.fuzzy.files import load_system, save_system
from toolkit.fuzzy.fll import read_fll
from toolkit.fuzzy.system import DEFUZZIFIERS, MamdaniSystem

DATA = Path(__file__).resolve().parents[1] / "toolkit" / "paper" / "data"
#: Double-precision C against numpy (absolute; the outputs are of order 1 to 30).
DOUBLE_TOL = 1e-12
#: Single-precision C against numpy, as a fraction of the output range: float rounding of the memberships and the
#: sums (about 1e-7 relative each) moves a centroid by far less; a discontinuous defuzzifier (bisector, mom, som,
#: lom) may jump to a neighbouring output point where float rounding changes a near-tie, see ``_single_ok``.
SINGLE_TOL = 1e-5
_FLL_DEFUZZIFIERS = {"centroid": "Centroid", "bisector": "Bisector", "mom": "MeanOfMaximum",
                     "som": "SmallestOfMaximum", "lom": "LargestOfMaximum"}


def _have_compiler() -> bool:
    try:
        find_compiler()
    except CompilerNotFound:
        return False
    return True


pytestmark = pytest.mark.skipif(not _have_compiler(), reason="no C compiler")


def _file_text(kind: str, defuzzifier: str) -> tuple[str, str]:
    """``(suffix, text)`` of the test file ``kind`` with ``defuzzifier``."""
    if kind == "fis":  # MATLAB's tipper: gaussmf and trapmf inputs, a NOT and a weight, OR rules
        text = TIPPER.replace("DefuzzMethod='centroid'", f"DefuzzMethod='{defuzzifier}'")
        return ".fis", text.replace("2 0, 2 (1) : 1", "2 -1, 2 (0.5) : 1")
    if kind == "fis_prod":  # product implication, probabilistic-sum aggregation and OR
        text = TIPPER.replace("DefuzzMethod='centroid'", f"DefuzzMethod='{defuzzifier}'")
        return ".fis", text.replace("ImpMethod='min'", "ImpMethod='prod'").replace(
            "AggMethod='max'", "AggMethod='probor'").replace("OrMethod='max'", "OrMethod='probor'")
    if kind == "fll":  # fuzzylite: NOT, weights, product AND, probabilistic-sum OR, shoulders; resolution 100
        return ".fll", variant(TWO_INPUTS, defuzzifier=_FLL_DEFUZZIFIERS[defuzzifier])
    if kind == "fll_curves":  # every fuzzylite curve the toolkit holds
        return ".fll", variant(CURVES, defuzzifier=_FLL_DEFUZZIFIERS[defuzzifier])
    # the toolkit's TOML with the default (scikit-fuzzy) evaluation: the paper's kappa1 on its vertices (with 101
    # output samples, scikit-fuzzy's upsampled bisector is 1.5 MB of C, minutes of -O2)
    paper = load_system(DATA / "kappa1.fis")
    out = dataclasses.replace(paper.output, samples=None)
    system = dataclasses.replace(paper, output=out, evaluation="interpolant", defuzzifier=defuzzifier)
    from toolkit.fuzzy.files import write_toml

    return ".toml", write_toml(system)


KINDS = ("fis", "fis_prod", "fll", "fll_curves", "toml")


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    """``compiled(kind, defuzzifier, precision) -> (system, evaluator, text)``, each built once."""
    done: dict[tuple[str, str, str], tuple[MamdaniSystem, object, str]] = {}

    def get(kind: str, defuzzifier: str, precision: str):
        key = (kind, defuzzifier, precision)
        if key not in done:
            folder = tmp_path_factory.mktemp(f"{kind}_{defuzzifier}_{precision}")
            suffix, text = _file_text(kind, defuzzifier)
            path = folder / f"system{suffix}"
            path.write_text(text)
            system = load_system(path)
            assert system.defuzzifier == defuzzifier
            lib, written = build_library(system, folder / "c", precision=precision)
            done[key] = (system, load_evaluator(lib, system, precision=precision, name=written.function), text)
        return done[key]

    return get


def _point(system: MamdaniSystem, unit: list[float]) -> list[float]:
    """Map ``unit`` (numbers in [-0.1, 1.1]) onto the inputs' ranges, a tenth beyond them at either end (clipped)."""
    return [v.universe_min + u * (v.universe_max - v.universe_min) for v, u in zip(system.inputs, unit, strict=False)]


_units = st.lists(st.floats(-0.1, 1.1), min_size=2, max_size=2)


@pytest.mark.parametrize("defuzzifier", DEFUZZIFIERS)
@pytest.mark.parametrize("kind", KINDS)
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(unit=_units)
def test_double_precision_c_equals_numpy(compiled, kind, defuzzifier, unit):
    system, f, _ = compiled(kind, defuzzifier, "double")
    x = _point(system, unit)
    want = float(evaluate(system, dict(zip(system.input_names, x, strict=True))))
    assert abs(f(x) - want) <= DOUBLE_TOL, (x, f(x), want)


@pytest.mark.parametrize("defuzzifier", DEFUZZIFIERS)
@pytest.mark.parametrize("kind", KINDS)
def test_single_precision_c_is_within_the_stated_tolerance(compiled, kind, defuzzifier):
    """The centroid within SINGLE_TOL of the output range everywhere.  The discontinuous defuzzifiers (bisector, mom,
    som, lom) are decided by exact comparisons of the aggregate: at a near-tie (e.g. the tipper's two maxima at 5.1
    and 24.9, equal in exact arithmetic, one larger by a double's rounding: mom 5.1 in double, 15 in float) float
    rounding decides otherwise, so there only most points are within the tolerance."""
    if kind == "toml" and defuzzifier != "centroid":
        pytest.skip("refused (test_single_precision_of_interpolant_discrete_defuzzifiers_is_refused)")
    system, f, _ = compiled(kind, defuzzifier, "single")
    rng = np.random.default_rng(len(kind) * 7 + DEFUZZIFIERS.index(defuzzifier))
    points = [_point(system, list(u)) for u in rng.uniform(-0.1, 1.1, (200, 2))]
    want = evaluate(system, {n: np.array([p[i] for p in points]) for i, n in enumerate(system.input_names)})
    got = np.array([f(p) for p in points])
    span = system.output.universe_max - system.output.universe_min
    close = np.abs(got - want) <= SINGLE_TOL * span
    if defuzzifier == "centroid":
        assert close.all(), [(p, g, w) for p, g, w, c in zip(points, got, want, close, strict=True) if not c][:5]
    else:
        assert close.mean() >= 0.8, close.mean()


@pytest.mark.parametrize("defuzzifier", [d for d in DEFUZZIFIERS if d != "centroid"])
def test_single_precision_of_interpolant_discrete_defuzzifiers_is_refused(tmp_path, defuzzifier):
    """scikit-fuzzy's upsampled discrete defuzzifiers (toolkit.fuzzy.upsampled) reproduce its double arithmetic to
    decide its ties; in float only 46-77 % of random points agreed (measured before the refusal): such C is refused,
    naming the option and what to use instead, and double precision of the same system is written."""
    from toolkit.codegen.fuzzy_c import write_c
    from toolkit.core.errors import ToolkitValueError

    suffix, text = _file_text("toml", defuzzifier)
    path = tmp_path / f"system{suffix}"
    path.write_text(text)
    system = load_system(path)
    with pytest.raises(ToolkitValueError, match=r"--precision single.*--precision double"):
        write_c(system, tmp_path / "single", precision="single")
    assert not (tmp_path / "single").exists() or not any((tmp_path / "single").iterdir())
    written = write_c(system, tmp_path / "double", precision="double")
    assert Path(written.source).is_file()


@pytest.mark.parametrize("defuzzifier", DEFUZZIFIERS)
@pytest.mark.parametrize("kind", ("fis", "fis_prod"))
def test_fis_c_equals_the_documented_evalfis_on_scikit_fuzzy(compiled, kind, defuzzifier):
    """Independent of the engine: MATLAB's documented algorithm on scikit-fuzzy's membership functions."""
    system, f, _ = compiled(kind, defuzzifier, "double")
    rng = np.random.default_rng(3)
    checked = 0
    for x in rng.uniform(0, 10, (60, 2)):
        want, ambiguous = reference(system, dict(zip(system.input_names, x, strict=True)))
        if not ambiguous:
            assert f(list(x)) == pytest.approx(want, abs=1e-9), x
            checked += 1
    assert checked >= 40


@pytest.mark.parametrize("defuzzifier", DEFUZZIFIERS)
def test_fll_c_equals_pyfuzzylite(compiled, defuzzifier):
    require(oracle_python(), "the pyfuzzylite oracle ($FABC_FUZZYLITE_PYTHON)")
    cases, checks = [], []
    for kind in ("fll", "fll_curves"):
        system, f, text = compiled(kind, defuzzifier, "double")
        rng = np.random.default_rng(5)
        points = [dict(zip(system.input_names, (float(v.universe_min + u * (v.universe_max - v.universe_min))
                                                for v, u in zip(system.inputs, row, strict=False)), strict=True))
                  for row in rng.uniform(0, 1, (80, 2))]  # inside the ranges: fuzzylite does not clip
        cases.append((text, points))
        checks.append((system, f, points))
    for (system, f, points), expected in zip(checks, run_oracle_cases(cases), strict=True):
        for p, e in zip(points, expected, strict=True):
            want = system.fallback if e is None else e
            assert f([p[n] for n in system.input_names]) == pytest.approx(want, abs=1e-9), (p, e)


def test_the_papers_files_as_c_equal_numpy(tmp_path):
    for name in ("kappa1.fis", "kappa23.fll"):
        system = load_system(DATA / name)
        lib, written = build_library(system, tmp_path / name)
        f = load_evaluator(lib, system, name=written.function)
        rng = np.random.default_rng(1)
        for row in rng.uniform(-0.1, 1.1, (50, 2)):
            x = _point(system, list(row))
            assert f(x) == pytest.approx(float(evaluate(system, dict(zip(system.input_names, x, strict=True)))),
                                         abs=DOUBLE_TOL)


# ------------------------------------------------------------------------------------------------------------------
# What is written


def test_written_files_document_the_signature_order_ranges_and_semantics(tmp_path):
    path = tmp_path / "tipper.fis"
    path.write_text(TIPPER)
    assert main(["fuzzy", "codegen", str(path), "--out", str(tmp_path / "c")]) == 0
    out = tmp_path / "c"
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == [
        "README.md", "tipper.c", "tipper.h", "tipper_main.c"]
    header = (out / "tipper.h").read_text()
    assert "casadi_real tipper_eval(const casadi_real in[2]);" in header
    assert "in[0]  service  range [0.0, 10.0]" in header and "in[1]  food  range [0.0, 10.0]" in header
    flat = " ".join(header.replace(" * ", " ").split())  # the comment is wrapped
    assert "evaluation 'matlab' (MATLAB's evalfis)" in flat and "linspace(0.0, 30.0, 101)" in flat
    assert "casadi_real is double" in header and "symbolic core" not in header
    readme = (out / "README.md").read_text()
    assert "| `in[0]` | `service` | [0.0, 10.0] |" in readme and "| return value | `tip` | [0.0, 30.0] |" in readme
    assert "evaluation 'matlab'" in readme and "clipped" in readme and "fallback 15.0" in readme
    # the example program builds without a warning and prints the numpy value
    exe = build_example(out, "tipper")
    done = subprocess.run([str(exe)], input="2 1\n", capture_output=True, text=True, check=True)
    assert float(done.stdout) == pytest.approx(7.016879143126772, abs=1e-12)


def test_single_precision_files_use_float(tmp_path):
    path = DATA / "kappa1.fll"
    assert main(["fuzzy", "codegen", str(path), "--out", str(tmp_path / "c"), "--precision", "single"]) == 0
    source = (tmp_path / "c" / "kappa1.c").read_text()
    assert "#define casadi_real float" in source and "casadi_real is float" in source
    assert "evaluation 'fuzzylite'" in source and "1000" in source


def test_each_evaluation_is_named(tmp_path):
    texts = {}
    for kind in ("fis", "fll", "toml"):
        suffix, text = _file_text(kind, "centroid")
        p = tmp_path / f"s{suffix}"
        p.write_text(text)
        texts[kind] = write_c(load_system(p), tmp_path / kind).header.read_text()
    assert "evaluation 'matlab'" in texts["fis"]
    assert "evaluation 'fuzzylite'" in texts["fll"] and "100 midpoints" in texts["fll"]
    assert "evaluation 'interpolant' (scikit-fuzzy's" in texts["toml"]


def test_output_is_whole_or_nothing_and_bad_input_is_named(tmp_path, capsys):
    path = tmp_path / "tipper.fis"
    path.write_text(TIPPER)
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep")
    assert main(["fuzzy", "codegen", str(path), "--out", str(foreign)]) == 2  # a folder fabc did not write
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]
    assert main(["fuzzy", "codegen", str(path), "--out", str(tmp_path / "c"), "--name", "double"]) == 2
    assert "--name: 'double' is a C keyword" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()
    with pytest.raises(SystemExit) as exc:
        main(["fuzzy", "codegen", str(path), "--out", str(tmp_path / "c"), "--precision", "half"])
    assert exc.value.code == 2 and "invalid choice: 'half'" in capsys.readouterr().err
    (tmp_path / "t.fis").write_text(TIPPER.replace("Range=[0 30]", "Range=[30 0]"))
    assert main(["fuzzy", "codegen", str(tmp_path / "t.fis"), "--out", str(tmp_path / "c")]) == 2
    assert str(tmp_path / "t.fis") in capsys.readouterr().err
    assert not (tmp_path / "c").exists()
    assert main(["fuzzy", "codegen", str(path), "--out", str(tmp_path / "c")]) == 0  # rewritten: its own folder
    assert main(["fuzzy", "codegen", str(path), "--out", str(tmp_path / "c"), "--name", "tip_c"]) == 0
    assert sorted(p.name for p in (tmp_path / "c").iterdir() if not p.name.startswith(".")) == [
        "README.md", "tip_c.c", "tip_c.h", "tip_c_main.c"]


def test_c_names_are_checked():
    system = load_system(DATA / "kappa1.fis")
    assert c_name(system) == "kappa1" and c_name(system, "k1_c") == "k1_c"
    for bad in ("int", "exp", "main", "casadi_f0", "1x", "a-b", "x" * 64):
        with pytest.raises(ValueError, match="--name"):
            c_name(system, bad)


# ------------------------------------------------------------------------------------------------------------------
# fabc fuzzy eval --engine c


@pytest.mark.parametrize("precision", ["double", "single"])
def test_eval_engine_c_equals_numpy(tmp_path, capsys, precision):
    path = tmp_path / "tipper.fis"
    path.write_text(TIPPER)
    args = ["fuzzy", "eval", str(path), "--input", "service=2", "--input", "food=1", "--json"]
    assert main(args) == 0
    want = json.loads(capsys.readouterr().out)["tip"]
    assert main([*args, "--engine", "c", "--precision", precision]) == 0
    got = json.loads(capsys.readouterr().out)["tip"]
    assert got == pytest.approx(want, abs=DOUBLE_TOL if precision == "double" else SINGLE_TOL * 30)
    if precision == "double":
        assert got == want


def test_eval_engine_c_without_a_compiler_exits_3(tmp_path, capsys, monkeypatch):
    path = tmp_path / "tipper.fis"
    path.write_text(TIPPER)
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    assert main(["fuzzy", "eval", str(path), "--input", "service=2", "--input", "food=1", "--engine", "c"]) == 3
    err = capsys.readouterr().err
    assert "no-such-cc" in err and "--engine numpy" in err


def test_eval_precision_needs_engine_c(tmp_path, capsys):
    path = tmp_path / "tipper.fis"
    path.write_text(TIPPER)
    assert main(["fuzzy", "eval", str(path), "--input", "service=2", "--input", "food=1", "--precision",
                 "single"]) == 2
    assert "--precision single: only with --engine c" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------------------------------
# fabc fuzzy convert --samples


def test_fll_to_fis_with_samples(tmp_path, capsys):
    src = tmp_path / "k500.fll"
    src.write_text((DATA / "kappa1.fll").read_text().replace("Centroid 1000", "Centroid 500"))
    out = tmp_path / "k.fis"
    assert main(["fuzzy", "convert", str(src), str(out)]) == 2  # fuzzylite's evaluation is not MATLAB's
    err = capsys.readouterr().err
    assert str(out) in err and str(src) in err and "--as matlab --samples 101" in err
    assert main(["fuzzy", "convert", str(src), str(out), "--as", "matlab"]) == 2  # 500 points: not a .fis
    err = capsys.readouterr().err
    assert str(out) in err and "500 points" in err and "--samples 101" in err
    assert not out.exists()
    assert main(["fuzzy", "convert", str(src), str(out), "--as", "matlab", "--samples", "101"]) == 0
    written = load_system(out)
    expected = dataclasses.replace(load_system(src), evaluation="matlab")
    expected = dataclasses.replace(expected, output=dataclasses.replace(expected.output, samples=None))
    assert written == expected
    # --samples sets the resolution of a .fll, the grid of the interpolant
    assert main(["fuzzy", "convert", str(src), str(tmp_path / "k.fll"), "--samples", "250"]) == 0
    assert "defuzzifier: Centroid 250" in (tmp_path / "k.fll").read_text()
    assert convert(src, tmp_path / "k.toml", evaluation="interpolant", samples=51).output.samples == 51
    with pytest.raises(SystemExit):
        main(["fuzzy", "convert", str(src), str(out), "--samples", "1"])
    assert "--samples must be a whole number >= 2" in capsys.readouterr().err


def test_every_conversion_error_names_the_file(tmp_path, capsys):
    good = tmp_path / "t.fis"
    good.write_text(TIPPER)
    bad = tmp_path / "bad.fll"
    bad.write_text("Engine: x\nfoo\n")
    cases = [
        ([str(bad), str(tmp_path / "o.toml")], str(bad)),
        ([str(tmp_path / "missing.fis"), str(tmp_path / "o.toml")], "missing.fis"),
        ([str(good), str(tmp_path / "o.fll")], str(tmp_path / "o.fll")),  # MATLAB's evaluation is not fuzzylite's
        ([str(good), str(tmp_path / "o.xyz")], "o.xyz"),
    ]
    for args, named in cases:
        assert main(["fuzzy", "convert", *args]) == 2, args
        assert named in capsys.readouterr().err, args
    prod = tmp_path / "prod.fis"
    prod.write_text(TIPPER.replace("ImpMethod='min'", "ImpMethod='prod'"))
    assert main(["fuzzy", "convert", str(prod), str(tmp_path / "o.toml"), "--as", "interpolant"]) == 2
    err = capsys.readouterr().err
    assert str(prod) in err and "--as interpolant" in err and "implication 'prod'" in err
    assert not any(p.name.startswith("o.") for p in tmp_path.iterdir())


def test_convert_keeps_round_trips(tmp_path):
    system = read_fll(TWO_INPUTS)
    save_system(system, tmp_path / "a.fll")
    assert convert(tmp_path / "a.fll", tmp_path / "b.toml") == system
    assert load_system(tmp_path / "b.toml") == system
