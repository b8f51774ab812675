"""Fault injection: the CLI as a subprocess, under signals, write limits, broken compilers and caches, tampered run
folders, absurd inputs and misbehaving proof files.

Each test asserts the exit code (the table in docs/faults.md and in :mod:`toolkit.cli`), the message, and the exact
set of files left behind.  The pause hook (``tests/fault_drivers/pause_before.py``) stops the CLI at a chosen
function so that a signal arrives at a known point, e.g. between writing ``timeseries.csv`` and ``metrics.json``.
"""

from __future__ import annotations

import contextlib
import os
import re
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from toolkit import cli

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
FABC = [PY, "-m", "toolkit.cli"]
PAUSE = [PY, str(ROOT / "tests" / "fault_drivers" / "pause_before.py")]
CASE_A = (ROOT / "toolkit" / "scenarios" / "case_a.toml").read_text(encoding="utf-8")


def files_under(folder: Path) -> set[str]:
    """Every file and folder below ``folder``, hidden ones included, as relative paths."""
    if not folder.exists():
        return set()
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def env(tmp_path: Path, **extra: str) -> dict[str, str]:
    e = dict(os.environ)
    e.setdefault("FABC_CACHE_DIR", str(tmp_path / "cache"))
    e.update(extra)
    return e


def run(args: list[str], tmp_path: Path, *, timeout: float = 300, preexec=None, **extra: str):
    return subprocess.run(FABC + args, capture_output=True, text=True, timeout=timeout, cwd=tmp_path,
                          env=env(tmp_path, **extra), preexec_fn=preexec)


def no_traceback(proc) -> None:
    assert "Traceback" not in proc.stderr, proc.stderr


def scenario_file(tmp_path: Path, name: str = "s.toml", **edits: str) -> Path:
    """case_a.toml with ``key = value`` lines replaced (the first line that starts with the key)."""
    text = CASE_A
    for key, value in edits.items():
        text, n = re.subn(rf"(?m)^{re.escape(key)} = .*$", f"{key} = {value}", text, count=1)
        assert n == 1, key
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# --------------------------------------------------------------------------------------------------
# Signals: nothing half-written, nothing left running
# --------------------------------------------------------------------------------------------------


def start_paused(tmp_path: Path, function: str, args: list[str], seconds: float = 60):
    ready = tmp_path / "ready"
    proc = subprocess.Popen([*PAUSE, function, str(ready), str(seconds), "--", *args], cwd=tmp_path,
                            env=env(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 240
    while not ready.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the pause point was never reached"
        time.sleep(0.05)
    ready.unlink()
    return proc


@pytest.mark.parametrize("sig, code, word", [(signal.SIGINT, 130, "interrupted"),
                                             (signal.SIGTERM, 143, "terminated")])
def test_a_signal_between_the_two_writes_leaves_nothing(tmp_path, sig, code, word):
    out = tmp_path / "runs" / "a"
    # dumps_json makes metrics.json: timeseries.csv is already written (in the staging folder) at this point
    proc = start_paused(tmp_path, "toolkit.core.atomic:dumps_json",
                        ["simulate", "case_a", "--engine", "numpy", "--out", str(out)])
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert err.strip().splitlines()[-1] == f"{word}; nothing was written to {out}"
    assert "Traceback" not in err
    assert files_under(tmp_path / "runs") == set()


def test_an_interrupted_run_keeps_the_previous_one_whole(tmp_path):
    out = tmp_path / "a"
    first = run(["simulate", "case_a", "--engine", "numpy", "--controller", "bc", "--out", str(out)], tmp_path)
    assert first.returncode == 0, first.stderr
    before = {name: (out / name).read_bytes() for name in ("timeseries.csv", "metrics.json", "scenario.toml")}
    proc = start_paused(tmp_path, "toolkit.core.atomic:dumps_json",
                        ["simulate", "case_a", "--engine", "numpy", "--controller", "fabc", "--out", str(out)])
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert {name: (out / name).read_bytes() for name in before} == before
    assert files_under(out) == {"timeseries.csv", "metrics.json", "scenario.toml", ".fabc-output"}
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".fabc-stage-")]


