"""``fabc firmware`` (issue 37, points 1 and 2): the generated follower loop built with its harness and run on the
host and on an emulated Cortex-M4 (QEMU's mps2-an386), in closed loop with the toolkit's simulation of the robots.

The reference is the issue's: the toolkit's own double-precision Python run of the same scenario, here recomputed
by the tests from the public :func:`toolkit.sim.simulation.simulate` and compared with the run folder the command wrote
(not only with the figures it reports).  Independent checks besides: the first command of BC against the closed
form the scenario file derives from the paper (not the toolkit's code), and the instructions per step against a
single-stepped QEMU trace of the same firmware (not the SysTick counter the command reads).

Case A is shortened to :data:`SECONDS` here (the loop under QEMU takes about 2.5 ms per sample); the full case A is
measured by the command itself (docs/firmware.md).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from needs import require

from toolkit.cli import main
from toolkit.embedded import firmware, firmware_build
from toolkit.runs.rundir import read_run_dir
from toolkit.sim.scenario import load_scenario
from toolkit.sim.simulation import simulate

ROOT = Path(__file__).resolve().parents[1]
CASE_A = (ROOT / "toolkit" / "scenarios" / "case_a.toml").read_text(encoding="utf-8")
#: Seconds of case A simulated in these tests (1001 samples).
SECONDS = 10.0
QEMU = shutil.which("qemu-system-arm")
ARM_GCC = shutil.which("arm-none-eabi-gcc")


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("FABC_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "fabc-cache"))


def _need_cortex_m4() -> None:
    require(QEMU, "qemu-system-arm (Debian package qemu-system-arm)")
    require(ARM_GCC, "arm-none-eabi-gcc (Debian packages gcc-arm-none-eabi, libnewlib-arm-none-eabi)")


def _scenario_file(folder: Path, seconds: float = SECONDS) -> Path:
    """case_a.toml with a ``duration`` of ``seconds``: the same loop, fewer samples."""
    text, n = re.subn(r"(?m)^duration = .*$", f"duration = {seconds}", CASE_A, count=1)
    assert n == 1
    path = folder / "case_a_short.toml"
    path.write_text(text, encoding="utf-8")
    return path


_RUNS: dict[tuple[str, str, str], tuple[Path, dict, str]] = {}


def _firmware(tmp_path_factory, kind: str, precision: str, target: str) -> tuple[Path, dict, str]:
    """``fabc firmware`` of the shortened case A (once per worker): its folder, firmware.json, its printed table."""
    key = (kind, precision, target)
    if key not in _RUNS:
        where = tmp_path_factory.mktemp(f"fw-{kind}-{precision}-{target}")
        out = where / "out"
        capture = subprocess.run([sys.executable, "-m", "toolkit.cli", "firmware", str(_scenario_file(where)),
                                  "--controller", kind, "--precision", precision, "--target", target, "--out",
                                  str(out)], capture_output=True, text=True, timeout=600, cwd=where,
                                 env={**os.environ, "COLUMNS": "200"})
        assert capture.returncode == 0, capture.stderr
        _RUNS[key] = (out, json.loads((out / "firmware.json").read_text()), capture.stdout)
    return _RUNS[key]


def _reference(out: Path, kind: str):
    """The toolkit's own double-precision Python run of the scenario the run folder stores."""
    path = out / "ref.toml"
    path.write_text((out / "run" / "scenario.toml").read_text(encoding="utf-8"), encoding="utf-8")
    return simulate(load_scenario(path), kind)


def _check_against_python(out: Path, document: dict, kind: str, tolerance: float) -> float:
    """Every column of the run folder against the reference, relative to its scale; returns the largest."""
    run = read_run_dir(out / "run")
    ref = _reference(out, kind)
    assert run.result.header() == ref.header() and len(run.result.t) == len(ref.t) == round(SECONDS / 0.01) + 1
    a, b = ref.table(), run.result.table()
    worst = 0.0
    for j, name in enumerate(ref.header()):
        scale = max(1.0, float(np.max(np.abs(a[:, j]))))
        dev = float(np.max(np.abs(b[:, j] - a[:, j]))) / scale
        assert dev <= tolerance, (name, dev)
        if name != "t":  # the command reports the same figure for every column
            assert document["relative_deviation"][name] == pytest.approx(dev, rel=1e-6, abs=1e-300)
        worst = max(worst, dev)
    assert document["max_relative_deviation"] == pytest.approx(worst, rel=1e-6, abs=1e-300)
    deviations = {k: v for k, v in document.items() if "deviation" in k}
    assert {"relative_deviation", "max_relative_deviation", "deviation_tolerance"} <= set(deviations)
    assert document["deviation_within_tolerance"] is True
    return worst


