"""Run plans: what a compiled ``fabc simulate`` needs besides the rollout's own output, as plain data, so that a run
whose inputs are unchanged imports neither SymPy nor CasADi and does no symbolic work.

A :class:`RunPlan` holds the exogenous signals of every sample (numpy arrays, as
:class:`toolkit.sim.fastsim.ExogenousProblem`), each follower's initial closed-loop state, the step's parameters, the
compiled rollout's library (its path and name in the compile cache), the names of the design's outputs and states,
the columns of the result, the formula of ``l_actual`` as a small expression tree (:func:`expression_data` of
:func:`toolkit.sim.simulation.actual_distance_source`, evaluated by :func:`evaluate`), the divergence bound and the
run's
info.  :func:`run` turns the rollout's output into the
:class:`~toolkit.sim.results.SimulationResult` with :func:`follower_columns` and :func:`assemble`, and the first (cold)
run goes through the same two, so a warm run writes the same bytes (``tests/test_runplan.py``).

Kept on disk beside the symbolic cache (``plans/`` in ``$FABC_CACHE_DIR``), one file per command: the key is a
SHA-256 of the command's inputs (the working folder, the scenario file's path and bytes, ``--controller``,
``--mode``, ``--engine``) and of the toolkit's version.  A plan is used only while it is still true:

* every Python file the cold run executed outside the standard library and the installed packages (the toolkit's
  own modules, the design file) still has the SHA-256 recorded with the plan, so an edited law, design file or
  scenario is derived and compiled again;
* the versions of Python, NumPy, SymPy, SciPy and CasADi are those recorded;
* the library has the SHA-256 the compile cache recorded when it built it, lies in the compile cache, and it and
  the folders above it up to the cache are the user's and writable by no one else
  (:func:`toolkit.symbolic.cache.untrusted`): a plan names a library, and loading a library runs its code;
* the entry is whole (its own SHA-256) and reads back as a plan (:func:`encode_entry`).

**Data, not code.**  A plan file is a JSON header (names, numbers, strings, the ``l_actual`` tree, and where each
array lies) followed by the arrays' raw little-endian doubles; it is read with ``json`` and ``numpy.frombuffer``
only.  Nothing in it is unpickled or evaluated as Python: ``l_actual``'s tree has a handful of node kinds
(numbers, the variables of :data:`L_ACTUAL_NAMES`, + - * / **, and the NumPy functions of :data:`FUNCTIONS`), each
checked when the plan is read.

A warm run only ever runs to success: a run that diverges or gives a value that is not finite is run again the cold
way, which says where and why.  ``FABC_SYMBOLIC_CACHE=off`` turns plans off too.  Not tracked: data files that a
design file reads itself while it loads (turn the caches off for such a design).
"""

from __future__ import annotations

import ast
import ctypes
import hashlib
import json
import operator
import os
import sys
import sysconfig
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.core.errors import ToolkitError
from toolkit.sim.results import SimulationResult, Trace

#: The format of a plan file; another is not read.
PLAN_FORMAT = "fabc-plan/2"
#: The packages whose versions a plan records (what the cold run's numbers depend on).
PACKAGES = ("numpy", "sympy", "scipy", "casadi")
#: The compile cache's record of a library's SHA-256, in the library's folder (:mod:`toolkit.sim.fastsim`).
LIBRARY_HASH_FILE = "lib.sha256"
#: The quantities watched for divergence (:func:`toolkit.sim.guards.check_divergence`, and the numpy engine's
#: test at every sample).
WATCHED = ("v", "omega", "e_x", "e_y")
#: Values beyond this multiple of the initial error scale mean the loop has diverged.
DIVERGENCE_FACTOR = 1e6


class PlanNotApplicable(ToolkitError, RuntimeError):
    """A warm run left the plan's success path (a value not finite, a divergence): run it the cold way."""


