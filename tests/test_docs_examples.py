"""The documentation's examples are tests (issue 36, item 8): every fenced shell block of README.md and docs/ runs,
in the order written, in a fresh folder per page, against the installed package; where the text says what a
command prints, the output is compared.

The conventions (docs/index.md, "The examples are tests", states them for the writer):

* A fenced block with the language ``bash``, ``sh``, ``shell`` or ``console`` is a shell example. Every fenced block
  names its language, so that no example escapes by being unlabelled.
* The blocks of one page run in one fresh, empty temporary folder, in order, each by ``bash -e -o pipefail`` with
  the environment of the tests as if it were activated (``PATH`` starts with its ``bin/``; ``VIRTUAL_ENV`` set),
  ``FABC_CACHE_DIR`` in a temporary folder of the test session and ``MPLBACKEND=Agg``. A ``console`` block's
  commands are its lines starting with ``$ `` (with their ``\\`` continuation lines); its other lines are what they
  print, compared by the ``output: contains`` rule.
* Markers are HTML comments alone on a line, before the fenced block they apply to (blank lines between allowed):

  - ``<!-- file: NAME -->``: the reader is told to save the next block as ``NAME``; the test writes it into the
    page's folder when it reaches it. A name written by more than one page has one text everywhere.
  - ``<!-- output -->`` before a ``text`` block that directly follows a shell block: that block's standard output,
    whitespace runs collapsed to one space, equals the text block's. ``<!-- output: contains -->``: each non-blank
    line of the text block (whitespace collapsed) occurs in what the shell block printed on its standard output and
    error (whitespace collapsed): for output laid out by Rich for the terminal's width.
  - ``<!-- examples: skip — REASON -->`` before a shell block: not run, for REASON (required); each such block is a
    skipped test here, so that ``-ra`` lists it with its reason.
  - ``<!-- examples: needs PROGRAM ... -->`` before a shell block: it needs those programs on ``PATH``; without
    them the rest of the page is skipped outside CI and fails in CI (``tests/needs.py``), where ``.ci/run``
    installs them.
* The install: a command line ``python3 -m venv .venv && .venv/bin/pip install ... && REST`` (the README's two
  commands) is the install, which ``.ci/run`` performs; the test runs only REST. A page whose blocks name
  ``.venv/`` gets ``.venv`` in its folder as a link to the environment the tests run in.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from needs import require

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
SHELL = frozenset({"bash", "sh", "shell", "console"})
TIMEOUT_S = 900  # one block; the heaviest (the README's fabc reproduce) takes about a minute on 2 cores

_FENCE = re.compile(r"^(?P<fence>`{3,}|~{3,})\s*(?P<lang>[^\s`{]*)")
_MARKER = re.compile(r"^<!--\s*(?P<kind>file|output|examples)\b\s*(?::\s*(?P<arg>.*?))?\s*-->\s*$")
_SKIP = re.compile(r"^skip\s*(?:[—–:-]+\s*(?P<reason>.*))?$")
_NEEDS = re.compile(r"^needs\s+(?P<programs>.+)$")
_INSTALL = re.compile(r"^python3 -m venv \.venv && \.venv/bin/pip install [^&]*(?:&& (?P<rest>.*))?$")


@dataclass
class Block:
    page: Path
    number: int  # 1-based among the page's fenced blocks
    line: int  # of the opening fence
    lang: str
    text: str
    file: str | None = None
    output: str | None = None  # None, "exact" or "contains": this text block is a shell block's output
    skip: str | None = None  # the reason
    needs: tuple[str, ...] = ()
    expected: list[tuple[str, str]] = field(default_factory=list)  # (rule, text) of the output blocks after it

    @property
    def where(self) -> str:
        return f"{self.page.relative_to(ROOT)}, block {self.number} (line {self.line})"

    @property
    def shell(self) -> bool:
        return self.lang in SHELL


def parse(page: Path) -> tuple[list[Block], list[str]]:
    """The page's fenced blocks with their markers applied, and every misuse of the conventions found."""
    lines = page.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    errors: list[str] = []
    pending: list[tuple[int, str, str]] = []  # (line, kind, argument) of markers waiting for their block
    rel = page.relative_to(ROOT)
    i = 0
    while i < len(lines):
        line = lines[i]
        fence = _FENCE.match(line)
        if fence:
            close = fence["fence"][0] * len(fence["fence"])
            j = i + 1
            while j < len(lines) and not lines[j].startswith(close):
                j += 1
            if j == len(lines):
                errors.append(f"{rel}:{i + 1}: a fenced block is never closed")
            block = Block(page, len(blocks) + 1, i + 1, fence["lang"].lower(), "\n".join(lines[i + 1:j]))
            if not block.lang:
                errors.append(f"{block.where}: a fenced block names no language (```bash, ```text, ```python ...)")
            for at, kind, arg in pending:
                _apply(block, at, kind, arg, blocks, errors)
            pending = []
            blocks.append(block)
            i = j + 1
            continue
        marker = _MARKER.match(line.strip())
        if marker:
            pending.append((i + 1, marker["kind"], (marker["arg"] or "").strip()))
        elif line.strip() and pending:
            errors.append(f"{rel}:{pending[0][0]}: a marker must come just before its fenced block")
            pending = []
        i += 1
    if pending:
        errors.append(f"{rel}:{pending[0][0]}: a marker with no fenced block after it")
    return blocks, errors


