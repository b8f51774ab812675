"""``python -m toolkit.cli``: the same program as ``fabc``."""

import sys

from toolkit.cli import main

if __name__ == "__main__":
    sys.exit(main())
