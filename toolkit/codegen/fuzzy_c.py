"""Any fuzzy system (a ``.fis``, ``.fll`` or ``.toml`` file, or a :class:`~toolkit.fuzzy.system.MamdaniSystem`) as
C, compiled and evaluated; and the conversion between the file formats (``fabc fuzzy codegen``, ``fabc fuzzy eval
--engine c``, ``fabc fuzzy convert``).

:func:`write_c` writes, into one folder, the C of :func:`~toolkit.fuzzy.inference.casadi_function` (the same
expression graph the numpy evaluation runs, under the system's own ``evaluation``: ``interpolant``, ``matlab`` or
``fuzzylite``) through :func:`toolkit.codegen.c_code.generate_c`, with a header comment of this module's and one
convenience function::

    casadi_real <name>_eval(const casadi_real in[N]);   /* in[i]: the i-th input, in the file's order */

beside CasADi's own ``int <name>(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int
mem)``.  ``casadi_real`` is ``double``, or ``float`` in single precision (float literals and libm calls, no
promotion to double).  The files are ``<name>.c``, ``<name>.h``, ``<name>_main.c`` (an example program: inputs on
stdin, the output on stdout) and ``README.md``, which state the inputs' order and ranges, the output's range, the
evaluation's semantics and the operators.

:func:`build_library` compiles them with the toolkit's compiler call (:func:`toolkit.codegen.c_code.build_shared`:
a time limit, any warning a failure); :func:`load_evaluator` loads the library, in double precision through
:func:`toolkit.codegen.c_code.load` (``casadi.external``), in single precision through ``ctypes`` (CasADi's external
functions take doubles); :func:`evaluate_c` does the three in a private temporary folder.

:func:`convert` is ``fabc fuzzy convert``'s logic: read, set the evaluation (``--as``) and the output's number of
points (``--samples``), write whole or not at all; every error names the file it is about.
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
import re
import tempfile
import textwrap
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy.system import DEFAULT_POINTS, MamdaniSystem

__all__ = [
    "EVAL_FLAGS",
    "PRECISIONS",
    "FuzzyC",
    "build_library",
    "c_name",
    "convert",
    "evaluate_c",
    "load_evaluator",
    "semantics",
    "write_c",
    "write_c_folder",
]

#: The precisions of the generated C (``casadi_real`` ``double`` or ``float``).
PRECISIONS = ("double", "single")

#: Names the C function may not take: C99's keywords, names of the C library and of ``<math.h>`` the generated code
#: includes, and CasADi's own prefix.
_C_RESERVED = frozenset(str.split("""
auto break case char const continue default do double else enum extern float for goto if inline int long register
restrict return short signed sizeof static struct switch typedef union unsigned void volatile while _Bool _Complex
_Imaginary main printf scanf fprintf stdin stdout stderr exit abort malloc free memcpy memset strcmp errno
sin cos tan asin acos atan atan2 sinh cosh tanh asinh acosh atanh exp exp2 expm1 log log2 log10 log1p sqrt cbrt
pow hypot floor ceil round trunc fabs fmin fmax fmod fma copysign erf erfc tgamma lgamma nan
sinf cosf tanf expf logf sqrtf powf fabsf fminf fmaxf floorf ceilf NAN INFINITY
"""))
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


@dataclass(frozen=True)
class FuzzyC:
    """What :func:`write_c` wrote: the files and the names of the C functions."""

    source: Path
    header: Path
    main: Path
    readme: Path
    #: CasADi's function (``int name(arg, res, iw, w, mem)``) and the base name of the files
    function: str
    #: the convenience function ``casadi_real <function>_eval(const casadi_real in[N])``
    eval_function: str
    precision: str

    @property
    def paths(self) -> tuple[Path, Path, Path, Path]:
        """The four files."""
        return (self.source, self.header, self.main, self.readme)


def _check_precision(precision: object) -> str:
    if precision not in PRECISIONS:
        raise ToolkitValueError(f"--precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
    return str(precision)


#: The discrete defuzzifiers, decided by exact comparisons of the aggregated output.
DISCRETE_DEFUZZIFIERS = ("bisector", "mom", "som", "lom")


def check_single_precision(system: MamdaniSystem, precision: str) -> None:
    """Refuse single-precision C of the interpolant evaluation (scikit-fuzzy's arithmetic) with a discrete
    defuzzifier: that evaluation decides the maxima and the half-area point by exact comparisons of scikit-fuzzy's
    upsampled aggregate, reproduced in double arithmetic; in float 23-54 % of random points of a test system land on
    another maximum (measured by tests/test_fuzzy_codegen.py), so the C would not be this system.  Double precision,
    or the ``matlab``/``fuzzylite`` evaluations (whose samples float keeps apart) are offered instead."""
    if (precision == "single" and system.evaluation == "interpolant"
            and system.defuzzifier in DISCRETE_DEFUZZIFIERS):
        raise ToolkitValueError(
            f"--precision single: the {system.defuzzifier} defuzzifier of the interpolant evaluation (scikit-fuzzy's) "
            "is decided by exact comparisons that float rounding changes at up to half of the points; use "
            "--precision double, or convert the system to --as matlab or --as fuzzylite first")


def c_name(system: MamdaniSystem, name: str | None = None) -> str:
    """The C name of ``system``'s function and files: ``name``, else the system's name.

    Raises
    ------
    ToolkitValueError
        The name is not a C identifier (a letter, then letters, digits or ``_``), is a C keyword or a name of the C
        or math library (e.g. ``int``, ``exp``), or begins with ``casadi_``; the message says to choose another.
    """
    chosen = system.name if name is None else name
    option = "--name" if name is not None else "the system's name (give another with --name)"
    if not isinstance(chosen, str) or not _IDENT.match(chosen):
        raise ToolkitValueError(f"{option}: {chosen!r} is not a C identifier (a letter followed by letters, digits "
                                "or '_')")
    if chosen in _C_RESERVED or chosen.startswith("casadi_"):
        raise ToolkitValueError(f"{option}: {chosen!r} is a C keyword or a name of the C or math library (or begins "
                                "with CasADi's prefix casadi_); choose another")
    if len(chosen) > 63:
        raise ToolkitValueError(f"{option}: {chosen!r} is longer than 63 characters, C99's limit for a name")
    return chosen


def _g(value: float) -> str:
    """A number as the shortest text that reads back to the same double."""
    return repr(float(value))


def semantics(system: MamdaniSystem) -> list[str]:
    """Sentences stating how ``system`` is evaluated (its ``evaluation``, operators and defuzzifier), for the
    generated C's header comment and README."""
    out = system.output
    lo, hi = out.universe_min, out.universe_max
    d = system.defuzzifier
    if system.evaluation == "matlab":
        n = out.samples or DEFAULT_POINTS["matlab"]
        how = (f"evaluation 'matlab' (MATLAB's evalfis): the aggregated output membership at the {n} points "
               f"linspace({_g(lo)}, {_g(hi)}, {n}), defuzzified by MATLAB's discrete {d} (defuzz); every membership "
               "by its exact formula")
    elif system.evaluation == "fuzzylite":
        n = out.samples or DEFAULT_POINTS["fuzzylite"]
        how = (f"evaluation 'fuzzylite' (fuzzylite's Engine.process): the aggregated output membership at the {n} "
               f"midpoints lo + (i + 1/2) (hi - lo) / {n} of [{_g(lo)}, {_g(hi)}], defuzzified by fuzzylite's {d} "
               "(resolution " + str(n) + "); every membership by its exact formula")
    else:
        grid = "the universe ends and the output terms' vertices" + (
            "" if out.samples is None else f", with linspace({_g(lo)}, {_g(hi)}, {out.samples})")
        if d == "centroid":
            how = ("evaluation 'interpolant' (scikit-fuzzy's ControlSystemSimulation): the exact centroid of the "
                   f"piecewise-linear interpolant of the aggregated output membership through {grid} and every cut "
                   "crossing (closed form, no sampling loop)")
        else:
            how = (f"evaluation 'interpolant' (scikit-fuzzy's ControlSystemSimulation): scikit-fuzzy's {d} of the "
                   f"aggregate's nodes on {grid}, upsampled as scikit-fuzzy upsamples them, with its arithmetic")
        how += "; a curve term is sampled on its variable's universe array as scikit-fuzzy samples it"
    ops = (f"AND {system.and_method}, OR {system.or_method}, implication {system.implication}, aggregation "
           f"{system.aggregation}, defuzzifier {d}")
    return [
        how + ".",
        f"Operators: {ops}; a NOT is 1 - mu; a rule's strength is multiplied by its weight.",
        "Each input is first clipped to its range (MATLAB and fuzzylite evaluate an input outside its range as it "
        "is; inside the ranges the results are theirs).",
        f"Where no rule fires (zero aggregated membership) the output is the fallback {_g(system.fallback)}.",
        "The C computes the same expression graph as toolkit.fuzzy.evaluate (numpy): in double precision equal to it "
        "to rounding (tests/test_fuzzy_codegen.py: 1e-12).",
    ]


def _io_lines(system: MamdaniSystem) -> list[str]:
    lines = []
    for i, var in enumerate(system.inputs):
        lines.append(f"  in[{i}]  {var.name}  range [{_g(var.universe_min)}, {_g(var.universe_max)}]  terms "
                     + ", ".join(var.term_names))
    out = system.output
    lines.append(f"  return  {out.name}  range [{_g(out.universe_min)}, {_g(out.universe_max)}]  terms "
                 + ", ".join(out.term_names))
    return lines


def _header_block(system: MamdaniSystem, fn: str, precision: str, source: str | None) -> str:
    real = "double" if precision == "double" else "float"
    n = len(system.inputs)
    lines = [
        f"{fn}: the Mamdani fuzzy system {system.name!r} as C, generated by toolkit.codegen.fuzzy_c"
        + (f" from {source}" if source else "") + "; do not edit.",
        "",
        f"C99, no dynamic memory, depends only on libm; casadi_real is {real}"
        + ("" if precision == "double" else " (float literals and float libm functions: no promotion to double)")
        + ".",
        "",
        f"  casadi_real {fn}_eval(const casadi_real in[{n}]);",
        f"    the output {system.output.name} at one input point; in[i] is the i-th input, in the file's order:",
        *_io_lines(system),
        "  Inputs must be numbers (a NaN gives an unspecified result).  Reentrant; stack only.",
        f"  int {fn}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);",
        "    CasADi's calling convention: arg[i] points to input i, res[0] to the output; iw and w are work arrays",
        f"    of {fn}_SZ_IW and {fn}_SZ_W elements; mem = {fn}_checkout(); returns 0 on success.",
        "",
        "Semantics:",
    ]
    for sentence in semantics(system):
        lines += textwrap.wrap(sentence, 110, initial_indent="  ", subsequent_indent="    ")
    body = "\n".join((" * " + ln.replace("*/", "* /")).rstrip() for ln in lines)
    return f"/*\n{body}\n */\n"


def _wrapper(system: MamdaniSystem, fn: str, sizes: Mapping[str, int]) -> str:
    """The C of ``<fn>_eval``; ``sizes``: CasADi's work sizes (``ARG``, ``RES``, ``IW``, ``W``) from its header."""
    n = len(system.inputs)
    set_args = "\n".join(f"  arg[{i}] = in + {i};" for i in range(n))
    return f"""
/* {fn}_eval: the output {system.output.name} of the fuzzy system at in[0..{n - 1}] (see the comment at the top). */
CASADI_SYMBOL_EXPORT casadi_real {fn}_eval(const casadi_real in[{n}]) {{
  const casadi_real* arg[{max(1, sizes["ARG"])}];
  casadi_real* res[{max(1, sizes["RES"])}];
  casadi_int iw[{max(1, sizes["IW"])}];
  casadi_real w[{max(1, sizes["W"])}];
  casadi_real out = 0;
{set_args}
  res[0] = &out;
  if ({fn}(arg, res, iw, w, 0) != 0) return (casadi_real) NAN;
  return out;
}}
"""


_CLOSE_HEADER = '#ifdef __cplusplus\n} /* extern "C" */\n#endif\n'


def _replace_block(text: str, block: str, what: str) -> str:
    """``text`` (a file :func:`~toolkit.codegen.c_code.generate_c` wrote) with its leading comment, which describes
    the robot controllers' functions, replaced by ``block``."""
    end = text.find("\n */\n") if text.startswith("/*\n") else -1
    if end < 0:
        raise ToolkitValueError(f"{what}: the generated C does not begin with its comment block")
    return block + text[end + len("\n */\n"):]


def write_c(system: MamdaniSystem, out_dir: str | Path, *, precision: str = "double", name: str | None = None,
            source: str | None = None) -> FuzzyC:
    """Write ``system`` as C into ``out_dir`` (created if needed): ``<name>.c``, ``<name>.h``, ``<name>_main.c``
    and ``README.md`` (the module docstring).

    Parameters
    ----------
    system : MamdaniSystem
        Any system the engine evaluates (every evaluation, operator and defuzzifier).
    out_dir : path
        The folder (the files are written one by one; :func:`write_c_folder` writes a folder whole or not at all).
    precision : {"double", "single"}
        ``casadi_real`` ``double`` or ``float``.
    name : str, optional
        The C name (:func:`c_name`); default the system's name.
    source : str, optional
        The file the system was read from, named in the comments.

    Returns
    -------
    FuzzyC
        The paths and function names.
    """
    from toolkit.codegen.c_code import generate_c
    from toolkit.core.atomic import write_atomic
    from toolkit.fuzzy.inference import casadi_function

    precision = _check_precision(precision)
    check_single_precision(system, precision)
    fn = c_name(system, name)
    out = Path(out_dir)
    generated = generate_c([casadi_function(system, fn)], out, fn, precision=precision)
    block = _header_block(system, fn, precision, source)
    source_text = _replace_block(generated.source.read_text(), block, str(generated.source))
    header_text = _replace_block(generated.header.read_text(), block, str(generated.header))
    sizes = {k: int(v) for k, v in re.findall(rf"#define {fn}_SZ_(ARG|RES|IW|W) (\d+)\n", header_text)}
    if set(sizes) != {"ARG", "RES", "IW", "W"}:
        raise ToolkitValueError(f"{generated.header}: CasADi's header does not define {fn}'s work sizes")
    source_text = source_text.replace("\n" + _CLOSE_HEADER, _wrapper(system, fn, sizes) + "\n" + _CLOSE_HEADER, 1)
    prototype = f"casadi_real {fn}_eval(const casadi_real in[{len(system.inputs)}]);\n"
    if not source_text.rstrip().endswith("#endif") or _CLOSE_HEADER not in header_text or \
            f"{fn}_eval(const" not in source_text:
        raise ToolkitValueError(f"{out}: CasADi's generated C does not end as expected; cannot add {fn}_eval")
    header_text = header_text.replace(_CLOSE_HEADER, prototype + _CLOSE_HEADER, 1)
    main_text = _replace_block(generated.main.read_text(), block, str(generated.main))
    readme = out / "README.md"
    write_atomic(generated.source, source_text)
    write_atomic(generated.header, header_text)
    write_atomic(generated.main, main_text)
    write_atomic(readme, _readme(system, fn, precision, source))
    return FuzzyC(generated.source, generated.header, generated.main, readme, fn, f"{fn}_eval", precision)


def _readme(system: MamdaniSystem, fn: str, precision: str, source: str | None) -> str:
    real = "double" if precision == "double" else "float"
    n = len(system.inputs)
    rows = ["| argument | variable | range | terms |", "|---|---|---|---|"]
    for i, var in enumerate(system.inputs):
        rows.append(f"| `in[{i}]` | `{var.name}` | [{_g(var.universe_min)}, {_g(var.universe_max)}] | "
                    f"{', '.join(var.term_names)} |")
    out = system.output
    rows.append(f"| return value | `{out.name}` | [{_g(out.universe_min)}, {_g(out.universe_max)}] | "
                f"{', '.join(out.term_names)} |")
    flags = "-std=c99 -O2" + (" -Wdouble-promotion" if precision == "single" else "")
    return "\n".join([
        f"# `{fn}`: the fuzzy system `{system.name}` as C",
        "",
        f"Generated by `fabc fuzzy codegen`{f' from `{source}`' if source else ''} (toolkit.codegen.fuzzy_c); do not "
        f"edit.  C99, no dynamic memory, only libm; `casadi_real` is `{real}` ({precision} precision).",
        "",
        "```c",
        f'#include "{fn}.h"',
        f"casadi_real {fn}_eval(const casadi_real in[{n}]);   /* the output at one input point */",
        "```",
        "",
        "The inputs in the file's order, and the output:",
        "",
        *rows,
        "",
        f"`{fn}(arg, res, iw, w, mem)` is the same function in CasADi's calling convention (see `{fn}.h`).",
        "",
        "## Semantics",
        "",
        *(f"* {s}" for s in semantics(system)),
        "",
        "## Build",
        "",
        "```sh",
        f"cc {flags} -c {fn}.c                                 # into your program, with -lm",
        f"cc {flags} {fn}_main.c {fn}.c -o {fn}_main -lm && echo '{' '.join('0' for _ in range(n))}' | ./{fn}_main",
        "```",
        "",
        f"`{fn}_main` reads {n} numbers per evaluation from stdin (in the order above) and prints the output.",
        "",
    ])


def write_c_folder(system: MamdaniSystem, out_dir: str | Path, *, precision: str = "double",
                   name: str | None = None, source: str | None = None) -> FuzzyC:
    """:func:`write_c` into the folder ``out_dir`` as a unit (:func:`toolkit.core.atomic.output_folder`): written whole
    or
    not at all; an existing folder is replaced only if fabc wrote it.  Returns the paths in ``out_dir``."""
    from toolkit.core.atomic import check_output_folder, output_folder

    precision = _check_precision(precision)
    fn = c_name(system, name)
    out = Path(out_dir)
    check_output_folder(out)
    with output_folder(out) as (stage, outputs):
        written = write_c(system, stage, precision=precision, name=fn, source=source)
        outputs.commit()
    return dataclasses.replace(written, **{f: out / getattr(written, f).name
                                           for f in ("source", "header", "main", "readme")})


def build_library(system: MamdaniSystem, folder: str | Path, *, precision: str = "double", name: str | None = None,
                  timeout_s: float | None = None, extra_flags: Sequence[str] = ()) -> tuple[Path, FuzzyC]:
    """Write ``system``'s C into ``folder`` and compile it to a shared library with the toolkit's compiler call
    (:func:`toolkit.codegen.c_code.build_shared`: ``-std=c99 -Wall -Wextra -pedantic -O2``, then ``extra_flags``;
    single precision with ``-Wdouble-promotion``).

    Returns
    -------
    (Path, FuzzyC)
        The library and the written files.

    Raises
    ------
    toolkit.codegen.c_code.CompilerNotFoundError
        No C compiler.
    toolkit.codegen.c_code.BuildError
        The compiler failed, timed out or warned.
    """
    from toolkit.codegen.c_code import SINGLE_FLAGS, build_shared

    written = write_c(system, folder, precision=precision, name=name)
    lib = build_shared(folder, written.function, timeout_s=timeout_s,
                       extra_flags=(*(SINGLE_FLAGS if written.precision == "single" else ()), *extra_flags))
    return lib, written


def load_evaluator(lib: str | Path, system: MamdaniSystem, *, precision: str = "double",
                   name: str | None = None) -> Callable[[Sequence[float]], float]:
    """A Python function ``f(values) -> output`` calling the compiled C of ``system`` in ``lib``; ``values`` are
    the inputs in ``system.inputs`` order.

    Double precision loads CasADi's function through :func:`toolkit.codegen.c_code.load` (``casadi.external``);
    single precision calls ``<name>_eval`` through ``ctypes`` with ``float`` arguments (CasADi's external functions
    take doubles).
    """
    precision = _check_precision(precision)
    fn = c_name(system, name)
    n = len(system.inputs)
    if precision == "double":
        from toolkit.codegen.c_code import load

        f = load(lib, fn)

        def call_double(values: Sequence[float]) -> float:
            return float(f(*(float(v) for v in values)))

        return call_double
    from toolkit.codegen.c_code import BuildError

    try:
        handle = ctypes.CDLL(str(Path(lib).resolve()))
        func = getattr(handle, f"{fn}_eval")
        real_size = getattr(handle, f"{fn}_casadi_real_size")
    except (OSError, AttributeError) as exc:
        raise BuildError(f"cannot load {fn}_eval from the compiled library {lib}: {exc}") from None
    real_size.restype = ctypes.c_int
    if real_size() != ctypes.sizeof(ctypes.c_float):
        raise BuildError(f"{lib}: {fn} is not single-precision C (casadi_real has {real_size()} bytes)")
    func.argtypes = [ctypes.POINTER(ctypes.c_float)]
    func.restype = ctypes.c_float
    buffer = (ctypes.c_float * n)()

    def call_single(values: Sequence[float]) -> float:
        buffer[:] = [float(v) for v in values]
        return float(func(buffer))

    return call_single


#: The optimisation of :func:`evaluate_c`'s one-off build: ``-O0`` compiles a system sampled at fuzzylite's 1000
#: points in about 1 s where ``-O2`` takes about 7 s; IEEE arithmetic is the same (no ``-ffast-math``; C99 mode does
#: not contract ``a * b + c`` into an FMA), so the output is too.
EVAL_FLAGS = ("-O0",)


def evaluate_c(system: MamdaniSystem, values: Mapping[str, float], *, precision: str = "double",
               timeout_s: float | None = None) -> float:
    """``system``'s output at ``values`` (one number per input name) through its C (:func:`write_c`), compiled
    (:data:`EVAL_FLAGS`) in a private temporary folder, removed afterwards, and loaded by :func:`load_evaluator`.

    Raises
    ------
    ToolkitValueError
        An input is missing or unknown, or not a finite number.
    toolkit.codegen.c_code.CompilerNotFoundError
        No C compiler (the message says so and names ``--engine numpy``).
    toolkit.codegen.c_code.BuildError
        The compiler failed, timed out or warned.
    """
    from toolkit.codegen.c_code import BuildError, CompilerNotFoundError, find_compiler

    precision = _check_precision(precision)
    names = system.input_names
    if set(values) != set(names):
        raise ToolkitValueError(f"the system {system.name} takes the inputs {', '.join(names)}; got "
                                f"{', '.join(values) or 'none'}")
    for k in names:
        if not math.isfinite(float(values[k])):
            raise ToolkitValueError(f"input {k}: must be a finite number, got {values[k]!r}")
    try:
        find_compiler()
    except CompilerNotFoundError as exc:
        raise CompilerNotFoundError(f"{exc}: --engine c compiles the system's C and needs one (install cc or set "
                                    "$CC), or use --engine numpy") from None
    with tempfile.TemporaryDirectory(prefix="fabc-fuzzy-c-") as tmp:  # mode 0700: ours alone
        try:
            lib, written = build_library(system, tmp, precision=precision, timeout_s=timeout_s,
                                         extra_flags=EVAL_FLAGS)
        except BuildError as exc:  # the folder it names is removed: say so
            text = str(exc).replace(f"the generated sources are kept in {tmp}", "the generated sources were in a "
                                    "temporary folder, removed").replace(tmp, "TMP")
            raise BuildError(text, exc.stderr, command=exc.command, returncode=exc.returncode,
                             timed_out=exc.timed_out) from None
        f = load_evaluator(lib, system, precision=precision, name=written.function)
        return f([values[k] for k in names])  # the library stays mapped after its file is removed


def convert(input_path: str | Path, output_path: str | Path, *, evaluation: str | None = None,
            samples: int | None = None) -> MamdaniSystem:
    """``fabc fuzzy convert``: read ``input_path``, set its evaluation and output points, write ``output_path`` in
    the format of its suffix, whole or not at all.  Returns the system written.

    Parameters
    ----------
    input_path, output_path : path
        ``.toml``, ``.fis`` or ``.fll`` files (:data:`toolkit.fuzzy.files.FORMATS`).
    evaluation : {"interpolant", "matlab", "fuzzylite"}, optional
        The written system's evaluation (default: as read).  Writing a ``.fis`` from a file that is not MATLAB's
        sets ``"matlab"`` only when asked (``--as matlab``), since it changes what the system computes.
    samples : int, optional
        The output variable's number of points (``Variable.samples``): under ``matlab`` the number of output points
        (a ``.fis`` holds only evalfis's 101), under ``fuzzylite`` the resolution, under ``interpolant`` the points
        added to the grid.  A ``.fll`` read with its resolution, written as ``.fis``, needs ``samples=101``.

    Raises
    ------
    ToolkitValueError
        Naming the file: a file that cannot be read or held in the target format, a bad option value.
    """
    from toolkit.core.atomic import Outputs
    from toolkit.fuzzy.files import load_system, save_system

    src, out = Path(input_path), Path(output_path)
    if samples is not None and (isinstance(samples, bool) or not isinstance(samples, int) or samples < 2):
        raise ToolkitValueError(f"--samples must be a whole number >= 2, got {samples!r}")
    outputs = Outputs(out.parent, [out.name], option="OUT")  # its place is checked before anything is read
    system = load_system(src)  # its errors name the file already
    try:
        if evaluation is not None and evaluation != system.evaluation:
            system = dataclasses.replace(system, evaluation=evaluation)
        if samples is not None and samples != system.output.samples:
            default = DEFAULT_POINTS.get(system.evaluation)
            # a number equal to the evaluation's default is held as None, as the readers hold it
            new = None if samples == default else samples
            system = dataclasses.replace(system, output=dataclasses.replace(system.output, samples=new))
    except ToolkitValueError as exc:
        given = " ".join(p for p in (f"--as {evaluation}" if evaluation else "",
                                     f"--samples {samples}" if samples is not None else "") if p)
        raise ToolkitValueError(f"{src}: {given}: {exc}") from None
    suffix = out.suffix.lower()
    if suffix == ".fis" and system.evaluation == "matlab" and system.output.samples not in (None, 101):
        raise ToolkitValueError(f"{out}: the output {system.output.name} of {src} has {system.output.samples} "
                                "points; a .fis holds only evalfis's 101: give --samples 101")
    try:
        with outputs as stage:
            save_system(system, stage / out.name)
            outputs.commit()
    except ToolkitValueError as exc:
        text = str(exc)
        hints = []
        if suffix == ".fis" and system.evaluation != "matlab":
            hints.append("--as matlab")
            if system.output.samples not in (None, 101):
                hints.append(f"--samples 101 (it has {system.output.samples} output points)")
        elif suffix == ".fll" and system.evaluation != "fuzzylite":
            hints.append("--as fuzzylite")
        if hints:
            text += f"; give {' '.join(hints)}"
        raise ToolkitValueError(text if text.startswith(str(out)) else f"{out} (from {src}): {text}") from None
    return system

