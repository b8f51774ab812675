"""The compiled closed loop of a design: its step and the plant's as one CasADi function, rolled over the horizon
(``mapaccum``), mapped over many runs (``map``), generated as C, compiled and loaded back through the compile cache.

Compiled libraries are cached in ``$FABC_CACHE_DIR`` (unset or empty: ``~/.cache/fabc-toolkit``), one folder per
function keyed by a hash of what it computes, so a second run does not recompile.  Beside each library its
SHA-256 is recorded (``lib.sha256``) when it is built; a cached library whose hash no longer matches, or that
does not load, is removed and rebuilt once (a warning is logged); if the rebuilt one fails too, that is a
:class:`~toolkit.codegen.c_code.BuildError`.  Processes sharing the cache take a lock per entry
(``<entry>.lock``, ``fcntl.flock``) around checking, building and loading it, and every file is written under a
temporary name and renamed, so a reader never sees a partial library.  Compiler calls are limited to
``$FABC_CC_TIMEOUT`` seconds (default 120; :func:`toolkit.codegen.c_code.compiler_timeout`).

The engine that runs these functions on a scenario is :mod:`toolkit.sim.fastsim`.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import logging
import os
import shutil
import stat
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import casadi as ca
import numpy as np

from toolkit.codegen.c_code import (
    BuildError,
    build_shared,
    compiler_timeout,
    generate_c,
    load,
    shared_library_path,
    trusted_pointers,
)
from toolkit.codegen.closed_loop import rollout_driver_source
from toolkit.core.atomic import write_atomic
from toolkit.core.boundary import BoundaryError, casadi_slots, check_buffers
from toolkit.core.errors import ToolkitValueError
from toolkit.sim.runplan import (
    LIBRARY_HASH_FILE,
    file_sha256,
    library_problem,
)
from toolkit.sim.setup import DesignController
from toolkit.symbolic import cache as symbolic_cache

try:
    import fcntl
except ImportError:  # not POSIX: no inter-process lock (the atomic renames still keep readers safe)
    fcntl = None  # type: ignore[assignment]

_log = logging.getLogger(__name__)

#: How long a process waits for another one building the same cache entry, beyond the compiler time limit [s].
LOCK_WAIT_MARGIN_S = 120.0




def cache_dir() -> Path:
    """The compile cache: ``$FABC_CACHE_DIR``, or ``~/.cache/fabc-toolkit`` if that is unset or empty
    (:func:`toolkit.symbolic.cache.cache_root`)."""
    return symbolic_cache.cache_root()


@contextlib.contextmanager
def _entry_lock(lock_path: Path, wait_s: float) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``lock_path`` (waiting at most ``wait_s`` seconds for another process)."""
    if fcntl is None:
        yield
        return
    fd = _open_lock(lock_path)
    try:
        deadline = time.monotonic() + wait_s
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise BuildError(f"the compile cache entry {lock_path.with_suffix('')} has been locked by "
                                     f"another process for more than {wait_s:g} s (lock file {lock_path}); "
                                     "if no other fabc process is running, delete the lock file") from None
                time.sleep(0.05)
        yield
    finally:
        os.close(fd)  # releases the lock


def _open_lock(lock_path: Path) -> int:
    """A descriptor of the regular file ``lock_path``, made if absent.  Opened without blocking and without
    following a link: a FIFO, a device, a link or a folder in its place is removed, with a warning, and the lock
    file made again (it holds nothing; only its ``flock`` matters)."""
    import errno

    flags = os.O_RDWR | os.O_CREAT | os.O_NONBLOCK | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0)
    for attempt in range(2):
        try:
            fd = os.open(lock_path, flags, 0o644)
        except OSError as exc:
            # only a link (ELOOP under O_NOFOLLOW) or a folder stands in for the file; a lock file we may not open
            # (another user's) is never removed, or two processes would each hold "the" lock
            if attempt or exc.errno not in (errno.ELOOP, errno.EISDIR):
                raise
            what = "a symbolic link or a folder"
        else:
            if stat.S_ISREG(os.fstat(fd).st_mode):
                return fd
            os.close(fd)
            what = "not a regular file (a FIFO, socket or device)"
            if attempt:
                raise BuildError(f"compile cache: the lock file {lock_path} is {what}, also after making it again")
        _log.warning("compile cache: the lock file %s is %s; removing it and making it again", lock_path, what)
        _remove(lock_path)
    raise AssertionError("unreachable")  # pragma: no cover - the second attempt returns or raises


