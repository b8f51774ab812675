"""Reading a run folder written by ``fabc simulate``, trusting nothing in it.

A run folder (format :data:`RUN_FORMAT`) holds:

* ``timeseries.csv``: the header of :meth:`toolkit.sim.results.SimulationResult.header` (``t``, the leader's columns,
  every follower's), then, for a run written with ``fabc simulate --firing``, the optional rule-firing columns
  ``<schedule>.r<k>_<follower>`` (:mod:`toolkit.runs.firing`: every rule of each schedule, strengths in [0, 1]); then
  one
  row per sample, every value a finite float, ``t`` strictly increasing;
* ``scenario.toml``: the exact bytes of the scenario file the run came from (absent when the scenario was built in
  Python without a file);
* ``.fabc-output``: the JSON object marking the folder as written by fabc;
* ``metrics.json``: ``{"format": "fabc-run/1", "files": {"timeseries.csv": {"sha256", "bytes"}, "scenario.toml":
  {...}}, "info": {...}, "followers": {"follower_1": {...}, ...}}``.

:func:`read_run_dir` checks all of it: the files are there, ``metrics.json`` is UTF-8 JSON of the schema below with
finite numbers only, the files listed in ``files`` have the recorded size and SHA-256 (so a file changed after the
run was written is refused), and ``timeseries.csv`` has exactly the expected columns and finite values.  Runs written
before the format existed (no ``format`` key) are refused: nothing vouches for their files.  Every problem raises
:class:`RunDirError`, whose message starts with the path of the file at fault.

Nothing read from the folder is used as a path: only the fixed file names above are opened, inside the folder.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Final, Literal, NoReturn

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError
from pydantic_core import ErrorDetails

from toolkit.core.atomic import MARKER
from toolkit.core.errors import ToolkitError, ToolkitValueError, listing
from toolkit.sim.results import FOLLOWER_COLUMNS, LEADER_COLUMNS, OPTIONAL_COLUMNS, RUN_FORMAT, SimulationResult, Trace

__all__ = ["MARKER", "RUN_FORMAT", "RunDir", "RunDirError", "read_run", "read_run_dir"]

METRICS: Final = "metrics.json"
TIMESERIES: Final = "timeseries.csv"
SCENARIO: Final = "scenario.toml"
#: The rule-firing traces of a run written before they became ``timeseries.csv``'s optional columns: still read.
FIRING: Final = "firing.csv"

_MAX_PROBLEMS = 20


class RunDirError(ToolkitError, ValueError):
    """A run folder cannot be trusted; the message starts with the path of the file (or folder) at fault."""

    def __init__(self, path: Path, problem: str) -> None:
        super().__init__(f"{path}: {problem}")
        self.path = path


@dataclass(frozen=True)
class RunDir:
    """A checked run folder: the run, its ``metrics.json`` document and the stored scenario text.

    ``metrics`` is the whole document (``format``, ``files``, ``info``, ``followers``) and ``result.info`` is its
    ``info``; ``scenario_text`` is ``scenario.toml``'s text, ``None`` when the run stores none.  Treat the dicts and
    arrays as read-only.
    """

    result: SimulationResult
    metrics: dict[str, Any]
    scenario_text: str | None
    path: Path
    firing: tuple[Any, ...] | None = None
    """The rule-firing traces of ``fabc simulate --firing`` (:class:`toolkit.runs.firing.FiringTraces` per follower,
    from
    ``timeseries.csv``'s optional ``<schedule>.r<k>_<follower>`` columns, or from the ``firing.csv`` of a run written
    before they moved there), ``None`` when the run has none."""


# --------------------------------------------------------------------------------------------------
# Schema of metrics.json
# --------------------------------------------------------------------------------------------------


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


_Sha256 = Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")]
_PositiveFloat = Annotated[float, Field(gt=0)]


class _FileEntry(_Model):
    sha256: _Sha256
    bytes: int = Field(ge=0)


class _Files(_Model):
    timeseries: _FileEntry = Field(alias=TIMESERIES)
    scenario: _FileEntry | None = Field(default=None, alias=SCENARIO)
    firing: _FileEntry | None = Field(default=None, alias=FIRING)


class _DesignParameter(_Model):
    value: float | None
    unit: str = Field(max_length=200)
    low: float
    high: float
    low_inclusive: bool = False


class _DesignRecord(_Model):
    """What a run records of its design (toolkit.sim.simulation.design_record): data, never a file to load."""

    name: str = Field(min_length=1, max_length=200, pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")
    description: str = Field(default="", max_length=10_000)
    source: str = Field(default="", max_length=10_000)
    parameters: dict[str, _DesignParameter] = Field(default_factory=dict)


class _Info(_Model):
    # Keys beyond these are allowed (checked to hold finite numbers only); the report shows only the typed ones.
    model_config = ConfigDict(extra="allow")
    scenario: str = Field(min_length=1)
    # "bc", "fabc", or a design file's name (toolkit.control.design: an identifier)
    controller: str = Field(min_length=1, max_length=200, pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")
    mode: Literal["sampled", "continuous"]
    units: Literal["m", "mm"]
    sample_time: _PositiveFloat
    duration: _PositiveFloat
    c: _PositiveFloat
    wheel_radius: _PositiveFloat
    half_axle: _PositiveFloat
    gains: list[float] | None = Field(default=None, min_length=3, max_length=3)  # BC's and FABC's
    design_file: str | None = None  # a design file's run: the file and its parameter values
    design_parameters: dict[str, float] | None = None
    design: _DesignRecord | None = None
    plant: str | None = None  # the plant's name (runs before plant files have none: the unicycle)
    convention: str = Field(min_length=1)
    scenario_file: str | None
    scenario_sha256: _Sha256 | None
    engine: str | None = None


class _PerError(_Model):
    e_x: float
    e_y: float
    e_theta: float


class _PerErrorOrNone(_Model):
    e_x: float | None
    e_y: float | None
    e_theta: float | None


class _FollowerMetrics(_Model):
    """The keys of :meth:`toolkit.runs.metrics.FollowerMetrics.to_json` (``tests/test_rundir.py`` checks they agree)."""

    peak_wheel_left_rad_s: float
    peak_wheel_right_rad_s: float
    peak_abs_v: float
    peak_abs_omega: float
    initial_v_jump: float
    initial_omega_jump: float
    iae: _PerError
    ise: _PerError
    itae: _PerError
    settling_time: _PerErrorOrNone
    band: _PerError
    final_error: _PerError
    control_effort: float
    total_variation_v: float
    total_variation_omega: float


class _Document(_Model):
    format: str
    files: _Files
    info: _Info
    followers: dict[str, _FollowerMetrics] = Field(min_length=1)


def _key_path(loc: Sequence[int | str]) -> str:
    path = ""
    for part in loc:
        path += f"[{part}]" if isinstance(part, int) else (f".{part}" if path else str(part))
    return path


def _show(value: object) -> str:
    if isinstance(value, Mapping):
        return "an object"
    if isinstance(value, list):
        return "an array"
    text = json.dumps(value) if isinstance(value, str | bool | int | float) or value is None else repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _describe(error: ErrorDetails) -> str | None:
    """One line for a pydantic error: the key path and what is wrong (``None``: reported elsewhere)."""
    loc = tuple(error["loc"])
    kind = error["type"]
    ctx = error.get("ctx") or {}
    path = _key_path(loc) or "the top level"
    if kind == "finite_number":
        return None  # the walk over the whole document reports every non-finite number
    if kind == "missing":
        return f"{path}: required key is missing"
    if kind == "extra_forbidden":
        return f"{path}: unknown key"
    text = {
        "float_type": "must be a number",
        "int_type": "must be an integer",
        "string_type": "must be a string",
        "string_too_short": "must not be empty",
        "string_pattern_mismatch": "must be a SHA-256 (64 lowercase hexadecimal digits)",
        "literal_error": f"must be {ctx.get('expected')}",
        "greater_than": f"must be > {ctx.get('gt')}",
        "greater_than_equal": f"must be >= {ctx.get('ge')}",
        "model_type": "must be an object",
        "dict_type": "must be an object",
        "list_type": "must be an array",
        "too_short": "must list at least one follower" if loc == ("followers",) else
                     f"must have {ctx.get('min_length')} items, has {ctx.get('actual_length')}",
        "too_long": f"must have {ctx.get('max_length')} items, has {ctx.get('actual_length')}",
    }.get(kind, error["msg"].replace("Input should be", "must be"))
    return f"{path}: {text}, not {_show(error.get('input'))}"


def _non_finite(value: object, loc: tuple[int | str, ...] = ()) -> list[str]:
    """``key.path: must be a finite number`` for every NaN or infinity in a decoded JSON document."""
    if isinstance(value, float) and not math.isfinite(value):
        return [f"{_key_path(loc)}: must be a finite number, not {value}"]
    if isinstance(value, Mapping):
        return [p for k, v in value.items() for p in _non_finite(v, (*loc, str(k)))]
    if isinstance(value, list):
        return [p for k, v in enumerate(value) for p in _non_finite(v, (*loc, k))]
    return []


def _raise(path: Path, problems: list[str]) -> None:
    if not problems:
        return
    if len(problems) == 1:
        raise RunDirError(path, problems[0])
    shown = problems[:_MAX_PROBLEMS]
    more = [f"  ... and {len(problems) - len(shown)} more"] if len(problems) > len(shown) else []
    lines = [f"{path}: {len(problems)} problems:", *(f"  - {p}" for p in shown), *more]
    raise listing(RunDirError(path, "\n".join([f"{len(problems)} problems:", *lines[1:]])), lines)


# --------------------------------------------------------------------------------------------------
# Reading the files
# --------------------------------------------------------------------------------------------------


#: The largest metrics.json or marker read (bytes); a run's own are a few kB.
MAX_SMALL_FILE_BYTES: Final = 16 * 2**20


def _read_bytes(path: Path, limit: int | None = MAX_SMALL_FILE_BYTES) -> bytes:
    """The bytes of ``path``, which must be a regular file (not a link, FIFO or device) of at most ``limit`` bytes."""
    from toolkit.core.inputfile import InputFileError, read_regular_file

    if not path.exists() and not path.is_symlink():
        raise RunDirError(path, "missing: the run folder is incomplete (re-run `fabc simulate`)")
    try:
        return read_regular_file(path, limit, follow_symlinks=False)
    except InputFileError as exc:
        raise RunDirError(path, str(exc).removeprefix(f"{path}: ") + "; a run folder holds its own plain files") \
            from None


def _decode(path: Path, raw: bytes) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise RunDirError(path, f"not UTF-8 text ({exc.reason} at byte {exc.start}, line {line})") from None


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(key)
        out[key] = value
    return out


class _DuplicateKey(Exception):
    pass


def _load_json(path: Path) -> object:
    text = _decode(path, _read_bytes(path))
    try:
        return json.loads(text, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as exc:
        msg = exc.msg.removesuffix(" starting at")  # "Unterminated string starting at" (the position follows)
        stripped = text.rstrip()
        # a whole document ends with its closing brace or bracket: one that does not was cut (inside a number, say)
        ends = exc.pos >= len(stripped) or msg == "Unterminated string" or not stripped.endswith(("}", "]"))
        cut = " (the file ends there: it was cut short)" if ends else ""
        raise RunDirError(path, f"not valid JSON: {msg} at line {exc.lineno}, column {exc.colno}{cut}") from None
    except _DuplicateKey as exc:
        raise RunDirError(path, f"not valid here: the key {exc.args[0]!r} appears twice in one object") from None
    except RecursionError:
        raise RunDirError(path, "not valid here: objects or arrays are nested too deeply") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise RunDirError(path, f"not valid here: {exc}") from None


def _check_format(path: Path, doc: Mapping[str, Any]) -> None:
    if "format" not in doc:
        raise RunDirError(path, "written by an older fabc, before run folders recorded their format and the SHA-256 "
                                "of their files, so nothing shows they are as fabc wrote them; re-run `fabc "
                                "simulate` to write the run again")
    fmt = doc["format"]
    if fmt == RUN_FORMAT:
        return
    if not isinstance(fmt, str):
        raise RunDirError(path, f"format: must be a string, not {_show(fmt)}")
    newer = re.fullmatch(r"fabc-run/(\d+)", fmt)
    if newer and int(newer.group(1)) > int(RUN_FORMAT.rsplit("/", 1)[1]):
        raise RunDirError(path, f"format {fmt!r} was written by a newer fabc; this one reads {RUN_FORMAT!r} only "
                                "(update fabc)")
    raise RunDirError(path, f"unknown format {fmt!r}; this fabc reads {RUN_FORMAT!r} only")


def _check_metrics(path: Path, doc: object) -> dict[str, Any]:
    if not isinstance(doc, dict):
        kind = {list: "an array", str: "a string", bool: "a boolean", type(None): "null"}.get(type(doc), "a number")
        raise RunDirError(path, f"must hold a JSON object at the top level, not {kind}")
    _check_format(path, doc)
    problems = _non_finite(doc)
    try:
        _Document.model_validate(doc)
    except ValidationError as exc:
        problems += [p for p in map(_describe, exc.errors()) if p is not None]
    _raise(path, problems)
    followers = list(doc["followers"])
    expected = [f"follower_{i}" for i in range(1, len(followers) + 1)]
    if followers != expected:
        raise RunDirError(path, f"followers: the keys must be {', '.join(expected)} in this order, not "
                                f"{', '.join(followers)}")
    info, files = doc["info"], doc["files"]
    stored = files.get(SCENARIO)
    if stored is not None and info["scenario_sha256"] is not None and stored["sha256"] != info["scenario_sha256"]:
        raise RunDirError(path, f"files.{SCENARIO}.sha256 ({stored['sha256']}) is not info.scenario_sha256 "
                                f"({info['scenario_sha256']}): the stored scenario is not the one the run came from")
    return doc


def _check_marker(path: Path) -> None:
    marker = _load_json(path)
    if not isinstance(marker, dict):
        raise RunDirError(path, 'must hold a JSON object ({"kind": "run", "version": ...})')
    if marker.get("kind") != "run":
        found = f"not {_show(marker['kind'])}" if "kind" in marker else "missing"
        raise RunDirError(path, f"kind: must be \"run\", {found} (this folder does not hold a run of `fabc "
                                "simulate`)")
    if not isinstance(marker.get("version"), str):
        raise RunDirError(path, f"version: must be a string, not {_show(marker.get('version'))}")


def _check_file(folder: Path, name: str, entry: Mapping[str, Any]) -> bytes:
    path = folder / name

    def check_size(size: int) -> None:
        if size != entry["bytes"]:
            short = ": it was cut short" if size < entry["bytes"] else ""
            raise RunDirError(path, f"{name} was modified after fabc simulate wrote it ({size} bytes; {METRICS} "
                                    f"records {entry['bytes']}{short})")

    try:
        size: int | None = path.stat().st_size
    except OSError:
        size = None  # missing or unreadable: _read_bytes says which
    if size is not None:
        check_size(size)  # before reading: a file of another size is not read at all
    raw = _read_bytes(path, limit=None)  # its size was checked against metrics.json above
    check_size(len(raw))
    digest = hashlib.sha256(raw).hexdigest()
    if digest != entry["sha256"]:
        raise RunDirError(path, f"{name} was modified after fabc simulate wrote it (SHA-256 {digest}; {METRICS} "
                                f"records {entry['sha256']})")
    return raw


# --------------------------------------------------------------------------------------------------
# timeseries.csv
# --------------------------------------------------------------------------------------------------


def expected_header(n_followers: int, omitted: tuple[str, ...] = ()) -> list[str]:
    """The columns of ``timeseries.csv`` for ``n_followers`` followers (:meth:`SimulationResult.header`), without the
    optional columns ``omitted`` (:data:`~toolkit.sim.results.OPTIONAL_COLUMNS`, which a design file may not report)."""
    empty = Trace({})
    full = Trace({c: np.empty(0) for c in FOLLOWER_COLUMNS if c not in omitted})
    return SimulationResult(np.empty(0), empty, (full,) * n_followers).header()


def _check_header(path: Path, found: list[str], expected: list[str], n: int) -> None:
    if found == expected:
        return
    problems = []
    missing = [c for c in expected if c not in found]
    unknown = [c for c in found if c not in expected]
    duplicate = sorted({c for c in found if found.count(c) > 1}, key=found.index)
    if missing:
        problems.append(f"missing column{'s' * (len(missing) > 1)} {', '.join(missing)}")
    if unknown:
        problems.append(f"unknown column{'s' * (len(unknown) > 1)} {', '.join(repr(c) for c in unknown)}")
    if duplicate:
        problems.append(f"duplicate column{'s' * (len(duplicate) > 1)} {', '.join(duplicate)}")
    if not problems:
        k = next(k for k, (a, b) in enumerate(zip(found, expected, strict=True)) if a != b)
        problems.append(f"the columns are out of order: column {k + 1} is {found[k]}, expected {expected[k]}")
    raise RunDirError(path, f"line 1 (header): {'; '.join(problems)} (a run with {n} follower{'s' * (n > 1)}, as "
                            f"{METRICS} lists, has the {len(expected)} columns {', '.join(expected[:4])}, ...)")


_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:nan|inf|infinity)", re.IGNORECASE)


def _diagnose(path: Path, lines: list[str], header: list[str], cause: str) -> NoReturn:
    """The first malformed line of the body (numbered in the file: the header is line 1); raises RunDirError."""
    width = len(header)
    for k, line in enumerate(lines):
        cells = line.split(",")
        if len(cells) != width:
            raise RunDirError(path, f"line {k + 2}: {len(cells)} fields, the header has {width}")
        for j, cell in enumerate(cells):
            if not _NUMBER.fullmatch(cell):
                raise RunDirError(path, f"line {k + 2}, column {j + 1} ({header[j]}): {_show(cell)} is not a number")
    raise RunDirError(path, f"cannot be read as numbers: {cause}")


def _parse_timeseries(path: Path, raw: bytes, n_followers: int) -> tuple[SimulationResult, dict[str, np.ndarray]]:
    """The run's own columns as a result (its ``info`` empty), and the optional rule-firing columns by name."""
    text = _decode(path, raw)
    if not text:
        raise RunDirError(path, "empty file (no header)")
    if "\r" in text:
        line = text.count("\n", 0, text.index("\r")) + 1
        raise RunDirError(path, f"line {line}: carriage return; lines must end in \\n only")
    head, _, body = text.partition("\n")
    header = head.split(",")
    omitted = tuple(c for c in OPTIONAL_COLUMNS if f"{c}_1" not in header)
    expected = expected_header(n_followers, omitted)
    n_firing = 0
    if len(header) > len(expected):  # the optional rule-firing columns come last
        from toolkit.runs.firing import is_firing_column

        while n_firing < len(header) - len(expected) and is_firing_column(header[-1 - n_firing]):
            n_firing += 1
    _check_header(path, header[:len(header) - n_firing], expected, n_followers)
    if len(set(header)) != len(header):
        twice = sorted({c for c in header if header.count(c) > 1}, key=header.index)
        raise RunDirError(path, f"line 1 (header): duplicate column{'s' * (len(twice) > 1)} {', '.join(twice)}")
    lines = body.split("\n")
    if lines and lines[-1] == "":
        lines.pop()  # the newline ending the last row
    if "" in lines:
        raise RunDirError(path, f"line {lines.index('') + 2} is empty")
    if len(lines) < 2:
        raise RunDirError(path, f"{len(lines)} data row{'s' * (len(lines) != 1)}; a run has at least 2 samples")
    try:
        data = np.loadtxt(lines, delimiter=",", comments=None, ndmin=2, dtype=np.float64)
    except ValueError as exc:
        _diagnose(path, lines, header, str(exc))
    if data.shape != (len(lines), len(header)):
        _diagnose(path, lines, header, f"{data.shape[1]} columns read, the header has {len(header)}")
    finite = np.isfinite(data)
    if not finite.all():
        row, col = (int(x) for x in np.argwhere(~finite)[0])
        cell = lines[row].split(",")[col]
        raise RunDirError(path, f"line {row + 2}, column {col + 1} ({header[col]}): {cell} is not a finite number")
    t = data[:, 0]
    step = np.diff(t)
    if not (step > 0).all():
        k = int(np.flatnonzero(~(step > 0))[0])
        raise RunDirError(path, f"line {k + 3}: t = {t[k + 1]!r} does not come after t = {t[k]!r} on line {k + 2} "
                                "(t must be strictly increasing)")
    cols = {name: data[:, k] for k, name in enumerate(header)}
    leader = Trace({c: cols[f"{c}_leader"] for c in LEADER_COLUMNS})
    followers = tuple(Trace({c: cols[f"{c}_{i}"] for c in FOLLOWER_COLUMNS if c not in omitted})
                      for i in range(1, n_followers + 1))
    return SimulationResult(t, leader, followers, {}), {c: cols[c] for c in header[len(header) - n_firing:]}


