"""The import paths that users' files and scripts wrote before the layers redesign keep working (issue 33): each old
module path gives the very module now in its layer package, and the public names import by their old paths."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import toolkit
from toolkit.core.moved import MOVED


@pytest.mark.parametrize("old", sorted(MOVED))
def test_an_old_path_is_the_moved_module(old):
    module = importlib.import_module(old)
    assert module is importlib.import_module(MOVED[old])
    assert module.__name__ == MOVED[old] and module.__spec__.name == MOVED[old]


def test_the_old_paths_name_modules_that_exist():
    for old, new in MOVED.items():
        assert importlib.util.find_spec(new) is not None, new
        assert old.startswith("toolkit.") and old != new


def test_public_names_by_their_old_paths():
    from toolkit.design import Design, DesignError, load_design  # noqa: F401
    from toolkit.scenario import Scenario, load_scenario  # noqa: F401
    from toolkit.simulation import simulate  # noqa: F401

    from toolkit.fuzzy import FabcFuzzyRanges, kappa1_system, kappa23_system, suggest_fuzzy_ranges
    from toolkit.paper import fuzzy_systems

    assert kappa1_system is fuzzy_systems.kappa1_system and kappa23_system is fuzzy_systems.kappa23_system
    assert FabcFuzzyRanges is fuzzy_systems.FabcFuzzyRanges
    assert suggest_fuzzy_ranges is fuzzy_systems.suggest_fuzzy_ranges
    with pytest.raises(AttributeError, match="no attribute 'nonesuch'"):
        import toolkit.fuzzy

        toolkit.fuzzy.nonesuch  # noqa: B018


def test_an_attribute_set_through_the_old_path_is_seen_through_the_new():
    import toolkit.design_model as old

    import toolkit.control.model as new

    old._moved_paths_probe = 1
    try:
        assert new._moved_paths_probe == 1
    finally:
        del old._moved_paths_probe


def test_a_fresh_interpreter_imports_by_old_paths():
    code = ("import toolkit.scenario as s, toolkit.sim.scenario as n; assert s is n;"
            "from toolkit.symbolic_cache import fresh; from toolkit.codegen.design_c import write_follower;"
            "import toolkit.bench, toolkit.perf.bench; assert toolkit.bench is toolkit.perf.bench; print('ok')")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-2000:]


def test_unknown_names_are_not_answered():
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("toolkit.no_such_module")
    assert toolkit.__version__
