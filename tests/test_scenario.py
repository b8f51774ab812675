"""Tests of scenario loading and validation (toolkit.sim.scenario) and of the shipped scenario files."""

from __future__ import annotations

import dataclasses
import hashlib
import math
import re
import tomllib
from pathlib import Path

import pytest
import sympy as sp

from toolkit.control.design import package_designs
from toolkit.core.expressions import T, time_function
from toolkit.sim.scenario import (
    BUILTIN_SCENARIOS,
    ControllerSpec,
    FollowerSpec,
    FuzzyRangesSpec,
    RealismSpec,
    Scenario,
    ScenarioError,
    builtin_scenario,
    load_scenario,
    parse_scenario,
)

#: The package designs, as the messages list them.
_PACKAGE = ", ".join(package_designs())

CASE_A_TEXT = builtin_scenario("case_a").read_text(encoding="utf-8")


# --------------------------------------------------------------------------------------------------
# Helpers: edit the shipped TOML text the way a user would
# --------------------------------------------------------------------------------------------------


def _table_span(lines: list[str], header: str) -> tuple[int, int]:
    """Line range (header line, end) of the first table with this header, e.g. ``[robot]``."""
    start = next(i for i, line in enumerate(lines) if line.strip() == header)
    end = next(
        (i for i in range(start + 1, len(lines)) if lines[i].lstrip().startswith("[")),
        len(lines),
    )
    return start, end


def set_key(text: str, header: str, key: str, value: str) -> str:
    """Replace ``key = ...`` in the table ``header`` by ``key = value``."""
    lines = text.splitlines()
    start, end = _table_span(lines, header)
    for i in range(start + 1, end):
        if re.match(rf"\s*{re.escape(key)}\s*=", lines[i]):
            lines[i] = f"{key} = {value}"
            return "\n".join(lines) + "\n"
    raise AssertionError(f"{key} not in {header}")


def drop_key(text: str, header: str, key: str) -> str:
    lines = text.splitlines()
    start, end = _table_span(lines, header)
    kept = [
        line for i, line in enumerate(lines) if not (start < i < end and re.match(rf"\s*{key}\s*=", line))
    ]
    assert len(kept) == len(lines) - 1
    return "\n".join(kept) + "\n"


def rename_key(text: str, header: str, key: str, new_key: str) -> str:
    lines = text.splitlines()
    start, end = _table_span(lines, header)
    for i in range(start + 1, end):
        if re.match(rf"\s*{re.escape(key)}\s*=", lines[i]):
            lines[i] = lines[i].replace(key, new_key, 1)
            return "\n".join(lines) + "\n"
    raise AssertionError(f"{key} not in {header}")


def drop_table(text: str, header: str) -> str:
    lines = text.splitlines()
    start, end = _table_span(lines, header)
    return "\n".join(lines[:start] + lines[end:]) + "\n"


