"""The robot's named values (what a study can vary) and the URDF generated from them.

    from cosim.robot_model import ROBOT_PARAMETERS, generate_urdf, defaults
    urdf_text = generate_urdf({"hip_y": 0.11})     # unnamed values keep their defaults

A scenario sets them as robot.NAME (`--set robot.hip_y=0.11`); every run writes the URDF
it used into its folder (robot.urdf).  urdf/quadruped.urdf is generate_urdf() with the
defaults, regenerated with

    python -m cosim.robot_model > urdf/quadruped.urdf

(tests/test_robot_model.py checks the file equals the generator's output byte for byte).
The URDF stays the one source of truth for a run: cosim/robot.py reads segment lengths,
masses, hip positions and the foot radius back from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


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
    _p("hip_x", 0.1933, "m", 0.05, 0.40, "fore/hind hip position: hips at x = +-hip_x from the trunk centre"),
    _p("hip_y", 0.1196, "m", 0.03, 0.30, "left/right hip position: hips at y = +-hip_y"),
    _p("hip_z", -0.01, "m", -0.10, 0.10, "hip height relative to the trunk's centre plane"),
    # trunk
    _p("trunk_mass", 3.20, "kg", 0.5, 20.0, "trunk mass (body, batteries, electronics, actuators)"),
    _p("trunk_lx", 0.38, "m", 0.10, 1.00, "trunk length (x)"),
    _p("trunk_ly", 0.18, "m", 0.05, 0.60, "trunk width (y) including the two side pods"),
    _p("trunk_lz", 0.05, "m", 0.01, 0.30, "trunk height (z)"),
    _p("trunk_pod_ly", 0.03, "m", 0.001, 0.20, "width of each side pod (battery), on the trunk's outer sides"),
    _p("trunk_pod_mass_share", 0.46875, "1", 0.0, 0.95,
       "share of the trunk mass in the two side pods together (the rest is the core box); "
       "0 gives a uniform box's inertia"),
    _p("trunk_inertia_scale", 1.0, "1", 0.1, 10.0,
       "factor on the trunk's inertia tensor derived from the core box and pods"),
    _p("com_x", 0.0, "m", -0.10, 0.10, "trunk centre of mass offset from the trunk centre, x (forward)"),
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