def _remove(path: Path) -> None:
    """Remove what stands at ``path`` in the compile cache: a file, a FIFO, a link, or a folder and its content."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)


def _discard(out: Path, lib: Path) -> None:
    """Remove a cached library, its source stamp and its hash file (the sources stay), whatever stands there."""
    for p in (lib, lib.with_name(lib.name + ".sha256"), out / LIBRARY_HASH_FILE):
        _remove(p)


#: What a library's ``build`` returns: the CasADi functions to generate, extra C (the loops), and the functions
#: that only the extra C calls, with real arrays (:func:`~toolkit.codegen.c_code.trusted_pointers`).
_Build = Callable[[], tuple[list[ca.Function], str, tuple[str, ...]]]


def _build_and_load(build: _Build, out: Path, name: str) -> ca.Function:
    lib = shared_library_path(out, name)
    functions, extra_c, trusted = build()
    source = generate_c(functions, out, name).source
    text = source.read_text()
    for function in trusted:  # called only by extra_c, with real arrays
        text = trusted_pointers(text, function)
    write_atomic(source, text + extra_c, keep_unchanged=True)
    built = build_shared(out, name)
    write_atomic(out / LIBRARY_HASH_FILE, file_sha256(built) + "\n")
    try:
        return load(built, name)
    except BuildError:
        _discard(out, lib)  # a library that does not load is never left in the cache
        raise


def _cached_library(build: _Build, out: Path, name: str) -> ca.Function:
    """Load the cached library ``name`` from ``out``, building it (``build``: the functions and the extra C) if
    absent and rebuilding it once if broken."""
    lib = shared_library_path(out, name)
    if not (lib.exists() or (out / LIBRARY_HASH_FILE).exists()):
        return _build_and_load(build, out, name)
    problem = library_problem(lib)
    if problem is None:
        try:
            return load(lib, name)
        except BuildError as exc:
            problem = f"does not load ({exc})"
    _log.warning("compile cache: the cached library %s %s; rebuilding it", lib, problem)
    _discard(out, lib)
    try:
        return _build_and_load(build, out, name)
    except BuildError as exc:
        raise BuildError(f"compile cache: the cached library {lib} {problem}, and rebuilding it failed: {exc}",
                         exc.stderr, command=exc.command, returncode=exc.returncode, timed_out=exc.timed_out) from None


def _compiled_step_rollout(step: ca.Function, label: str, n_steps: int, batch: int, with_states: bool) -> ca.Function:
    """The rollout of the closed-loop ``step`` as C loops, from the compile cache (see :func:`design_rollout`)."""
    key = step_rollout_key(step, n_steps, batch, with_states)
    name = f"rollout_{label}_{key}"
    timeout = compiler_timeout()  # a bad $FABC_CC_TIMEOUT is reported even when the cache holds the library
    root = cache_dir()
    out = root / name

    def build() -> tuple[list[ca.Function], str, tuple[str, ...]]:  # the step's C and the loops around it
        sx = step.sx_in()
        named = ca.Function(f"{name}_step", sx, step.call(sx), step.name_in(), step.name_out())
        return ([named], rollout_driver_source(name, named.name(), named, n_steps, with_states, batch),
                (named.name(),))

    try:
        symbolic_cache.make_private_folder(out)  # only the user may write where their code is loaded from
        distrust = _distrust(out, name)
        if distrust is not None:
            _log.warning("compile cache: not using %s: %s; building in a private temporary folder", out, distrust)
            return _private_build(build, name)
        with _entry_lock(root / f"{name}.lock", timeout + LOCK_WAIT_MARGIN_S):
            return _cached_library(build, out, name)
    except OSError as exc:  # the cache folder cannot be written or read
        raise BuildError(f"compile cache {out} ($FABC_CACHE_DIR): {exc}") from None


def _distrust(out: Path, name: str) -> str | None:
    """Why the compile cache's entry ``out`` must not be loaded from (someone else could have written its library,
    :func:`toolkit.symbolic.cache.untrusted`), or ``None``."""
    root = cache_dir()
    problem = symbolic_cache.untrusted(out, root)
    for p in (shared_library_path(out, name), out / LIBRARY_HASH_FILE):
        # a link, FIFO or folder in a file's place is damage, which the cache repairs (library_problem: never read
        # through a link, removed, built again); a regular file must be the user's own
        with contextlib.suppress(OSError):
            if problem is None and stat.S_ISREG(os.lstat(p).st_mode):
                problem = symbolic_cache.untrusted(p, root)
    return problem


def _private_build(build: _Build, name: str) -> ca.Function:
    """The library ``name`` built and loaded from a temporary folder of this process's own, removed at once (the
    loaded library stays mapped): for a compile cache that cannot be trusted."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="fabc-build-") as tmp:
        return _build_and_load(build, Path(tmp), name)


