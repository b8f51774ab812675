"""Run proof files: execute each in its own worker process with a time limit, have every :class:`Proof` it makes
decided by a judge in another interpreter, and write its Markdown beside it (whole or not at all, by this process,
never by a worker).

The worker only *states* (:func:`state_file`: the file's Proofs as JSON data, :mod:`toolkit.proof.statement`); this
process reads that as JSON bytes, never unpickling anything a worker sends, and hands it to a judge
(:class:`JudgeProcess`, :mod:`toolkit.proof.judge`): a ``python -I`` interpreter that never runs a proof file's code,
so nothing the file patches in its own process reaches a verdict.

A proof file is ordinary Python.  Whatever it does (raise, ``sys.exit``, ``os._exit``, loop forever, crash with a
signal), that is the file's error: the other files are still checked and ``fabc check`` exits non-zero.  Workers
are forked per file (nothing leaks between files), die with their parent (``PR_SET_PDEATHSIG``), and are killed
when the parent is interrupted, so no orphan keeps running.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import faulthandler
import json
import multiprocessing as mp
import os
import runpy
import secrets
import shutil
import signal
import subprocess
import tempfile
import threading
import time
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing.connection import wait
from pathlib import Path

from toolkit.core.atomic import InterruptedAfterWrite, signals_held, write_atomic
from toolkit.core.errors import ToolkitError, deepest_frame
from toolkit.core.workers import child_dies_with_us, children_of, die_with_parent, signals_blocked, unblock_signals
from toolkit.proof.claims import ClaimResult, Erratum, Status
from toolkit.proof.document import STRAYS_ENV, ProofError, collect, stop_collecting
from toolkit.proof.judge import MAX_MESSAGE, ProtocolError, not_dumpable, receive, restore_dumpable, send
from toolkit.proof.judge import command as judge_command
from toolkit.proof.statement import encode_file
from toolkit.symbolic.cache import fresh

#: Seconds one proof file may take (``fabc check --timeout``).
DEFAULT_TIMEOUT_S = 120.0


@dataclass(frozen=True)
class FileReport:
    """The outcome of one proof file."""

    path: str
    results: tuple[ClaimResult, ...] = ()
    errata: tuple[Erratum, ...] = ()
    error: str | None = None
    markdown: str | None = None
    seconds: float = 0.0
    written: tuple[str, ...] = field(default=())
    proofs: tuple[str, ...] = ()

    @property
    def failed(self) -> bool:
        """A file error, a checker error, or one of our own claims that did not end as expected."""
        return self.error is not None or any(failure(r) for r in self.results)


def failure(res: ClaimResult) -> bool:
    """Our own claim not ending as the file expects, a printed-equation check left undecided, or an error."""
    if res.status is Status.ERROR:
        return True
    if res.own:
        return not res.as_expected
    return res.status is Status.INCONCLUSIVE


def discover(paths: list[Path]) -> list[Path]:
    """The proof files named, or found (``*.py``, not starting with ``_``) in the folders named, sorted."""
    files: list[Path] = []
    for p in paths:
        if p.is_dir():
            files.extend(sorted(f for f in p.glob("*.py") if not f.name.startswith("_")))
        elif p.is_file():
            files.append(p)
        else:
            raise FileNotFoundError(f"no such proof file or folder: {p}")
    return files


def _where(exc: BaseException, path: Path) -> str:
    """``file:line: source`` of the deepest frame of ``exc`` inside the proof file."""
    line = deepest_frame(exc, path)
    if line is None:
        return f"{path}"
    return f"{path}:{line.lineno}: `{(line.line or '').strip()}`"


def _execute(path: Path) -> str | None:
    """Run the file; its error (if any) as a readable line."""
    try:
        runpy.run_path(str(path), run_name="__proof__")
    except ProofError as exc:
        return str(exc)
    except SyntaxError as exc:
        return f"{path}:{exc.lineno}: syntax error: {exc.msg}"
    except SystemExit as exc:
        return f"{_where(exc, path)}: the proof file called sys.exit({exc.code!r})"
    except Exception as exc:
        return f"{_where(exc, path)}: {type(exc).__name__}: {exc}"
    return None


def _finish_threads() -> None:
    """Let the file's threads end as the interpreter would at exit: executors shut down, every non-daemon thread
    joined (a thread that never ends runs into the file's time limit), so that Proofs made in them are complete."""
    with contextlib.suppress(Exception):
        threading._shutdown()  # what Py_FinalizeEx calls; private, but the only exact equivalent


def _own_exit_handlers() -> None:
    """Forget the exit handlers inherited from the process this one was forked from (they are that process's, and
    must not run here), so that those the proof file registers are the only ones :func:`_run_exit_handlers` runs."""
    with contextlib.suppress(Exception):
        atexit._clear()
    with contextlib.suppress(Exception):  # weakref.finalize's own exit hook, and the inherited finalizers
        for info in list(weakref.finalize._registry.values()):
            info.atexit = False
        weakref.finalize._registered_with_atexit = False


def _run_exit_handlers() -> None:
    """Run the proof file's ``atexit`` handlers (and ``weakref.finalize`` callbacks at exit) now, as Python would at
    its exit, so that Proofs made there are checked too (the process itself ends with ``os._exit``)."""
    with contextlib.suppress(Exception):
        atexit._run_exitfuncs()


def state_file(path: Path) -> dict[str, object]:
    """Run the proof file ``path`` in this process (a fresh fork: it takes the process's exit handlers and runs
    them) and return what it states (:func:`toolkit.proof.statement.encode_file`) with the file's error, as
    JSON-ready data.  Never decides a claim."""
    _own_exit_handlers()
    # not a TemporaryDirectory: its finalizer is an exit handler, which the file's exit handlers would run early
    folder = tempfile.mkdtemp(prefix="fabc-strays-")
    try:
        strays = Path(folder) / "strays"
        os.environ[STRAYS_ENV] = str(strays)
        proofs = collect()
        try:
            with fresh():  # the file's derivations are made here, never loaded from the disk cache
                error = _execute(path)
                _finish_threads()  # as Python at its exit: threads joined, then the exit handlers
                _run_exit_handlers()
        finally:
            stop_collecting()
        statement = encode_file(proofs)
        with contextlib.suppress(OSError):
            sites = sorted(set(strays.read_text(encoding="utf-8").split()))
            if sites and error is None:
                error = (f"{sites[0]}: a Proof was made in another process (a fork or a child of the file's "
                         "process), where the checker cannot collect it: make every Proof in the file's own process")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return {"statement": statement, "error": error}


def run_file(path: Path, write: bool = True) -> FileReport:
    """Check the proof file ``path``: as :func:`run_files` does for one file (the file runs in a process of its
    own, the judge in another), writing ``path.md`` beside it when ``write``."""
    return run_files([Path(path)], write=write, jobs=1)[0]


# ----------------------------------------------------------------------------------------------- isolated workers


def _close_inherited(keep: int) -> None:
    """Close every descriptor inherited from ``fabc check`` but the standard three and ``keep``: a proof file's
    process must not hold the judges' pipes or the other files' (a file could write requests to a judge, or read
    another file's statement, through them)."""
    os.closerange(3, keep)
    os.closerange(keep + 1, _max_fd())
    with contextlib.suppress(Exception):  # multiprocessing's tracker descriptor, now closed: forget it
        from multiprocessing import resource_tracker

        resource_tracker._resource_tracker._fd = None
        resource_tracker._resource_tracker._pid = None


def _max_fd() -> int:
    try:
        return max(int(os.sysconf("SC_OPEN_MAX")), 256)
    except (ValueError, OSError):
        return 65536


def _worker(path: str, conn, parent_pid: int) -> None:
    _close_inherited(conn.fileno())
    # what the file prints goes to standard error: standard output is fabc check's own (its --json document), and
    # a process the file leaves behind must not be able to add to it
    os.dup2(2, 1)
    die_with_parent(parent_pid)
    # its own process group: whatever the proof file forks is killed with the group when the file is done
    with contextlib.suppress(OSError):
        os.setpgid(0, 0)
    faulthandler.disable()  # a crash is reported by the parent as the file's error, not as a stack dump
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what an interrupt means
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    unblock_signals()  # forked with them blocked (signals_blocked)
    try:
        message = state_file(Path(path))
    except BaseException as exc:
        message = {"statement": None, "error": f"{path}: {type(exc).__name__}: {exc}"}
    try:
        conn.send_bytes(json.dumps(message, separators=(",", ":"), ensure_ascii=False).encode("utf-8"))
    except Exception as exc:  # a statement that is not JSON (it always is): say so rather than vanish
        with contextlib.suppress(Exception):
            conn.send_bytes(json.dumps({"statement": None,
                                        "error": f"{path}: the statement cannot be sent: {exc}"}).encode())
    finally:
        conn.close()
        os._exit(0)  # skip atexit handlers a proof file may have registered


def _kill_group(proc) -> None:
    """Kill what is left of a worker's process group (processes a proof file forked)."""
    with contextlib.suppress(OSError, TypeError):
        os.killpg(proc.pid, signal.SIGKILL)


def _died(path: str, proc, seconds: float) -> FileReport:
    code = proc.exitcode
    if code is not None and code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        why = f"the proof file's process was killed by {name}"
    else:
        why = f"the proof file's process exited with code {code} before reporting (os._exit?)"
    return FileReport(path, error=f"{path}: {why}", seconds=seconds)


def _derive_shared() -> None:
    """Derive here, fresh, what the symbolic core's designs all start from (the error dynamics, Eq. 13), so that the
    files' processes forked from this one afterwards inherit it instead of each deriving it again (about 5 s each
    for five of the paper's eight files).  It is derived in this process from the sources, never loaded from the disk
    cache; a failure here is left for the files to meet and report."""
    from toolkit.symbolic.error_dynamics import derive_error_dynamics

    with fresh(), contextlib.suppress(Exception):
        derive_error_dynamics()


def _request(path: Path, data: bytes) -> dict[str, object]:
    """The judge's request from what a file's process sent: its statement and error, nothing else."""
    try:
        message = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        message = None
    if (not isinstance(message, dict) or set(message) != {"statement", "error"}
            or not isinstance(message["error"], (str, type(None)))
            or not isinstance(message["statement"], (dict, type(None)))):
        return {"path": str(path), "name": path.name, "statement": None,
                "error": f"{path}: the proof file's process sent something other than a statement"}
    return {"path": str(path), "name": path.name, "statement": message["statement"], "error": message["error"]}


class JudgeProcess:
    """One judge (:mod:`toolkit.proof.judge`): a ``python -I`` child that decides statements sent to it, one file
    at a time, and never runs a proof file's code."""

    def __init__(self) -> None:
        self.log = tempfile.TemporaryFile()  # noqa: SIM115 - lives as long as the judge; closed by kill()
        env = {k: v for k, v in os.environ.items() if k != STRAYS_ENV}
        with signals_blocked():  # a signal during the fork's hooks would be lost (the judge unblocks them)
            self.proc = subprocess.Popen(judge_command(), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                         stderr=self.log, env=env, preexec_fn=child_dies_with_us())
        #: The file being judged: (index, path, seconds the file's own process took, when it was sent), or None.
        self.busy: tuple[int, Path, float, float] | None = None
        #: Whether the judge has said it is ready (it starts while the first files run).
        self.ready = False
        self.nonce = ""
        self.started = time.monotonic()

    def fileno(self) -> int:
        return self.proc.stdout.fileno()

    def take_ready(self) -> None:
        """Read the judge's first message (it has loaded what it uses); raise ToolkitError if it is not that."""
        message = None
        with contextlib.suppress(EOFError, ProtocolError, OSError):
            message = receive(self.proc.stdout)
        if not (isinstance(message, dict) and message.get("ready") is True):
            self.kill()
            raise ToolkitError(f"the proof checker's judge did not start: {self.tail() or 'no output'}")
        self.ready = True

    def wait_ready(self, timeout: float) -> None:
        """Wait until the judge has loaded everything it uses; raise ToolkitError if it does not start."""
        if not wait([self], timeout=timeout):
            self.kill()
            raise ToolkitError(f"the proof checker's judge did not start within {timeout:g} s")
        self.take_ready()

    def submit(self, index: int, path: Path, request: dict, spent: float) -> None:
        # a fresh nonce per request, made after the file's process ended: an answer that does not echo it (one to a
        # request that someone else wrote into the judge's input) is refused
        self.nonce = secrets.token_hex(16)
        send(self.proc.stdin, {**request, "nonce": self.nonce})
        self.busy = (index, path, spent, time.monotonic())

    def answer(self) -> dict:
        """The answer to the file being judged (raises EOFError or ProtocolError if the judge died)."""
        message = receive(self.proc.stdout)
        if message is None:
            raise EOFError
        if message.get("nonce") != self.nonce:
            raise ProtocolError("an answer to a request fabc check did not send (someone wrote to the judge)")
        return message

    def tail(self) -> str:
        with contextlib.suppress(OSError):
            self.log.seek(0)
            lines = self.log.read().decode("utf-8", "replace").strip().splitlines()
            return " | ".join(lines[-3:])
        return ""

    def kill(self) -> None:
        with contextlib.suppress(OSError):
            self.proc.kill()
        with contextlib.suppress(Exception):
            self.proc.wait(5)
        for stream in (self.proc.stdin, self.proc.stdout):
            with contextlib.suppress(OSError):
                stream.close()
        with contextlib.suppress(OSError):
            self.log.close()

    def close(self) -> None:
        """End the judge at the end of its input."""
        with contextlib.suppress(OSError):
            self.proc.stdin.close()
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(5)
        self.kill()


def _from_answer(path: Path, answer: dict, seconds: float) -> FileReport:
    try:
        results = tuple(ClaimResult.from_json(r) for r in answer.get("results") or [])
        errata = tuple(Erratum.from_json(e) for e in answer.get("errata") or [])
        markdown = answer.get("markdown")
        error = answer.get("error")
        titles = tuple(str(t) for t in answer.get("proofs") or [])
    except (KeyError, TypeError, ValueError) as exc:
        return FileReport(str(path), error=f"{path}: the judge's answer cannot be read: {exc}", seconds=seconds)
    return FileReport(str(path), results, errata, None if error is None else str(error),
                      markdown if isinstance(markdown, str) else None, seconds, (), titles)


class _Announced(dict):
    """The reports by index; each one set is handed to ``announce`` (a progress display) as it arrives."""

    def __init__(self, announce: Callable[[FileReport], None] | None) -> None:
        super().__init__()
        self._announce = announce

    def __setitem__(self, key: int, value: FileReport) -> None:
        super().__setitem__(key, value)
        if self._announce is not None:
            self._announce(value)


def run_files(files: list[Path], *, write: bool = True, jobs: int = 2, timeout: float = DEFAULT_TIMEOUT_S,
              on_report: Callable[[FileReport], None] | None = None) -> list[FileReport]:
    """Check each file: it runs in a worker process of its own (up to ``jobs`` at once, each file limited to
    ``timeout`` seconds in all), which only states its claims; ``jobs`` judges (:class:`JudgeProcess`, which
    start while the first files run) decide them, one file at a time each. Reports in the files' order. Markdown
    is written here, atomically, from the judges' answers. When files are still waiting once the first ``jobs``
    have started, the shared derivation is made here while those run (:func:`_derive_shared`), and the files
    started after it inherit it.  ``on_report`` is called with each file's report as it is judged (before the
    Markdown is written), for a progress display."""
    ctx = mp.get_context("fork")
    shared = False
    files = [Path(f) for f in files]
    pending = list(enumerate(files))
    jobs = max(1, jobs)
    running: dict = {}
    # files stated and waiting for a judge: (index, path, request, seconds their own process took); the time limit
    # counts those seconds and the judging, not the wait for a judge
    queue: list[tuple[int, Path, dict, float]] = []
    reports: dict[int, FileReport] = _Announced(on_report)
    judges: list[JudgeProcess] = []
    dumpable = not_dumpable()
    reaper = _Reaper()
    finished = False  # the loop ran to its end: idle judges are ended at their input's end, else killed at once
    try:
        # the judges start, and load what they use, while the first files run
        judges = [JudgeProcess() for _ in range(min(jobs, len(files)))]
        while pending or running or queue or any(j.busy for j in judges):
            while pending and len(running) < jobs:
                i, path = pending.pop(0)
                recv, send_end = ctx.Pipe(duplex=False)
                # not a daemon: a proof file may start processes of its own (it is killed with its group when done)
                proc = ctx.Process(target=_worker, args=(str(path), send_end, os.getpid()), daemon=False)
                with signals_blocked():  # a signal during the fork's hooks would be lost
                    proc.start()
                send_end.close()
                running[recv] = (i, path, proc, time.monotonic())
            if pending and not shared:  # the running files' time limits are looked at again right after
                _derive_shared()
                shared = True
            for j in judges:
                if j.ready and j.busy is None and queue:
                    i, path, request, spent = queue.pop(0)
                    try:
                        j.submit(i, path, request, spent)
                    except OSError:
                        reports[i] = FileReport(str(path), error=f"{path}: the judge died: {j.tail()}",
                                                seconds=spent)
                        j.busy = None
            ready = wait(list(running) + [j for j in judges if j.busy or not j.ready], timeout=0.2)
            for obj in ready:
                if isinstance(obj, JudgeProcess) and not obj.ready:
                    obj.take_ready()
                    continue
                if isinstance(obj, JudgeProcess):
                    i, path, spent, sent = obj.busy
                    seconds = spent + time.monotonic() - sent
                    try:
                        reports[i] = _from_answer(path, obj.answer(), seconds)
                        obj.busy = None
                    except (EOFError, ProtocolError, OSError) as exc:
                        why = str(exc) if isinstance(exc, ProtocolError) else "the judge died while checking the file"
                        reports[i] = FileReport(str(path), error=f"{path}: {why} ({obj.tail() or 'no output'})",
                                                seconds=seconds)
                        judges[judges.index(obj)] = _restart(obj)
                    continue
                i, path, proc, started = running.pop(obj)
                try:
                    data = obj.recv_bytes(MAX_MESSAGE)
                except (EOFError, OSError):
                    proc.join(5)
                    reports[i] = _died(str(path), proc, time.monotonic() - started)
                else:
                    queue.append((i, path, _request(path, data), time.monotonic() - started))
                obj.close()
                _kill_group(proc)
                proc.join(5)
            now = time.monotonic()
            for conn, (i, path, proc, started) in list(running.items()):
                if now - started > timeout:
                    _kill_group(proc)
                    proc.kill()
                    proc.join(5)
                    conn.close()
                    running.pop(conn)
                    reports[i] = _timed_out(path, timeout, now - started)
            for k, j in enumerate(judges):
                if not j.ready and now - j.started > JUDGE_START_S:
                    j.kill()
                    raise ToolkitError(f"the proof checker's judge did not start within {JUDGE_START_S:g} s")
                if j.busy is not None and j.busy[2] + now - j.busy[3] > timeout:
                    i, path, spent, sent = j.busy
                    reports[i] = _timed_out(path, timeout, spent + now - sent)
                    judges[k] = _restart(j)
        finished = True
    finally:
        for _conn, (_i, _path, proc, _s) in running.items():
            _kill_group(proc)
            proc.kill()
        for _conn, (_i, _path, proc, _s) in running.items():
            proc.join(5)
        for j in judges:
            if j.busy is None and finished:
                j.close()
            else:  # busy, or stopping early (an interrupt, an error): a judge still starting would take seconds
                j.kill()
        reaper.kill_orphans()
        restore_dumpable(dumpable)
    out = []
    with signals_held() as received:  # all the Markdown documents, or (interrupted before this point) none
        for i, path in enumerate(files):
            rep = reports[i]
            if write and rep.markdown is not None:
                target = Path(path).with_suffix(".md")
                write_atomic(target, rep.markdown)
                rep = FileReport(rep.path, rep.results, rep.errata, rep.error, rep.markdown, rep.seconds,
                                 (str(target),), rep.proofs)
            out.append(rep)
    if received:
        raise InterruptedAfterWrite(received[0], [Path(w) for rep in out for w in rep.written])
    return out


_PR_SET_CHILD_SUBREAPER, _PR_GET_CHILD_SUBREAPER = 36, 37


class _Reaper:
    """While proof files run, this process is a child subreaper (Linux): a process a file starts that leaves its
    group (``setsid``) and outlives the file's process is reparented here instead of to init, and is killed when the
    check ends (:meth:`kill_orphans`), so that nothing a file started keeps running."""

    def __init__(self) -> None:
        self.before = set(_children())
        self.previous: int | None = None
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            flag = ctypes.c_int(0)
            if libc.prctl(_PR_GET_CHILD_SUBREAPER, ctypes.byref(flag), 0, 0, 0) == 0:
                self.previous = flag.value
                libc.prctl(_PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)
        except (OSError, AttributeError):
            self.previous = None

    def kill_orphans(self) -> None:
        """Kill (and reap) every child of this process that was not one before the check began; repeat while
        killing them hands their own children to this process."""
        for _ in range(20):
            orphans = [pid for pid in _children() if pid not in self.before]
            if not orphans:
                break
            for pid in orphans:
                with contextlib.suppress(OSError):
                    os.kill(pid, signal.SIGKILL)
            for pid in orphans:
                with contextlib.suppress(OSError):
                    os.waitpid(pid, 0)
        if self.previous is not None:
            with contextlib.suppress(OSError, AttributeError):
                ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_CHILD_SUBREAPER, self.previous, 0, 0, 0)


def _children() -> list[int]:
    """The pids whose parent is this process, zombies too: they are reaped by the waitpid after the kill."""
    return children_of(os.getpid(), zombies=True)


#: Seconds a judge may take to start and load what it uses.
JUDGE_START_S = 120.0


def _timed_out(path: Path, timeout: float, seconds: float) -> FileReport:
    return FileReport(str(path), error=f"{path}: timed out after {timeout:g} s (fabc check --timeout SECONDS)",
                      seconds=seconds)


def _restart(j: JudgeProcess) -> JudgeProcess:
    """A new judge for the files still to come, in place of one that died or ran out of time."""
    j.kill()
    return JudgeProcess()


def payload(reports: list[FileReport]) -> dict[str, object]:
    """The ``fabc check --json`` document: files, claims and errata."""
    return {
        "ok": not any(rep.failed for rep in reports),
        "files": [{"path": rep.path, "error": rep.error, "seconds": round(rep.seconds, 3),
                   "proofs": list(rep.proofs)} for rep in reports],
        "claims": [c.to_json() for rep in reports for c in rep.results],
        "errata": [e.to_json() for rep in reports for e in rep.errata],
    }