def write(tmp_path: Path, text: str, name: str = "my_scenario.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def load_error(tmp_path: Path, text: str) -> str:
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "my_scenario.toml" in message, "the message names the file"
    assert "Traceback" not in message
    assert "pydantic" not in message.lower()
    assert "validation error" not in message.lower()
    assert info.value.__cause__ is None or not str(info.value.__cause__)
    return message


# --------------------------------------------------------------------------------------------------
# The shipped scenarios
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_shipped_scenarios_load(name: str) -> None:
    path = builtin_scenario(name)
    scenario = load_scenario(path)
    assert scenario.name == name
    assert scenario.source_path == path.resolve()
    assert scenario.source_sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert scenario.controller.fuzzy is not None
    assert len(scenario.followers) == 1
    for spec in (
        scenario.leader.v,
        scenario.leader.omega,
        scenario.followers[0].l,
        scenario.followers[0].alpha,
    ):
        assert isinstance(spec, sp.Expr)
        assert spec.free_symbols <= {T}


def test_case_a_matches_the_paper() -> None:
    scenario = load_scenario(builtin_scenario("case_a"))
    assert scenario.units == "mm"
    leader, (follower,) = scenario.leader, scenario.followers
    assert (leader.x0, leader.y0) == (-50.0, 0.0)
    assert leader.theta0 == pytest.approx(math.pi / 2, abs=1e-15)
    assert leader.v == 20
    assert leader.omega == 0
    assert (follower.x0, follower.y0) == (400.0, -180.0)
    assert follower.theta0 == pytest.approx(math.pi / 2, abs=1e-15)
    assert follower.theta_d0 == follower.theta0
    assert follower.l == 80 * sp.sin(sp.Rational(1, 5) * T) + 300
    assert follower.alpha == 3 * sp.pi / 2
    controller = scenario.controller
    assert (controller.k1, controller.k2, controller.k3) == (3.0, 3.0, 4.0)
    assert controller.sample_time == 0.01
    assert scenario.simulation.duration == 60.0
    assert scenario.robot.wheel_speed_limit_rad_s is None
    assert scenario.realism == RealismSpec()


def test_case_b_matches_the_paper() -> None:
    scenario = load_scenario(builtin_scenario("case_b"))
    assert scenario.units == "m"
    leader, (follower,) = scenario.leader, scenario.followers
    assert (leader.x0, leader.y0) == (0.0, 0.0)
    assert leader.v == 1
    assert leader.omega == sp.Rational(1, 2)
    assert (follower.x0, follower.y0) == (1.5, -0.5)
    assert follower.l == 1 - sp.Rational(43, 20) * sp.cos(T) * sp.cos(3 * T) * sp.sin(T / 5)
    assert follower.alpha == 3 * sp.pi / 2
    assert (scenario.controller.k1, scenario.controller.k2, scenario.controller.k3) == (3.0, 3.0, 4.0)
    assert scenario.controller.sample_time == 0.001
    assert scenario.simulation.duration == 40.0


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_shipped_files_say_where_unstated_values_come_from(name: str) -> None:
    text = builtin_scenario(name).read_text(encoding="utf-8")
    data = tomllib.loads(text)
    for key in ("c", "wheel_radius", "half_axle", "sample_time", "duration"):
        line = next(line for line in text.splitlines() if line.startswith(f"{key} ="))
        assert "#" in line, f"{key} has no comment saying where it comes from: {line}"
    assert "Figures 2-3" in text
    assert set(data["controller"]["fuzzy"]) == {field.name for field in dataclasses.fields(FuzzyRangesSpec)}


def test_builtin_scenario_unknown_name() -> None:
    with pytest.raises(ScenarioError, match="unknown built-in scenario 'case_c'; available: case_a, case_b"):
        builtin_scenario("case_c")


def test_results_are_frozen_and_replace_friendly() -> None:
    scenario = load_scenario(builtin_scenario("case_a"))
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.controller.k1 = 1.0  # type: ignore[misc]
    changed = dataclasses.replace(scenario, controller=dataclasses.replace(scenario.controller, k1=1.5))
    assert changed.controller.k1 == 1.5
    assert scenario.controller.k1 == 3.0
    assert isinstance(scenario.followers, tuple)
    assert hash(scenario.followers[0]) == hash(dataclasses.replace(scenario.followers[0]))


def test_with_controller_switches_kind() -> None:
    scenario = load_scenario(builtin_scenario("case_b"))
    bc = scenario.with_controller("bc")
    assert bc.controller.kind == "bc"
    assert bc.controller.fuzzy == scenario.controller.fuzzy
    assert bc.with_controller("fabc").controller == dataclasses.replace(scenario.controller, kind="fabc")
    assert isinstance(bc.controller, ControllerSpec)
    without_fuzzy = dataclasses.replace(bc, controller=dataclasses.replace(bc.controller, fuzzy=None))
    with pytest.raises(ScenarioError, match=r"case_b\.toml: controller\.fuzzy: .*required"):
        without_fuzzy.with_controller("fabc")
    # any other name is a design (toolkit.control.design): a file, or one of the package's own
    with pytest.raises(ScenarioError, match=r"'pid': neither a design file \(\.py\) nor a package design "
                                            + re.escape(f"({_PACKAGE})")):
        scenario.with_controller("pid")


def test_parse_scenario_from_a_dict_names_the_source() -> None:
    data = tomllib.loads(CASE_A_TEXT)
    scenario = parse_scenario(data, "inline")
    assert isinstance(scenario, Scenario)
    assert scenario.source_path is None
    assert scenario.source_sha256 is None
    data["robot"]["c"] = -1.0
    with pytest.raises(ScenarioError, match=r"^inline: robot\.c = -1\.0: must be > 0$"):
        parse_scenario(data, "inline")
    with pytest.raises(ScenarioError, match="must be a table"):
        parse_scenario([], "inline")  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------------
# Bad scenarios: one clear line each
# --------------------------------------------------------------------------------------------------

BAD = [
    pytest.param(drop_key(CASE_A_TEXT, "[robot]", "c"), "robot.c: required key is missing", id="missing-c"),
    pytest.param(
        drop_table(CASE_A_TEXT, "[robot]"), "[robot]: required table is missing", id="missing-robot"
    ),
    pytest.param(
        drop_key(CASE_A_TEXT, "[[followers]]", "alpha"),
        "followers[0].alpha: required key is missing",
        id="missing-alpha",
    ),
    pytest.param(drop_key(CASE_A_TEXT, "[leader]", "v"), "leader.v: required key is missing", id="missing-v"),
    pytest.param(set_key(CASE_A_TEXT, "[robot]", "c", "0"), "robot.c = 0: must be > 0", id="c-zero"),
    pytest.param(
        set_key(CASE_A_TEXT, "[robot]", "c", "-100.0"), "robot.c = -100.0: must be > 0", id="c-negative"
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[controller]", "k2", "0"), "controller.k2 = 0: must be > 0", id="gain-zero"
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[controller]", "k1", "-3"),
        "controller.k1 = -3: must be > 0",
        id="gain-negative",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[controller]", "sample_time", "0.0"),
        "controller.sample_time = 0.0: must be > 0",
        id="sample-time-zero",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[[followers]]", "l", '"80*sin(0.2*tau) + 300"'),
        "followers[0].l: unknown name 'tau'",
        id="unknown-name",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[[followers]]", "l", '"80*sinus(0.2*t) + 300"'),
        "followers[0].l: unknown function 'sinus'",
        id="unknown-function",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[leader]", "v", "\"__import__('os').getcwd()\""),
        "leader.v: only the listed functions may be called",
        id="import",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[leader]", "omega", '"log(t)"'),
        "leader.omega: log(t) is -inf at t = 0",
        id="not-finite-at-0",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[robot]", "wheel_radius", "nan"),
        "robot.wheel_radius = nan: must be a finite number",
        id="nan",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[[followers]]", "x0", "inf"),
        "followers[0].x0: number inf is not finite",
        id="inf-position",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[[followers]]", "l", "-inf"),
        "followers[0].l: number -inf is not finite",
        id="inf-expression",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[simulation]", "duration", "inf"),
        "simulation.duration = inf: must be a finite number",
        id="inf-duration",
    ),
    pytest.param(
        rename_key(CASE_A_TEXT, "[controller]", "k3", "k_3"),
        "controller.k_3: unknown key (did you mean 'k3'?)",
        id="misspelled-gain",
    ),
    pytest.param(
        rename_key(CASE_A_TEXT, "[robot]", "half_axle", "half_axel"),
        "robot.half_axel: unknown key (did you mean 'half_axle'?)",
        id="misspelled-half-axle",
    ),
    pytest.param(
        rename_key(CASE_A_TEXT, "[controller.fuzzy]", "e_x_max", "ex_max"),
        "controller.fuzzy.ex_max: unknown key (did you mean 'e_x_max'?)",
        id="misspelled-fuzzy",
    ),
    pytest.param(
        rename_key(CASE_A_TEXT, "[realism]", "seed", "sead"),
        "realism.sead: unknown key (did you mean 'seed'?)",
        id="misspelled-realism",
    ),
    pytest.param(
        drop_table(CASE_A_TEXT, "[controller.fuzzy]"),
        'controller.fuzzy: the [controller.fuzzy] table is required for kind = "fabc"',
        id="fabc-without-fuzzy",
    ),
    pytest.param(
        drop_table(CASE_A_TEXT, "[[followers]]"),
        "followers: at least one [[followers]] table is required",
        id="no-followers",
    ),
    pytest.param(
        "followers = []\n" + drop_table(CASE_A_TEXT, "[[followers]]"),
        "followers: at least one [[followers]] table is required, got none",
        id="empty-followers",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[controller.fuzzy]", "k1_min", "3.5"),
        "controller.fuzzy.k1_min = 3.5: must be < k1_max = 3.0",
        id="fuzzy-min-above-max",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[controller.fuzzy]", "e_tilde_max", "-1.0"),
        "controller.fuzzy.e_tilde_max = -1.0: must be > 0",
        id="fuzzy-negative",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[controller]", "kind", '"pid"'),
        f'controller.kind = "pid": not a controller: give one of the package designs ({_PACKAGE}), or '
        'file = "design.py"',
        id="kind",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[controller]", "sample_time", "100.0"),
        "controller.sample_time = 100.0: must not exceed simulation.duration = 60.0",
        id="sample-time-above-duration",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[controller]", "k1", '"3"'),
        'controller.k1 = "3": must be a number (write it without quotes)',
        id="quoted-number",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[leader]", "theta0", '"pi/2 + t"'),
        "leader.theta0: must be a constant",
        id="time-in-initial-heading",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[realism]", "motor_loop", "true"),
        "realism.motor_time_constant: required (> 0, seconds) when motor_loop = true",
        id="motor-without-time-constant",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[realism]", "pose_noise_std", "-0.5"),
        "realism.pose_noise_std = -0.5: must be >= 0",
        id="negative-noise",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[realism]", "seed", "1.5"), "realism.seed = 1.5: must be an integer", id="seed"
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[realism]", "motor_loop", "1"),
        "realism.motor_loop = 1: must be true or false",
        id="bool",
    ),
    pytest.param(
        CASE_A_TEXT.replace('units = "mm"', 'units = "cm"'), "units = \"cm\": must be 'm' or 'mm'", id="units"
    ),
    pytest.param(CASE_A_TEXT.replace('units = "mm"\n', ""), "units: required key is missing", id="no-units"),
    pytest.param(
        CASE_A_TEXT.replace('units = "mm"', 'unit = "mm"'),
        "unit: unknown key (did you mean 'units'?); allowed keys at the top level:",
        id="misspelled-top-level",
    ),
    pytest.param(
        set_key(CASE_A_TEXT, "[robot]", "wheel_speed_limit_rad_s", "0")
        if "wheel_speed_limit_rad_s =" in CASE_A_TEXT
        else CASE_A_TEXT.replace("[leader]", "wheel_speed_limit_rad_s = 0\n\n[leader]", 1),
        "robot.wheel_speed_limit_rad_s = 0: must be > 0",
        id="speed-limit-zero",
    ),
]


