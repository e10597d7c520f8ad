#!/usr/bin/env python3
"""Build the FMUs and SSPs from a checkout: `python build_fmu.py [--plant] [--coordination]
[--ssp] [--out DIR]`, the same as `cosim build ...` (the builders are cosim/build/)."""

import sys

from cosim.cli import main

if __name__ == "__main__":
    sys.exit(main(["build", *sys.argv[1:]]))
