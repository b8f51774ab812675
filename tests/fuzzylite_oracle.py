"""pyfuzzylite as an oracle, run with the python of a SEPARATE virtual environment (pyfuzzylite 8 pins numpy < 2,
the toolkit needs numpy >= 2): ``$FABC_FUZZYLITE_PYTHON -I tests/fuzzylite_oracle.py < request.json``.

Reads ``{"fll": "<FLL text>", "inputs": [{"x": 1.0, ...}, ...]}`` from standard input; for each input sets every
input variable of the engine (``fl.FllImporter().from_string``) and calls ``engine.process()``; prints
``{"fuzzylite": "<version>", "outputs": [y or null, ...]}`` (null for nan), the value of the engine's single output
variable.  ``{"cases": [{"fll": ..., "inputs": ...}, ...]}`` evaluates several engines in one run and prints
``{"fuzzylite": ..., "outputs": [[...], ...]}``.  It imports only pyfuzzylite, numpy and the standard library, never
the toolkit (see tests/fuzzylite_env.py).
"""

from __future__ import annotations

import json
import math
import sys


def evaluate(fll: str, inputs: list[dict[str, float]]) -> list[float | None]:
    """pyfuzzylite's output of the engine ``fll`` at each input (``None`` for nan)."""
    import fuzzylite as fl
    import numpy as np

    engine = fl.FllImporter().from_string(fll)
    if len(engine.output_variables) != 1:
        raise ValueError(f"expected one output variable, got {len(engine.output_variables)}")
    names = [v.name for v in engine.input_variables]
    output = engine.output_variables[0]
    outputs: list[float | None] = []
    for point in inputs:
        if set(point) != set(names):
            raise ValueError(f"input {point} does not name the input variables {names}")
        for name in names:
            engine.input_variable(name).value = float(point[name])
        engine.process()
        value = float(np.asarray(output.value, dtype=float).reshape(-1)[-1])  # process() leaves a 1-element array
        outputs.append(None if math.isnan(value) else value)
    return outputs


def main() -> int:
    import fuzzylite as fl

    request = json.load(sys.stdin)
    try:
        if "cases" in request:
            outputs: list = [evaluate(case["fll"], case["inputs"]) for case in request["cases"]]
        else:
            outputs = evaluate(request["fll"], request["inputs"])
    except (ValueError, SyntaxError) as exc:
        print(f"{type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    json.dump({"fuzzylite": fl.__version__, "outputs": outputs}, sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