@dataclass(frozen=True)
class RunPlan:
    """Plain data for :func:`results` (see the module docstring); arrays as :mod:`toolkit.sim.fastsim` makes them."""

    t: np.ndarray
    leader: np.ndarray
    signals: tuple[np.ndarray, ...]
    initial_states: tuple[np.ndarray, ...]
    params: np.ndarray
    output_names: tuple[str, ...]
    state_names: tuple[str, ...]
    columns: tuple[str, ...]
    c: float
    l_actual: tuple
    divergence_bound: float
    info: Mapping[str, object]
    library_path: str
    library_name: str
    scenario_text: str | None = None


#: The variables ``l_actual``'s formula may read (:func:`follower_columns` gives each).
L_ACTUAL_NAMES = ("x_l", "y_l", "theta_l", "x_f", "y_f", "alpha", "c")
#: The NumPy functions an expression tree may call, by the name NumPy's printer gives them.
FUNCTIONS = {name: getattr(np, name) for name in (
    "sin", "cos", "tan", "arcsin", "arccos", "arctan", "arctan2", "sinh", "cosh", "tanh", "exp", "log", "sqrt",
    "hypot", "abs", "absolute", "sign")}
_BINARY = {ast.Add: ("add", operator.add), ast.Sub: ("sub", operator.sub), ast.Mult: ("mul", operator.mul),
           ast.Div: ("div", operator.truediv), ast.Pow: ("pow", operator.pow)}
_BY_TAG = {tag: fn for tag, fn in _BINARY.values()}
#: The deepest expression tree read (a formula of the toolkit's is a dozen levels).
MAX_TREE_DEPTH = 64


class PlanFormatError(ToolkitError, ValueError):
    """A plan file (or an expression tree in it) is not what :func:`encode_entry` writes."""


def expression_data(source: str) -> tuple:
    """The NumPy expression ``source`` (as SymPy's NumPy printer writes it: ``numpy.sin(theta_l)*c + x_f``) as a
    tree of tuples: ``("num", "2")``, ``("var", "x_f")``, ``("add", a, b)`` (and sub, mul, div, pow),
    ``("neg", a)``, ``("call", "sin", a, ...)``.  Parsed (:mod:`ast`), never evaluated;
    :func:`evaluate` computes it with the operations in the order Python would, so the values are the bits the
    source gives.  :class:`PlanFormatError` for anything else."""
    def conv(node: ast.AST) -> tuple:
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            return (_BINARY[type(node.op)][0], conv(node.left), conv(node.right))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            return ("neg" if isinstance(node.op, ast.USub) else "pos", conv(node.operand))
        if isinstance(node, ast.Name) and node.id in L_ACTUAL_NAMES:
            return ("var", node.id)
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return ("num", repr(node.value))
        if (isinstance(node, ast.Call) and not node.keywords and isinstance(node.func, ast.Attribute)
                and isinstance(node.func.value, ast.Name) and node.func.value.id == "numpy"
                and node.func.attr in FUNCTIONS):
            return ("call", node.func.attr, *(conv(a) for a in node.args))
        raise PlanFormatError(f"l_actual: {ast.dump(node)[:80]} is not one of the forms a plan holds")

    try:
        return conv(ast.parse(source, mode="eval").body)
    except SyntaxError as exc:
        raise PlanFormatError(f"l_actual: not an expression ({exc.msg})") from None


def _checked_tree(tree: object, depth: int = 0) -> tuple:
    """``tree`` (lists from JSON) as the tuples :func:`expression_data` makes, every node checked."""
    if depth > MAX_TREE_DEPTH or not (isinstance(tree, list | tuple) and tree and isinstance(tree[0], str)):
        raise PlanFormatError("l_actual: a node must be a list starting with its kind, not nested too deeply")
    kind, rest = tree[0], tree[1:]
    if (kind in _BY_TAG and len(rest) == 2) or (kind in ("neg", "pos") and len(rest) == 1):
        return (kind, *(_checked_tree(r, depth + 1) for r in rest))
    if kind == "var" and len(rest) == 1 and rest[0] in L_ACTUAL_NAMES:
        return ("var", rest[0])
    if kind == "num" and len(rest) == 1 and isinstance(rest[0], str) and len(rest[0]) <= 40:
        _number(rest[0])
        return ("num", rest[0])
    if kind == "call" and rest and rest[0] in FUNCTIONS:
        return ("call", rest[0], *(_checked_tree(r, depth + 1) for r in rest[1:]))
    raise PlanFormatError(f"l_actual: a node of kind {kind[:20]!r} with {len(rest)} arguments is not one a plan "
                          "holds")


