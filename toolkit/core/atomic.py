"""Outputs written whole or not at all, and never a NaN in them.

Every command that writes files goes through this module:

* :func:`write_atomic` writes one file: a temporary file in the same folder, ``fsync``, then ``rename``.
* :class:`Outputs` makes several files and folders one unit.  The command declares its outputs (for example the
  run folder ``runs/a_bc``, or ``runs/`` and the two report files of ``fabc reproduce``) *before* it starts
  working, so a folder that cannot be written, or that holds something that is not ours, is an error before
  anything is computed.  Everything is written into a hidden staging folder beside the outputs
  (``.fabc-stage-<pid>-<random>``, on the same file system), then :meth:`Outputs.commit` moves each entry into place
  by ``rename`` (an existing folder is swapped with ``renameat2(RENAME_EXCHANGE)`` where Linux offers it), with
  SIGINT and SIGTERM held back for those few system calls.  If anything fails or the process is interrupted
  before the commit, the staging folder is removed and nothing at the outputs' places has changed.  A staging
  folder left by a process that was killed (SIGKILL, power loss) is removed by the next command that writes
  beside it.
* :func:`check_finite` and :func:`dumps_json` are the one place where finiteness is checked before a number is
  written: a NaN or an infinity names the field it is in and is never written.

POSIX guarantees that each rename is atomic; the unit of several entries is atomic up to a crash of the machine
in the middle of the commit (then some entries are new and the others old, each of them whole).
"""

from __future__ import annotations

import ctypes
import errno
import json
import math
import os
import shutil
import signal
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from toolkit.core.errors import ToolkitError, ToolkitRuntimeError, ToolkitTypeError, ToolkitValueError

#: The file that marks a folder as written by fabc (so it may be replaced by a later run).
MARKER = ".fabc-output"
STAGE_PREFIX = ".fabc-stage-"


class WriteError(ToolkitError, OSError):
    """An output could not be written (full disk, file too large, no permission ...); names the output."""

    def __init__(self, err: int | None, message: str) -> None:
        super().__init__(message)
        self.errno = err


class NonFiniteError(ToolkitError, ValueError):
    """A value to be written is NaN or infinite; the message names the field."""


class OutputPlaceError(ToolkitError, ValueError):
    """An output's place cannot be used (a file where a folder is needed, a folder fabc did not write ...)."""


class InterruptedAfterWrite(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived while the outputs were being moved into place; they are complete."""

    def __init__(self, signum: int, paths: Sequence[Path]) -> None:
        super().__init__(signum)
        self.signum = signum
        self.paths = tuple(paths)


def _describe_os_error(exc: OSError) -> str:
    if exc.errno == errno.ENOSPC:
        return "no space left on the device"
    if exc.errno == errno.EFBIG:
        return "file too large (a file size limit was reached)"
    if exc.errno == errno.EDQUOT:
        return "disk quota exceeded"
    return exc.strerror or str(exc)


def write_atomic(path: str | os.PathLike[str], data: str | bytes, *, keep_unchanged: bool = False,
                 mode: int | None = None) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and an atomic rename.

    ``keep_unchanged``: an existing file with identical content is left untouched (its mtime too), so build
    caches keyed on sources see no change.  ``mode`` sets the permission bits (default: as ``mkstemp`` makes them,
    widened to 0o644).  An :class:`OSError` is raised as :class:`WriteError` naming ``path`` (never the temporary
    file); the temporary file is removed whatever happens, SIGINT and SIGTERM included.
    """
    path = Path(path)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    if keep_unchanged and path.is_file() and path.read_bytes() == raw:
        return
    tmp: str | None = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644 if mode is None else mode)
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise WriteError(exc.errno, f"cannot write {path}: {_describe_os_error(exc)}") from None
    finally:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)


# --------------------------------------------------------------------------------------------------
# Finiteness: the one check before anything is written
# --------------------------------------------------------------------------------------------------