def test_compare_writes_both_runs_or_neither(tmp_path):
    out = tmp_path / "cmp"
    # write_run_files is called once per run: pause at the second call is hard to target, so pause at the first
    # and interrupt; neither run may appear
    proc = start_paused(tmp_path, "toolkit.sim.results:write_run_files", ["compare", "case_a", "--out", str(out)])
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "nothing was written to" in err
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".fabc-stage-")]


def test_an_interrupt_during_the_commit_is_reported_after_the_outputs_are_whole(tmp_path, monkeypatch):
    from toolkit.core.atomic import InterruptedAfterWrite, Outputs

    real_move = Outputs._move_all

    def move_with_signal(self, stage):
        os.kill(os.getpid(), signal.SIGINT)  # held back until the outputs are in place
        real_move(self, stage)

    monkeypatch.setattr(Outputs, "_move_all", move_with_signal)
    outputs = Outputs(tmp_path, ["d/", "f.txt"])
    with pytest.raises(InterruptedAfterWrite) as info, outputs as stage:
        (stage / "d" / "x").write_text("x")
        (stage / "f.txt").write_text("f")
        outputs.commit()
    assert info.value.signum == signal.SIGINT
    assert (tmp_path / "d" / "x").read_text() == "x" and (tmp_path / "f.txt").read_text() == "f"
    assert files_under(tmp_path) == {"d", "d/x", "d/.fabc-output", "f.txt"}


def children_in_session(sid: int) -> list[int]:
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        # fields: state ppid pgrp session ...
        if int(fields[3]) == sid and fields[0] != "Z":
            pids.append(int(stat.parent.name))
    return pids


def kill_session(proc: subprocess.Popen) -> None:
    """Leave nothing of a test's command running, whatever the test's outcome (a failed test must not leak
    processes, or warnings about them, into the next)."""
    for pid in children_in_session(proc.pid):
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.communicate(timeout=10)


def wait_for(predicate, seconds: float = 30.0) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.1)
    return False


LOOP_PROOF = """
from toolkit.proof import Proof
pf = Proof("loops")
while True:
    pass
"""


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGKILL])
def test_proof_check_workers_end_with_their_parent(tmp_path, sig):
    for k in range(2):
        (tmp_path / f"loop{k}.py").write_text(LOOP_PROOF)
    proc = subprocess.Popen([*FABC, "check", str(tmp_path / "loop0.py"), str(tmp_path / "loop1.py"), "--jobs", "2",
                                    "--timeout", "600", "--no-write"], cwd=tmp_path, env=env(tmp_path),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        assert wait_for(lambda: len(children_in_session(proc.pid)) >= 3, 60), "the workers never started"
        proc.send_signal(sig)
        proc.communicate(timeout=60)
        assert proc.returncode == {signal.SIGTERM: 143, signal.SIGINT: 130, signal.SIGKILL: -9}[sig]
        assert wait_for(lambda: not children_in_session(proc.pid), 10), children_in_session(proc.pid)
    finally:
        kill_session(proc)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_sweep_workers_end_with_their_parent(tmp_path, sig):
    out = tmp_path / "sw"
    proc = subprocess.Popen([*FABC, "sweep", "case_a", "--runs", "20000", "--workers", "2", "--out", str(out)],
                            cwd=tmp_path, env=env(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        assert wait_for(lambda: len(children_in_session(proc.pid)) >= 3, 240), "the workers never started"
        time.sleep(1.0)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        if sig == signal.SIGTERM:
            assert proc.returncode == 143, err
            assert err.strip().splitlines()[-1] == f"terminated; nothing was written to {out}"
        assert wait_for(lambda: not children_in_session(proc.pid), 10), children_in_session(proc.pid)
    finally:
        kill_session(proc)
    assert not out.exists()
    if sig == signal.SIGTERM:
        assert not [p for p in tmp_path.iterdir() if p.name.startswith(".fabc-stage-")]


def test_a_stage_left_by_a_killed_run_is_removed_by_the_next(tmp_path):
    out = tmp_path / "a"
    proc = start_paused(tmp_path, "toolkit.core.atomic:dumps_json", ["simulate", "case_a", "--engine", "numpy",
                                                                 "--out", str(out)])
    proc.kill()
    proc.communicate(timeout=30)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".fabc-stage-")]
    again = run(["simulate", "case_a", "--engine", "numpy", "--out", str(out)], tmp_path)
    assert again.returncode == 0, again.stderr
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".fabc-stage-")]


