"""What every ``fabc`` command shares.

The exit codes (their table is in :mod:`toolkit.cli`'s docstring and the README), the console and the progress of
long work (:func:`_work`: a display on a terminal, a line per phase off one), counts with their nouns
(:func:`counted`), an error's message and exit code, and the loading of a scenario named on the command line.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from rich.console import Console

from toolkit.core.errors import ToolkitValueError
from toolkit.core.labels import printable
from toolkit.core.labels import rich_text as _t

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_TOOL, EXIT_RUN_FAILED, EXIT_WRITE = 0, 1, 2, 3, 4, 5
EXIT_SIGINT, EXIT_SIGTERM = 130, 143


def _process_start() -> float:
    """When this process started, on the :func:`time.monotonic` clock: from its start time in ``/proc/self/stat``
    (Linux; the clock ticks after the boot, against ``CLOCK_BOOTTIME``), else now."""
    now = time.monotonic()
    try:
        fields = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
        ticks = int(fields[19])  # field 22, starttime
        since = time.clock_gettime(time.CLOCK_BOOTTIME) - ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError, AttributeError):
        return now
    return now - since if 0 <= since < 3600 * 24 * 365 else now


_STARTED = time.monotonic()


def start_command(as_the_program: bool) -> None:
    """Where :func:`command_seconds` counts from: the process's start when it is the program ``fabc`` (what
    ``time fabc ...`` measures, its imports included), else now (:func:`toolkit.cli.main` called in a process of
    its own, such as a test's)."""
    global _STARTED
    _STARTED = _process_start() if as_the_program else time.monotonic()


def command_seconds() -> float:
    """Seconds since the command started (:func:`start_command`)."""
    return time.monotonic() - _STARTED


def counted(n: int, noun: str, plural: str | None = None) -> str:
    """``1 claim``, ``2 claims``, ``0 claims``: a count with its noun in the number it needs (``plural``: when it
    is not the noun with an ``s``, as ``errata``)."""
    return f"{n} {noun if n == 1 else plural or noun + 's'}"


#: Off a terminal, a phase with a count says how far it is when it has said nothing for this long (a log or CI
#: shows a long sweep moving, not one line and then minutes of silence).
LOG_EVERY_S = 10.0


class Phase:
    """One phase of a command's work (see :func:`_work`), begun by :meth:`Work.phase`: a row of the display on a
    terminal; off one, the line that said it began. Ended by :meth:`end`, or by leaving its ``with`` block."""

    def __init__(self, work: Work, text: str, total: int | None, unit: str | None) -> None:
        self.work, self.text, self.total, self.unit = work, printable(text), total, unit
        self.done = 0
        self.detail: str | None = None  # the last words of its count (``best 0.12``)
        self.ended = False
        self._last_line = time.monotonic()
        self._task = None
        if work.bar is not None:
            self._task = work.bar.add_task(self.text, total=total, detail=self._count())
        else:
            work.log(self.text)

    def _count(self) -> str:
        if self.total is None:
            text = ""
        elif self.unit:
            text = f"{self.done}/{self.total} {self.unit}"
        else:
            text = f"{100 * self.done / self.total:.0f} %" if self.total else ""
        return ", ".join(t for t in (text, self.detail) if t)

    def update(self, done: int, total: int | None = None, detail: str | None = None) -> None:
        """``done`` of ``total`` (the phase's own when not given); ``detail``: a few words more (``best 0.12``).
        Off a terminal a line says so when the phase has said nothing for :data:`LOG_EVERY_S`."""
        self.done = done
        if total is not None:
            self.total = total
        if detail is not None:
            self.detail = detail
        if self._task is not None:
            self.work.bar.update(self._task, completed=done, total=self.total, detail=self._count())
        elif self.work.logging and time.monotonic() - self._last_line >= LOG_EVERY_S:
            self.log(f"{self.text}: {self._count()}")

    def log(self, text: str) -> None:
        """Off a terminal, a line of this phase (the time since the command started, then ``text``); on one,
        nothing (the display shows the phase)."""
        if self._task is None:
            self._last_line = time.monotonic()
            self.work.log(text)

    def end(self, text: str | None = None) -> None:
        """The phase is done: its row shows it, with its time; off a terminal, ``text`` is its last line."""
        if self.ended:
            return
        self.ended = True
        if self.unit is None and self.total:  # a share done: all of it now (a count stays the count it reached)
            self.done = self.total
        if self._task is not None:
            task = self.work.bar.tasks[self._task]  # a phase without a count: its bar full now
            total = task.total if task.total is not None else 1
            self.work.bar.update(self._task, total=total, completed=total, detail=self._count())
        elif text is not None:
            self.log(text)

    def __enter__(self) -> Phase:
        return self

    def __exit__(self, exc_type: object, exc: BaseException | None, tb: object) -> None:
        if exc is None:
            self.end()


class Work:
    """What :func:`_work` yields: begin phases (:meth:`phase`), print messages (:meth:`print`)."""

    def __init__(self, console: Console, bar, logging: bool) -> None:
        self.console, self.bar, self.logging = console, bar, logging

    def phase(self, text: str, total: int | None = None, unit: str | None = None) -> Phase:
        """Begin a phase: ``text`` says what it does (plain text, not markup); ``total``: how many ``unit`` (``runs``)
        it has to do, or without ``unit`` the steps of a bar shown in per cent; ``None``: no count."""
        return Phase(self, text, total, unit)

    def print(self, *objects, **options) -> None:
        """A message (Rich markup), above the display on a terminal."""
        self.console.print(*objects, **options)

    def log(self, text: str) -> None:
        """Off a terminal, one line: the time since the command started, then ``text`` (plain text, never cut)."""
        if self.logging and self.bar is None:
            self.console.print(f"[{command_seconds():.1f} s] {printable(text)}", markup=False, highlight=False,
                               soft_wrap=True, emoji=False)


@contextlib.contextmanager
def _work(console: Console, *, transient: bool = False, log: bool = True) -> Iterator[Work]:
    """The progress of a long command, on ``console`` (standard error), for every command the same.

    On a terminal, a Rich display: a row per phase (a spinner, what it does, a bar with its count when it has one,
    its time); it stays when the command succeeds (``transient``: it is erased then too), and is erased when the
    command fails or is interrupted inside it, so that the one line saying so is all that is left. Off a terminal
    (a log, CI) no display, whose last frame would be printed cut to the width: a line as each phase begins, with
    the time since the command started (``[12.3 s] simulating case_a with bc``), and a line of its count when it
    has said nothing for :data:`LOG_EVERY_S`; ``log=False``: nothing (a short command off a terminal prints its
    result, or its one error, alone)."""
    if not console.is_terminal:
        yield Work(console, None, log)
        return
    from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
    from rich.table import Column

    # the descriptions as plain text (markup=False): "[/bold]" in a name is not a closing tag, nor "{x}" a field;
    # the description and the count give way on a narrow terminal (cut with an ellipsis), never the time: the
    # spinner, the bar (20), the count (at most 28), the time (7) and the gaps take 60 columns
    def cut(width: int) -> Column:
        return Column(no_wrap=True, overflow="ellipsis", max_width=width)

    with Progress(SpinnerColumn(finished_text="✓"),
                  TextColumn("{task.description}", markup=False, table_column=cut(max(16, console.width - 60))),
                  BarColumn(bar_width=20), TextColumn("{task.fields[detail]}", markup=False, table_column=cut(28)),
                  TimeElapsedColumn(), console=console, transient=transient) as bar:
        try:
            yield Work(console, bar, log)
        except BaseException:
            bar.live.transient = True
            raise


def _say_replacing(console: Console, places: Sequence[Path], option: str = "--out") -> None:
    """The note that an output's place holds an earlier output, which the command replaces when its own is written
    whole (:meth:`toolkit.core.atomic.Outputs.replaces`): never replaced without a word."""
    if places:
        many = len(places) > 1
        console.print(f"note: {' and '.join(_t(p) for p in places)} {'hold' if many else 'holds'} an earlier output, "
                      f"replaced once this command's outputs are written whole (another {option} keeps "
                      f"{'them' if many else 'it'})", soft_wrap=True, highlight=False)


def _console(**options) -> Console:
    """A Rich console for the CLI's messages.  Every string that is not the CLI's own goes through
    :func:`toolkit.core.labels.rich_text` (markup escaped, control characters shown as escapes); emoji codes are off,
    so a name such as ``:x:`` is printed as written."""
    return Console(emoji=False, **options)


def _controller_list(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",")]
    if not names or any(not n for n in names):
        raise ToolkitValueError(f"--controllers {text!r}: give comma-separated controllers (bc, fabc, a "
                                f"design file ...)")
    return names