def check_finite(value: object, where: str) -> None:
    """Raise :class:`NonFiniteError` if ``value`` (numbers, arrays, and dicts/lists/tuples of them) holds a NaN or
    an infinity; the message names the key path below ``where`` (``metrics.json: followers.follower_1.iae``)."""
    if isinstance(value, bool) or value is None or isinstance(value, str | int):
        return
    if isinstance(value, float | np.floating):
        if not math.isfinite(float(value)):
            raise NonFiniteError(f"{where}: is {float(value)}; only finite numbers are written")
        return
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc":
            bad = ~np.isfinite(value)
            if bad.any():
                index = tuple(int(i) for i in np.argwhere(bad)[0])
                raise NonFiniteError(f"{where}[{', '.join(map(str, index))}]: is {value[index]}; only finite "
                                     "numbers are written")
        return
    if isinstance(value, Mapping):
        for key, item in value.items():
            check_finite(item, f"{where}.{key}" if where else str(key))
        return
    if isinstance(value, list | tuple):
        for k, item in enumerate(value):
            check_finite(item, f"{where}[{k}]")


def dumps_json(document: object, where: str) -> str:
    """``document`` as indented JSON, after :func:`check_finite` (``where`` names it in errors)."""
    check_finite(document, where)
    return json.dumps(document, indent=2, allow_nan=False, default=_json_default)


def _json_default(value: object) -> object:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple | set | frozenset):
        return list(value)
    raise ToolkitTypeError(f"{type(value).__name__} is not JSON-serialisable")


# --------------------------------------------------------------------------------------------------
# Several outputs as one unit
# --------------------------------------------------------------------------------------------------


def _renameat2_exchange() -> object | None:
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    return fn


_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _exchange(a: Path, b: Path) -> bool:
    """Swap ``a`` and ``b`` atomically (Linux ``renameat2``); ``False`` where that is not available."""
    fn = _renameat2_exchange()
    if fn is None:
        return False
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:  # type: ignore[operator]
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


_LOCK = ".lock"
#: How many staging folders to make before giving up when other commands' sweeps keep removing them.
_STAGE_TRIES = 20


def _same_file(fd: int, path: Path) -> bool:
    """Whether ``path`` (not followed if a link) is the file open as ``fd``."""
    try:
        a, b = os.fstat(fd), os.stat(path, follow_symlinks=False)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _sweep_stale_stages(folder: Path) -> None:
    """Remove staging folders in ``folder`` that no live process holds.

    Each staging folder holds ``.lock``, locked (``flock``) by its process for as long as it lives, so a stage whose
    lock can be taken belongs to a process that has died, in this PID namespace or any other sharing the folder.
    """
    import fcntl

    try:
        entries = list(folder.iterdir())
    except OSError:
        return
    for entry in entries:
        if not entry.name.startswith(STAGE_PREFIX) or not entry.is_dir() or entry.is_symlink():
            continue
        try:
            fd = os.open(entry / _LOCK, os.O_RDONLY | os.O_NOFOLLOW)
        except OSError:
            continue  # no lock file (yet): being created right now, or not ours to judge
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            continue  # held: alive
        else:
            shutil.rmtree(entry, ignore_errors=True)
        finally:
            os.close(fd)


_LEGACY_LAYOUTS = (frozenset({"timeseries.csv", "metrics.json"}), frozenset({"runs.csv", "summary.json"}))


def _legacy(folder: Path, depth: int) -> bool:
    """A folder written by fabc before the marker existed: exactly a run's or a sweep's two files, or (for
    ``reproduce``'s ``runs/``, up to ``depth`` levels) folders that all are such folders."""
    try:
        entries = list(folder.iterdir())
    except OSError:
        return False
    if not entries:
        return False
    if all(e.is_file() and not e.is_symlink() for e in entries):
        return frozenset(e.name for e in entries) in _LEGACY_LAYOUTS
    return depth > 0 and all(e.is_dir() and not e.is_symlink() and _legacy(e, depth - 1) for e in entries)