# --------------------------------------------------------------------------------------------------
# Write failures: a full disk, as RLIMIT_FSIZE
# --------------------------------------------------------------------------------------------------


def limit_file_size(n_bytes: int):
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (n_bytes, n_bytes))
    return apply


def test_a_write_limit_gives_one_message_and_leaves_nothing(tmp_path):
    out = tmp_path / "a"
    proc = run(["simulate", "case_a", "--engine", "numpy", "--out", str(out)], tmp_path,
               preexec=limit_file_size(200_000))
    assert proc.returncode == cli.EXIT_WRITE, proc.stderr
    no_traceback(proc)
    assert "file too large" in proc.stderr and str(out) in proc.stderr
    assert ".tmp" not in proc.stderr and ".fabc-stage" not in proc.stderr
    assert files_under(tmp_path) == set()


def test_a_write_limit_on_a_report_keeps_the_old_report(tmp_path):
    run_dir = tmp_path / "r"
    assert run(["simulate", "case_a", "--engine", "numpy", "--out", str(run_dir)], tmp_path).returncode == 0
    report = tmp_path / "rep.html"
    report.write_text("old report")
    proc = run(["report", str(run_dir), "--out", str(report)], tmp_path, preexec=limit_file_size(50_000))
    assert proc.returncode == cli.EXIT_WRITE, proc.stderr
    no_traceback(proc)
    assert report.read_text() == "old report"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


# --------------------------------------------------------------------------------------------------
# Compilers that hang, fail or write garbage; a corrupt cache
# --------------------------------------------------------------------------------------------------


def fake_cc(tmp_path: Path, body: str) -> str:
    path = tmp_path / "fakecc"
    path.write_text("#!/bin/sh\n" + body + "\n")
    path.chmod(0o755)
    return str(path)


@pytest.mark.parametrize("body", ["sleep 600", "echo 'internal compiler error' >&2; exit 1",
                                  'for a; do case "$prev" in -o) printf garbage > "$a";; esac; prev=$a; done'])
def test_a_broken_compiler_falls_back_to_numpy_with_a_note(tmp_path, body):
    out = tmp_path / "a"
    proc = run(["simulate", "case_a", "--engine", "auto", "--out", str(out)], tmp_path,
               CC=fake_cc(tmp_path, body), FABC_CC_TIMEOUT="2")
    assert proc.returncode == 0, proc.stderr
    assert "note: numpy engine used" in proc.stderr
    no_traceback(proc)
    assert (out / "metrics.json").is_file()


def test_a_hanging_compiler_with_engine_compiled_is_a_tool_failure(tmp_path):
    proc = run(["simulate", "case_a", "--engine", "compiled", "--out", str(tmp_path / "a")], tmp_path,
               CC=fake_cc(tmp_path, "sleep 600"), FABC_CC_TIMEOUT="1")
    assert proc.returncode == cli.EXIT_TOOL, proc.stderr
    no_traceback(proc)
    assert "FABC_CC_TIMEOUT" in proc.stderr or "timed out" in proc.stderr
    assert not (tmp_path / "a").exists()


def test_codegen_with_a_failing_compiler_keeps_the_sources(tmp_path):
    out = tmp_path / "gen"
    proc = run(["codegen", "--controller", "bc", "--out", str(out)], tmp_path,
               CC=fake_cc(tmp_path, "echo 'boom' >&2; exit 1"))
    assert proc.returncode == cli.EXIT_TOOL, proc.stderr
    no_traceback(proc)
    assert {"bc_step.c", "bc_step.h", "bc_follower.c"} <= {p.name for p in out.iterdir()}


def test_without_a_compiler_simulate_and_codegen_share_one_exit_code(tmp_path):
    missing = str(tmp_path / "no-such-cc")
    sim = run(["simulate", "case_a", "--engine", "compiled", "--out", str(tmp_path / "a")], tmp_path, CC=missing)
    gen = run(["codegen", "--controller", "bc", "--out", str(tmp_path / "g")], tmp_path, CC=missing)
    assert sim.returncode == gen.returncode == cli.EXIT_TOOL, (sim.stderr, gen.stderr)
    no_traceback(sim), no_traceback(gen)


