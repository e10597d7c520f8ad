"""The robot's geometry read from its URDF, and the URDF <-> controller joint mapping.

    spec = load_robot(path)        # a RobotSpec: spec.l (l1, l2, l3) [m], masses, hips, foot, limits
    q = controller_to_joint((th1, th2, th3))

The URDF is the one source of truth for a run's robot (cosim.robot writes the project's);
load_robot checks the naming and geometry conventions the plant's joint mapping relies on
(docs/walk-and-robot.md, "The URDF's conventions").
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

# The legs as in lc_core.interface, repeated here only because this module is also bundled
# in QuadrupedPlant.fmu, where lc_core exists under a private name (checked by a test).
LEGS = ("LF", "RF", "LH", "RH")
JOINT_KINDS = ("hip", "knee", "ankle")
SEGMENTS = ("femur", "tibia", "metatarsus")
TRUNK_LINK = "trunk"
JOINT_AXIS = (0.0, -1.0, 0.0)

_TOL = 1e-12


class RobotError(ValueError):
    """The URDF does not follow the conventions the co-simulation relies on."""


@dataclass(frozen=True)
class JointLimit:
    """Limits of one joint in URDF convention: position [rad], effort [N.m], velocity [rad/s]."""
    lower: float
    upper: float
    effort: float
    velocity: float


@dataclass(frozen=True)
class RobotSpec:
    """Geometry and masses of the quadruped, as read from its URDF."""
    urdf: Path
    name: str
    legs: tuple                     # ("LF", "RF", "LH", "RH")
    l: tuple                        # (l1, l2, l3) [m]: femur, tibia, metatarsus
    total_mass: float               # [kg], sum over all links
    trunk_mass: float               # [kg]
    leg_mass: float                 # [kg], one leg (femur + tibia + metatarsus + foot)
    foot_radius: float              # [m]
    trunk_size: tuple               # (lx, ly, lz) [m] of the trunk's box (collision)
    trunk_com: tuple                # (x, y, z) [m] of the trunk's centre of mass in its frame
    hip_positions: Mapping = field(hash=False)   # leg -> (x, y, z) [m], hip joint in the trunk frame
    joint_names: Mapping = field(hash=False)     # leg -> (hip, knee, ankle) joint names
    link_names: Mapping = field(hash=False)      # leg -> (femur, tibia, metatarsus, foot) link names
    limits: Mapping = field(hash=False)          # kind ("hip", "knee", "ankle") -> JointLimit
    link_masses: Mapping = field(hash=False)     # link name -> mass [kg]
    joint_damping: float = 0.0                   # [N.m.s/rad], the same for every joint
    foot_contact: Mapping = field(hash=False, default_factory=lambda: MappingProxyType({}))
    # <contact> values of the foot links (lateral_friction, stiffness, damping, ...)

    @property
    def weight(self) -> float:
        """Total weight m g [N] with g = 9.81 m/s^2."""
        return self.total_mass * 9.81

    @property
    def effort_limits(self) -> tuple[float, ...]:
        """(hip, knee, ankle) effort limits [N.m]."""
        return tuple(self.limits[k].effort for k in JOINT_KINDS)


def _floats(text: str | None, n: int, what: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in str(text).split())     # (None: "None", not a number)
    except ValueError:
        raise RobotError(f"{what}: cannot read {text!r} as {n} numbers") from None
    if len(vals) != n:
        raise RobotError(f"{what}: expected {n} numbers, got {text!r}")
    return vals


def _origin(elem: ET.Element, what: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    o = elem.find("origin")
    if o is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    return (_floats(o.get("xyz", "0 0 0"), 3, f"{what} origin xyz"),
            _floats(o.get("rpy", "0 0 0"), 3, f"{what} origin rpy"))


def _mass(link: ET.Element) -> float:
    inertial = link.find("inertial")
    mass = None if inertial is None else inertial.find("mass")
    if mass is None:
        return 0.0
    return float(mass.get("value"))  # type: ignore[arg-type]  # (no value: a TypeError)


@dataclass
class _Leg:
    """One leg as read from the URDF (the values load_robot checks to be the same on every leg)."""
    hip: tuple
    lengths: tuple
    joint_names: tuple
    link_names: tuple
    foot_radius: float
    contact: dict
    mass: float


class _Reader:
    """The URDF's links and joints by name, and the checks of the naming convention."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.root = ET.parse(self.path).getroot()
        self.links = {ln.get("name"): ln for ln in self.root.findall("link")}
        self.joints = {jn.get("name"): jn for jn in self.root.findall("joint")}
        if TRUNK_LINK not in self.links:
            raise RobotError(f"{self.path}: no link named {TRUNK_LINK!r}")

    def joint(self, name: str, jtype: str, parent: str, child: str) -> ET.Element:
        """The joint `name`, checked to be of type jtype and to connect parent -> child."""
        path, j = self.path, self.joints.get(name)
        if j is None:
            raise RobotError(f"{path}: no joint named {name!r}")
        if j.get("type") != jtype:
            raise RobotError(f"{path}: joint {name} is {j.get('type')!r}, expected {jtype!r}")
        p, c = j.find("parent").get("link"), j.find("child").get("link")  # type: ignore[union-attr]
        if (p, c) != (parent, child):
            raise RobotError(f"{path}: joint {name} connects {p} -> {c}, expected {parent} -> {child}")
        if child not in self.links:
            raise RobotError(f"{path}: link {child!r} is missing")
        return j

    def revolute(self, name: str, parent: str, child: str, kind: str, limits: dict,
                 dampings: dict) -> tuple[float, ...]:
        """A leg's revolute joint: its axis, origin and limits checked (the limits the same as
        the other legs' of that kind, collected in limits), its damping into dampings; its xyz."""
        path, j = self.path, self.joint(name, "revolute", parent, child)
        axis = j.find("axis")
        ax = _floats(axis.get("xyz"), 3, f"joint {name} axis") if axis is not None else (1.0, 0.0, 0.0)
        if any(abs(a - b) > _TOL for a, b in zip(ax, JOINT_AXIS)):
            raise RobotError(f"{path}: joint {name} axis {ax}, expected {JOINT_AXIS}")
        xyz, rpy = _origin(j, f"joint {name}")
        if any(abs(r) > _TOL for r in rpy):
            raise RobotError(f"{path}: joint {name} origin rpy {rpy} must be 0")
        lengths = [] if kind == "hip" else [_segment_length(path, name, xyz)]
        lim = j.find("limit")
        if lim is None:
            raise RobotError(f"{path}: joint {name} has no <limit>")
        jl = JointLimit(*(float(lim.get(k)) for k in ("lower", "upper", "effort", "velocity")))  # type: ignore[arg-type]
        if not (jl.lower < jl.upper and jl.effort > 0 and jl.velocity > 0):
            raise RobotError(f"{path}: joint {name} has unusable limits {jl}")
        if kind in limits and limits[kind] != jl:
            raise RobotError(f"{path}: joint {name} limits {jl} differ from the other legs' {limits[kind]}")
        limits[kind] = jl
        dyn = j.find("dynamics")
        dampings[name] = float(dyn.get("damping", 0.0)) if dyn is not None else 0.0
        return xyz if kind == "hip" else (lengths[0],)

    def leg(self, leg: str, limits: dict, dampings: dict) -> _Leg:
        """Leg `leg`: its three revolute joints, the foot joint and the foot's sphere and contact."""
        path = self.path
        seg_links = [f"{leg}_{s}" for s in SEGMENTS]
        foot_link = f"{leg}_foot"
        parents = [TRUNK_LINK] + seg_links[:-1]
        names = tuple(f"{leg}_{k}" for k in JOINT_KINDS)
        found = [self.revolute(name, parent, child, kind, limits, dampings)
                 for kind, name, parent, child in zip(JOINT_KINDS, names, parents, seg_links)]
        fj = self.joint(f"{leg}_foot_joint", "fixed", seg_links[-1], foot_link)
        xyz, rpy = _origin(fj, f"joint {leg}_foot_joint")
        if any(abs(r) > _TOL for r in rpy):
            raise RobotError(f"{path}: joint {leg}_foot_joint origin rpy {rpy} must be 0")
        lengths = (found[1][0], found[2][0], _segment_length(path, f"{leg}_foot_joint", xyz))
        spheres = self.links[foot_link].findall("collision/geometry/sphere")
        if len(spheres) != 1:
            raise RobotError(f"{path}: link {foot_link} needs exactly one collision sphere")
        contact = self.links[foot_link].find("contact")
        link_names = tuple(seg_links) + (foot_link,)
        return _Leg(found[0], lengths, names, link_names, float(spheres[0].get("radius")),  # type: ignore[arg-type]
                    {} if contact is None else {c.tag: float(c.get("value")) for c in contact  # type: ignore[arg-type]
                                                if c.get("value") is not None},
                    sum(_mass(self.links[n]) for n in link_names))


