"""How Coordination.fmu is built (cosim/build/fmus.py reads FMUS): the adapter
coordination_fmu.py over the bundled lc_core.coordination."""

from cosim.build.fmus import Fmu

FMUS = [Fmu("coordination_fmu.py")]
