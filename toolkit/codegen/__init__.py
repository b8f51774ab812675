"""Code generation: the symbolically checked laws as CasADi Functions and as C99.

* :mod:`~toolkit.symbolic.sympy_to_casadi`: :func:`to_casadi`, the mechanical SymPy -> CasADi translation;
* :mod:`~toolkit.codegen.functions`: named CasADi Functions of the BC law (Eq. 17, 22), its Lyapunov monitor
  (Eq. 19, 24, 25), the FABC fuzzy gains and law, and the wheel speeds;
* :mod:`~toolkit.codegen.c_code`: C generation (:func:`generate_c`), compilation (:func:`build_shared`,
  :func:`build_example`) and loading (:func:`load`).
"""

from toolkit.codegen.c_code import (
    BuildError,
    CompilerNotFound,
    CompilerNotFoundError,
    GeneratedC,
    build_example,
    build_shared,
    find_compiler,
    generate_c,
    load,
    shared_library_path,
)
from toolkit.codegen.functions import (
    bc_law_function,
    fabc_law_function,
    fuzzy_gain_functions,
    lyapunov_function,
    wheels_function,
)
from toolkit.symbolic.sympy_to_casadi import UnsupportedExpressionError, to_casadi

__all__ = [
    "BuildError",
    "CompilerNotFound",
    "CompilerNotFoundError",
    "GeneratedC",
    "UnsupportedExpressionError",
    "bc_law_function",
    "build_example",
    "build_shared",
    "fabc_law_function",
    "find_compiler",
    "fuzzy_gain_functions",
    "generate_c",
    "load",
    "lyapunov_function",
    "shared_library_path",
    "to_casadi",
    "wheels_function",
]