def _mapped(f: ca.Function, batch: int) -> ca.Function:
    if batch > 1:
        f = f.map(f"{f.name()}_x{batch}", "serial", batch, [1], [])  # the signals (input 1) are shared by all runs
    return f


#: The modules whose code shapes a compiled rollout beyond its one-step function: how the step is rolled and
#: mapped, and how C is generated and compiled.
ROLLOUT_SOURCES = ("toolkit.codegen.closed_loop", "toolkit.codegen.c_code", "toolkit.sim.fastsim")


def step_rollout_key(step: ca.Function, n_steps: int, batch: int, with_states: bool) -> str:
    """The compile-cache key of a rollout: a hash of the one-step function and the horizon, not of the rollout.

    The rollout is the step repeated (:func:`~toolkit.codegen.closed_loop.rollout_driver_source`), so the
    serialized step (a few kB, whatever ``n_steps``), the horizon, the batch width, the outputs kept, the CasADi
    version and the sources of :data:`ROLLOUT_SOURCES` determine the library; hashing the serialized rollout
    instead cost 0.4 s for case B.
    """
    digest = hashlib.sha256(step.serialize().encode())
    digest.update(f"|{n_steps}|{batch}|{int(with_states)}|casadi {ca.__version__}|".encode())
    digest.update(symbolic_cache.key("rollout", (), ROLLOUT_SOURCES).encode())
    return digest.hexdigest()[:16]


