"""The wheel carries the paper's derivations (``derivations/``, at the top of the checkout by the project's layout) as
package data in ``toolkit/paper/derivations/``, so that ``fabc check`` and ``fabc reproduce`` work from an installed
wheel with no checkout (``toolkit.cli.check.default_derivations``).  Everything else is in pyproject.toml."""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent


class BuildWithDerivations(build_py):
    """The standard build, then ``derivations/*.py`` and ``*.md`` copied into the built package."""

    def run(self) -> None:
        super().run()
        target = Path(self.build_lib) / "toolkit" / "paper" / "derivations"
        target.mkdir(parents=True, exist_ok=True)
        for source in sorted((HERE / "derivations").glob("*")):
            if source.suffix in (".py", ".md") and source.is_file():
                self.copy_file(str(source), str(target / source.name))


setup(cmdclass={"build_py": BuildWithDerivations})
