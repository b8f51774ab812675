"""C of design files (toolkit.embedded.design_c): single precision without double promotion, its closed-loop accuracy,
the Cortex-M4 cross-compile (code size, stack, no heap) and cppcheck on the generated sources."""

from __future__ import annotations

import dataclasses
import functools
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from toolkit.cli import main
from toolkit.codegen.c_code import SINGLE_FLAGS, build_shared, generate_c, single_precision
from toolkit.control.design import resolve_design
from toolkit.embedded.design_c import (
    DEMO_INPUTS,
    build_follower_demo,
    single_precision_accuracy,
    step_function,
    write_follower,
)
from toolkit.sim.scenario import builtin_scenario, load_scenario
from toolkit.sim.simulation import make_controller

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
    for folder in (tmp_path / "d", tmp_path / "s"):
        sources = sorted(str(p) for p in folder.glob("*.c") if not p.name.endswith("_main.c"))
        done = subprocess.run([CPPCHECK, "--error-exitcode=1", "--enable=warning,portability,performance",
                               "--std=c99", "--quiet", *sources], capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr


# ---- the follower loop (robot firmware) of a design, double precision --------------------------------------------
# The demo gets the measurements a numpy-engine run of case A recorded, one sample per line, in one process for the
# whole run, and must print that run's wheel speeds, errors and gains: the C keeps theta^d and the derivative memory
# in its own state struct, never fed from Python.  Tolerance as tests/test_fastsim.py: 1e-9 of each column's scale.
FIRMWARE_RTOL = 1e-9


@functools.cache
def _case_a_run(kind: str):
    """Case A's full run (60 s, 6001 samples) on the numpy engine and the demo's stdin for it."""
    from toolkit.sim.simulation import simulate, time_signals

    sc, _ = _controller(kind)
    res = simulate(sc)
    t = res.t
    sig = time_signals(sc)
    lead, fol = res.leader, res.followers[0]
    cols = {"t": t, "x_l": lead["x"], "y_l": lead["y"], "theta_l": lead["theta"], "v_l": sig.v(t),
            "omega_l": sig.omega(t), "l": sig.l[0](t), "ldot": sig.ldot[0](t), "alpha": sig.alpha[0](t),
            "alphadot": sig.alphadot[0](t), "x_f": fol["x"], "y_f": fol["y"], "theta_f": fol["theta"]}
    table = np.column_stack([np.broadcast_to(np.asarray(cols[c], float), t.shape) for c in DEMO_INPUTS])
    return res, "".join(" ".join(repr(v) for v in row) + "\n" for row in table.tolist())


def _follower_demo(kind: str, out: Path, scenario=None) -> tuple[Path, object]:
    sc, ctl = _controller(kind) if scenario is None else (scenario, make_controller(scenario))
    step = step_function(ctl)
    paths = generate_c([step], out, f"{ctl.kind}_step")
    write_follower(out, ctl, sc, step.name(), paths.header.name)
    return build_follower_demo(out, ctl.kind, paths.source, paths.header), ctl


def _demo(exe: Path, stdin: str, args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run([str(exe), *args], input=stdin, capture_output=True, text=True, check=False, timeout=120)


def _assert_matches(stdout: str, ref, names, n: int) -> np.ndarray:
    out = np.loadtxt(stdout.splitlines(), ndmin=2)
    assert out.shape == (n, len(names))
    for j, col in enumerate(names):
        b = ref.followers[0][col][:n]
        scale = max(1.0, float(np.max(np.abs(b))))
        np.testing.assert_allclose(out[:, j], b, rtol=0, atol=FIRMWARE_RTOL * scale, err_msg=col)
    return out


@pytest.mark.parametrize("kind", ["bc", "fabc"])
def test_the_follower_demo_reproduces_the_python_run_of_case_a(kind, tmp_path):
    ref, stdin = _case_a_run(kind)
    exe, ctl = _follower_demo(kind, tmp_path)
    names = ctl.program.output_names
    assert {"wheel_left", "wheel_right", "e_x", "k1"} <= set(names)
    proc = _demo(exe, stdin, [])  # theta_d0 defaults to the first theta_f, case A's theta_d0
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    out = _assert_matches(proc.stdout, ref, names, len(ref.t))
    # the run is not trivial: the controller acts and (FABC) adapts its gains
    assert np.ptp(out[:, names.index("e_x")]) > 1.0
    if kind == "fabc":
        assert np.ptp(out[:, names.index("k1")]) > 0.1


def test_the_demo_defaults_are_the_scenarios_and_arguments_override_them(tmp_path):
    ref, stdin = _case_a_run("bc")
    sc, _ = _controller("bc")
    n = 500
    head = "".join(stdin.splitlines(keepends=True)[:n])
    wrong = sc.with_controller(sc.controller.file)
    wrong = dataclasses.replace(wrong, robot=dataclasses.replace(sc.robot, c=2 * sc.robot.c,
                                                                 wheel_radius=1.5 * sc.robot.wheel_radius),
                                controller=dataclasses.replace(wrong.controller, parameters=(("k1", 1.0), ("k2", 1.0),
                                                                                             ("k3", 1.0))))
    exe, ctl = _follower_demo("bc", tmp_path / "wrong", wrong)
    names = ctl.program.output_names
    off = _demo(exe, head, [])
    assert off.returncode == 0, off.stderr
    assert not np.allclose(np.loadtxt(off.stdout.splitlines()), np.loadtxt(_demo(
        _follower_demo("bc", tmp_path / "right")[0], head, []).stdout.splitlines()))
    c = sc.controller
    fixed = _demo(exe, head, [f"c={sc.robot.c!r}", f"wheel_radius={sc.robot.wheel_radius!r}", f"k1={c.k1!r}",
                              f"k2={c.k2!r}", f"k3={c.k3!r}", f"theta_d0={sc.followers[0].theta_d0!r}"])
    assert fixed.returncode == 0, fixed.stderr
    _assert_matches(fixed.stdout, ref, names, n)


def test_the_follower_loop_has_no_globals_and_no_heap(tmp_path):
    _follower_demo("fabc", tmp_path)
    source = (tmp_path / "fabc_follower.c").read_text()
    for banned in ("malloc", "calloc", "realloc", "free(", "static ", "stdlib.h", "stdio.h"):
        assert banned not in source, banned
    header = (tmp_path / "fabc_follower.h").read_text()
    assert ("int fabc_follower_step(const fabc_params* p, const fabc_measurement* m, fabc_follower_state* s, "
            "fabc_command* cmd);") in header


def test_the_demo_build_is_cached(tmp_path):
    exe, _ = _follower_demo("bc", tmp_path)
    stamp = exe.with_name(exe.name + ".sha256")
    before = (exe.stat().st_mtime_ns, stamp.read_text())
    assert _follower_demo("bc", tmp_path)[0] == exe
    assert (exe.stat().st_mtime_ns, stamp.read_text()) == before


def test_a_failed_step_bad_parameters_and_bad_input_are_reported(tmp_path):
    _, stdin = _case_a_run("fabc")
    exe, _ = _follower_demo("fabc", tmp_path)
    lines = stdin.splitlines(keepends=True)
    # a non-finite measurement: the step fails, the demo stops at that line after printing the earlier ones
    bad = lines[3].split()
    bad[10] = "nan"
    proc = _demo(exe, "".join([*lines[:3], " ".join(bad) + "\n", *lines[4:6]]), [])
    assert proc.returncode == 1
    assert "line 4" in proc.stderr and "non-finite" in proc.stderr
    assert len(proc.stdout.splitlines()) == 3
    # invalid parameters (FABC's are baked, so the robot's): named before any line is read
    for arg in ("sample_time=0", "c=-1", "wheel_speed_limit=inf"):
        proc = _demo(exe, "".join(lines[:2]), [arg])
        name = arg.split("=")[0]
        assert proc.returncode == 2 and f"bad parameter {name} = " in proc.stderr, (arg, proc.stderr)
        assert proc.stdout == ""
    # a short line, comments and blank lines, an unknown argument
    proc = _demo(exe, "# comment\n\n" + lines[0] + "1 2 3\n", [])
    assert proc.returncode == 1 and "line 4" in proc.stderr
    assert len(proc.stdout.splitlines()) == 1
    proc = _demo(exe, "", ["gain=3"])
    assert proc.returncode == 2 and "bad argument" in proc.stderr


def test_a_design_parameter_outside_its_declared_range_is_refused(tmp_path):
    """BC declares k1 in (0, 1e9]: the firmware refuses k1 = 0 and k1 = -1, as the scenario loader does."""
    _, stdin = _case_a_run("bc")
    exe, _ = _follower_demo("bc", tmp_path)
    head = "".join(stdin.splitlines(keepends=True)[:2])
    assert _demo(exe, head, ["k1=1e-3"]).returncode == 0
    for value in ("0", "-1", "2e9", "nan"):
        proc = _demo(exe, head, [f"k1={value}"])
        assert proc.returncode == 2 and "bad parameter k1 = " in proc.stderr and "0 < k1 <= 1e+09" in proc.stderr, \
            (value, proc.stderr)
        assert _demo(exe, "", [f"k1={value}"]).returncode == 2  # also with no input at all


def test_without_a_compiler_the_sources_stay(tmp_path, monkeypatch):
    from toolkit.codegen.c_code import CompilerNotFoundError

    sc, ctl = _controller("fabc")
    step = step_function(ctl)
    paths = generate_c([step], tmp_path, "fabc_step")
    written = write_follower(tmp_path, ctl, sc, step.name(), paths.header.name)
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    with pytest.raises(CompilerNotFoundError):
        build_follower_demo(tmp_path, ctl.kind, paths.source, paths.header)
    assert all(p.is_file() and p.stat().st_size > 0 for p in (*written, paths.source, paths.header))
    assert not (tmp_path / "fabc_follower_demo").exists()


def _tiny_design(tmp_path: Path, body: str, name: str = "tiny") -> Path:
    path = tmp_path / f"{name}.py"
    path.write_text("import sympy as sp\nfrom toolkit.control.design import Design\n"
                    f"d = Design('{name}', 'a law for the C checks')\n"
                    "e_x, e_y, lam, v_l = d.inputs('e_x', 'e_y', 'lambda', 'v_l')\n" + body)
    return path


def test_single_precision_refuses_what_the_float_firmware_would_refuse(tmp_path, capsys):
    """A value just above an exclusive bound rounds onto it in float (the firmware would refuse every sample), and a
    value beyond the float range is no float: both are named at codegen; a bound beyond the float range is left out."""
    near = _tiny_design(tmp_path, "k = d.parameter('k', unit='1/s', low=0.1, high=10, default=0.1000000001)\n"
                                  "d.law(v_f=v_l * sp.cos(lam) + k * e_x, omega_f=sp.atan(e_y / 100))\n", "near")
    assert main(["codegen", "--controller", str(near), "--precision", "single", "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err.replace("\n", " ")
    assert "near.py:5" in err and "k = 0.1000000001 rounds to the float" in err
    assert main(["codegen", "--controller", str(near), "--out", str(tmp_path / "b")]) == 0  # double holds it
    huge = _tiny_design(tmp_path, "k = d.parameter('k', unit='1/s', low=0, high=1e300, default=1e39)\n"
                                  "d.law(v_f=v_l * sp.cos(lam) + 1e-39 * k * e_x, omega_f=sp.atan(e_y / 100))\n",
                        "huge")
    assert main(["codegen", "--controller", str(huge), "--precision", "single", "--out", str(tmp_path / "c")]) == 2
    assert "beyond the range of a single-precision float" in capsys.readouterr().err.replace("\n", " ")
    bound = _tiny_design(tmp_path, "k = d.parameter('k', unit='1/s', low=0, high=1e39, default=2.0)\n"
                                   "d.law(v_f=v_l * sp.cos(lam) + k * e_x, omega_f=sp.atan(e_y / 100))\n", "bound")
    assert main(["codegen", "--controller", str(bound), "--precision", "single", "--out", str(tmp_path / "d")]) == 0
    assert "1e+39" not in (tmp_path / "d" / "bound_follower.c").read_text()


def test_names_that_differ_only_in_case_are_refused_before_the_c(tmp_path, capsys):
    case = _tiny_design(tmp_path, "k = d.parameter('k', unit='1/s', low=0, high=10, default=1.0)\n"
                                  "K = d.parameter('K', unit='1/s', low=0, high=10, default=1.0)\n"
                                  "d.law(v_f=v_l * sp.cos(lam) + k * e_x, omega_f=K * sp.atan(e_y / 100))\n", "cased")
    assert main(["codegen", "--controller", str(case), "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err.replace("\n", " ")
    assert "cased.py" in err and "the parameters 'k' and 'K' differ only in case" in err, err
    assert not (tmp_path / "a").exists()