def test_a_corrupt_cached_library_is_rebuilt(tmp_path):
    first = run(["sweep", "case_a", "--runs", "4", "--workers", "1", "--out", str(tmp_path / "s1")], tmp_path)
    assert first.returncode == 0, first.stderr
    libs = list((tmp_path / "cache").rglob("*.so"))
    assert libs
    for lib in libs:
        lib.write_bytes(b"\x7fELF garbage" * 100)
    again = run(["sweep", "case_a", "--runs", "4", "--workers", "1", "--out", str(tmp_path / "s2")], tmp_path)
    assert again.returncode == 0, again.stderr
    no_traceback(again)
    assert (tmp_path / "s1" / "runs.csv").read_text() == (tmp_path / "s2" / "runs.csv").read_text()


# --------------------------------------------------------------------------------------------------
# Tampered run folders, untrusted report inputs
# --------------------------------------------------------------------------------------------------


def test_a_tampered_run_is_refused_by_the_report(tmp_path):
    run_dir = tmp_path / "r"
    assert run(["simulate", "case_a", "--engine", "numpy", "--out", str(run_dir)], tmp_path).returncode == 0
    csv = run_dir / "timeseries.csv"
    lines = csv.read_text().splitlines(keepends=True)
    lines[5] = lines[5].replace("1", "2", 1)
    csv.write_text("".join(lines))
    proc = run(["report", str(run_dir), "--out", str(tmp_path / "x.html")], tmp_path)
    assert proc.returncode == cli.EXIT_BAD_INPUT, proc.stderr
    no_traceback(proc)
    assert "timeseries.csv" in proc.stderr
    assert not (tmp_path / "x.html").exists()


def test_a_truncated_check_json_names_the_file(tmp_path):
    run_dir = tmp_path / "r"
    assert run(["simulate", "case_a", "--engine", "numpy", "--out", str(run_dir)], tmp_path).returncode == 0
    bad = tmp_path / "check.json"
    bad.write_text('{"ok": true, "claims": [')
    proc = run(["report", str(run_dir), "--check", str(bad), "--out", str(tmp_path / "x.html")], tmp_path)
    assert proc.returncode == cli.EXIT_BAD_INPUT
    assert str(bad) in proc.stderr and "line 1" in proc.stderr
    no_traceback(proc)


# --------------------------------------------------------------------------------------------------
# Bad input named before work starts
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("edits, needle", [
    ({"duration": "1e9"}, "simulation.duration"),
    ({"duration": "60.005"}, "whole multiple of controller.sample_time"),
    ({"l": '"300 + 1/(t - 1)"'}, "followers[0].l"),
    ({"alpha": '"asin(t/10)"'}, "followers[0].alpha"),
    ({"l": '"sqrt(1 - t) + 300"'}, "followers[0].l"),
    ({"c": "1e-310"}, "robot.c"),
    ({"wheel_radius": "1e308"}, "robot.wheel_radius"),
    ({"x0": "1e308"}, "leader.x0"),
    ({"k1": "1e300"}, "controller.k1"),
])
def test_bad_scenarios_are_named_before_any_work(tmp_path, edits, needle):
    path = scenario_file(tmp_path, **edits)
    out = tmp_path / "a"
    start = time.monotonic()
    proc = run(["simulate", str(path), "--out", str(out)], tmp_path)
    assert proc.returncode == cli.EXIT_BAD_INPUT, proc.stderr
    assert needle in proc.stderr and str(path) in proc.stderr
    no_traceback(proc)
    assert "RuntimeWarning" not in proc.stderr
    assert not out.exists()
    assert time.monotonic() - start < 60  # checked, not simulated


def test_the_horizon_check_names_the_first_bad_time(tmp_path):
    proc = run(["simulate", str(scenario_file(tmp_path, l='"300 + 1/(t - 1)"')), "--out", "x"], tmp_path)
    assert proc.returncode == cli.EXIT_BAD_INPUT
    assert "followers[0].l" in proc.stderr and "is inf at t = 1 s (the first such time)" in proc.stderr


