"""The worker rule of :mod:`toolkit.core.workers`: a child never outlives its parent, also when the parent dies while
the
child is starting (between ``fork`` and ``prctl(PR_SET_PDEATHSIG)``)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux only")

# P forks C and exits at once; C asks for PDEATHSIG only after P is gone: the race the parent pid check closes.
ORPHAN = textwrap.dedent("""
    import os, sys, time
    from toolkit.core.workers import die_with_parent
    parent = os.getpid()
    child = os.fork()
    if child == 0:
        while os.getppid() == parent:
            time.sleep(0.01)
        die_with_parent({arg})
        open(sys.argv[1], "w").write("survived")
        os._exit(0)
    print(child, flush=True)
    os._exit(0)
""")


def _orphan_survives(tmp_path: Path, arg: str) -> bool:
    flag = tmp_path / "flag"
    out = subprocess.run([sys.executable, "-c", ORPHAN.format(arg=arg), str(flag)], check=True, timeout=30,
                         cwd=Path(__file__).parent.parent, capture_output=True, text=True).stdout
    child = Path(f"/proc/{int(out)}")
    deadline = time.monotonic() + 10
    # the orphan has exited (or written its flag) when its /proc entry is gone or no longer running
    while time.monotonic() < deadline and child.exists() and not flag.exists():
        stat = (child / "stat").read_text(errors="replace") if child.exists() else ""
        if stat.rsplit(")", 1)[-1].split()[:1] == ["Z"]:
            break
        time.sleep(0.02)
    time.sleep(0.05)
    return flag.exists()


def test_a_child_whose_parent_died_before_prctl_exits(tmp_path):
    assert not _orphan_survives(tmp_path, "parent")


def test_without_the_parent_pid_the_race_is_open(tmp_path):
    # the control experiment: the same child without the check survives, so the test above can fail
    assert _orphan_survives(tmp_path, "None")


def test_a_child_of_a_live_parent_carries_on():
    pid = os.fork()
    if pid == 0:
        from toolkit.core.workers import die_with_parent

        die_with_parent(os.getppid())
        os._exit(7)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 7


def _mask(status: str, field: str) -> int:
    return int(next(line.split()[1] for line in status.splitlines() if line.startswith(field + ":")), 16)


def test_a_spawned_program_starts_with_the_stop_signals_as_a_program_expects():
    """Forked with the stop signals blocked here (a signal then waits for the fork's hooks to end), the child still
    starts with them unblocked and at their default actions (a blocked mask would survive its exec)."""
    from toolkit.core.workers import STOP_SIGNALS, signals_blocked, spawn

    with signals_blocked():  # as a caller inside another block would be
        proc = spawn([sys.executable, "-c", "print(open('/proc/self/status').read())"], stdout=subprocess.PIPE,
                     text=True)
        status, _ = proc.communicate(timeout=30)
    bits = sum(1 << (s - 1) for s in STOP_SIGNALS)
    assert _mask(status, "SigBlk") & bits == 0
    assert _mask(status, "SigIgn") & bits == 0


def test_kill_tree_leaves_no_grandchild():
    """A child's own child (a compiler's cc1, a browser's helper) that ignores SIGTERM is killed with it."""
    from toolkit.core.workers import kill_tree, spawn

    proc = spawn(["sh", "-c", "trap '' TERM INT; sleep 60 & echo $!; wait"], stdout=subprocess.PIPE, text=True)
    grandchild = int(proc.stdout.readline())
    kill_tree([proc.pid])
    proc.communicate(timeout=10)
    deadline = time.monotonic() + 5
    while Path(f"/proc/{grandchild}").exists() and time.monotonic() < deadline:
        stat = Path(f"/proc/{grandchild}/stat").read_text(errors="replace") if Path(f"/proc/{grandchild}").exists() \
            else ""
        if stat.rsplit(")", 1)[-1].split()[:1] == ["Z"]:
            break
        time.sleep(0.02)
    stat = Path(f"/proc/{grandchild}/stat")
    assert not stat.exists() or stat.read_text().rsplit(")", 1)[-1].split()[0] == "Z"


@pytest.mark.parametrize("workers", [0, -1, 257, 10**9, True, 2.0])
def test_a_pool_of_a_size_out_of_range_is_refused_before_any_fork(workers):
    from toolkit.core.errors import ToolkitValueError
    from toolkit.core.workers import process_pool

    with pytest.raises(ToolkitValueError, match="from 1 to 256"), process_pool(workers):
        pass
