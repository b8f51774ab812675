"""Run ``fabc reproduce`` with a timestamp at the start and end of each of its phases (stderr).

Usage: ``python scripts/reproduce_phases.py [fabc reproduce's options]``, e.g. with an empty cache to time a first
run: ``FABC_CACHE_DIR=$(mktemp -d) python scripts/reproduce_phases.py --out /tmp/rep``.  The phases are the
functions the CLI calls, wrapped in place; the check's line is the time the main process waited for its document.
A measuring aid only: nothing of the toolkit depends on it.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import sys
import time

START = time.time()
PHASES = [("toolkit.cli.check", "_simulate_with_progress"), ("toolkit.sim.simulation", "simulate"),
          ("toolkit.report.fuzzy", "fuzzy_section"), ("toolkit.perf.bench", "codegen_section"),
          ("toolkit.report.coverage", "coverage_data"), ("toolkit.report.coverage", "coverage_section"),
          ("toolkit.report", "load_inputs"), ("toolkit.report", "run_sections"),
          ("toolkit.report.render", "render_html"), ("toolkit.report.render", "html_to_pdf"),
          ("toolkit.report", "write_reports")]


def _stamp(what: str, began: float) -> None:
    print(f"[{began - START:6.1f} -> {time.time() - START:6.1f}] {what}", file=sys.stderr, flush=True)


def _wrap(module_name: str, attribute: str) -> None:
    module = importlib.import_module(module_name)
    original = getattr(module, attribute)

    @functools.wraps(original)
    def timed(*args, **kwargs):
        began = time.time()
        try:
            return original(*args, **kwargs)
        finally:
            _stamp(f"{module_name}.{attribute}", began)

    setattr(module, attribute, timed)


def main() -> int:
    import toolkit.cli as cli
    import toolkit.cli.check as check

    for module_name, attribute in PHASES:
        _wrap(module_name, attribute)
    check_process = check._check_process

    @contextlib.contextmanager
    def timed_check(folder):
        with check_process(folder) as result:
            def wait() -> dict:
                began = time.time()
                document = result()
                _stamp("waited for the check's document", began)
                return document

            yield wait

    check._check_process = timed_check
    sys.argv = ["fabc", "reproduce", *sys.argv[1:]]
    code = cli.main()
    print(f"total {time.time() - START:.1f} s", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