def test_a_byte_order_mark_and_deep_nesting_are_named(tmp_path):
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + CASE_A.encode())
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 50000 + "]" * 50000 + "\n")
    for path, needle in ((bom, "byte-order mark"), (deep, "nested too deeply")):
        proc = run(["simulate", str(path), "--out", "x"], tmp_path)
        assert proc.returncode == cli.EXIT_BAD_INPUT and needle in proc.stderr, proc.stderr
        no_traceback(proc)


@pytest.mark.parametrize("args, needle", [
    (["sweep", "case_a", "--runs", "3", "--seed", "-1", "--out", "s"], "--seed"),
    (["sweep", "case_a", "--runs", "0", "--out", "s"], "--runs"),
    (["sweep", "case_a", "--runs", "3", "--workers", "0", "--out", "s"], "--workers"),
    (["simulate", "case_a", "--out", ""], "--out"),
    (["report", "r", "--out", ""], "--out"),
    (["reproduce", "--out-dir", ""], "--out-dir"),
])
def test_bad_options_name_the_option(tmp_path, args, needle):
    proc = run(args, tmp_path)
    assert proc.returncode == cli.EXIT_BAD_INPUT
    assert needle in proc.stderr
    no_traceback(proc)
    assert files_under(tmp_path) == set()