# ------------------------------------------------------------------------------------------- point 2: case A on M4


@pytest.mark.parametrize("precision", ["single", "double"])
@pytest.mark.parametrize("kind", ["bc", "fabc"])
def test_case_a_on_the_emulated_cortex_m4_follows_the_python_run(tmp_path_factory, kind, precision):
    """The whole (shortened) case A with the firmware on QEMU's Cortex-M4: every column within 1e-3 (single) or
    1e-9 (double) of its scale from the toolkit's double-precision run; single precision really computes in float
    (it differs), and the run is a real one (the error moves, FABC adapts its gains)."""
    _need_cortex_m4()
    out, doc, table = _firmware(tmp_path_factory, kind, precision, "cortex-m4")
    worst = _check_against_python(out, doc, kind, firmware.TOLERANCES[precision])
    if precision == "single":
        assert 1e-9 < worst <= 1e-3
    else:
        assert worst <= 1e-9
    run = read_run_dir(out / "run").result
    follower = run.followers[0]
    assert np.ptp(follower["e_x"]) > 1.0
    if kind == "fabc":
        assert np.ptp(follower["k1"]) > 0.1
    assert run.info["engine"] == f"firmware (cortex-m4, {precision} precision)"
    # the figures: counted instructions, code size and stack, and the table printed at the end
    ins = doc["instructions_per_step"]
    assert ins["steps"] == len(run.t) and ins["resolution"] == 40.0 and 0 < ins["min"] <= ins["mean"] <= ins["max"]
    code, stack = doc["code_size"], doc["stack"]
    assert code["step_and_loop_bytes"] == sum(code[o][p] for o in ("step_object", "loop_object")
                                              for p in ("text", "data", "bss"))
    assert stack["path"][:2] == [f"{kind}_follower_step", f"{kind}_controller_step"]
    assert 0 < stack["worst_path_bytes"] <= stack["measured_max_bytes"] < firmware.STACK_PAINT_BYTES
    for words in ("largest deviation", "instructions per step", "code size", "stack", "wall time"):
        assert words in table, table
    if precision == "single":  # issue 37's "done when" figures, of the float firmware
        assert code["within_limit"] is True and code["step_and_loop_bytes"] <= firmware.CODE_LIMITS[kind]
        if kind == "fabc":
            assert ins["max"] <= firmware.INSTRUCTION_LIMIT and ins["within_limit"] is True
    else:  # doubles are software-emulated on the M4's single-precision FPU: slower
        single = _firmware(tmp_path_factory, kind, "single", "cortex-m4")[1]["instructions_per_step"]
        assert ins["mean"] > 3 * single["mean"]


@pytest.mark.parametrize(("kind", "precision"), [("bc", "double"), ("fabc", "double"), ("fabc", "single")])
def test_case_a_with_the_host_firmware_follows_the_python_run(tmp_path_factory, kind, precision):
    """The same harness compiled by the host's C compiler, run as a child process: the same tolerances; no
    instruction count there (said so, with the reason), the code size still the Cortex-M4 objects' if the cross
    compiler is installed."""
    out, doc, table = _firmware(tmp_path_factory, kind, precision, "host")
    _check_against_python(out, doc, kind, firmware.TOLERANCES[precision])
    ins = doc["instructions_per_step"]
    assert ins["value"] is None and "cortex-m4" in ins["reason"]
    assert doc["stack"]["measured_max_bytes"] is None and doc["stack"]["measured_reason"]
    if ARM_GCC:
        assert doc["code_size"]["step_and_loop_bytes"] > 0
    assert "not measured" in table


def test_the_host_and_the_emulated_firmware_agree_in_double_precision(tmp_path_factory):
    """Two compilers, two libms (glibc's, newlib's), one loop: FABC's runs agree to 1e-9 of each column's scale."""
    _need_cortex_m4()
    host = read_run_dir(_firmware(tmp_path_factory, "fabc", "double", "host")[0] / "run").result
    m4 = read_run_dir(_firmware(tmp_path_factory, "fabc", "double", "cortex-m4")[0] / "run").result
    dev = firmware.deviations(host, m4)
    assert dev["max_relative_deviation"] <= 1e-9, dev["max_deviation_column"]