@pytest.mark.parametrize(("text", "expected"), BAD)
def test_bad_scenario_gives_one_clear_line(tmp_path: Path, text: str, expected: str) -> None:
    message = load_error(tmp_path, text)
    assert "\n" not in message, message
    assert message.startswith(str(tmp_path / "my_scenario.toml") + ": "), message
    assert expected in message, message


def test_several_problems_are_listed_one_per_line(tmp_path: Path) -> None:
    text = set_key(CASE_A_TEXT, "[robot]", "c", "-1")
    text = set_key(text, "[controller]", "k2", "0")
    text = rename_key(text, "[simulation]", "duration", "durration")
    message = load_error(tmp_path, text)
    lines = message.splitlines()
    assert lines[0].endswith("my_scenario.toml: 3 problems in the scenario:")
    assert lines[1:] == [
        "  - robot.c = -1: must be > 0",
        "  - controller.k2 = 0: must be > 0",
        "  - simulation.durration: unknown key (did you mean 'duration'?); "
        "allowed keys in [simulation]: duration, rtol, atol",
    ]


def test_missing_key_next_to_an_unrelated_unknown_key_gives_both(tmp_path: Path) -> None:
    text = rename_key(CASE_A_TEXT, "[robot]", "c", "zzz")
    message = load_error(tmp_path, text)
    assert "robot.c: required key is missing" in message
    assert "robot.zzz: unknown key; allowed keys in [robot]: c, wheel_radius" in message


