"""What the declaring files (designs, plants) share: the site of a declaration, a declared range, a time limit from
the environment, and running such a file in this process to get the one object it makes.

The languages themselves (:mod:`toolkit.control.model`, :mod:`toolkit.plants.model`) sit in higher layers; this
module is below both, so each names its own error class and object type.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

from toolkit.core.errors import deepest_frame

__all__ = ["Where", "exec_declaring_file", "frame_site", "number_in_range", "seconds_from_env"]

T = TypeVar("T")


@dataclass(frozen=True)
class Where:
    """The file and line of a declaration."""

    file: str
    line: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}"


def frame_site(depth: int) -> Where:
    """The file and line of the frame ``depth`` levels above the caller of this function."""
    frame = sys._getframe(depth + 1)
    return Where(frame.f_code.co_filename, frame.f_lineno)


def number_in_range(value: object, low: float, high: float, low_inclusive: bool) -> float | None:
    """``value`` as a float if it is a number (not a bool), finite and in ``low < value <= high`` (``low <= value``
    when ``low_inclusive``); else ``None``."""
    if not isinstance(value, int | float) or isinstance(value, bool):
        return None
    x = float(value)
    above = x >= low if low_inclusive else x > low
    return x if math.isfinite(x) and above and x <= high else None


def seconds_from_env(name: str, default: float, high: float, error: type[Exception]) -> float:
    """``$name`` as seconds in ``0 < value <= high``, or ``default`` when it is unset or blank; ``error`` names the
    variable and the range otherwise."""
    text = os.environ.get(name, "").strip()
    if not text:
        return default
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0 < value <= high):
        raise error(f"{name} = {text!r}: must be a number of seconds, 0 < value <= {high:g}")
    return value


@contextlib.contextmanager
def _time_limit(seconds: float, message: str, error: type[Exception]) -> Iterator[None]:
    """Raise ``error(message)`` if the block runs longer than ``seconds`` (POSIX main thread; elsewhere none)."""
    if not hasattr(signal, "setitimer") or threading.current_thread() is not threading.main_thread():
        yield
        return

    def expired(signum, frame):
        raise error(message)

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def exec_declaring_file(path: Path, kind: type[T], *, what: str, class_name: str, max_bytes: int, timeout: float,
                        timeout_hint: str, error: type[Exception]) -> T:
    """Run the ``what`` file ``path`` in this process and return the one ``kind`` object it makes.

    Raises ``error`` naming the file (and the line, where there is one): not a regular file of at most ``max_bytes``
    bytes, not UTF-8 Python, raises (``sys.exit`` too), runs longer than ``timeout`` seconds (``timeout_hint`` says
    what sets the limit), or makes no or several ``kind`` objects (``class_name`` is how the message names it).
    An ``error`` the file raises (a declaration's own check) passes unchanged.
    """
    from toolkit.core.inputfile import InputFileError, read_regular_file

    def where(exc: BaseException) -> str:
        found = deepest_frame(exc, path)
        return f"{path}:{found.lineno}" if found is not None else str(path)

    try:
        raw = read_regular_file(path, max_bytes)
    except (InputFileError, OSError) as exc:
        raise error(f"cannot read the {what} file: {exc}") from None
    try:
        code = compile(raw.decode("utf-8"), str(path), "exec", dont_inherit=True)
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except SyntaxError as exc:
        raise error(f"{path}:{exc.lineno}: syntax error: {exc.msg}") from None
    except ValueError as exc:  # a NUL byte
        raise error(f"{path}: cannot be compiled: {exc}") from None
    namespace: dict[str, object] = {"__name__": f"__{what}__", "__file__": str(path), "__builtins__": __builtins__}
    try:
        with _time_limit(timeout, f"{path}: the {what} file ran for more than {timeout:g} s {timeout_hint}", error):
            exec(code, namespace)
    except error:
        raise
    except SystemExit as exc:
        raise error(f"{where(exc)}: the {what} file called sys.exit({exc.code!r})") from None
    except RecursionError:
        raise error(f"{path}: the {what} file recursed too deeply") from None
    except Exception as exc:
        raise error(f"{where(exc)}: the {what} file raised {type(exc).__name__}: {exc}") from exc
    found = {id(v): v for v in namespace.values() if isinstance(v, kind)}
    if len(found) != 1:
        raise error(f"{path}: a {what} file makes exactly one {class_name}, this one makes {len(found)}")
    return next(iter(found.values()))