def test_bc_s_first_command_on_the_m4_is_the_closed_form_of_the_scenario(tmp_path_factory):
    """Independent of the toolkit's code: case A's file derives BC's first command from the paper (initial errors
    (180 - c, 150, 0)): v = 20 + 3 (180 - c) mm/s, omega = (3*150 - 16)/c rad/s, wheels (v -+ b omega)/r."""
    _need_cortex_m4()
    out, _doc, _ = _firmware(tmp_path_factory, "bc", "single", "cortex-m4")
    first = read_run_dir(out / "run").result.followers[0]
    c, r, b = 30.0, 69.1, 101.3  # case_a.toml's robot
    v, w = 20 + 3 * (180 - c), (3 * 150 - 16) / c
    for name, want in (("v", v), ("omega", w), ("wheel_left", (v - b * w) / r), ("wheel_right", (v + b * w) / r)):
        assert float(first[name][0]) == pytest.approx(want, rel=1e-6), name


def test_the_instruction_count_agrees_with_a_single_stepped_trace(tmp_path_factory):
    """The count the command reads (SysTick under -icount) against QEMU executing one instruction per block and
    logging each (-singlestep -d exec,nochain): the instructions from the entry of bc_follower_step to the return
    into the harness, for the first three samples of case A, agree within the counter's resolution."""
    _need_cortex_m4()
    out, doc, _ = _firmware(tmp_path_factory, "bc", "single", "cortex-m4")
    elf = out / "build" / "bc_firmware.elf"
    symbols = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    entry = int(re.search(r"^([0-9a-f]+) T bc_follower_step$", symbols, re.MULTILINE).group(1), 16)
    listing = subprocess.run(["arm-none-eabi-objdump", "-d", str(elf)], capture_output=True, text=True,
                             check=True).stdout
    call = re.search(r"^\s*([0-9a-f]+):\s+[0-9a-f ]+\s+bl\s+[0-9a-f]+ <bc_follower_step>\n\s*([0-9a-f]+):", listing,
                     re.MULTILINE)
    back = int(call.group(2), 16)
    run = read_run_dir(out / "run").result
    lead, f = run.leader, run.followers[0]
    rows = []
    for k in range(3):
        t = float(run.t[k])
        meas = (lead["x"][k], lead["y"][k], lead["theta"][k], 20.0, 0.0, 80 * np.sin(0.2 * t) + 300,
                16 * np.cos(0.2 * t), 3 * np.pi / 2, 0.0, f["x"][k], f["y"][k], f["theta"][k])
        rows.append("S 0 " + " ".join(repr(float(x)) for x in meas))
    theta = repr(float(np.pi / 2))
    stdin = "\n".join([f"I {theta} {theta}", *rows, "Q", ""])
    log = out.parent / "trace.log"
    argv = [QEMU, "-M", "mps2-an386", "-nographic", "-monitor",
            "none", "-serial", "none", "-icount", "shift=0,sleep=off", "-semihosting-config",
            "enable=on,target=native", "-singlestep", "-d", "exec,nochain", "-D", str(log), "-kernel", str(elf)]
    done = subprocess.run(argv, input=stdin, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    replies = [line.split() for line in done.stdout.splitlines() if line.startswith("R ")]
    assert len(replies) == 3
    pcs = [int(m.group(1), 16) for m in re.finditer(r"^Trace \d+: \S+ \[[0-9a-f]+/([0-9a-f]+)/", log.read_text(),
                                                  re.MULTILINE)]
    counts, at = [], 0
    for _ in range(3):
        start = pcs.index(entry, at)
        at = pcs.index(back, start)
        counts.append(at - start)
    per_tick = doc["instructions_per_step"]["resolution"]
    for reply, traced in zip(replies, counts, strict=True):
        counted = int(reply[1]) * per_tick
        assert abs(counted - traced) <= per_tick + 8, (counted, traced)
    assert doc["instructions_per_step"]["min"] - per_tick <= min(counts)
    assert max(counts) <= doc["instructions_per_step"]["max"] + per_tick


def test_fabc_report_reads_the_run_folder(tmp_path_factory, tmp_path):
    out, _doc, _ = _firmware(tmp_path_factory, "bc", "double", "host")
    assert main(["report", str(out / "run"), "--out", str(tmp_path / "r.html")]) == 0
    assert "bc" in (tmp_path / "r.html").read_text(encoding="utf-8")


# ---------------------------------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(("option", "value", "allowed"), [("--target", "arm", ("host", "cortex-m4")),
                                                          ("--precision", "half", ("single", "double"))])
