"""The one home of every equation: kinematics, formation geometry, error dynamics, control laws, Lyapunov functions.

Everything numeric (lambdified laws, CasADi functions, C code) is generated from the expressions defined here.
"""

import importlib

__all__ = ["Convention", "ErrorDynamics", "FollowerVariables", "derive_error_dynamics", "follower_variables"]

#: Where each public name is defined. They are looked up on first use (PEP 562), so importing one module of the
#: package (``symbolic.cache``, say) does not import the others.
_WHERE = {
    "ErrorDynamics": "toolkit.symbolic.error_dynamics",
    "derive_error_dynamics": "toolkit.symbolic.error_dynamics",
    "Convention": "toolkit.symbolic.formation",
    "FollowerVariables": "toolkit.symbolic.variables",
    "follower_variables": "toolkit.symbolic.variables",
}


def __getattr__(name: str) -> object:
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_WHERE])
