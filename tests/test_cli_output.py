"""What the commands print (issue 36, items 4, 5 and 6): their progress on and off a terminal, what they write
without being asked, the check's table, the metrics' units, counts in the singular, the benchmark's wall time,
``reproduce --out`` and a scenario's problems one per line.

The commands run as the program (``python -m toolkit.cli``) with standard input, output and error pipes (not a
terminal), as in a log or CI, except where a pseudo-terminal stands for a terminal.
"""

from __future__ import annotations

import ast
import io
import json
import os
import re
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from toolkit.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
FABC = [sys.executable, "-m", "toolkit.cli"]
CASE_A = ROOT / "toolkit" / "scenarios" / "case_a.toml"
#: A line of progress off a terminal: the time since the command started, then what it does.
PHASE = re.compile(r"^\[(\d+\.\d) s\] (.+)$")
#: What a Rich progress display draws (a bar, a spinner's last frame): never off a terminal.
DISPLAY = re.compile("[━╸╺⠋⠙⠹⠸⠼⠴⠦⠧⠇⠏]")


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    """One compile cache for the module's commands (each compiles the same closed loops)."""
    return tmp_path_factory.mktemp("cache")


def fabc(args: list[str], cwd: Path, cache: Path, **env: str) -> subprocess.CompletedProcess:
    environ = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES", "FORCE_COLOR", "TTY_COMPATIBLE")}
    return subprocess.run([*FABC, *args], cwd=cwd, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                          timeout=600, env={**environ, "FABC_CACHE_DIR": str(cache), **env})


def short(folder: Path, seconds: float = 3.0) -> Path:
    """case_a.toml with a shorter ``duration``: the same loop, fewer samples."""
    text, n = re.subn(r"(?m)^duration = .*$", f"duration = {seconds}", CASE_A.read_text(encoding="utf-8"), count=1)
    assert n == 1
    path = folder / "short.toml"
    path.write_text(text, encoding="utf-8")
    return path


def phases(stderr: str) -> list[tuple[float, str]]:
    return [(float(m[1]), m[2]) for m in map(PHASE.match, stderr.splitlines()) if m]


def assert_logged(proc: subprocess.CompletedProcess, wall_s: float, *expected: str) -> list[tuple[float, str]]:
    """Off a terminal: lines of progress on standard error, in time order, within the command's wall time, each
    ``expected`` text in one of them; never a frame of a display."""
    assert proc.returncode == 0, proc.stderr[-3000:]
    found = phases(proc.stderr)
    assert found, proc.stderr
    times = [t for t, _ in found]
    assert times == sorted(times) and times[0] >= 0 and times[-1] <= wall_s, (times, wall_s)
    for text in expected:
        assert any(text in what for _, what in found), (text, proc.stderr)
    assert not DISPLAY.search(proc.stderr), proc.stderr
    return found


def timed(args: list[str], cwd: Path, cache: Path, **env: str) -> tuple[subprocess.CompletedProcess, float]:
    began = time.monotonic()
    proc = fabc(args, cwd, cache, **env)
    return proc, time.monotonic() - began


# ------------------------------------------------------------------------------------------ 4. progress


def test_sweep_says_what_it_does_off_a_terminal(tmp_path, cache):
    proc, wall = timed(["sweep", str(short(tmp_path)), "--runs", "1", "--workers", "1", "--out", "mc"], tmp_path, cache)
    assert_logged(proc, wall, "sweep of case_a with fabc: 1 run on 1 worker", "writing mc/runs.csv")
    summary = next(line for line in proc.stderr.splitlines() if "success rate" in line)
    assert summary.startswith("1 run, success rate")  # the count in the singular (item 6c)
    assert summary.endswith("wrote mc/runs.csv and mc/summary.json")  # whole, not wrapped at 80 columns


def test_compare_says_what_it_does_off_a_terminal_on_standard_error(tmp_path, cache):
    proc, wall = timed(["compare", str(short(tmp_path)), "--controllers", "bc,fabc"], tmp_path, cache)
    found = assert_logged(proc, wall, "simulating case_a with bc", "simulating case_a with fabc")
    assert [what for _, what in found] == ["simulating case_a with bc", "simulating case_a with fabc"]
    assert not PHASE.search(proc.stdout) and "Table 3" in proc.stdout  # the tables alone on standard output


def test_tune_says_what_it_does_off_a_terminal(tmp_path, cache):
    proc, wall = timed(["tune", str(short(tmp_path, 1.0)), "--objective", "peak_wheel_rad_s", "--budget", "20",
                        "--popsize", "2", "--workers", "1", "--out", "t"], tmp_path, cache)
    assert_logged(proc, wall, "tune of case_a with fabc", "the Pareto front")
    assert "over 1 start:" in proc.stderr  # singular


