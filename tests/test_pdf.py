"""toolkit.report.pdf: the choice of engine, Chromium's failures (each a clear error, or with ``auto`` a stated
fallback to WeasyPrint), its time limit and clean-up, and the two engines printing the same small page.

The fake browsers are shell scripts that behave as a broken Chromium would (exit with an error, exit 0 without a
PDF, write a truncated PDF, hang); the real ones are Debian's ``chromium`` and WeasyPrint, read back by poppler.
"""

from __future__ import annotations

import os
import re
import shutil
import stat
import subprocess
import time
from pathlib import Path

import pytest
from needs import require as _require

from toolkit.core.errors import ToolkitRuntimeError, ToolkitValueError
from toolkit.report import pdf
from toolkit.report.pdf import PDF_ENGINES, check_engine, find_chromium, html_to_pdf, render_pdf

POPPLER = shutil.which("pdftotext") and shutil.which("pdfinfo")
PAGE = ("<!doctype html><html><head><meta charset='utf-8'><title>A small page</title>"
        "<style>@page { size: A4; margin: 20mm; } h2 { break-before: page; }</style></head><body>"
        "<h1>First heading</h1><p>Peak wheel speed 14.4 rad/s.</p><h2>Second chapter</h2><p>e_x settles.</p>"
        "</body></html>")


def _fake(tmp_path: Path, body: str) -> str:
    """An executable shell script standing in for Chromium; it sees the same arguments."""
    path = tmp_path / "fake-chromium"
    path.write_text("#!/bin/sh\n" + body + "\n", encoding="utf-8")
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return str(path)


# the fake's --print-to-pdf=PATH argument, found among "$@"
_OUT = 'for a in "$@"; do case "$a" in --print-to-pdf=*) out="${a#--print-to-pdf=}";; esac; done'


def test_unknown_engine_is_an_error_naming_the_allowed_ones():
    for bad in ("chrome", "", None, 3):
        with pytest.raises(ToolkitValueError, match=r"pdf engine .*must be one of auto, chromium, weasyprint"):
            render_pdf(PAGE, bad)  # type: ignore[arg-type]
    assert [check_engine(e) for e in PDF_ENGINES] == list(PDF_ENGINES)


@pytest.mark.parametrize("timeout", [0, -1.0, float("nan"), float("inf"), "5"])
def test_bad_timeout_is_an_error(timeout):
    with pytest.raises(ToolkitValueError, match="timeout_s"):
        render_pdf(PAGE, "chromium", chromium="/bin/true", timeout_s=timeout)


def test_chromium_engine_without_a_chromium_says_so(monkeypatch):
    monkeypatch.setattr(pdf.shutil, "which", lambda name: None)
    assert find_chromium() is None
    with pytest.raises(ToolkitValueError, match=r"no Chromium found on PATH .*chromium-browser.*'weasyprint'"):
        render_pdf(PAGE, "chromium")


def test_find_chromium_takes_the_first_name_on_path(monkeypatch):
    found = {"google-chrome": "/opt/g/google-chrome", "chromium-browser": "/usr/bin/chromium-browser"}
    monkeypatch.setattr(pdf.shutil, "which", found.get)
    assert find_chromium() == "/usr/bin/chromium-browser"


@pytest.mark.parametrize(("body", "message"), [
    ("echo 'the GPU process died' >&2; exit 3", r"exited with 3 and no PDF: the GPU process died"),
    ("echo 'ok' >&2; exit 0", r"exited with 0 and no PDF: ok"),
    (_OUT + '; printf "%%PDF-1.4 truncated" > "$out"; exit 0', r"produced no complete PDF \(18 bytes\)"),
])
def test_a_failing_chromium_is_an_error_or_a_stated_fallback(tmp_path, body, message):
    fake = _fake(tmp_path, body)
    with pytest.raises(ToolkitRuntimeError, match=message):
        render_pdf(PAGE, "chromium", chromium=fake)
    weasy = pytest.importorskip("weasyprint")
    assert weasy  # the fallback needs it
    result = render_pdf(PAGE, "auto", chromium=fake)
    assert result.engine == "weasyprint" and result.data.startswith(b"%PDF-")
    assert re.fullmatch(r"Chromium failed \(.*" + message + r".*\); PDF by WeasyPrint", result.fallback)


def test_a_chromium_that_cannot_start_is_an_error(tmp_path):
    path = tmp_path / "not-executable"
    path.write_text("#!/bin/sh\n", encoding="utf-8")
    with pytest.raises(ToolkitRuntimeError, match="cannot be started"):
        render_pdf(PAGE, "chromium", chromium=str(path))


