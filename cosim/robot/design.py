"""The robot's named values (what a study can vary) and the URDF generated from them.

    from cosim.robot.design import ROBOT_PARAMETERS, generate_urdf, defaults
    urdf_text = generate_urdf({"hip_y": 0.11})     # unnamed values keep their defaults

A scenario sets them as robot.NAME (`--set robot.hip_y=0.11`); urdf/quadruped.urdf is
generate_urdf() of the defaults (`python -m cosim.robot > urdf/quadruped.urdf`, checked byte
for byte by tests/test_robot_model.py), other values give a generated, content-hashed file
(urdf_for).  Why the defaults are what they are:
docs/walk-and-robot.md, "The reasons for the default robot".
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import sys
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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


def _p(name: str, default: float, unit: str, lo: float, hi: float, description: str) -> RobotParameter:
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
    _p("joint_armature", 0.0, "kg.m^2", 0.0, 0.1,
       "reflected rotor inertia of every joint's actuator (gear ratio^2 x rotor inertia), added to the "
       "inertia of the joint's child segment about the joint axis"),
)

PARAMETERS_BY_NAME = {p.name: p for p in ROBOT_PARAMETERS}


class RobotValueError(ValueError):
    """A robot value is unknown, not a number or out of its range; the message names it."""


def defaults() -> dict[str, float]:
    """{name: default} of all robot values, in ROBOT_PARAMETERS order."""
    return {p.name: p.default for p in ROBOT_PARAMETERS}


def _as_dict(values: Any) -> dict[str, Any]:
    """{name: value} from a dict, a dataclass (the scenario's robot section) or None."""
    if values is None:
        return {}
    if dataclasses.is_dataclass(values) and not isinstance(values, type):
        return dataclasses.asdict(values)
    return dict(values)


def robot_problems(values: Mapping[str, Any] | Any | None = None) -> list[str]:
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


def robot_values(values: Mapping[str, Any] | Any | None = None) -> dict[str, float]:
    """All robot values, defaults updated with `values` ({name: number}, or the scenario's
    robot section), checked: RobotValueError lists robot_problems(values), if any."""
    problems = robot_problems(values)
    if problems:
        raise RobotValueError("; ".join(problems))
    return {**defaults(), **{k: float(x) for k, x in _as_dict(values).items()}}


def non_defaults(values: Mapping[str, Any] | Any | None = None) -> dict[str, float]:
    """{name: value} of the values that differ from their defaults."""
    return {k: x for k, x in robot_values(values).items() if x != PARAMETERS_BY_NAME[k].default}


def urdf_for(values: Mapping[str, Any] | Any | None = None, urdf: str | Path | None = None) -> Path:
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


def generate_urdf(values: Mapping[str, Any] | None = None) -> str:
    """The quadruped's URDF text for the robot values (defaults for any not given)."""
    return urdf_text(robot_values(values), ROBOT_PARAMETERS)


def main(argv: list[str] | None = None) -> None:
    """python -m cosim.robot [NAME=VALUE ...]: print the URDF (defaults, or these values)."""
    values: dict[str, float] = {}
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
