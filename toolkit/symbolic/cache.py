"""Derive once: an on-disk cache of symbolic results, keyed by what they are computed from.

Deriving the error dynamics (Eq. 8-13) takes SymPy about a second and a half (trigsimp, factor, solve), and every
command that simulates, generates code or writes a report needs them.  Nothing in that derivation depends on a
scenario, so :func:`cached` stores the result on disk, as data (below), and a later process loads it in
milliseconds.

**The key** of an entry is the SHA-256 of

* the source text of every module the result is computed from (by default every module of
  :mod:`toolkit.symbolic`, :data:`SYMBOLIC_SOURCES`; a caller that also translates to CasADi adds its modules);
* the versions of Python, SymPy, CasADi and the toolkit;
* the name of the result and the ``repr`` of its arguments.

So an edit of any of those modules, or an upgrade, gives a new key and a fresh derivation ("change a law, get a
new derivation"); an entry is never updated in place.

**Integrity.**  Each file starts with the SHA-256 of the body that follows.  An entry whose hash does not match,
or that does not read back, is removed and derived again (a warning is logged); a cache folder that cannot be
written costs the derivation, never the command.  Only regular files are read, without blocking, up to
:data:`MAX_ENTRY_BYTES` (:func:`read_entry`).

**Data, not code.**  The body is JSON (:func:`encode_value`): a **node table** of the SymPy expressions, children
before parents, each row naming its kind (a symbol with its assumptions, an integer, a rational, a float by its
exact binary value, a named constant, an undefined function of time, a matrix, or one of the operations of
:data:`OPERATIONS`), and around it the result's own structure (tuples, dicts, the dataclasses and enums of
:data:`DATA_TYPES`).  :func:`decode_value` rebuilds the rows bottom up, calling only those constructors, exactly as
the derivation built them (unevaluated); a row naming anything else makes the entry damaged.  There is no
unpickling and no ``eval``: whoever can write the cache folder can make a simulation wrong (a forged derivation
reads back as what it says), never run code, and never a verdict (the proof checker does not read the cache).
A value the table cannot hold exactly (it must read back equal to what was derived) is not cached.  (The proof
judge has its own node table, :mod:`toolkit.symbolic.wire`; the two should share one reader.)

**Where and when.**  Entries live in ``$FABC_SYMBOLIC_CACHE_DIR``, or else ``symbolic/`` inside the compile cache
(``$FABC_CACHE_DIR``, or ``~/.cache/fabc-toolkit``).  ``FABC_SYMBOLIC_CACHE=off`` turns the cache off (``on`` is the
default).  The proof checker never reads it: :func:`fresh` is how :func:`toolkit.proof.loader.run_file` runs a
proof file, so a verdict always rests on a derivation made in the checking process, never on a file.

The compiled libraries of the compile cache are code by nature; they are loaded only from folders that only the
user can write (:func:`untrusted`, used by :mod:`toolkit.sim.fastsim` and :mod:`toolkit.sim.runplan`).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib
import importlib.util
import json
import logging
import os
import platform
import stat
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, TypeVar

from toolkit.core.errors import ToolkitError

_log = logging.getLogger(__name__)

T = TypeVar("T")

#: The modules a symbolic result is derived from, by default: the whole symbolic core.
SYMBOLIC_SOURCES: tuple[str, ...] = (
    "toolkit.symbolic.variables",
    "toolkit.symbolic.kinematics",
    "toolkit.symbolic.formation",
    "toolkit.symbolic.error_dynamics",
    "toolkit.symbolic.trig",
    "toolkit.symbolic.laws",
    "toolkit.symbolic.cache",
    "toolkit.symbolic.sympy_to_casadi",
    "toolkit.symbolic.wire",
)
#: The environment variable that turns the cache on or off, and its allowed values.
SWITCH = "FABC_SYMBOLIC_CACHE"
_ON, _OFF = ("on", "1", "yes"), ("off", "0", "no")
_MAGIC = b"fabc-symbolic-cache 2\n"


class SymbolicCacheSettingError(ToolkitError, ValueError):
    """``$FABC_SYMBOLIC_CACHE`` has a value other than on/off."""


def enabled() -> bool:
    """Whether :func:`cached` reads and writes the disk (``$FABC_SYMBOLIC_CACHE``: on, the default, or off)."""
    value = os.environ.get(SWITCH, "").strip().lower()
    if value in ("", *_ON):
        return True
    if value in _OFF:
        return False
    raise SymbolicCacheSettingError(f"${SWITCH} = {os.environ[SWITCH]!r}: must be 'on' or 'off'")


@contextlib.contextmanager
def fresh() -> Iterator[None]:
    """Within the block (and in processes started from it), every symbolic result is derived, never loaded."""
    before = os.environ.get(SWITCH)
    os.environ[SWITCH] = "off"
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(SWITCH, None)
        else:
            os.environ[SWITCH] = before


def cache_root() -> Path:
    """``$FABC_CACHE_DIR``, or ``~/.cache/fabc-toolkit`` if that is unset or empty: the folder of every cache (the
    compiled libraries, ``symbolic/``, the run plans' ``plans/``)."""
    return Path(os.environ.get("FABC_CACHE_DIR") or Path.home() / ".cache" / "fabc-toolkit")


def cache_folder() -> Path:
    """``$FABC_SYMBOLIC_CACHE_DIR``, or ``symbolic/`` in :func:`cache_root`."""
    own = os.environ.get("FABC_SYMBOLIC_CACHE_DIR")
    if own:
        return Path(own)
    return cache_root() / "symbolic"


@functools.lru_cache(maxsize=64)
def _source_digest(module: str) -> bytes:
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None or not Path(spec.origin).is_file():
        raise ModuleNotFoundError(f"symbolic cache: cannot find the source of {module}")
    return hashlib.sha256(Path(spec.origin).read_bytes()).digest()


@functools.lru_cache(maxsize=8)
def _version(dist: str) -> str:  # read once per process: key() runs on every cache look-up
    from importlib import metadata

    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "absent"


def key(name: str, args: tuple[object, ...], sources: Sequence[str] = SYMBOLIC_SOURCES) -> str:
    """The cache key of result ``name`` computed with ``args`` from the modules ``sources`` (hex SHA-256).

    Source digests are memoised per process: a module edited while a process runs is seen by the next process.
    """
    import toolkit

    h = hashlib.sha256()
    for part in (name, repr(args), platform.python_implementation(), sys.version.split()[0],
                 _version("sympy"), _version("casadi"), toolkit.__version__):
        h.update(part.encode() + b"\0")
    for module in sorted(set(sources)):
        h.update(module.encode() + b"\0" + _source_digest(module))
    return h.hexdigest()


def entry_path(name: str, args: tuple[object, ...], sources: Sequence[str] = SYMBOLIC_SOURCES) -> Path:
    """The file that holds (or would hold) result ``name`` for ``args``."""
    return cache_folder() / f"{name}-{key(name, args, sources)[:32]}.json"


#: The largest cache entry read or written (bytes): a derivation is a few hundred kB and a run plan holds at most
#: the signals of the largest run allowed (``FABC_MAX_RUN_VALUES``); anything larger is damaged.
MAX_ENTRY_BYTES = 512 << 20


def _remove_damaged(path: Path) -> None:
    """Remove what stands at ``path`` in place of an entry (a file, a FIFO, a link; an empty folder)."""
    with contextlib.suppress(OSError):
        if path.is_dir() and not path.is_symlink():
            path.rmdir()  # a folder with something in it is left: not ours to empty
        else:
            path.unlink()


def read_entry(path: Path, what: str = "symbolic cache", instead: str = "deriving again",
               decode: Callable[[bytes], object] | None = None) -> tuple[bool, object]:
    """``(True, value)`` from a cache entry written by :func:`write_entry`, or ``(False, None)`` if it is absent
    or damaged (then removed, with a one-line warning starting with ``what`` and ending with ``instead``).

    ``decode`` reads the body back (default :func:`decode_value`); whatever it raises makes the entry damaged.

    Only a regular file of at most :data:`MAX_ENTRY_BYTES` is read, opened without blocking and without following
    a link (:func:`toolkit.core.inputfile.read_regular_file`): a FIFO, a device or a link in place of an entry is
    damage, never a hang.
    """
    from toolkit.core.inputfile import InputFileError, MissingInputFileError, read_regular_file

    try:
        raw = read_regular_file(path, MAX_ENTRY_BYTES, follow_symlinks=False)
    except MissingInputFileError:
        return False, None
    except InputFileError as exc:
        _log.warning("%s: %s; removing it and %s", what, exc, instead)
        _remove_damaged(path)
        return False, None
    head, digest, body = raw[:len(_MAGIC)], raw[len(_MAGIC):len(_MAGIC) + 64], raw[len(_MAGIC) + 65:]
    problem = None
    if head != _MAGIC or raw[len(_MAGIC) + 64:len(_MAGIC) + 65] != b"\n":
        problem = "is not a symbolic cache entry"
    elif hashlib.sha256(body).hexdigest().encode() != digest:
        problem = "does not match its recorded SHA-256"
    else:
        try:
            return True, (decode or decode_value)(body)
        except (ValueError, TypeError, KeyError, IndexError, AttributeError, RecursionError,
                ArithmeticError) as exc:  # malformed data, or a row outside the whitelist: no code ran
            problem = f"does not read back ({type(exc).__name__}: {str(exc)[:200]})"
    _log.warning("%s: %s %s; removing it and %s", what, path, problem, instead)
    _remove_damaged(path)
    return False, None


def write_entry(path: Path, value: object, what: str = "symbolic cache",
                encode: Callable[[object], bytes] | None = None) -> None:
    """Write ``value`` as data (``encode``, default :func:`encode_value`), behind its SHA-256, atomically; a value
    that cannot be encoded, or a failure to write, is a warning, never an error."""
    from toolkit.core.atomic import WriteError, write_atomic

    try:
        body = (encode or encode_value)(value)
    except (Unencodable, ValueError, TypeError, RecursionError) as exc:
        _log.warning("%s: %s cannot be stored as data (%s); not cached", what, path.name, exc)
        return
    with contextlib.suppress(OSError):  # a folder that cannot be made is reported by the write below
        make_private_folder(path.parent)
    if len(body) + 100 > MAX_ENTRY_BYTES:  # it would be refused when read
        _log.warning("%s: %s would be %d bytes, more than %d; not cached", what, path.name, len(body),
                     MAX_ENTRY_BYTES)
        return
    try:
        write_atomic(path, _MAGIC + hashlib.sha256(body).hexdigest().encode() + b"\n" + body)
    except WriteError as exc:
        _log.warning("%s: %s; the result is not cached", what, exc)


def cached(name: str, args: tuple[object, ...], build: Callable[[], T],
           sources: Sequence[str] = SYMBOLIC_SOURCES) -> T:
    """``build()``, or the result a previous process stored for the same key (see the module docstring).

    With the cache off (``$FABC_SYMBOLIC_CACHE=off``, or inside :func:`fresh`) this is ``build()``: nothing is
    read or written.
    """
    if not enabled():
        return build()
    path = entry_path(name, args, sources)
    found, value = read_entry(path)
    if found:
        return value  # type: ignore[return-value]
    value = build()
    write_entry(path, value)
    return value


# ---------------------------------------------------------------------------------------------- data, not code


class Unencodable(ToolkitError, TypeError):
    """A value the cache cannot hold as data (a type outside the whitelist, or one that would not read back
    equal); it is then not cached."""


#: The version of the body's JSON document; another is not read.
FORMAT = 2
#: Limits of what is read back: rows of the node table, characters of a name, digits of an integer, depth of the
#: result's own structure (SymPy's rows are read without recursion).
MAX_NODES, MAX_NAME, MAX_DIGITS, MAX_DEPTH = 2_000_000, 200, 4300, 32

#: The dataclasses and enums a cached result may hold, by name: (module, class).  Nothing else is constructed.
DATA_TYPES: dict[str, tuple[str, str]] = {
    "ErrorDynamics": ("toolkit.symbolic.error_dynamics", "ErrorDynamics"),
    "PoseForm": ("toolkit.symbolic.error_dynamics", "PoseForm"),
    "FollowerVariables": ("toolkit.symbolic.variables", "FollowerVariables"),
    "RobotTrajectory": ("toolkit.symbolic.kinematics", "RobotTrajectory"),
}
ENUM_TYPES: dict[str, tuple[str, str]] = {"Convention": ("toolkit.symbolic.formation", "Convention")}
#: The SymPy operations a row may name (besides symbols, numbers, the named constants, undefined functions of time
#: and dense matrices).
OPERATIONS: tuple[str, ...] = (
    "Add", "Mul", "Pow", "Tuple", "ExprCondPair", "Piecewise", "Derivative",
    "sin", "cos", "tan", "cot", "sec", "csc", "asin", "acos", "atan", "acot", "atan2", "sinh", "cosh", "tanh",
    "asinh", "acosh", "atanh", "exp", "log", "Abs", "sign", "Max", "Min", "Heaviside", "floor", "ceiling",
    "Eq", "Ne", "StrictGreaterThan", "GreaterThan", "StrictLessThan", "LessThan", "And", "Or", "Not",
)


def _class(table: dict[str, tuple[str, str]], name: object) -> Any:
    if not isinstance(name, str) or name not in table:
        raise ValueError(f"type {name!r} is not one a cache entry may hold")
    module, attr = table[name]
    return getattr(importlib.import_module(module), attr)


#: What :data:`OPERATIONS` holds for each name: the class, and how a row of it is built from its arguments.
_Operation = tuple[type, Callable[[tuple[Any, ...]], Any]]


@functools.lru_cache(maxsize=1)
def _operations() -> dict[str, _Operation]:
    """The operations a row may name (:data:`OPERATIONS`), each rebuilt unevaluated (exactly the derivation's
    tree, not a re-simplified one): SymPy's own classes and functions, nothing else."""
    import sympy as sp
    from sympy.functions.elementary.piecewise import ExprCondPair

    ops: dict[str, _Operation] = {
        "Add": (sp.Add, lambda args: sp.Add._from_args(args)),
        "Mul": (sp.Mul, lambda args: sp.Mul._from_args(args)),
        "Tuple": (sp.Tuple, lambda args: sp.Tuple(*args)),
        "ExprCondPair": (ExprCondPair, lambda args: ExprCondPair(*args)),
    }
    for name in OPERATIONS:
        if name not in ops:
            cls = getattr(sp, name)
            ops[name] = (cls, lambda args, cls=cls: cls(*args, evaluate=False))
    return ops


def _constants() -> dict[str, Any]:
    import sympy as sp

    return {"pi": sp.pi, "E": sp.E, "I": sp.I, "oo": sp.oo, "-oo": -sp.oo, "zoo": sp.zoo, "nan": sp.nan,
            "true": sp.true, "false": sp.false}


def _sympy_rows(values: list[Any]) -> tuple[list[list[Any]], dict[int, int]]:
    """The node table of every SymPy object in ``values`` (children first), and each object's row by ``id``."""
    import sympy as sp
    from sympy.core.function import AppliedUndef
    from sympy.matrices import MatrixBase

    ops, constants = _operations(), {id(v): k for k, v in _constants().items()}
    rows: list[list[Any]] = []
    index: dict[int, int] = {}
    keep: list[Any] = []  # every object indexed stays alive, so that no id is reused while encoding

    def children(e: Any) -> tuple[Any, ...]:
        if isinstance(e, MatrixBase):
            return tuple(e)
        if id(e) in constants or isinstance(e, sp.Symbol | sp.Number):
            return ()
        return tuple(e.args)

    for root in values:
        stack = [(root, False)]
        while stack:
            e, ready = stack.pop()
            if id(e) in index:
                continue
            if not ready:
                stack.append((e, True))
                stack.extend((c, False) for c in reversed(children(e)) if id(c) not in index)
                continue
            args = [index[id(c)] for c in children(e)]
            if id(e) in constants:
                row: list[Any] = ["const", constants[id(e)]]
            elif isinstance(e, sp.Dummy) or not isinstance(e, sp.Basic | MatrixBase):
                raise Unencodable(f"{type(e).__name__} {e!s:.60}: not held by the cache's node table")
            elif isinstance(e, sp.Symbol):
                assumptions = getattr(e, "_assumptions_orig", None)
                row = ["sym", e.name, dict(e.assumptions0 if assumptions is None else assumptions)]
            elif isinstance(e, sp.Integer):
                row = ["int", str(int(e))]
            elif isinstance(e, sp.Rational):
                row = ["rat", str(e.p), str(e.q)]
            elif isinstance(e, sp.Float):
                sign, man, exp, bc = e._mpf_
                row = ["float", sign, str(man), exp, bc, e._prec]
            elif isinstance(e, AppliedUndef):
                row = ["fn", e.func.__name__, dict(e.func._kwargs), *args]
            elif isinstance(e, MatrixBase):
                kind = "immutable" if isinstance(e, sp.ImmutableDenseMatrix) else "mutable"
                if not isinstance(e, sp.ImmutableDenseMatrix | sp.MutableDenseMatrix):
                    raise Unencodable(f"{type(e).__name__}: not held by the cache's node table")
                row = ["mat", kind, e.rows, e.cols, *args]
            elif ops.get(type(e).__name__, (None,))[0] is type(e):
                row = ["op", type(e).__name__, *args]
            else:
                raise Unencodable(f"{type(e).__name__} {e!s:.60}: not held by the cache's node table")
            index[id(e)] = len(rows)
            rows.append(row)
            keep.append(e)
    return rows, index


def _is_sympy(value: object) -> bool:
    import sympy as sp
    from sympy.matrices import MatrixBase

    return isinstance(value, sp.Basic | MatrixBase)


def encode_value(value: object) -> bytes:
    """``value`` as the JSON body of a cache entry (see the module docstring); :class:`Unencodable` if it holds a
    type outside the whitelist or does not read back equal to itself."""
    import dataclasses
    import enum

    found: list[Any] = []

    def collect(v: Any, depth: int) -> None:  # the SymPy objects, for the node table
        if depth > MAX_DEPTH:
            raise Unencodable("nested too deeply")
        if _is_sympy(v):
            found.append(v)
        elif isinstance(v, tuple | list):
            for x in v:
                collect(x, depth + 1)
        elif isinstance(v, dict):
            for k, x in v.items():
                collect(k, depth + 1)
                collect(x, depth + 1)
        elif dataclasses.is_dataclass(v) and not isinstance(v, type):
            for f in dataclasses.fields(v):
                collect(getattr(v, f.name), depth + 1)

    collect(value, 0)
    rows, index = _sympy_rows(found)

    def tag(v: Any) -> Any:
        if v is None:
            return ["none"]
        if isinstance(v, bool):
            return ["bool", v]
        if isinstance(v, enum.Enum):
            name = type(v).__name__
            if ENUM_TYPES.get(name) != (type(v).__module__, type(v).__qualname__):
                raise Unencodable(f"enum {type(v).__qualname__}: not one the cache holds")
            return ["enum", name, v.name]
        if isinstance(v, int):
            return ["int", str(v)]
        if isinstance(v, float):
            return ["float", repr(v)]
        if isinstance(v, str):
            return ["str", v]
        if _is_sympy(v):
            return ["sympy", index[id(v)]]
        if isinstance(v, tuple):
            return ["tuple", [tag(x) for x in v]]
        if isinstance(v, list):
            return ["list", [tag(x) for x in v]]
        if isinstance(v, dict):
            return ["dict", [[tag(k), tag(x)] for k, x in v.items()]]
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            name = type(v).__name__
            if DATA_TYPES.get(name) != (type(v).__module__, type(v).__qualname__):
                raise Unencodable(f"dataclass {type(v).__qualname__}: not one the cache holds")
            return ["data", name, [[f.name, tag(getattr(v, f.name))] for f in dataclasses.fields(v)]]
        raise Unencodable(f"{type(v).__qualname__}: not held by the cache")

    body = json.dumps({"format": FORMAT, "nodes": rows, "value": tag(value)}, allow_nan=False,
                      separators=(",", ":")).encode("utf-8")
    if decode_value(body) != value:  # the cache never answers with anything but what was derived
        raise Unencodable("it does not read back equal to itself")
    return body


def _name(text: object) -> str:
    if not (isinstance(text, str) and 0 < len(text) <= MAX_NAME and text.isprintable()):
        raise ValueError(f"name {str(text)[:40]!r} is not a short printable string")
    return text


def _digits(text: object) -> int:
    if not (isinstance(text, str) and 0 < len(text.lstrip("-")) <= MAX_DIGITS and text.lstrip("-").isdigit()):
        raise ValueError("an integer must be decimal digits")
    return int(text)


def _assumptions(table: object) -> dict[str, bool]:
    from sympy.core.assumptions import _assume_defined

    if not (isinstance(table, dict) and all(k in _assume_defined and isinstance(v, bool) for k, v in table.items())):
        raise ValueError("assumptions must be SymPy's names with true or false")
    return dict(table)


def _decode_rows(rows: object) -> list[Any]:
    import sympy as sp

    if not (isinstance(rows, list) and len(rows) <= MAX_NODES):
        raise ValueError("the node table must be a list of at most {MAX_NODES} rows")
    ops, constants = _operations(), _constants()
    built: list[Any] = []
    for i, row in enumerate(rows):  # children before parents: each row refers to rows before it only
        if not (isinstance(row, list) and row and isinstance(row[0], str)):
            raise ValueError(f"row {i} is not a list starting with its kind")
        kind = row[0]

        def refs(items: list[Any], i: int = i) -> tuple[Any, ...]:
            if not all(isinstance(r, int) and not isinstance(r, bool) and 0 <= r < i for r in items):
                raise ValueError(f"row {i} refers to a row that is not before it")
            return tuple(built[r] for r in items)

        if kind == "sym" and len(row) == 3:
            e = sp.Symbol(_name(row[1]), **_assumptions(row[2]))
        elif kind == "int" and len(row) == 2:
            e = sp.Integer(_digits(row[1]))
        elif kind == "rat" and len(row) == 3:
            e = sp.Rational(_digits(row[1]), _digits(row[2]))
        elif kind == "float" and len(row) == 6:
            sign, man, exp, bc, prec = row[1], _digits(row[2]), row[3], row[4], row[5]
            if not (sign in (0, 1) and all(isinstance(x, int) and not isinstance(x, bool) for x in (exp, bc, prec))
                    and man >= 0 and 0 <= bc <= 4 * MAX_DIGITS and 1 <= prec <= 4 * MAX_DIGITS
                    and abs(exp) <= 1 << 30):
                raise ValueError(f"row {i}: not a binary float")
            e = sp.Float._new((sign, man, exp, bc), prec)
        elif kind == "const" and len(row) == 2 and row[1] in constants:
            e = constants[row[1]]
        elif kind == "fn" and len(row) >= 3:
            e = sp.Function(_name(row[1]), **_assumptions(row[2]))(*refs(row[3:]))
        elif kind == "mat" and len(row) >= 4 and row[1] in ("mutable", "immutable"):
            n, m = row[2], row[3]
            if not (isinstance(n, int) and isinstance(m, int) and n >= 0 and m >= 0 and n * m == len(row) - 4):
                raise ValueError(f"row {i}: a matrix of {n} x {m} needs as many entries")
            cls = sp.ImmutableDenseMatrix if row[1] == "immutable" else sp.MutableDenseMatrix
            e = cls(n, m, list(refs(row[4:])))
        elif kind == "op" and len(row) >= 2 and row[1] in ops:
            e = ops[row[1]][1](refs(row[2:]))
        else:
            raise ValueError(f"row {i} ({str(kind)[:20]}) is not a kind the cache reads")
        built.append(e)
    return built


def decode_value(body: bytes) -> object:
    """The value of a body written by :func:`encode_value`, built from data only (see the module docstring);
    ``ValueError`` (or ``TypeError``, ``KeyError``) if it is not one."""
    import dataclasses

    doc = json.loads(body.decode("utf-8"))
    if not (isinstance(doc, dict) and doc.get("format") == FORMAT and set(doc) == {"format", "nodes", "value"}):
        raise ValueError(f"not a cache document of format {FORMAT}")
    built = _decode_rows(doc["nodes"])

    def untag(t: Any, depth: int) -> Any:
        if depth > MAX_DEPTH or not (isinstance(t, list) and t and isinstance(t[0], str)):
            raise ValueError("a value must be a tagged list")
        kind, rest = t[0], t[1:]
        if kind == "none" and not rest:
            return None
        if kind == "bool" and len(rest) == 1 and isinstance(rest[0], bool):
            return rest[0]
        if kind == "int" and len(rest) == 1:
            return _digits(rest[0])
        if kind == "float" and len(rest) == 1 and isinstance(rest[0], str) and len(rest[0]) <= 40:
            return float(rest[0])
        if kind == "str" and len(rest) == 1 and isinstance(rest[0], str):
            return rest[0]
        if kind == "sympy" and len(rest) == 1 and isinstance(rest[0], int) and 0 <= rest[0] < len(built):
            return built[rest[0]]
        if kind in ("tuple", "list") and len(rest) == 1 and isinstance(rest[0], list):
            items = [untag(x, depth + 1) for x in rest[0]]
            return tuple(items) if kind == "tuple" else items
        if kind == "dict" and len(rest) == 1 and isinstance(rest[0], list):
            out = {}
            for pair in rest[0]:
                if not (isinstance(pair, list) and len(pair) == 2):
                    raise ValueError("a dict entry must be a key and a value")
                out[untag(pair[0], depth + 1)] = untag(pair[1], depth + 1)
            return out
        if kind == "enum" and len(rest) == 2:
            return _class(ENUM_TYPES, rest[0])[_name(rest[1])]
        if kind == "data" and len(rest) == 2 and isinstance(rest[1], list):
            cls = _class(DATA_TYPES, rest[0])
            names = [f.name for f in dataclasses.fields(cls)]
            fields = {}
            for pair in rest[1]:
                if not (isinstance(pair, list) and len(pair) == 2 and pair[0] in names and pair[0] not in fields):
                    raise ValueError(f"{rest[0]}: a field must be one of its own, once")
                fields[pair[0]] = untag(pair[1], depth + 1)
            if set(fields) != set(names):
                raise ValueError(f"{rest[0]}: every field, and only they, must be given")
            return cls(**fields)
        raise ValueError(f"a value of kind {str(kind)[:20]!r} is not one the cache reads")

    return untag(doc["value"], 0)


# ------------------------------------------------------------------------------------------------ trusted folders


def make_private_folder(path: Path) -> None:
    """Make ``path`` and every missing folder above it with mode ``0700`` (whatever the umask allows more): a cache
    folder that the group could write would be refused as a place to load code from (:func:`untrusted`)."""
    missing = []
    p = Path(path)
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    for q in reversed(missing):
        with contextlib.suppress(FileExistsError):
            q.mkdir(mode=0o700)


def untrusted(path: Path, root: Path | None = None) -> str | None:
    """Why code at ``path`` (a compiled library, or the folder of one) in the cache must not be loaded, or
    ``None`` if it may: ``path`` must lie inside ``root`` (default :func:`cache_root`) once links are resolved,
    and it and every folder above it up to ``root`` must be owned by this user and writable by no one else
    (``os.stat``: not group- or world-writable).  Otherwise someone else could have put their code there."""
    root = cache_root() if root is None else root
    real, top = Path(os.path.realpath(path)), Path(os.path.realpath(root))
    if real != top and top not in real.parents:
        return f"{path} is not inside the cache folder {root}"
    uid = os.geteuid() if hasattr(os, "geteuid") else None
    for q in (real, *real.parents):
        try:
            info = os.stat(q)
        except OSError as exc:
            return f"{q} cannot be checked ({exc.strerror or exc})"
        if uid is not None and info.st_uid != uid:
            return f"{q} is owned by user {info.st_uid}, not by this user ({uid})"
        if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
            who = "the group and others" if info.st_mode & stat.S_IWOTH and info.st_mode & stat.S_IWGRP else \
                "others" if info.st_mode & stat.S_IWOTH else "the group"
            return f"{q} is writable by {who} (mode {stat.S_IMODE(info.st_mode):o}; chmod go-w {q} to trust it)"
        if q == top:
            break
    return None
