"""Analysis of a design on a scenario: sampled-data and exact-discretisation certificates, the region of
attraction, and tuning (:mod:`~toolkit.analysis.tune`).  It stands on the engines; it knows no report.
"""
