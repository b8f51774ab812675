"""The commands that write C: ``fabc codegen``, ``fabc firmware`` and ``fabc fuzzy``.

``codegen``: a controller's step and its follower loop; ``firmware``: the follower loop built and run on a target;
``fuzzy``: fuzzy-system files converted, evaluated or written as C.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
from pathlib import Path

from rich.table import Table

from toolkit.cli.common import (
    EXIT_CHECK_FAILED,
    EXIT_OK,
    _console,
    _expected_errors,
    _fail,
    _say_design,
    _scenario,
    _work,
    counted,
    exit_code,
)
from toolkit.core.errors import ToolkitRuntimeError, ToolkitValueError
from toolkit.core.labels import rich_text as _t


def _run_codegen(args: argparse.Namespace) -> int:
    from toolkit.symbolic.cache import fresh

    with fresh():  # the C for the robot comes from a derivation made here, the way `fabc check` checks it
        return _codegen(args)


def _codegen(args: argparse.Namespace) -> int:
    """``fabc codegen``: a controller's step as C (its design file's, BC's and FABC's too), compiled, compared with
    the Python step on states a closed-loop run reaches (double precision) or measured in closed loop against it
    (single), and the follower loop (robot firmware) with a demo.  Without a working compiler the C sources are
    written and kept, and the exit code says so."""
    from toolkit.codegen.c_code import (
        SINGLE_FLAGS,
        BuildError,
        CompilerNotFoundError,
        build_example,
        build_shared,
        generate_c,
        load,
    )
    from toolkit.core.atomic import MARKER, check_output_folder, output_folder
    from toolkit.embedded.design_c import (
        build_follower_demo,
        compare,
        reached_inputs,
        single_precision_accuracy,
        step_function,
        write_follower,
    )
    from toolkit.sim.simulation import design_scenario, make_controller

    console = _console(stderr=True)
    out = Path(args.out)
    single = args.precision == "single"
    try:
        check_output_folder(out)  # before the design is derived
        scenario = design_scenario(_scenario(args.scenario or "case_a", args), args.controller)
        controller = make_controller(scenario)
        step = step_function(controller)
        name = f"{controller.kind}_step"
        with output_folder(out) as (stage, outputs):
            if out.is_dir():
                # start from the previous outputs (mtimes kept): unchanged sources are not recompiled
                shutil.copytree(out, stage, dirs_exist_ok=True, symlinks=True)
            paths = generate_c([step], stage, name, precision=args.precision)
            loop = write_follower(stage, controller, scenario, step.name(), paths.header.name, args.precision)
            sources = (paths.source, paths.header, paths.main, *loop)
            try:
                lib = build_shared(stage, name, extra_flags=SINGLE_FLAGS if single else ())
                demo = build_follower_demo(stage, controller.kind, paths.source, paths.header, args.precision)
                products = [lib, demo]
                if not single:  # the example main prints doubles; the follower demo is single precision's example
                    products.append(build_example(stage, name))
            except (CompilerNotFoundError, BuildError) as exc:
                # the sources are complete and kept; binaries of an earlier codegen would not match them
                keep = {p.name for p in sources}
                for entry in stage.iterdir():
                    if entry.name not in keep and entry.name != MARKER:
                        shutil.rmtree(entry) if entry.is_dir() and not entry.is_symlink() else entry.unlink()
                outputs.commit()
                console.print(f"wrote the C sources of {_t(step.name())} and the follower loop to {_t(out)}",
                              soft_wrap=True)
                text = str(exc).replace(str(stage), str(out))
                console.print(f"[yellow]not compiled:[/yellow] {_t(text)}", soft_wrap=True)
                return exit_code(exc)
            # what an earlier codegen into this folder left and this one did not write (another controller's or
            # precision's binaries) would not match these sources
            keep = {MARKER, *(p.name for p in sources), *(p.name for p in products),
                    *(f"{p.name}.sha256" for p in products)}
            for entry in stage.iterdir():
                if entry.name not in keep:
                    shutil.rmtree(entry) if entry.is_dir() and not entry.is_symlink() else entry.unlink()
            if single:
                accuracy = single_precision_accuracy(scenario, controller, lib)
            else:
                agreement = compare(load(lib, step.name()), controller, reached_inputs(scenario, controller))
                if not agreement.ok():
                    raise ToolkitRuntimeError(f"the compiled {step.name()} disagrees with the Python step: relative "
                                              f"difference {agreement.max_relative_difference:.3g} in "
                                              f"{agreement.worst_output} (tolerance 1e-9); nothing was written")
            outputs.commit()
    except _expected_errors() as exc:
        return _fail(console, exc)
    console.print(f"wrote {_t(out / paths.source.name)} and {_t(out / paths.header.name)} ({_t(step.name())}, "
                  f"{args.precision} precision: {counted(step.n_in(), 'input')}, {counted(step.n_out(), 'output')}), "
                  f"the follower loop "
                  f"{_t(controller.kind)}_follower.c/.h and its demo {_t(out / demo.name)}", soft_wrap=True)
    if single:
        console.print(f"single precision, compiled with -Wdouble-promotion and no warning; in closed loop over the "
                      f"whole {_t(scenario.name)} run ({counted(accuracy.samples, 'sample')}) its wheel commands "
                      f"differ from "
                      f"double precision by at most {accuracy.max_wheel_error_rad_s:.3g} rad/s (at t = "
                      f"{accuracy.worst_time_s:.4g} s; peak wheel speed {accuracy.peak_wheel_rad_s:.4g} rad/s)",
                      soft_wrap=True)
    else:
        console.print(f"compiled {_t(out / lib.name)} and loaded {_t(step.name())} back; C and Python agree on "
                      f"{counted(agreement.inputs, 'input')} along a closed-loop run of {_t(scenario.name)}: largest "
                      f"relative "
                      f"difference {agreement.max_relative_difference:.2g} ({agreement.worst_output})", soft_wrap=True)
    return 0


def _run_firmware(args: argparse.Namespace) -> int:
    """``fabc firmware``: :func:`toolkit.embedded.firmware.write_firmware` (from a derivation made here, as
    ``codegen``), and
    its figures as a table on standard output."""
    from toolkit.core.atomic import check_output_folder
    from toolkit.embedded.firmware import FirmwareError, check_tools, figure_rows, write_firmware
    from toolkit.sim.simulation import design_scenario, make_controller
    from toolkit.symbolic.cache import fresh

    console = _console(stderr=True)
    out = Path(args.out)
    try:
        check_tools(args.target)  # before any work: a missing emulator or cross compiler is named first
        check_output_folder(out)
        with fresh():
            scenario = design_scenario(_scenario(args.scenario, args), args.controller)
            _say_design(console, scenario)
            controller = make_controller(scenario)
            with _work(console, transient=True, log=False) as work, \
                    work.phase(f"{scenario.name} {controller.kind} on {args.target}", total=1) as phase:

                def progress(done: int, total: int) -> None:
                    if done % 200 == 0 or done == total:
                        phase.update(done, total)

                outcome = write_firmware(scenario, controller, args.precision, args.target, out,
                                         timeout_s=args.timeout, progress=progress)
    except FirmwareError as exc:
        console.print(f"[red]error:[/red] {_t(str(exc))}", soft_wrap=True)
        return exc.exit_code
    except _expected_errors() as exc:
        return _fail(console, exc)
    table = Table(title=f"fabc firmware: {_t(scenario.name)}, {_t(controller.kind)}, {args.precision} precision, "
                        f"{args.target}")
    table.add_column("figure", overflow="fold")
    table.add_column("value", overflow="fold")
    for name, value in figure_rows(outcome.document):
        table.add_row(_t(name), _t(value))
    console.print(f"wrote {_t(out / 'run')} (a run folder for fabc report) and {_t(out / 'firmware.json')}",
                  soft_wrap=True)
    _console().print(table)
    return 0


def _run_fuzzy_convert(args: argparse.Namespace) -> int:
    from toolkit.codegen.fuzzy_c import convert

    console = _console()
    try:
        system = convert(args.input, args.output, evaluation=args.evaluation, samples=args.samples)
    except _expected_errors() as exc:
        return _fail(_console(stderr=True), exc)
    console.print(f"wrote {_t(args.output)} (the system {_t(system.name)}: {counted(len(system.inputs), 'input')}, "
                  f"{counted(len(system.rules), 'rule')}, evaluation {system.evaluation})", soft_wrap=True)
    return EXIT_OK


def _run_fuzzy_codegen(args: argparse.Namespace) -> int:
    from toolkit.codegen.fuzzy_c import write_c_folder
    from toolkit.fuzzy.files import load_system

    console = _console(stderr=True)
    try:
        system = load_system(args.file)
        written = write_c_folder(system, args.out, precision=args.precision, name=args.name, source=args.file)
    except _expected_errors() as exc:
        return _fail(console, exc)
    console.print(f"wrote {_t(args.out)}: {_t(written.source.name)}, {_t(written.header.name)}, "
                  f"{_t(written.main.name)} and README.md ({_t(written.eval_function)}, {args.precision} precision, "
                  f"evaluation {system.evaluation}, inputs {_t(', '.join(system.input_names))})", soft_wrap=True)
    return EXIT_OK


def _fuzzy_point(system, pairs: list[str]) -> dict[str, float]:
    names = system.input_names
    values: dict[str, float] = {}
    for pair in pairs:
        name, eq, text = pair.partition("=")
        name = name.strip()
        if not eq:
            raise ToolkitValueError(f"--input {pair!r}: must be NAME=VALUE (inputs: {', '.join(names)})")
        if name not in names:
            raise ToolkitValueError(f"--input {name}: the system {system.name} has no such input (inputs: "
                                    f"{', '.join(names)})")
        if name in values:
            raise ToolkitValueError(f"--input {name}: given twice")
        try:
            value = float(text)
        except ValueError:
            raise ToolkitValueError(f"--input {name}: {text!r} is not a number") from None
        if not math.isfinite(value):
            raise ToolkitValueError(f"--input {name}: must be a finite number, got {text}")
        values[name] = value
    missing = [n for n in names if n not in values]
    if missing:
        raise ToolkitValueError(f"--input: no value for {', '.join(missing)} (give NAME=VALUE for each of "
                                f"{', '.join(names)})")
    return values


def _run_fuzzy_eval(args: argparse.Namespace) -> int:
    from toolkit.fuzzy import evaluate
    from toolkit.fuzzy.files import load_system

    console, err = _console(), _console(stderr=True)
    try:
        if args.precision != "double" and args.engine != "c":
            raise ToolkitValueError(f"--precision {args.precision}: only with --engine c (numpy evaluates in double)")
        system = load_system(args.file)
        values = _fuzzy_point(system, args.input)
    except _expected_errors() as exc:
        return _fail(err, exc)
    for var in system.inputs:
        if not var.universe_min <= values[var.name] <= var.universe_max:
            err.print(f"note: input {_t(var.name)} = {values[var.name]:g} is outside its range [{var.universe_min:g}, "
                      f"{var.universe_max:g}]; it is clipped to it (MATLAB and fuzzylite evaluate it as it is)",
                      soft_wrap=True, highlight=False)
    if args.engine == "c":
        from toolkit.codegen.fuzzy_c import evaluate_c

        try:
            out = evaluate_c(system, values, precision=args.precision)
        except _expected_errors() as exc:
            return _fail(err, exc)
    else:
        out = float(evaluate(system, values))
    if args.json:
        print(json.dumps({system.output.name: out}))
    else:
        console.print(f"{_t(system.output.name)} = {out!r}", highlight=False)
    return EXIT_OK


def _run_plant_check(args: argparse.Namespace) -> int:
    """``fabc plant check PLANT``: the plant's declarations and the verdict on its exact step
    (:func:`toolkit.plants.check.check_exact_step`); exit 1 when refuted, 0 otherwise."""
    import json

    from toolkit.plants.check import check_exact_step
    from toolkit.plants.files import load_plant

    console, err = _console(), _console(stderr=True)
    try:
        plant = load_plant(args.plant)
        verdict = check_exact_step(plant)
    except _expected_errors() as exc:
        return _fail(err, exc)
    doc = {"plant": plant.name, "description": plant.description,
           "states": {n: s.unit for n, s in plant.states.items()},
           "inputs": {n: s.unit for n, s in plant.inputs.items()},
           "parameters": {n: {"unit": p.unit, "low": p.low, "high": p.high, "default": p.default}
                          for n, p in plant.parameters.items()},
           "step": "exact" if plant.exact is not None else f"{plant.method} in {plant.substeps} sub-steps",
           "robot": plant.is_robot, "actuator_limit": plant.limit,
           "exact_step": {"status": verdict.status, "detail": verdict.detail}}
    if args.json:
        console.print_json(json.dumps(doc))
    else:
        console.print(f"plant {_t(plant.name)}: {_t(plant.description)}", soft_wrap=True)
        console.print(f"  states {_t(', '.join(f'{n} ({u})' for n, u in doc['states'].items()))}; inputs "
                      f"{_t(', '.join(f'{n} ({u})' for n, u in doc['inputs'].items()))}", soft_wrap=True)
        console.print(f"  parameters {_t(', '.join(f'{n} ({p.unit})' for n, p in plant.parameters.items()))}; "
                      f"step: {doc['step']}; robot (pose, body velocity, command map): "
                      f"{'yes' if plant.is_robot else 'no'}", soft_wrap=True)
        console.print(f"  exact step: {verdict.status}: {_t(verdict.detail)}", soft_wrap=True)
    return EXIT_CHECK_FAILED if verdict.status == "refuted" else EXIT_OK
