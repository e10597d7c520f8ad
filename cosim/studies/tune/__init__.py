"""Tuning on Dask: python -m cosim tune --study DIR --param NAME=SPEC [...] [--objective NAME]

An optuna study (TPE sampler, SQLite storage DIR/study.db) over named scenario values,
each trial one walk (or, with --start-sets N, N walks from the first N start phase sets of
scenario.START_SETS in the order scenario.TUNE_START_ORDER, recorded in study.toml as
start_order, scored together: the basin of the pattern): the same code path as `cosim sweep`
(the scenario loaded on the client, cosim.studies.cluster.run_point on a worker with the
worker's cached FMU extraction), on the same cluster (a LocalCluster of one
single-threaded worker process per core by default, --workers N, or --scheduler
tcp://HOST:PORT).

- NAME is a scenario value as in `walk --set`: an FMU parameter name (beta, T_sw, Kp[1])
  or a dotted path (plant.filter_tau, sim.comm_step, robot.hip_y where the scenario has
  it).  SPEC: `lo:hi` (uniform), `lo:hi:log` (log-uniform; lo > 0), or a list `1,2,4`
  (categorical).  A range over a value whose default is an integer (plant.substeps) is
  an integer range.  --set NAME=VALUE fixes a value, --scenario FILE and --duration set
  the base scenario.
- The objective (--objective, cosim/analysis/objectives.py): `fidelity` (default; 0 = every
  gait target met, 7 = a fall) or `pattern=NAME` (distance to a gait template +
  fidelity).  Each trial's per-target shortfalls are its user attrs shortfall_<target>;
  with --start-sets N the objective is the mean over the N walks plus same_pattern, each
  walk's value in trials.csv's start_values and its summary in trials/<n>/start-<k>/.
- Parallelism: ask/tell on the client, one trial per worker in flight, each told as it
  finishes; the next trial is asked with the results told so far (TPE with the
  constant liar for the ones in flight).  The sampler is seeded with --seed + the number
  of trials already in the study, so a study is reproducible given the same seed and the
  same completion order (with one worker it is; with several the order of the finishes,
  and so the trials asked after the first ones, can differ from run to run).
- DIR/study.toml: the study's inputs (--param, --set, --objective, --trials, --seed,
  --duration, --scenario), written at its first run; `cosim tune --study DIR` alone then
  reruns or resumes it with them (a study is one command), --trials N grows it.
- Resuming: the study (DIR/study.db) keeps every trial; rerunning the command runs
  trials until the study holds --trials finished ones (a larger --trials grows it).  The
  search space, objective and base scenario (scenario file text, --set, --duration) are
  stored as study user attrs; a resume with different ones is an error (start another
  DIR).  Trials cut off by an interrupt (or left running by a killed run) and trials
  whose task failed are marked failed and do not count; a rerun evaluates their values
  again first.  Trials whose values the scenario rejects are failed and count.
- Outputs in DIR, rewritten as trials finish: study.db, trials.csv (one row per trial:
  params, objective, shortfalls, the main figures), trials/<number>/summary.json,
  best.toml (the best trial's full scenario: `cosim walk --scenario DIR/best.toml`), and
  at the end history.png (optimization history), importance.png (parameter importance,
  once >= 2 trials completed with more than one distinct value) and hildebrand.png
  (cosim.output.plots.hildebrand_plot of the trials, where that function exists).

Exit codes: 0 the study holds --trials finished trials and none errored now; 2 some
trials errored now (the scenario rejected the values, or the task failed: trials.csv
says which); 3 invalid arguments, scenario, search space, or a mismatch with the stored study
(nothing was run); 130 interrupted (rerun the same command to resume).

The package: problem.py (the search space, objective and base scenario: Problem), study.py
(the optuna study and its storage), run.py (run_tune: the client's ask/tell loop on Dask),
store.py (trials.csv, best.toml, each walk's figures), plots.py, cli.py (the command, study.toml).
`--starts N` is the deprecated spelling of `--start-sets N` (the sweep's); study.toml keeps
the key `starts`.
"""
