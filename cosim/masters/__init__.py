"""The co-simulation masters: the native fmpy loop (native), its FMU banks (banks, banks3),
the disturbances it applies, and the SSP masters (ssp: packing, fmpy's and libcosim's loops)."""
