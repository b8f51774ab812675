"""``python -m toolkit.cli``: the same program as ``fabc``."""

import sys

from toolkit.cli import main

sys.exit(main())
