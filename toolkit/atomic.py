"""Writing files whole or not at all."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def write_atomic(path: str | os.PathLike[str], data: str | bytes, *, keep_unchanged: bool = False,
                 mode: int | None = None) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and an atomic rename.

    ``keep_unchanged``: an existing file with identical content is left untouched (its mtime too), so build
    caches keyed on sources see no change.  ``mode`` sets the permission bits (default: as ``mkstemp`` makes them,
    widened to 0o644).
    """
    path = Path(path)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    if keep_unchanged and path.is_file() and path.read_bytes() == raw:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644 if mode is None else mode)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
