"""What a test needs from the system (a browser, poppler, WeasyPrint's libraries): skipped without it outside CI,
failed in CI, where ``.ci/run`` installs it.  Shared by the report, PDF and animation tests."""

from __future__ import annotations

import os

import pytest

IN_CI = bool(os.environ.get("CI"))


def require(available: object, what: str) -> None:
    """Skip without ``what`` outside CI; fail in CI, where it must be installed."""
    if available:
        return
    if IN_CI:
        pytest.fail(f"{what} is required in CI but is not installed")
    pytest.skip(f"{what} is not installed (and CI is not set)")
