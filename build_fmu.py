#!/usr/bin/env python3
"""Build the FMUs and SSPs from a checkout: `python build_fmu.py [--plant] [--coordination]
[--ssp] [--out DIR]`, the same as `cosim build ...` (the builders are cosim/build/)."""

import sys

from cosim.build import main


def write_ssps(*args):
    """--ssp: the masters' packing (it imports the simulator, which the builders never do)."""
    from cosim.masters.ssp.pack import write_ssps as write
    return write(*args)


if __name__ == "__main__":
    sys.exit(main(write_ssps=write_ssps))
