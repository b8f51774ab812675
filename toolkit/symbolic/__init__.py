"""The one home of every equation: kinematics, formation geometry, error dynamics, control laws, Lyapunov functions.

Everything numeric (lambdified laws, CasADi functions, C code) is generated from the expressions defined here.
"""

from toolkit.core.lazy import lazy_face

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


__getattr__, __dir__ = lazy_face(__name__, _WHERE, globals())