def _apply(block: Block, at: int, kind: str, arg: str, before: list[Block], errors: list[str]) -> None:
    where = f"{block.page.relative_to(ROOT)}:{at}"
    if kind == "file":
        if not arg or arg.startswith("/") or ".." in Path(arg).parts:
            errors.append(f"{where}: <!-- file: NAME --> needs a relative NAME inside the page's folder, not {arg!r}")
        block.file = arg
    elif kind == "output":
        rule = {"": "exact", "contains": "contains"}.get(arg)
        previous = before[-1] if before else None
        if rule is None:
            errors.append(f"{where}: <!-- output --> or <!-- output: contains -->, not {arg!r}")
        elif block.lang != "text":
            errors.append(f"{where}: an output marker goes before a ```text block, not ```{block.lang}")
        elif previous is None or not previous.shell or previous.skip is not None:
            errors.append(f"{where}: an output block must directly follow a shell block that runs")
        else:
            block.output = rule
            previous.expected.append((rule, block.text))
    else:
        skip, needs = _SKIP.match(arg), _NEEDS.match(arg)
        if not (skip or needs):
            errors.append(f"{where}: unknown marker <!-- examples: {arg} -->")
        elif not block.shell:
            errors.append(f"{where}: <!-- examples: {arg.split()[0]} ... --> goes before a shell block")
        elif skip:
            reason = (skip["reason"] or "").strip()
            if not reason:
                errors.append(f"{where}: a skipped block needs its reason: <!-- examples: skip — REASON -->")
            block.skip = reason or "(no reason given)"
        else:
            block.needs = tuple(needs["programs"].split())


PARSED = {page: parse(page) for page in PAGES}


def _rel(page: Path) -> str:
    return str(page.relative_to(ROOT))


def _to_run(page: Path) -> list[Block]:
    return [b for b in PARSED[page][0] if b.shell and b.skip is None]


def _skipped() -> list[Block]:
    return [b for page in PAGES for b in PARSED[page][0] if b.skip is not None]


# --------------------------------------------------------------------------------------------------
# The conventions are kept
# --------------------------------------------------------------------------------------------------


def test_the_pages_keep_the_conventions():
    errors = [e for page in PAGES for e in PARSED[page][1]]
    assert not errors, "the examples' conventions (docs/index.md, 'The examples are tests'):\n" + "\n".join(errors)
    assert sum(len(_to_run(p)) for p in PAGES) >= 15, "the pages should have their shell examples"


def test_a_file_name_has_one_text_everywhere():
    texts: dict[str, dict[str, str]] = {}
    for page in PAGES:
        for b in PARSED[page][0]:
            if b.file:
                texts.setdefault(b.file, {})[b.where] = b.text
    differ = {name: sorted(by) for name, by in texts.items() if len(set(by.values())) > 1}
    assert not differ, f"one file name, several texts: {differ}"
    assert {"tracker.py", "rk4_unicycle.py", "rk4_scenario.toml"} <= set(texts)


def test_the_readmes_test_command_is_the_one_ci_runs():
    """.ci/run runs the README's test command ("keep the two identical"): the same line, character for character."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    command = next(x for x in readme if x.startswith("python3 -m venv .venv") and "pytest" in x)
    assert command in (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()


def test_every_skipped_block_has_its_reason_and_they_are_counted():
    skipped = _skipped()
    listing = "\n".join(f"  {b.where}: {_normal(b.text.splitlines()[0])!r}: {b.skip}" for b in skipped)
    ran = sum(len(_to_run(p)) for p in PAGES)
    print(f"\nshell blocks: {ran} run, {len(skipped)} skipped:\n{listing}")
    assert all(b.skip and b.skip != "(no reason given)" for b in skipped), listing


@pytest.mark.parametrize("block", _skipped(), ids=lambda b: f"{_rel(b.page)}:{b.line}")
def test_a_skipped_block(block):
    """One skipped test per block not run, so that pytest's summary (-ra) lists each with its reason."""
    assert block.skip
    pytest.skip(f"{block.where}, {_normal(block.text.splitlines()[0])!r}: {block.skip}")


