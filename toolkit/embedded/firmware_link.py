"""The host's end of ``fabc firmware``'s line protocol (:mod:`toolkit.embedded.firmware`): :class:`FirmwareLink`
talks to one running firmware (the host build, or QEMU), :class:`_FirmwareStep` is the design's step answered by it.

The firmware is a child process started through :mod:`toolkit.core.workers` in a session of its own and stopped with
everything it started on any error or interrupt; every reply has a time limit.
"""

from __future__ import annotations

import os
import select
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from toolkit.core.errors import ToolkitRuntimeError
from toolkit.embedded.firmware_errors import FirmwareError, FirmwareStepError, FirmwareTimeoutError

__all__ = ["MAX_REPLY_CHARS", "FirmwareLink"]

#: The longest reply line read (a reply is a few hundred characters).
MAX_REPLY_CHARS = 1 << 16


class FirmwareLink:
    """The host's end of the protocol with one running firmware (a child process: the host build, or QEMU).

    It is started through :func:`toolkit.core.workers.spawn` in a session of its own (a Ctrl-C in the terminal reaches
    only this process, which stops it), its standard error goes to a file, and every reply must come within
    ``timeout_s`` seconds.  Use it as a context manager: leaving the block stops the child with everything it
    started (:func:`toolkit.core.workers.stop`), whatever happened.
    """

    def __init__(self, argv: Sequence[str], timeout_s: float, stderr_path: Path, what: str) -> None:
        self.argv = list(argv)
        self.timeout_s = float(timeout_s)
        self.stderr_path = Path(stderr_path)
        self.what = what
        self._buffer = b""
        self.proc: subprocess.Popen | None = None
        self.requests = 0

    def __enter__(self) -> FirmwareLink:
        from toolkit.core.workers import spawn

        with open(self.stderr_path, "wb") as err:
            try:
                self.proc = spawn(self.argv, new_session=True, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  stderr=err, bufsize=0)
            except OSError as exc:
                raise FirmwareError(f"{self.what} could not be started: {exc}") from None
        return self

    def __exit__(self, *exc: object) -> None:
        from toolkit.core.workers import stop

        if self.proc is not None:
            stop(self.proc)

    def _stderr_tail(self) -> str:
        try:
            text = self.stderr_path.read_bytes()[-2000:].decode("utf-8", "replace").strip()
        except OSError:
            return ""
        return f"; its standard error: {text}" if text else ""

    def _ended(self, during: str) -> FirmwareError:
        assert self.proc is not None
        try:
            code = self.proc.wait(2.0)
        except subprocess.TimeoutExpired:
            code = None
        how = "closed its output" if code is None else (f"was killed by signal {-code}" if code < 0 else
                                                        f"ended with exit status {code}")
        partial = self._buffer.decode("utf-8", "replace").strip()
        said = f" after writing {partial[:300]!r}" if partial else ""
        return FirmwareError(f"{self.what} {how}{said} {during}{self._stderr_tail()}")

    def send(self, line: str) -> None:
        """Write one request (a line)."""
        assert self.proc is not None and self.proc.stdin is not None
        data = (line + "\n").encode("ascii")
        try:
            os.write(self.proc.stdin.fileno(), data)
        except (BrokenPipeError, ConnectionResetError):
            raise self._ended(f"before request {self.requests + 1} ({line[:40]}...)") from None
        self.requests += 1

    def reply(self, during: str) -> str:
        """The next line of the firmware's output, within the time limit.

        Raises
        ------
        FirmwareTimeoutError
            No whole line came within ``timeout_s`` seconds (the firmware hangs); the caller's ``with`` stops it.
        FirmwareError
            The firmware ended, closed its output, or wrote a line longer than :data:`MAX_REPLY_CHARS`.
        """
        assert self.proc is not None and self.proc.stdout is not None
        fd = self.proc.stdout.fileno()
        deadline = time.monotonic() + self.timeout_s
        while b"\n" not in self._buffer:
            if len(self._buffer) > MAX_REPLY_CHARS:
                raise FirmwareError(f"{self.what} wrote more than {MAX_REPLY_CHARS} characters without a line end "
                                    f"{during}")
            left = deadline - time.monotonic()
            if left <= 0:
                raise FirmwareTimeoutError(f"{self.what} did not answer within {self.timeout_s:g} s {during}; it "
                                           "was stopped (--timeout sets the limit of one reply)"
                                           f"{self._stderr_tail()}")
            ready, _, _ = select.select([fd], [], [], left)
            if not ready:
                continue
            chunk = os.read(fd, 65536)
            if not chunk:
                raise self._ended(during)
            self._buffer += chunk
        line, self._buffer = self._buffer.split(b"\n", 1)
        return line.decode("ascii", "replace").strip()

    def request(self, line: str, during: str) -> str:
        """:meth:`send` then :meth:`reply`."""
        self.send(line)
        return self.reply(during)

    def finish(self) -> None:
        """Ask the firmware to end (``Q``) and check that it does, with status 0."""
        assert self.proc is not None
        answer = self.request("Q", "at the end of the run")
        if answer != "BYE":
            raise FirmwareError(f"{self.what} answered {answer[:200]!r} to the end of the run (expected BYE)")
        try:
            code = self.proc.wait(self.timeout_s)
        except subprocess.TimeoutExpired:
            raise FirmwareTimeoutError(f"{self.what} did not end within {self.timeout_s:g} s after the run") from None
        if code != 0:
            raise self._ended("at the end of the run")


