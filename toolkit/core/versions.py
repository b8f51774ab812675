"""Start-up check that the installed dependencies meet the versions this distribution declares.

pyproject.toml states a floor for every dependency (``numpy>=2.0``: the toolkit calls ``np.trapezoid``).  pip keeps
those floors when it installs the toolkit, but an environment can drift afterwards (``pip install numpy==1.26``,
a system package, a conda environment), and then a command dies far from the cause, with an ``AttributeError`` in
the middle of a sweep.  :func:`check_versions` reads the requirements from the installed distribution's own
metadata (``importlib.metadata.requires``), so the floors are written once, in pyproject.toml, and compares each
with the installed version, listing every violated requirement in one :class:`DependencyVersionError`.

It is cheap: it reads metadata files only and imports none of the packages it checks.  When the distribution is
not installed (a source tree on ``sys.path`` without metadata) there is nothing to compare with, and it does
nothing.
"""

from __future__ import annotations

from collections.abc import Iterable
from importlib import metadata

from packaging.requirements import InvalidRequirement, Requirement
from packaging.version import InvalidVersion

from toolkit.core.errors import ToolkitError

#: The distribution name, ``[project] name`` in pyproject.toml (tests/test_versions.py checks that they agree).
DIST_NAME = "fabc-toolkit"


class DependencyVersionError(ToolkitError, RuntimeError):
    """Installed dependencies do not meet the declared requirements; ``problems`` has one line for each."""

    def __init__(self, problems: Iterable[str], requirements: Iterable[str]) -> None:
        self.problems = tuple(problems)
        self.requirements = tuple(requirements)
        command = "pip install " + " ".join(f"'{r}'" for r in self.requirements)
        if len(self.problems) == 1:
            lines = [f"{self.problems[0]}; run: {command}"]
        else:
            lines = [f"{len(self.problems)} dependencies do not meet their requirements:",
                     *(f"  {p}" for p in self.problems), f"run: {command}"]
            self.lines = tuple(lines)
        super().__init__("\n".join(lines))


def _applies(req: Requirement, extras: tuple[str, ...]) -> bool:
    """Whether ``req`` is needed here: no marker, or a marker true in this environment for no extra or ``extras``."""
    if req.marker is None:
        return True
    return any(req.marker.evaluate({"extra": extra}) for extra in ("", *extras))


def check_versions(dist: str = DIST_NAME, extras: Iterable[str] = ()) -> None:
    """Raise :class:`DependencyVersionError` unless every requirement of ``dist`` is installed at a matching version.

    The requirements are the distribution's ``Requires-Dist`` metadata; those for an extra count only when the
    extra is named in ``extras``, and those whose environment marker is false here are skipped.  Pre-releases
    count as matching (``2.1.0rc1`` meets ``>=2.0``).  A requirement or installed version that cannot be parsed
    is not judged.  Does nothing when ``dist`` itself is not installed.
    """
    try:
        requires = metadata.requires(dist)
    except metadata.PackageNotFoundError:
        return
    wanted = tuple(extras)
    problems: list[str] = []
    fixes: list[str] = []
    for text in requires or ():
        try:
            req = Requirement(text)
        except InvalidRequirement:
            continue
        if not _applies(req, wanted):
            continue
        needed = f"{req.name}{req.specifier}"
        try:
            installed = metadata.version(req.name)
        except metadata.PackageNotFoundError:
            problems.append(f"{req.name} is not installed, {dist} needs {needed}")
            fixes.append(needed)
            continue
        try:
            ok = req.specifier.contains(installed, prereleases=True)
        except InvalidVersion:
            continue
        if not ok:
            problems.append(f"{req.name} {installed} is installed, {dist} needs {needed}")
            fixes.append(needed)
    if problems:
        raise DependencyVersionError(problems, fixes)
