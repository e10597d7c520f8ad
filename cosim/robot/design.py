"""The robot's named values (what a study can vary) and the URDF generated from them.

    from cosim.robot.design import ROBOT_PARAMETERS, generate_urdf, defaults
    urdf_text = generate_urdf({"hip_y": 0.11})     # unnamed values keep their defaults

A scenario sets them as robot.NAME (`--set robot.hip_y=0.11`); every run writes the URDF
it used into its folder (robot.urdf).  urdf/quadruped.urdf is generate_urdf() with the
defaults, regenerated with

    python -m cosim.robot > urdf/quadruped.urdf

(tests/test_robot_model.py checks the file equals the generator's output byte for byte).
The URDF stays the one source of truth for a run: cosim/plant/urdf.py reads segment lengths,
masses, hip positions and the foot radius back from it.  The generated file carries
short comments with its own numbers; the reasons behind the default values are here.

Frames (URDF/ROS): x forward, y left, z up.  The trunk link's origin is the trunk's
geometric centre; its centre of mass is offset from it by (com_x, com_y, com_z) (0 by
default).  PyBullet loads the URDF with URDF_USE_INERTIA_FROM_FILE, so the inertia tensors
written are the ones simulated: those of the solid shapes, about each link's centre of
mass.  A CoM offset moves the centre of mass as if ballast were shifted; the tensor about
it stays that of the shapes.

MASS BUDGET (default total 4.52 kg, weight 44.3 N; the controller's unloading threshold
chi_hat = 10 N is 0.90 of a quarter of the weight, the ratio at which the walk locks
(docs/studies.md); the seed's "slightly less than one fourth" was 0.97 with the earlier
3.20 kg trunk, the named scenario seed-values): trunk 3.52 kg (body, batteries,
electronics and the actuators: they sit in the trunk, so the legs are light), per leg
0.25 kg: femur 0.10 (transmission parts near the hip), tibia 0.05, metatarsus 0.04, foot
0.06 (rubber pad and its force sensor).  78 % of the mass is in the trunk, with its centre
of mass 4 mm behind the middle of the four hips (com_x): standing, each leg carries about
a quarter of the weight, and a swing leg hardly disturbs the body, so that leg loading
(f_n) reflects the body's motion, the signal the leg controllers switch on.
The distal masses are also a numerical-stability choice: the controller's PD law (eq.
4.12) is sampled at the communication step h and its torque held over the step; for a
joint-space mode of inertia I this is stable only if 2 Kd h / I + Kp h^2 / I < 4.  A
leg's lightest mode is the ankle's (metatarsus and foot swinging about the ankle).  With
Kd = 0.08 N.m.s/rad, Kp = 6 N.m/rad and h = 1 ms, a 30 g metatarsus and 20 g foot would
give Kd h / I = 1.9 at a foot depth of 0.16 m (on the edge: a 500 Hz chatter); 40 g and
60 g give Kd h / I = 1.1 at 0.13-0.16 m and <= 1.4 up to 0.18 m (stable: 2 Kd h / I +
Kp h^2 / I = 2.2-2.9).  A nearly stretched leg, hip-foot distance > ~0.19 m (knee
interior angle > ~2.55 rad), stays beyond these gains at h = 1 ms: that mode's inertia
vanishes at the stretched singularity.  Lighter distal segments (metatarsus_mass,
foot_mass) therefore need the gains or h checked.

TRUNK: a core box and two side pods (the batteries) of width trunk_pod_ly on its outer
sides, carrying trunk_pod_mass_share of the trunk mass.  The pods put mass away from the
roll axis (default: roll inertia 2.5 times that of the core box with the whole trunk
mass; a design lever, see the README: the slower the body rolls, the less the lateral
rolling locks the two legs of a side together into a pace).  Inertia about the centre:
core and pods Ixx = m (ly^2 + lz^2)/12, Iyy = m (lx^2 + lz^2)/12, Izz = m (lx^2 + ly^2)/12
about their own centres, plus m d^2 on Ixx and Izz for the pods (d their lateral offset),
all times trunk_inertia_scale.  The collision shape is one box trunk_lx x trunk_ly x
trunk_lz.

HIP SPACING: default hips at x = +-0.1553 m (fore/hind), y = +-0.1635 m (left/right),
1 cm below the trunk's centre plane, the locked walk's (a tuner study's values); the
earlier x = +-0.1933, y = +-0.1196 m were chosen by measurement (docs/walk-and-robot.md,
"Design levers"): with the lateral base narrow (y = +-0.05..0.085 m) the body's rolling locks the
two legs of each side together and the emergent gait is a pace, or the robot tips over;
with it wide on a short body (y >= +-0.095 m, x = +-0.12 m) pitching locks the fore pair
and the hind pair and it bounds.  The long, wide base keeps roll and pitch coupling
comparable.  The hips lie outside the side pods (outer face at 0.09 m), so a leg swings
beside the trunk.

LEGS: four identical tri-segmented (pantograph-like) legs LF, RF, LH, RH.  Each has hip,
knee and ankle revolute joints about the lateral axis, axis (0, -1, 0), so that a
positive joint angle q rotates a downward-hanging segment towards +x (forward).  All
segments hang straight down at q = 0: femur l1 (hip -> knee), tibia l2 (knee -> ankle),
metatarsus l3 (ankle -> foot centre), rods of fixed radii (FEMUR_RADIUS, ...) with their
centre of mass at mid-length, Ixx = Iyy = m (3 r^2 + L^2)/12, Izz = m r^2/2.  The
controller (fmu_src/lc_core/kinematics.py) uses interior angles, its frame at the hip has
x forward and y DOWN: q_hip = theta1, q_knee = theta2 - pi, q_ankle = pi - theta3 (see
cosim/plant/bullet_plant.py).  Joint limits: hip q in [-1.2, 1.2]; knee q in [0.4 - pi, -0.1] (theta2
in [0.4, pi - 0.1]: the knee never reaches or passes straight, it bends "forward"); ankle
q in [0.1, pi - 0.4] (theta3 in [0.4, pi - 0.1]: zig-zag leg).  Effort joint_effort (a
small servo; the plant clips commanded torques to it, PyBullet's TORQUE_CONTROL would
not), velocity 30 rad/s (informative).  Joint damping joint_damping (default 0: the PD
law of the controller is the only joint impedance), no joint friction.

FOOT: a rubber pad, a sphere of radius foot_radius on its own link XX_foot, attached to
the end of the metatarsus by a fixed joint XX_foot_joint whose origin gives l3; I = 2 m
r^2 / 5.  The foot link's frame is the sphere's centre, the point the controller's
kinematics calls "the foot".  Only the feet and the trunk need to touch the ground; the
segments have collision shapes too, so that a fallen robot rests on its knees instead of
sinking (their contacts are not counted as foot force).  The metatarsus collision rod
ends METATARSUS_PAD_GAP (5 mm) above the pad: only the foot pad, whose load the force
sensor measures, touches the ground, even with the pad sunk a few mm into the floor and
the metatarsus far from vertical.

CONTACT of the rubber pad (PyBullet reads lateral_friction, spinning_friction,
rolling_friction, restitution, stiffness and damping from the link's <contact>):
lateral friction 0.9, rubber on a floor (PyBullet multiplies it with the ground's, 1.0 in
the plant).  Spinning and rolling friction 0: a rounded pad's rolling resistance and
drilling torque are negligible next to the leg torques, and the ankle turns the pad
during stance anyway, so they would only add a parasitic torque; PyBullet adds one solver
row per contact for spinning and two for rolling friction, so leaving them out makes the
plant ~1/3 faster.  Restitution 0: the pad does not bounce.  Stiffness 5000 N/m, damping
100 N.s/m: a compliant pad, not a rigid impact; the generated comment gives the sink
depth, natural frequency and damping ratio these give with the robot's mass.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from cosim.paths import DEFAULT_URDF
from cosim.robot.urdf_writer import METATARSUS_PAD_GAP, trunk_inertia, urdf_text  # noqa: F401  (trunk_inertia: the URDF names it)


@dataclass(frozen=True)
class RobotParameter:
    """One named robot value: default, SI unit, meaning and valid closed range [lo, hi]."""
    name: str
    default: float
    unit: str
    description: str
    lo: float
    hi: float


def _p(name, default, unit, lo, hi, description):
    return RobotParameter(name, float(default), unit, description, float(lo), float(hi))


ROBOT_PARAMETERS = (
    # hips: symmetric, (+-hip_x, +-hip_y, hip_z) in the trunk frame (x forward, y left, z up)
    _p("hip_x", 0.15530239306806054, "m", 0.05, 0.40,
       "fore/hind hip position: hips at x = +-hip_x from the trunk centre"),
    _p("hip_y", 0.1635080199062427, "m", 0.03, 0.30, "left/right hip position: hips at y = +-hip_y"),
    _p("hip_z", -0.01, "m", -0.10, 0.10, "hip height relative to the trunk's centre plane"),
    # trunk
    _p("trunk_mass", 3.52, "kg", 0.5, 20.0, "trunk mass (body, batteries, electronics, actuators)"),
    _p("trunk_lx", 0.38, "m", 0.10, 1.00, "trunk length (x)"),
    _p("trunk_ly", 0.18, "m", 0.05, 0.60, "trunk width (y) including the two side pods"),
    _p("trunk_lz", 0.05, "m", 0.01, 0.30, "trunk height (z)"),
    _p("trunk_pod_ly", 0.03, "m", 0.001, 0.20, "width of each side pod (battery), on the trunk's outer sides"),
    _p("trunk_pod_mass_share", 0.46875, "1", 0.0, 0.95,
       "share of the trunk mass in the two side pods together (the rest is the core box); "
       "0 gives a uniform box's inertia"),
    _p("trunk_inertia_scale", 1.0, "1", 0.1, 10.0,
       "factor on the trunk's inertia tensor derived from the core box and pods"),
    _p("com_x", -0.004074201155016463, "m", -0.10, 0.10,
       "trunk centre of mass offset from the trunk centre, x (forward)"),
    _p("com_y", 0.0, "m", -0.05, 0.05, "trunk centre of mass offset, y (left)"),
    _p("com_z", 0.0, "m", -0.05, 0.05, "trunk centre of mass offset, z (up)"),
    # legs (four identical)
    _p("femur_mass", 0.10, "kg", 0.005, 2.0, "femur mass (hip -> knee; transmission parts near the hip)"),
    _p("tibia_mass", 0.05, "kg", 0.005, 2.0, "tibia mass (knee -> ankle)"),
    _p("metatarsus_mass", 0.04, "kg", 0.005, 2.0, "metatarsus mass (ankle -> foot)"),
    _p("foot_mass", 0.06, "kg", 0.005, 2.0, "foot mass (rubber pad and its force sensor)"),
    _p("l1", 0.07, "m", 0.02, 0.30, "femur length, hip -> knee"),
    _p("l2", 0.08, "m", 0.02, 0.30, "tibia length, knee -> ankle"),
    _p("l3", 0.05, "m", 0.02, 0.30, "metatarsus length, ankle -> foot (pad sphere) centre"),
    # foot pad contact (PyBullet reads these from the foot link's <contact>)
    _p("foot_radius", 0.01, "m", 0.002, 0.05, "foot pad sphere radius"),
    _p("foot_lateral_friction", 0.9, "1", 0.0, 3.0,
       "foot pad friction coefficient (PyBullet multiplies it with the floor's, 1.0)"),
    _p("foot_spinning_friction", 0.0, "m", 0.0, 0.01, "foot pad spinning (drilling) friction coefficient"),
    _p("foot_rolling_friction", 0.0, "m", 0.0, 0.01, "foot pad rolling friction coefficient"),
    _p("foot_restitution", 0.0, "1", 0.0, 1.0, "foot pad restitution"),
    _p("foot_contact_stiffness", 5000.0, "N/m", 100.0, 1.0e6, "foot pad contact stiffness"),
    _p("foot_contact_damping", 100.0, "N.s/m", 1.0, 1.0e5, "foot pad contact damping"),
    # joints
    _p("joint_effort", 5.0, "N.m", 0.1, 100.0, "torque limit of every joint (the plant clips commanded torques)"),
    _p("joint_damping", 0.0, "N.m.s/rad", 0.0, 1.0, "passive viscous damping of every joint"),
)

PARAMETERS_BY_NAME = {p.name: p for p in ROBOT_PARAMETERS}


class RobotValueError(ValueError):
    """A robot value is unknown, not a number or out of its range; the message names it."""


def defaults() -> dict:
    """{name: default} of all robot values, in ROBOT_PARAMETERS order."""
    return {p.name: p.default for p in ROBOT_PARAMETERS}


def _as_dict(values):
    """{name: value} from a dict, a dataclass (the scenario's robot section) or None."""
    if values is None:
        return {}
    if dataclasses.is_dataclass(values) and not isinstance(values, type):
        return dataclasses.asdict(values)
    return dict(values)


def robot_problems(values=None) -> list:
    """Every problem of these robot values ({name: number}, or the scenario's robot section),
    each naming the value as robot.NAME: unknown names, values that are not finite numbers
    or lie outside [lo, hi], and values that contradict each other.  [] if they are usable."""
    problems = []
    v = defaults()
    for name, x in _as_dict(values).items():
        if name not in PARAMETERS_BY_NAME:
            problems.append(f"unknown robot value robot.{name}; known: {', '.join(v)}")
            continue
        p = PARAMETERS_BY_NAME[name]
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            problems.append(f"robot.{name} = {x!r} is not a finite number [{p.unit}]")
        elif not p.lo <= x <= p.hi:
            problems.append(f"robot.{name} = {x!r} {p.unit} is outside its range "
                            f"[{p.lo:g}, {p.hi:g}] {p.unit} ({p.description})")
        else:
            v[name] = float(x)
    if v["trunk_ly"] - 2.0 * v["trunk_pod_ly"] < 0.001:
        problems.append(f"robot.trunk_pod_ly = {v['trunk_pod_ly']:g} m: two pods leave no core "
                        f"in robot.trunk_ly = {v['trunk_ly']:g} m")
    for axis, size in (("x", "trunk_lx"), ("y", "trunk_ly"), ("z", "trunk_lz")):
        if abs(v[f"com_{axis}"]) > v[size] / 2.0:
            problems.append(f"robot.com_{axis} = {v[f'com_{axis}']:g} m lies outside the trunk "
                            f"(robot.{size} = {v[size]:g} m)")
    if v["l3"] < v["foot_radius"] + METATARSUS_PAD_GAP + 0.005:
        problems.append(f"robot.l3 = {v['l3']:g} m is too short for robot.foot_radius = "
                        f"{v['foot_radius']:g} m (needs l3 >= foot_radius + 0.01 m)")
    return problems


def robot_values(values=None) -> dict:
    """All robot values, defaults updated with `values` ({name: number}, or the scenario's
    robot section), checked: RobotValueError lists robot_problems(values), if any."""
    problems = robot_problems(values)
    if problems:
        raise RobotValueError("; ".join(problems))
    return {**defaults(), **{k: float(x) for k, x in _as_dict(values).items()}}


def non_defaults(values=None) -> dict:
    """{name: value} of the values that differ from their defaults."""
    return {k: x for k, x in robot_values(values).items() if x != PARAMETERS_BY_NAME[k].default}


def urdf_for(values=None, urdf=None) -> Path:
    """The URDF file a run simulates.

    urdf given (--urdf FILE, an explicit override): that file; the robot values must then
    be the defaults, else RobotValueError names the conflict.  Otherwise the URDF generated
    from the values: urdf/quadruped.urdf for the defaults (it is generate_urdf(), see
    tests/test_robot_model.py), else a file named by its content's hash in a cache folder
    under the temporary directory (written atomically: parallel runs may share it)."""
    changed = non_defaults(values)
    if urdf is not None:
        if changed:
            listed = ", ".join(f"robot.{k} = {x:g}" for k, x in changed.items())
            raise RobotValueError(f"--urdf {urdf} and {listed} conflict: an explicit URDF fixes the robot; "
                                  f"set robot values without --urdf, or edit the URDF")
        return Path(urdf)
    if not changed:
        return DEFAULT_URDF
    text = generate_urdf(changed)
    folder = Path(tempfile.gettempdir()) / "cosim-robots"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"quadruped-{hashlib.sha256(text.encode()).hexdigest()[:20]}.urdf"
    if not path.is_file() or path.read_text() != text:
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".urdf.tmp")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    return path


def generate_urdf(values: dict | None = None) -> str:
    """The quadruped's URDF text for the robot values (defaults for any not given)."""
    return urdf_text(robot_values(values), ROBOT_PARAMETERS)


def main(argv=None):
    """python -m cosim.robot [NAME=VALUE ...]: print the URDF (defaults, or these values)."""
    values = {}
    for arg in (sys.argv[1:] if argv is None else argv):
        name, sep, text = arg.partition("=")
        if not sep:
            raise SystemExit(f"usage: python -m cosim.robot [NAME=VALUE ...]; got {arg!r}")
        try:
            values[name.removeprefix("robot.")] = float(text)
        except ValueError:
            raise SystemExit(f"robot.{name}: {text!r} is not a number") from None
    try:
        sys.stdout.write(generate_urdf(values))
    except RobotValueError as e:
        raise SystemExit(str(e)) from None


if __name__ == "__main__":
    main()