def _check_identical(path: Path, legs: dict[str, _Leg], dampings: dict[str, float]) -> None:
    """RobotError unless the four legs have the same lengths, foot, mass and contact, and
    every joint the same damping."""
    ref = legs[LEGS[0]]
    for leg in LEGS[1:]:
        this = legs[leg]
        for what, a, b in (("segment lengths", this.lengths, ref.lengths),
                           ("foot radius", this.foot_radius, ref.foot_radius), ("mass", this.mass, ref.mass)):
            if abs(_maxdiff(a, b)) > 1e-12:
                raise RobotError(f"{path}: leg {leg}'s {what} {a} differ from {LEGS[0]}'s {b}")
        if this.contact != ref.contact:
            raise RobotError(f"{path}: leg {leg}'s foot contact {this.contact} differs from {LEGS[0]}'s {ref.contact}")
    if len(set(dampings.values())) > 1:
        raise RobotError(f"{path}: the joints' damping differs: {dampings}")


def load_robot(path: str | Path) -> RobotSpec:
    """Read the quadruped's geometry from a URDF file (RobotError names what breaks the conventions)."""
    reader = _Reader(path)
    limits: dict[str, JointLimit] = {}
    dampings: dict[str, float] = {}
    legs = {leg: reader.leg(leg, limits, dampings) for leg in LEGS}
    _check_identical(reader.path, legs, dampings)
    links = reader.links
    trunk = links[TRUNK_LINK]
    boxes = trunk.findall("collision/geometry/box")
    trunk_size = _floats(boxes[0].get("size"), 3, "trunk box size") if boxes else (0.0, 0.0, 0.0)
    inertial = trunk.find("inertial")
    trunk_com = _origin(inertial, "trunk inertial")[0] if inertial is not None else (0.0, 0.0, 0.0)
    masses = {n: _mass(ln) for n, ln in links.items()}
    ref = legs[LEGS[0]]
    return RobotSpec(
        urdf=Path(path).resolve(),
        name=reader.root.get("name", ""),
        legs=LEGS,
        l=ref.lengths,
        total_mass=sum(masses.values()),
        trunk_mass=masses[TRUNK_LINK],
        leg_mass=ref.mass,
        foot_radius=ref.foot_radius,
        trunk_size=trunk_size,
        trunk_com=trunk_com,
        hip_positions=MappingProxyType({leg: legs[leg].hip for leg in LEGS}),
        joint_names=MappingProxyType({leg: legs[leg].joint_names for leg in LEGS}),
        link_names=MappingProxyType({leg: legs[leg].link_names for leg in LEGS}),
        limits=MappingProxyType(limits),
        link_masses=MappingProxyType(masses),
        joint_damping=next(iter(dampings.values())),
        foot_contact=MappingProxyType(ref.contact),
    )


