"""Build the three FMUs: ``python build_fmu.py [--out DIR]`` (same as ``pneumo-fmu build``)."""

import sys

from pneumo_fmu.cli import main

if __name__ == "__main__":
    sys.exit(main(["build", *sys.argv[1:]]))