def _number(text: str) -> int | float:
    try:
        return int(text)
    except ValueError:
        return float(text)


def evaluate(tree: tuple, names: Mapping[str, Any]) -> Any:
    """The value of an expression tree of :func:`expression_data` with the variables ``names`` (numpy arrays or
    floats)."""
    kind = tree[0]
    if kind == "var":
        return names[tree[1]]
    if kind == "num":
        return _number(tree[1])
    if kind == "neg":
        return -evaluate(tree[1], names)
    if kind == "pos":
        return +evaluate(tree[1], names)
    if kind == "call":
        return FUNCTIONS[tree[1]](*(evaluate(a, names) for a in tree[2:]))
    return _BY_TAG[kind](evaluate(tree[1], names), evaluate(tree[2], names))


def follower_columns(plan: RunPlan, i: int, states: np.ndarray, outs: np.ndarray) -> dict[str, np.ndarray]:
    """Follower ``i``'s result columns from its rollout: ``states`` ``(n_state, n)`` after each sample and ``outs``
    ``(len(output_names), n)``; the pose before each sample, the signals' ``l`` and ``alpha`` and ``l_actual``."""
    s0, sig = plan.initial_states[i], plan.signals[i]
    before = np.column_stack([s0, states[:, :-1]])
    cols = dict(zip(plan.output_names, outs, strict=True))
    x, y = before[0], before[1]
    names = {"x_l": sig[0], "y_l": sig[1], "theta_l": sig[2], "x_f": x, "y_f": y, "alpha": sig[7], "c": plan.c}
    # l_actual's formula was printed by SymPy in the cold run (toolkit.sim.simulation.actual_distance_source) and kept
    # as a tree, computed here in the order the printed source would be
    cols.update({"x": x, "y": y, "theta": before[2], "l": sig[5], "alpha": sig[7],
                 "l_actual": evaluate(plan.l_actual, names)})
    if "theta_d" in plan.state_names:
        cols["theta_d"] = before[3 + plan.state_names.index("theta_d")]
    return cols


def diverges(plan: RunPlan, cols: Mapping[str, np.ndarray]) -> bool:
    """Whether a watched column leaves the divergence bound or is not finite (the cold path then names it)."""
    return any(not np.all(np.abs(cols[w]) <= plan.divergence_bound) for w in WATCHED)


def assemble(plan: RunPlan, followers: Sequence[Mapping[str, np.ndarray]], engine: str) -> SimulationResult:
    """The :class:`~toolkit.sim.results.SimulationResult` of the followers' columns."""
    traces = tuple(Trace({c: np.asarray(cols[c], float) for c in plan.columns}) for cols in followers)
    lead = Trace({"x": plan.leader[:, 0], "y": plan.leader[:, 1], "theta": plan.leader[:, 2],
                  "v": plan.signals[0][3], "omega": plan.signals[0][4]})
    return SimulationResult(plan.t, lead, traces, {**plan.info, "engine": engine})


# ------------------------------------------------------------------------------------------------- the warm run


#: The largest compiled library hashed (bytes): a rollout's is well under a megabyte; larger is not ours.
MAX_LIBRARY_BYTES = 1 << 30
#: The largest Python source file a plan's dependencies are hashed from, and the largest generated C read (bytes).
MAX_SOURCE_BYTES = 256 << 20


def file_sha256(path: Path) -> str:
    """The hex SHA-256 of the regular file ``path`` (not a link), read in 1 MiB blocks without blocking on a FIFO
    (:func:`toolkit.core.inputfile.sha256_regular_file`); :class:`~toolkit.core.inputfile.InputFileError` if it is
    none."""
    from toolkit.core.inputfile import sha256_regular_file

    return sha256_regular_file(path, MAX_LIBRARY_BYTES, follow_symlinks=False)


