"""The toolkit's error hierarchy: every error it raises on purpose derives from :class:`ToolkitError`.

Each keeps its standard parent (``ValueError`` for bad input, ``RuntimeError`` for a tool or a run that failed,
``OSError`` for a failed write), so ``except ValueError`` still works.  The CLI turns only :class:`ToolkitError` and
``OSError`` into one-line messages and exit codes; anything else is a bug of ours and shows its traceback.
"""

from __future__ import annotations

import traceback
from collections.abc import Sequence
from pathlib import Path

__all__ = ["ToolkitError", "ToolkitRuntimeError", "ToolkitTypeError", "ToolkitValueError", "deepest_frame", "listing",
           "message_lines"]


class ToolkitError(Exception):
    """Base of every error the toolkit raises on purpose (its message is for the user).

    A message of several problems states its lines (:func:`listing`): the CLI shows each on a line of its own, and
    what a line holds (a newline in a key the user wrote) as escapes, never as a line break of its own."""

    #: The message's lines, when it has several: a head and a line per problem (:func:`message_lines`).
    lines: tuple[str, ...] | None = None


def listing(error: ToolkitError, lines: Sequence[str]) -> ToolkitError:
    """``error``, whose message is ``lines`` joined by newlines, with its :attr:`~ToolkitError.lines` set."""
    error.lines = tuple(lines)
    return error


def message_lines(exc: BaseException) -> list[str]:
    """An error's message as the lines to show: its :attr:`~ToolkitError.lines` when it states them, else its
    message as one line (a newline in it is a character to show as an escape)."""
    lines = getattr(exc, "lines", None)
    return list(lines) if lines else [str(exc)]


class ToolkitValueError(ToolkitError, ValueError):
    """Bad input: a value, file, option or setting the user gave; the message names it and what is allowed."""


class ToolkitRuntimeError(ToolkitError, RuntimeError):
    """A run or a tool failed (the message says what and where)."""


class ToolkitTypeError(ToolkitError, TypeError):
    """An argument of the wrong kind given to a public function."""


def deepest_frame(exc: BaseException, path: str | Path) -> traceback.FrameSummary | None:
    """The deepest frame of ``exc``'s traceback inside the file ``path`` (a user's proof or design file), or
    ``None``: where in that file the error arose."""
    target = Path(path).resolve()
    found = None
    for frame in traceback.extract_tb(exc.__traceback__):
        if Path(frame.filename).resolve() == target:
            found = frame
    return found
