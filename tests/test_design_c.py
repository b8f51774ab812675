"""C of design files (toolkit.codegen.design_c): single precision without double promotion, its closed-loop accuracy,
the Cortex-M4 cross-compile (code size, stack, no heap) and cppcheck on the generated sources."""

from __future__ import annotations

import dataclasses
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from toolkit.cli import main
from toolkit.codegen.c_code import SINGLE_FLAGS, build_shared, generate_c, single_precision
from toolkit.codegen.design_c import (
    build_follower_demo,
    single_precision_accuracy,
    step_function,
    write_follower,
)
from toolkit.design import resolve_design
from toolkit.scenario import builtin_scenario, load_scenario
from toolkit.simulation import make_controller

ARM_GCC = shutil.which("arm-none-eabi-gcc")
CPPCHECK = shutil.which("cppcheck")
#: CI installs the cross compiler and cppcheck (.ci/run): there, their tests run; elsewhere they are skipped.
IN_CI = bool(os.environ.get("CI"))
CORTEX_M4 = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-Os", "-std=c99", "-Wall",
             "-Wextra", "-pedantic", "-Wdouble-promotion", "-Werror", "-fstack-usage")
#: What a controller step may call on the robot: float libm functions, and the memory functions GCC may emit for an
#: array's initialisation even in freestanding code; nothing else (no heap, no stdio).
LIBM_FLOAT = {f"{n}f" for n in ("sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "exp",
                                "log", "sqrt", "floor", "ceil", "fabs", "fmin", "fmax", "fmod", "pow", "erf")} | {
    "memset", "memcpy", "memmove"}


def _controller(kind: str, case: str = "case_a", seconds: float | None = None):
    sc = load_scenario(builtin_scenario(case))
    if seconds is not None:
        sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=seconds))
    sc = sc.with_controller(str(resolve_design(kind)))
    return sc, make_controller(sc)


def _single(tmp_path: Path, kind: str):
    sc, ctl = _controller(kind)
    step = step_function(ctl)
    paths = generate_c([step], tmp_path, f"{kind}_step", precision="single")
    write_follower(tmp_path, ctl, sc, step.name(), paths.header.name, "single")
    return sc, ctl, step, paths


def test_single_precision_rewrites_code_only():
    source = ('/* 2.5 sin(x) */ casadi_real f(casadi_real x) { const char* s = "1.5 cos(x)";\n'
              "  return sin(x) * 2. + casadi_sin(x) + 1e-12 * fabs(x2) + 3.0000000000000000e+00 + .5 + 1.f + a[10]; }")
    out = single_precision(source)
    assert out.startswith('/* 2.5 sin(x) */') and '"1.5 cos(x)"' in out  # comments and strings as they were
    assert "sinf(x) * 2.f" in out and "casadi_sin(x)" in out and "1e-12f * fabsf(x2)" in out
    assert "3.0000000000000000e+00f" in out and ".5f" in out and "1.f +" in out and "a[10]" in out


@pytest.mark.parametrize("kind", ["bc", "fabc"])
def test_single_precision_builds_without_double_promotion(tmp_path, kind):
    _sc, ctl, _step, paths = _single(tmp_path, kind)
    code = re.sub(r"/\*.*?\*/|\"(?:\\.|[^\"\\])*\"", "", paths.source.read_text(), flags=re.DOTALL)
    assert "#define casadi_real float" in paths.source.read_text()
    assert not re.findall(r"(?<![\w.])\d+\.\d*(?:[eE][+-]?\d+)?(?![\w.f])", code)  # every literal is a float
    build_shared(tmp_path, f"{kind}_step", extra_flags=SINGLE_FLAGS)  # any warning fails the build
    assert build_follower_demo(tmp_path, ctl.kind, paths.source, paths.header, "single").is_file()