def test_invalid_toml_names_the_file(tmp_path: Path) -> None:
    message = load_error(tmp_path, CASE_A_TEXT.replace("k1 = 3.0", "k1 = = 3.0"))
    assert "not valid TOML" in message
    assert "line" in message


def test_missing_file_is_a_scenario_error(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"nowhere\.toml: cannot read the scenario file"):
        load_scenario(tmp_path / "nowhere.toml")


def test_non_utf8_file_is_a_scenario_error(tmp_path: Path) -> None:
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(ScenarioError, match=r"latin1\.toml: not UTF-8"):
        load_scenario(path)


# --------------------------------------------------------------------------------------------------
# Good variations
# --------------------------------------------------------------------------------------------------

SECOND_FOLLOWER = """
[[followers]]
x0 = -400.0
y0 = -180.0
theta0 = 1.5707963267948966
l = "300 - 50*cos(0.1*t)"
alpha = "pi + atan2(1, 2)"
theta_d0 = "pi/4"
"""


def test_two_followers_load_with_independent_distance_and_bearing(tmp_path: Path) -> None:
    lines = CASE_A_TEXT.splitlines()
    _, end = _table_span(lines, "[[followers]]")
    text = "\n".join(lines[:end]) + "\n" + SECOND_FOLLOWER + "\n" + "\n".join(lines[end:]) + "\n"
    scenario = load_scenario(write(tmp_path, text))
    first, second = scenario.followers
    assert isinstance(second, FollowerSpec)
    assert first.l == 80 * sp.sin(T / 5) + 300
    assert second.l == 300 - 50 * sp.cos(T / 10)
    assert first.alpha == 3 * sp.pi / 2
    assert second.alpha == sp.pi + sp.atan(sp.Rational(1, 2))
    assert (second.x0, second.y0) == (-400.0, -180.0)
    assert second.theta_d0 == pytest.approx(math.pi / 4)
    assert first.theta_d0 == first.theta0
    _, second_ldot = time_function(second.l)
    assert second_ldot(10.0) == pytest.approx(5 * math.sin(1.0))


