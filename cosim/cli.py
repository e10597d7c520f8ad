"""Command line: cosim walk|sweep|tune|build|bench [...] (or python -m cosim ...)

Exit codes of walk: 0 the walk ran to the end without falling; 1 the robot fell; 2 a
controller (FMU) failed during the run; 3 invalid scenario or arguments (nothing was run);
4 the walk stalled (no progress and no transition for stall.window_s).
sweep and tune say theirs in their help; build exits 0 when every FMU was written.
"""

import argparse
import runpy
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from cosim import paths
from cosim.analysis.statics import add_parser as add_statics_parser
from cosim.analysis.verdict import verdict_line
from cosim.build import add_parser as add_build_parser
from cosim.masters.native import run_walk
from cosim.masters.ssp import MASTERS, run_walk_ssp
from cosim.output.results import new_run_dir, write_all
from cosim.robot import load_robot
from cosim.scenario.model import Scenario, ScenarioError
from cosim.scenario.named import add_parser as add_scenarios_parser
from cosim.studies.robustness.run import add_parser as add_robustness_parser
from cosim.studies.sweep import add_parser as add_sweep_parser
from cosim.studies.tune import add_parser as add_tune_parser


def cmd_walk(args):
    robot = load_robot(args.urdf)
    overrides = list(args.set or [])
    if args.duration is not None:
        overrides.append(f"sim.duration={args.duration}")
    if args.comm_step is not None:
        overrides.append(f"sim.comm_step={args.comm_step}")
    scenario = Scenario.load(args.scenario, overrides, robot.l)
    out = new_run_dir("walk", args.out)
    frames = []
    fps = 25
    frame_every = None
    if args.gif:
        oi = scenario.sim.output_interval
        frame_every = max(1, int(round(1.0 / (fps * oi))))
    master = getattr(args, "master", "native")
    if master != "native":
        # the walk as an SSP (QuadrupedWalk.ssp) run by fmpy's SSP support or libcosim
        for flag, used in (("--gif", args.gif), ("--gui", args.gui), ("--backend direct", args.backend != "fmu"),
                           ("--fmi 3", getattr(args, "fmi", 2) == 3)):
            if used:
                raise ScenarioError(f"{flag} needs --master native (the SSP masters run the plant as an FMU)")
        result = run_walk_ssp(scenario, master=master, urdf=args.urdf, progress=not args.quiet)
    else:
        result = run_walk(scenario, urdf=args.urdf, backend=args.backend, progress=not args.quiet,
                          gui=args.gui, frame_every=frame_every, on_frame=frames.append, fmi=getattr(args, "fmi", 2))
    write_all(out, result)
    if frames:
        import imageio.v2 as imageio  # imageio: only for --gif
        imageio.mimsave(out / "walk.gif", frames, duration=1.0 / fps, loop=0)
    s = result.summary
    print(f"{out}: {s['status']}; {s['duration_s']:.2f} s simulated in {s['wall_time_s']:.1f} s "
          f"(x{s['realtime_factor']:.1f} real time); distance {s['distance_m']:.3f} m, "
          f"mean speed {s['mean_speed_mps']:.3f} m/s (nominal {s['nominal_speed_mps']:.3f}); "
          f"footfall order {'-'.join(s['footfall_order'])}")
    print(verdict_line(s))
    for push in s["pushes"]:
        k = push["cycles_to_relock"]
        print(f"push at {push['time_s']:g} s, {push['impulse_Ns']:.2f} N.s: {push['pattern_before']} before, "
              + (f"locked again after {k} cycles in a {push['pattern_after']}" if k is not None
                 else "not locked again"))
    if s["fell"]:
        return 1
    if s["stalled"]:
        return 4
    return 0 if s["status"] == "ok" else 2


def cmd_bench(args):
    """benchmarks/run.py of the checkout, with the arguments after `bench`."""
    if paths.BENCHMARKS is None or not (paths.BENCHMARKS / "run.py").is_file():
        raise ScenarioError("the benchmarks live in the source checkout (benchmarks/run.py); "
                            "this installed package has none")
    sys.argv = [str(paths.BENCHMARKS / "run.py"), *args.args]
    try:
        runpy.run_path(sys.argv[0], run_name="__main__")
    except SystemExit as e:
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    return 0


def _version():
    try:
        return version("quadruped-lc-cosim")
    except PackageNotFoundError:
        return "unknown (not installed)"


def build_parser():
    ap = argparse.ArgumentParser(prog="cosim", description=__doc__.splitlines()[0])
    ap.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = ap.add_subparsers(dest="command", required=True)
    w = sub.add_parser("walk", help="co-simulate the quadruped walking (four LegController FMUs + PyBullet)")
    w.add_argument("--duration", type=float, help="simulated time [s] (scenario sim.duration)")
    w.add_argument("--comm-step", type=float, help="communication step [s] (scenario sim.comm_step)")
    w.add_argument("--scenario", help="a TOML scenario file or a named scenario (`cosim scenarios`; default: "
                                                          "cosim/scenario/default_scenario.toml)")
    w.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a scenario value: an FMU parameter name (beta, Kp[1]) or a dotted path")
    w.add_argument("--out", type=Path, help="output folder (default: a new folder under runs/)")
    w.add_argument("--gif", action="store_true", help="also write walk.gif (headless tiny renderer)")
    w.add_argument("--gui", action="store_true", help="open PyBullet's viewer (needs a display)")
    w.add_argument("--urdf", type=Path, help="robot URDF (default: urdf/quadruped.urdf)")
    w.add_argument("--backend", choices=("fmu", "direct"), default="fmu",
                   help="fmu: the four FMUs through fmpy (default); direct: the cores in-process")
    w.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="FMI version of the controller FMUs (backend fmu): 2 LegController.fmu (default), "
                        "3 LegController3.fmu through fmpy's FMI 3 API")
    w.add_argument("--master", choices=MASTERS, default="native",
                   help="native: cosim.masters.native with PyBullet in-process (default); fmpy-ssp / libcosim: "
                        "QuadrupedWalk.ssp (plant FMU + four controller FMUs) run by fmpy's SSP support or "
                        "libcosim, Jacobi coupling (docs/ssp-and-masters.md)")
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    w.set_defaults(func=cmd_walk)
    # sweep: a grid of walks on Dask; arguments and command in cosim/studies/sweep/cli.py
    add_sweep_parser(sub)
    # tune: an optuna study of walks on the same cluster; arguments and command in cosim/studies/tune/
    add_tune_parser(sub)
    # statics: the static leg loads of the nominal patterns (cosim/analysis/statics.py)
    add_statics_parser(sub)
    # robustness: the margins against terrain, pushes and payloads (cosim/robustness*.py)
    add_robustness_parser(sub)
    # scenarios: the named scenarios shipped with the package (cosim/scenario/named.py)
    add_scenarios_parser(sub)
    # build: the FMUs and SSPs; arguments in cosim/build/__init__.py
    add_build_parser(sub)
    b = sub.add_parser("bench", help="run the benchmarks (benchmarks/run.py of a checkout; "
                                     "`cosim bench -- --help` for theirs)")
    b.add_argument("args", nargs=argparse.REMAINDER, help="arguments for benchmarks/run.py")
    b.set_defaults(func=cmd_bench)
    return ap


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ScenarioError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