def test_an_output_place_that_is_a_file_is_refused_before_the_simulation(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("mine")
    for out in (blocker, blocker / "run"):
        proc = run(["simulate", "case_b", "--engine", "numpy", "--out", str(out)], tmp_path)
        assert proc.returncode == cli.EXIT_BAD_INPUT, proc.stderr
        assert "is a file" in proc.stderr
    assert blocker.read_text() == "mine"


def test_a_folder_fabc_did_not_write_is_never_replaced(tmp_path):
    mine = tmp_path / "thesis"
    mine.mkdir()
    (mine / "chapter1.tex").write_text("precious")
    proc = run(["simulate", "case_a", "--engine", "numpy", "--out", str(mine)], tmp_path)
    assert proc.returncode == cli.EXIT_BAD_INPUT
    assert "was not written by fabc" in proc.stderr
    assert files_under(mine) == {"chapter1.tex"}


def test_a_run_folder_is_replaced_whole(tmp_path):
    out = tmp_path / "a"
    assert run(["simulate", "case_a", "--engine", "numpy", "--out", str(out)], tmp_path).returncode == 0
    (out / "stale.csv").write_text("from an older run")  # a run folder holds only what the last run wrote
    assert run(["simulate", "case_a", "--engine", "numpy", "--controller", "fabc", "--out", str(out)],
               tmp_path).returncode == 0
    assert files_under(out) == {"timeseries.csv", "metrics.json", "scenario.toml", ".fabc-output"}
    assert '"controller": "fabc"' in (out / "metrics.json").read_text()


# --------------------------------------------------------------------------------------------------
# Proof files that exit, loop or crash
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("body, needle", [
    ("import os\nos._exit(3)", "exited with code 3"),
    ("while True:\n    pass", "timed out after 2 s"),
    ("import os, signal\nos.kill(os.getpid(), signal.SIGSEGV)", "SIGSEGV"),
    ("import sys\nsys.exit(0)", "called sys.exit(0)"),
])
def test_proof_files_that_exit_loop_or_crash(tmp_path, body, needle):
    path = tmp_path / "bad_proof.py"
    path.write_text("from toolkit.proof import Proof\npf = Proof('p')\n" + body + "\n")
    proc = run(["check", str(path), "--timeout", "2"], tmp_path)
    assert proc.returncode == cli.EXIT_CHECK_FAILED, proc.stderr + proc.stdout
    assert needle in " ".join((proc.stdout + proc.stderr).split())  # rich wraps long lines
    no_traceback(proc)
    assert files_under(tmp_path) - {"cache"} == {"bad_proof.py"}


# --------------------------------------------------------------------------------------------------
# One exit-code table
# --------------------------------------------------------------------------------------------------


def test_the_documented_exit_code_table_is_the_cli_s():
    page = (ROOT / "docs" / "faults.md").read_text(encoding="utf-8")
    section = page[page.index("## Exit codes"):]
    end = section.find("\n## ", 5)  # the next section, if the table is not the page's last
    section = section if end < 0 else section[:end]
    rows = dict(re.findall(r"^\| *(\d+) *\| *([^|]+?) *\|", section, flags=re.M))
    assert {int(k) for k in rows} == {cli.EXIT_OK, cli.EXIT_CHECK_FAILED, cli.EXIT_BAD_INPUT, cli.EXIT_TOOL,
                                      cli.EXIT_RUN_FAILED, cli.EXIT_WRITE, cli.EXIT_SIGINT, cli.EXIT_SIGTERM,
                                      128 + signal.SIGHUP}


# --------------------------------------------------------------------------------------------------
# From the adversarial review: each of these once broke a promise
# --------------------------------------------------------------------------------------------------


def test_a_folder_with_files_named_like_fabc_s_is_still_not_replaced(tmp_path):
    exps = tmp_path / "exps"
    (exps / "exp1").mkdir(parents=True)
    (exps / "exp2").mkdir()
    (exps / "notes").mkdir()
    (exps / "exp1" / "metrics.json").write_text('{"acc": 0.9}')
    (exps / "exp2" / "runs.csv").write_text("a,b\n")
    before = files_under(exps)
    proc = run(["simulate", "case_a", "--engine", "numpy", "--out", str(exps)], tmp_path)
    assert proc.returncode == cli.EXIT_BAD_INPUT and "was not written by fabc" in proc.stderr
    assert files_under(exps) == before


@pytest.mark.parametrize("out", [".", "..", "/"])
def test_the_current_folder_its_parents_and_the_root_are_never_an_output_folder(tmp_path, out):
    work = tmp_path / "x" / "y"
    work.mkdir(parents=True)
    proc = subprocess.run([*FABC, "simulate", "case_a", "--engine", "numpy", "--out", out], capture_output=True,
                          text=True, cwd=work, env=env(tmp_path), timeout=120)
    assert proc.returncode == cli.EXIT_BAD_INPUT, proc.stderr
    assert "--out" in proc.stderr
    no_traceback(proc)
    assert work.is_dir() and files_under(tmp_path / "x") == {"y"}


def test_a_mount_point_is_refused_before_any_work(tmp_path, monkeypatch):
    from toolkit.core import atomic

    target = tmp_path / "volume"
    target.mkdir()
    monkeypatch.setattr(atomic.os.path, "ismount", lambda p: Path(p) == target.resolve())
    with pytest.raises(atomic.OutputPlaceError, match="is a mount point"):
        atomic.Outputs(tmp_path, ["volume/"])


@pytest.mark.parametrize("kind", ["fifo", "symlink"])
def test_the_report_reads_only_regular_files_of_the_run(tmp_path, kind):
    run_dir = tmp_path / "r"
    assert run(["simulate", "case_a", "--engine", "numpy", "--out", str(run_dir)], tmp_path).returncode == 0
    target = run_dir / "metrics.json"
    target.unlink()
    if kind == "fifo":
        os.mkfifo(target)
    else:
        target.symlink_to("/dev/zero")
    proc = run(["report", str(run_dir), "--out", str(tmp_path / "x.html")], tmp_path, timeout=60)
    assert proc.returncode == cli.EXIT_BAD_INPUT, proc.stderr
    assert "metrics.json" in proc.stderr
    no_traceback(proc)
    assert not (tmp_path / "x.html").exists()


def test_a_stage_of_a_live_process_is_never_swept(tmp_path):
    from toolkit.core.atomic import STAGE_PREFIX, Outputs

    outputs = Outputs(tmp_path, ["d/"])
    with outputs as stage:
        # another process (it could be in another PID namespace) sweeps the folder: the lock says we are alive
        sweep = subprocess.run([PY, "-c", "import sys; from pathlib import Path; from toolkit.core.atomic import "
                                "_sweep_stale_stages as s; s(Path(sys.argv[1]))", str(tmp_path)], timeout=60)
        assert sweep.returncode == 0 and stage.is_dir()
    dead = tmp_path / f"{STAGE_PREFIX}999999-abc"
    dead.mkdir()
    (dead / ".lock").write_text("")
    with Outputs(tmp_path, ["e/"]):
        assert not dead.exists()


def test_a_sweep_between_a_stage_s_lock_open_and_its_flock_does_not_take_the_stage(tmp_path, monkeypatch):
    """Another command sweeps the folder after this one opened its stage's lock file and before it locked it (the
    lock is free then, so the sweep took it and removed the stage: two fabc simulate to one --out failed with "No such
    file or directory" under load).  The stage is made again; the outputs are whole."""
    import fcntl

    from toolkit.core import atomic

    real = fcntl.flock
    swept = []

    def flock(fd, op):
        if op == fcntl.LOCK_EX and not swept:  # the stage's own, blocking lock: first let "another command" sweep
            swept.append(True)
            atomic._sweep_stale_stages(tmp_path)  # a fresh descriptor of the same file: its LOCK_NB succeeds
        return real(fd, op)

    monkeypatch.setattr(fcntl, "flock", flock)
    outputs = atomic.Outputs(tmp_path, ["d/"])
    with outputs as stage:
        assert (stage / "d").is_dir()
        (stage / "d" / "f.txt").write_text("whole")
        outputs.commit()
        stage_outputs = stage
    assert swept
    assert not stage_outputs.exists()
    assert (tmp_path / "d" / "f.txt").read_text() == "whole"


def test_a_leader_that_turns_too_often_is_refused_before_the_integration(tmp_path):
    path = scenario_file(tmp_path, duration="1000000.0", sample_time="100000.0", omega="1.0")
    proc = run(["simulate", str(path), "--engine", "numpy", "--out", "o"], tmp_path, timeout=60)
    assert proc.returncode == cli.EXIT_BAD_INPUT, proc.stderr
    assert "leader.omega" in proc.stderr and "turns" in proc.stderr


def test_an_expression_too_large_is_named(tmp_path):
    proc = run(["simulate", str(scenario_file(tmp_path, v="1e300")), "--out", "o"], tmp_path)
    assert proc.returncode == cli.EXIT_BAD_INPUT and "leader.v" in proc.stderr
    assert "Warning" not in proc.stderr


def test_integers_too_long_to_convert_are_named(tmp_path):
    path = scenario_file(tmp_path, seed="1" * 5000)
    proc = run(["simulate", str(path), "--out", "o"], tmp_path)
    assert proc.returncode == cli.EXIT_BAD_INPUT and str(path) in proc.stderr
    no_traceback(proc)
    check = tmp_path / "check.json"
    check.write_text('{"ok": ' + "1" * 5000 + ', "claims": [], "errata": []}')
    proc = run(["report", "r", "--check", str(check), "--out", "x.html"], tmp_path)
    assert proc.returncode == cli.EXIT_BAD_INPUT and str(check) in proc.stderr
    no_traceback(proc)


def test_a_huge_sweep_is_refused_before_drawing(tmp_path):
    proc = run(["sweep", "case_a", "--runs", "100000000", "--out", "s"], tmp_path)
    assert proc.returncode == cli.EXIT_BAD_INPUT and "--runs must be a whole number from 1 to" in proc.stderr
    no_traceback(proc)
    assert not (tmp_path / "s").exists()


def test_sighup_is_a_clean_stop(tmp_path):
    out = tmp_path / "a"
    proc = start_paused(tmp_path, "toolkit.core.atomic:dumps_json", ["simulate", "case_a", "--engine", "numpy",
                                                                 "--out", str(out)])
    proc.send_signal(signal.SIGHUP)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGHUP, err
    assert err.strip().splitlines()[-1] == f"hung up; nothing was written to {out}"
    assert files_under(tmp_path) == set()


def test_a_write_limit_during_code_generation_is_a_write_failure(tmp_path):
    proc = run(["codegen", "--controller", "fabc", "--out", str(tmp_path / "cg")], tmp_path,
               preexec=limit_file_size(20_000))  # below the 32 kB of fabc_step.c
    assert proc.returncode == cli.EXIT_WRITE, proc.stderr
    no_traceback(proc)
    assert not (tmp_path / "cg").exists()


def test_codegen_with_a_failing_compiler_leaves_no_binaries_of_an_earlier_build(tmp_path):
    out = tmp_path / "gen"
    assert run(["codegen", "--controller", "bc", "--out", str(out)], tmp_path).returncode == 0
    assert (out / "libbc_step.so").exists()
    proc = run(["codegen", "--controller", "bc", "--out", str(out)], tmp_path,
               CC=fake_cc(tmp_path, "echo 'boom' >&2; exit 1"))
    assert proc.returncode == cli.EXIT_TOOL
    assert ".fabc-stage" not in proc.stderr
    assert files_under(out) == {"bc_step.c", "bc_step.h", "bc_step_main.c", "bc_follower.c", "bc_follower.h",
                                "bc_follower_demo.c", ".fabc-output"}


# --------------------------------------------------------------------------------------------------
# From the second review
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["fifo", "/dev/zero", "folder"])
def test_a_scenario_or_check_file_that_is_not_a_regular_file_is_refused_at_once(tmp_path, kind):
    if kind == "fifo":
        path = tmp_path / "f.toml"
        os.mkfifo(path)
    elif kind == "folder":
        path = tmp_path / "d.toml"
        path.mkdir()
    else:
        path = Path(kind)
    sim = run(["simulate", str(path), "--out", "o"], tmp_path, timeout=30)
    assert sim.returncode == cli.EXIT_BAD_INPUT and str(path) in sim.stderr, sim.stderr
    no_traceback(sim)
    rep = run(["report", "r", "--check", str(path), "--out", "x.html"], tmp_path, timeout=30)
    assert rep.returncode == cli.EXIT_BAD_INPUT and str(path) in rep.stderr, rep.stderr
    no_traceback(rep)