def call_buffered(f: ca.Function, args: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Evaluate ``f`` on numpy arrays through ``Function.buffer`` (no DM conversion; ~0.1 us of overhead).

    ``args[i]`` has ``f``'s shape of input ``i`` (``(rows, cols)``, or ``(rows * cols,)``); the outputs come back
    with ``f``'s output shapes.  ``Function.buffer`` hands CasADi raw pointers, so every buffer is checked against
    ``f``'s declared sizes first (:func:`toolkit.core.boundary.check_buffers`).

    Raises
    ------
    toolkit.core.boundary.BoundaryError
        An argument is missing or has another size or shape than ``f`` declares; ``f`` was not called.
    """
    slots_in, slots_out = casadi_slots(f)
    if len(args) != len(slots_in):
        raise BoundaryError(f"{f.name()}: {len(args)} input buffers for its {len(slots_in)} inputs "
                            f"({', '.join(map(str, slots_in))})")
    keep = []
    for slot, a in zip(slots_in, args, strict=True):
        a = np.asarray(a, float)
        shapes = {(slot.rows, slot.cols), (slot.size,)} | ({()} if slot.size == 1 else set())
        if a.shape not in shapes:  # reshaping any array of the right size would hide a mix-up of arguments
            raise BoundaryError(f"{f.name()}: input {slot}: the argument has shape {a.shape}, the function reads "
                                f"({slot.rows}, {slot.cols})")
        keep.append(np.ascontiguousarray(a.reshape(slot.rows, slot.cols, order="F").T))  # column-major
    outs = [np.empty((slot.cols, slot.rows)) for slot in slots_out]
    check_buffers(f.name(), slots_in, slots_out, keep, outs)
    buf, trigger = f.buffer()
    for i, col in enumerate(keep):
        buf.set_arg(i, memoryview(col))
    for j, o in enumerate(outs):
        buf.set_res(j, memoryview(o))
    trigger()
    return [o.T for o in outs]


# ---- design files (toolkit.control.design)
# -------------------------------------------------------------------------------
@functools.lru_cache(maxsize=16)
def design_closed_loop_step(controller: DesignController, outputs: tuple[str, ...] | None = None) -> ca.Function:
    """``(state, signals[9], params) -> (state_next, out)`` of a design: its step
    (:func:`toolkit.control.step.casadi_step`), then the plant's step over one sample with its inputs held (the
    unicycle's exact arc: :func:`toolkit.plants.forms.casadi_step` of its plant file).

    ``state`` = ``(x_f, y_f, theta_f, *states)``; ``params`` = the robot's (:data:`~toolkit.control.step.ROBOT`)
    and the runtime parameters; ``out`` = the program's ``output_names``, or only ``outputs`` (in that order), so a
    caller that needs the wheels alone does not compute the rest (V2, the reported quantities).
    """
    from toolkit.control.step import POSE, ROBOT, SIGNALS, casadi_step
    from toolkit.plants import PlantError
    from toolkit.plants.forms import casadi_step as plant_casadi_step
    from toolkit.plants.model import TIME

    prog = controller.program
    plant = controller.plant
    if any(TIME in e.free_symbols for e in plant.rates.values()):
        raise PlantError(f"plant {plant.name}: its dynamics depend on t, which the compiled closed-loop step does not "
                         "carry; simulate it with --engine numpy")
    f = casadi_step(prog)
    sx = {n: ca.SX.sym(n) for n in prog.input_names}
    res = dict(zip(f.name_out(), f.call([sx[n] for n in prog.input_names]), strict=True))
    # the plant file's step with the (saturated) inputs held over the sample: exact, or integrated as it declares
    x2, y2, th2 = plant_casadi_step(plant, [sx[n] for n in POSE], [res[u] for u in plant.inputs],
                                    [sx[n] for n in plant.parameters], 0.0, sx["sample_time"])
    state = ca.vertcat(*(sx[n] for n in (*POSE, *prog.state_names)))
    signals = ca.vertcat(*(sx[n] for n in SIGNALS))
    params = ca.vertcat(*(sx[n] for n in (*ROBOT, *(f"par_{p}" for p in prog.parameter_names))))
    nxt = ca.vertcat(x2, y2, th2, *(res[f"{n}_next"] for n in prog.state_names))
    if outputs is not None:
        unknown = [n for n in outputs if n not in prog.output_names]
        if unknown or not outputs:
            raise ToolkitValueError(f"design {controller.kind}: outputs must be some of {', '.join(prog.output_names)}"
                                    f", got {', '.join(unknown) or 'none'}")
    out = ca.vertcat(*(res[n] for n in (prog.output_names if outputs is None else outputs)))
    return ca.Function(f"{controller.kind}_closed_loop_step", [state, signals, params], [nxt, out],
                       ["state", "signals", "params"], ["state_next", "out"], {"cse": True})


@functools.lru_cache(maxsize=16)
def design_rollout(controller: DesignController, n_steps: int, batch: int = 1, compile_c: bool = True,
                   with_states: bool = True, outputs: tuple[str, ...] | None = None) -> ca.Function:
    """The rollout of ``n_steps`` samples of a design's closed loop, mapped over ``batch`` runs: C loops over its
    closed-loop step (:func:`design_closed_loop_step`) from the compile cache, or CasADi's ``mapaccum`` on its
    virtual machine if not ``compile_c``.  ``outputs``: the rows of ``outs`` (default: the program's
    ``output_names``); only they are computed.

    Compiled: the library comes from the compile cache (:func:`cache_dir`; built, verified by its recorded SHA-256
    and rebuilt once if broken, see the module docstring).

    Raises
    ------
    CompilerNotFoundError
        No C compiler.
    BuildError
        The compiler failed, hung (``$FABC_CC_TIMEOUT`` s, default 120) or wrote a library that does not load,
        also after one rebuild; the cache folder is not writable; or ``$FABC_CC_TIMEOUT`` is invalid.
    """
    step = design_closed_loop_step(controller, outputs)
    if not compile_c:
        acc = step.mapaccum("rollout", n_steps, [0], [0])
        s0, sig = ca.MX.sym("state0", step.size1_in(0)), ca.MX.sym("signals", step.size1_in(1), n_steps)
        par = ca.MX.sym("params", step.size1_in(2))
        states, outs = acc(s0, sig, ca.repmat(par, 1, n_steps))
        f = (ca.Function(f"{controller.kind}_rollout_{n_steps}", [s0, sig, par], [states, outs],
                         ["state0", "signals", "params"], ["states", "outs"]) if with_states else
             ca.Function(f"{controller.kind}_rollout_outs_{n_steps}", [s0, sig, par], [outs],
                         ["state0", "signals", "params"], ["outs"]))
        return _mapped(f, batch)
    return _compiled_step_rollout(step, controller.kind, n_steps, batch, with_states)
