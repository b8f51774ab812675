"""Reading a fuzzy-system file's text, shared by every format's reader (:mod:`toolkit.fuzzy.files`' TOML,
:mod:`toolkit.fuzzy.fis`, :mod:`toolkit.fuzzy.fll`): a regular file within a size cap, UTF-8, a byte-order mark
dropped.  Below the readers, so that the format modules and the dispatcher by suffix need not import each other."""

from __future__ import annotations

from pathlib import Path

from toolkit.core.errors import ToolkitValueError

__all__ = ["MAX_BYTES", "read_text", "strip_bom"]

#: The largest fuzzy-system file read (bytes): a system of thousands of rules is far smaller.
MAX_BYTES = 4 << 20


def strip_bom(text: str) -> str:
    """``text`` without a UTF-8 byte-order mark (U+FEFF) at its start: a file saved "UTF-8 with BOM" reads as
    without."""
    return text[1:] if text.startswith("\ufeff") else text


def read_text(path: str | Path) -> str:
    """The UTF-8 text of a fuzzy-system file: a regular file of at most :data:`MAX_BYTES` bytes, or an error naming
    the path (:func:`toolkit.core.inputfile.read_regular_file`)."""
    from toolkit.core.inputfile import read_regular_file

    raw = read_regular_file(path, MAX_BYTES)
    try:
        return strip_bom(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ToolkitValueError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
