"""The robot's geometry, read from urdf/quadruped.urdf (the one source of truth).

    spec = load_robot()            # or load_robot("path/to/other.urdf")
    spec.l                         # (l1, l2, l3) [m], from the joint origins of a leg
    spec.total_mass, spec.trunk_mass           # [kg]
    spec.hip_positions["LF"]       # (x, y, z) [m] of the hip joint in the trunk frame
    spec.foot_radius               # [m]
    spec.foot_contact["stiffness"] # the foot link's <contact> values (lateral_friction, ...)
    spec.joint_damping             # [N.m.s/rad], <dynamics damping> of every joint

The URDF is generated from named robot values by cosim/robot/design.py (urdf/quadruped.urdf
is its default); this module reads whatever URDF a run uses.

Nothing else in the project repeats these numbers: the master passes spec.l to the
leg-controller FMUs, the plant reads its joint names and effort limits from here.

Naming convention (checked on load): for each leg XX in LEGS, revolute joints XX_hip
(trunk -> XX_femur), XX_knee (XX_femur -> XX_tibia), XX_ankle (XX_tibia ->
XX_metatarsus), all about the axis (0, -1, 0), and a fixed joint XX_foot_joint
(XX_metatarsus -> XX_foot); the foot link's collision sphere gives the foot radius.
The segment lengths are the lengths of the knee, ankle and foot joint origins; the
segments must hang straight down (origins along -z, no rotation) at q = 0, which is
what the plant's joint <-> controller mapping assumes.  All four legs must be identical.

URDF <-> controller mapping.  In the URDF (x forward, y left, z up) all three joints
of a leg turn about the axis (0, -1, 0), so a positive joint angle q turns a
downward-hanging segment towards +x; the segments hang straight down at q = 0 and q is
the angle of a segment relative to its parent.  Hence a1 = q_hip, a2 = a1 + q_knee,
a3 = a2 + q_ankle, and
    q_hip   = theta1          dq_hip   = dtheta1        tau_hip   = tau1
    q_knee  = theta2 - pi     dq_knee  = dtheta2        tau_knee  = tau2
    q_ankle = pi - theta3     dq_ankle = -dtheta3       tau_ankle = -tau3
(the torque mapping follows from equal power, tau . dtheta = tau_q . dq).  The pure
functions controller_to_joint, joint_to_controller and torque_to_joint implement it.
A foot position (x, y) in the controller's hip frame is (x, -z) of the URDF offset from
the hip, in the trunk frame.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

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
    def weight(self):
        """Total weight m g [N] with g = 9.81 m/s^2."""
        return self.total_mass * 9.81

    @property
    def effort_limits(self):
        """(hip, knee, ankle) effort limits [N.m]."""
        return tuple(self.limits[k].effort for k in JOINT_KINDS)


def _floats(text, n, what):
    try:
        vals = tuple(float(v) for v in text.split())
    except (AttributeError, ValueError):
        raise RobotError(f"{what}: cannot read {text!r} as {n} numbers") from None
    if len(vals) != n:
        raise RobotError(f"{what}: expected {n} numbers, got {text!r}")
    return vals


def _origin(elem, what):
    o = elem.find("origin")
    if o is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    return (_floats(o.get("xyz", "0 0 0"), 3, f"{what} origin xyz"),
            _floats(o.get("rpy", "0 0 0"), 3, f"{what} origin rpy"))


def _mass(link):
    inertial = link.find("inertial")
    if inertial is None or inertial.find("mass") is None:
        return 0.0
    return float(inertial.find("mass").get("value"))


def load_robot(path: str | Path) -> RobotSpec:
    """Read the quadruped's geometry from a URDF file."""
    path = Path(path)
    root = ET.parse(path).getroot()
    links = {ln.get("name"): ln for ln in root.findall("link")}
    joints = {jn.get("name"): jn for jn in root.findall("joint")}
    if TRUNK_LINK not in links:
        raise RobotError(f"{path}: no link named {TRUNK_LINK!r}")

    def joint(name, jtype, parent, child):
        j = joints.get(name)
        if j is None:
            raise RobotError(f"{path}: no joint named {name!r}")
        if j.get("type") != jtype:
            raise RobotError(f"{path}: joint {name} is {j.get('type')!r}, expected {jtype!r}")
        p, c = j.find("parent").get("link"), j.find("child").get("link")
        if (p, c) != (parent, child):
            raise RobotError(f"{path}: joint {name} connects {p} -> {c}, expected {parent} -> {child}")
        if child not in links:
            raise RobotError(f"{path}: link {child!r} is missing")
        return j

    lengths, hips, jnames, lnames, limits = {}, {}, {}, {}, {}
    leg_masses, foot_radii, dampings, contacts = {}, {}, {}, {}
    for leg in LEGS:
        seg_links = [f"{leg}_{s}" for s in SEGMENTS]
        foot_link = f"{leg}_foot"
        parents = [TRUNK_LINK] + seg_links[:-1]
        names = tuple(f"{leg}_{k}" for k in JOINT_KINDS)
        lens = []
        for kind, name, parent, child in zip(JOINT_KINDS, names, parents, seg_links):
            j = joint(name, "revolute", parent, child)
            axis = j.find("axis")
            ax = _floats(axis.get("xyz"), 3, f"joint {name} axis") if axis is not None else (1.0, 0.0, 0.0)
            if any(abs(a - b) > _TOL for a, b in zip(ax, JOINT_AXIS)):
                raise RobotError(f"{path}: joint {name} axis {ax}, expected {JOINT_AXIS}")
            xyz, rpy = _origin(j, f"joint {name}")
            if any(abs(r) > _TOL for r in rpy):
                raise RobotError(f"{path}: joint {name} origin rpy {rpy} must be 0")
            if kind == "hip":
                hips[leg] = xyz
            else:
                lens.append(_segment_length(path, name, xyz))
            lim = j.find("limit")
            if lim is None:
                raise RobotError(f"{path}: joint {name} has no <limit>")
            jl = JointLimit(float(lim.get("lower")), float(lim.get("upper")),
                            float(lim.get("effort")), float(lim.get("velocity")))
            if not (jl.lower < jl.upper and jl.effort > 0 and jl.velocity > 0):
                raise RobotError(f"{path}: joint {name} has unusable limits {jl}")
            if kind in limits and limits[kind] != jl:
                raise RobotError(f"{path}: joint {name} limits {jl} differ from the other legs' {limits[kind]}")
            limits[kind] = jl
            dyn = j.find("dynamics")
            dampings[name] = float(dyn.get("damping", 0.0)) if dyn is not None else 0.0
        fj = joint(f"{leg}_foot_joint", "fixed", seg_links[-1], foot_link)
        xyz, rpy = _origin(fj, f"joint {leg}_foot_joint")
        if any(abs(r) > _TOL for r in rpy):
            raise RobotError(f"{path}: joint {leg}_foot_joint origin rpy {rpy} must be 0")
        lens.append(_segment_length(path, f"{leg}_foot_joint", xyz))
        lengths[leg] = tuple(lens)
        spheres = links[foot_link].findall("collision/geometry/sphere")
        if len(spheres) != 1:
            raise RobotError(f"{path}: link {foot_link} needs exactly one collision sphere")
        foot_radii[leg] = float(spheres[0].get("radius"))
        contact = links[foot_link].find("contact")
        contacts[leg] = {} if contact is None else {
            c.tag: float(c.get("value")) for c in contact if c.get("value") is not None}
        jnames[leg] = names
        lnames[leg] = tuple(seg_links) + (foot_link,)
        leg_masses[leg] = sum(_mass(links[n]) for n in lnames[leg])

    ref = LEGS[0]
    for leg in LEGS[1:]:
        for what, d in (("segment lengths", lengths), ("foot radius", foot_radii), ("mass", leg_masses)):
            if abs(_maxdiff(d[leg], d[ref])) > 1e-12:
                raise RobotError(f"{path}: leg {leg}'s {what} {d[leg]} differ from {ref}'s {d[ref]}")
        if contacts[leg] != contacts[ref]:
            raise RobotError(f"{path}: leg {leg}'s foot contact {contacts[leg]} differs from {ref}'s {contacts[ref]}")
    if len(set(dampings.values())) > 1:
        raise RobotError(f"{path}: the joints' damping differs: {dampings}")

    trunk = links[TRUNK_LINK]
    boxes = trunk.findall("collision/geometry/box")
    trunk_size = _floats(boxes[0].get("size"), 3, "trunk box size") if boxes else (0.0, 0.0, 0.0)
    inertial = trunk.find("inertial")
    trunk_com = _origin(inertial, "trunk inertial")[0] if inertial is not None else (0.0, 0.0, 0.0)
    masses = {n: _mass(ln) for n, ln in links.items()}

    return RobotSpec(
        urdf=Path(path).resolve(),
        name=root.get("name", ""),
        legs=LEGS,
        l=lengths[ref],
        total_mass=sum(masses.values()),
        trunk_mass=masses[TRUNK_LINK],
        leg_mass=leg_masses[ref],
        foot_radius=foot_radii[ref],
        trunk_size=trunk_size,
        trunk_com=trunk_com,
        hip_positions=MappingProxyType(hips),
        joint_names=MappingProxyType(jnames),
        link_names=MappingProxyType(lnames),
        limits=MappingProxyType(limits),
        link_masses=MappingProxyType(masses),
        joint_damping=next(iter(dampings.values())),
        foot_contact=MappingProxyType(contacts[ref]),
    )


