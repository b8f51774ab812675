"""Compilers that hang, crash, fail or write garbage; a compile cache that repairs itself.

The fake compilers are small shell scripts selected with ``$CC``; ``FABC_CC_TIMEOUT=1`` keeps the hang tests fast.
Every failure must be one :class:`~toolkit.codegen.c_code.BuildError` that says what happened, the command, the
tail of the compiler's stderr and where the sources are kept, leaving no process, no partial product and the
sources in place.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import pickle
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from toolkit.codegen.c_code import (
    DEFAULT_CC_TIMEOUT_S,
    BuildError,
    CompilerTimeoutSettingError,
    build_example,
    build_shared,
    compiler_timeout,
    generate_c,
    load,
    shared_library_path,
)
from toolkit.codegen.functions import wheels_function
from toolkit.sim import compiled
from toolkit.sim.fastsim import design_rollout
from toolkit.sim.runplan import LIBRARY_HASH_FILE

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX shell scripts as fake compilers")

#: Samples of the rollout used by the cache tests (small: its C is the same size for any horizon).
N_STEPS = 7
REAL_CC = shutil.which("cc") or shutil.which("gcc")
needs_cc = pytest.mark.skipif(REAL_CC is None, reason="no C compiler")
needs_proc = pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs /proc")

# Fake compiler bodies (after "#!/bin/sh").  OUT is the -o argument.
FIND_OUT = 'out=""\nwhile [ $# -gt 0 ]; do if [ "$1" = "-o" ]; then out="$2"; shift; fi; shift; done\n'
HANG = 'echo $$ >> "{pids}"\necho "cc1: compiling, slowly" >&2\nexec sleep 600\n'  # the recorded pid hangs
HANG_WITH_CHILDREN = (
    'echo $$ >> "{pids}"\n'
    'sleep 600 &\necho $! >> "{pids}"\n'
    "( trap '' TERM; exec sleep 600 ) &\necho $! >> \"{pids}\"\n"  # a child that ignores SIGTERM
    'echo "cc1: started two helpers" >&2\nwait\n'
)
HANG_QUIETLY = 'echo $$ >> "{pids}"\nsleep 600 &\necho $! >> "{pids}"\nwait\n'
FAIL = 'i=1\nwhile [ $i -le 30 ]; do echo "w.c:$i: error: line $i is wrong" >&2; i=$((i+1)); done\nexit 1\n'
SEGV = 'echo "about to crash" >&2\nkill -SEGV $$\n'
GARBAGE = FIND_OUT + 'printf "this is not a shared library" > "$out"\n'
EMPTY = FIND_OUT + ': > "$out"\n'


def fake_cc(folder: Path, body: str, name: str = "fakecc", **fmt: object) -> Path:
    script = folder / name
    script.write_text("#!/bin/sh\n" + body.format(**fmt))
    script.chmod(0o755)
    return script


def _gone(pid: int, wait_s: float = 10.0) -> bool:
    """``pid`` has exited (absent from /proc, or a zombie waiting to be reaped by its new parent)."""
    deadline = time.monotonic() + wait_s
    while True:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (FileNotFoundError, ProcessLookupError, IndexError):
            return True
        if state in ("Z", "X"):
            return True
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)


@pytest.fixture
def pid_file(tmp_path: Path):
    """A file the fake compilers append their pids to; whatever is left running is killed afterwards."""
    path = tmp_path / "pids"
    yield path
    if path.exists():
        for pid in {int(x) for x in path.read_text().split()}:
            if not _gone(pid, 0):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)


@pytest.fixture
def sources(tmp_path: Path):
    out = tmp_path / "out"
    return generate_c(wheels_function(), out, "w")


def _no_product_left(out: Path) -> None:
    names = sorted(p.name for p in out.iterdir())
    assert names == ["w.c", "w.h", "w_main.c"], names  # the sources, nothing partial, no stamp


def _check_message(exc: BuildError, script: Path, out: Path, *phrases: str) -> str:
    msg = str(exc)
    assert msg.startswith("library w: the C compiler ")
    assert f"command: {script} -std=c99" in msg
    assert f"the generated sources are kept in {out}" in msg
    for phrase in phrases:
        assert phrase in msg, (phrase, msg)
    return msg


# ----------------------------------------------------------------------------------------------------------
# The time limit


def test_timeout_setting(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("FABC_CC_TIMEOUT", raising=False)
    assert compiler_timeout() == DEFAULT_CC_TIMEOUT_S == 120.0
    monkeypatch.setenv("FABC_CC_TIMEOUT", "")
    assert compiler_timeout() == 120.0
    monkeypatch.setenv("FABC_CC_TIMEOUT", " 2.5 ")
    assert compiler_timeout() == 2.5
    assert compiler_timeout(7) == 7.0  # the argument wins over the environment
    for bad in (0, -1, float("inf"), float("nan"), 1e9, "3", True):
        with pytest.raises(ValueError, match=r"timeout_s=.*greater than 0 and at most 86400"):
            compiler_timeout(bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("value", ["abc", "-1", "0", "inf", "nan", "1e9"])
def test_bad_timeout_variable_is_a_clear_error(value, sources, tmp_path, monkeypatch) -> None:
    marker = tmp_path / "compiler-ran"
    monkeypatch.setenv("CC", str(fake_cc(tmp_path, 'touch "{m}"\n', m=marker)))
    monkeypatch.setenv("FABC_CC_TIMEOUT", value)
    with pytest.raises(CompilerTimeoutSettingError) as info:
        build_shared(sources.source.parent, "w")
    assert isinstance(info.value, BuildError)
    assert str(info.value) == (f"FABC_CC_TIMEOUT={value!r} is not a valid compiler time limit: it must be a "
                               "number of seconds greater than 0 and at most 86400 (unset: 120)")
    assert not marker.exists()
    _no_product_left(sources.source.parent)


@needs_proc
def test_hanging_compiler_is_stopped(sources, tmp_path, monkeypatch, pid_file) -> None:
    script = fake_cc(tmp_path, HANG, pids=pid_file)
    monkeypatch.setenv("CC", str(script))
    monkeypatch.setenv("FABC_CC_TIMEOUT", "1")
    out = sources.source.parent
    start = time.monotonic()
    with pytest.raises(BuildError) as info:
        build_shared(out, "w")
    assert time.monotonic() - start < 10
    msg = _check_message(info.value, script, out, "did not finish within 1 s (FABC_CC_TIMEOUT)",
                         "stopped together with its child processes", "compiler stderr:\n  cc1: compiling, slowly")
    assert info.value.timed_out and info.value.returncode is None
    assert msg.count("\n") == 2  # the summary line, the stderr heading, one stderr line
    (pid,) = map(int, pid_file.read_text().split())
    assert _gone(pid)
    _no_product_left(out)


@needs_proc
def test_hanging_compiler_children_are_killed_too(sources, tmp_path, monkeypatch, pid_file) -> None:
    script = fake_cc(tmp_path, HANG_WITH_CHILDREN, pids=pid_file)
    monkeypatch.setenv("CC", str(script))
    monkeypatch.setenv("FABC_CC_TIMEOUT", "1")
    out = sources.source.parent
    with pytest.raises(BuildError, match=r"did not finish within 1 s") as info:
        build_example(out, "w")
    assert "cc1: started two helpers" in str(info.value)
    pids = [int(x) for x in pid_file.read_text().split()]
    assert len(pids) == 3  # the script, a plain child, a child ignoring SIGTERM
    assert all(_gone(pid) for pid in pids), [p for p in pids if not _gone(p, 0)]
    _no_product_left(out)


def test_timeout_argument_overrides_the_variable(sources, tmp_path, monkeypatch, pid_file) -> None:
    monkeypatch.setenv("CC", str(fake_cc(tmp_path, HANG, pids=pid_file)))
    monkeypatch.setenv("FABC_CC_TIMEOUT", "600")
    start = time.monotonic()
    with pytest.raises(BuildError, match=r"did not finish within 0.5 s \(timeout_s\)"):
        build_shared(sources.source.parent, "w", timeout_s=0.5)
    with pytest.raises(BuildError, match=r"example program w_main: the C compiler did not finish within 0.5 s"):
        build_example(sources.source.parent, "w", timeout_s=0.5)
    assert time.monotonic() - start < 15
    with pytest.raises(ValueError, match="timeout_s"):
        build_shared(sources.source.parent, "w", timeout_s=0)
    _no_product_left(sources.source.parent)


# ----------------------------------------------------------------------------------------------------------
# Failing, crashing and lying compilers


def test_failing_compiler(sources, tmp_path, monkeypatch) -> None:
    script = fake_cc(tmp_path, FAIL)
    monkeypatch.setenv("CC", str(script))
    out = sources.source.parent
    with pytest.raises(BuildError) as info:
        build_shared(out, "w")
    msg = _check_message(info.value, script, out, "failed with exit status 1",
                         "compiler stderr (last 20 of 30 lines):", "w.c:30: error: line 30 is wrong")
    assert "w.c:11: error" in msg and "w.c:10: error" not in msg  # only the tail is quoted
    assert info.value.returncode == 1 and not info.value.timed_out
    assert info.value.stderr.count("\n") == 30  # the whole stderr stays available
    _no_product_left(out)


def test_compiler_killed_by_a_signal(sources, tmp_path, monkeypatch) -> None:
    script = fake_cc(tmp_path, SEGV)
    monkeypatch.setenv("CC", str(script))
    out = sources.source.parent
    with pytest.raises(BuildError) as info:
        build_shared(out, "w")
    _check_message(info.value, script, out, "was killed by SIGSEGV", "about to crash")
    assert info.value.returncode == -signal.SIGSEGV
    _no_product_left(out)


def test_compiler_writing_garbage(sources, tmp_path, monkeypatch) -> None:
    script = fake_cc(tmp_path, GARBAGE)
    monkeypatch.setenv("CC", str(script))
    out = sources.source.parent
    with pytest.raises(BuildError) as info:
        build_shared(out, "w")
    msg = _check_message(info.value, script, out, "reported success but its output does not load as a shared library")
    assert "\n" not in msg  # no stderr: one line
    assert info.value.returncode == 0
    _no_product_left(out)


@needs_cc
def test_compiler_writing_a_truncated_library(sources, tmp_path, monkeypatch) -> None:
    """A truncated ELF makes the dynamic loader crash (SIGBUS): it is probed in a child process, not here."""
    real = build_shared(sources.source.parent, "w")
    out = tmp_path / "other"
    generate_c(wheels_function(), out, "w")
    script = fake_cc(tmp_path, FIND_OUT + 'head -c 1000 "{real}" > "$out"\n', real=real)
    monkeypatch.setenv("CC", str(script))
    with pytest.raises(BuildError) as info:
        build_shared(out, "w")
    _check_message(info.value, script, out, "reported success but its output does not load as a shared library")
    _no_product_left(out)


def test_compiler_writing_nothing(sources, tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("CC", str(fake_cc(tmp_path, EMPTY)))
    with pytest.raises(BuildError, match=r"example program w_main: the C compiler reported success but wrote an "
                                         r"empty file; command: .*; the generated sources are kept in"):
        build_example(sources.source.parent, "w")
    _no_product_left(sources.source.parent)


def test_compiler_that_cannot_start(sources, tmp_path, monkeypatch) -> None:
    script = tmp_path / "noshebang"
    script.write_bytes(b"\x7fELF garbage")
    script.chmod(0o755)
    monkeypatch.setenv("CC", str(script))
    with pytest.raises(BuildError, match=r"the C compiler could not be started \(.*\); command: .*; the generated "
                                         r"sources are kept in"):
        build_shared(sources.source.parent, "w")
    _no_product_left(sources.source.parent)


@needs_cc
def test_failed_rebuild_keeps_the_previous_library(sources, tmp_path, monkeypatch) -> None:
    out = sources.source.parent
    lib = build_shared(out, "w")
    good = lib.read_bytes()
    with sources.source.open("a") as fh:
        fh.write("\n/* changed */\n")  # new sources: a rebuild is due
    monkeypatch.setenv("CC", str(fake_cc(tmp_path, GARBAGE)))
    with pytest.raises(BuildError, match="does not load"):
        build_shared(out, "w")
    assert lib.read_bytes() == good
    assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]


def test_load_of_a_broken_library_is_a_build_error(tmp_path) -> None:
    lib = tmp_path / "libbroken.so"
    lib.write_bytes(b"garbage" * 10)
    with pytest.raises(BuildError, match=r"cannot load 'f' from the compiled library .*libbroken.so"):
        load(lib, "f")


def test_build_error_survives_pickling() -> None:  # sweep workers send it back to the parent
    exc = BuildError("boom", "stderr text", command=["cc", "x.c"], returncode=-9, timed_out=False)
    back = pickle.loads(pickle.dumps(exc))
    assert (str(back), back.stderr, back.command, back.returncode) == ("boom", "stderr text", ["cc", "x.c"], -9)


# ----------------------------------------------------------------------------------------------------------
# The compile cache


def compiled_rollout(n_steps: int, compile_c: bool = True):
    """BC's compiled rollout (its design file at case A's values) over ``n_steps`` samples."""
    from toolkit.sim.scenario import builtin_scenario, load_scenario
    from toolkit.sim.simulation import make_controller

    return design_rollout(make_controller(load_scenario(builtin_scenario("case_a")), "bc"), n_steps, 1, compile_c)


@pytest.fixture(autouse=True)
def _fresh_rollouts():
    """design_rollout is memoised per process regardless of $FABC_CACHE_DIR: start and end empty."""
    design_rollout.cache_clear()
    yield
    design_rollout.cache_clear()


@pytest.fixture(scope="module")
def built_entry(tmp_path_factory) -> Path:
    """One cache entry built with the real compiler (copied into each test's cache)."""
    if REAL_CC is None:
        pytest.skip("no C compiler")
    root = tmp_path_factory.mktemp("template-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FABC_CACHE_DIR", str(root))
        mp.delenv("CC", raising=False)
        mp.delenv("FABC_CC_TIMEOUT", raising=False)
        design_rollout.cache_clear()
        compiled_rollout(N_STEPS)
        design_rollout.cache_clear()
    (entry,) = [p for p in root.iterdir() if p.is_dir()]
    return entry


@pytest.fixture
def cache(tmp_path, monkeypatch, built_entry):
    """A cache holding a copy of the built entry: ``(root, entry, library)``."""
    root = tmp_path / "cache"
    entry = root / built_entry.name
    shutil.copytree(built_entry, entry)
    monkeypatch.setenv("FABC_CACHE_DIR", str(root))
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.delenv("FABC_CC_TIMEOUT", raising=False)
    return root, entry, shared_library_path(entry, built_entry.name)


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


#: Compare the compiled rollout with CasADi's VM in a fresh process (a process that loaded a library keeps it).
EVALUATE = f"""
import numpy as np
from toolkit.sim.fastsim import design_rollout
from toolkit.sim.scenario import builtin_scenario, load_scenario
from toolkit.sim.simulation import make_controller
bc = make_controller(load_scenario(builtin_scenario("case_a")), "bc")
f, g = design_rollout(bc, {N_STEPS}), design_rollout(bc, {N_STEPS}, 1, False)
rng = np.random.default_rng(1)
args = [rng.uniform(0.2, 1.0, f.size_in(i)) for i in range(f.n_in())]
ok = all(np.allclose(np.array(a), np.array(b), rtol=1e-12, atol=1e-12, equal_nan=True)
         for a, b in zip(f(*args), g(*args)))
print("ok" if ok else "MISMATCH")
"""


def _evaluate(env_update: dict[str, str]) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, **env_update}
    return subprocess.run([sys.executable, "-c", EVALUATE], env=env, capture_output=True, text=True, timeout=300,
                          check=False)


