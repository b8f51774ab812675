"""A package face whose public names are looked up on first use (PEP 562), so importing one module of the package
does not import the others (``toolkit.symbolic.cache`` without SymPy's derivations, ``toolkit.report.pdf`` without
Jinja2)."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping

__all__ = ["lazy_face"]


def lazy_face(package: str, where: Mapping[str, str],
              namespace: Mapping[str, object]) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The package's ``__getattr__`` and ``__dir__``: ``where`` maps each public name to the module defining it;
    ``namespace`` is the package's ``globals()``."""
    def getattr_(name: str) -> object:
        if name in where:
            return getattr(importlib.import_module(where[name]), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def dir_() -> list[str]:
        return sorted([*namespace, *where])

    return getattr_, dir_