def test_benchmark_says_what_it_does_and_its_whole_wall_time(tmp_path, cache):
    """The closing line's time is the command's (it said only its runs': 24 s of a 65 s command)."""
    proc, wall = timed(["benchmark", "--controllers", "bc", "--scenarios", str(short(tmp_path, 2.0)), "--no-pdf",
                        "--no-tune", "--workers", "1", "--out", "bm"], tmp_path, cache)
    assert_logged(proc, wall, "benchmark: 1 controller x 1 scenario on 1 worker", "benchmark.html")
    line = next(ln for ln in proc.stderr.splitlines() if "mean rank" in ln)
    assert line.startswith("1 controller x 1 scenario in "), line
    said = float(re.search(r" in (\d+\.\d) s ", line)[1])
    runs_s = json.loads((tmp_path / "bm" / "summary.json").read_text())["seconds"]
    # at most the wall time the test measured around the process (which adds its start and its exit), at least
    # most of it, and more than the runs alone
    assert runs_s < said <= wall and said >= 0.7 * wall, (runs_s, said, wall)
    assert f"the 1 run {runs_s:.1f} s" in line and "0 failed runs" in line


def test_progress_lines_count_long_phases_and_nothing_of_a_display():
    """The shared helper (toolkit.cli.common._work) off a terminal: a line as a phase begins, a line of its count
    when it has said nothing for LOG_EVERY_S, explicit lines; on a terminal a display, erased when the work fails."""
    from rich.console import Console

    import toolkit.cli.common as common

    out = io.StringIO()
    off = Console(file=out, force_terminal=False, width=40)  # narrower than the lines: they are never cut
    common.LOG_EVERY_S, every = 0.0, common.LOG_EVERY_S
    try:
        with common._work(off) as work:
            with work.phase("a phase with a count of runs", total=4, unit="runs") as phase:
                phase.update(2)
                phase.update(4, detail="best 1.5")
            work.phase("a phase without a count").end("that phase is done")
    finally:
        common.LOG_EVERY_S = every
    lines = [PHASE.match(line)[2] for line in out.getvalue().splitlines()]
    assert lines == ["a phase with a count of runs", "a phase with a count of runs: 2/4 runs",
                     "a phase with a count of runs: 4/4 runs, best 1.5", "a phase without a count",
                     "that phase is done"]

    quiet = io.StringIO()
    with common._work(Console(file=quiet, force_terminal=False), log=False) as work:
        work.phase("not said").end("nor this")
    assert quiet.getvalue() == ""

    shown = io.StringIO()
    terminal = Console(file=shown, force_terminal=True, width=100)
    with common._work(terminal) as work, work.phase("simulating x", total=10) as phase:
        phase.update(5)
    assert "simulating x" in shown.getvalue() and DISPLAY.search(shown.getvalue())
    assert "100 %" in shown.getvalue().rsplit("\r", 1)[-1]  # its last frame: the phase done
    erased = io.StringIO()
    with pytest.raises(ValueError), common._work(Console(file=erased, force_terminal=True, width=100)) as work:
        work.phase("failing", total=1)
        raise ValueError("no")
    # the display's last frame is erased (the cursor goes up its line and clears it): what stays after a failure is
    # the error alone; after a success the display stays
    assert erased.getvalue().endswith("\x1b[1A\x1b[2K") and not shown.getvalue().endswith("\x1b[2K")


def test_sweep_on_a_terminal_shows_a_display(tmp_path, cache):
    """Under a pseudo-terminal (a terminal, as far as the command can tell): a bar with the runs' count."""
    import fcntl
    import pty
    import select
    import struct
    import termios

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    environ = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES")}
    proc = subprocess.Popen([*FABC, "sweep", str(short(tmp_path)), "--runs", "40", "--workers", "1", "--out", "mc"],
                            cwd=tmp_path, stdin=slave, stdout=slave, stderr=slave, close_fds=True,
                            env={**environ, "FABC_CACHE_DIR": str(cache), "TERM": "xterm"})
    os.close(slave)
    shown = b""
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        ready, _, _ = select.select([master], [], [], 0.5)
        if ready:
            try:
                data = os.read(master, 65536)
            except OSError:  # the terminal's other end closed: the command ended
                break
            if not data:
                break
            shown += data
        elif proc.poll() is not None:
            break
    os.close(master)
    assert proc.wait(30) == 0, shown.decode(errors="replace")[-3000:]
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", shown.decode("utf-8", "replace"))
    assert "sweep of case_a with fabc" in text and "40/40 runs" in text and "━" in text
    assert not PHASE.search(text)  # no log lines on a terminal


# ------------------------------------------------------------------------------------------ 5. writes


PROOF = '''\
from toolkit.proof import Proof
pf = Proof("one claim")
x, y = pf.states("x y")
pf.identity("a square", (x + y)**2, x**2 + 2*x*y + y**2)
'''