class _FirmwareStep:
    """The design's step as :func:`toolkit.sim.simulation._simulate_design` calls it, answered by the firmware: the
    measurements go to it, the commands and the states it reports come back (the states the host passes back are
    checked to be those; they are the firmware's own)."""

    def __init__(self, link: FirmwareLink, controller: Any, n_followers: int, sample_time: float) -> None:
        prog = controller.program
        self.link = link
        self.nf = n_followers
        self.nout = len(prog.output_names)
        self.ns = len(prog.state_names)
        self.sample_time = sample_time
        self.calls = 0
        self.states: list[tuple[float, ...] | None] = [None] * n_followers
        self.ticks: list[int] = []
        self.stack: list[int] = []

    def __call__(self, *args: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        from toolkit.control.step import POSE, SIGNALS

        nmeas = len(SIGNALS) + len(POSE)
        i = self.calls % self.nf
        k = self.calls // self.nf
        self.calls += 1
        where = f"at sample {k} (t = {k * self.sample_time:.6g} s), follower {i + 1}"
        held = self.states[i]
        if held is not None and tuple(args[nmeas:nmeas + self.ns]) != held:
            raise ToolkitRuntimeError(f"the host passed follower {i + 1} another state than the firmware holds "
                                      f"{where}: the loop's calls are out of order")
        text = " ".join(repr(float(x)) for x in args[:nmeas])
        answer = self.link.request(f"S {i} {text}", where)
        parts = answer.split()
        if parts and parts[0] == "E":
            raise FirmwareStepError(f"{self.link.what}: the follower loop refused the sample {where}: "
                                    f"{' '.join(parts[1:])[:200]}")
        if len(parts) != 3 + self.nout + self.ns or parts[0] != "R":
            raise FirmwareError(f"{self.link.what} answered {answer[:200]!r} {where} (expected R and "
                                f"{2 + self.nout + self.ns} numbers)")
        try:
            values = [float(p) for p in parts[1:]]
        except ValueError:
            raise FirmwareError(f"{self.link.what} answered {answer[:200]!r} {where}: not numbers") from None
        ticks, stack = int(values[0]), int(values[1])
        if ticks >= 0:
            self.ticks.append(ticks)
        if stack >= 0:
            self.stack.append(stack)
        outs = tuple(values[2:2 + self.nout])
        nxt = tuple(values[2 + self.nout:])
        self.states[i] = nxt
        return outs, nxt
