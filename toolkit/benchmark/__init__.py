"""The controller benchmark: controllers x scenarios, metrics and tolerance ranks (:mod:`~toolkit.benchmark.suite`).

``from toolkit.benchmark import run_benchmark`` (the path of the module this package was) keeps working.
"""

from toolkit.benchmark.suite import *  # noqa: F403  (the face of the package: the names of suite's __all__)
from toolkit.benchmark.suite import __all__  # noqa: F401