def test_a_bad_option_is_named_with_its_allowed_values(tmp_path, capsys, option, value, allowed):
    argv = ["firmware", "case_a", "--controller", "bc", "--target", "host", "--out", str(tmp_path / "o")]
    argv += [option, value]
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert option in err and all(a in err for a in allowed)
    assert not (tmp_path / "o").exists()
    with pytest.raises(ValueError, match=option):
        firmware.write_firmware(None, None, value if option == "--precision" else "single",
                                value if option == "--target" else "host", tmp_path / "o")


@pytest.mark.parametrize(("name", "package"), [("QEMU_PROGRAM", "qemu-system-arm"),
                                               ("ARM_GCC", "gcc-arm-none-eabi")])
def test_a_missing_emulator_or_cross_compiler_names_the_package(tmp_path, capsys, monkeypatch, name, package):
    monkeypatch.setattr(firmware_build, name, "no-such-program-" + name.lower())  # where check_tools looks
    out = tmp_path / "o"
    assert main(["firmware", "case_a", "--controller", "fabc", "--target", "cortex-m4", "--out", str(out)]) == 3
    err = capsys.readouterr().err
    assert f"install the Debian package {package}" in err and "not found" in err
    assert not out.exists()


_FAKE = r"""
import os, signal, sys, time
signal.signal(signal.SIGINT, signal.SIG_IGN)
signal.signal(signal.SIGTERM, signal.SIG_IGN)
open(sys.argv[2], "w").write(str(os.getpid()))
mode = sys.argv[1]
print("READY bc single 12 1 1", flush=True)
for line in sys.stdin:
    if line[0] == "C":
        print("C -1", flush=True)
    elif line[0] == "I":
        print("OK", flush=True)
    elif mode == "hang":
        time.sleep(600)
    elif mode == "exit":
        sys.exit(7)
    else:
        print("E 3 non-finite input or output", flush=True)
"""


@pytest.mark.parametrize(("mode", "code", "words"), [
    ("hang", 3, "did not answer within 2 s"), ("exit", 3, "ended with exit status 7"),
    ("refuse", 4, "refused the sample at sample 0 (t = 0 s), follower 1: 3 non-finite input or output")])
def test_a_firmware_that_hangs_stops_or_refuses_is_an_error_and_nothing_is_written(tmp_path, capsys, monkeypatch,
                                                                                 mode, code, words):
    """A firmware that never answers (and ignores SIGINT and SIGTERM) is stopped at the time limit; one that ends
    or refuses a sample is named with the sample; the command writes nothing and leaves nothing running."""
    script = tmp_path / "fake.py"
    script.write_text(_FAKE)
    pid_file = tmp_path / "pid"

    def fake_build(folder, scenario, controller, precision, target, tools=None):
        folder.mkdir(parents=True)
        return firmware.FirmwareBuild(target, precision, controller.kind, folder,
                                      (sys.executable, str(script), mode, str(pid_file)), {}, {})

    monkeypatch.setattr(firmware, "build_firmware", fake_build)
    out = tmp_path / "o"
    started = time.monotonic()
    assert main(["firmware", str(_scenario_file(tmp_path, 1.0)), "--controller", "bc", "--target", "host",
                 "--timeout", "2", "--out", str(out)]) == code
    assert time.monotonic() - started < 60
    assert words in capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.glob(".fabc-stage-*"))
    pid = int(pid_file.read_text())
    deadline = time.monotonic() + 5
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(pid)


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


# ------------------------------------------------------------------------------------------------------- Ctrl-C


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="process groups and /proc: Linux")
def test_ctrl_c_while_qemu_runs_the_firmware(tmp_path):
    """Ctrl-C to the command's process group while QEMU runs the firmware: exit 130, one line, nothing written,
    and QEMU (in a session of its own, out of the terminal's reach) is stopped with the command."""
    _need_cortex_m4()
    from test_signals import Command, nothing_written

    from toolkit.core.workers import descendants

    command = Command(tmp_path)
    scenario = _scenario_file(command.work, 60.0)
    try:
        command.start(["firmware", str(scenario), "--controller", "bc", "--target", "cortex-m4", "--out", "out"])
        found: list[int] = []

        def qemu_runs() -> bool:
            for pid in descendants([command.proc.pid]):
                with_name = Path(f"/proc/{pid}/comm")
                try:
                    if with_name.read_text().startswith("qemu-system-arm"):
                        found.append(pid)
                        return True
                except OSError:
                    continue
            return False

        command.wait_for(qemu_runs, seconds=240)
        time.sleep(0.5)
        stopped = command.stop(signal.SIGINT)
        stopped.check(nothing_written("out"))
        assert command.written() == set()
        deadline = time.monotonic() + 5
        while _alive(found[0]) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(found[0])
    finally:
        command.close()