def _segment_length(path: Path, name: str, xyz: tuple[float, ...]) -> float:
    x, y, z = xyz
    if abs(x) > _TOL or abs(y) > _TOL or not z < 0.0:
        raise RobotError(f"{path}: joint {name} origin {xyz} must point straight down (0, 0, -l)")
    return math.sqrt(x * x + y * y + z * z)


def _maxdiff(a: Any, b: Any) -> float:
    if isinstance(a, tuple):
        return max(abs(x - y) for x, y in zip(a, b))
    return abs(a - b)


# ---------------------------------------------------------------- the joint mapping (pure functions)
def controller_to_joint(theta: Any) -> Any:
    """Controller angles (theta1, theta2, theta3) -> URDF joint angles (q_hip, q_knee, q_ankle).

    Works on a 3-sequence (returns a tuple of floats) or an array of shape (..., 3)."""
    if isinstance(theta, np.ndarray):
        return np.stack([theta[..., 0], theta[..., 1] - math.pi, math.pi - theta[..., 2]], axis=-1)
    t1, t2, t3 = theta
    return (float(t1), t2 - math.pi, math.pi - t3)


def joint_to_controller(q: Any, dq: Any) -> tuple[Any, Any]:
    """URDF joint angles and speeds -> controller (theta, dtheta); inverse of controller_to_joint."""
    if isinstance(q, np.ndarray) or isinstance(dq, np.ndarray):
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        return (np.stack([q[..., 0], q[..., 1] + math.pi, math.pi - q[..., 2]], axis=-1),
                np.stack([dq[..., 0], dq[..., 1], -dq[..., 2]], axis=-1))
    return ((float(q[0]), q[1] + math.pi, math.pi - q[2]), (float(dq[0]), float(dq[1]), -dq[2]))


def torque_to_joint(tau: Any) -> Any:
    """Controller torques (tau1, tau2, tau3) -> URDF joint torques (tau1, tau2, -tau3)."""
    if isinstance(tau, np.ndarray):
        return np.stack([tau[..., 0], tau[..., 1], -tau[..., 2]], axis=-1)
    return (float(tau[0]), float(tau[1]), -float(tau[2]))


joint_torque_to_controller = torque_to_joint   # the mapping is its own inverse


def general_fk(theta: tuple[float, float, float] | Any, l: tuple[float, ...] | Any) -> tuple[float, float]:
    """Foot (x, y) in the controller's hip frame for any (theta1, theta2, theta3), lengths l."""
    t1, t2, t3 = theta
    a1 = t1
    a2 = t1 + t2 - math.pi
    a3 = a2 + math.pi - t3
    return (l[0] * math.sin(a1) + l[1] * math.sin(a2) + l[2] * math.sin(a3),
            l[0] * math.cos(a1) + l[1] * math.cos(a2) + l[2] * math.cos(a3))
