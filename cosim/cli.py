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
from cosim.analysis import joints, statics
from cosim.analysis.objectives import ObjectiveError, template_key
from cosim.analysis.verdict import verdict_line
from cosim.build import add_parser as add_build_parser
from cosim.masters import run_walk
from cosim.masters.ssp import COUPLINGS, MASTERS
from cosim.masters.ssp.pack import write_ssps
from cosim.output.results import new_run_dir, write_all
from cosim.plant.engines import ENGINES
from cosim.scenario.model import Scenario, ScenarioError
from cosim.scenario.named import add_parser as add_scenarios_parser
from cosim.studies.robustness.run import add_parser as add_robustness_parser
from cosim.studies.sweep.cli import add_parser as add_sweep_parser
from cosim.studies.tune.cli import add_parser as add_tune_parser
from lc_core.interface import LEGS


def cmd_walk(args):
    overrides = list(args.set or [])
    if args.duration is not None:
        overrides.append(f"sim.duration={args.duration}")
    if args.comm_step is not None:
        overrides.append(f"sim.comm_step={args.comm_step}")
    if args.engine is not None:
        overrides.append(f"sim.engine={args.engine}")
    scenario = Scenario.load(args.scenario, overrides, args.urdf)
    out = new_run_dir("walk", args.out)
    frames = []
    fps = 25
    frame_every = None
    if args.gif:
        oi = scenario.sim.output_interval
        frame_every = max(1, int(round(1.0 / (fps * oi))))
    if scenario.sim.engine != "pybullet" and (args.gif or args.gui):
        raise ScenarioError(f"{'--gif' if args.gif else '--gui'} needs sim.engine = 'pybullet' (the "
                            f"{scenario.sim.engine} plant renders no pictures)")
    master = getattr(args, "master", "native")
    coupling = getattr(args, "coupling", None)
    if coupling is not None and master == "native":
        raise ScenarioError(f"--coupling {coupling} is an SSP master's (--master fmpy-ssp); the native master "
                            "couples in its own order (gauss-seidel)")
    if master != "native":
        # the walk as an SSP (QuadrupedWalk.ssp) run by fmpy's SSP support or libcosim
        for flag, used in (("--gif", args.gif), ("--gui", args.gui), ("--backend direct", args.backend != "fmu"),
                           ("--fmi 3", getattr(args, "fmi", 2) == 3)):
            if used:
                raise ScenarioError(f"{flag} needs --master native (the SSP masters run the plant as an FMU)")
        result = run_walk(scenario, master, urdf=args.urdf, progress=not args.quiet, coupling=coupling)
    else:
        result = run_walk(scenario, backend=args.backend, progress=not args.quiet, gui=args.gui,
                          frame_every=frame_every, on_frame=frames.append, fmi=getattr(args, "fmi", 2))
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


def cmd_statics(args):
    """`cosim statics`: the static leg loads of the nominal patterns (cosim.analysis.statics);
    with --joints the joint modes' margins (cosim.analysis.joints)."""
    if args.joints:
        sc = Scenario.load(args.scenario, list(args.set or []))
        print(joints.format_report(joints.joint_report(sc), sc))
        return 0
    patterns, unknown = [], []
    for x in args.pattern or statics.PATTERNS:
        try:
            patterns.append(template_key(x))
        except ObjectiveError:
            unknown.append(x)
    if unknown:
        raise statics.StaticsError(f"--pattern {', '.join(unknown)}: unknown (known: "
                           f"{', '.join(x.replace(' ', '-') for x in statics.PATTERNS)})")
    sc = Scenario.load(args.scenario, list(args.set or []))
    robot = sc.robot_spec
    c = sc.controllers
    beta, L_str, chi = (sum(getattr(c[leg], n) for leg in LEGS) / 4 for n in ("beta", "L_str", "chi_hat"))
    com = statics.robot_com(robot)
    print(f"W = {robot.weight:.2f} N, W/4 = {robot.weight / 4:.2f} N, chi_hat = {chi:.2f} N "
          f"({chi / (robot.weight / 4):.3f} W/4); beta = {beta:.3f}, L_str = {L_str * 1000:.1f} mm; "
          f"CoM at ({com[0] * 1000:+.1f}, {com[1] * 1000:+.1f}) mm")
    print("per leg: min / mean load over the stance, min once the gate is open [N]; cut = stance fraction at "
          "which the load first falls below chi_hat with the gate open (1 = never)")

    def f(v):
        return "    -" if v is None else f"{v:5.1f}"

    for name in patterns:
        legs, dynamic = statics.stance_report(name, beta, L_str, robot, chi)
        print(f"{name} (on two feet or fewer {dynamic:.0%} of the cycle):")
        for leg in LEGS:
            r = legs[leg]
            print(f"  {leg}: {f(r['min_load_N'])} / {f(r['mean_load_N'])}, gate open "
                  f"{f(r['min_load_gate_open_N'])}; cut {r['cut']:.2f}")
    return 0


def add_statics_parser(sub):
    """Register the `statics` subcommand on the cli's subparsers."""
    s = sub.add_parser("statics", help="static leg loads of the nominal gait patterns: which stances "
                                       "the unloading rule would cut", description=statics.__doc__.split("\n\n")[0])
    s.add_argument("--scenario", type=Path, help="TOML scenario file (defaults: cosim/scenario/default_scenario.toml)")
    s.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="a scenario override, as in walk --set (beta, L_str, robot.hip_x, ...)")
    s.add_argument("--pattern", action="append", metavar="NAME",
                   help=f"a gait template (default: all): {', '.join(x.replace(' ', '-') for x in statics.PATTERNS)}")
    s.add_argument("--joints", action="store_true",
                   help="the joint modes instead: inertia over the workspace, natural frequency, damping ratio, "
                        "the largest delay the sampled PD law holds and its gain margins (cosim/analysis/joints.py)")
    s.set_defaults(func=cmd_statics)
    return s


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
    w.add_argument("--coupling", choices=COUPLINGS, default=None,
                   help="the SSP master's coupling order: jacobi (its default) or, fmpy-ssp only, gauss-seidel "
                        "(native's order: the native master's walk bit for bit)")
    w.add_argument("--engine", help=f"the plant's physics engine: {' or '.join(ENGINES)} (scenario sim.engine; "
                                    "docs/mujoco.md)")
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    w.set_defaults(func=cmd_walk)
    # sweep: a grid of walks on Dask; arguments and command in cosim/studies/sweep/cli.py
    add_sweep_parser(sub)
    # tune: an optuna study of walks on the same cluster; arguments and command in cosim/studies/tune/
    add_tune_parser(sub)
    # statics: the static leg loads of the nominal patterns (cosim/analysis/statics.py)
    add_statics_parser(sub)
    # robustness: the margins against terrain, pushes and payloads (cosim/studies/robustness/)
    add_robustness_parser(sub)
    # scenarios: the named scenarios shipped with the package (cosim/scenario/named.py)
    add_scenarios_parser(sub)
    # build: the FMUs and SSPs; arguments in cosim/build/__init__.py
    add_build_parser(sub, write_ssps)
    b = sub.add_parser("bench", help="run the benchmarks (benchmarks/run.py of a checkout; "
                                     "`cosim bench -- --help` for theirs)")
    b.add_argument("args", nargs=argparse.REMAINDER, help="arguments for benchmarks/run.py")
    b.set_defaults(func=cmd_bench)
    return ap


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ScenarioError, statics.StaticsError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