def test_second_follower_errors_name_its_index(tmp_path: Path) -> None:
    lines = CASE_A_TEXT.splitlines()
    _, end = _table_span(lines, "[[followers]]")
    bad = SECOND_FOLLOWER.replace('"300 - 50*cos(0.1*t)"', '"300 - 50*cos(0.1*x)"')
    text = "\n".join(lines[:end]) + "\n" + bad + "\n" + "\n".join(lines[end:]) + "\n"
    message = load_error(tmp_path, text)
    assert "followers[1].l: unknown name 'x'" in message


def test_optional_tables_and_keys_take_their_defaults(tmp_path: Path) -> None:
    text = drop_table(CASE_A_TEXT, "[realism]")
    text = drop_table(text, "[controller.fuzzy]")
    text = set_key(text, "[controller]", "kind", '"bc"')
    scenario = load_scenario(write(tmp_path, text))
    assert scenario.realism == RealismSpec(
        motor_loop=False, motor_time_constant=None, pose_noise_std=0.0, heading_noise_std=0.0, seed=0
    )
    assert scenario.controller.fuzzy is None
    assert scenario.simulation.rtol == 1e-9
    assert scenario.simulation.atol == 1e-12
    assert scenario.description != ""
    with pytest.raises(ScenarioError, match=r"controller\.fuzzy"):
        scenario.with_controller("fabc")


