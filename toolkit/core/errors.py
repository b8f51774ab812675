"""The toolkit's error hierarchy: every error it raises on purpose derives from :class:`ToolkitError`.

Each keeps its standard parent (``ValueError`` for bad input, ``RuntimeError`` for a tool or a run that failed,
``OSError`` for a failed write), so ``except ValueError`` still works.  The CLI turns only :class:`ToolkitError` and
``OSError`` into one-line messages and exit codes; anything else is a bug of ours and shows its traceback.
"""

from __future__ import annotations

import traceback
from pathlib import Path

__all__ = ["ToolkitError", "ToolkitRuntimeError", "ToolkitTypeError", "ToolkitValueError", "deepest_frame"]


class ToolkitError(Exception):
    """Base of every error the toolkit raises on purpose (its message is for the user)."""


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
