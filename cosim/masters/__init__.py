"""The co-simulation masters: the native fmpy loop (native), its FMU banks (banks, banks3),
the coordination as an adaptation, the disturbances and the stall watch it applies, and
the SSP masters (ssp: packing, fmpy's and libcosim's loops).

    result = run_walk(scenario)                          # native (the default)
    result = run_walk(scenario, master="libcosim")       # or "fmpy-ssp": the SSP masters
"""

from __future__ import annotations


def run_walk(scenario, master: str = "native", **options):
    """One walk of a resolved scenario with a master; a WalkResult (cosim.analysis.summary).
    The options are cosim.masters.native.run_walk's (native) or
    cosim.masters.ssp.run_walk_ssp's (the SSP masters)."""
    if master == "native":
        from cosim.masters.native import run_walk as native
        return native(scenario, **options)
    from cosim.masters.ssp import MASTERS, run_walk_ssp
    if master in MASTERS:
        return run_walk_ssp(scenario, master=master, **options)
    raise ValueError(f"unknown master {master!r} (known: {', '.join(MASTERS)})")
