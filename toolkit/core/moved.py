"""The import paths of modules that moved into the layer packages (issue 33), kept for users' files and scripts.

``import toolkit.scenario`` (or ``from toolkit.design import Design``) gives the very module object now at
``toolkit.sim.scenario`` (``toolkit.control.design``): not a copy, so an attribute set through either path is seen
through both.  The old paths are deprecated in the documentation (ARCHITECTURE.md lists them) but raise no warning,
so existing design, proof and plant files run unchanged.  The new paths are strings here, not imports: this module, in
the core layer, imports nothing above it.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
from types import ModuleType

__all__ = ["MOVED", "MOVED_NAMES", "install", "moved_name"]

#: old dotted path -> new dotted path
MOVED: dict[str, str] = {
    "toolkit.errors": "toolkit.core.errors",
    "toolkit.atomic": "toolkit.core.atomic",
    "toolkit.boundary": "toolkit.core.boundary",
    "toolkit.inputfile": "toolkit.core.inputfile",
    "toolkit.labels": "toolkit.core.labels",
    "toolkit.versions": "toolkit.core.versions",
    "toolkit.workers": "toolkit.core.workers",
    "toolkit.expressions": "toolkit.core.expressions",
    "toolkit.symbolic_cache": "toolkit.symbolic.cache",
    "toolkit.codegen.sympy_to_casadi": "toolkit.symbolic.sympy_to_casadi",
    "toolkit.proof.wire": "toolkit.symbolic.wire",
    "toolkit.fuzzy.paper": "toolkit.paper.fuzzy_systems",
    "toolkit.design_model": "toolkit.control.model",
    "toolkit.designfile": "toolkit.control.designfile",
    "toolkit.design_step": "toolkit.control.step",
    "toolkit.design": "toolkit.control.design",
    "toolkit.fuzzy.c_export": "toolkit.codegen.fuzzy_c",
    "toolkit.scenario": "toolkit.sim.scenario",
    "toolkit.reference": "toolkit.sim.reference",
    "toolkit.obstacles": "toolkit.sim.obstacles",
    "toolkit.validators": "toolkit.sim.validators",
    "toolkit.simulation": "toolkit.sim.simulation",
    "toolkit.runplan": "toolkit.sim.runplan",
    "toolkit.results": "toolkit.sim.results",
    "toolkit.fastsim": "toolkit.sim.fastsim",
    "toolkit.sweep": "toolkit.sim.sweep",
    "toolkit.motor": "toolkit.sim.motor",
    "toolkit.rundir": "toolkit.runs.rundir",
    "toolkit.firing": "toolkit.runs.firing",
    "toolkit.evaluation": "toolkit.runs.evaluation",
    "toolkit.metrics": "toolkit.runs.metrics",
    "toolkit.sampled_exact": "toolkit.analysis.sampled_exact",
    "toolkit.sampled": "toolkit.analysis.sampled",
    "toolkit.roa": "toolkit.analysis.roa",
    "toolkit.tune_gradient": "toolkit.analysis.tune_gradient",
    "toolkit.tune_spec": "toolkit.analysis.tune_spec",
    "toolkit.tune": "toolkit.analysis.tune",
    "toolkit.firmware": "toolkit.embedded.firmware",
    "toolkit.codegen.design_c": "toolkit.embedded.design_c",
    "toolkit.plots": "toolkit.report.plots",
    "toolkit.pdf": "toolkit.report.pdf",
    "toolkit.bench": "toolkit.perf.bench",
    "toolkit.peers": "toolkit.perf.peers",
    "toolkit.codegen.bench": "toolkit.perf.c_laws",
}


#: package -> (the module its old names moved to, those names): attributes, not modules, so the package's
#: ``__getattr__`` asks :func:`moved_name` for them
MOVED_NAMES: dict[str, tuple[str, frozenset[str]]] = {
    # the paper's fuzzy systems left the fuzzy layer, which knows no paper
    "toolkit.fuzzy": ("toolkit.paper.fuzzy_systems",
                      frozenset({"FabcFuzzyRanges", "kappa1_system", "kappa23_system", "suggest_fuzzy_ranges"})),
}


def moved_name(package: str, name: str) -> object:
    """``package.name`` where ``name`` moved to another module (:data:`MOVED_NAMES`), looked up on first use.

    Raises
    ------
    AttributeError
        ``name`` is not one of ``package``'s old names (the message Python gives for a missing attribute).
    """
    target, names = MOVED_NAMES.get(package, ("", frozenset()))
    if name not in names:
        raise AttributeError(f"module {package!r} has no attribute {name!r}")
    return getattr(importlib.import_module(target), name)


class _AliasLoader(importlib.abc.Loader):
    def __init__(self, target: str) -> None:
        self._target = target

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        module = importlib.import_module(self._target)
        self._spec = module.__spec__
        return module

    def exec_module(self, module: ModuleType) -> None:
        # The module ran under its new name; the import system records it under the old one too. It has just set
        # module.__spec__ to the alias's spec (CPython does so unconditionally): give the module its own back, so
        # reload, pickling by reference and tools that read __spec__.name see the new path.
        module.__spec__ = self._spec


class _MovedFinder(importlib.abc.MetaPathFinder):
    """Answers only for the old paths of :data:`MOVED`; every other name is left to the standard finders."""

    def find_spec(self, fullname: str, path: object = None,
                  target: object = None) -> importlib.machinery.ModuleSpec | None:
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _AliasLoader(new))


def install() -> None:
    """Put the finder of the old paths on ``sys.meta_path`` (once per interpreter)."""
    if not any(isinstance(f, _MovedFinder) for f in sys.meta_path):
        sys.meta_path.append(_MovedFinder())
