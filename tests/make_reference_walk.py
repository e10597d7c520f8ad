"""Regenerate tests/data/reference_walk.json, the golden walk of test_walk.py.

    python tests/make_reference_walk.py

Only after an intended change of the model (controller, plant, robot) or of the default
scenario: speed-ups must leave the reference bit-identical
(test_walk.py::test_speed_ups_leave_the_reference_walk_unchanged).  The file holds:
- the golden walk (a 3 s walk with every value pinned) and the platform it was recorded on;
- "default_walk": the figures of the default scenario's 5 s walk, which
  test_short_walk_matches_the_recorded_default_walk holds the current code to (so a
  change of the defaults is followed by regenerating this file).
"""

import json
from pathlib import Path

HERE = Path(__file__).resolve().parent

# A fixed scenario: the default walk (the locked diagonal-sequence walk) with every controller,
# sensor and robot value pinned, so retuning the defaults does not move it.
OVERRIDES = ["sim.duration=3", "sim.warmup=0.5", "beta=0.7903378528503884", "T_sw=0.24458415364559777",
             "L_str=0.09978324290705526", "H=0.13639704849601675", "dy_AEP=-0.004483583272413608",
             "chi_hat=10", "h_tc=0.045144595297433324", "a1=0.25", "a_td=0.1", "a_m=0.26065540872968307",
             "a_d=0.613069394955231", "kappa=0.01",
             "Kp=[41.107159659511936,6.093949002181776,30.176354970758773]", "Kd=[0.056,0.04,0.035]",
             "plant.substeps=1", "plant.filter_tau=0.020543521011269675", "plant.release_floor=0.5",
             "sim.comm_step=0.001", "sim.output_interval=0.005", "sim.settle=0.5", "start.LF=0.75",
             "start.RF=0.25", "start.LH=1.0", "start.RH=0.5", "robot.hip_x=0.15530239306806054",
             "robot.hip_y=0.1635080199062427", "robot.trunk_mass=3.52", "robot.com_x=-0.004074201155016463",
             "robot.joint_damping=0.0", "robot.joint_armature=0.0"]
# the per-leg figures the reference holds (figures added to the summary later are not in it)
LEG_KEYS = ["duty_factor", "swing_duration_s", "stance_duration_s", "cycle_duration_s", "stride_length_m",
            "footprint_stride_m", "touchdowns", "cycles", "phase_offset", "phase_coherence"]
KEYS = ["distance_m", "lateral_displacement_m", "heading_change_deg", "min_trunk_height_m",
        "max_abs_roll_deg", "max_abs_pitch_deg", "fell", "status"]


def reference(backend="direct", fmu_path=None):
    from cosim.masters.native import run_walk
    from cosim.scenario.model import Scenario

    res = run_walk(Scenario.load(None, OVERRIDES), backend=backend, fmu_path=fmu_path)
    out = {k: res.summary[k] for k in KEYS}
    out["legs"] = {leg: {k: d[k] for k in LEG_KEYS} for leg, d in res.summary["legs"].items()}
    out["transitions"] = [[t, leg, kind] for t, leg, kind, *_ in res.transitions]
    out["x_final"] = float(res.records["x"][-1])
    return out


# The default scenario's short walk (test_walk.py's short_walk fixture)
DEFAULT_WALK = ["sim.duration=5", "sim.warmup=1.5"]
DEFAULT_LEG_KEYS = ["duty_factor", "phase_offset", "touchdowns"]
DEFAULT_KEYS = ["distance_m", "nominal_speed_mps", "duration_s", "heading_change_deg", "fell", "status"]


def figures(summary, transitions, keys=DEFAULT_KEYS, leg_keys=DEFAULT_LEG_KEYS):
    out = {k: summary[k] for k in keys}
    out["legs"] = {leg: {k: d[k] for k in leg_keys} for leg, d in summary["legs"].items()}
    out["n_transitions"] = len(transitions)
    return out


def default_walk(backend="direct", fmu_path=None):
    from cosim.masters.native import run_walk
    from cosim.scenario.model import Scenario

    res = run_walk(Scenario.load(None, DEFAULT_WALK), backend=backend, fmu_path=fmu_path)
    return figures(res.summary, res.transitions)


def platform_key():
    """What bit-identity across machines depends on: the interpreter, PyBullet's build and
    the CPU features that select libm's code paths (glibc picks FMA variants at run time)."""
    import platform

    import pybullet

    flags = set()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("flags"):
                flags = set(line.split(":", 1)[1].split())
                break
    except OSError:
        pass
    return {"python": platform.python_version(), "machine": platform.machine(),
            "pybullet_api": pybullet.getAPIVersion() if hasattr(pybullet, "getAPIVersion") else None,
            "cpu_features": sorted(flags & {"fma", "avx2", "avx512f", "sse4_2"})}


if __name__ == "__main__":
    path = HERE / "data" / "reference_walk.json"
    data = reference()
    data["platform"] = platform_key()
    data["default_walk"] = default_walk()
    path.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {path}")
