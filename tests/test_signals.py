"""Stop signals to the whole process group, and the places and sizes a command is given (issue 32, items 4, 10).

A terminal's Ctrl-C goes to every process of its foreground group.  Each long command is started here in a session
of its own (``start_new_session=True``), brought to a phase (early, while its workers run, while one of its forks
runs the after-fork hooks, while a compiler or a PDF browser runs), and the group is sent SIGINT (``os.killpg``).
Then it must end within :data:`LIMIT_S` seconds with exit 130, print one line on standard error after the signal,
leave no process of its session and none of the programs it started running, and have written nothing.

The phases are reached by the fault drivers (``tests/fault_drivers``): ``pause_before`` (a pause before a toolkit
function, in the main process or, for a function a worker runs, in the workers), ``pause_in_fork`` (a pause inside
the parent's after-fork hook of one fork, where CPython drops the exception a signal handler raises),
``pause_in_import`` (while ``toolkit.cli`` imports Rich, before ``main``), and fake programs on the command's way
(a compiler as ``$CC``, a browser as ``chromium`` on ``PATH``) that ignore SIGINT and SIGTERM, start a child (one
that leaves their session, for the browser, holding its pipes) and record their pids.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import re
import resource
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from toolkit import cli

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="process groups and /proc: Linux")

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
FABC = [PY, "-m", "toolkit.cli"]
DRIVERS = ROOT / "tests" / "fault_drivers"
CASE_A = (ROOT / "toolkit" / "scenarios" / "case_a.toml").read_text(encoding="utf-8")

#: Seconds from the signal to the command's exit.
LIMIT_S = 5.0


# ----------------------------------------------------------------------------------------------------- helpers


def _stat(pid: int) -> list[str] | None:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None


def alive(pid: int) -> bool:
    """Whether ``pid`` is a process that is not a zombie."""
    fields = _stat(pid)
    return fields is not None and fields[0] != "Z"


def in_session(sid: int) -> list[int]:
    """The living processes of session ``sid``."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            fields = _stat(int(entry.name))
            if fields is not None and fields[0] != "Z" and int(fields[3]) == sid:
                out.append(int(entry.name))
    return out


