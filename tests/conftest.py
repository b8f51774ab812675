"""Test settings: in CI (``CI`` set) hypothesis runs derandomized, so a submission's verdict does not depend on
which random examples were drawn; locally it keeps exploring new ones."""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
