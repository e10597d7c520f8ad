"""The robot: its named design values, the URDF written from them, and the URDF read back.

    spec = load_robot()                        # urdf/quadruped.urdf, or load_robot(path)
    text = generate_urdf({"hip_y": 0.11})      # the URDF of other design values

The reader lives in cosim.plant.urdf (QuadrupedPlant.fmu bundles it); this package gives
it the project's default file.
"""

from __future__ import annotations

from pathlib import Path

from cosim.paths import DEFAULT_URDF
from cosim.plant import urdf as _urdf
from cosim.plant.urdf import (
    JOINT_KINDS,
    LEGS,
    JointLimit,
    RobotError,
    RobotSpec,
    controller_to_joint,
    general_fk,
    joint_to_controller,
    torque_to_joint,
)
from cosim.robot.design import (
    PARAMETERS_BY_NAME,
    ROBOT_PARAMETERS,
    RobotParameter,
    RobotValueError,
    defaults,
    generate_urdf,
    non_defaults,
    robot_problems,
    robot_values,
    urdf_for,
)


def load_robot(path: str | Path | None = None) -> RobotSpec:
    """The robot of a URDF file (default: the project's, urdf/quadruped.urdf)."""
    return _urdf.load_robot(DEFAULT_URDF if path is None else path)


__all__ = [
    "DEFAULT_URDF", "JOINT_KINDS", "LEGS", "JointLimit", "RobotError", "RobotSpec", "controller_to_joint",
    "general_fk", "joint_to_controller", "torque_to_joint", "load_robot", "PARAMETERS_BY_NAME",
    "ROBOT_PARAMETERS", "RobotParameter", "RobotValueError", "defaults", "generate_urdf", "non_defaults",
    "robot_problems", "robot_values", "urdf_for",
]