@pytest.fixture(scope="module")
def case_a_run(tmp_path_factory) -> Path:
    """One numpy run of case A, shared by the tests that only read it."""
    where = tmp_path_factory.mktemp("case_a_run")
    assert run(["simulate", "case_a", "--engine", "numpy", "--out", str(where / "r")], where).returncode == 0
    return where / "r"


@pytest.mark.parametrize("doc, needle", [
    ('{"ok": true, "claims": {"a": 1}, "errata": []}', "claims must be a list"),
    ('{"ok": true, "claims": [1], "errata": []}', "claims[0] must be an object"),
    ('{"ok": true, "claims": [{"id": "x"}], "errata": []}', "claims[0] has no label"),
    ('{"ok": "yes", "claims": [], "errata": []}', "ok must be true or false"),
    ('{"ok": true, "claims": [], "errata": null}', "errata must be a list"),
])
def test_a_check_json_of_the_wrong_shape_is_named(tmp_path, doc, needle, case_a_run):
    run_dir = case_a_run
    check = tmp_path / "c.json"
    check.write_text(doc)
    proc = run(["report", str(run_dir), "--check", str(check), "--out", str(tmp_path / "x.html")], tmp_path)
    assert proc.returncode == cli.EXIT_BAD_INPUT and needle in proc.stderr, proc.stderr
    no_traceback(proc)
    assert not (tmp_path / "x.html").exists()


