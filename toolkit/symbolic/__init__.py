"""The one home of every equation: kinematics, formation geometry, error dynamics, control laws, Lyapunov functions.

Everything numeric (lambdified laws, CasADi functions, C code) is generated from the expressions defined here.
"""

from toolkit.symbolic.error_dynamics import ErrorDynamics, derive_error_dynamics
from toolkit.symbolic.formation import Convention
from toolkit.symbolic.variables import FollowerVariables, follower_variables

__all__ = ["Convention", "ErrorDynamics", "FollowerVariables", "derive_error_dynamics", "follower_variables"]
