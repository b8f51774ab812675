"""Reading a file the user named, trusting nothing about what it is.

A scenario, a ``--check`` JSON or a run folder's file is read only when it is a regular file (not a FIFO, which
would block forever, nor a device such as ``/dev/zero``, which never ends) of at most a stated size, so a wrong path
gives one message before any work instead of a hang or a process that eats memory.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from toolkit.errors import ToolkitError


class InputFileError(ToolkitError, ValueError):
    """The file cannot be used as input; the message starts with its path."""


def read_regular_file(path: str | os.PathLike[str], limit_bytes: int | None, *, follow_symlinks: bool = True) -> bytes:
    """The bytes of ``path``, which must be a regular file of at most ``limit_bytes`` bytes (``None``: any size).

    Raises :class:`InputFileError` naming the path: missing, unreadable, a folder, a FIFO or device, a symbolic link
    (when ``follow_symlinks`` is false), or too large.
    """
    path = Path(path)
    flags = os.O_RDONLY | os.O_NONBLOCK | (0 if follow_symlinks else os.O_NOFOLLOW)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise InputFileError(f"{path}: no such file") from None
    except OSError as exc:
        why = "a symbolic link" if not follow_symlinks and path.is_symlink() else exc.strerror or str(exc)
        raise InputFileError(f"{path}: cannot be read: {why}") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise InputFileError(f"{path}: a folder, not a file")
        if not stat.S_ISREG(info.st_mode):
            raise InputFileError(f"{path}: not a regular file (a FIFO, socket or device); name a plain file")
        if limit_bytes is not None and info.st_size > limit_bytes:
            raise InputFileError(f"{path}: {info.st_size} bytes, more than the {limit_bytes} bytes such a file may "
                                 "have")
        chunks, total = [], 0
        while True:  # read in pieces, so that signals are handled and a file that grows is still bounded
            chunk = os.read(fd, 1 << 20)
            if not chunk:
                break
            total += len(chunk)
            if limit_bytes is not None and total > limit_bytes:
                raise InputFileError(f"{path}: more than the {limit_bytes} bytes such a file may have")
            chunks.append(chunk)
        return b"".join(chunks)
    except OSError as exc:
        raise InputFileError(f"{path}: cannot be read: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