def test_realism_and_speed_limit_values_are_kept(tmp_path: Path) -> None:
    text = CASE_A_TEXT.replace("[leader]", "wheel_speed_limit_rad_s = 12.5\n\n[leader]", 1)
    text = set_key(text, "[realism]", "motor_loop", "true")
    text = text.replace("seed = 0", "seed = 7\nmotor_time_constant = 0.05")
    text = set_key(text, "[realism]", "pose_noise_std", "2.0")
    text = set_key(text, "[simulation]", "duration", "30")
    scenario = load_scenario(write(tmp_path, text))
    assert scenario.robot.wheel_speed_limit_rad_s == 12.5
    assert scenario.realism == RealismSpec(
        motor_loop=True, motor_time_constant=0.05, pose_noise_std=2.0, heading_noise_std=0.0, seed=7
    )
    assert scenario.simulation.duration == 30.0
    assert isinstance(scenario.simulation.duration, float)


def test_wrong_value_types_are_explained(tmp_path: Path) -> None:
    message = load_error(tmp_path, set_key(CASE_A_TEXT, "[leader]", "x0", "true"))
    assert 'leader.x0: expected a number or a constant expression ("pi/2"), got True' in message
    message = load_error(tmp_path, set_key(CASE_A_TEXT, "[controller]", "k1", '"fast"'))
    assert message.endswith('controller.k1 = "fast": must be a number')
    message = load_error(tmp_path, set_key(CASE_A_TEXT, "[leader]", "v", "[1, 2]"))
    assert "leader.v: expected a number or an expression string in t, got list" in message
    message = load_error(tmp_path, "[followers]\nx0 = 1\n" + drop_table(CASE_A_TEXT, "[[followers]]"))
    assert "followers = a table: must be an array of tables ([[followers]])" in message


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_every_parameter_of_a_shipped_file_has_a_source_tag(name: str) -> None:
    from toolkit.report.sources import SOURCES, value_sources

    sources = value_sources(builtin_scenario(name).read_text(encoding="utf-8"))
    untagged = [k for k, v in sources.items()
                if k.split(".")[0] in ("robot", "leader", "followers", "controller", "simulation")
                and k != "controller.kind" and v.source not in SOURCES]
    assert not untagged, f"{name}: no [paper] / [fitted] / [assumed] tag for {untagged}"


@pytest.mark.parametrize("base", ["case_a", "case_b"])
def test_a_saturated_variant_differs_from_its_base_only_in_the_limit(base: str) -> None:
    plain = load_scenario(builtin_scenario(base))
    saturated = load_scenario(builtin_scenario(f"{base}_saturated"))
    assert plain.robot.wheel_speed_limit_rad_s is None
    assert saturated.robot.wheel_speed_limit_rad_s == pytest.approx(45 * 2 * math.pi / 60, abs=5e-3)  # 45 rev/min
    same = dataclasses.replace(saturated, name=plain.name, description=plain.description,
                               robot=dataclasses.replace(saturated.robot, wheel_speed_limit_rad_s=None),
                               source_path=plain.source_path, source_sha256=plain.source_sha256,
                               source_text=plain.source_text)
    assert same == plain


