"""The benchmark harness (benchmarks/run.py and its bench_*.py parts): a smoke test of --quick, and the determinism of
the configuration it measures.  No assertion here is about speed.

(That the fmu and direct backends give bit-identical records is tests/test_walk.py's
test_fmu_and_direct_backends_give_identical_walks; not repeated here.)
"""

import importlib
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.masters.native import run_walk
from cosim.scenario.model import Scenario
from lc_core.interface import LEGS

ROOT = Path(__file__).resolve().parents[1]
RUN = ROOT / "benchmarks" / "run.py"
REQUIRED = ("fmu_over_direct", "fmu_over_physics", "realtime_factor_fmu", "fmu_micro_us",
            "physics_floor_over_bare_step", "core_us_per_step")


def bench(part):
    """benchmarks/bench_<part>.py, imported as run.py imports it (benchmarks/ on sys.path)."""
    if str(RUN.parent) not in sys.path:
        sys.path.insert(0, str(RUN.parent))
    return importlib.import_module(f"bench_{part}")


def scenario(*overrides):
    # the default scenario, 2 s; no warm-up, so that every leg has a duty factor in 2 s
    return Scenario.load(None, ["sim.duration=2", "sim.warmup=0", *overrides])


def figures(res):
    s = res.summary
    return {"status": s["status"], "distance_m": s["distance_m"], "lateral_m": s["lateral_displacement_m"],
            "heading_deg": s["heading_change_deg"], "duty": {leg: s["legs"][leg]["duty_factor"] for leg in LEGS},
            "touchdowns": {leg: s["legs"][leg]["touchdowns"] for leg in LEGS},
            "transitions": res.transitions}


# the script as the README gives it, and through the console command (runpy, from elsewhere)
COMMANDS = {"script": [str(RUN)], "cosim bench": ["-m", "cosim", "bench", "--"]}


@pytest.mark.parametrize("command", COMMANDS)
def test_quick_benchmark_writes_the_required_figures(command, fmu_path, tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run([sys.executable, *COMMANDS[command], "--quick", "--json", str(out), "--fmu", str(fmu_path)],
                          capture_output=True, text=True, timeout=300, cwd=str(tmp_path))
    assert proc.returncode == 0, proc.stderr[-3000:]
    r = json.loads(out.read_text())
    for key in REQUIRED:
        v = r[key]
        assert isinstance(v, (int, float)) and math.isfinite(v) and v > 0, (key, v)
    assert "peak_rss_mb_60s" not in r          # full run only
    assert r["mode"] == "quick"
    assert r["variants"]["physics floor (replay)"]["identical_to_walk"] is True
    assert r["variants"]["physics bare step"]["identical_to_walk"] is True
    assert "masters" not in r and "realtime_factor_libcosim" not in r   # full run (or --masters S) only
    assert set(r["comm_steps"]) == {"0.5 ms", "1 ms", "2 ms"}
    assert "fmu / direct" in proc.stdout and "targets:" in proc.stdout


def test_measured_configuration_is_deterministic(fmu_path, tmp_path):
    """The walk's summary figures (distance, duty factors, transitions) of a 2 s walk at the
    default scenario are identical between two runs in the same process, and with what the
    harness changes: a shared FMU extraction and its timing input_hook, the default values
    set explicitly (1 ms comm step, 1 substep), and recording only at the ends."""
    import fmpy

    b = bench("walks")
    sc = scenario()
    first = run_walk(sc, fmu_path=fmu_path)
    assert first.summary["status"] == "ok" and not first.summary["fell"]
    assert first.summary["distance_m"] > 0
    assert all(first.summary["legs"][leg]["duty_factor"] is not None for leg in LEGS)
    ref = figures(first)

    again = run_walk(sc, fmu_path=fmu_path)
    assert figures(again) == ref

    unzipdir = fmpy.extract(str(fmu_path), str(tmp_path / "x"))
    hook = b.LoopClock(sc)
    harness = run_walk(sc, fmu_path=fmu_path, unzipdir=unzipdir, input_hook=hook)
    assert hook.complete
    assert figures(harness) == ref
    assert (harness.records == first.records).all()

    explicit = run_walk(scenario("sim.comm_step=0.001", "plant.substeps=1"), fmu_path=fmu_path, unzipdir=unzipdir)
    assert figures(explicit) == ref

    # records at t = 0 and 2 s only (the harness's "no recording" variant): the dynamics and
    # the end-point figures must not change (min/max over the records naturally do)
    sparse = run_walk(scenario("sim.output_interval=2.0"), fmu_path=fmu_path, unzipdir=unzipdir)
    assert len(sparse.records) == 2
    assert figures(sparse) == ref


def test_physics_floor_replays_the_walk_exactly():
    """The floor the ratios use: the plant alone, driven by the walk's recorded torques,
    follows the walk's trunk trajectory bit for bit (so it has the walk's contacts)."""
    b = bench("physics")
    sc = Scenario.load(None, ["sim.duration=0.5"])
    rec, ref = b.record_walk(sc)
    out, traj = b.floor_run(sc, rec, "replay")
    assert out["steps"] == 500 and out["loop_s"] > 0
    assert b.replay_matches(traj, ref.records)
    _, hold = b.floor_run(sc, rec, "hold")
    assert not b.replay_matches(hold, ref.records)   # the check can fail
    bare = b.bare_run(sc, rec)     # the torques and stepSimulation alone: the same motion
    assert bare["steps"] == 500 and bare["final_position"] == tuple(traj[-1]) != tuple(hold[-1])


@pytest.mark.parametrize("func, expected", [
    (("~", 0, "<built-in method pybullet.stepSimulation>"), "physics"),
    (("~", 0, "<built-in method pybullet.getJointStates>"), "sensor reads"),
    (("/x/site-packages/fmpy/fmi1.py", 356, "_call"), "FMI host side"),
    (("/x/extracted/resources/leg_controller_fmu.py", 200, "set_real"), "FMI slave side"),
    (("/x/extracted/resources/_LegController_fmu_base.py", 409, "set_real"), "FMI slave side"),
    (("/x/extracted/resources/lc_core/controller.py", 161, "step"), "controller code"),
    (("/x/checkout/cosim/masters/native.py", 71, "run_walk"), "master loop + recording"),
    (("/x/checkout/cosim/plant/bullet_plant.py", 356, "step"), "physics"),
    (("/x/checkout/cosim/plant/bullet_plant.py", 386, "read_legs"), "sensor reads"),
])
def test_profile_categories(func, expected):
    assert bench("profile").classify(func) == expected
