"""A report's HTML to PDF, by one of two engines: Chromium's printing (headless) or WeasyPrint.

* **WeasyPrint** (a Python dependency, always there) lays out and draws everything in Python.  Its PDF has the
  print stylesheet's page numbers in the contents (``target-counter``) and bookmarks.  It is slow on figures: every
  coordinate of every SVG path (the glyphs of the figures' text, the formulas' glyphs) is parsed in Python, which is
  about 35 s of the paper's 53-page report.
* **Chromium** (``chromium``, ``chromium-browser``, ``google-chrome`` on ``PATH``; Debian's ``chromium`` package),
  printing headless with ``--print-to-pdf``: the same page size, margins, page footers and page breaks (the
  stylesheet's ``@page`` rules), clickable contents and a document outline from the headings, in about 5 s for the
  same report.  It does not support ``target-counter``, so its contents list has no page numbers.

``engine="auto"`` (the default) uses Chromium when one is found and WeasyPrint otherwise, and falls back to
WeasyPrint, saying why, if Chromium fails.  ``engine="chromium"`` fails instead of falling back.

Either engine is given only the report's self-contained HTML (every image a ``data:`` URL, no script): WeasyPrint
through a URL fetcher that accepts only ``data:`` URLs; Chromium as a file in a temporary folder, with every host
name resolving to nothing (no network), a fresh profile and a time limit (:data:`CHROMIUM_TIMEOUT_S`; its whole
process group is killed when the limit is passed or the caller is interrupted).  Scripts are not disabled: with
``scriptEnabled=false`` Chromium prints nothing, and the report has none.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from toolkit.core.errors import ToolkitRuntimeError, ToolkitValueError
from toolkit.core.workers import kill_tree, spawn, stop

__all__ = ["CHROMIUM_NAMES", "CHROMIUM_TIMEOUT_S", "PDF_ENGINES", "PdfResult", "check_engine", "find_chromium",
           "html_to_pdf", "render_pdf"]

PDF_ENGINES = ("auto", "chromium", "weasyprint")
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
CHROMIUM_TIMEOUT_S = 300.0


@dataclass(frozen=True)
class PdfResult:
    """A rendered PDF: its bytes, the engine that made it (``"chromium"`` or ``"weasyprint"``) and, when ``auto``
    fell back to WeasyPrint, why (``fallback``, one line)."""

    data: bytes
    engine: str
    fallback: str | None = None


def find_chromium() -> str | None:
    """The path of the first of :data:`CHROMIUM_NAMES` found on ``PATH``, or ``None``."""
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


def check_engine(engine: object) -> str:
    """``engine`` if it is one of :data:`PDF_ENGINES`; else ToolkitValueError naming them."""
    if engine not in PDF_ENGINES:
        raise ToolkitValueError(f"pdf engine {engine!r}: must be one of {', '.join(PDF_ENGINES)}")
    return str(engine)


def _check_pdf(data: bytes, who: str) -> bytes:
    # a PDF starts with its header and ends with the end-of-file marker (followed at most by line ends)
    if not data.startswith(b"%PDF-") or b"%%EOF" not in data[-64:]:
        raise ToolkitRuntimeError(f"{who} produced no complete PDF ({len(data)} bytes)")
    return data


def _weasyprint(html: str) -> bytes:
    import weasyprint
    from weasyprint.urls import URLFetcher

    document = weasyprint.HTML(string=html, base_url=None, url_fetcher=URLFetcher(allowed_protocols=("data",)))
    return _check_pdf(bytes(document.write_pdf() or b""), "WeasyPrint")


def _tail(text: str, lines: int = 3) -> str:
    kept = [line.strip() for line in text.splitlines() if line.strip()]
    return " | ".join(kept[-lines:]) or "no message"


def _chromium(html: str, executable: str, timeout_s: float) -> bytes:
    with tempfile.TemporaryDirectory(prefix="fabc-pdf-") as tmp:
        page, out = Path(tmp) / "report.html", Path(tmp) / "report.pdf"
        page.write_text(html, encoding="utf-8")
        command = [executable, "--headless", "--disable-gpu", "--no-first-run", "--no-default-browser-check",
                   "--disable-extensions", "--disable-background-networking", "--disable-sync",
                   "--host-resolver-rules=MAP * ~NOTFOUND",
                   f"--user-data-dir={Path(tmp) / 'profile'}", "--no-pdf-header-footer",
                   "--print-to-pdf-no-header",  # the same, for Chromium before 111 (unknown flags are ignored)
                   "--generate-pdf-document-outline", f"--print-to-pdf={out}"]
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            command.append("--no-sandbox")  # Chromium refuses to start its sandbox as root (containers, CI)
        command.append(page.as_uri())
        # a session of its own: Chromium's helper processes are killed with it, and a Ctrl-C reaches us, not them
        # (Chromium ignores SIGINT while it prints); the browser also dies if this process is killed outright.
        # Stopping it kills its whole tree and group and reads its pipes for a bounded time: a helper that left its
        # session (a crash handler) may hold them open
        try:
            process = spawn(command, new_session=True, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, errors="replace")
        except OSError as exc:
            raise ToolkitRuntimeError(f"{executable}: cannot be started: {exc}") from None
        try:
            _, stderr = process.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            stop(process)
            raise ToolkitRuntimeError(f"{executable}: printing the PDF took longer than {timeout_s:g} s") from None
        except BaseException:
            stop(process)
            raise
        kill_tree([], groups=[process.pid])  # helpers that outlive the browser process, still in its group
        if process.returncode != 0 or not out.is_file():
            raise ToolkitRuntimeError(f"{executable} exited with {process.returncode} and "
                                      f"{'no PDF' if not out.is_file() else 'a PDF'}: {_tail(stderr)}")
        return _check_pdf(out.read_bytes(), executable)


def render_pdf(html: str, engine: str = "auto", *, chromium: str | None = None,
               timeout_s: float = CHROMIUM_TIMEOUT_S) -> PdfResult:
    """The PDF of a report's HTML by ``engine`` (one of :data:`PDF_ENGINES`; see the module docstring).

    ``chromium`` is the browser's executable (default: :func:`find_chromium`).  ToolkitValueError for an unknown
    engine, or ``"chromium"`` without one; ToolkitRuntimeError when the engine used fails or makes no complete PDF.
    """
    engine = check_engine(engine)
    if not (isinstance(timeout_s, int | float) and 0 < timeout_s < float("inf")):
        raise ToolkitValueError(f"timeout_s {timeout_s!r}: must be a positive number of seconds")
    if engine == "weasyprint":
        return PdfResult(_weasyprint(html), "weasyprint")
    executable = chromium or find_chromium()
    if executable is None:
        if engine == "chromium":
            raise ToolkitValueError("pdf engine 'chromium': no Chromium found on PATH (looked for "
                                    f"{', '.join(CHROMIUM_NAMES)}); install it or use 'weasyprint'")
        return PdfResult(_weasyprint(html), "weasyprint")
    try:
        return PdfResult(_chromium(html, executable, float(timeout_s)), "chromium")
    except (ToolkitRuntimeError, OSError) as exc:
        if engine == "chromium":
            raise
        return PdfResult(_weasyprint(html), "weasyprint", fallback=f"Chromium failed ({exc}); PDF by WeasyPrint")


def html_to_pdf(html: str, engine: str = "auto", on_pdf: Callable[[PdfResult], None] | None = None) -> bytes:
    """The PDF of a report's HTML, as bytes (:func:`render_pdf`'s ``data``); ``on_pdf``, if given, is called with the
    whole :class:`PdfResult` first (which engine printed it, and any fallback)."""
    result = render_pdf(html, engine)
    if on_pdf is not None:
        on_pdf(result)
    return result.data