def _segment_length(path, name, xyz):
    x, y, z = xyz
    if abs(x) > _TOL or abs(y) > _TOL or not z < 0.0:
        raise RobotError(f"{path}: joint {name} origin {xyz} must point straight down (0, 0, -l)")
    return math.sqrt(x * x + y * y + z * z)


def _maxdiff(a, b):
    if isinstance(a, tuple):
        return max(abs(x - y) for x, y in zip(a, b))
    return abs(a - b)


# ---------------------------------------------------------------- the joint mapping (pure functions)
def controller_to_joint(theta):
    """Controller angles (theta1, theta2, theta3) -> URDF joint angles (q_hip, q_knee, q_ankle).

    Works on a 3-sequence (returns a tuple of floats) or an array of shape (..., 3)."""
    if isinstance(theta, np.ndarray):
        return np.stack([theta[..., 0], theta[..., 1] - math.pi, math.pi - theta[..., 2]], axis=-1)
    t1, t2, t3 = theta
    return (float(t1), t2 - math.pi, math.pi - t3)


def joint_to_controller(q, dq):
    """URDF joint angles and speeds -> controller (theta, dtheta); inverse of controller_to_joint."""
    if isinstance(q, np.ndarray) or isinstance(dq, np.ndarray):
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        return (np.stack([q[..., 0], q[..., 1] + math.pi, math.pi - q[..., 2]], axis=-1),
                np.stack([dq[..., 0], dq[..., 1], -dq[..., 2]], axis=-1))
    return ((float(q[0]), q[1] + math.pi, math.pi - q[2]), (float(dq[0]), float(dq[1]), -dq[2]))


def torque_to_joint(tau):
    """Controller torques (tau1, tau2, tau3) -> URDF joint torques (tau1, tau2, -tau3)."""
    if isinstance(tau, np.ndarray):
        return np.stack([tau[..., 0], tau[..., 1], -tau[..., 2]], axis=-1)
    return (float(tau[0]), float(tau[1]), -float(tau[2]))


joint_torque_to_controller = torque_to_joint   # the mapping is its own inverse


def general_fk(theta, l):
    """Foot (x, y) in the controller's hip frame for any (theta1, theta2, theta3), lengths l."""
    t1, t2, t3 = theta
    a1 = t1
    a2 = t1 + t2 - math.pi
    a3 = a2 + math.pi - t3
    return (l[0] * math.sin(a1) + l[1] * math.sin(a2) + l[2] * math.sin(a3),
            l[0] * math.cos(a1) + l[1] * math.cos(a2) + l[2] * math.cos(a3))