def library_problem(lib: Path) -> str | None:
    """Why the compiled library ``lib`` is not the one the compile cache recorded beside it
    (:data:`LIBRARY_HASH_FILE`); ``None`` if it is.  Both are read as regular files only, without blocking."""
    from toolkit.core.inputfile import InputFileError, MissingInputFileError, read_regular_file

    hash_file = lib.parent / LIBRARY_HASH_FILE
    try:
        recorded = read_regular_file(hash_file, 4096, follow_symlinks=False).decode("ascii", "replace").strip()
    except MissingInputFileError:
        return f"has no recorded hash ({hash_file.name})"
    except InputFileError as exc:
        return f"has a recorded hash that cannot be used ({exc})"
    try:
        actual = file_sha256(lib)
    except MissingInputFileError:
        return "is missing"
    except InputFileError as exc:
        return f"cannot be used: {exc.reason}"
    return None if actual == recorded else f"has SHA-256 {actual[:12]}..., not the recorded {recorded[:12]}..."


def run(plan: RunPlan, rollout) -> SimulationResult:
    """The run of ``plan`` with ``rollout(s0, signals, params) -> (states, outs)``; :class:`PlanNotApplicable` where
    it leaves the success path."""
    followers = []
    for i, s0 in enumerate(plan.initial_states):
        states, outs = rollout(s0, plan.signals[i], plan.params)
        if not (np.isfinite(states).all() and np.isfinite(outs).all()):
            raise PlanNotApplicable("a value is not finite")
        cols = follower_columns(plan, i, states, outs)
        if diverges(plan, cols):
            raise PlanNotApplicable("the run diverges")
        followers.append(cols)
    return assemble(plan, followers, "compiled")


