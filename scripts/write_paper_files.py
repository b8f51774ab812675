"""Write the paper's fuzzy systems with case A's ranges as the files the package ships (toolkit/paper/data/).

    python scripts/write_paper_files.py

Reads the built-in scenario ``case_a`` (its ``[controller.fuzzy]`` ranges) and calls
:func:`toolkit.paper.files.write_paper_files`; unchanged files are not touched.  ``tests/test_fuzzy_fis.py`` and
``tests/test_fuzzy_fll.py`` fail when the shipped files are stale.
"""

from toolkit.paper.files import write_paper_files
from toolkit.sim.scenario import builtin_scenario, load_scenario


def main() -> None:
    ranges = load_scenario(builtin_scenario("case_a")).controller.fuzzy
    for written in write_paper_files(ranges):
        print(written)


if __name__ == "__main__":
    main()