def files_under(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")} if folder.exists() else set()


def short_scenario(folder: Path, seconds: float = 3.0, name: str = "short.toml") -> Path:
    """case_a.toml with a ``duration`` of ``seconds``: the same loop, fewer samples."""
    text, n = re.subn(r"(?m)^duration = .*$", f"duration = {seconds}", CASE_A, count=1)
    assert n == 1
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


@dataclass
class Stopped:
    """How a command ended after the signal."""

    code: int | None
    seconds: float
    after: list[str]  # the lines it wrote on standard error after the signal
    left: list[int]  # processes of its session still running after it ended
    escaped: list[int]  # processes the fake programs started that still run

    def check(self, line: str, code: int = cli.EXIT_SIGINT) -> None:
        assert self.code == code, (self.code, self.after)
        assert self.seconds < LIMIT_S, (self.seconds, self.after)
        assert self.after == [line], self.after
        assert not self.left, self.left
        assert not self.escaped, self.escaped


class Command:
    """A fabc command in a session of its own, with its standard error in a file, its outputs in ``work/`` and its
    own compile cache; :meth:`stop` sends a signal to its whole group and measures what follows."""

    def __init__(self, tmp_path: Path) -> None:
        self.tmp = tmp_path
        self.work = tmp_path / "work"
        self.work.mkdir(exist_ok=True)
        self.ready = tmp_path / "ready"
        self.pids = tmp_path / "pids"  # the fake programs append their pids here
        self.env = {**os.environ, "FABC_CACHE_DIR": str(tmp_path / "cache"), "FABC_TEST_READY": str(self.ready),
                    "FABC_TEST_PIDS": str(self.pids), "COLUMNS": "200"}
        self.proc: subprocess.Popen | None = None
        self.before: set[str] = set()

    # -- how it is started -----------------------------------------------------------------------------------
    def start(self, argv: list[str], *, driver: list[str] | None = None) -> Command:
        self.before = files_under(self.work)
        self.err = (self.tmp / "stderr").open("wb")
        self.proc = subprocess.Popen([*(driver or FABC), *argv], cwd=self.work, env=self.env,
                                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=self.err,
                                     start_new_session=True)
        return self

    def paused(self, function: str, argv: list[str], seconds: float = 60) -> Command:
        """Start with a pause before ``function`` (MODULE:FUNCTION), in whichever process calls it first."""
        return self.start(argv, driver=[PY, str(DRIVERS / "pause_before.py"), function, str(self.ready),
                                        str(seconds), "--"])

    def in_fork(self, function: str, argv: list[str], seconds: float = 2) -> Command:
        """Start with a pause in the after-fork hook of the first fork made under ``function``."""
        return self.start(argv, driver=[PY, str(DRIVERS / "pause_in_fork.py"), function, str(self.ready),
                                        str(seconds), "--"])

    def in_import(self, module: str, argv: list[str], seconds: float = 30) -> Command:
        return self.start(argv, driver=[PY, str(DRIVERS / "pause_in_import.py"), module, str(self.ready),
                                        str(seconds), "--"])

    def fake(self, name: str, body: str) -> str:
        """A shell script ``name`` in ``bin/`` (put first on PATH); returns its path."""
        folder = self.tmp / "bin"
        folder.mkdir(exist_ok=True)
        path = folder / name
        path.write_text("#!/bin/sh\n" + body + "\n")
        path.chmod(0o755)
        self.env["PATH"] = f"{folder}{os.pathsep}{self.env['PATH']}"
        return str(path)

    def hanging_compiler(self, only: str = "*") -> None:
        """$CC: a compiler that ignores SIGINT and SIGTERM and whose child (as gcc's cc1) runs on; ``only``: a shell
        pattern of its arguments for which it hangs (it runs ``cc`` for the others)."""
        self.env["CC"] = self.fake("hangcc", f'case "$*" in\n  {only}) ;;\n  *) exec cc "$@" ;;\nesac\n'
                                   + HANGING_PROGRAM)

    def hanging_browser(self) -> None:
        """``chromium`` on PATH: ignores SIGINT and SIGTERM; its child left the session (as Chromium's crash
        handler does) and holds its standard output and error."""
        self.fake("chromium", HANGING_BROWSER)

    # -- the phase, the signal, the end ------------------------------------------------------------------------
    def wait_ready(self, seconds: float = 240) -> None:
        deadline = time.monotonic() + seconds
        assert self.proc is not None
        while not self.ready.exists():
            assert self.proc.poll() is None, (self.proc.returncode, self.stderr())
            assert time.monotonic() < deadline, f"the phase was never reached: {self.stderr()}"
            time.sleep(0.02)
        time.sleep(0.1)  # the paused process is now inside its pause

    def wait_for(self, predicate, seconds: float = 120) -> None:
        deadline = time.monotonic() + seconds
        assert self.proc is not None
        while not predicate():
            assert self.proc.poll() is None, (self.proc.returncode, self.stderr())
            assert time.monotonic() < deadline, f"the phase was never reached: {self.stderr()}"
            time.sleep(0.05)

    def stderr(self) -> str:
        return (self.tmp / "stderr").read_bytes().decode("utf-8", "replace")

    def stop(self, sig: int = signal.SIGINT) -> Stopped:
        assert self.proc is not None
        self.err.flush()
        size = (self.tmp / "stderr").stat().st_size
        started = time.monotonic()
        os.killpg(self.proc.pid, sig)
        try:
            code: int | None = self.proc.wait(LIMIT_S + 25)
        except subprocess.TimeoutExpired:
            code = None
        seconds = time.monotonic() - started
        deadline = time.monotonic() + 1.0  # killed processes need a moment to leave /proc
        while in_session(self.proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        text = (self.tmp / "stderr").read_bytes()[size:].decode("utf-8", "replace")
        recorded = [int(p) for p in self.pids.read_text().split()] if self.pids.exists() else []
        return Stopped(code, seconds, [ln for ln in text.splitlines() if ln.strip()],
                       in_session(self.proc.pid), [p for p in recorded if alive(p)])

    def written(self) -> set[str]:
        """What the command left in ``work/`` that was not there before it started."""
        return files_under(self.work) - self.before

    def close(self) -> None:
        """Leave nothing running, whatever the test's outcome."""
        if self.proc is not None:
            for pid in in_session(self.proc.pid):
                with contextlib.suppress(OSError):
                    os.kill(pid, signal.SIGKILL)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(10)
        if self.pids.exists():
            for pid in self.pids.read_text().split():
                with contextlib.suppress(OSError, ValueError):
                    os.kill(int(pid), signal.SIGKILL)
        with contextlib.suppress(AttributeError):
            self.err.close()


HANGING_PROGRAM = """trap '' INT TERM
sleep 600 &
echo $$ $! >> "$FABC_TEST_PIDS"
touch "$FABC_TEST_READY"
wait"""

HANGING_BROWSER = """trap '' INT TERM
setsid sleep 600 &
echo $$ $! >> "$FABC_TEST_PIDS"
touch "$FABC_TEST_READY"
wait"""


@pytest.fixture
def command(tmp_path) -> Iterator[Command]:
    cmd = Command(tmp_path)
    try:
        yield cmd
    finally:
        cmd.close()


def nothing_written(out: str) -> str:
    return f"interrupted; nothing was written to {out}"


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    """One numpy run of a short case A, for the report."""
    where = tmp_path_factory.mktemp("run")
    proc = subprocess.run([*FABC, "simulate", str(short_scenario(where)), "--engine", "numpy", "--out",
                           str(where / "r")], cwd=where, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "FABC_CACHE_DIR": str(where / "cache")})
    assert proc.returncode == 0, proc.stderr
    return where / "r"


# -------------------------------------------------------------------------- Ctrl-C to the group, phase by phase


EARLY = "toolkit.core.versions:check_versions"  # the first thing main does for every command


@pytest.mark.parametrize("argv, out", [
    (["simulate", "case_a", "--out", "a"], "a"),
    (["sweep", "case_a", "--runs", "10", "--out", "s"], "s"),
    (["compare", "case_a", "--out", "c"], "c"),
    (["codegen", "--controller", "bc", "--out", "g"], "g"),
    (["reproduce", "--out-dir", "rep"], "rep"),
    (["benchmark", "--out", "bm"], "bm"),
    (["tune", "case_a", "--objective", "peak_wheel_rad_s", "--out", "t"], "t"),
    (["fuzzy", "convert", "in.toml", "out.fis"], "out.fis"),
    (["check", "--no-write"], None),
    (["bench", "--runs", "10"], None),
], ids=lambda v: v[0] if isinstance(v, list) else None)
def test_ctrl_c_early(command, argv, out):
    command.paused(EARLY, argv).wait_ready()
    stopped = command.stop()
    stopped.check(nothing_written(out) if out else "interrupted; stopped")
    assert command.written() == set()


def test_ctrl_c_while_the_cli_starts(command):
    """Before ``main`` runs (the console script imports toolkit.cli, which imports Rich): a traceback and the
    process killed by SIGINT, before; one line and exit 130 now."""
    command.in_import("rich.console", ["simulate", "case_a", "--out", "a"]).wait_ready()
    command.stop().check("interrupted")
    assert command.written() == set()


LOOP_PROOF = """
from pathlib import Path
import os
from toolkit.proof import Proof
pf = Proof("loops")
Path(os.environ["FABC_TEST_READY"]).write_text("ready")
while True:
    pass
"""


def test_ctrl_c_while_proof_files_run(command):
    for k in range(2):
        (command.work / f"loop{k}.py").write_text(LOOP_PROOF)
    command.start(["check", "loop0.py", "loop1.py", "--jobs", "2", "--timeout", "600"]).wait_ready()
    command.stop().check("interrupted; nothing was written to the derivations' Markdown")
    assert command.written() == set()


SMALL_PROOF = """
from toolkit.proof import Proof
pf = Proof("small")
x, = pf.states("x")
pf.identity("a square", (x + 1) ** 2, x**2 + 2 * x + 1)
"""


def test_ctrl_c_while_check_forks_a_proof_file(command):
    (command.work / "small.py").write_text(SMALL_PROOF)
    command.in_fork("run_files", ["check", "small.py", "--no-write"]).wait_ready()
    command.stop().check("interrupted; stopped")


@pytest.mark.parametrize("sig, code, word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143,
                                                                                     "terminated")])