def test_check_says_which_documents_it_wrote_on_standard_error(tmp_path, cache):
    proof = tmp_path / "mine.py"
    proof.write_text(PROOF)
    proc = fabc(["check", "mine.py", "--json"], tmp_path, cache)
    assert proc.returncode == 0, proc.stderr
    document = json.loads(proc.stdout)  # standard output is the JSON document alone
    assert len(document["claims"]) == 1
    assert (tmp_path / "mine.md").is_file()
    assert "wrote mine.md" in proc.stderr.splitlines()[-1]
    (tmp_path / "mine.md").unlink()
    quiet = fabc(["check", "mine.py", "--json", "--no-write"], tmp_path, cache)
    assert quiet.returncode == 0 and not (tmp_path / "mine.md").exists() and "wrote" not in quiet.stderr
    # the table's run says so too, and counts in the singular (item 6c)
    table = fabc(["check", "mine.py"], tmp_path, cache)
    assert "wrote mine.md" in table.stderr and (tmp_path / "mine.md").is_file()
    assert "1 file, 1 claim: 1 verified" in table.stdout
    assert any(what == "mine.py (1/1): 1 claim, 1 verified" for _, what in phases(table.stderr)), table.stderr


def test_an_earlier_output_is_replaced_with_a_word(tmp_path, cache):
    """fabc replaces the outputs it wrote (docs/faults.md), never a folder it did not; a replacement is announced
    before the work, naming the folder and how to keep it."""
    scenario = str(short(tmp_path))
    args = ["sweep", scenario, "--runs", "2", "--workers", "1", "--out", "runs/mc"]
    first = fabc(args, tmp_path, cache)
    assert first.returncode == 0 and "earlier output" not in first.stderr, first.stderr
    again = fabc([*args[:3], "3", *args[4:]], tmp_path, cache)
    assert again.returncode == 0, again.stderr
    note = again.stderr.splitlines()[0]
    assert note.startswith("note: runs/mc holds an earlier output") and "another --out keeps it" in note
    assert len((tmp_path / "runs" / "mc" / "runs.csv").read_text().splitlines()) == 1 + 3
    (tmp_path / "theirs").mkdir()
    (tmp_path / "theirs" / "notes.txt").write_text("mine")
    refused = fabc([*args[:-1], "theirs"], tmp_path, cache)
    assert refused.returncode == 2 and "theirs exists and was not written by fabc" in refused.stderr
    assert (tmp_path / "theirs" / "notes.txt").read_text() == "mine"


# ------------------------------------------------------------------------------------------ 6. output


LONG_IDS = '''\
from toolkit.proof import Proof
pf = Proof("long ids")
x, y = pf.states("x y")
pf.identity("a square expanded into its three terms, with the cross term doubled", (x + y)**2,
            x**2 + 2*x*y + y**2, id="a-square-expanded-into-its-three-terms-with-the-cross-term-doubled")
pf.identity("short", x*y, y*x, id="xy")
pf.sign("a sum of squares is nonnegative", x**2 + y**2, "positive semidefinite",
        id="a-sum-of-squares-is-nonnegative-whatever-the-states-are-in-r2")
'''


@pytest.mark.parametrize("columns", [70, 90, 120, 200])
def test_the_check_table_never_breaks_an_id(tmp_path, monkeypatch, capsys, columns):
    proof = tmp_path / "long_ids.py"
    proof.write_text(LONG_IDS)
    assert main(["check", str(proof), "--json", "--no-write"]) == 0
    ids = [c["id"] for c in json.loads(capsys.readouterr().out)["claims"]]
    assert max(map(len, ids)) > 60
    monkeypatch.setenv("COLUMNS", str(columns))
    assert main(["check", str(proof), "--no-write"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    for cid in ids:
        assert any(cid in line for line in lines), (cid, out)  # whole, on one line
    assert max(map(len, lines)) <= max(columns, max(map(len, ids))), out  # the console's width, not 120


def test_check_off_a_terminal_lays_its_table_out_for_120_columns(tmp_path, cache):
    proof = tmp_path / "long_ids.py"
    proof.write_text(LONG_IDS)
    proc = fabc(["check", "long_ids.py", "--no-write"], tmp_path, cache)
    assert proc.returncode == 0
    widths = {len(line) for line in proc.stdout.splitlines() if line.startswith(("┃", "│"))}
    assert widths and max(widths) <= 120


def documented_units() -> dict[str, str]:
    """Each FollowerMetrics field's unit as its description in toolkit/runs/metrics.py states it: the one group in
    parentheses that is made of units (rad, s, L, [e], with ², · and /), up to its first comma or semicolon."""
    unit = re.compile(r"^(rad|s|L|\[e\])²?([·/](rad|s|L|\[e\])²?)*$")
    tree = ast.parse((ROOT / "toolkit" / "runs" / "metrics.py").read_text(encoding="utf-8"))
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "FollowerMetrics")
    found = {}
    for field, doc in zip(cls.body, cls.body[1:], strict=False):
        if isinstance(field, ast.AnnAssign) and isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant):
            groups = re.findall(r"\(([^()]*(?:\([^()]*\)[^()]*)*)\)", doc.value.value)
            units = [g.split(",")[0].split(";")[0].strip() for g in groups]
            units = [u for u in units if unit.match(u)]
            assert len(units) == 1, (field.target.id, groups)
            found[field.target.id] = units[0]
    return found