def test_kind_names_any_package_design(tmp_path, monkeypatch):
    """A design added to toolkit/designs/ is selected by kind = NAME with its parameters by name, and no module of
    the toolkit changes (here the package's design folder is stood in for by a temporary one)."""
    import shutil

    import toolkit.control.model as design_module
    from toolkit.sim.simulation import simulate

    folder = tmp_path / "designs"
    folder.mkdir()
    for name in ("bc.py", "fabc.py"):
        shutil.copy(design_module.PACKAGE_DESIGNS / name, folder / name)
    (folder / "p_tracker.py").write_text(
        "import sympy as sp\nfrom toolkit.control.design import Design\n"
        "d = Design('p_tracker', 'proportional tracking')\n"
        "e_x, e_y, lam, v_l = d.inputs('e_x', 'e_y', 'lambda', 'v_l')\n"
        "kx = d.parameter('kx', unit='1/s', low=0, high=100)\n"
        "d.law(v_f=v_l * sp.cos(lam) + kx * e_x, omega_f=sp.atan(e_y / 100))\n")
    monkeypatch.setattr(design_module, "PACKAGE_DESIGNS", folder)
    text = builtin_scenario("case_a").read_text()
    start = text.index("[controller]")
    end = text.index("[simulation]")
    body = text[:start] + '[controller]\nkind = "p_tracker"\nsample_time = 0.01\nkx = 2.0\n\n' + text[end:]
    path = tmp_path / "s.toml"
    path.write_text(body.replace("duration = 60.0", "duration = 1.0"))
    sc = load_scenario(path)
    assert sc.controller.kind == "p_tracker" and sc.controller.file == (folder / "p_tracker.py").resolve()
    assert dict(sc.controller.parameters) == {"kx": 2.0}
    assert simulate(sc).info["design_parameters"] == {"kx": 2.0}
    path.write_text(body.replace('kind = "p_tracker"', 'kind = "p_trackr"'))
    with pytest.raises(ScenarioError, match=r"controller\.kind.*not a controller: give one of the package designs "
                                            r"\(bc, fabc, p_tracker\)"):
        load_scenario(path)


# ---- obstacles, arena, safety and shaping (fabc benchmark; toolkit.sim.validators, toolkit.sim.obstacles)
# -----------------
@pytest.mark.parametrize(("extra", "expected"), [
    ("[[obstacles]]\nx = 0.0\ny = 0.0\nradius = 0.0\n", "obstacles[0].radius = 0.0: must be > 0"),
    ("[[obstacles]]\nx = 0.0\nradius = 10.0\n", "obstacles[0].y: required key is missing"),
    ("[arena]\nx = [5.0, 5.0]\ny = [0.0, 1.0]\n", "arena.x = [5.0, 5.0]: must be [low, high] with low < high"),
    ("[safety]\nclearance = -1.0\n", "safety.clearance = -1.0: must be >= 0"),
    ("[safety]\nrobot_radios = 1.0\n", "safety.robot_radios: unknown key (did you mean 'robot_radius'?)"),
    ("[shaping]\nmax_bearing_shift_rad = 4.0\n", "shaping.max_bearing_shift_rad = 4.0: must be <= 3.14159"),
])
def test_the_benchmark_tables_name_a_bad_value(tmp_path: Path, extra: str, expected: str) -> None:
    assert expected in load_error(tmp_path, CASE_A_TEXT + "\n" + extra)


def test_the_benchmark_tables_are_kept(tmp_path: Path) -> None:
    extra = ("[[obstacles]]\nname = \"rock\"\nx = 1.0\ny = 2.0\nradius = 3.0\n\n[arena]\nx = [-1.0, 1.0]\n"
             "y = [-2.0, 2.0]\n\n[safety]\nrobot_radius = 4.0\nseparation = 9.0\nclearance = 0.5\n"
             "wheel_speed_limit_rad_s = 7.0\n")
    path = tmp_path / "s.toml"
    path.write_text(CASE_A_TEXT + "\n" + extra, encoding="utf-8")
    sc = load_scenario(path)
    assert sc.obstacles[0].name == "rock" and (sc.obstacles[0].x, sc.obstacles[0].radius) == (1.0, 3.0)
    assert sc.arena.x == (-1.0, 1.0) and sc.arena.y == (-2.0, 2.0)
    assert (sc.safety.robot_radius, sc.safety.separation, sc.safety.clearance) == (4.0, 9.0, 0.5)
    assert sc.safety.wheel_speed_limit_rad_s == 7.0
    assert sc.robot.wheel_speed_limit_rad_s is None  # checked, not enforced
    assert not sc.followers[0].avoid_obstacles and sc.followers[0].alpha_nominal is None
