"""A one-off timing harness: nanoseconds per call of a generated C function, measured in a C loop.

Not part of the test suite (timings depend on the machine).  Run ``python -m toolkit.perf.c_laws [out_dir]``: it
generates the BC and FABC laws, writes a small C harness beside them, compiles it with the same compiler and flags as
:func:`~toolkit.codegen.c_code.build_example` and prints the time per call.  The harness perturbs one input by
+-1e-9 on alternate iterations and accumulates every output into a ``volatile`` sink, so the compiler can neither
hoist the call out of the loop nor drop it.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import casadi as ca

from toolkit.codegen.c_code import (
    CFLAGS,
    LIBS,
    BuildError,
    _write_atomic,
    compiler_timeout,
    find_compiler,
    generate_c,
)
from toolkit.codegen.functions import bc_law_function, fabc_law_function
from toolkit.core.errors import ToolkitValueError
from toolkit.core.workers import run as run_child
from toolkit.paper.fuzzy_systems import FabcFuzzyRanges

__all__ = ["harness_source", "measure_ns_per_call"]


def harness_source(f: ca.Function, header: str, values: Sequence[float]) -> str:
    """C source timing ``f`` (declared in ``header``) at the input vector ``values`` (all inputs scalar)."""
    fn = f.name()
    if any(f.nnz_in(i) != 1 for i in range(f.n_in())) or len(values) != f.n_in():
        raise ToolkitValueError(f"{fn}: the harness needs {f.n_in()} scalar inputs")
    n_out = sum(f.nnz_out(i) for i in range(f.n_out()))
    init = ", ".join(repr(float(v)) for v in values)
    return f"""#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "{header}"

int main(int argc, char** argv) {{
  static casadi_real x[{f.n_in()}] = {{{init}}};
  static casadi_real y[{max(1, n_out)}];
  static const casadi_real* arg[{max(1, f.sz_arg())}];
  static casadi_real* res[{max(1, f.sz_res())}];
  static casadi_int iw[{max(1, f.sz_iw())}];
  static casadi_real w[{max(1, f.sz_w())}];
  volatile double sink = 0;
  long i, n = argc > 1 ? atol(argv[1]) : 10000000L;
  int k, mem = {fn}_checkout();
  struct timespec t0, t1;
  double x0 = x[0], ns;
  for (k = 0; k < {f.n_in()}; ++k) arg[k] = x + k;
  for (k = 0; k < {f.n_out()}; ++k) res[k] = y + k;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  for (i = 0; i < n; ++i) {{
    x[0] = x0 + ((i & 1) ? 1e-9 : -1e-9);
    {fn}(arg, res, iw, w, mem);
    for (k = 0; k < {n_out}; ++k) sink += y[k];
  }}
  clock_gettime(CLOCK_MONOTONIC, &t1);
  ns = ((double) (t1.tv_sec - t0.tv_sec) * 1e9 + (double) (t1.tv_nsec - t0.tv_nsec)) / (double) n;
  {fn}_release(mem);
  printf("%.2f\\n", ns);
  return sink == 12345.6789;
}}
"""


def measure_ns_per_call(
    f: ca.Function, values: Sequence[float], out_dir: str | Path, *, iterations: int = 10_000_000
) -> float:
    """Generate ``f``, compile a harness around it (``-std=c99 ... -O2``) and return the measured ns per call."""
    out = Path(out_dir)
    src = generate_c([f], out, f"bench_{f.name()}")
    harness = out / f"bench_{f.name()}_harness.c"
    _write_atomic(harness, harness_source(f, src.header.name, values).encode())
    exe = out / f"bench_{f.name()}_harness"
    cmd = [*find_compiler(), *CFLAGS, str(harness), str(src.source), "-o", str(exe), *LIBS]
    limit = compiler_timeout()
    for what, argv in (("compiling the benchmark harness", cmd), ("running the benchmark harness",
                                                                 [str(exe), str(iterations)])):
        try:
            # forked with the stop signals blocked, and killed with all it started if we are interrupted
            proc = run_child(argv, capture_output=True, text=True, timeout=limit)
        except subprocess.TimeoutExpired:
            raise BuildError(f"{what} took longer than {limit:g} s (FABC_CC_TIMEOUT): {' '.join(argv)}") from None
        if proc.returncode != 0:
            raise BuildError(f"{what} failed with exit code {proc.returncode}: {' '.join(argv)}",
                             proc.stderr or "") from None
    return float(proc.stdout)


#: A representative operating point (metres, radians, seconds).
_POINT = {
    "e_x": 0.1, "e_y": -0.05, "e_theta": 0.02, "lambda": 0.3, "gamma": 1.2, "v_l": 0.5, "omega_l": 0.1, "l": 1.0,
    "ldot": 0.01, "alphadot": 0.05, "c": 0.1, "kappa_1": 1.0, "kappa_2": 2.0, "kappa_3": 2.0, "e_theta_dot": 0.1,
    "e_tilde_dot": 0.05,
}  # fmt: skip


def main(argv: Sequence[str] | None = None) -> None:
    args = list(sys.argv[1:] if argv is None else argv)
    ranges = FabcFuzzyRanges(1.0, 2.0, 0.5, 3.0, 0.5, 4.0, 1.0, 2.0)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args[0]) if args else Path(tmp)
        for f in (bc_law_function(), fabc_law_function(ranges)):
            values = [_POINT[f.name_in(i)] for i in range(f.n_in())]
            print(f"{f.name()}: {measure_ns_per_call(f, values, out):.1f} ns per call")


if __name__ == "__main__":
    main()