def test_the_metrics_units_table_is_their_descriptions():
    from toolkit.runs.metrics import METRIC_UNITS, metric_unit

    assert dict(METRIC_UNITS) == documented_units()
    assert metric_unit("ise", "e_theta", "mm") == "rad²·s" and metric_unit("ise", "e_y", "mm") == "mm²·s"
    assert metric_unit("peak_abs_v", None, "m") == "m/s" and metric_unit("nonesuch") == ""


def test_compare_gives_each_metric_its_documented_unit(tmp_path, monkeypatch, capsys):
    """Every metric row of compare's table has the unit its description documents, in the scenario's length unit
    (case A's: the scenario file's ``units``)."""
    import dataclasses

    from toolkit.runs.metrics import ERROR_NAMES, FollowerMetrics

    length = tomllib.loads(CASE_A.read_text(encoding="utf-8"))["units"]
    documented = documented_units()
    assert set(documented) == {f.name for f in dataclasses.fields(FollowerMetrics)}
    scenario = short(tmp_path)
    monkeypatch.delenv("COLUMNS", raising=False)
    assert main(["compare", str(scenario), "--controllers", "bc,fabc"]) == 0
    rows = {}
    for line in capsys.readouterr().out.splitlines():
        cells = [c.strip() for c in line.strip("│ ").split("│")]
        if len(cells) == 4:  # metric, unit, BC, FABC
            rows[cells[0]] = cells[1]
    per_error = {f.name for f in dataclasses.fields(FollowerMetrics) if str(f.type).startswith("dict")}
    for name, unit in documented.items():
        for key in [f"{name} {e}" for e in ERROR_NAMES] if name in per_error else [name]:
            error = key.split()[1] if " " in key else None
            want = unit.replace("[e]", "rad" if error == "e_theta" else length).replace("L", length)
            assert rows.get(key) == want, (key, rows.get(key), want)


def test_reproduce_takes_out_and_its_old_name(tmp_path, monkeypatch, capsys):
    """``--out`` as every other command; ``--out-dir`` still works (and says it is the old name), not in --help."""
    import toolkit.cli.check as check

    parser = build_parser()
    assert parser.parse_args(["reproduce"]).out == "reports"
    assert parser.parse_args(["reproduce", "--out", "a"]).out == "a"
    assert parser.parse_args(["reproduce", "--out-dir", "b"]).out == "b"
    help_text = subprocess.run([*FABC, "reproduce", "--help"], capture_output=True, text=True).stdout
    assert "--out OUT" in help_text and "--out-dir" not in help_text

    def fake(args, stage, names, console, engines):  # what the reproduction writes, without the work
        (stage / "runs").mkdir(exist_ok=True)
        for n in names:
            (stage / n).write_text("x")
        return {"ok": True, "claims": [], "errata": []}

    monkeypatch.setattr(check, "_reproduce_into", fake)
    for option, folder in (("--out", "new"), ("--out-dir", "old")):
        assert main(["reproduce", option, str(tmp_path / folder)]) == 0
        assert (tmp_path / folder / "paper-reproduction.html").is_file()
        err = " ".join(capsys.readouterr().err.split())
        assert ("--out-dir is now --out" in err) == (option == "--out-dir")
        assert "proof check: 0 claims" in err and f"wrote {tmp_path / folder / 'paper-reproduction.html'}" in err


def test_a_scenarios_problems_are_one_per_line(tmp_path, cache):
    """Not one line with a literal \\n between them: the head, then a line per problem (the two of this file);
    a newline inside a key the file wrote is shown as an escape, on its problem's line."""
    bad = tmp_path / "bad.toml"
    bad.write_text(CASE_A.read_text(encoding="utf-8").replace('units = "mm"', 'units = "mm"\n"odd\\nkey" = 1\n'
                                                               'colour = "red"', 1))
    proc = fabc(["simulate", str(bad), "--out", "o"], tmp_path, cache)
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert lines[0] == f"error: {bad}: 2 problems in the scenario:", proc.stderr
    assert len(lines) == 3 and all(line.startswith("  - ") for line in lines[1:]), proc.stderr
    assert "\\n" not in lines[0] and any("odd\\nkey" in line for line in lines[1:]), proc.stderr