def test_a_hanging_chromium_is_killed_with_its_children_at_the_time_limit(tmp_path):
    marker = tmp_path / "child.pid"
    # the fake leaves a child of its own running, as Chromium's helper processes are; the PID appears whole (a
    # rename), since the redirection creates the file before echo writes to it
    fake = _fake(tmp_path, f"sleep 600 & echo $! > {marker}.part; mv {marker}.part {marker}; sleep 600")
    began = time.monotonic()
    with pytest.raises(ToolkitRuntimeError, match=r"took longer than 1 s"):
        render_pdf(PAGE, "chromium", chromium=fake, timeout_s=1)
    assert time.monotonic() - began < 30
    child = int(marker.read_text())
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and _alive(child):
        time.sleep(0.05)
    assert not _alive(child), "the helper process outlived the time limit"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie (killed, not yet reaped by init) is not running
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ", 1)[1][0] != "Z"
    except (FileNotFoundError, IndexError):
        return False


def test_the_fake_chromium_gets_the_page_and_no_network(tmp_path):
    seen = tmp_path / "args.txt"
    # a well-behaved fake: records its arguments and the page, writes a minimal complete PDF
    fake = _fake(tmp_path, _OUT + f'; for a in "$@"; do echo "$a"; done > {seen}; '
                 'for a in "$@"; do case "$a" in file://*) cp "${a#file://}" ' + f'{tmp_path}/page.html;; esac; done; '
                 'printf "%%PDF-1.4\\n%%%%EOF\\n" > "$out"')
    result = render_pdf(PAGE, "chromium", chromium=fake)
    assert (result.engine, result.fallback, result.data) == ("chromium", None, b"%PDF-1.4\n%%EOF\n")
    args = seen.read_text().splitlines()
    assert "--headless" in args and "--host-resolver-rules=MAP * ~NOTFOUND" in args
    assert any(a.startswith("--user-data-dir=") for a in args)
    assert (tmp_path / "page.html").read_text(encoding="utf-8") == PAGE
    assert ("--no-sandbox" in args) == (os.geteuid() == 0)


def _pdf_text(data: bytes, tmp_path: Path, name: str) -> tuple[str, str]:
    path = tmp_path / name
    path.write_bytes(data)
    text = subprocess.run(["pdftotext", str(path), "-"], capture_output=True, text=True, check=True, timeout=60)
    info = subprocess.run(["pdfinfo", str(path)], capture_output=True, text=True, check=True, timeout=60)
    return text.stdout, info.stdout


def test_both_engines_print_the_same_page(tmp_path):
    _require(find_chromium(), "chromium (apt-get install chromium)")
    _require(POPPLER, "poppler-utils (apt-get install poppler-utils)")
    results = {e: render_pdf(PAGE, e) for e in ("chromium", "weasyprint")}
    auto = render_pdf(PAGE)
    assert auto.engine == "chromium" and auto.fallback is None
    for engine, result in results.items():
        assert result.engine == engine and result.fallback is None
        text, info = _pdf_text(result.data, tmp_path, f"{engine}.pdf")
        words = text.split()
        for phrase in ("First heading", "Peak wheel speed 14.4 rad/s.", "Second chapter", "e_x settles."):
            assert phrase in " ".join(words), (engine, text)
        assert re.search(r"^Pages:\s+2$", info, re.MULTILINE), (engine, info)  # the page break of the CSS
        assert re.search(r"^Title:\s+A small page$", info, re.MULTILINE), (engine, info)
        assert re.search(r"^Page size:.*\(A4\)$", info, re.MULTILINE), (engine, info)
    assert html_to_pdf(PAGE, "weasyprint").startswith(b"%PDF-")


def test_an_interrupt_while_chromium_prints_kills_it_and_its_children(tmp_path, monkeypatch):
    marker = tmp_path / "child.pid"
    fake = _fake(tmp_path, f"sleep 600 & echo $! > {marker}.part; mv {marker}.part {marker}; sleep 600")
    real_communicate = subprocess.Popen.communicate

    def interrupted(self, *args, **kwargs):
        if kwargs.get("timeout") is None:  # the reaping call after the kill
            return real_communicate(self, *args, **kwargs)
        deadline = time.monotonic() + 10
        while not marker.exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        raise KeyboardInterrupt  # as Ctrl-C would, while waiting for the browser

    monkeypatch.setattr(subprocess.Popen, "communicate", interrupted)
    with pytest.raises(KeyboardInterrupt):
        render_pdf(PAGE, "auto", chromium=fake)  # no fallback on an interrupt either
    child = int(marker.read_text())
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and _alive(child):
        time.sleep(0.05)
    assert not _alive(child), "the helper process outlived the interrupt"
