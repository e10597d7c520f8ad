"""Building the project's FMUs and SSPs: `cosim build [--fmi 2|3] [--plant] [--coordination] [--ssp]
[--out DIR]` (or `python build_fmu.py ...` in a checkout).

    cosim build [--out DIR]            # LegController.fmu
    cosim build --fmi 3                # LegController3.fmu instead (FMI 3.0; cosim/build/fmi3.py)
    cosim build --plant [--out DIR]    # and QuadrupedPlant.fmu (the PyBullet plant)
    cosim build --plant --engine mujoco   # and QuadrupedPlantMuJoCo.fmu (the same adapter on MuJoCo)
    cosim build --coordination         # and Coordination.fmu (the legs' ascending coordination)
    cosim build --ssp [--out DIR]      # all three, QuadrupedWalk.ssp and QuadrupedWalkCoordinated.ssp

The default folder is fmus/ of a checkout, else the user's cache folder (cosim.paths).
fmus.py holds the FMU builder (and the loader's compilation), which builds what each model
folder's fmu_src/<Model>/build.py declares; fmi3.py the FMI 3.0 route; ssp.py the SSP writer
(the SSV values come from cosim.masters.ssp.pack, which places the robot in the plant).
"""

import sys
from pathlib import Path

from cosim import paths
from cosim.build.ensure import build_in_fresh_process, ensure, ensure_coordination_fmu, ensure_fmu  # noqa: F401
from cosim.build.fmus import (  # noqa: F401
    COORDINATION_IDENTIFIER,
    GUID_PLACEHOLDER,
    LICENSING,
    LINUX_BINARY,
    MODEL_IDENTIFIER,
    MODEL_IDENTIFIER3,
    PLANT_IDENTIFIER,
    PLANT_IDENTIFIERS,
    PLANT_MUJOCO_IDENTIFIER,
    PYTHONFMU_VERSION,
    RUNTIME_FILE,
    build,
    build_controller3,
    build_coordination,
    build_fmu,
    build_plant,
    compile_loader,
    plant_identifier,
    python_runtime,
    remember_python,
    source_files,
)
from cosim.build.ssp import COORDINATED_SSP_NAME, SSP_NAME, pack_ssp  # noqa: F401


def add_arguments(ap):
    ap.add_argument("--out", type=Path, default=None, help=f"output folder (default: {paths.fmu_dir()})")
    ap.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                    help="FMI version of the leg controller: 2 (default) LegController.fmu, 3 LegController3.fmu")
    ap.add_argument("--plant", action="store_true", help="also build the plant FMU: QuadrupedPlant.fmu (PyBullet), "
                    "with --engine mujoco QuadrupedPlantMuJoCo.fmu")
    ap.add_argument("--engine", choices=tuple(PLANT_IDENTIFIERS), default="pybullet",
                    help="the physics engine of the plant FMU --plant builds (default pybullet)")
    ap.add_argument("--coordination", action="store_true",
                    help="also build Coordination.fmu (the legs' coordination; the default walk's swing inhibition)")
    ap.add_argument("--ssp", action="store_true",
                    help="build the FMUs, QuadrupedWalk.ssp (the default scenario's legs and plant, uncoupled) and "
                         "QuadrupedWalkCoordinated.ssp (the same with Coordination.fmu: the default walk with its "
                         "swing inhibition)")
    ap.add_argument("--cross-check", type=Path, default=None, metavar="DIR",
                    help="also write the FMUs in the FMI Cross-Check layout under DIR (fmus/2.0/cs/linux64/..., the "
                         "FMI 3.0 controller under fmus/3.0, fmpy's results under results/), validated with "
                         "fmpy.cross_check (cosim/build/cross_check.py)")
    ap.add_argument("--remember-python", action="store_true",
                    help="also write this python's path into ~/.config/quadruped-fmu/python ($XDG_CONFIG_HOME), "
                         "where the FMUs' loader looks in a host without Python (a local choice of this machine's "
                         "user, not in any FMU)")
    return ap


def run(args, write_ssps=None) -> int:
    """`cosim build`: the FMUs, and with --ssp the SSPs that write_ssps(out, controller,
    plant, coordination) packs (the masters' packing, cosim.masters.ssp.pack.write_ssps,
    handed in by the command line: the builders never import the simulator)."""
    out = Path(args.out) if args.out is not None else paths.fmu_dir()
    if args.ssp and write_ssps is None:
        print("cosim build: --ssp needs the simulator: run it as `cosim build --ssp`", file=sys.stderr)
        return 3
    engine = getattr(args, "engine", "pybullet")
    if args.ssp and engine != "pybullet":
        print(f"cosim build: --ssp packs the default scenario's plant (PyBullet); --engine {engine} builds its "
              "plant FMU with --plant, and `cosim walk --engine mujoco --master fmpy-ssp` packs it", file=sys.stderr)
        return 3
    if getattr(args, "fmi", 2) == 3 and args.ssp:
        print("cosim build: --ssp holds the FMI 2.0 FMUs; build them without --fmi 3", file=sys.stderr)
        return 3
    path = (build_controller3 if getattr(args, "fmi", 2) == 3 else build)(out)
    print(f"wrote {path}")
    if getattr(args, "remember_python", False):
        print(f"wrote {remember_python()}")
    if getattr(args, "cross_check", None) is not None:
        from . import cross_check
        for d in cross_check.write_tree(args.cross_check):
            print(f"wrote {d}")
        problems = cross_check.validate(args.cross_check)[2]
        for problem in problems:
            print(f"cosim build --cross-check: {problem}", file=sys.stderr)
        if problems:
            return 1
    coordination = None
    if args.coordination or args.ssp:
        coordination = build_coordination(out)
        print(f"wrote {coordination}")
    if args.plant or args.ssp:
        plant = build_plant(out, engine)
        print(f"wrote {plant}")
        if args.ssp:
            for ssp in write_ssps(out, path, plant, coordination):
                print(f"wrote {ssp}")
    return 0


def add_parser(sub, write_ssps):
    """Register the `build` subcommand on the cli's subparsers (write_ssps: see run)."""
    b = sub.add_parser("build", help="build the FMUs (and the SSPs) into a folder",
                       description=__doc__.split("\n\n")[0])
    add_arguments(b)
    b.set_defaults(func=lambda args: run(args, write_ssps))
    return b


def main(argv=None, write_ssps=None) -> int:
    """`python build_fmu.py ...` (write_ssps: see run; without it, --ssp is refused)."""
    import argparse

    ap = add_arguments(argparse.ArgumentParser(prog="build_fmu.py", description=__doc__.split("\n\n")[0]))
    return run(ap.parse_args(argv), write_ssps)
