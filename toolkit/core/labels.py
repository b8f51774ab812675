"""Names and labels a user gives, and any text that reaches a terminal: no control characters, no markup.

A scenario's ``name`` is printed in a progress bar, a table title and a report; a design's description and a
parameter's unit likewise.  Two things can go wrong with such a string:

* **control characters**: ESC starts an ANSI sequence that recolours, moves or clears the terminal (``\\x1b[2J``) or
  sets its title; C1 characters (``\\x9b`` is a one-byte CSI) do the same on some terminals; a newline or a tab
  breaks a one-line message; DEL, NUL and BEL have no business in a name; and the Unicode bidi overrides and
  line separators rearrange or split what is shown.  :func:`check_label` refuses them in what the user names
  (:func:`forbidden_character` says which and where);
* **Rich markup**: ``[red]`` is a colour and ``[/bold]`` a closing tag that raises ``MarkupError``.  Text that is not
  the toolkit's own goes through :func:`rich_text` before it reaches Rich, which escapes the markup and shows every
  control character as an escape (``\\x1b``), so a path or a message that holds one (paths may hold anything) is
  shown, not obeyed.
"""

from __future__ import annotations

import unicodedata

from toolkit.core.errors import ToolkitValueError

__all__ = ["LabelError", "check_label", "forbidden_character", "label_problem", "printable", "rich_text"]

#: Characters that are not control characters by Unicode's category but act like them on a terminal: the bidi
#: embeddings, overrides and isolates, and the line and paragraph separators.
_LAYOUT = frozenset("\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069\u2028\u2029")


class LabelError(ToolkitValueError):
    """A name or label holds a control character; the message names the key, the character and its position."""


def _forbidden(c: str) -> bool:
    return unicodedata.category(c) == "Cc" or c in _LAYOUT  # Cc: C0 (incl. tab, newline), DEL and C1


def forbidden_character(text: str) -> tuple[int, str] | None:
    """The position (from 1) and description of the first control character in ``text``, or ``None``."""
    for i, c in enumerate(text, 1):
        if _forbidden(c):
            code = ord(c)
            if c == "\x1b":
                what = "ESC, which starts an ANSI escape sequence"
            elif 0x80 <= code <= 0x9F:
                what = "a C1 control character"
            elif code == 0x7F:
                what = "DEL"
            elif c in _LAYOUT:
                what = unicodedata.name(c, "a layout control").lower()
            else:
                what = {"\t": "a tab", "\n": "a newline", "\r": "a carriage return", "\x00": "NUL"}.get(
                    c, "a C0 control character")
            return i, f"U+{code:04X} ({what})"
    return None


def printable(text: str) -> str:
    """``text`` with every control character written as a Python escape (``\\x1b``, ``\\u202e``), so that showing
    it shows what it holds."""
    if not any(_forbidden(c) for c in text):
        return text
    return "".join(c.encode("unicode_escape").decode("ascii") if _forbidden(c) else c for c in text)


def rich_text(value: object) -> str:
    """``str(value)`` made safe for Rich markup: control characters shown as escapes (:func:`printable`), then
    Rich's markup escaped (``[`` before a tag becomes ``\\[``)."""
    from rich.markup import escape

    return escape(printable(str(value)))


def label_problem(value: str) -> str | None:
    """What is wrong with ``value`` as a name or label (it holds a control character: which, where), or ``None``."""
    found = forbidden_character(value)
    if found is None:
        return None
    position, what = found
    return (f"holds the control character {what} at character {position}; names and labels are shown on terminals "
            "and in reports: use printable characters only")


def check_label(value: str, key: str) -> str:
    """``value`` if it holds no control character, else :class:`LabelError` naming ``key``.

    Parameters
    ----------
    value : str
        A name or label the user gave (a scenario's ``name``, a design's description, a unit).
    key : str
        Where it was given, for the message (``name``, ``obstacles[0].name``, ``path:line: description``).
    """
    problem = label_problem(value)
    if problem is not None:
        raise LabelError(f'{key} = "{printable(value)}": {problem}')
    return value
