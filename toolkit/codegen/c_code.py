"""C99 code generation, compilation and loading of the controllers' CasADi Functions.

:func:`generate_c` writes, for a set of CasADi Functions (e.g. those of :mod:`toolkit.codegen.functions`):

* ``<name>.c`` and ``<name>.h``: CasADi's ``CodeGenerator`` output (``with_header=True``; the standard CasADi
  C API per function: ``f(arg, res, iw, w, mem)``, ``f_work``, ``f_n_in``, ``f_name_in``, ...).  It uses no dynamic
  memory and includes only ``<math.h>``.  Two mechanical edits are applied: a comment block documenting every
  function's argument layout and units is prepended (generated from the Functions' input/output names and
  :data:`toolkit.codegen.functions.SIGNALS`, never retyped), and each parameter a generated function does not use
  is marked ``(void)name;`` so that the code compiles silently with ``-Wextra`` (CasADi leaves ``iw``, ``w``,
  ``mem`` unused);
* ``<name>_main.c``: an example program that reads whitespace-separated inputs from stdin (one evaluation per
  complete input vector) and prints the outputs, one line per evaluation, ``%.17g``.

:func:`build_shared` compiles ``<name>.c`` into a shared library (and :func:`build_example` the example program)
with the system C compiler, refusing any compiler output on stderr; a SHA-256 of the sources and the compiler
command stored beside the product skips rebuilding unchanged inputs.  :func:`load` wraps ``casadi.external``.
Every file is written atomically (temporary file in the same directory, then ``os.replace``).

Every compiler call has a time limit: ``$FABC_CC_TIMEOUT`` seconds (default 120, :data:`DEFAULT_CC_TIMEOUT_S`;
any number of seconds greater than 0 and at most 86400), or the ``timeout_s=`` argument of :func:`build_shared`
and :func:`build_example`.  The compiler runs in its own session (process group); on timeout that whole group
(the driver and its ``cc1``, ``as``, ``ld`` children) is stopped, SIGTERM then SIGKILL.  A compiler that times out,
is killed by a signal, exits nonzero, prints anything on stderr, writes nothing, or (for :func:`build_shared`)
writes a library the dynamic loader refuses raises one :class:`BuildError` naming what happened, the command,
the last lines of its stderr and the directory where the generated sources are kept; no partial product is left
(the compiler writes a temporary name in the product's folder, renamed only once the product is checked).
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import math
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from toolkit.codegen.functions import FUNCTION_DOCS, signal_doc
from toolkit.core.atomic import write_atomic
from toolkit.core.errors import ToolkitError, ToolkitValueError

__all__ = [
    "CC_TIMEOUT_ENV",
    "CFLAGS",
    "DEFAULT_CC_TIMEOUT_S",
    "MAX_CC_TIMEOUT_S",
    "SHARED_FLAGS",
    "BuildError",
    "CompilerNotFound",
    "CompilerNotFoundError",
    "CompilerTimeoutSettingError",
    "GeneratedC",
    "build_example",
    "build_shared",
    "compiler_timeout",
    "find_compiler",
    "generate_c",
    "load",
    "shared_library_path",
]

#: Warning and language flags of every compilation (the product must compile with none of them complaining).
CFLAGS: tuple[str, ...] = ("-std=c99", "-Wall", "-Wextra", "-pedantic", "-O2")
#: Extra flags for the shared library.
SHARED_FLAGS: tuple[str, ...] = ("-fPIC", "-shared")
#: Single-precision code must not promote a float to double anywhere (a warning fails the build).
SINGLE_FLAGS: tuple[str, ...] = ("-Wdouble-promotion",)
#: Libraries linked (the generated code needs only libm).
LIBS: tuple[str, ...] = ("-lm",)

#: The environment variable holding the time limit of one compiler call, in seconds.
CC_TIMEOUT_ENV = "FABC_CC_TIMEOUT"
#: The time limit of one compiler call when ``$FABC_CC_TIMEOUT`` is unset or empty [s].
DEFAULT_CC_TIMEOUT_S = 120.0
#: The largest time limit accepted (one day) [s]; the limit must also be greater than 0.
MAX_CC_TIMEOUT_S = 86400.0
#: After a timeout: how long the compiler's process group gets between SIGTERM and SIGKILL [s].
_KILL_GRACE_S = 2.0
#: Lines of compiler stderr quoted in a :class:`BuildError` message.
_STDERR_TAIL_LINES = 20

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class CompilerNotFoundError(ToolkitError, RuntimeError):
    """No C compiler: ``$CC`` names a program that does not exist, or neither ``cc`` nor ``gcc`` is on ``PATH``."""


#: The name the build API documents; an alias of :class:`CompilerNotFoundError`.
CompilerNotFound = CompilerNotFoundError


class BuildError(ToolkitError, RuntimeError):
    """A build failed: the compiler timed out, was killed by a signal, exited nonzero or printed anything (a warning
    counts as a failure), or its product is unusable (empty, or a library that does not load); also a bad
    ``$FABC_CC_TIMEOUT``.

    ``stderr`` holds the compiler's whole stderr, ``command`` the command run (``None`` if none), ``returncode`` its
    exit status (negative: killed by that signal; ``None``: not run or timed out) and ``timed_out`` whether the
    time limit stopped it.
    """

    def __init__(self, message: str, stderr: str = "", *, command: Sequence[str] | None = None,
                 returncode: int | None = None, timed_out: bool = False) -> None:
        super().__init__(message)
        self.stderr = stderr
        self.command = None if command is None else list(command)
        self.returncode = returncode
        self.timed_out = timed_out


class CompilerTimeoutSettingError(BuildError):
    """``$FABC_CC_TIMEOUT`` is not a number of seconds greater than 0 and at most 86400 (a configuration error,
    not a compiler failure: callers that fall back on :class:`BuildError` may want to report this one instead)."""


@dataclass(frozen=True)
class GeneratedC:
    """Paths of the files written by :func:`generate_c`."""

    source: Path
    header: Path
    main: Path

    @property
    def paths(self) -> tuple[Path, Path, Path]:
        return (self.source, self.header, self.main)


# ----------------------------------------------------------------------------------------------------------
# Atomic file output


def _write_atomic(path: Path, data: bytes, mode: int = 0o644) -> None:
    """:func:`toolkit.core.atomic.write_atomic`, leaving files with identical content untouched (their mtime too)."""
    write_atomic(path, data, keep_unchanged=True, mode=mode)


# ----------------------------------------------------------------------------------------------------------
# Source generation


def _comment(lines: Sequence[str]) -> str:
    body = "\n".join((" * " + ln.replace("*/", "* /")).rstrip() for ln in lines)
    return f"/*\n{body}\n */\n"


def _shape(sp: ca.Sparsity) -> str:
    return f"{sp.size1()}x{sp.size2()}" + ("" if sp.is_dense() else f" ({sp.nnz()} nonzeros)")


def _signal_rows(f: ca.Function) -> list[tuple[str, str, str, str, str]]:
    rows = []
    for kind, n, name_of, sparsity_of in (
        ("arg", f.n_in(), f.name_in, f.sparsity_in),
        ("res", f.n_out(), f.name_out, f.sparsity_out),
    ):
        for i in range(n):
            doc = signal_doc(name_of(i))
            unit, text = doc if doc is not None else ("unit not documented", "")
            rows.append((f"{kind}[{i}]", name_of(i), _shape(sparsity_of(i)), f"[{unit}]", text))
    return rows


def _layout_block(functions: Sequence[ca.Function], name: str, precision: str = "double") -> str:
    """The comment block documenting each function's argument layout, generated from the Functions' names."""
    lines = [
        f"{name}: generated by toolkit.codegen from the symbolic core (toolkit.symbolic); do not edit.",
        "",
        "C99, no dynamic memory, depends only on libm.  Units: L = the scenario's length unit (m or mm), rad, s.",
        "Calling convention (CasADi), for each function F below:",
        "  int F(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);",
        "  arg[i] points to the nonzeros of input i (column-major; NULL means all zeros), res[j] to output j",
        "  (NULL: not wanted); iw and w are work arrays of F_SZ_IW and F_SZ_W elements; mem = F_checkout().",
        "  Returns 0 on success.  " + ("casadi_real is double unless defined otherwise before inclusion." if
                                       precision == "double" else "Single precision: casadi_real is float, float "
                                       "literals and float libm functions (sinf ...)."),
    ]
    for f in functions:
        lines.append("")
        doc = f"{f.name()}: {FUNCTION_DOCS.get(f.name(), '(no description)')}"
        lines += textwrap.wrap(doc, 112, subsequent_indent="    ")
        rows = _signal_rows(f)
        widths = [max(len(r[k]) for r in rows) for k in range(4)]
        for row in rows:
            head = "  " + "  ".join(cell.ljust(w) for cell, w in zip(row[:4], widths, strict=True))
            lines += textwrap.wrap(f"{head}  {row[4]}", 112, subsequent_indent=" " * (len(head) + 2)) or [head]
        lines.append(
            f"  work: {f.name()}_SZ_ARG={f.sz_arg()} {f.name()}_SZ_RES={f.sz_res()} "
            f"{f.name()}_SZ_IW={f.sz_iw()} {f.name()}_SZ_W={f.sz_w()}"
        )
    return _comment(lines)


_DEFINITION = re.compile(r"^[ \t]*(?:[A-Za-z_]\w*[ \t\*]+)+[A-Za-z_]\w*\(([^()]*)\)[ \t]*\{", re.MULTILINE)


def _mark_unused_parameters(source: str) -> str:
    """Insert ``(void)p;`` at the start of every function definition whose parameter ``p`` is unused.

    Function definitions are recognised as ``type name(params) {`` at the start of a line, their bodies by brace
    matching (generated code has no braces in strings or comments).
    """
    out: list[str] = []
    pos = 0
    for m in _DEFINITION.finditer(source):
        start = m.end()  # just after "{"
        depth, i = 1, start
        while depth and i < len(source):
            ch = source[i]
            depth += (ch == "{") - (ch == "}")
            i += 1
        if depth:
            raise ToolkitValueError("the generated C ends inside a function body: it is incomplete")
        body = source[start : i - 1]
        unused = []
        for param in m.group(1).split(","):
            idents = re.findall(r"[A-Za-z_]\w*", param)
            if not idents or idents == ["void"]:
                continue
            p = idents[-1]
            if not re.search(rf"\b{re.escape(p)}\b", body):
                unused.append(p)
        if unused:
            out.append(source[pos:start])
            out.append(" " + " ".join(f"(void){p};" for p in unused))
            pos = start
    out.append(source[pos:])
    return "".join(out)


#: CasADi's C99 helpers ``casadi_fmin``/``casadi_fmax``/``casadi_fabs``/``casadi_sq`` are exported functions (so
#: a shared library cannot inline them: they could be interposed) and the first two call libm's ``fmin``/``fmax``,
#: which the compiler does not inline either (their NaN rule is not the ``minsd`` instruction's); a FABC step
#: makes 264 such calls, most of its time.  The helpers are made ``static`` and min/max are written inline with
#: libm's meaning: the non-NaN operand if exactly one is NaN, else the smaller (larger) one (for ``fmin(+0, -0)``
#: C leaves the choice open, and so does this).  Written as a test of ``y`` for NaN, then ``x < y ? x : y``: GCC
#: compiles that to a branch that is never taken on numbers and one ``minsd``, where ``(x < y || y != y) ? x : y``
#: (the same function) branched on ``x < y`` itself (FABC's Monte-Carlo about 20 % slower).
_INLINE_HELPERS = {
    "return fmin(x, y);": "return y != y ? x : (x < y ? x : y);  /* fmin(x, y), inline */",
    "return fmax(x, y);": "return y != y ? x : (x > y ? x : y);  /* fmax(x, y), inline */",
}
_STATIC_HELPERS = ("fmin", "fmax", "fabs", "sq")


def _inline_min_max(source: str) -> str:
    """``source`` with min/max written inline (:data:`_INLINE_HELPERS`) and the called helpers of
    :data:`_STATIC_HELPERS` made ``static``."""
    for old, new in _INLINE_HELPERS.items():
        if source.count(old) > 1:  # pragma: no cover - CasADi writes each helper once
            raise ToolkitValueError(f"the generated C has {old!r} more than once")
        source = source.replace(old, new)
    for helper in _STATIC_HELPERS:
        definition = f"\ncasadi_real casadi_{helper}("
        # only a helper that is called: an unused static function is a warning (-Wunused-function)
        if source.count(definition) == 1 and source.count(f"casadi_{helper}(") > 1:
            source = source.replace(definition, f"\nstatic casadi_real casadi_{helper}(")
    return source


_NULL_TESTED_READ = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_NULL_TESTED_WRITE = re.compile(r"if \(res\[(\d+)\]!=0\) (res\[\1\]\[\d+\]=)")


def trusted_pointers(source: str, function: str) -> str:
    """``source`` with the exported CasADi function ``function`` made ``static`` and the null tests of its element
    reads and writes dropped, for a caller in the same file that never passes a null input or output (the rollout
    loops of :func:`toolkit.codegen.closed_loop.rollout_driver_source`).

    CasADi's C reads every input element as ``arg[i]? arg[i][j] : 0`` and writes ``if (res[i]!=0) res[i][j]=``.
    Those branches keep GCC from pairing ``sin`` and ``cos`` of one angle into one ``sincos`` call (a BC step made
    14 trig calls instead of 8) and, exported, the step is called through the PLT.  Only the body of the one
    function that ``function`` calls is changed, and only if it calls no other generated function (whose arguments
    CasADi may leave null); C that does not have CasADi's shape is returned unchanged, which is still correct.
    """
    wrapper = re.search(r"\nCASADI_SYMBOL_EXPORT int " + re.escape(function)
                        + r"\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, casadi_real\* w, "
                        r"int mem\)\{\n  return (casadi_f\d+)\(arg, res, iw, w, mem\);\n\}\n", source)
    if wrapper is None:
        return source
    head = re.search(r"\nstatic int " + wrapper.group(1) + r"\(const casadi_real\*\* arg, casadi_real\*\* res, "
                     r"casadi_int\* iw, casadi_real\* w, int mem\) \{", source)
    if head is None:
        return source
    end = source.find("\n}\n", head.end())
    if end < 0 or re.search(r"casadi_f\d+\(", source[head.end():end]):
        return source
    body = source[head.end():end]
    body = _NULL_TESTED_WRITE.sub(r"\2", _NULL_TESTED_READ.sub(r"arg[\1][\2]", body))
    source = source[:head.end()] + body + source[end:]
    return source.replace(wrapper.group(0), wrapper.group(0).replace("\nCASADI_SYMBOL_EXPORT int ", "\nstatic int ", 1))


#: The precisions :func:`generate_c` writes.
PRECISIONS = ("double", "single")
#: libm functions whose ``float`` form (``sinf``...) the single-precision code calls.
_LIBM = ("sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh",
         "exp", "log", "log10", "sqrt", "floor", "ceil", "fabs", "fmin", "fmax", "fmod", "pow", "erf", "copysign",
         "round", "trunc", "hypot", "cbrt", "expm1", "log1p")
_CODE_PARTS = re.compile(r'(/\*.*?\*/|//[^\n]*|"(?:\\.|[^"\\])*"|\'(?:\\.|[^\'\\])*\')', re.DOTALL)
_FLOAT_LITERAL = re.compile(r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![\w.])")
_LIBM_CALL = re.compile(r"(?<![\w.])(" + "|".join(_LIBM) + r")(?=\s*\()")


def single_precision(source: str) -> str:
    """``source`` (generated with ``casadi_real`` = ``float``) with ``f`` on every floating literal and the float
    form of every libm call, outside comments and strings: no operation is promoted to double."""
    pieces = _CODE_PARTS.split(source)
    for i in range(0, len(pieces), 2):  # even pieces are code, odd ones comments and strings
        code = _FLOAT_LITERAL.sub(lambda m: m.group(1) + "f", pieces[i])
        pieces[i] = _LIBM_CALL.sub(lambda m: m.group(1) + "f", code)
    return "".join(pieces)


def _c_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _main_source(functions: Sequence[ca.Function], name: str) -> str:
    """The example program: ``<name>_main [function]`` reads inputs from stdin and prints outputs."""
    parts = [
        "#include <stdio.h>",
        "#include <string.h>",
        f'#include "{name}.h"',
        "",
        "/* Read n numbers; 1: all read, 0: clean end of input, -1: malformed or truncated input. */",
        "static int read_values(casadi_real* x, int n) {",
        "  int i;",
        "  for (i = 0; i < n; ++i) {",
        "    double v;",
        '    int r = scanf("%lf", &v);',
        "    if (r != 1) return (i == 0 && r == EOF) ? 0 : -1;",
        "    x[i] = (casadi_real) v;",
        "  }",
        "  return 1;",
        "}",
        "",
        "static void print_values(const casadi_real* y, int n, int last) {",
        "  int i;",
        '  for (i = 0; i < n; ++i) printf(i == 0 ? "%.17g" : " %.17g", (double) y[i]);',
        '  if (last) printf("\\n"); else printf(" ");',
        "}",
    ]
    for f in functions:
        fn = f.name()
        nnz_in = [f.nnz_in(i) for i in range(f.n_in())]
        nnz_out = [f.nnz_out(i) for i in range(f.n_out())]
        offs_in = [sum(nnz_in[:i]) for i in range(len(nnz_in))]
        offs_out = [sum(nnz_out[:i]) for i in range(len(nnz_out))]
        body = [
            "",
            f"/* {fn}: reads {sum(nnz_in)} numbers per evaluation, prints {sum(nnz_out)}. */",
            f"static int run_{fn}(void) {{",
            f"  static casadi_real x[{max(1, sum(nnz_in))}], y[{max(1, sum(nnz_out))}];",
            f"  static const casadi_real* arg[{max(1, f.sz_arg())}];",
            f"  static casadi_real* res[{max(1, f.sz_res())}];",
            f"  static casadi_int iw[{max(1, f.sz_iw())}];",
            f"  static casadi_real w[{max(1, f.sz_w())}];",
            "  int status, mem;",
            f"  {fn}_incref();",
            f"  mem = {fn}_checkout();",
            "  for (;;) {",
            f"    status = read_values(x, {sum(nnz_in)});",
            "    if (status <= 0) break;",
        ]
        body += [f"    arg[{i}] = x + {o};" for i, o in enumerate(offs_in)]
        body += [f"    res[{i}] = y + {o};" for i, o in enumerate(offs_out)]
        body += [
            f"    if ({fn}(arg, res, iw, w, mem)) {{ status = -2; break; }}",
        ]
        body += [
            f"    print_values(y + {o}, {n}, {int(i == len(nnz_out) - 1)});"
            for i, (o, n) in enumerate(zip(offs_out, nnz_out, strict=True))
        ]
        body += [
            "  }",
            f"  {fn}_release(mem);",
            f"  {fn}_decref();",
            f'  if (status == -1) fprintf(stderr, "{fn}: malformed input (need {sum(nnz_in)} numbers per line)\\n");',
            f'  if (status == -2) fprintf(stderr, "{fn}: evaluation failed\\n");',
            "  return status < 0 ? 1 : 0;",
            "}",
        ]
        parts += body
    usage = [
        "",
        "static void usage(const char* prog) {",
        f'  fprintf(stderr, "usage: %s {"|".join(f.name() for f in functions)} < inputs\\n", prog);',
    ]
    for f in functions:
        ins = " ".join(f.name_in(i) for i in range(f.n_in()))
        outs = " ".join(f.name_out(i) for i in range(f.n_out()))
        usage.append(f'  fprintf(stderr, {_c_string(f"  {f.name()}: stdin: {ins} -> stdout: {outs}")} "\\n");')
    usage.append("}")
    parts += usage
    default = functions[0].name() if len(functions) == 1 else None
    parts += [
        "",
        "int main(int argc, char** argv) {",
        f"  const char* which = argc > 1 ? argv[1] : {_c_string(default) if default else '0'};",
        "  if (which == 0) { usage(argv[0]); return 2; }",
    ]
    parts += [f'  if (strcmp(which, "{f.name()}") == 0) return run_{f.name()}();' for f in functions]
    parts += ["  usage(argv[0]);", "  return 2;", "}", ""]
    return "\n".join(parts)


def generate_c(
    functions: ca.Function | Sequence[ca.Function], out_dir: str | os.PathLike[str], name: str,
    precision: str = "double",
) -> GeneratedC:
    """Generate C99 for ``functions`` into ``out_dir``: ``<name>.c``, ``<name>.h`` and ``<name>_main.c``.

    Parameters
    ----------
    functions : casadi.Function or sequence of casadi.Function
        The functions, with distinct C-identifier names (e.g. :func:`~toolkit.codegen.functions.bc_law_function`
        and :func:`~toolkit.codegen.functions.fabc_law_function`); each becomes an exported C function of that
        name.
    out_dir : path
        Output directory (created if needed).
    name : str
        Base name of the files and prefix of CasADi's internal symbols; a C identifier.
    precision : {"double", "single"}
        ``"single"``: ``casadi_real`` is ``float``, every floating literal has the ``f`` suffix and every libm call
        its ``float`` form (``sinf``...), so the code compiles with ``-Wdouble-promotion -Werror`` and runs on a
        single-precision FPU without software emulation (:func:`single_precision`).  Such code cannot be loaded
        back into CasADi (whose external functions take doubles).

    Returns
    -------
    GeneratedC
        The three paths.  Files whose content is unchanged are not rewritten.
    """
    funcs = [functions] if isinstance(functions, ca.Function) else list(functions)
    if not funcs:
        raise ToolkitValueError("generate_c: need at least one casadi.Function")
    if not _IDENT.match(name):
        raise ToolkitValueError(f"generate_c: name must be a C identifier, got {name!r}")
    names = [f.name() for f in funcs]
    for fn in names:
        if not _IDENT.match(fn):
            raise ToolkitValueError(f"generate_c: function name {fn!r} is not a C identifier")
    if len(set(names)) != len(names):
        raise ToolkitValueError(f"generate_c: duplicate function names {names}")

    if precision not in PRECISIONS:
        raise ToolkitValueError(f"generate_c: precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    options: dict[str, object] = {"with_header": True}
    if precision == "single":
        options["casadi_real"] = "float"
    cg = ca.CodeGenerator(name, options)
    for f in funcs:
        cg.add(f)
    with tempfile.TemporaryDirectory(prefix="toolkit-codegen-") as tmp:
        cg.generate(str(Path(tmp)) + os.sep)
        c_src = (Path(tmp) / f"{name}.c").read_text()
        h_src = (Path(tmp) / f"{name}.h").read_text()
    for text, what in ((c_src, f"{name}.c"), (h_src, f"{name}.h")):
        # CasADi writes through C++ streams, which fail silently: a full disk or a file-size limit shows only as a
        # file cut short, so the generated text must end as CasADi ends every file
        if not text.rstrip().endswith("#endif"):
            from toolkit.core.atomic import WriteError

            raise WriteError(None, f"cannot write {Path(out_dir) / what}: CasADi's generated C is incomplete (the "
                                   "disk is full or a file size limit was reached)")
    block = _layout_block(funcs, name, precision)
    result = GeneratedC(out / f"{name}.c", out / f"{name}.h", out / f"{name}_main.c")
    _write_atomic(result.header, (block + h_src).encode())
    body = _mark_unused_parameters(_inline_min_max(c_src))
    if precision == "single":
        body = single_precision(body)
    _write_atomic(result.source, (block + body).encode())
    _write_atomic(result.main, (block + _main_source(funcs, name)).encode())
    return result


# ----------------------------------------------------------------------------------------------------------
# Compilation


def find_compiler() -> list[str]:
    """The C compiler command: ``$CC`` if set (split like a shell word list), else ``cc`` or ``gcc`` on ``PATH``.

    Raises
    ------
    CompilerNotFound
        If ``$CC`` is set but its program does not exist, or none is found.
    """
    cc = os.environ.get("CC")
    if cc:
        try:
            argv = shlex.split(cc)
        except ValueError as exc:
            raise CompilerNotFound(f"C compiler $CC={cc!r} cannot be parsed as a command ({exc})") from None
        exe = shutil.which(argv[0]) if argv else None
        if exe is None:
            raise CompilerNotFound(f"C compiler $CC={cc!r} not found")
        return [exe, *argv[1:]]
    for candidate in ("cc", "gcc"):
        exe = shutil.which(candidate)
        if exe is not None:
            return [exe]
    raise CompilerNotFound("no C compiler found: $CC is not set and neither 'cc' nor 'gcc' is on PATH")


def shared_library_path(out_dir: str | os.PathLike[str], name: str) -> Path:
    """Where :func:`build_shared` puts the library of ``name``: ``lib<name>.so`` (``.dylib``/``.dll`` elsewhere)."""
    suffix = {"darwin": ".dylib", "win32": ".dll"}.get(sys.platform, ".so")
    return Path(out_dir) / f"lib{name}{suffix}"


def compiler_timeout(timeout_s: float | None = None) -> float:
    """The time limit of one compiler call, in seconds.

    ``timeout_s`` if given, else ``$FABC_CC_TIMEOUT`` (unset or empty: :data:`DEFAULT_CC_TIMEOUT_S`, 120 s).  The
    limit must be a finite number of seconds greater than 0 and at most :data:`MAX_CC_TIMEOUT_S` (86400).

    Raises
    ------
    ValueError
        ``timeout_s`` is out of that range.
    CompilerTimeoutSettingError
        ``$FABC_CC_TIMEOUT`` is not such a number (the message names the variable and the range); a
        :class:`BuildError`.
    """
    allowed = f"a number of seconds greater than 0 and at most {MAX_CC_TIMEOUT_S:g}"
    if timeout_s is not None:
        if isinstance(timeout_s, bool) or not isinstance(timeout_s, (int, float)):
            raise ToolkitValueError(f"timeout_s={timeout_s!r}: the compiler time limit must be {allowed}")
        value = float(timeout_s)
        if not (math.isfinite(value) and 0 < value <= MAX_CC_TIMEOUT_S):
            raise ToolkitValueError(f"timeout_s={timeout_s!r}: the compiler time limit must be {allowed}")
        return value
    raw = os.environ.get(CC_TIMEOUT_ENV, "").strip()
    if not raw:
        return DEFAULT_CC_TIMEOUT_S
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0 < value <= MAX_CC_TIMEOUT_S):
        raise CompilerTimeoutSettingError(f"{CC_TIMEOUT_ENV}={raw!r} is not a valid compiler time limit: it must be "
                                          f"{allowed} (unset: {DEFAULT_CC_TIMEOUT_S:g})")
    return value


def _timeout_origin(timeout_s: float | None) -> str:
    if timeout_s is not None:
        return "timeout_s"
    return f"{CC_TIMEOUT_ENV}" if os.environ.get(CC_TIMEOUT_ENV, "").strip() else f"default of {CC_TIMEOUT_ENV}"


def _signal_group(pgid: int, sig: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):  # the group is gone already
        os.killpg(pgid, sig)


def _stop_group(proc: subprocess.Popen[str]) -> None:
    """Stop ``proc``'s process group (it leads its own session): SIGTERM, a grace period, then SIGKILL."""
    _signal_group(proc.pid, signal.SIGTERM)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(_KILL_GRACE_S)
    _signal_group(proc.pid, signal.SIGKILL)  # children that ignored SIGTERM or outlived the driver


def _run_compiler(cmd: Sequence[str], timeout: float) -> tuple[int | None, str, str]:
    """Run ``cmd`` in a new session with a time limit: ``(returncode, stdout, stderr)``, ``returncode`` ``None`` on
    timeout (the whole process group is then stopped)."""
    from toolkit.core.workers import spawn, stop

    # its own session, so a timeout stops the whole group and a Ctrl-C is ours to act on; and it dies with us if we
    # are killed (SIGKILL, SIGHUP); forked with the stop signals blocked (toolkit.core.workers)
    proc = spawn(cmd, new_session=True, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                 text=True, errors="replace")
    try:
        out, err = proc.communicate(timeout=timeout)
        return proc.returncode, out, err
    except subprocess.TimeoutExpired:
        try:
            _stop_group(proc)
        except BaseException:  # interrupted during the grace period
            stop(proc)
            raise
    except BaseException:  # e.g. KeyboardInterrupt: the compiler and all it started go at once, not after a grace
        stop(proc)
        raise
    try:
        out, err = proc.communicate(timeout=_KILL_GRACE_S)
    except subprocess.TimeoutExpired:  # a process outside the group holds the pipes: give up on its output
        for pipe in (proc.stdout, proc.stderr):
            if pipe is not None:
                pipe.close()
        proc.kill()
        proc.wait()
        out, err = "", ""
    return None, out or "", err or ""


def _signal_name(returncode: int) -> str:
    try:
        return signal.Signals(-returncode).name
    except ValueError:
        return f"signal {-returncode}"


def _tail(text: str) -> str:
    lines = text.rstrip().splitlines()
    if not lines:
        return ""
    shown = lines[-_STDERR_TAIL_LINES:]
    head = "compiler stderr" + (f" (last {len(shown)} of {len(lines)} lines)" if len(shown) < len(lines) else "")
    return "\n" + head + ":\n" + "\n".join("  " + ln for ln in shown)


def _recorded(stamp: Path) -> str | None:
    """The key recorded in the build stamp ``stamp``, or ``None`` if it is absent or is no small regular file (read
    without blocking: a FIFO in its place is a stale stamp, never a hang)."""
    from toolkit.core.inputfile import InputFileError, read_regular_file

    try:
        return read_regular_file(stamp, 4096, follow_symlinks=False).decode("ascii", "replace").strip()
    except InputFileError:
        return None


def _check_nonempty(path: Path) -> str | None:
    return None if path.stat().st_size > 0 else "reported success but wrote an empty file"


#: Loads a library with every symbol resolved (run in a child process: a corrupt ELF can crash the loader).
_LOAD_PROBE = "import ctypes, os, sys; ctypes.CDLL(sys.argv[1], mode=os.RTLD_NOW | os.RTLD_LOCAL)"
#: Time limit of that child process [s].
_LOAD_PROBE_TIMEOUT_S = 60.0


def _check_loadable(path: Path) -> str | None:
    """``None`` if the dynamic loader accepts ``path``, else what went wrong.

    The library is loaded by a child Python process (``sys.executable -I -S``), so that a file that crashes the
    loader (a truncated ELF raises SIGBUS) costs the child, not this process; without ``sys.executable`` it is
    loaded here with ``ctypes`` and unloaded again.
    """
    problem = _check_nonempty(path)
    if problem:
        return problem
    target = str(path.resolve())
    if not sys.executable or not hasattr(os, "RTLD_NOW"):
        try:
            handle = ctypes.CDLL(target, mode=getattr(os, "RTLD_NOW", 0) | getattr(os, "RTLD_LOCAL", 0))
        except OSError as exc:
            return f"reported success but its output does not load as a shared library ({exc})"
        import _ctypes

        close = getattr(_ctypes, "dlclose", None) or getattr(_ctypes, "FreeLibrary", None)
        if close is not None:
            with contextlib.suppress(OSError):
                close(handle._handle)
        return None
    try:
        probe = subprocess.run([sys.executable, "-I", "-S", "-c", _LOAD_PROBE, target], capture_output=True,
                               text=True, errors="replace", timeout=_LOAD_PROBE_TIMEOUT_S, check=False)
    except subprocess.TimeoutExpired:
        return f"reported success but loading its output did not finish within {_LOAD_PROBE_TIMEOUT_S:g} s"
    except OSError as exc:
        return f"reported success but its output could not be checked ({exc})"
    if probe.returncode == 0:
        return None
    if probe.returncode < 0:
        return (f"reported success but its output does not load as a shared library (loading it was killed by "
                f"{_signal_name(probe.returncode)})")
    lines = probe.stderr.strip().splitlines()
    why = lines[-1].removeprefix("OSError: ") if lines else f"exit status {probe.returncode}"
    return f"reported success but its output does not load as a shared library ({why})"


def _build(sources: Sequence[Path], headers: Sequence[Path], product: Path, flags: Sequence[str], what: str,
           timeout_s: float | None = None, check: Callable[[Path], str | None] = _check_nonempty) -> Path:
    """Compile ``sources`` into ``product`` unless the stored hash of (compiler, flags, sources, headers) matches.

    The compiler writes a temporary file in ``product``'s folder, which replaces ``product`` only once the
    compiler succeeded silently within the time limit (:func:`compiler_timeout` of ``timeout_s``, in seconds) and
    ``check(tmp)`` found nothing wrong (it returns a problem description or ``None``).
    """
    timeout = compiler_timeout(timeout_s)
    missing = [str(p) for p in (*sources, *headers) if not p.is_file()]
    if missing:
        raise FileNotFoundError(f"{what}: missing sources {missing}; run generate_c first")
    try:
        compiler = find_compiler()
    except CompilerNotFound as exc:
        kept = ", ".join(str(p) for p in sources)
        raise CompilerNotFound(f"{exc}; cannot build {what}. The generated sources are left in place: {kept}") from None
    digest = hashlib.sha256()
    for part in (*compiler, *flags, *LIBS):
        digest.update(part.encode() + b"\0")
    for p in (*sources, *headers):
        digest.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    key = digest.hexdigest()
    stamp = product.with_name(product.name + ".sha256")
    if product.is_file() and _recorded(stamp) == key:
        return product

    kept_in = sorted({str(p.parent) for p in sources})
    kept = f"the generated sources are kept in {', '.join(kept_in)}"
    fd, tmp = tempfile.mkstemp(dir=product.parent, prefix=f".{product.name}.", suffix=".tmp")
    os.close(fd)
    cmd = [*compiler, *flags, *(str(p) for p in sources), "-o", tmp, *LIBS]
    try:
        try:
            returncode, out, err = _run_compiler(cmd, timeout)
        except OSError as exc:
            raise BuildError(f"{what}: the C compiler could not be started ({exc}); command: {shlex.join(cmd)}; "
                             f"{kept}", command=cmd) from None
        diagnostics = err if err.strip() else out
        if returncode is None:
            happened = (f"did not finish within {timeout:g} s ({_timeout_origin(timeout_s)}) and was stopped "
                        "together with its child processes")
        elif returncode < 0:
            happened = f"was killed by {_signal_name(returncode)}"
        elif returncode != 0:
            happened = f"failed with exit status {returncode}"
        elif err.strip():
            happened = "emitted warnings"
        else:
            happened = check(Path(tmp))
        if happened is not None:
            raise BuildError(f"{what}: the C compiler {happened}; command: {shlex.join(cmd)}; {kept}"
                             f"{_tail(diagnostics)}", err, command=cmd, returncode=returncode,
                             timed_out=returncode is None)
        os.chmod(tmp, 0o755)
        stamp.unlink(missing_ok=True)  # never a stamp of other sources beside the new product
        os.replace(tmp, product)
    finally:
        Path(tmp).unlink(missing_ok=True)
    _write_atomic(stamp, (key + "\n").encode())
    return product


def build_shared(out_dir: str | os.PathLike[str], name: str, *, timeout_s: float | None = None,
                 extra_flags: Sequence[str] = ()) -> Path:
    """Compile ``<name>.c`` of ``out_dir`` into the shared library :func:`shared_library_path`.

    Uses ``$CC`` or ``cc``/``gcc`` with ``-std=c99 -Wall -Wextra -pedantic -O2 -fPIC -shared ... -lm`` (and
    ``extra_flags``, e.g. :data:`SINGLE_FLAGS`; any warning fails the build).  If the
    SHA-256 of the sources and the compiler command equals the one stored beside the library
    (``lib<name>.so.sha256``), the existing library is returned without compiling.

    The compiler call may take at most ``timeout_s`` seconds (default: ``$FABC_CC_TIMEOUT``, else 120 s; see
    :func:`compiler_timeout`); on timeout it is stopped with all its child processes.  The library is written under
    a temporary name in ``out_dir`` and renamed only after the dynamic loader accepted it.

    Raises
    ------
    CompilerNotFound
        No compiler (the sources stay in place).
    BuildError
        The compiler timed out, was killed by a signal, failed, printed a warning, or wrote a library that does
        not load; or ``$FABC_CC_TIMEOUT`` is invalid.  The sources and the previous library, if any, are kept; no
        partial library is left.
    ValueError
        ``timeout_s`` is not a number of seconds in (0, 86400].
    """
    out = Path(out_dir)
    return _build(
        [out / f"{name}.c"],
        [out / f"{name}.h"],
        shared_library_path(out, name),
        (*CFLAGS, *extra_flags, *SHARED_FLAGS),
        f"library {name}",
        timeout_s,
        _check_loadable,
    )


def build_generated_library(source: str | os.PathLike[str], *, flags: Sequence[str] = ("-O2",),
                            timeout_s: float | None = None) -> Path:
    """Compile a C file CasADi generated (no header, not written to this module's warning policy: ``flags`` only,
    default ``-O2`` as CasADi's own just-in-time compiler) into the shared library ``lib<stem>.so`` beside it.

    The compiler runs as every compiler call here does (:func:`_run_compiler`: a session of its own, a time limit,
    stopped with all it started when the caller is interrupted), never through a shell's ``system()``, which
    ignores SIGINT in the caller while it waits (a Ctrl-C then reached only the compiler).  Errors as
    :func:`build_shared`.
    """
    src = Path(source)
    return _build([src], [], shared_library_path(src.parent, src.stem), (*flags, *SHARED_FLAGS),
                  f"library {src.stem}", timeout_s, _check_loadable)


def build_example(out_dir: str | os.PathLike[str], name: str, *, timeout_s: float | None = None) -> Path:
    """Compile the example program ``<name>_main.c`` with ``<name>.c`` into the executable ``<name>_main``.

    Same compiler, flags (without ``-fPIC -shared``), time limit (``timeout_s`` seconds, default
    ``$FABC_CC_TIMEOUT`` else 120 s), warning policy, errors and hash-based caching as :func:`build_shared`; the
    executable is only checked to be nonempty.
    """
    out = Path(out_dir)
    exe = out / (f"{name}_main.exe" if sys.platform == "win32" else f"{name}_main")
    return _build(
        [out / f"{name}_main.c", out / f"{name}.c"], [out / f"{name}.h"], exe, CFLAGS, f"example program {name}_main",
        timeout_s,
    )


def load(lib_path: str | os.PathLike[str], function_name: str) -> ca.Function:
    """Load ``function_name`` from the compiled library ``lib_path`` as a CasADi Function (``casadi.external``).

    The loaded Function has the generated function's input/output names and sparsities.  (A library rebuilt in
    place is not reloaded by a process that already opened it: the dynamic loader caches it by path.)

    Raises
    ------
    FileNotFoundError
        No file at ``lib_path``.
    BuildError
        The library does not load or lacks ``function_name`` (CasADi's loader error, shortened).
    MemoryError
        CasADi ran out of memory loading it (``std::bad_alloc``).
    """
    path = Path(lib_path)
    if not path.is_file():
        raise FileNotFoundError(f"no compiled library at {path}; run build_shared first")
    try:
        return ca.external(function_name, str(path.resolve()))
    except RuntimeError as exc:
        detail = " ".join(str(exc).split())
        if "std::bad_alloc" in detail:  # out of memory (a ulimit -v): not a broken library, never rebuilt for it
            raise MemoryError(f"loading {function_name!r} from {path}: {detail[-200:]}") from None
        if len(detail) > 400:
            detail = detail[:200] + " ... " + detail[-200:]
        raise BuildError(f"cannot load {function_name!r} from the compiled library {path}: {detail}") from None