# --------------------------------------------------------------------------------------------------
# Entry point
# --------------------------------------------------------------------------------------------------


def _check_nothing_else(folder: Path, names: set[str]) -> None:
    """Every entry of the folder is a file of the run: ``metrics.json``, the marker and the files it lists (a file
    it does not list, such as a design file shipped beside the run, is refused rather than ignored)."""
    extra = sorted(p.name for p in folder.iterdir() if p.name not in names)
    if extra:
        raise RunDirError(folder / extra[0], f"not a file of this run ({len(extra)} such: "
                          f"{', '.join(extra[:5])}{', ...' if len(extra) > 5 else ''}); a run folder holds only "
                          f"{', '.join(sorted(names))}")


def read_run_dir(path: str | Path) -> RunDir:
    """Read and check the run folder ``path`` (see the module docstring); raises :class:`RunDirError`.

    Every entry of the folder must be a file of the run: ``metrics.json``, ``.fabc-output`` and the files
    ``metrics.json`` lists in ``files`` (``scenario.toml`` is read only when it is listed); anything else is refused.
    """
    folder = Path(path)
    if not folder.exists():
        raise RunDirError(folder, "no such run folder")
    if not folder.is_dir():
        raise RunDirError(folder, "not a folder (a run folder, as `fabc simulate --out` writes, is expected)")
    metrics_path = folder / METRICS
    if not metrics_path.exists():
        present = sorted(p.name for p in folder.iterdir())[:5]
        what = f" (it holds {', '.join(present)})" if present else " (it is empty)"
        raise RunDirError(metrics_path, f"missing: {folder} is not a run folder written by `fabc simulate`{what}")
    doc = _check_metrics(metrics_path, _load_json(metrics_path))
    _check_marker(folder / MARKER)
    files = doc["files"]
    _check_nothing_else(folder, {METRICS, MARKER, *(name for name, entry in files.items() if entry is not None)})
    raw_csv = _check_file(folder, TIMESERIES, files[TIMESERIES])
    legacy_firing = None
    if files.get(FIRING) is not None:  # listed: it must be as written
        legacy_firing = _decode(folder / FIRING, _check_file(folder, FIRING, files[FIRING]))
    scenario_text = None
    if files.get(SCENARIO) is not None:
        scenario_text = _decode(folder / SCENARIO, _check_file(folder, SCENARIO, files[SCENARIO]))
    parsed, columns = _parse_timeseries(folder / TIMESERIES, raw_csv, len(doc["followers"]))
    result = SimulationResult(parsed.t, parsed.leader, parsed.followers, doc["info"])
    firing = None
    if columns or legacy_firing is not None:
        from toolkit.runs.firing import read_csv, traces_from_columns

        try:
            firing = (traces_from_columns(parsed.t, columns, str(folder / TIMESERIES)) if columns
                      else read_csv(legacy_firing, str(folder / FIRING)))
        except ToolkitValueError as exc:  # its message starts with the file's path, as a RunDirError's does
            at = folder / (TIMESERIES if columns else FIRING)
            raise RunDirError(at, str(exc).removeprefix(f"{at}: ")) from None
    return RunDir(result=result, metrics=doc, scenario_text=scenario_text, path=folder, firing=firing)


def read_run(run_dir: str | Path) -> tuple[SimulationResult, dict[str, object]]:
    """Read back a run written by :func:`toolkit.sim.results.write_run`, trusting nothing (:func:`read_run_dir`):
    ``(result, metrics.json's document)``.  (It was ``toolkit.sim.results.read_run``; it lives here, beside the reader,
    so that the results module, below the run folders, does not import them.)"""
    run = read_run_dir(Path(run_dir))
    return run.result, run.metrics
