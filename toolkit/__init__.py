"""Control-design toolkit with symbolic derivation.

The first subject is the time-varying leader-follower formation of Nourizadeh, Yousefi-Koma and Ayati
(backstepping controller BC and fuzzy adaptive FABC).  The code is in layer packages, each importing only those
below it (ARCHITECTURE.md; the contract is ``[tool.importlinter]`` in pyproject.toml)::

    core -> symbolic -> proof | fuzzy -> paper | control -> codegen -> sim -> runs
         -> analysis | embedded | benchmark -> report -> perf -> cli

Modules that moved into the layers keep their old import paths (:mod:`toolkit.core.moved`).
"""

from toolkit.core import moved as _moved

__version__ = "0.1.0"

_moved.install()
