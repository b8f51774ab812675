"""The error hierarchy (toolkit.core.errors): every error the toolkit raises on purpose is a ToolkitError and keeps its
standard parent; the CLI turns only those (and OSError) into one-line messages, so a bug keeps its traceback."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import toolkit
from toolkit.cli import main
from toolkit.core.errors import ToolkitError, ToolkitRuntimeError, ToolkitValueError


def _public_error_classes():
    for info in pkgutil.walk_packages(toolkit.__path__, "toolkit."):
        if info.name.startswith("toolkit.designs"):
            continue  # design files, not modules of the toolkit
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            # warnings (toolkit.fuzzy.NoRuleFiresWarning) are issued through the warnings module, never raised
            if (inspect.isclass(obj) and issubclass(obj, Exception) and not issubclass(obj, Warning)
                    and obj.__module__ == info.name and not name.startswith("_")):
                yield obj


def test_every_public_error_of_the_toolkit_is_a_toolkit_error():
    found = list(_public_error_classes())
    assert len(found) >= 15  # the scan saw the modules (ScenarioError, BuildError, DesignError ...)
    stray = [f"{c.__module__}.{c.__name__}" for c in found if not issubclass(c, ToolkitError)
             and c.__name__ != "Rejected"]  # the proof kernel's internal rejection, never raised to a user
    assert stray == []


def test_the_standard_parents_are_kept():
    from toolkit.codegen.c_code import BuildError
    from toolkit.control.design import DesignError
    from toolkit.core.atomic import WriteError
    from toolkit.sim.scenario import ScenarioError

    assert issubclass(ScenarioError, ValueError) and issubclass(DesignError, ValueError)
    assert issubclass(BuildError, RuntimeError) and issubclass(WriteError, OSError)
    assert issubclass(ToolkitValueError, ValueError) and issubclass(ToolkitRuntimeError, RuntimeError)


def test_a_toolkit_error_is_one_line_and_a_bug_keeps_its_traceback(tmp_path, monkeypatch, capsys):
    import toolkit.sim.simulation

    def planted_bug(*args, **kwargs):
        raise ValueError("a bug of ours, not the user's input")

    monkeypatch.setattr(toolkit.sim.simulation, "simulate", planted_bug)
    with pytest.raises(ValueError, match="a bug of ours"):
        main(["simulate", "case_a", "--engine", "numpy", "--out", str(tmp_path / "run")])
    assert not (tmp_path / "run").exists()

    def user_error(*args, **kwargs):
        raise ToolkitValueError("controller.k1 = -1: must be > 0")

    monkeypatch.setattr(toolkit.sim.simulation, "simulate", user_error)
    assert main(["simulate", "case_a", "--engine", "numpy", "--out", str(tmp_path / "run")]) == 2
    assert "error: controller.k1 = -1: must be > 0" in capsys.readouterr().err
