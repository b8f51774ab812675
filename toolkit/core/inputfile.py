"""Reading a file the user named, or a cache file, trusting nothing about what it is.

A scenario, a ``--check`` JSON, a run folder's file or an entry of a cache is read only when it is a regular file
(not a FIFO, which would block ``open`` forever, nor a device such as ``/dev/zero``, which never ends) of at most a
stated size, so a wrong path gives one message before any work instead of a hang or a process that eats memory.
The file is opened with ``O_NONBLOCK`` (a FIFO opens at once instead of waiting for a writer) and, where a link
has no business being, ``O_NOFOLLOW``; what was opened is then checked with ``fstat``, so the check and the read
are of the same file.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import stat
from collections.abc import Iterator
from pathlib import Path

from toolkit.core.errors import ToolkitError

__all__ = ["InputFileError", "MissingInputFileError", "open_regular_file", "read_regular_file",
           "sha256_regular_file"]


class InputFileError(ToolkitError, ValueError):
    """The file cannot be used as input; the message starts with its path.

    ``path`` is the file and ``reason`` what is wrong with it (the message without the path and without advice, for
    a caller that words its own message: a cache entry is not the user's to fix).
    """

    def __init__(self, path: str | os.PathLike[str], reason: str, advice: str = "") -> None:
        super().__init__(f"{path}: {reason}{advice}")
        self.path = Path(path)
        self.reason = reason


class MissingInputFileError(InputFileError):
    """There is no file at the path (a cache's "not stored yet", which is no damage)."""


@contextlib.contextmanager
def open_regular_file(path: str | os.PathLike[str], limit_bytes: int | None, *,
                      follow_symlinks: bool = True) -> Iterator[tuple[int, os.stat_result]]:
    """``(fd, fstat)`` of ``path`` opened read-only without blocking, within the block; closed after it.

    Raises :class:`InputFileError` naming the path (:class:`MissingInputFileError` if there is none): unreadable,
    a folder, a FIFO, socket or device, a symbolic link (when ``follow_symlinks`` is false), or larger than
    ``limit_bytes`` (``None``: any size).  Errors of reading inside the block are the caller's.
    """
    path = Path(path)
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0) | (0 if follow_symlinks else os.O_NOFOLLOW)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise MissingInputFileError(path, "no such file") from None
    except OSError as exc:
        if not follow_symlinks and path.is_symlink():
            raise InputFileError(path, "a symbolic link, not a regular file") from None
        raise InputFileError(path, f"cannot be read: {exc.strerror or exc}") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise InputFileError(path, "a folder, not a regular file")
        if not stat.S_ISREG(info.st_mode):
            raise InputFileError(path, "not a regular file (a FIFO, socket or device)", "; name a plain file")
        if limit_bytes is not None and info.st_size > limit_bytes:
            raise InputFileError(path, f"{info.st_size} bytes, more than the {limit_bytes} bytes such a file may "
                                 "have")
        yield fd, info
    finally:
        os.close(fd)


def _chunks(fd: int, path: Path, limit_bytes: int | None) -> Iterator[bytes]:
    total = 0
    while True:  # in pieces, so that signals are handled and a file that grows is still bounded
        try:
            chunk = os.read(fd, 1 << 20)
        except OSError as exc:
            raise InputFileError(path, f"cannot be read: {exc.strerror or exc}") from None
        if not chunk:
            return
        total += len(chunk)
        if limit_bytes is not None and total > limit_bytes:
            raise InputFileError(path, f"more than the {limit_bytes} bytes such a file may have")
        yield chunk


def read_regular_file(path: str | os.PathLike[str], limit_bytes: int | None, *, follow_symlinks: bool = True) -> bytes:
    """The bytes of ``path``, which must be a regular file of at most ``limit_bytes`` bytes (``None``: any size).

    Raises :class:`InputFileError` naming the path: missing (:class:`MissingInputFileError`), unreadable, a
    folder, a FIFO or device, a symbolic link (when ``follow_symlinks`` is false), or too large.
    """
    with open_regular_file(path, limit_bytes, follow_symlinks=follow_symlinks) as (fd, _):
        return b"".join(_chunks(fd, Path(path), limit_bytes))


def sha256_regular_file(path: str | os.PathLike[str], limit_bytes: int | None, *,
                        follow_symlinks: bool = True) -> str:
    """The hex SHA-256 of ``path``, read as :func:`read_regular_file` reads it but never held whole in memory."""
    digest = hashlib.sha256()
    with open_regular_file(path, limit_bytes, follow_symlinks=follow_symlinks) as (fd, _):
        for chunk in _chunks(fd, Path(path), limit_bytes):
            digest.update(chunk)
    return digest.hexdigest()