def _scenario(arg: str, args: argparse.Namespace | None = None):
    """A scenario file, or the name of a built-in one (``case_a``, ``case_b``).

    A design file the scenario names outside its own folder runs only with ``--trust-design`` or when the command
    line names the same file (``--controller FILE``); with ``--controller`` given, the scenario's own design is
    never loaded (the command runs the one named)."""
    from toolkit.scenarios import scenario_argument
    from toolkit.sim.scenario import load_scenario

    override = getattr(args, "controller", None)
    listed = getattr(args, "controllers", None)
    named = [override] if override else (list(_controller_list(listed)) if listed else [])
    trusted = frozenset(Path(n).resolve() for n in named if n.endswith(".py"))
    return load_scenario(scenario_argument(arg), load_design=not override,
                         trust_design=bool(getattr(args, "trust_design", False)), trusted=trusted)


def _say_design(console: Console, scenario) -> None:
    """One line naming the design file whose code a command runs (not for the package's own designs)."""
    from toolkit.control.design import is_package_design

    file = scenario.controller.file
    if file is not None and not is_package_design(Path(file)):
        console.print(f"running the design file {_t(str(file))} (its code runs in a child process)", soft_wrap=True)


def exit_code(exc: BaseException) -> int:
    """The exit code for an error that ended a command (see the module docstring)."""
    from toolkit.codegen.c_code import BuildError, CompilerNotFoundError, CompilerTimeoutSettingError
    from toolkit.core.atomic import NonFiniteError, OutputPlaceError, WriteError
    from toolkit.core.boundary import BoundaryError
    from toolkit.sim.fastsim import CompiledPathUnavailableError
    from toolkit.sim.simulation import SimulationDivergedError

    if isinstance(exc, CompilerTimeoutSettingError):
        return EXIT_BAD_INPUT
    if isinstance(exc, SimulationDivergedError | NonFiniteError):
        return EXIT_RUN_FAILED
    from toolkit.core.workers import WorkerDiedError
    from toolkit.sim.sweep import ClusterUnavailableError

    if isinstance(exc, WorkerDiedError):
        return EXIT_RUN_FAILED
    if isinstance(exc, CompilerNotFoundError | BuildError | CompiledPathUnavailableError | ClusterUnavailableError
                  | BoundaryError):  # compiled code that does not fit its caller: a tool failed, never called
        return EXIT_TOOL
    if isinstance(exc, OutputPlaceError):
        return EXIT_BAD_INPUT
    if isinstance(exc, WriteError):
        return EXIT_WRITE
    if isinstance(exc, OSError):
        # a file named on the command line that cannot be read is bad input; anything else is a write failure
        return EXIT_BAD_INPUT if isinstance(exc, FileNotFoundError | IsADirectoryError | NotADirectoryError) \
            else EXIT_WRITE
    return EXIT_BAD_INPUT


