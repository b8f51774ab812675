"""Worker processes and child programs that never outlive the command that started them.

Every pool of worker processes (``fabc sweep``, ``fabc bench``, the proof files of ``fabc check``) and every child
program (the C compiler, Chromium, the proof check of ``fabc reproduce``) is started here, so the rules hold in one
place:

* each worker and child asks Linux to SIGKILL it when its parent dies (``prctl(PR_SET_PDEATHSIG)``), whatever
  signal ended the parent, SIGKILL included;
* workers ignore SIGINT: Ctrl-C in a terminal goes to the whole process group, and the parent alone decides what
  an interrupt means (one line, exit 130, no traceback from each worker);
* the stop signals (SIGINT, SIGTERM, SIGHUP) are blocked in this process while it forks (:func:`signals_blocked`):
  a signal that arrives during the fork's Python hooks would otherwise be lost and the command would never stop;
  a child unblocks them once its own handlers are set;
* when the parent leaves a pool or stops a child because of an exception (an error, SIGINT, SIGTERM), the worker or
  child is killed at once with everything it started (:func:`kill_tree`: a compiler's ``cc1``, a browser's
  helpers), instead of being waited for; every wait that follows has a time limit.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import multiprocessing as mp
import os
import signal
import subprocess
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from toolkit.core.errors import ToolkitError, ToolkitValueError

_PR_SET_PDEATHSIG = 1

#: The most worker processes of one pool (``--jobs``, ``--workers``): a pool forks all of them when it starts, and
#: each holds a copy of this process's memory once it writes to it.
MAX_WORKERS = 256

#: Seconds a stopped child is given to close its pipes after it was killed; a process that left its group and holds
#: them (a daemon it started) is not waited for longer.
PIPE_GRACE_S = 2.0

#: Seconds to wait for a child that was sent SIGKILL to be reaped (it ends at once unless the machine is swamped).
REAP_S = 30.0


def die_with_parent(parent_pid: int | None = None) -> None:
    """Ask Linux to SIGKILL this process when its parent dies (no effect on other systems).

    ``parent_pid`` is the parent's pid, read by the parent before it forked this process.  The request is made after
    the fork, so a parent that died in between is not covered by it; this process then sees another parent (init, or
    a subreaper such as a container's init or a CI runner, so not necessarily pid 1) and exits at once."""
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if parent_pid is not None and os.getppid() != parent_pid:
        os._exit(1)


#: The signals that stop a command: held back while this process forks (see :func:`signals_blocked`).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@contextlib.contextmanager
def signals_blocked() -> Iterator[None]:
    """Block SIGINT, SIGTERM and SIGHUP in this thread for the block (a fork), and deliver them after it.

    A signal that arrives while ``os.fork`` runs its before- and after-fork hooks (logging's, for one) has its
    Python handler run inside a hook, where CPython ignores the exception the handler raises: the command would
    never stop.  Blocked, the signal waits until the fork is done and is then handled as usual.  A child forked
    inside the block starts with them blocked and calls :func:`unblock_signals` once its own handlers are set.
    """
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def unblock_signals() -> None:
    """Unblock the stop signals (in a child forked inside :func:`signals_blocked`, after setting its handlers)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


def child_dies_with_us() -> Callable[[], None]:
    """A ``preexec_fn`` for :mod:`subprocess`: the child dies with this process, even if this one dies while the
    child starts.  (:func:`spawn` is the whole rule: the fork with the stop signals blocked, and the child's
    signals as a program expects them.)"""
    return functools.partial(die_with_parent, os.getpid())


def _before_exec(parent_pid: int) -> None:
    """The ``preexec_fn`` of :func:`spawn`, run in the child between ``fork`` and ``exec``.

    The handlers are reset before the signals are unblocked: a stop signal that arrives before the ``exec`` then
    ends the child as it would end the program (a Python handler inherited from this process would raise inside
    ``subprocess``'s child code instead).  A signal this process ignores stays ignored, as ``exec`` keeps it."""
    die_with_parent(parent_pid)
    for signum in STOP_SIGNALS:
        if signal.getsignal(signum) is not signal.SIG_IGN:
            signal.signal(signum, signal.SIG_DFL)
    unblock_signals()


def spawn(args: Sequence[str], *, new_session: bool = False, **popen: Any) -> subprocess.Popen:
    """``subprocess.Popen(args, **popen)`` for a child program that follows the rules of this module.

    It is forked with the stop signals blocked here, dies with this process (``PR_SET_PDEATHSIG``) and starts with
    the default actions of SIGINT, SIGTERM and SIGHUP unblocked.  ``new_session``: it leads a session of its own
    (``setsid``), so a Ctrl-C in the terminal does not reach it (this process decides, and stops it with
    :func:`stop`), and its whole group can be killed.
    """
    with signals_blocked():
        return subprocess.Popen(list(args), preexec_fn=functools.partial(_before_exec, os.getpid()),
                                start_new_session=new_session, **popen)


def stop(proc: subprocess.Popen, *, grace_s: float = PIPE_GRACE_S) -> tuple[str | bytes | None, str | bytes | None]:
    """Kill ``proc`` with everything it started (:func:`kill_tree`, and the process group it leads, if any), reap it
    and read what is left on its pipes for at most ``grace_s`` seconds; returns ``(stdout, stderr)`` as
    ``communicate`` does (``None`` for a pipe it does not have, or that a process outside the tree held open)."""
    # a child already reaped may have handed its pid on: then only its group (it outlives its leader) is killed
    kill_tree([proc.pid] if proc.poll() is None else [], groups=[proc.pid])
    try:
        return proc.communicate(timeout=grace_s)
    except subprocess.TimeoutExpired:  # a process that left the tree holds the pipes: give up on them
        return None, None
    except ValueError:  # its pipes were closed already
        return None, None
    finally:
        # (also when the reading above was interrupted) its pipes are closed, and, since it was sent SIGKILL and
        # ends whatever it does, it is reaped: else it stays a zombie and Python warns that it "is still running"
        for pipe in (proc.stdin, proc.stdout, proc.stderr):
            if pipe is not None:
                with contextlib.suppress(OSError):
                    pipe.close()
        if proc.returncode is None:
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(REAP_S)


def run(args: Sequence[str], *, timeout: float | None = None, new_session: bool = False,
        **popen: Any) -> subprocess.CompletedProcess:
    """:func:`subprocess.run` through :func:`spawn` (``capture_output`` and ``text`` are the caller's, as there).

    On a timeout the child's tree is killed and :class:`subprocess.TimeoutExpired` raised; on any other exception
    (KeyboardInterrupt among them) the tree is killed at once and the exception goes on."""
    if popen.pop("capture_output", False):
        popen["stdout"] = popen["stderr"] = subprocess.PIPE
    proc = spawn(args, new_session=new_session, **popen)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        out, err = stop(proc)
        raise subprocess.TimeoutExpired(list(args), exc.timeout, output=out, stderr=err) from None
    except BaseException:
        stop(proc)
        raise
    return subprocess.CompletedProcess(list(args), proc.returncode, out, err)


# ---------------------------------------------------------------------------------------------- process trees


def _parents(*, zombies: bool = False) -> dict[int, int]:
    """``{pid: parent pid}`` of every process (``zombies``: the zombies too), from ``/proc`` (empty where there is
    none)."""
    out: dict[int, int] = {}
    try:
        names = os.listdir("/proc")
    except OSError:
        return out
    for name in names:
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", "rb") as fh:
                fields = fh.read().rsplit(b")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if fields and (zombies or fields[0] != b"Z"):
            out[int(name)] = int(fields[1])
    return out


def children_of(pid: int, *, zombies: bool = False) -> list[int]:
    """The pids whose parent is ``pid`` (``zombies``: the zombies too), from ``/proc``."""
    return [child for child, parent in _parents(zombies=zombies).items() if parent == pid]


def descendants(roots: Iterable[int]) -> list[int]:
    """The pids of every living process below ``roots`` (children, their children ...), ``roots`` not included."""
    children: dict[int, list[int]] = {}
    for pid, parent in _parents().items():
        children.setdefault(parent, []).append(pid)
    found: list[int] = []
    todo = list(roots)
    while todo:
        for child in children.get(todo.pop(), ()):
            if child not in found:
                found.append(child)
                todo.append(child)
    return found


def _signal(pid: int, signum: int) -> None:
    with contextlib.suppress(OSError):
        os.kill(pid, signum)


def kill_tree(roots: Iterable[int], *, groups: Iterable[int] = ()) -> None:
    """SIGKILL each of ``roots`` and every process below it, without waiting for them.

    The tree is first frozen (SIGSTOP, again until no new process appears), so that a process forking meanwhile
    cannot leave a child behind that would be handed to init when its parent dies.  ``groups``: process groups to
    kill as well (a child started with ``new_session`` leads one, which outlives it: a browser's helpers that its
    end handed to init are still in it); this process's own group never is.  Processes of others cannot be
    signalled and are skipped."""
    roots = [pid for pid in roots if pid and pid > 0 and pid != os.getpid()]
    frozen: set[int] = set()
    for _ in range(10):
        todo = [pid for pid in (*roots, *descendants(roots)) if pid not in frozen]
        if not todo:
            break
        for pid in todo:
            _signal(pid, signal.SIGSTOP)
        frozen.update(todo)
    for pgid in set(groups):
        if pgid > 0 and pgid != os.getpgrp():
            with contextlib.suppress(OSError):  # no such group (any more), or not a group at all
                os.killpg(pgid, signal.SIGKILL)
    for pid in frozen:
        _signal(pid, signal.SIGKILL)


# ----------------------------------------------------------------------------------------------------- pools


def init_worker(parent_pid: int | None = None) -> None:
    """The initializer of every worker process: die with the parent (``parent_pid``), leave SIGINT to it."""
    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    unblock_signals()  # forked with them blocked (_Pool.submit)


class _Pool(ProcessPoolExecutor):
    """A ProcessPoolExecutor whose workers are forked with the stop signals blocked.

    With the fork start method, the executor forks all its workers inside the first ``submit`` (``map`` goes
    through it), in the calling thread; a replacement worker is forked by its manager thread, whose signals are
    blocked too since it is started inside the first ``submit``.  (Python runs signal handlers in the main thread
    only, so a fork in another thread cannot lose one anyway.)"""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        with signals_blocked():
            return super().submit(fn, *args, **kwargs)


def check_workers(workers: int, option: str = "workers") -> int:
    """``workers`` if it is a whole number from 1 to :data:`MAX_WORKERS`; else ToolkitValueError naming ``option``."""
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise ToolkitValueError(f"{option} must be a whole number from 1 to {MAX_WORKERS}, not {workers!r}")
    return workers


class WorkerDiedError(ToolkitError, RuntimeError):
    """A worker process ended without returning its work (killed by the system, for one when memory ran out)."""


def kill_pool(pool: ProcessPoolExecutor, *, join_s: float = 5.0) -> None:
    """Kill ``pool``'s worker processes now, with whatever each started, and drop the work not yet started."""
    # ProcessPoolExecutor has no public way to stop running work before Python 3.14 (terminate_workers); its
    # process table is the documented-by-source way to reach the workers.
    processes = list(getattr(pool, "_processes", {}).values())
    kill_tree([proc.pid for proc in processes if proc.pid and proc.exitcode is None])  # a reaped pid is not ours
    # the queue of work not yet taken: its feeder thread may be blocked writing into a full pipe (a sweep queues its
    # chunks ahead) that no worker reads any more, and the manager thread, joined without a time limit at exit,
    # joins that feeder; the work is dropped anyway, so the feeder is not waited for (multiprocessing.Queue's own
    # cancel_join_thread)
    call_queue = getattr(pool, "_call_queue", None)
    if call_queue is not None:
        with contextlib.suppress(Exception):
            call_queue.cancel_join_thread()
    pool.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + join_s
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.join(max(0.0, deadline - time.monotonic()))
    # the manager thread sees the dead workers and ends; at exit, concurrent.futures joins it without a time limit
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        with contextlib.suppress(Exception):
            manager.join(max(0.1, deadline - time.monotonic()))


@contextlib.contextmanager
def process_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A :class:`ProcessPoolExecutor` of ``workers`` (1 to :data:`MAX_WORKERS`) forked processes that follow the
    rules above."""
    pool = _Pool(check_workers(workers), mp_context=mp.get_context("fork"), initializer=init_worker,
                 initargs=(os.getpid(),))
    try:
        yield pool
    except BrokenProcessPool:
        kill_pool(pool)
        raise WorkerDiedError("a worker process ended without finishing its work (killed by the system: out of "
                              "memory, or a limit such as ulimit -v?); nothing was written") from None
    except BaseException:
        kill_pool(pool)
        raise
    pool.shutdown(wait=True)
