#!/usr/bin/env python3
"""Run the default walk with the three masters and plot their trunk trajectories.

    python docs/make_masters_plot.py [--duration 2] [--speed-duration 10]

Writes docs/masters_comparison.png and prints the agreement and speed tables of
docs/ssp-and-masters.md: the walk of --duration seconds with native, fmpy-ssp in native's
Gauss-Seidel order, fmpy-ssp (Jacobi, its own time grid and libcosim's) and libcosim, then
--repeat walks of --speed-duration seconds per master for the real-time factors (the best).
"""

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

from cosim.masters.native import ensure_fmu, run_walk  # noqa: E402
from cosim.masters.ssp import run_walk_ssp, write_ssp  # noqa: E402
from cosim.masters.ssp.fmpy_loop import fmpy_logger  # noqa: E402
from cosim.scenario.model import Scenario  # noqa: E402

RUNS = [  # label, master, coupling, time grid
    ("native (Gauss-Seidel)", "native", None, None),
    ("fmpy-ssp, Gauss-Seidel", "fmpy-ssp", "gauss-seidel", "float"),
    ("fmpy-ssp (Jacobi)", "fmpy-ssp", "jacobi", "float"),
    ("fmpy-ssp (Jacobi), libcosim's time grid", "fmpy-ssp", "jacobi", "ns"),
    ("libcosim (Jacobi)", "libcosim", None, None),
]
PAIRS = [  # (a, b, what)
    ("native (Gauss-Seidel)", "fmpy-ssp, Gauss-Seidel", "Gauss-Seidel: native vs fmpy-ssp"),
    ("fmpy-ssp (Jacobi), libcosim's time grid", "libcosim (Jacobi)", "Jacobi: fmpy-ssp vs libcosim, same time grid"),
    ("fmpy-ssp (Jacobi)", "libcosim (Jacobi)", "Jacobi: fmpy-ssp vs libcosim, each its own time grid"),
    ("native (Gauss-Seidel)", "fmpy-ssp (Jacobi)", "native (Gauss-Seidel) vs fmpy-ssp (Jacobi)"),
]


def run(label, master, coupling, grid, scenario, ssp, controller):
    if master == "native":
        r = run_walk(scenario, fmu_path=controller)
        fmpy_logger()      # the bank's fmpy logger is gone: give fmpy one that lives on
        return r
    kw = {"time_grid": grid} if master == "fmpy-ssp" else {}
    return run_walk_ssp(scenario, master, coupling=coupling, ssp_path=ssp, **kw)


def pos_diff(a, b):
    ra, rb = a.records, b.records
    n = min(len(ra), len(rb))
    return np.sqrt(sum((ra[c][:n] - rb[c][:n]) ** 2 for c in "xyz")), ra["time"][:n]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--speed-duration", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3, help="speed runs per master (the best is reported)")
    ap.add_argument("--out", type=Path, default=HERE / "masters_comparison.png")
    args = ap.parse_args(argv)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    controller = ensure_fmu()
    tmp = tempfile.mkdtemp(prefix="masters_")
    sc = Scenario.load(None, [f"sim.duration={args.duration}"])
    ssp = write_ssp(sc, tmp)
    res = {label: run(label, m, c, g, sc, ssp, controller) for label, m, c, g in RUNS}
    for label, r in res.items():
        s = r.summary
        print(f"{label}: {s['status']}, distance {s['distance_m']:.4f} m, {len(r.transitions)} transitions, "
              f"x{s['realtime_factor']:.2f} real time")

    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    styles = {"native (Gauss-Seidel)": ("C0", "-", 2.5), "fmpy-ssp, Gauss-Seidel": ("C1", "--", 1.2),
              "fmpy-ssp (Jacobi)": ("C2", "-", 2.5), "libcosim (Jacobi)": ("C3", "--", 1.2)}
    for label, (col, ls, lw) in styles.items():
        rec = res[label].records
        axes[0, 0].plot(rec["time"], rec["x"], color=col, ls=ls, lw=lw, label=label)
        axes[0, 1].plot(rec["time"], rec["z"], color=col, ls=ls, lw=lw, label=label)
        axes[1, 1].plot(rec["x"], rec["y"], color=col, ls=ls, lw=lw, label=label)
    axes[0, 0].set(xlabel="t [s]", ylabel="trunk x [m]", title="Trunk forward position")
    axes[0, 1].set(xlabel="t [s]", ylabel="trunk z [m]", title="Trunk height")
    axes[1, 1].set(xlabel="x [m]", ylabel="y [m]", title="Trunk path (top view)")
    axes[0, 0].legend(fontsize=8)
    ax = axes[1, 0]
    rows = []
    for (a, b, what), col in zip(PAIRS, ("C0", "C4", "C3", "k")):
        d, t = pos_diff(res[a], res[b])
        rows.append((what, float(d.max())))
        if d.max() > 0:
            ax.semilogy(t, np.maximum(d, 1e-12), color=col, label=f"{what}: max {d.max():.2g} m")
        else:
            ax.plot([], [], color=col, label=f"{what}: identical (0)")
    ax.set(xlabel="t [s]", ylabel="|trunk position difference| [m]", ylim=(1e-10, 1.0),
           title="Agreement (0 = bit-identical, not drawn)")
    ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(f"Default walk, {args.duration:g} s, three masters (communication step "
                 f"{sc.comm_step * 1e3:g} ms)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")

    print("\n| compared (same coupling order unless stated) | max trunk position difference |\n|---|---|")
    for what, d in rows:
        print(f"| {what} | {'0 (bit-identical)' if d == 0 else f'{d:.2g} m'} |")

    speeds = {}
    sc_long = Scenario.load(None, [f"sim.duration={args.speed_duration}"])
    ssp_long = write_ssp(sc_long, tmp)
    for label, m, c, g in RUNS:
        if g == "ns":
            continue
        speeds[label] = max((run(label, m, c, g, sc_long, ssp_long, controller).summary
                             for _ in range(args.repeat)), key=lambda s: s["realtime_factor"])
    print(f"\n| master | coupling | real-time factor, {args.duration:g} s walk | "
          f"real-time factor, {args.speed_duration:g} s walk (best of {args.repeat}) |\n|---|---|---|---|")
    for label, m, c, g in RUNS:
        if g == "ns":
            continue
        coupling = "Gauss-Seidel" if (m == "native" or c == "gauss-seidel") else "Jacobi"
        name = label.split(" (")[0].split(",")[0]
        print(f"| {name} | {coupling} | x{res[label].summary['realtime_factor']:.2f} | "
              f"x{speeds[label]['realtime_factor']:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
