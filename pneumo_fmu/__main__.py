"""``python -m pneumo_fmu``: the ``pneumo-fmu`` command, for a Python without its script."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