def test_a_signal_while_sweep_workers_run(command, sig, code, word):
    """A long sweep (20 000 runs) stopped while its workers run: 130 or 143, no worker left, nothing written."""
    command.paused("toolkit.sim.sweep:run_chunk", ["sweep", "case_a", "--runs", "20000", "--workers", "2",
                                              "--out", "s"]).wait_ready()
    command.wait_for(lambda: len(in_session(command.proc.pid)) >= 3)  # both workers are there
    command.stop(sig).check(f"{word}; nothing was written to s", code)
    assert command.written() == set()


@pytest.mark.parametrize("function, argv, out", [
    ("submit", ["sweep", "SHORT", "--runs", "600", "--workers", "2", "--out", "s"], "s"),
    ("submit", ["benchmark", "--controllers", "bc,fabc", "--scenarios", "case_a", "--no-pdf", "--no-tune", "--out",
                "bm"], "bm"),
    ("submit", ["tune", "SHORT", "--objective", "peak_wheel_rad_s", "--budget", "20", "--popsize", "2",
                "--out", "t"], "t"),
    ("_run_compiler", ["simulate", "case_a", "--engine", "compiled", "--out", "a"], "a"),
    ("_check_process", ["reproduce", "--out-dir", "rep"], "rep"),
    ("measure_ns_per_call", ["bench", "--runs", "10"], None),
], ids=["sweep-pool", "benchmark-pool", "tune-pool", "simulate-compiler", "reproduce-check", "bench-harness"])
def test_ctrl_c_while_a_fork_runs_its_hooks(command, function, argv, out):
    """The signal arrives while the main process forks (a pool's workers, a compiler, the check of reproduce, the
    benchmark harness): its handler ran inside the fork's hook, where the exception was dropped, and the command went
    on to the end (or for ever); now the fork is made with the stop signals blocked."""
    argv = [str(short_scenario(command.work)) if a == "SHORT" else a for a in argv]
    command.before = files_under(command.work)
    command.in_fork(function, argv).wait_ready()
    command.stop().check(nothing_written(out) if out else "interrupted; stopped")
    assert command.written() == set()


