"""The firmware-shaped C of a follower's control loop (toolkit.codegen.firmware) against the Python run.

The demo program gets the measurements a Python (numpy-path) run of case A recorded, one sample per line, in one
process for the whole run, and must print that run's wheel speeds, errors and gains: the C keeps theta^d and the
derivative memory in its own state struct, never fed from Python.  Tolerance as ``tests/test_fastsim.py``: 1e-9 of
each column's scale (the same operations in C; only libm rounding and summation order differ).
"""

from __future__ import annotations

import functools
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from toolkit.codegen.c_code import CFLAGS, LIBS, CompilerNotFoundError, find_compiler
from toolkit.codegen.firmware import (
    CONFIG_HEADER,
    DEMO_INPUTS,
    DEMO_OUTPUTS,
    TEMPLATES,
    FirmwareParams,
    build_firmware_demo,
    demo_arguments,
    demo_path,
    write_firmware,
)
from toolkit.scenario import builtin_scenario, load_scenario
from toolkit.simulation import simulate, time_signals

RTOL = 1e-9
KINDS = ("bc", "fabc")


@functools.cache
def _case_a():
    return load_scenario(builtin_scenario("case_a"))


@functools.cache
def _run(kind: str):
    """Case A's full run (60 s, 6001 samples) on the numpy path and the demo's stdin for it."""
    sc = _case_a()
    res = simulate(sc, kind)
    t = res.t
    sig = time_signals(sc)
    lead, fol = res.leader, res.followers[0]
    cols = {"t": t, "x_l": lead["x"], "y_l": lead["y"], "theta_l": lead["theta"], "v_l": sig.v(t),
            "omega_l": sig.omega(t), "l": sig.l[0](t), "ldot": sig.ldot[0](t), "alpha": sig.alpha[0](t),
            "alphadot": sig.alphadot[0](t), "x_f": fol["x"], "y_f": fol["y"], "theta_f": fol["theta"]}
    table = np.column_stack([np.broadcast_to(np.asarray(cols[c], float), t.shape) for c in DEMO_INPUTS])
    text = "".join(" ".join(repr(v) for v in row) + "\n" for row in table.tolist())
    return res, text


def _firmware(kind: str, out: Path, params: FirmwareParams | None = None) -> Path:
    sc = _case_a()
    write_firmware(kind, sc.controller.fuzzy, params or FirmwareParams.from_scenario(sc), out)
    return build_firmware_demo(out)


def _demo(exe: Path, stdin: str, args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run([str(exe), *args], input=stdin, capture_output=True, text=True, check=False, timeout=120)


def _table(stdout: str) -> np.ndarray:
    return np.loadtxt(stdout.splitlines(), ndmin=2)


def _assert_matches(out: np.ndarray, ref, n: int) -> None:
    assert out.shape == (n, len(DEMO_OUTPUTS))
    for j, col in enumerate(DEMO_OUTPUTS):
        b = ref.followers[0][col][:n]
        scale = max(1.0, float(np.max(np.abs(b))))
        np.testing.assert_allclose(out[:, j], b, rtol=0, atol=RTOL * scale, err_msg=col)


@pytest.mark.parametrize("kind", KINDS)
def test_demo_reproduces_the_python_run_of_case_a(kind, tmp_path):
    ref, stdin = _run(kind)
    exe = _firmware(kind, tmp_path)
    sc = _case_a()
    proc = _demo(exe, stdin, demo_arguments(FirmwareParams.from_scenario(sc), sc.followers[0].theta_d0))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    out = _table(proc.stdout)
    _assert_matches(out, ref, len(ref.t))
    # the run is not trivial: the controller acts and (FABC) adapts its gains
    assert np.ptp(out[:, DEMO_OUTPUTS.index("e_x")]) > 1.0
    if kind == "fabc":
        assert np.ptp(out[:, DEMO_OUTPUTS.index("k1")]) > 0.1


def test_demo_defaults_come_from_write_firmware_and_arguments_override_them(tmp_path):
    ref, stdin = _run("bc")
    sc = _case_a()
    right = FirmwareParams.from_scenario(sc)
    n = 500
    head = "".join(stdin.splitlines(keepends=True)[:n])
    # compiled-in defaults = the scenario's; theta_d0 defaults to the first line's theta_f (= case A's theta_d0)
    proc = _demo(_firmware("bc", tmp_path / "right", right), head, [])
    assert proc.returncode == 0, proc.stderr
    _assert_matches(_table(proc.stdout), ref, n)
    # wrong defaults: wrong output, unless every parameter is given on the command line
    wrong = FirmwareParams(2 * right.c, 1.5 * right.wheel_radius, right.half_axle, right.sample_time, 0.0,
                           (1.0, 1.0, 1.0))
    exe = _firmware("bc", tmp_path / "wrong", wrong)
    off = _demo(exe, head, [])
    assert off.returncode == 0, off.stderr
    assert not np.allclose(_table(off.stdout), _table(proc.stdout))
    fixed = _demo(exe, head, demo_arguments(right))
    assert fixed.returncode == 0, fixed.stderr
    _assert_matches(_table(fixed.stdout), ref, n)


@pytest.mark.parametrize("kind", KINDS)
def test_generated_and_template_c_compile_silently_with_strict_flags(kind, tmp_path):
    sc = _case_a()
    paths = write_firmware(kind, sc.controller.fuzzy, FirmwareParams.from_scenario(sc), tmp_path)
    assert {p.name for p in paths.paths} >= {*TEMPLATES, CONFIG_HEADER, "follower_step.c", "follower_step.h"}
    assert all(p.is_file() for p in paths.paths)
    assert "-std=c99" in CFLAGS and "-pedantic" in CFLAGS and "-Wextra" in CFLAGS
    cmd = [*find_compiler(), *CFLAGS, "follower_demo.c", "follower.c", "follower_step.c", "-o", "demo", *LIBS]
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, check=False)
    assert proc.returncode == 0
    assert proc.stderr == ""
    assert proc.stdout == ""
    config = paths.config.read_text()
    assert f'#define FABC_KIND "{kind}"' in config
    assert f"#define FABC_HAS_GAINS {int(kind == 'bc')}" in config