def test_built_library_records_its_hash(built_entry) -> None:
    lib = shared_library_path(built_entry, built_entry.name)
    assert (built_entry / LIBRARY_HASH_FILE).read_text().strip() == _sha(lib)
    assert not list(built_entry.glob("*.tmp")) and not list(built_entry.parent.glob("*/.*.tmp"))


def test_corrupt_cached_library_is_rebuilt(cache) -> None:
    root, entry, lib = cache
    with lib.open("r+b") as fh:  # overwrite bytes in place (this process never loaded this copy)
        fh.seek(lib.stat().st_size // 2)
        fh.write(b"\xde\xad\xbe\xef" * 64)
    corrupt = _sha(lib)
    proc = _evaluate({"FABC_CACHE_DIR": str(root)})
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "ok"
    assert "rebuilding it" in proc.stderr and "not the recorded" in proc.stderr
    assert _sha(lib) != corrupt
    assert (entry / LIBRARY_HASH_FILE).read_text().strip() == _sha(lib)
    # the repaired entry is reused as it is
    proc = _evaluate({"FABC_CACHE_DIR": str(root)})
    assert proc.stdout.strip() == "ok" and "rebuilding" not in proc.stderr


def test_cached_library_that_does_not_load_is_rebuilt(cache) -> None:
    root, entry, lib = cache
    garbage = lib.with_name("garbage")
    garbage.write_bytes(b"not a library at all\n" * 100)
    os.replace(garbage, lib)
    (entry / LIBRARY_HASH_FILE).write_text(_sha(lib) + "\n")  # the hash matches: only loading finds it broken
    proc = _evaluate({"FABC_CACHE_DIR": str(root)})
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "ok"
    assert "does not load" in proc.stderr
    assert (entry / LIBRARY_HASH_FILE).read_text().strip() == _sha(lib)


@pytest.mark.parametrize(("body", "phrase"), [(FAIL, "failed with exit status 1"),
                                              (GARBAGE, "output does not load as a shared library"),
                                              (HANG, "did not finish within 1 s")])
def test_failed_rebuild_of_a_cache_entry_is_a_build_error(body, phrase, cache, tmp_path, monkeypatch,
                                                          pid_file) -> None:
    _root, entry, lib = cache
    lib.write_bytes(lib.read_bytes()[:1000])  # truncated (this process never loaded this copy)
    monkeypatch.setenv("CC", str(fake_cc(tmp_path, body, pids=pid_file)))
    monkeypatch.setenv("FABC_CC_TIMEOUT", "1")
    with pytest.raises(BuildError) as info:
        compiled_rollout(N_STEPS)
    assert type(info.value) is BuildError
    msg = str(info.value)
    assert msg.startswith(f"compile cache: the cached library {lib} has SHA-256 ")
    assert "and rebuilding it failed: library rollout_bc_" in msg and phrase in msg
    assert f"the generated sources are kept in {entry}" in msg
    assert sorted(p.name for p in entry.iterdir()) == sorted(
        f"{entry.name}{suffix}" for suffix in (".c", ".h", "_main.c"))  # sources kept; no library, hash or stamp


def test_fresh_build_with_a_broken_compiler(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("FABC_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(fake_cc(tmp_path, GARBAGE)))
    with pytest.raises(BuildError, match=r"^library rollout_bc_\w+: the C compiler reported success but its output "
                                         r"does not load"):
        compiled_rollout(N_STEPS)
    (entry,) = [p for p in (tmp_path / "cache").iterdir() if p.is_dir()]
    assert sorted(p.suffix for p in entry.iterdir()) == [".c", ".c", ".h"]


def test_unusable_cache_folder_is_a_build_error(tmp_path, monkeypatch) -> None:
    not_a_folder = tmp_path / "file"
    not_a_folder.write_text("")
    monkeypatch.setenv("FABC_CACHE_DIR", str(not_a_folder))
    with pytest.raises(BuildError, match=r"compile cache .*file/rollout_bc_\w+ \(\$FABC_CACHE_DIR\)"):
        compiled_rollout(N_STEPS)


def test_bad_timeout_variable_with_a_cached_library(cache, monkeypatch) -> None:
    monkeypatch.setenv("FABC_CC_TIMEOUT", "abc")
    with pytest.raises(CompilerTimeoutSettingError, match="FABC_CC_TIMEOUT='abc'"):
        compiled_rollout(N_STEPS)


def test_entry_locked_too_long_is_a_build_error(cache, monkeypatch) -> None:
    root, entry, _lib = cache
    monkeypatch.setattr(compiled, "LOCK_WAIT_MARGIN_S", 0.0)  # the compile cache moved there
    monkeypatch.setenv("FABC_CC_TIMEOUT", "0.5")
    with open(root / f"{entry.name}.lock", "w") as held:  # another open file: flock conflicts even in-process
        fcntl.flock(held, fcntl.LOCK_EX)
        with pytest.raises(BuildError, match=r"locked by another process for more than 0.5 s"):
            compiled_rollout(N_STEPS)


@needs_cc
def test_two_processes_build_one_entry_once(tmp_path) -> None:
    log = tmp_path / "cc-calls"
    wrapper = fake_cc(tmp_path, 'echo call >> "{log}"\nexec "{cc}" "$@"\n', log=log, cc=REAL_CC)
    env = {**os.environ, "FABC_CACHE_DIR": str(tmp_path / "cache"), "CC": str(wrapper)}
    env.pop("FABC_CC_TIMEOUT", None)
    procs = [subprocess.Popen([sys.executable, "-c", EVALUATE], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], results
    assert [out.strip() for out, _ in results] == ["ok", "ok"]
    assert log.read_text().split() == ["call"]  # the second process reused the first one's build
    (entry,) = [p for p in (tmp_path / "cache").iterdir() if p.is_dir()]
    assert (entry / LIBRARY_HASH_FILE).read_text().strip() == _sha(shared_library_path(entry, entry.name))


# ----------------------------------------------------------------------------------------------------------
# The CLI


@needs_proc
def test_cli_simulate_with_a_hanging_compiler(tmp_path, pid_file) -> None:
    fabc = Path(sys.executable).with_name("fabc")
    cmd = [str(fabc)] if fabc.is_file() else [sys.executable, "-m", "toolkit.cli"]
    script = fake_cc(tmp_path, HANG_QUIETLY, pids=pid_file)
    env = {**os.environ, "CC": str(script), "FABC_CC_TIMEOUT": "1", "FABC_CACHE_DIR": str(tmp_path / "cache"),
           "COLUMNS": "1000"}  # rich wraps at $COLUMNS when stderr is not a terminal
    out = tmp_path / "run"
    proc = subprocess.run([*cmd, "simulate", "case_a", "--engine", "compiled", "--out", str(out)], env=env,
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: library rollout_fabc_")
    assert "did not finish within 1 s (FABC_CC_TIMEOUT)" in lines[0]
    assert f"the generated sources are kept in {tmp_path / 'cache'}" in lines[0]
    assert all(_gone(int(pid)) for pid in pid_file.read_text().split())
    assert not out.exists() or not any(out.iterdir())
