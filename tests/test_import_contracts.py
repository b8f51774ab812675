"""The import graph keeps what the layering promises (pyproject.toml's ``[tool.importlinter]`` contracts), and no
import circle (issue 33)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]

#: The modules on import circles (imports for annotations only, under ``TYPE_CHECKING``, are not dependencies: they
#: never run). Empty since the scenario's obstacle shaping and the simulation share toolkit.sim.reference from below; a
#: module that joins a circle fails the test.
KNOT: frozenset[str] = frozenset()


def _lint_imports() -> list[str]:
    exe = shutil.which("lint-imports", path=str(Path(sys.executable).parent)) or shutil.which("lint-imports")
    if exe is None:
        pytest.fail("lint-imports (import-linter, a test dependency) is not installed")
    return [exe]


def test_the_import_contracts_are_kept():
    proc = subprocess.run([*_lint_imports(), "--no-cache"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "0 broken" in proc.stdout and "kept" in proc.stdout


def test_a_broken_contract_is_reported(tmp_path):
    """The check can fail: a contract the code does not keep (the CLI imports the proof layer) is reported broken."""
    config = tmp_path / "contracts.toml"
    config.write_text('[tool.importlinter]\nroot_package = "toolkit"\n\n[[tool.importlinter.contracts]]\n'
                      'name = "a false contract"\ntype = "forbidden"\nsource_modules = ["toolkit.cli"]\n'
                      'forbidden_modules = ["toolkit.proof"]\n')
    proc = subprocess.run([*_lint_imports(), "--config", str(config), "--no-cache"], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode != 0 and "BROKEN" in proc.stdout, proc.stdout[-2000:]


def _modules_on_circles(graph: grimp.ImportGraph) -> set[str]:
    found = set()
    for importer in graph.modules:
        for imported in graph.find_modules_directly_imported_by(importer):
            if graph.find_shortest_chain(importer=imported, imported=importer):
                found |= {importer, imported}
    return found


def test_no_import_circle():
    graph = grimp.build_graph("toolkit", include_external_packages=False, exclude_type_checking_imports=True)
    on_circles = _modules_on_circles(graph)
    assert on_circles <= KNOT, f"on an import circle outside the knot: {sorted(on_circles - KNOT)}"


def _layers_contract() -> dict:
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]
    (contract,) = [c for c in config["contracts"] if c["type"] == "layers"]
    return contract


def _layers() -> list[list[str]]:
    return [[name.strip() for name in line.split("|")] for line in _layers_contract()["layers"]]


def test_every_package_of_the_toolkit_is_a_layer():
    """A new top-level package (or a module dropped beside the layers) is under the layers contract or fails here."""
    import pkgutil

    import toolkit

    listed = {name for line in _layers() for name in line}
    found = {f"toolkit.{m.name}" for m in pkgutil.iter_modules(toolkit.__path__)}
    assert found - listed == set(), "not in the layers contract"
    assert listed - found == set(), "the contract names a layer that does not exist"
    flat = {f"toolkit.{m.name}" for m in pkgutil.iter_modules(toolkit.__path__) if not m.ispkg}
    assert flat == set(), f"modules beside the layer packages: {sorted(flat)}"


def test_the_layers_are_at_most_twelve_levels_deep():
    """The longest chain of imports between layer packages (a package's level is one more than the highest it
    imports) is at most 12 levels, with scripts/ and derivations/ above the toolkit's packages."""
    graph = grimp.build_graph("toolkit", include_external_packages=False, exclude_type_checking_imports=True)
    packages = [name for line in _layers() for name in line]

    def layer_of(module: str) -> str | None:
        return next((p for p in packages if module == p or module.startswith(p + ".")), None)

    contract = _layers_contract()
    rules = contract.get("ignore_imports", []) + contract.get("ignored_imports", [])
    ignored = {tuple(s.strip() for s in rule.split("->")) for rule in rules}
    arrows: dict[str, set[str]] = {p: set() for p in packages}
    for module in graph.modules:
        source = layer_of(module)
        for imported in graph.find_modules_directly_imported_by(module):
            if (module, imported) in ignored:
                continue
            target = layer_of(imported)
            if source and target and target != source:
                arrows[source].add(target)
    levels: dict[str, int] = {}

    def level(p: str) -> int:
        if p not in levels:
            levels[p] = 1 + max((level(q) for q in arrows[p]), default=0)
        return levels[p]

    deepest = max(level(p) for p in packages)
    # scripts/ import the CLI's layer or below, derivations/ the proof layer: one level more at most
    assert deepest + 1 <= 12, {p: level(p) for p in packages}
    assert level("toolkit.core") == 1 and level("toolkit.cli") == deepest


def test_a_broken_layers_contract_is_reported(tmp_path):
    """The layers contract can fail: the same layers with the simulation put below the control layer it imports."""
    config = tmp_path / "contracts.toml"
    config.write_text('[tool.importlinter]\nroot_package = "toolkit"\nexclude_type_checking_imports = true\n\n'
                      '[[tool.importlinter.contracts]]\nname = "upside down"\ntype = "layers"\n'
                      'layers = ["toolkit.control", "toolkit.sim"]\n')
    proc = subprocess.run([*_lint_imports(), "--config", str(config), "--no-cache"], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode != 0 and "BROKEN" in proc.stdout, proc.stdout[-2000:]
    assert "toolkit.sim" in proc.stdout and "toolkit.control" in proc.stdout