@pytest.mark.parametrize("argv, out", [
    (["simulate", "case_a", "--engine", "compiled", "--out", "a"], "a"),
    (["sweep", "case_a", "--runs", "10", "--workers", "1", "--out", "s"], "s"),
    (["codegen", "--controller", "bc", "--out", "g"], "g"),
    (["bench", "--runs", "10"], None),
    (["tune", "case_a", "--objective", "peak_wheel_rad_s", "--optimiser", "ipopt", "--budget", "3", "--horizon",
      "1", "--workers", "1", "--out", "t"], "t"),
], ids=["simulate", "sweep", "codegen", "bench-harness", "tune-ipopt-jit"])
def test_ctrl_c_while_a_compiler_runs(command, argv, out):
    """A compiler that ignores SIGINT and SIGTERM, with a child of its own: the command stops it and its child.
    (bench compiled its harness in the group and left the compiler's child running; tune's IPOPT compiled through
    CasADi's system(), which ignores SIGINT in the caller: the Ctrl-C was lost and the command hung.)"""
    command.hanging_compiler("*jit_tmp*|*tune_ipopt_nlp*" if "ipopt" in argv else "*")
    command.start(argv).wait_ready()
    command.stop().check(nothing_written(out) if out else "interrupted; stopped")
    assert command.written() == set()