def _ours(folder: Path) -> bool:
    """Whether an existing folder may be replaced: it has no entries at all, it carries fabc's marker at its top,
    or it is exactly a layout fabc wrote before the marker existed (:func:`_legacy`)."""
    if (folder / MARKER).is_file() and not (folder / MARKER).is_symlink():
        return True
    try:
        if not any(folder.iterdir()):
            return True
    except OSError:
        return False
    return _legacy(folder, 2)


def _existing_ancestor(path: Path) -> Path:
    p = path
    while not p.exists():
        if p.parent == p:
            break
        p = p.parent
    return p


class Outputs:
    """The outputs of one command, written as a unit (see the module docstring).

    ``parent`` is the folder the outputs go into and ``entries`` their names there: a name ending in ``/`` is a
    folder, any other a file.  Use as a context manager::

        with Outputs(out.parent, [out.name + "/"]) as stage:
            write_run_files(stage / out.name, ...)
            stage.commit()

    Constructing it checks the places (raises :class:`OutputPlaceError`): a file where a folder is to go, a
    folder where a file is to go, or an existing folder that fabc did not write, is refused before any work.
    Leaving the ``with`` block without :meth:`commit` (an error, SIGINT, SIGTERM) removes the staging folder.
    """

    def __init__(self, parent: str | os.PathLike[str], entries: Sequence[str], *, option: str = "--out") -> None:
        self.parent = Path(parent)
        self.option = option
        if not entries:
            raise ToolkitValueError("Outputs needs at least one entry")
        self.entries: tuple[tuple[str, bool], ...] = tuple((e.rstrip("/"), e.endswith("/")) for e in entries)
        for name, _ in self.entries:
            if not name or "/" in name or name in (".", ".."):
                raise ToolkitValueError(f"an output entry must be a plain name, not {name!r}")
        self._stage: Path | None = None
        self._lock_fd: int | None = None
        self._committed = False
        self._check_places()

    # -- places ---------------------------------------------------------------------------------------------
    def targets(self) -> list[Path]:
        """Where the entries go."""
        return [self.parent / name for name, _ in self.entries]

    def _check_places(self) -> None:
        p = self.parent
        while True:
            if p.exists() and not p.is_dir():
                raise OutputPlaceError(f"{self.option}: {p} is a file, not a folder")
            if p.exists() or p.parent == p:
                break
            p = p.parent
        for (_name, is_dir), target in zip(self.entries, self.targets(), strict=True):
            if target.is_symlink():
                raise OutputPlaceError(f"{self.option}: {target} is a symbolic link; fabc replaces only its own "
                                       "files and folders")
            if not target.exists():
                continue
            if is_dir and not target.is_dir():
                raise OutputPlaceError(f"{self.option}: {target} is a file; an output folder is to go there")
            if not is_dir and target.is_dir():
                raise OutputPlaceError(f"{self.option}: {target} is a folder; an output file is to go there")
            if not is_dir and not target.is_file():  # replaced by rename, /dev/null would become a regular file
                raise OutputPlaceError(f"{self.option}: {target} is not a regular file (a device, a FIFO or a "
                                       "socket); an output file is to go there")
            if is_dir:
                here = Path.cwd().resolve()
                real = target.resolve()
                if real == here or real in here.parents:
                    raise OutputPlaceError(f"{self.option}: {target} is the current folder or one of its parents; "
                                           "an output folder is replaced whole, so name a folder below it")
                if os.path.ismount(real):
                    raise OutputPlaceError(f"{self.option}: {target} is a mount point; fabc moves its outputs into "
                                           "place by rename, which cannot replace a mount point: name a folder "
                                           "inside it")
                if not _ours(target):
                    raise OutputPlaceError(
                        f"{self.option}: {target} exists and was not written by fabc (it has no {MARKER} file); "
                        "choose another folder or remove it")
        base = _existing_ancestor(self.parent)
        # a place of the right kind that cannot be written is a write failure (exit 5), found before any work
        if not os.access(base, os.W_OK | os.X_OK):
            raise WriteError(errno.EACCES, f"{self.option}: cannot write in {base}: permission denied")
        try:
            read_only = bool(os.statvfs(base).f_flag & os.ST_RDONLY)
        except (OSError, AttributeError):
            read_only = False
        if read_only:
            raise WriteError(errno.EROFS, f"{self.option}: cannot write in {base}: a read-only file system")

    def replaces(self) -> list[Path]:
        """The places that hold an earlier output, which :meth:`commit` replaces (fabc's own: the constructor
        refused any other): a folder with anything in it besides its marker, or a file."""
        found = []
        for (_name, is_dir), target in zip(self.entries, self.targets(), strict=True):
            try:
                earlier = (any(e.name != MARKER for e in target.iterdir()) if is_dir and target.is_dir()
                           else not is_dir and target.is_file())
                if earlier:
                    found.append(target)
            except OSError:  # unreadable: the commit will say so
                pass
        return found

    # -- context ------------------------------------------------------------------------------------------------
    def __enter__(self) -> Path:
        base = _existing_ancestor(self.parent)
        _sweep_stale_stages(base)
        import fcntl

        try:
            for _ in range(_STAGE_TRIES):
                self._stage = Path(tempfile.mkdtemp(prefix=f"{STAGE_PREFIX}{os.getpid()}-", dir=base))
                self._lock_fd = os.open(self._stage / _LOCK, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o600)
                fcntl.flock(self._lock_fd, fcntl.LOCK_EX)  # held until __exit__: the stage is alive
                # Between the open and the flock, another command's sweep (_sweep_stale_stages) may have taken the
                # free lock and removed the stage: then the lock held is of a removed file. Start again.
                if _same_file(self._lock_fd, self._stage / _LOCK):
                    break
                os.close(self._lock_fd)
                self._lock_fd = None
                shutil.rmtree(self._stage, ignore_errors=True)
                self._stage = None
            else:
                raise OSError(errno.EBUSY, "the staging folder was removed by another command each time")
        except OSError as exc:
            if self._lock_fd is not None:
                os.close(self._lock_fd)
                self._lock_fd = None
            if self._stage is not None:
                shutil.rmtree(self._stage, ignore_errors=True)
                self._stage = None
            raise WriteError(exc.errno, f"{self.option}: cannot write in {base}: {_describe_os_error(exc)}") from None
        for name, is_dir in self.entries:
            if is_dir:
                (self._stage / name).mkdir()
        return self._stage

    def __exit__(self, exc_type: object, exc: BaseException | None, tb: object) -> None:
        stage, self._stage = self._stage, None
        if stage is None:
            return
        shutil.rmtree(stage, ignore_errors=True)
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None
        if isinstance(exc, OSError) and self._about_outputs(exc, stage):
            # name the outputs, never the staging folder the user did not ask for
            text = str(exc) if isinstance(exc, WriteError) else _describe_os_error(exc)
            for (name, _), target in zip(self.entries, self.targets(), strict=True):
                text = text.replace(str(stage / name), str(target))
            text = text.replace(str(stage), str(self.parent))
            places = " and ".join(str(t) for t in self.targets())
            if not any(text.startswith(f"{t}") for t in self.targets()) and not text.startswith("cannot write /"):
                text = f"{places}: {text}"
            raise WriteError(exc.errno, text) from None

    @staticmethod
    def _about_outputs(exc: OSError, stage: Path) -> bool:
        if isinstance(exc, WriteError) or exc.errno in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT):
            return True
        return any(str(f).startswith(str(stage)) for f in (exc.filename, exc.filename2) if f)

    def stage_path(self, name: str) -> Path:
        """Where entry ``name`` is written before the commit."""
        if self._stage is None:
            raise ToolkitRuntimeError("Outputs.stage_path outside its with block")
        return self._stage / name

    def commit(self) -> list[Path]:
        """Move every entry into place (SIGINT and SIGTERM held back meanwhile); returns the targets.

        A signal that arrived during the commit is raised afterwards as :class:`InterruptedAfterWrite`.
        """
        if self._stage is None or self._committed:
            raise ToolkitRuntimeError("Outputs.commit called twice or outside its with block")
        stage = self._stage
        for name, is_dir in self.entries:
            entry = stage / name
            if not entry.exists():
                raise ToolkitRuntimeError(f"output {name} was declared but not written")
            if is_dir and not (entry / MARKER).exists():
                write_atomic(entry / MARKER, json.dumps({"kind": "output"}) + "\n")
        with signals_held() as received:
            self._move_all(stage)
            self._committed = True
        if received:
            raise InterruptedAfterWrite(received[0], self.targets())
        return self.targets()

    def _move_all(self, stage: Path) -> None:
        try:
            self.parent.mkdir(parents=True, exist_ok=True)
            for (name, is_dir), target in zip(self.entries, self.targets(), strict=True):
                entry = stage / name
                if is_dir and target.is_dir():
                    if not _exchange(entry, target):
                        old = stage / f"{name}.old"
                        os.rename(target, old)
                        os.rename(entry, target)
                else:
                    try:
                        os.replace(entry, target)
                    except OSError as exc:
                        # another fabc put its own output there since the check (two runs to one --out): replace it
                        if not (is_dir and exc.errno in (errno.ENOTEMPTY, errno.EEXIST) and target.is_dir()
                                and (target / MARKER).is_file() and _exchange(entry, target)):
                            raise
                _fsync_dir(self.parent)
        except OSError as exc:
            raise WriteError(exc.errno, f"cannot move the outputs into {self.parent}: "
                             f"{_describe_os_error(exc)}") from None


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextmanager
def signals_held() -> Iterator[list[int]]:
    """Record SIGINT, SIGTERM and SIGHUP instead of acting on them inside the block; yields the list of the signals
    received, for the caller to raise once its work is whole (e.g. :class:`InterruptedAfterWrite`).

    Python runs signal handlers in the main thread between bytecodes, so replacing the handlers is enough whatever
    other threads exist (masking the signal in one thread is not: the kernel delivers it to another).  Outside the
    main thread nothing is held.
    """
    received: list[int] = []
    previous: dict[int, object] = {}
    try:
        for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            previous[signum] = signal.signal(signum, lambda n, _frame: received.append(n))
    except ValueError:
        pass
    try:
        yield received
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)  # type: ignore[arg-type]


def check_output_folder(folder: str | os.PathLike[str], *, option: str = "--out") -> list[Path]:
    """Raise now what :func:`output_folder` would meet at ``folder`` (:class:`OutputPlaceError`, or
    :class:`WriteError` where nothing can be made beside it: a staging folder is made there and removed), so that a
    command refuses a place before any work.  Returns :meth:`Outputs.replaces`: ``[folder]`` when it holds an
    earlier output that the command's replaces, else ``[]``."""
    with output_folder(folder, option=option) as (_stage, outputs):
        return outputs.replaces()


@contextmanager
def output_folder(folder: str | os.PathLike[str], *, option: str = "--out") -> Iterator[tuple[Path, Outputs]]:
    """One output folder as a unit: yields ``(staging_folder, outputs)``; call ``outputs.commit()`` at the end."""
    folder = Path(folder)
    if folder.name in ("", ".", ".."):
        folder = folder.resolve()
    if not folder.name:
        raise OutputPlaceError(f"{option}: {folder} is the root of the file system; name a folder below it")
    outputs = Outputs(folder.parent, [folder.name + "/"], option=option)
    with outputs as stage:
        yield stage / folder.name, outputs