def test_single_precision_accuracy_in_closed_loop(tmp_path):
    """BC on the first 20 s of case A: the float controller's wheel commands stay within 1e-3 rad/s of double
    precision (28 rad/s peaks), and they do differ (the step really computes in float)."""
    sc, ctl = _controller("bc", seconds=20.0)
    step = step_function(ctl)
    generate_c([step], tmp_path, "bc_step", precision="single")
    lib = build_shared(tmp_path, "bc_step", extra_flags=SINGLE_FLAGS)
    acc = single_precision_accuracy(sc, ctl, lib)
    assert acc.samples == 2001 and acc.peak_wheel_rad_s == pytest.approx(28.01, abs=0.01)
    assert 1e-9 < acc.max_wheel_error_rad_s < 1e-3


def test_fabc_codegen_single_precision_command(tmp_path, capsys):
    assert main(["codegen", "--controller", "bc", "--precision", "single", "--out", str(tmp_path / "c")]) == 0
    err = capsys.readouterr().err
    assert "single precision" in err and "differ from double precision by at most" in err
    assert "#define casadi_real float" in (tmp_path / "c" / "bc_step.c").read_text()
    assert (tmp_path / "c" / "bc_follower_demo").is_file()


@pytest.mark.skipif(not ARM_GCC and not IN_CI, reason="arm-none-eabi-gcc not installed (CI installs it)")
@pytest.mark.parametrize("kind", ["bc", "fabc"])
def test_the_single_precision_loop_cross_compiles_for_a_cortex_m4(tmp_path, kind):
    """The step and the follower loop compile for a Cortex-M4 with its single-precision FPU, with no warning and
    no double promotion; they call only float libm functions (no heap, no stdio) and use little stack."""
    assert ARM_GCC, "CI must install gcc-arm-none-eabi (.ci/run)"
    _sc, _ctl, step, paths = _single(tmp_path, kind)
    objects = []
    for source in (paths.source, tmp_path / f"{kind}_follower.c"):
        obj = source.with_suffix(".o")
        subprocess.run([ARM_GCC, *CORTEX_M4, "-c", str(source), "-o", str(obj)], cwd=tmp_path, check=True,
                       capture_output=True, text=True, timeout=300)
        objects.append(obj)
    nm = subprocess.run(["arm-none-eabi-nm", *map(str, objects)], check=True, capture_output=True, text=True)
    undefined = {line.split()[-1] for line in nm.stdout.splitlines() if " U " in line}
    assert undefined - {step.name()} <= LIBM_FLOAT, undefined
    stack = {}
    for su in tmp_path.glob("*.su"):
        for line in su.read_text().splitlines():
            where, size, _kind = line.split("\t")
            stack[where.rsplit(":", 1)[-1]] = int(size)
    worst = stack[f"{kind}_follower_step"] + stack[step.name()]
    size = subprocess.run(["arm-none-eabi-size", *map(str, objects)], check=True, capture_output=True, text=True)
    text = sum(int(line.split()[0]) for line in size.stdout.splitlines()[1:])
    print(f"{kind}: Cortex-M4, single precision: code {text} bytes, stack of one step {worst} bytes")
    assert worst < 2048 and text < 32 * 1024


@pytest.mark.skipif(not CPPCHECK and not IN_CI, reason="cppcheck not installed (CI installs it)")
def test_cppcheck_finds_nothing_in_the_generated_sources(tmp_path, capsys):
    assert CPPCHECK, "CI must install cppcheck (.ci/run)"
    assert main(["codegen", "--controller", "fabc", "--out", str(tmp_path / "d")]) == 0
    _single(tmp_path / "s", "fabc")
    for folder in (tmp_path / "d", tmp_path / "d" / "firmware", tmp_path / "s"):
        sources = sorted(str(p) for p in folder.glob("*.c") if not p.name.endswith("_main.c"))
        done = subprocess.run([CPPCHECK, "--error-exitcode=1", "--enable=warning,portability,performance",
                               "--std=c99", "--quiet", *sources], capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