def test_ctrl_c_while_the_report_prints_its_pdf(command, run_folder):
    """Chromium that ignores SIGINT and SIGTERM and whose helper left its session holding its pipes: the report
    waited for ever for the pipes to close."""
    command.hanging_browser()
    command.start(["report", str(run_folder), "--out", "rep.pdf", "--pdf-engine", "chromium"]).wait_ready()
    command.stop().check(nothing_written("rep.pdf"))
    assert command.written() == set()


def test_ctrl_c_while_benchmark_workers_run(command):
    command.paused("toolkit.benchmark.suite:_cell_job", ["benchmark", "--controllers", "bc,fabc", "--scenarios",
                                                   "case_a", "--no-pdf", "--no-tune", "--out", "bm"]).wait_ready()
    command.stop().check(nothing_written("bm"))
    assert command.written() == set()


def test_ctrl_c_while_tune_workers_run(command):
    short = short_scenario(command.work)
    command.before = files_under(command.work)
    command.paused("toolkit.analysis.tune:_chunk_scores",
                   ["tune", str(short), "--objective", "peak_wheel_rad_s", "--budget",
                                                 "20", "--popsize", "2", "--out", "t"]).wait_ready()
    command.stop().check(nothing_written("t"))
    assert command.written() == set()


def test_ctrl_c_while_reproduce_checks_the_proof(command):
    """The main process is busy and the proof check runs in its child (with its workers and judges): all stop."""
    command.paused("toolkit.cli.check:_reproduce_steps", ["reproduce", "--out-dir", "rep"]).wait_ready()
    command.wait_for(lambda: len(in_session(command.proc.pid)) >= 3)  # the check and its processes run
    command.stop().check(nothing_written("rep"))
    assert command.written() == set()


def test_a_signal_held_during_the_commit_ends_the_command_after_it(command):
    """A signal that arrives while the outputs are moved into place (signals_held) is acted on right after: exit
    130 with the one line saying the outputs are whole."""
    command.paused("toolkit.core.atomic:_fsync_dir", ["simulate", "case_a", "--engine", "numpy", "--out", "a"],
                   seconds=1).wait_ready()
    command.stop().check("interrupted after the outputs were written in full: a")
    assert {"a/metrics.json", "a/timeseries.csv", "a/scenario.toml", "a/.fabc-output"} <= command.written()
    assert not [p for p in command.written() if ".fabc-stage" in p]


# ---------------------------------------------------------------------------------- two commands at one place


