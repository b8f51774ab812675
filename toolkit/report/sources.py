"""Where each value of a scenario file comes from: the source tags and comments of its TOML text.

A scenario file says where a value comes from in a comment, with one of three tags:

* ``[paper]``: printed in the paper (its equation or section is in the comment);
* ``[fitted]``: fitted to a printed result (the comment says to which, and how);
* ``[assumed]``: chosen by us where the paper is silent (the comment says why).

A tag in a key's own line comment (``c = 30.0  # mm; [fitted] to Table 3``) applies to that key; a tag in a block of
comment lines applies to every key of the same table that follows it, up to the next blank line, block comment or
table header.  A key without a tag has the source ``None`` (shown as "not stated").  The comments themselves are
kept, so a report can carry them over beside the values.  Only comments are read here: the values come from the
parsed scenario (:mod:`toolkit.sim.scenario`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["SOURCES", "ValueSource", "value_sources"]

SOURCES: tuple[str, ...] = ("paper", "fitted", "assumed")
"""The source tags, as written in comments between brackets."""

_TAG = re.compile(r"\[(paper|fitted|assumed)\]")
_HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\-\s\"]+?)\s*\]\]?\s*(#.*)?$")
_KEY = re.compile(r"^\s*([A-Za-z0-9_\-]+)\s*=")


@dataclass(frozen=True)
class ValueSource:
    """The source of one value: ``source`` (one of :data:`SOURCES`, or ``None``) and the comments about it:
    ``block`` (the comment lines above it, shared with the keys that follow) and ``own`` (its line's comment)."""

    source: str | None
    block: str
    own: str

    @property
    def comment(self) -> str:
        """Both comments, block first."""
        return " ".join(x for x in (self.block, self.own) if x)


def _comment_of(line: str) -> str | None:
    """The comment of a TOML line (text after a ``#`` outside a string), or ``None``."""
    quote: str | None = None
    for k, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return line[k + 1:].strip()
    return None


def _tag(text: str) -> str | None:
    m = _TAG.search(text)
    return m.group(1) if m else None


def value_sources(text: str) -> dict[str, ValueSource]:
    """``{dotted key: ValueSource}`` for every ``key = value`` line of the scenario text ``text``.

    Keys are dotted by table: ``robot.c``, ``controller.fuzzy.k1_max``, ``followers.1.x0`` (array-of-tables entries
    numbered from 1).  Multi-line values are not followed (scenario values are one line each).
    """
    out: dict[str, ValueSource] = {}
    table = ""
    counts: dict[str, int] = {}
    block: list[str] = []
    after_key = False
    for raw in text.splitlines():
        line = raw.strip()
        if not line:
            block, after_key = [], False
            continue
        if line.startswith("#"):
            if after_key:  # a comment after keys starts a new block
                block, after_key = [], False
            block.append(line[1:].strip())
            continue
        header = _HEADER.match(line)
        if header and not _KEY.match(line):
            name = header.group(2).replace('"', "").strip()
            if header.group(1) == "[[":
                counts[name] = counts.get(name, 0) + 1
                table = f"{name}.{counts[name]}"
            else:
                table = name
            block = []
            continue
        key = _KEY.match(line)
        if not key:
            continue
        after_key = True
        own = _comment_of(raw) or ""
        block_text = " ".join(block)
        source = _tag(own) or _tag(block_text)
        dotted = f"{table}.{key.group(1)}" if table else key.group(1)
        untag = _TAG.sub(lambda m: m.group(1), block_text), _TAG.sub(lambda m: m.group(1), own)
        out[dotted] = ValueSource(source, *untag)
    return out