def test_what_a_proof_file_forks_does_not_outlive_the_check(tmp_path):
    marker = tmp_path / "child_alive"
    proof = tmp_path / "fork.py"
    proof.write_text(
        "import os, time\nfrom toolkit.proof import Proof\nimport sympy as sp\nx = sp.Symbol('x', real=True)\n"
        "pf = Proof('p')\npf.states(x)\npf.identity('t', x + x, 2 * x)\n"
        f"if os.fork() == 0:\n    time.sleep(4)\n    open({str(marker)!r}, 'w').write('yes')\n    os._exit(0)\n")
    proc = run(["check", str(proof), "--no-write", "--timeout", "30"], tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    time.sleep(6)
    assert not marker.exists()


def test_a_sweep_of_a_scenario_it_cannot_model_is_refused_before_work(tmp_path):
    path = scenario_file(tmp_path, "noisy.toml", pose_noise_std="1.0")
    proc = run(["sweep", str(path), "--runs", "3", "--out", "s"], tmp_path)
    assert proc.returncode == cli.EXIT_BAD_INPUT and "fabc sweep runs the compiled path only" in proc.stderr
    assert "--engine numpy" not in proc.stderr.split("or simulate")[0]


def test_a_closed_standard_output_is_an_error_not_a_silent_success(tmp_path):
    proc = subprocess.run([*FABC, "check", "--no-write", "--json", str(ROOT / "derivations" / "kanayama_1990.py")],
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                          env=env(tmp_path), timeout=120, preexec_fn=lambda: os.close(1))
    assert proc.returncode == cli.EXIT_WRITE
    assert "standard output is closed" in proc.stderr