def test_two_simulations_to_one_folder(tmp_path):
    """Both run at once and commit at about the same time: each exits 0 or is refused clearly, and the folder is
    one run, whole (the report's reader validates every hash and recomputes the metrics from the time series)."""
    from toolkit.report import load_inputs

    env = {**os.environ, "FABC_CACHE_DIR": str(tmp_path / "cache")}
    out = tmp_path / "a"
    short = short_scenario(tmp_path)
    for _ in range(3):
        procs = [subprocess.Popen([PY, str(DRIVERS / "pause_before.py"), "toolkit.core.atomic:dumps_json",
                                   str(tmp_path / f"ready{k}"), "0.5", "--", "simulate", str(short), "--engine",
                                   "numpy", "--controller", kind, "--out", str(out)], cwd=tmp_path, env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for k, kind in enumerate(("bc", "fabc"))]
        results = [p.communicate(timeout=300) for p in procs]
        for p, (_, err) in zip(procs, results, strict=True):
            assert p.returncode in (0, cli.EXIT_BAD_INPUT), err
            assert "Traceback" not in err, err
            if p.returncode:
                assert str(out) in err and len(err.strip().splitlines()) == 1, err
        assert any(p.returncode == 0 for p in procs)
        assert files_under(out) == {"timeseries.csv", "metrics.json", "scenario.toml", ".fabc-output"}
        load_inputs([out], None, "two at once")  # raises if the folder is not one whole run
        assert not [p for p in tmp_path.iterdir() if p.name.startswith(".fabc-stage")]


def test_two_checks_at_once(tmp_path):
    """Two fabc check of the same files at once: both exit 0, each Markdown document is whole (the same bytes a
    single check writes), no temporary file is left."""
    for k in range(3):
        (tmp_path / f"small{k}.py").write_text(SMALL_PROOF.replace('"small"', f'"small {k}"'))
    env = {**os.environ, "FABC_CACHE_DIR": str(tmp_path / "cache")}
    argv = [*FABC, "check", *(f"small{k}.py" for k in range(3)), "--jobs", "2"]
    alone = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert alone.returncode == 0, alone.stderr
    expected = {p.name: p.read_bytes() for p in tmp_path.glob("*.md")}
    assert len(expected) == 3
    for p in tmp_path.glob("*.md"):
        p.unlink()
    procs = [subprocess.Popen(argv, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(2)]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    assert {p.name: p.read_bytes() for p in tmp_path.glob("*.md")} == expected
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


# ------------------------------------------------------------------------------------- counts out of range


RANGES = [
    (["check", "--jobs", "{}"], "--jobs", 256),
    (["sweep", "case_a", "--out", "s", "--workers", "{}", "--runs", "10"], "--workers", 256),
    (["sweep", "case_a", "--out", "s", "--runs", "{}"], "--runs", 1_000_000),
    (["bench", "--workers", "{}"], "--workers", 256),
    (["bench", "--runs", "{}"], "--runs", 1_000_000),
    (["benchmark", "--out", "b", "--workers", "{}"], "--workers", 256),
    (["tune", "case_a", "--objective", "peak_wheel_rad_s", "--out", "t", "--workers", "{}"], "--workers", 256),
]


@pytest.mark.parametrize("value", ["0", "-1", "1000000000"])
@pytest.mark.parametrize("argv, option, high", RANGES, ids=lambda v: " ".join(v[:1] + v[-2:-1])
                         if isinstance(v, list) else None)
def test_a_count_out_of_range_is_refused_by_the_parser(capsys, argv, option, high, value):
    """0, -1 and 10^9 workers, jobs or runs: exit 2 naming the option and its range, from the parser, so before
    anything is loaded, forked or allocated (10^9 workers were a pool of 10^9 processes, forked at its first task)."""
    with pytest.raises(SystemExit) as info:
        cli.build_parser().parse_args([a.format(value) for a in argv])
    assert info.value.code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert f"{option} must be a whole number from 1 to {high}, not {value}" in err, err


def test_a_huge_sweep_is_refused_before_any_work(tmp_path):
    """Before, --runs 10^9 was refused once the design was loaded and its rollout compiled."""
    started = time.monotonic()
    proc = subprocess.run([*FABC, "sweep", "case_a", "--runs", "1000000000", "--out", "s"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, "FABC_CACHE_DIR": str(tmp_path / "cache")})
    assert proc.returncode == cli.EXIT_BAD_INPUT, proc.stderr
    assert "--runs must be a whole number from 1 to 1000000, not 1000000000" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert list(tmp_path.iterdir()) == [], "work was done (a cache was made)"
    assert time.monotonic() - started < 30


def test_the_parser_s_run_limit_is_the_sweep_s():
    from toolkit.core.workers import MAX_WORKERS
    from toolkit.sim.sweep import MAX_RUNS

    assert cli.MAX_RUNS == MAX_RUNS and MAX_WORKERS == 256


def test_the_largest_counts_are_accepted_by_the_parser():
    parser = cli.build_parser()
    assert parser.parse_args(["check", "--jobs", "256"]).jobs == 256
    assert parser.parse_args(["sweep", "case_a", "--out", "s", "--runs", "1000000"]).runs == 1_000_000


# ------------------------------------------------------------------------------------------- output places


def _drop_root_powers() -> None:
    """In the child: no CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER (root then meets a folder's mode bits as
    its owner does); removed from the bounding set, so the exec keeps them away."""
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (1, 2, 3):
        libc.prctl(24, cap, 0, 0, 0)  # PR_CAPBSET_DROP


FOLDER_OUTPUTS = {
    "simulate": ["simulate", "SHORT", "--engine", "numpy", "--out", "{}"],
    "sweep": ["sweep", "SHORT", "--runs", "2", "--workers", "1", "--out", "{}"],
    "codegen": ["codegen", "--controller", "bc", "--out", "{}"],
    "reproduce": ["reproduce", "--out-dir", "{}"],
}
FILE_OUTPUTS = {
    "report": ["report", "RUN", "--out", "{}"],
    "fuzzy": ["fuzzy", "convert", "FIS", "{}"],
}
PLACES = [  # (where, for a folder output: exit code and what the message says; for a file output: the same)
    ("FILE", (cli.EXIT_BAD_INPUT, "is a file"), "FILE/x", (cli.EXIT_BAD_INPUT, "is a file")),
    ("/proc", (cli.EXIT_BAD_INPUT, "mount point"), "/proc/x", (cli.EXIT_WRITE, "cannot write in /proc")),
    ("/proc/fabc", (cli.EXIT_WRITE, "cannot write in /proc"), "/proc/self/x", (cli.EXIT_WRITE,
                                                                               "cannot write in /proc/self")),
    ("/dev/null", (cli.EXIT_BAD_INPUT, "is a file"), "/dev/null", (cli.EXIT_BAD_INPUT, "/dev/null")),
]
SUFFIX = {"report": ".html", "fuzzy": ".fis"}


def _argv(tmp_path: Path, run_folder: Path, template: list[str], target: str) -> list[str]:
    fis = ROOT / "toolkit" / "paper" / "data" / "kappa1.fis"
    short = short_scenario(tmp_path)
    return [a.replace("SHORT", str(short)).replace("RUN", str(run_folder)).replace("FIS", str(fis)).format(target)
            for a in template]


@pytest.mark.parametrize("place, folder_case, file_place, file_case", PLACES, ids=[p[0] for p in PLACES])
@pytest.mark.parametrize("name", [*FOLDER_OUTPUTS, *FILE_OUTPUTS])
def test_an_output_place_that_cannot_be_used(tmp_path, monkeypatch, capsys, run_folder, name, place, folder_case,
                                             file_place, file_case):
    """A file, /proc, a folder in /proc, /dev/null: one clear error naming the place, exit 2 (the place is wrong)
    or 5 (it cannot be written), before any work; nothing written."""
    (tmp_path / "FILE").write_text("not a folder")
    if name in FOLDER_OUTPUTS:
        template, (code, needle), target = FOLDER_OUTPUTS[name], folder_case, place
        if name == "reproduce" and place == "/proc":  # --out-dir is the folder its outputs go into
            code, needle = cli.EXIT_WRITE, "cannot write in /proc"
    else:
        template, (code, needle), target = FILE_OUTPUTS[name], file_case, file_place
        target += "" if target == "/dev/null" else SUFFIX[name]
    argv = _argv(tmp_path, run_folder, template, target.replace("FILE", str(tmp_path / "FILE")))
    monkeypatch.chdir(tmp_path)
    before = files_under(tmp_path)
    code_now = cli.main(argv)
    lines = capsys.readouterr().err.strip().splitlines()
    assert code_now == code, lines
    assert len(lines) == 1 and needle in lines[0], lines
    assert files_under(tmp_path) == before


def _drop_root_powers() -> None:
    """In the child: no CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER (root then meets a folder's mode bits as
    its owner does); dropped from the bounding set, so that the exec does not give them back."""
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (1, 2, 3):
        libc.prctl(24, cap, 0, 0, 0)  # PR_CAPBSET_DROP


@pytest.mark.parametrize("name", [*FOLDER_OUTPUTS, *FILE_OUTPUTS])
def test_an_output_in_a_read_only_folder(tmp_path, run_folder, name):
    """A folder that cannot be written (mode 0555; root without its override): exit 5, one line, before any work."""
    readonly = tmp_path / "ro"
    readonly.mkdir()
    template = FOLDER_OUTPUTS.get(name) or FILE_OUTPUTS[name]
    argv = _argv(tmp_path, run_folder, template, str(readonly / "out") + SUFFIX.get(name, ""))
    readonly.chmod(0o555)
    before = files_under(tmp_path)
    try:
        proc = subprocess.run([*FABC, *argv], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                              env={**os.environ, "FABC_CACHE_DIR": str(tmp_path / "cache"), "COLUMNS": "300"},
                              preexec_fn=_drop_root_powers if os.geteuid() == 0 else None)
    finally:
        readonly.chmod(0o755)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == cli.EXIT_WRITE, proc.stderr
    assert len(lines) == 1 and "permission denied" in lines[0] and str(readonly) in lines[0], proc.stderr
    assert {p for p in files_under(tmp_path) if not p.startswith("cache")} == \
        {p for p in before if not p.startswith("cache")}


# ----------------------------------------------------------------------------------------- memory limits


def _address_space(n_bytes: int):
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (n_bytes, n_bytes))
    return apply


def test_a_20000_run_sweep_under_a_1_2_gb_address_space_limit(tmp_path):
    """ulimit -v 1.2 GB: the sweep finishes, whole; its memory does not grow with the number of runs beyond what the
    rows take (the peak resident size of the largest process, 20 000 runs against 2 000)."""
    short = short_scenario(tmp_path)
    peaks = {}
    for runs in (2000, 20000):
        script = ("import resource, subprocess, sys; p = subprocess.run(sys.argv[1:]); "
                  "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); sys.exit(p.returncode)")
        proc = subprocess.run([PY, "-c", script, *FABC, "sweep", str(short), "--runs", str(runs), "--workers", "2",
                               "--out", str(tmp_path / f"s{runs}")], cwd=tmp_path, capture_output=True, text=True,
                              timeout=600, preexec_fn=_address_space(1_200_000_000),
                              env={**os.environ, "FABC_CACHE_DIR": str(tmp_path / "cache")})
        assert proc.returncode == 0, proc.stderr
        assert "Traceback" not in proc.stderr
        peaks[runs] = int(proc.stdout.split()[-1]) * 1024
        rows = (tmp_path / f"s{runs}" / "runs.csv").read_text().splitlines()
        assert len(rows) == runs + 1
        assert json.loads((tmp_path / f"s{runs}" / "summary.json").read_text())["runs"] == runs
    # about 1 kB a run is held (drawn values, metrics); 20 000 runs must not cost a whole run's samples each
    assert peaks[20000] - peaks[2000] < 18000 * 4096, peaks


def test_running_out_of_memory_is_one_line_and_nothing_written(tmp_path, monkeypatch, capsys):
    """A MemoryError (here raised where the sweep's rollouts run) is one message and exit 4, never a traceback."""
    import toolkit.sim.sweep

    def exhausted(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(toolkit.sim.sweep, "sweep", exhausted)
    monkeypatch.chdir(tmp_path)
    code = cli.main(["sweep", "case_a", "--runs", "10", "--out", "s"])
    # besides the line of progress that said the sweep began (off a terminal: "[1.2 s] sweep of ...")
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if not re.match(r"\[\d+\.\d s\] ", ln)]
    assert code == cli.EXIT_RUN_FAILED
    assert len(err) == 1 and err[0].startswith("error: out of memory"), err
    assert list(tmp_path.iterdir()) == []
