"""Speed figures: ``fabc bench`` (:mod:`~toolkit.perf.bench`), its peers (plain Python, python-control, scipy,
numba: :mod:`~toolkit.perf.peers`) and the paper's C laws timed (:mod:`~toolkit.perf.c_laws`).  Above the report,
below the CLI.
"""
