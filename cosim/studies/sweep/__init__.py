"""Parameter sweeps on Dask: python -m cosim sweep --grid NAME=SPEC [--grid ...] [...]

Each grid point (the product of the --grid specs, times --repeats) is one walk: the same
code path as `cosim walk` (the scenario loaded on the client, run_walk on a worker:
cosim.studies.cluster).  Without --scheduler the walks run on a local
distributed.LocalCluster, one single-threaded worker process per core (--workers N to
change); with --scheduler tcp://HOST:PORT on that existing cluster.

- SPEC: a list `0,0.005,0.01` or a range `start:stop:count` (both ends included, like
  numpy.linspace).
- --zip NAME=LIST (repeatable): values varied in lockstep, one more dimension after the
  grid's (the k-th walk takes the k-th value of every --zip): start phase sets, say.
- The FMU is built (ensure_fmu) once on the client; its bytes are broadcast to the
  workers, and each worker process writes and extracts it once (module-level cache
  keyed by its sha256) and reuses the extraction for all its walks.
- Results are written as each point finishes (cosim.studies.store): DIR/sweep.csv (one
  row per point) and DIR/points/<point-id>/summary.json (run_walk's full summary) +
  point.json.  A point's
  id is a short hash of its resolved scenario (defaults + scenario file + overrides +
  grid values) and its repeat index, so rerunning the same command into the same DIR
  skips the points already recorded (points recorded as "error: ..." are retried).
- A fall or a controller failure is a result (fell / status); an exception in a task,
  or a value the scenario rejects, is recorded as status "error: ..."; neither stops
  the sweep.
- Repeat r (0-based) lengthens the settling phase before t = 0 by r * SETTLE_STEP
  (sim.settle + r * 0.01 s): the controllers start from a slightly different rest
  state; everything else is the same.  Repeat 0 is the unperturbed walk.
- Plots into DIR: figures.png (one grid variable: mean speed, duty factors, phase
  offsets and heading change against it, error bars = spread over repeats),
  heatmaps.png (two grid variables: mean speed and LF-LH phase offset), and always
  phase_offsets.png (ipsilateral LF-LH, RF-RH and contralateral LF-RF, LH-RH phase
  offsets against the first grid variable).

Exit codes of the command: 0 the sweep completed and every point has a walk result
(ok, fell or controller failure); 2 it completed but some points are "error: ..."
(rejected value or failed task, see sweep.csv); 3 invalid arguments, scenario or grid,
or the scheduler cannot be reached (nothing was run); 130 interrupted (what finished is
kept: rerun the same command to resume).

The package: grid.py (the --grid specs and the points), run.py (run_sweep), store.py
(sweep.csv's rows, points/<id>/), plots.py, cli.py (the command).
"""