def test_the_template_uses_no_globals_or_dynamic_memory():
    from importlib import resources

    shipped = resources.files("toolkit.codegen").joinpath("firmware")
    source = shipped.joinpath("follower.c").read_text()
    for banned in ("malloc", "calloc", "realloc", "free(", "static double", "static casadi", "stdlib.h"):
        assert banned not in source, banned
    header = shipped.joinpath("follower.h").read_text()
    assert "int fabc_follower_step(const fabc_params *p, fabc_follower_state *s, const fabc_measurement *m, " \
           "fabc_command *out);" in header
    assert "void fabc_follower_init(fabc_follower_state *s, double theta_d0);" in header


def test_build_is_cached(tmp_path):
    exe = _firmware("bc", tmp_path)
    stamp = exe.with_name(exe.name + ".sha256")
    before = (exe.stat().st_mtime_ns, stamp.read_text())
    assert _firmware("bc", tmp_path) == exe
    assert (exe.stat().st_mtime_ns, stamp.read_text()) == before


def test_missing_compiler_raises_and_leaves_the_sources(tmp_path, monkeypatch):
    sc = _case_a()
    paths = write_firmware("fabc", sc.controller.fuzzy, FirmwareParams.from_scenario(sc), tmp_path)
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    with pytest.raises(CompilerNotFoundError, match="left in place"):
        build_firmware_demo(tmp_path)
    assert all(p.is_file() and p.stat().st_size > 0 for p in paths.paths)
    assert not demo_path(tmp_path).exists()


def test_failed_step_and_bad_input_are_reported(tmp_path):
    _, stdin = _run("fabc")
    exe = _firmware("fabc", tmp_path)
    lines = stdin.splitlines(keepends=True)
    # a non-finite measurement: the step fails, the demo stops at that line after printing the earlier ones
    bad = lines[3].split()
    bad[10] = "nan"
    proc = _demo(exe, "".join([*lines[:3], " ".join(bad) + "\n", *lines[4:6]]), [])
    assert proc.returncode == 1
    assert "line 4" in proc.stderr and "non-finite" in proc.stderr
    assert len(proc.stdout.splitlines()) == 3
    # invalid parameters
    proc = _demo(exe, "".join(lines[:2]), ["sample_time=0"])
    assert proc.returncode == 1 and "invalid parameters" in proc.stderr
    assert proc.stdout == ""
    # a short line, comments and blank lines, an unknown argument
    proc = _demo(exe, "# comment\n\n" + lines[0] + "1 2 3\n", [])
    assert proc.returncode == 1 and "line 4" in proc.stderr
    assert len(proc.stdout.splitlines()) == 1
    proc = _demo(exe, "", ["gain=3"])
    assert proc.returncode == 2 and "bad argument" in proc.stderr


def test_write_firmware_rejects_bad_requests(tmp_path):
    sc = _case_a()
    params = FirmwareParams.from_scenario(sc)
    with pytest.raises(ValueError, match="kind"):
        write_firmware("pid", None, params, tmp_path)
    with pytest.raises(ValueError, match="fuzzy ranges"):
        write_firmware("fabc", None, params, tmp_path)
    with pytest.raises(ValueError, match="sample_time"):
        FirmwareParams(1.0, 1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="not finite"):
        FirmwareParams(1.0, float("nan"), 1.0, 0.01)
    with pytest.raises(FileNotFoundError, match="write_firmware"):
        build_firmware_demo(tmp_path / "empty")
    assert not os.listdir(tmp_path)
