"""What every ``fabc`` command shares.

The exit codes (their table is in :mod:`toolkit.cli`'s docstring and the README), the console and its progress
display, an error's one-line message and exit code, and the loading of a scenario named on the command line.
"""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Callable, Iterator
from pathlib import Path

from rich.console import Console

from toolkit.core.errors import ToolkitValueError
from toolkit.core.labels import rich_text as _t

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_TOOL, EXIT_RUN_FAILED, EXIT_WRITE = 0, 1, 2, 3, 4, 5
EXIT_SIGINT, EXIT_SIGTERM = 130, 143


@contextlib.contextmanager
def _progress(*columns, **options) -> Iterator:
    """A Rich progress display (``rich.progress.Progress(*columns, **options)``) that is erased when the command
    fails or is interrupted inside it, so that the one line saying so is all that is left (on a terminal the display
    would stay; to a file or a pipe its last state would be printed)."""
    from rich.progress import Progress

    with Progress(*columns, **options) as bar:
        try:
            yield bar
        except BaseException:
            bar.live.transient = True
            raise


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
