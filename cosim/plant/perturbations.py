"""The plant's perturbation inputs (cosim.plant.bullet_plant.Plant's methods): an external force on the
trunk and a payload fixed to it.

set_external_force(force, point, frame) applies a force [N] to the trunk at a point of the
trunk frame, held at every physics step until changed (a push); attach_payload(mass,
position) fixes a mass to the trunk.  What a scenario applies when is cosim.masters.disturbance's;
when a payload is attached is payload_due's, the one rule of the native master and the plant FMU.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

try:
    import pybullet as p
except ImportError:           # the MuJoCo plant's own perturbations use no PyBullet (bullet_plant says so)
    p = None


def payload_due(time: float, t: float | None) -> bool:
    """Whether a payload scheduled at `time` [s] is attached now: at the robot's placement
    (t None) when time is 0 (carried from the start, it settles with the robot), else at the
    first communication step with t >= time."""
    return time == 0.0 if t is None else t >= time


class Perturbations:
    """Mixed into cosim.plant.bullet_plant.Plant: uses its client, robot, _trunk_frame() and _external
    (None, or the (force, point, frame) its step applies at every physics step)."""

    client: int
    robot: int
    _external: tuple | None

    payload_due = staticmethod(payload_due)

    def _trunk_frame(self) -> tuple:
        """(position, orientation) of the trunk's link frame in the world (the plant's)."""
        raise NotImplementedError

    def set_external_force(self, force: Sequence[float] | None = None, point: Sequence[float] = (0.0, 0.0, 0.0),
                           frame: str = "world") -> None:
        """A force [N] on the trunk at `point` [m] (trunk frame, from its centre of mass),
        the force's vector in the world or the trunk frame; applied at every physics step
        until the next call; None removes it."""
        if force is None or not any(force):
            self._external = None
            return
        if frame not in ("world", "trunk"):
            raise ValueError(f"set_external_force: frame {frame!r} must be 'world' or 'trunk'")
        vals = tuple(float(v) for v in force) + tuple(float(v) for v in point)
        if len(vals) != 6 or not all(math.isfinite(v) for v in vals):
            raise ValueError(f"set_external_force: force {force!r} and point {point!r} must be 3 finite numbers each")
        self._external = (vals[:3], vals[3:], frame)

    def _apply_external(self) -> None:
        force, point, frame = self._external  # type: ignore[misc]  # (called only with a force set)
        cid = self.client
        com, orn = p.getBasePositionAndOrientation(self.robot, physicsClientId=cid)
        rot = p.getMatrixFromQuaternion(orn)

        def turn(v: Sequence[float]) -> tuple[float, ...]:
            return tuple(rot[3 * i] * v[0] + rot[3 * i + 1] * v[1] + rot[3 * i + 2] * v[2] for i in range(3))

        f = turn(force) if frame == "trunk" else force
        at = tuple(c + d for c, d in zip(com, turn(point)))
        p.applyExternalForce(self.robot, -1, f, at, p.WORLD_FRAME, physicsClientId=cid)

    def attach_payload(self, mass: float, position: Sequence[float] = (0.0, 0.0, 0.0)) -> int:
        """Fix a payload of `mass` [kg] (a 5 cm cube, no collisions) to the trunk at `position`
        [m] of the trunk link's frame; returns its body id."""
        if not (isinstance(mass, (int, float)) and math.isfinite(mass) and mass > 0):
            raise ValueError(f"attach_payload: mass = {mass!r} must be a finite number > 0")
        cid = self.client
        frame_pos, frame_orn = self._trunk_frame()
        at, _ = p.multiplyTransforms(frame_pos, frame_orn, [float(v) for v in position], [0, 0, 0, 1])
        side = 0.05
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[side / 2] * 3, physicsClientId=cid)
        body = p.createMultiBody(float(mass), col, -1, at, frame_orn, physicsClientId=cid)
        p.setCollisionFilterGroupMask(body, -1, 0, 0, physicsClientId=cid)
        p.changeDynamics(body, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=cid)
        # the constraint's parent frame is the trunk's inertial frame (PyBullet's base frame)
        inv_pos, inv_orn = p.invertTransform(*p.getBasePositionAndOrientation(self.robot, physicsClientId=cid))
        rel_pos, rel_orn = p.multiplyTransforms(inv_pos, inv_orn, at, frame_orn)
        c = p.createConstraint(self.robot, -1, body, -1, p.JOINT_FIXED, [0, 0, 0], rel_pos, [0, 0, 0],
                               parentFrameOrientation=rel_orn, physicsClientId=cid)
        p.changeConstraint(c, maxForce=1.0e5, physicsClientId=cid)
        return body
