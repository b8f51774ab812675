"""A user's file (a design, a plant) runs in a child process that only *states* it; the answer crosses back as JSON.

:func:`run_file_child` forks a child of its own process group, with its own standard output (the file's prints go
to standard error), every descriptor of the parent closed but its pipe, interrupts left to the parent, and a time
limit the parent enforces (a file that ignores SIGALRM, loops or sleeps is killed with its group).  The child calls
``answer(path, request)`` (which runs the file and returns plain data) and sends the JSON back; whatever the file does
instead (raise, ``sys.exit``, ``os._exit``, crash with a signal, hang) is an error of the file, raised in the parent
as the caller's error class with a message naming the file.  No exit handler of the file runs.
"""

from __future__ import annotations

import contextlib
import faulthandler
import json
import multiprocessing as mp
import os
import signal
import sys
from collections.abc import Callable, Mapping
from multiprocessing.connection import wait
from pathlib import Path
from typing import Any

from toolkit.core.workers import die_with_parent, signals_blocked, unblock_signals

__all__ = ["MAX_ANSWER", "run_file_child"]

#: The largest answer read from a file's process (bytes).
MAX_ANSWER = 64 * 1024 * 1024

Answer = Callable[[Path, Mapping[str, Any]], dict[str, Any]]


def _close_inherited(keep: int) -> None:
    """Close every descriptor inherited from the parent but the standard three and ``keep``."""
    os.closerange(3, keep)
    try:
        top = max(int(os.sysconf("SC_OPEN_MAX")), 256)
    except (ValueError, OSError):
        top = 65536
    os.closerange(keep + 1, top)


def _child(path: str, request: dict, conn, parent_pid: int, answer: Answer, what: str) -> None:
    _close_inherited(conn.fileno())
    os.dup2(2, 1)  # the file's prints go to standard error: standard output is the command's own
    # Python's own stdout/stderr objects may write to descriptors just closed (a host that captures them, as pytest
    # does): bind them to the two descriptors the child has
    sys.stdout = open(1, "w", encoding="utf-8", errors="replace", closefd=False, buffering=1)  # noqa: SIM115
    sys.stderr = open(2, "w", encoding="utf-8", errors="replace", closefd=False, buffering=1)  # noqa: SIM115
    die_with_parent(parent_pid)
    with contextlib.suppress(OSError):
        os.setpgid(0, 0)  # its own group: what the file forks is killed with it
    faulthandler.disable()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what an interrupt means
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    unblock_signals()
    try:
        data = answer(Path(path), request)
    except BaseException as exc:  # SystemExit from a thread, KeyboardInterrupt: the file's error all the same
        data = {"error": f"{path}: {type(exc).__name__}: {exc}"}
    try:
        conn.send_bytes(json.dumps(data, separators=(",", ":"), ensure_ascii=False).encode("utf-8"))
    except Exception as exc:
        with contextlib.suppress(Exception):
            conn.send_bytes(json.dumps({"error": f"{path}: the {what} cannot be sent back: {exc}"}).encode())
    finally:
        conn.close()
        os._exit(0)  # no exit handler of the file runs


def run_file_child(path: Path, answer: Answer, request: dict[str, Any], *, timeout: float,
                   error: type[Exception], what: str, timeout_hint: str) -> dict[str, Any]:
    """Run ``answer(path, request)`` in a child process (see the module's documentation) and return its JSON.

    Parameters
    ----------
    path : Path
        The user's file.
    answer : callable
        Runs in the child: reads the file and returns a JSON-able dict (``{"error": message}`` for the file's own
        mistakes).
    request : dict
        Handed to ``answer``.
    timeout : float
        Seconds before the child's group is killed.
    error : type
        The exception raised here for the file's errors (``DesignError``, ``PlantError``).
    what : str
        What the file declares (``"design"``, ``"plant"``), for the messages.
    timeout_hint : str
        Said after a time-out (which variable sets the limit, what such a file should do).

    Raises
    ------
    error
        The answer's ``error``, or what the file's process did instead of answering (exit, signal, time limit).
    """
    ctx = mp.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(str(path), request, send, os.getpid(), answer, what), daemon=False)
    with signals_blocked():  # a signal during the fork's hooks would be lost
        proc.start()
    send.close()
    try:
        if not wait([recv], timeout=timeout):
            raise error(f"{path}: the {what} file ran for more than {timeout:g} s {timeout_hint}")
        try:
            data = recv.recv_bytes(MAX_ANSWER)
        except (EOFError, OSError):
            proc.join(5)
            code = proc.exitcode
            if code is not None and code < 0:
                try:
                    how = f"was killed by {signal.Signals(-code).name}"
                except ValueError:
                    how = f"was killed by signal {-code}"
            else:
                how = f"exited with code {code} before declaring its {what} (os._exit?)"
            raise error(f"{path}: the {what} file's process {how}") from None
    finally:
        recv.close()
        with contextlib.suppress(OSError, TypeError):
            os.killpg(proc.pid, signal.SIGKILL)
        with contextlib.suppress(Exception):
            proc.kill()
        proc.join(5)
    try:
        reply = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        reply = None
    if not isinstance(reply, dict):
        raise error(f"{path}: the {what} file's process sent something other than a {what}")
    if "error" in reply:
        raise error(str(reply["error"]))
    return reply
