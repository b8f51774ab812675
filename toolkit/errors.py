"""The toolkit's error hierarchy: every error it raises on purpose derives from :class:`ToolkitError`.

Each keeps its standard parent (``ValueError`` for bad input, ``RuntimeError`` for a tool or a run that failed,
``OSError`` for a failed write), so ``except ValueError`` still works.  The CLI turns only :class:`ToolkitError` and
``OSError`` into one-line messages and exit codes; anything else is a bug of ours and shows its traceback.
"""

from __future__ import annotations

__all__ = ["ToolkitError", "ToolkitRuntimeError", "ToolkitTypeError", "ToolkitValueError"]


class ToolkitError(Exception):
    """Base of every error the toolkit raises on purpose (its message is for the user)."""


class ToolkitValueError(ToolkitError, ValueError):
    """Bad input: a value, file, option or setting the user gave; the message names it and what is allowed."""


class ToolkitRuntimeError(ToolkitError, RuntimeError):
    """A run or a tool failed (the message says what and where)."""


class ToolkitTypeError(ToolkitError, TypeError):
    """An argument of the wrong kind given to a public function."""