def _fail(console: Console, exc: BaseException) -> int:
    """The error's message (each of its lines, :func:`toolkit.core.errors.message_lines`, on one line, unbroken) and
    its exit code."""
    from toolkit.core.errors import message_lines

    first, *more = message_lines(exc)
    if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in first:
        first = f"{exc.filename}: {first}"
    console.print("\n".join([f"[red]error:[/red] {_t(first)}", *map(_t, more)]), soft_wrap=True)  # paths unbroken
    return exit_code(exc)


#: What the commands catch and turn into one message and an exit code: the toolkit's own errors (bad input, failed
#: tools, failed runs, failed writes: every one derives from toolkit.core.errors.ToolkitError) and the operating
#: system's.
#: Anything else is a bug of ours and keeps its traceback.
def _expected_errors() -> tuple[type[BaseException], ...]:
    from toolkit.core.errors import ToolkitError

    return (ToolkitError, OSError)


def _pdf_note(console: Console, engines: list[str] | None = None) -> Callable:
    """The ``on_pdf`` callback of the report writers: says when ``auto`` fell back from Chromium to WeasyPrint, and
    appends the engine that printed the PDF to ``engines``."""
    def note(result) -> None:
        if engines is not None:
            engines.append(result.engine)
        if result.fallback:
            console.print(f"[yellow]note:[/yellow] {_t(result.fallback)}")
    return note
