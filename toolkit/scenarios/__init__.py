"""The scenarios shipped with the toolkit (TOML files beside this module), named without SymPy: the warm path of
``fabc simulate`` (:mod:`toolkit.sim.runplan`) resolves a name before it knows whether it needs the parser."""

from __future__ import annotations

from pathlib import Path
from typing import Final

#: The built-in scenarios: ``fabc simulate NAME`` and :func:`toolkit.sim.scenario.builtin_scenario`.
BUILTIN_SCENARIOS: Final[tuple[str, ...]] = ("case_a", "case_b", "case_a_table3_fit", "case_a_saturated",
                                              "case_b_saturated", "case_a_tuned", "case_a_bc_fabc_gains")

#: The largest scenario file read (bytes); the paper's are 3 kB.
MAX_SCENARIO_BYTES: Final = 4 * 2**20


def scenario_argument(arg: str) -> Path:
    """The file of a command line's scenario argument: a file, or (if no such file exists) the built-in scenario
    of that name; an unknown name is returned as the path it is, for the parser to refuse."""
    if arg in BUILTIN_SCENARIOS and not Path(arg).exists():
        return Path(__file__).resolve().parent / f"{arg}.toml"
    return Path(arg)
