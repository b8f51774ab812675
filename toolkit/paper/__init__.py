"""The paper's specifics in one place: its two Mamdani systems and Table 1's rules
(:mod:`~toolkit.paper.fuzzy_systems`) and the fuzzy files the package ships from them (:mod:`~toolkit.paper.files`,
``data/``).  It stands on the symbolic math and the fuzzy layer; the layers above use it, nothing below imports it.
The paper's claims are ``derivations/``; its scenarios are ``toolkit/scenarios/case_*.toml``.
"""
