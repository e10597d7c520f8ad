"""Studies of many walks on a Dask cluster: sweeps, the tuner and the robustness margins."""
