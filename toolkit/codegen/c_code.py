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
"""

from __future__ import annotations

import hashlib
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from toolkit.codegen.functions import FUNCTION_DOCS, signal_doc

__all__ = [
    "CFLAGS",
    "SHARED_FLAGS",
    "BuildError",
    "CompilerNotFound",
    "CompilerNotFoundError",
    "GeneratedC",
    "build_example",
    "build_shared",
    "find_compiler",
    "generate_c",
    "load",
    "shared_library_path",
]

#: Warning and language flags of every compilation (the product must compile with none of them complaining).
CFLAGS: tuple[str, ...] = ("-std=c99", "-Wall", "-Wextra", "-pedantic", "-O2")
#: Extra flags for the shared library.
SHARED_FLAGS: tuple[str, ...] = ("-fPIC", "-shared")
#: Libraries linked (the generated code needs only libm).
LIBS: tuple[str, ...] = ("-lm",)

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class CompilerNotFoundError(RuntimeError):
    """No C compiler: ``$CC`` names a program that does not exist, or neither ``cc`` nor ``gcc`` is on ``PATH``."""


#: The name the build API documents; an alias of :class:`CompilerNotFoundError`.
CompilerNotFound = CompilerNotFoundError


class BuildError(RuntimeError):
    """The compiler failed or printed anything (a warning counts as a failure); ``stderr`` holds its output."""

    def __init__(self, message: str, stderr: str = "") -> None:
        super().__init__(message)
        self.stderr = stderr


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
    """Write ``data`` to ``path`` via a temporary file in the same directory and ``os.replace``.

    An existing file with identical content is left untouched (its mtime too).
    """
    if path.is_file() and path.read_bytes() == data:
        return
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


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


def _layout_block(functions: Sequence[ca.Function], name: str) -> str:
    """The comment block documenting each function's argument layout, generated from the Functions' names."""
    lines = [
        f"{name}: generated by toolkit.codegen from the symbolic core (toolkit.symbolic); do not edit.",
        "",
        "C99, no dynamic memory, depends only on libm.  Units: metres, radians, seconds.",
        "Calling convention (CasADi), for each function F below:",
        "  int F(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);",
        "  arg[i] points to the nonzeros of input i (column-major; NULL means all zeros), res[j] to output j",
        "  (NULL: not wanted); iw and w are work arrays of F_SZ_IW and F_SZ_W elements; mem = F_checkout().",
        "  Returns 0 on success.  casadi_real is double unless defined otherwise before inclusion.",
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
        while depth:
            ch = source[i]
            depth += (ch == "{") - (ch == "}")
            i += 1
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
    functions: ca.Function | Sequence[ca.Function], out_dir: str | os.PathLike[str], name: str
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

    Returns
    -------
    GeneratedC
        The three paths.  Files whose content is unchanged are not rewritten.
    """
    funcs = [functions] if isinstance(functions, ca.Function) else list(functions)
    if not funcs:
        raise ValueError("generate_c: need at least one casadi.Function")
    if not _IDENT.match(name):
        raise ValueError(f"generate_c: name must be a C identifier, got {name!r}")
    names = [f.name() for f in funcs]
    for fn in names:
        if not _IDENT.match(fn):
            raise ValueError(f"generate_c: function name {fn!r} is not a C identifier")
    if len(set(names)) != len(names):
        raise ValueError(f"generate_c: duplicate function names {names}")

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cg = ca.CodeGenerator(name, {"with_header": True})
    for f in funcs:
        cg.add(f)
    with tempfile.TemporaryDirectory(prefix="toolkit-codegen-") as tmp:
        cg.generate(str(Path(tmp)) + os.sep)
        c_src = (Path(tmp) / f"{name}.c").read_text()
        h_src = (Path(tmp) / f"{name}.h").read_text()
    block = _layout_block(funcs, name)
    result = GeneratedC(out / f"{name}.c", out / f"{name}.h", out / f"{name}_main.c")
    _write_atomic(result.header, (block + h_src).encode())
    _write_atomic(result.source, (block + _mark_unused_parameters(c_src)).encode())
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
        argv = shlex.split(cc)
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


def _build(sources: Sequence[Path], headers: Sequence[Path], product: Path, flags: Sequence[str], what: str) -> Path:
    """Compile ``sources`` into ``product`` unless the stored hash of (compiler, flags, sources, headers) matches."""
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
    if product.is_file() and stamp.is_file() and stamp.read_text().strip() == key:
        return product

    fd, tmp = tempfile.mkstemp(dir=product.parent, prefix=f".{product.name}.", suffix=".tmp")
    os.close(fd)
    cmd = [*compiler, *flags, *(str(p) for p in sources), "-o", tmp, *LIBS]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0 or proc.stderr.strip():
            kind = "failed" if proc.returncode != 0 else "emitted warnings"
            raise BuildError(f"{what}: compiler {kind}: {shlex.join(cmd)}\n{proc.stderr}", proc.stderr)
        os.chmod(tmp, 0o755)
        os.replace(tmp, product)
    finally:
        Path(tmp).unlink(missing_ok=True)
    _write_atomic(stamp, (key + "\n").encode())
    return product


def build_shared(out_dir: str | os.PathLike[str], name: str) -> Path:
    """Compile ``<name>.c`` of ``out_dir`` into the shared library :func:`shared_library_path`.

    Uses ``$CC`` or ``cc``/``gcc`` with ``-std=c99 -Wall -Wextra -pedantic -O2 -fPIC -shared ... -lm``.  If the
    SHA-256 of the sources and the compiler command equals the one stored beside the library
    (``lib<name>.so.sha256``), the existing library is returned without compiling.

    Raises
    ------
    CompilerNotFound
        No compiler (the sources stay in place).
    BuildError
        The compiler failed or printed a warning (the previous library, if any, is kept).
    """
    out = Path(out_dir)
    return _build(
        [out / f"{name}.c"],
        [out / f"{name}.h"],
        shared_library_path(out, name),
        (*CFLAGS, *SHARED_FLAGS),
        f"library {name}",
    )


def build_example(out_dir: str | os.PathLike[str], name: str) -> Path:
    """Compile the example program ``<name>_main.c`` with ``<name>.c`` into the executable ``<name>_main``.

    Same compiler, flags (without ``-fPIC -shared``), warning policy and hash-based caching as
    :func:`build_shared`.
    """
    out = Path(out_dir)
    exe = out / (f"{name}_main.exe" if sys.platform == "win32" else f"{name}_main")
    return _build(
        [out / f"{name}_main.c", out / f"{name}.c"], [out / f"{name}.h"], exe, CFLAGS, f"example program {name}_main"
    )


def load(lib_path: str | os.PathLike[str], function_name: str) -> ca.Function:
    """Load ``function_name`` from the compiled library ``lib_path`` as a CasADi Function (``casadi.external``).

    The loaded Function has the generated function's input/output names and sparsities.  (A library rebuilt in
    place is not reloaded by a process that already opened it: the dynamic loader caches it by path.)
    """
    path = Path(lib_path)
    if not path.is_file():
        raise FileNotFoundError(f"no compiled library at {path}; run build_shared first")
    return ca.external(function_name, str(path.resolve()))