# --------------------------------------------------------------------------------------------------
# The examples run
# --------------------------------------------------------------------------------------------------


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fabc-cache")


def _environment(cache: Path) -> dict[str, str]:
    bin_dir = Path(sys.executable).parent
    if not (bin_dir / "fabc").exists():
        pytest.fail(f"no fabc beside {sys.executable}: run the tests in the environment the package is installed in")
    env = {k: v for k, v in os.environ.items() if k not in {"PYTHONPATH", "PYTHONHOME"}}
    env.update(PATH=f"{bin_dir}{os.pathsep}{env.get('PATH', '')}", VIRTUAL_ENV=sys.prefix,
               FABC_CACHE_DIR=str(cache), MPLBACKEND="Agg")
    return env


def _commands(block: Block) -> tuple[str, list[tuple[str, str]]]:
    """The script to run and the expected outputs: a console block's prompts and printed lines are split, and the
    install of an install line is dropped (the install rule)."""
    expected = list(block.expected)
    lines = block.text.splitlines()
    if block.lang == "console":
        commands, printed, continued = [], [], False
        for line in lines:
            if line.startswith("$ ") or continued:
                commands.append(line[2:] if line.startswith("$ ") and not continued else line)
                continued = line.endswith("\\")
            elif line.strip():
                printed.append(line)
        lines = commands
        if printed:
            expected.append(("contains", "\n".join(printed)))
    script = []
    for line in lines:
        install = _INSTALL.match(line)
        if install:
            if not install["rest"]:
                pytest.fail(f"{block.where}: an install with nothing after it: mark the block skipped, with a reason")
            line = install["rest"]
        script.append(line)
    return "\n".join(script) + "\n", expected


def _normal(text: str) -> str:
    return " ".join(text.split())


def _tail(text: str, lines: int = 40) -> str:
    return "\n".join(text.rstrip().splitlines()[-lines:])


@pytest.mark.parametrize("page", [p for p in PAGES if _to_run(p)], ids=_rel)
def test_the_pages_shell_examples_run_in_order(page, tmp_path, cache_dir):
    blocks, errors = PARSED[page]
    assert not errors, "\n".join(errors)
    env = _environment(cache_dir)
    folder = tmp_path / "work"
    folder.mkdir()
    if any(".venv/" in b.text for b in _to_run(page)):
        (folder / ".venv").symlink_to(sys.prefix, target_is_directory=True)
    timings = []
    for block in blocks:
        if block.file:
            target = folder / block.file
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(block.text + "\n", encoding="utf-8")
        if not block.shell or block.skip is not None:
            continue
        for program in block.needs:
            require(shutil.which(program), f"{program} (for {block.where})")
        script, expected = _commands(block)
        start = time.monotonic()
        try:
            proc = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", script], cwd=folder, env=env,
                                  capture_output=True, text=True, timeout=TIMEOUT_S, stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired as exc:
            pytest.fail(f"{block.where} did not end within {TIMEOUT_S} s:\n{script}\n{_tail(str(exc.stdout or ''))}")
        timings.append((time.monotonic() - start, block.where))
        shown = (f"{block.where}:\n{script}--- exit code {proc.returncode}; standard output (its end):\n"
                 f"{_tail(proc.stdout)}\n--- standard error (its end):\n{_tail(proc.stderr)}")
        assert proc.returncode == 0, f"an example failed: {shown}"
        for rule, text in expected:
            if rule == "exact":
                assert _normal(proc.stdout) == _normal(text), (
                    f"the page says it prints {text!r}; it printed otherwise: {shown}")
            else:
                printed = _normal(proc.stdout + "\n" + proc.stderr)
                missing = [x for x in text.splitlines() if x.strip() and _normal(x) not in printed]
                assert not missing, f"the page says it prints {missing}; not found in: {shown}"
    assert timings, f"{_rel(page)}: no block ran"
    print("\n".join(f"{seconds:6.1f} s  {where}" for seconds, where in timings))