def ctypes_rollout(lib_path: Path, name: str):
    """``(s0, signals, params) -> (states, outs)`` calling the compiled rollout ``name`` (the C of
    :func:`toolkit.codegen.closed_loop.rollout_driver_source`) in the library ``lib_path`` through ctypes, without
    CasADi; the library must have the SHA-256 recorded beside it (:data:`LIBRARY_HASH_FILE`), or
    :class:`PlanNotApplicable`."""
    from toolkit.symbolic.cache import cache_root, untrusted

    # a plan names its library, and loading a library runs its code: only the compile cache's own, in folders that
    # no one else can write, is loaded
    distrust = untrusted(lib_path.parent, cache_root())
    if distrust is not None:
        raise PlanNotApplicable(f"the library {lib_path} is not loaded: {distrust}")
    problem = library_problem(lib_path)
    if problem is None:
        problem = None if (why := untrusted(lib_path, cache_root())) is None else f"is not loaded: {why}"
    if problem is not None:
        raise PlanNotApplicable(f"the library {lib_path} {problem}")
    lib = ctypes.CDLL(str(lib_path))
    int_size = getattr(lib, f"{name}_casadi_int_size", None)  # CasADi >= 3.7.1 writes it; 3.7.0 does not
    if int_size is not None:
        ints_ok = int_size() == ctypes.sizeof(ctypes.c_longlong)
    else:  # the generated source beside the library says which integer type it was compiled with
        from toolkit.core.inputfile import InputFileError, read_regular_file

        try:
            source = read_regular_file(lib_path.parent / f"{name}.c", MAX_SOURCE_BYTES, follow_symlinks=False)
            ints_ok = b"\n#define casadi_int long long int\n" in source
        except InputFileError:
            ints_ok = False
    if not ints_ok:
        raise PlanNotApplicable(f"the library {lib_path} does not have the expected integer type")
    from toolkit.core.boundary import BoundaryError, check_buffers, library_slots

    try:
        slots_in, slots_out, (sz_arg, sz_res, sz_iw, sz_w) = library_slots(lib, name)
    except BoundaryError as exc:
        raise PlanNotApplicable(f"the library {lib_path}: {exc}") from exc
    if len(slots_in) != 3 or len(slots_out) != 2:
        raise PlanNotApplicable(f"the library {lib_path} declares {len(slots_in)} inputs and {len(slots_out)} "
                                "outputs, not a rollout's 3 (state0, signals, params) and 2 (states, outs)")
    fn = getattr(lib, name)
    dp = ctypes.POINTER(ctypes.c_double)
    fn.argtypes = [ctypes.POINTER(dp), ctypes.POINTER(dp), ctypes.POINTER(ctypes.c_longlong), dp, ctypes.c_int]
    fn.restype = ctypes.c_int
    # as many pointers as the library says it reads (those beyond the three are null: CasADi's "absent")
    n_arg, n_res = max(sz_arg, 3), max(sz_res, 2)
    iw = (ctypes.c_longlong * max(sz_iw, 1))()
    w = (ctypes.c_double * max(sz_w, 1))()

    def rollout(s0: np.ndarray, signals: np.ndarray, params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ins = [np.ascontiguousarray(s0, float), np.ascontiguousarray(np.asarray(signals, float).T),
               np.ascontiguousarray(params, float)]
        outs = [np.empty((slot.cols, slot.rows)) for slot in slots_out]
        try:  # the plan's arrays against the library's declared sizes: a misfit is never called
            check_buffers(name, slots_in, slots_out, ins, outs)
        except BoundaryError as exc:
            raise PlanNotApplicable(f"the plan does not fit the library {lib_path}: {exc}") from exc
        arg = (dp * n_arg)(*(a.ctypes.data_as(dp) for a in ins))
        res = (dp * n_res)(*(o.ctypes.data_as(dp) for o in outs))
        if fn(arg, res, iw, w, 0) != 0:
            raise PlanNotApplicable(f"the rollout {name} failed")
        return outs[0].T, outs[1].T

    return rollout


# ---------------------------------------------------------------------------------------- keys and dependencies


def plan_folder() -> Path:
    """``plans/`` in :func:`toolkit.symbolic.cache.cache_root` (``$FABC_CACHE_DIR``)."""
    from toolkit.symbolic.cache import cache_root

    return cache_root() / "plans"


def command_key(scenario_path: Path, scenario_bytes: bytes, controller: str | None, mode: str, engine: str) -> str:
    """The hex SHA-256 that names the plan of one ``fabc simulate`` command (see the module docstring)."""
    import toolkit

    h = hashlib.sha256()
    # the working folder too: a relative --controller (or a file a scenario names relative to it) means another
    # file elsewhere
    for part in (PLAN_FORMAT, toolkit.__version__, os.getcwd(), str(scenario_path.resolve()), repr(controller), mode,
                 engine):
        h.update(part.encode() + b"\0")
    h.update(hashlib.sha256(scenario_bytes).digest())
    return h.hexdigest()


def _installed_roots() -> tuple[str, ...]:
    paths = sysconfig.get_paths()
    roots = {paths[k] for k in ("stdlib", "platstdlib", "purelib", "platlib") if k in paths}
    return tuple(str(Path(r).resolve()) + os.sep for r in roots)


def source_files(extra: Sequence[Path] = ()) -> list[str]:
    """The Python files this process has imported from outside the standard library and the installed packages
    (the toolkit's modules in a source checkout or an editable install, a user's modules), the plant files it has
    loaded (:func:`toolkit.plants.files.loaded_plant_files`), and ``extra``."""
    import toolkit

    roots = _installed_roots()
    own = str(Path(toolkit.__file__).resolve().parent) + os.sep
    found = set()
    for module in list(sys.modules.values()):
        f = getattr(module, "__file__", None)
        if not f or not f.endswith(".py"):
            continue
        p = str(Path(f).resolve())
        if p.startswith(own) or not p.startswith(roots):
            found.add(p)
    found.update(str(Path(p).resolve()) for p in extra)
    from toolkit.plants.files import loaded_plant_files  # the plant files are run, not imported

    found.update(loaded_plant_files())
    return sorted(found)


def _digest(path: str) -> str | None:
    """The hex SHA-256 of the dependency ``path``, or ``None`` if it is no regular file (a FIFO is not waited
    for, a device not read: a plan names these paths, and a plan may come from anyone who can write the cache)."""
    from toolkit.core.inputfile import InputFileError, sha256_regular_file

    try:
        return sha256_regular_file(path, MAX_SOURCE_BYTES)
    except InputFileError:
        return None


def versions() -> dict[str, str]:
    """Python's version and those of :data:`PACKAGES` (``absent`` for one not installed)."""
    from importlib import metadata

    out = {"python": sys.version.split()[0]}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "absent"
    return out


def store(key: str, plan: RunPlan, dependencies: Sequence[str]) -> None:
    """Write the plan of command ``key`` with the SHA-256 of each of ``dependencies`` and :func:`versions`; a plan
    that cannot be written costs the next run its speed, never this one its result."""
    from toolkit.symbolic.cache import write_entry

    deps = [(str(p), _digest(str(p))) for p in dependencies]
    write_entry(plan_folder() / f"{key[:32]}.plan", {"format": PLAN_FORMAT, "key": key, "plan": plan,
                                                     "dependencies": deps, "versions": versions()}, "run plan",
                encode=encode_entry)


def lookup(key: str) -> RunPlan | None:
    """The stored plan of command ``key`` if it is still true (see the module docstring), else ``None``."""
    from toolkit.symbolic.cache import read_entry

    found, entry = read_entry(plan_folder() / f"{key[:32]}.plan", "run plan", "running the cold way",
                              decode=decode_entry)
    if not found or not isinstance(entry, dict) or entry.get("key") != key:
        return None
    if any(_digest(path) != digest for path, digest in entry["dependencies"]):
        return None
    if entry["versions"] != versions():
        return None
    plan = entry["plan"]
    return plan if isinstance(plan, RunPlan) else None


# ------------------------------------------------------------------------------------------- the plan file format


#: The plan's fields of each kind, as the file holds them.
_ARRAY_FIELDS = ("t", "leader", "params")
_ARRAY_LIST_FIELDS = ("signals", "initial_states")
_NAME_FIELDS = ("output_names", "state_names", "columns")
_NUMBER_FIELDS = ("c", "divergence_bound")
_TEXT_FIELDS = ("library_path", "library_name")


def encode_entry(entry: object) -> bytes:
    """A plan entry (``format``, ``key``, ``plan``, ``dependencies``, ``versions``) as bytes: an 8-byte length, a
    JSON header, then every array's doubles (little-endian, in the array's own C or Fortran order)."""
    if not isinstance(entry, Mapping) or not isinstance(entry.get("plan"), RunPlan):
        raise TypeError("a plan entry holds a RunPlan")
    plan: RunPlan = entry["plan"]
    blobs: list[bytes] = []
    table: list[dict[str, object]] = []
    offset = 0

    def array(a: np.ndarray) -> int:
        nonlocal offset
        a = np.asarray(a)
        if a.dtype != np.float64:
            raise TypeError(f"a plan's arrays are of doubles, not {a.dtype}")
        order = "F" if a.flags.f_contiguous and not a.flags.c_contiguous else "C"
        data = a.astype("<f8", copy=False).tobytes(order=order)
        table.append({"shape": list(a.shape), "order": order, "offset": offset, "nbytes": len(data)})
        blobs.append(data)
        offset += len(data)
        return len(table) - 1

    doc = {
        "format": PLAN_FORMAT, "key": str(entry["key"]),
        "dependencies": [[str(p), d] for p, d in entry["dependencies"]],
        "versions": dict(entry["versions"]),
        "plan": {
            **{f: array(getattr(plan, f)) for f in _ARRAY_FIELDS},
            **{f: [array(a) for a in getattr(plan, f)] for f in _ARRAY_LIST_FIELDS},
            **{f: list(getattr(plan, f)) for f in _NAME_FIELDS},
            **{f: float(getattr(plan, f)) for f in _NUMBER_FIELDS},
            **{f: str(getattr(plan, f)) for f in _TEXT_FIELDS},
            "l_actual": plan.l_actual, "info": dict(plan.info), "scenario_text": plan.scenario_text,
        },
        "arrays": table,
    }
    header = json.dumps(doc, allow_nan=False, separators=(",", ":")).encode("utf-8")
    return len(header).to_bytes(8, "little") + header + b"".join(blobs)


def _strings(value: object, what: str) -> list[str]:
    if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
        raise PlanFormatError(f"{what} must be a list of strings")
    return value


def decode_entry(body: bytes) -> dict[str, object]:
    """The plan entry of ``body`` (:func:`encode_entry`), every part checked; :class:`PlanFormatError` if it is
    not one.  Built from JSON and the arrays' bytes only."""
    if len(body) < 8:
        raise PlanFormatError("shorter than its header")
    size = int.from_bytes(body[:8], "little")
    if not 0 < size <= len(body) - 8:
        raise PlanFormatError("its header length does not fit the file")
    doc = json.loads(body[8:8 + size].decode("utf-8"))
    blob = memoryview(body)[8 + size:]
    if not (isinstance(doc, dict) and doc.get("format") == PLAN_FORMAT and isinstance(doc.get("key"), str)
            and isinstance(doc.get("plan"), dict) and isinstance(doc.get("arrays"), list)
            and isinstance(doc.get("versions"), dict) and isinstance(doc.get("dependencies"), list)):
        raise PlanFormatError(f"not a plan of format {PLAN_FORMAT}")
    arrays = []
    for spec in doc["arrays"]:
        if not isinstance(spec, dict):
            raise PlanFormatError("an array's description must be a table")
        shape, order, start, nbytes = spec.get("shape"), spec.get("order"), spec.get("offset"), spec.get("nbytes")
        if not (isinstance(shape, list) and all(isinstance(n, int) and n >= 0 for n in shape) and len(shape) <= 2
                and order in ("C", "F") and isinstance(start, int) and isinstance(nbytes, int) and start >= 0
                and nbytes == 8 * int(np.prod(shape, dtype=np.int64)) and start + nbytes <= len(blob)):
            raise PlanFormatError("an array's shape, order or place does not fit the file")
        flat = np.frombuffer(blob, dtype="<f8", count=nbytes // 8, offset=start)
        arrays.append(np.array(flat.reshape(shape, order=order), dtype=np.float64, order=order))

    def array(index: object) -> np.ndarray:
        if not (isinstance(index, int) and 0 <= index < len(arrays)):
            raise PlanFormatError("an array index does not name an array of the file")
        return arrays[index]

    raw = doc["plan"]
    names = {f.name for f in fields(RunPlan)}
    if set(raw) != names:
        raise PlanFormatError(f"a plan has the fields {', '.join(sorted(names))}")
    values: dict[str, object] = {f: array(raw[f]) for f in _ARRAY_FIELDS}
    for f in _ARRAY_LIST_FIELDS:
        if not isinstance(raw[f], list):
            raise PlanFormatError(f"{f} must be a list of arrays")
        values[f] = tuple(array(i) for i in raw[f])
    values.update({f: tuple(_strings(raw[f], f)) for f in _NAME_FIELDS})
    for f in _NUMBER_FIELDS:
        if not isinstance(raw[f], int | float) or isinstance(raw[f], bool):
            raise PlanFormatError(f"{f} must be a number")
        values[f] = float(raw[f])
    for f in _TEXT_FIELDS:
        if not isinstance(raw[f], str):
            raise PlanFormatError(f"{f} must be a string")
        values[f] = raw[f]
    if not (raw["scenario_text"] is None or isinstance(raw["scenario_text"], str)) or not isinstance(raw["info"],
                                                                                                       dict):
        raise PlanFormatError("scenario_text must be a string or null, info a table")
    values.update(l_actual=_checked_tree(raw["l_actual"]), info=raw["info"], scenario_text=raw["scenario_text"])
    deps = []
    for pair in doc["dependencies"]:
        if not (isinstance(pair, list) and len(pair) == 2 and isinstance(pair[0], str)
                and (pair[1] is None or isinstance(pair[1], str))):
            raise PlanFormatError("a dependency must be a path and its SHA-256")
        deps.append((pair[0], pair[1]))
    return {"format": PLAN_FORMAT, "key": doc["key"], "plan": RunPlan(**values), "dependencies": deps,
            "versions": doc["versions"]}
