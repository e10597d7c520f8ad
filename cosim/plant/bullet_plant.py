"""The PyBullet plant: the quadruped of a URDF on the scenario's terrain, stepped at a fixed
communication step, in the controller's convention (the angle mapping, the physics settings,
the foot force, the precision: docs/walk-and-robot.md, "The plant and the sensor").

    with Plant(DEFAULT_URDF, comm_step=1e-3, substeps=1) as plant:
        plant.reset({leg: (th1, th2, th3) for leg in LEGS})
        for k in range(n):
            legs = plant.read_legs()          # {leg: (theta, dtheta, f_n)}
            plant.set_torques(tau)            # {leg: (tau1, tau2, tau3)}, clipped to the effort limits
            plant.step()                      # one communication step = substeps physics steps
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
from collections.abc import Mapping, Sequence  # (isinstance on typing.Mapping costs three times as much)
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np

try:
    import pybullet as p
    import pybullet_data
except ImportError as _e:     # the MuJoCo plant subclasses Plant and runs without pybullet
    p = pybullet_data = None
    _NO_PYBULLET: ImportError | None = _e
else:
    _NO_PYBULLET = None

from .perturbations import Perturbations
from .sensor import ForceSensor, SensorParams, update_all
from .terrain import FLAT, start_height
from .terrain import build as build_terrain
from .urdf import (  # noqa: F401
    JOINT_KINDS,
    LEGS,
    RobotSpec,
    controller_to_joint,
    general_fk,
    joint_to_controller,
    joint_torque_to_controller,
    load_robot,
    torque_to_joint,
)

PI = math.pi
_FLOATS_12 = (float,) * 12      # the types of twelve joint torques that need no conversion

__all__ = ["Plant", "LEGS", "TrunkState", "SensorParams", "controller_to_joint",
           "joint_to_controller", "torque_to_joint", "joint_torque_to_controller", "general_fk"]


class TrunkState(NamedTuple):
    """The trunk frame's pose and velocity in the world frame."""
    position: tuple          # (x, y, z) [m] of the trunk frame's origin, world frame
    rpy: tuple               # (roll, pitch, yaw) [rad] (PyBullet's getEulerFromQuaternion)
    velocity: tuple          # [m/s] of the trunk frame's origin, world frame
    angular_velocity: tuple  # [rad/s], world frame


# ---------------------------------------------------------------- the plant
class Plant(Perturbations):
    """The quadruped in PyBullet, stepped at a fixed communication step.

    urdf: robot file (cosim.robot.DEFAULT_URDF is the project's); comm_step [s]: communication
    step; substeps: physics steps per communication step (physics step comm_step /
    substeps); sensor: foot force sensor parameters; gui: PyBullet GUI (needs a display,
    one per process) instead of DIRECT; fixed_base: fix the trunk in the world where
    reset() puts it (for tests and for watching a hanging robot).

    Attributes: spec (RobotSpec), client (PyBullet client id), robot, ground (body ids),
    time [s] since reset, dt (physics step) [s]."""

    def __init__(self, urdf: str | Path, comm_step: float = 1e-3, substeps: int = 1,
                 sensor: SensorParams | None = None, gui: bool = False, fixed_base: bool = False,
                 terrain: Mapping[str, Any] | None = None) -> None:
        sensor = self._checked(comm_step, substeps, sensor)
        self.urdf = Path(urdf)
        self.spec: RobotSpec = load_robot(self.urdf)
        self.comm_step = float(comm_step)
        self.substeps = substeps
        self.dt = self.comm_step / substeps
        self.sensor_params = sensor
        self.fixed_base = bool(fixed_base)
        self.terrain = dict(terrain) if terrain is not None else dict(FLAT)
        self.time = 0.0
        self.client = -1
        if _NO_PYBULLET is not None:
            raise RuntimeError(f"sim.engine = 'pybullet' needs the pybullet package (pip install pybullet): "
                               f"{_NO_PYBULLET}")
        if gui:
            if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                         or os.environ.get("WAYLAND_DISPLAY")):
                raise RuntimeError("Plant(gui=True) needs a display, but neither DISPLAY nor "
                                   "WAYLAND_DISPLAY is set; use gui=False (DIRECT mode)")
            client = p.connect(p.GUI)
        else:
            client = p.connect(p.DIRECT)
        if client < 0:
            raise RuntimeError("could not connect to PyBullet" +
                               (" in GUI mode (only one GUI connection per process)" if gui else ""))
        self.client = client
        self.gui = bool(gui)
        try:
            self._build()
        except BaseException:
            self.close()
            raise

    @staticmethod
    def _checked(comm_step: float, substeps: int, sensor: SensorParams | None) -> SensorParams:
        """The constructor's step and sensor arguments checked; the sensor's parameters
        (the defaults for None)."""
        sensor = SensorParams() if sensor is None else sensor
        if not (isinstance(comm_step, (int, float)) and math.isfinite(comm_step) and comm_step > 0):
            raise ValueError(f"comm_step = {comm_step!r} must be a finite number > 0")
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise ValueError(f"substeps = {substeps!r} must be an integer >= 1")
        if not isinstance(sensor, SensorParams):
            raise TypeError(f"sensor must be a SensorParams, got {type(sensor).__name__}")
        return sensor

    def _build(self) -> None:
        cid = self.client
        p.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSubSteps=0,
                                    deterministicOverlappingPairs=1, physicsClientId=cid)
        if self.gui:
            p.configureDebugVisualizer(p.COV_ENABLE_GUI, 0, physicsClientId=cid)

        # ground: a static plane z = 0 (a checkered mesh as its visual, for the pictures)
        col = p.createCollisionShape(p.GEOM_PLANE, planeNormal=[0, 0, 1], physicsClientId=cid)
        vis = -1
        try:
            mesh = Path(pybullet_data.getDataPath()) / "plane100.obj"
            if mesh.exists():
                vis = p.createVisualShape(p.GEOM_MESH, fileName=str(mesh), physicsClientId=cid)
        except Exception:           # no visual is fine: physics does not depend on it
            vis = -1
        self.ground = p.createMultiBody(0.0, col, vis, [0, 0, 0], physicsClientId=cid)
        # the terrain's other bodies, the friction of all, the gravity (tilted on a slope)
        self.terrain_bodies, g = build_terrain(cid, self.terrain, self.ground)
        p.setGravity(*g, physicsClientId=cid)
        self._external: tuple | None = None     # (force, point, frame) applied at every physics step

        self.robot = p.loadURDF(str(self.urdf), [0, 0, 1.0], [0, 0, 0, 1],
                                useFixedBase=self.fixed_base,
                                flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        by_joint: dict[str, tuple[int, int]] = {}
        by_link: dict[str, int] = {}
        for i in range(p.getNumJoints(self.robot, physicsClientId=cid)):
            info = p.getJointInfo(self.robot, i, physicsClientId=cid)
            by_joint[info[1].decode()] = (i, info[2])
            by_link[info[12].decode()] = i
        spec = self.spec
        joint_ids = []
        for leg in LEGS:
            for name in spec.joint_names[leg]:
                idx, jtype = by_joint[name]
                if jtype != p.JOINT_REVOLUTE:
                    raise RuntimeError(f"PyBullet loaded joint {name} as type {jtype}, not revolute")
                joint_ids.append(idx)
        self._joint_ids = joint_ids
        self._foot_links = [by_link[spec.link_names[leg][3]] for leg in LEGS]
        self._femur_links = [by_link[spec.link_names[leg][0]] for leg in LEGS]
        self._foot_index = {link: k for k, link in enumerate(self._foot_links)}
        self._effort = [spec.limits[k].effort for _ in LEGS for k in JOINT_KINDS]
        self._effort_legs = [tuple(float(spec.limits[k].effort) for k in JOINT_KINDS) for _ in LEGS]
        self._lower = [spec.limits[k].lower for _ in LEGS for k in JOINT_KINDS]
        self._upper = [spec.limits[k].upper for _ in LEGS for k in JOINT_KINDS]
        self._hips = [spec.hip_positions[leg] for leg in LEGS]

        for link in range(-1, p.getNumJoints(self.robot, physicsClientId=cid)):
            p.changeDynamics(self.robot, link, linearDamping=0.0, angularDamping=0.0,
                             jointDamping=spec.joint_damping, physicsClientId=cid)
        p.setJointMotorControlArray(self.robot, joint_ids, p.VELOCITY_CONTROL,
                                    forces=[0.0] * len(joint_ids), physicsClientId=cid)
        # base frame (URDF link frame) <-> PyBullet's base pose (its inertial frame)
        dyn = p.getDynamicsInfo(self.robot, -1, physicsClientId=cid)
        self._base_inertial = (tuple(dyn[3]), tuple(dyn[4]))
        self._base_inertial_inv = p.invertTransform(*self._base_inertial)

        self._tau: list[float] = [0.0] * 12
        self._sensors = [ForceSensor.from_params(self.sensor_params, self.comm_step) for _ in LEGS]
        self._f: list[float] = [0.0] * 4
        self._raw: list[float] = [0.0] * 4
        self._contact: list[bool] = [False] * 4

    # ------------------------------------------------------------ lifecycle
    def close(self) -> None:
        """Disconnect from PyBullet (idempotent)."""
        if self.client >= 0:
            try:
                p.disconnect(physicsClientId=self.client)
            except Exception:
                pass
            self.client = -1

    def __enter__(self) -> Plant:
        return self

    def __exit__(self, *exc: object) -> Literal[False]:
        self.close()
        return False

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------ trunk frame helpers
    def _trunk_frame(self) -> tuple:
        """(position, orientation) of the trunk's URDF link frame in the world."""
        pos, orn = p.getBasePositionAndOrientation(self.robot, physicsClientId=self.client)
        return p.multiplyTransforms(pos, orn, *self._base_inertial_inv)

    def _set_trunk_frame(self, pos: Sequence[float], orn: Sequence[float] = (0.0, 0.0, 0.0, 1.0)) -> None:
        com, com_orn = p.multiplyTransforms(pos, orn, *self._base_inertial)
        p.resetBasePositionAndOrientation(self.robot, com, com_orn, physicsClientId=self.client)
        p.resetBaseVelocity(self.robot, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)

    # ------------------------------------------------------------ reset
    def reset(self, theta: Mapping[str, Sequence[float]], base_height: float | None = None,
              tolerance: float = 1e-9) -> float:
        """Place the robot: joint angles theta = {leg: (th1, th2, th3)} (controller
        convention, within the joint limits), zero velocities, trunk level at x = y = 0.

        base_height = None puts the trunk frame's origin at the height where the lowest
        foot (sphere) just touches the ground (computed from the feet's positions);
        otherwise at base_height [m].  Resets the time to 0, the torques to 0 and the
        force sensors (f_n = 0 until the first step).  Returns the trunk's height [m]."""
        cid = self.client
        q = self._joint_angles(theta, tolerance)
        for jid, qi in zip(self._joint_ids, q):
            p.resetJointState(self.robot, jid, qi, 0.0, physicsClientId=cid)
        if base_height is None:
            z0 = 1.0
            self._set_trunk_frame((0.0, 0.0, z0))
            states = p.getLinkStates(self.robot, self._foot_links, computeForwardKinematics=1,
                                     physicsClientId=cid)
            lowest = min(s[4][2] for s in states) - self.spec.foot_radius
            base_height = z0 - lowest + start_height(self.terrain)
        self._set_trunk_frame((0.0, 0.0, float(base_height)))
        self._restart()
        return float(base_height)

    def _joint_angles(self, theta: Mapping[str, Sequence[float]], tolerance: float) -> list[float]:
        """The twelve URDF joint angles of theta = {leg: (th1, th2, th3)}, checked: every leg
        there, finite, within the joint limits (+- tolerance)."""
        q: list[float] = []
        for leg in LEGS:
            if leg not in theta:
                raise KeyError(f"reset: no joint angles for leg {leg}")
            th = tuple(float(v) for v in theta[leg])
            if len(th) != 3 or not all(math.isfinite(v) for v in th):
                raise ValueError(f"reset: leg {leg}: theta = {theta[leg]!r} is not 3 finite numbers")
            q.extend(controller_to_joint(th))
        for i, (qi, lo, hi) in enumerate(zip(q, self._lower, self._upper)):
            if not lo - tolerance <= qi <= hi + tolerance:
                leg, j = LEGS[i // 3], i % 3
                raise ValueError(f"reset: leg {leg} theta{j + 1} maps to {JOINT_KINDS[j]} angle "
                                 f"{qi:.6g} rad outside the joint limits [{lo:.6g}, {hi:.6g}]")
        return q

    def _restart(self) -> None:
        """After a placement: time 0, torques 0, the force sensors reset (f_n = 0 until the
        first step)."""
        self.time = 0.0
        self._tau = [0.0] * 12
        for s in self._sensors:
            s.reset()
        self._f = [0.0] * 4
        self._raw = [0.0] * 4
        self._contact = [False] * 4

    # ------------------------------------------------------------ torques
    def set_torques(self, tau: Mapping[str, Sequence[float]] | Sequence[Sequence[float]]) -> None:
        """Torques {leg: (tau1, tau2, tau3)} [N.m], controller convention (or an array
        (4, 3) in LEGS order); mapped to the joints, clipped to the effort limits, and
        applied at every physics sub-step until the next call."""
        rows: Sequence[Sequence[float]]
        if isinstance(tau, Mapping):
            rows = []
            for leg in LEGS:
                if leg not in tau:
                    raise KeyError(f"set_torques: no torques for leg {leg}")
                rows.append(tau[leg])
        else:
            rows = tau
            if len(rows) != 4:
                raise ValueError(f"set_torques: expected 4 rows of torques, got {len(rows)}")
        out: list[float] = []
        for row, (e1, e2, e3) in zip(rows, self._effort_legs):
            t1, t2, t3 = row
            t3 = -t3
            if t1 - t1 != 0.0 or t2 - t2 != 0.0 or t3 - t3 != 0.0:     # NaN or +-inf
                raise ValueError(f"set_torques: leg {LEGS[len(out) // 3]}: non-finite torque in {tuple(row)!r}")
            out += (e1 if t1 > e1 else (-e1 if t1 < -e1 else t1), e2 if t2 > e2 else (-e2 if t2 < -e2 else t2),
                    e3 if t3 > e3 else (-e3 if t3 < -e3 else t3))
        # floats for PyBullet and applied_torques (the master's torques already are)
        self._tau = out if tuple(map(type, out)) == _FLOATS_12 else [float(x) for x in out]

    def applied_torques(self) -> dict[str, tuple[float, float, float]]:
        """The torques applied at the moment (after clipping), {leg: (tau1, tau2, tau3)}."""
        t = self._tau
        return {leg: (t[3 * k], t[3 * k + 1], -t[3 * k + 2]) for k, leg in enumerate(LEGS)}

    # ------------------------------------------------------------ stepping
    def step(self) -> None:
        """Advance one communication step (= substeps physics steps) and update f_n."""
        cid, robot = self.client, self.robot
        ids, tau = self._joint_ids, self._tau
        n = self.substeps
        if n == 1:      # the default: the sums themselves (what the loop below gives for n = 1)
            p.setJointMotorControlArray(robot, ids, p.TORQUE_CONTROL, forces=tau, physicsClientId=cid)
            if self._external is not None:
                self._apply_external()
            p.stepSimulation(physicsClientId=cid)
            s0, s1, s2, s3 = self._foot_force_sums()
            contact = [s0 > 0.0, s1 > 0.0, s2 > 0.0, s3 > 0.0]
            raw = [s0 if s0 > 0.0 else 0.0, s1 if s1 > 0.0 else 0.0, s2 if s2 > 0.0 else 0.0,
                   s3 if s3 > 0.0 else 0.0]
        else:
            acc = [0.0, 0.0, 0.0, 0.0]
            contact = [False, False, False, False]
            for _ in range(n):
                p.setJointMotorControlArray(robot, ids, p.TORQUE_CONTROL, forces=tau, physicsClientId=cid)
                if self._external is not None:
                    self._apply_external()
                p.stepSimulation(physicsClientId=cid)
                s = self._foot_force_sums()
                for k in range(4):
                    if s[k] > 0.0:
                        acc[k] += s[k]
                        contact[k] = True
            raw = [a / n for a in acc]
        self._raw = raw
        self._contact = contact
        self._f = update_all(self._sensors, raw, contact)
        self.time += self.comm_step

    def _foot_force_sums(self) -> list[float]:
        """Per leg the sum of the normal forces of the foot's contact points with the terrain."""
        foot = self._foot_index
        s = [0.0, 0.0, 0.0, 0.0]
        for body in self.terrain_bodies:
            for c in p.getContactPoints(bodyA=self.robot, bodyB=body, physicsClientId=self.client):
                k = foot.get(c[3])
                if k is not None:
                    s[k] += c[9]
        return s

    # ------------------------------------------------------------ state
    def to_state(self) -> dict[str, Any]:
        """The complete state (the PyBullet world as saveBullet bytes, the held torques, the
        sensors): from_state() of a Plant built with the same parameters continues exactly."""
        fd, path = tempfile.mkstemp(prefix="plant_state_", suffix=".bullet")
        os.close(fd)
        try:
            p.saveBullet(path, physicsClientId=self.client)
            with open(path, "rb") as f:
                bullet = f.read()
        finally:
            os.unlink(path)
        return {**self._held_state(), "bullet": bullet}

    def _held_state(self) -> dict[str, Any]:
        """The plant's own part of a state: the time, the held torques, the sensors."""
        return {"time": self.time, "tau": list(self._tau), "f": list(self._f), "raw": list(self._raw),
                "contact": list(self._contact), "sensors": [s.value for s in self._sensors]}

    def _restore_held(self, state: Mapping[str, Any]) -> None:
        """Restore _held_state()'s part of a state."""
        self.time = float(state["time"])
        self._tau = [float(v) for v in state["tau"]]
        self._f = [float(v) for v in state["f"]]
        self._raw = [float(v) for v in state["raw"]]
        self._contact = [bool(v) for v in state["contact"]]
        for s, v in zip(self._sensors, state["sensors"]):
            s.value = float(v)

    def from_state(self, state: Mapping[str, Any]) -> None:
        """Restore a state of to_state()."""
        fd, path = tempfile.mkstemp(prefix="plant_state_", suffix=".bullet")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(state["bullet"])
            p.restoreState(fileName=path, physicsClientId=self.client)
        finally:
            os.unlink(path)
        self._restore_held(state)

    # ------------------------------------------------------------ measurements
    def read_legs(self) -> dict[str, tuple[tuple[float, ...], tuple[float, ...], float]]:
        """{leg: (theta (3), dtheta (3), f_n)} in controller convention, floats."""
        return {leg: (i[1:4], i[4:7], i[0]) for leg, i in zip(LEGS, self.read_inputs())}

    def read_inputs(self) -> list[tuple[float, float, float, float, float, float, float]]:
        """Per leg (LEGS order) the leg controller's inputs (f_n, theta1..3, dtheta1..3):
        read_legs() flattened for the master's hot loop."""
        h0, k0, a0, h1, k1, a1, h2, k2, a2, h3, k3, a3 = p.getJointStates(self.robot, self._joint_ids,
                                                                          physicsClientId=self.client)
        f0, f1, f2, f3 = self._f
        return [(f0, h0[0], k0[0] + PI, PI - a0[0], h0[1], k0[1], -a0[1]),
                (f1, h1[0], k1[0] + PI, PI - a1[0], h1[1], k1[1], -a1[1]),
                (f2, h2[0], k2[0] + PI, PI - a2[0], h2[1], k2[1], -a2[1]),
                (f3, h3[0], k3[0] + PI, PI - a3[0], h3[1], k3[1], -a3[1])]

    def read_legs_array(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(theta (4, 3), dtheta (4, 3), f_n (4,)) numpy arrays, LEGS order, controller convention."""
        js = p.getJointStates(self.robot, self._joint_ids, physicsClientId=self.client)
        q = np.array([s[0] for s in js]).reshape(4, 3)
        dq = np.array([s[1] for s in js]).reshape(4, 3)
        theta, dtheta = joint_to_controller(q, dq)
        return theta, dtheta, np.array(self._f)

    def foot_forces(self) -> dict[str, float]:
        """{leg: f_n} [N], the sensor outputs of the last step."""
        return dict(zip(LEGS, self._f))

    def raw_foot_forces(self) -> dict[str, tuple[float, bool]]:
        """{leg: (mean raw normal force [N], had_contact)} of the last step, before the sensor."""
        return {leg: (self._raw[k], self._contact[k]) for k, leg in enumerate(LEGS)}

    def trunk(self) -> TrunkState:
        """Trunk frame origin (3), roll/pitch/yaw (3), linear velocity (3) and angular
        velocity (3), in the world frame."""
        com, orn = p.getBasePositionAndOrientation(self.robot, physicsClientId=self.client)
        return self._trunk(com, orn)[0]

    def _trunk(self, com: Sequence[float], orn: Sequence[float]) -> tuple[TrunkState, tuple]:
        """(TrunkState, trunk frame (position, orientation)) from PyBullet's base pose."""
        frame = p.multiplyTransforms(com, orn, *self._base_inertial_inv)
        pos, orn_f = frame
        v, w = p.getBaseVelocity(self.robot, physicsClientId=self.client)
        r = (pos[0] - com[0], pos[1] - com[1], pos[2] - com[2])     # v_origin = v_com + w x r
        v = (v[0] + w[1] * r[2] - w[2] * r[1], v[1] + w[2] * r[0] - w[0] * r[2],
             v[2] + w[0] * r[1] - w[1] * r[0])
        return TrunkState(tuple(pos), tuple(p.getEulerFromQuaternion(orn_f)), tuple(v), tuple(w)), frame

    def _foot_states(self) -> list:
        return p.getLinkStates(self.robot, self._foot_links, computeForwardKinematics=1,
                               physicsClientId=self.client)

    def foot_positions_world(self) -> dict[str, tuple[float, float, float]]:
        """{leg: (x, y, z)} [m] of the foot spheres' centres in the world frame."""
        return {leg: tuple(s[4]) for leg, s in zip(LEGS, self._foot_states())}

    def foot_positions_hip_frame(self) -> dict[str, tuple[float, float]]:
        """{leg: (x, y)} [m]: each foot's centre in its hip's controller frame (x forward,
        y down, in the trunk's sagittal plane), from PyBullet's forward kinematics."""
        return self._hip_frame(self._foot_states(), self._trunk_frame())

    def _hip_frame(self, states: list, trunk_frame: tuple) -> dict[str, tuple[float, float]]:
        inv_pos, inv_orn = p.invertTransform(*trunk_frame)
        out: dict[str, tuple[float, float]] = {}
        for leg, s, hip in zip(LEGS, states, self._hips):
            x, y, z = p.multiplyTransforms(inv_pos, inv_orn, s[4], (0, 0, 0, 1))[0]
            out[leg] = (x - hip[0], -(z - hip[2]))
        return out

    def feet_and_trunk(self) -> tuple[dict[str, tuple[float, float, float]], dict[str, tuple[float, float]],
                                      TrunkState]:
        """(foot_positions_world(), foot_positions_hip_frame(), trunk()), the same values from
        one read of the feet's link states and of the base pose (the plant FMU's outputs)."""
        states = self._foot_states()
        trunk, frame = self._trunk(*p.getBasePositionAndOrientation(self.robot, physicsClientId=self.client))
        return {leg: tuple(s[4]) for leg, s in zip(LEGS, states)}, self._hip_frame(states, frame), trunk

    # ------------------------------------------------------------ pictures
    def camera_image(self, width: int = 320, height: int = 240, distance: float = 0.8, yaw: float = 35.0,
                     pitch: float = -20.0, fov: float = 45.0, target_height: float | None = None) -> np.ndarray:
        """RGB image (height, width, 3) uint8 of the robot, ER_TINY_RENDERER, camera
        following the trunk (looking at the trunk's x, y; at its height unless
        target_height [m] is given)."""
        pos = self.trunk().position
        target = (pos[0], pos[1], pos[2] if target_height is None else target_height)
        view = p.computeViewMatrixFromYawPitchRoll(target, distance, yaw, pitch, 0.0, 2,
                                                   physicsClientId=self.client)
        proj = p.computeProjectionMatrixFOV(fov, width / height, 0.01, 20.0,
                                            physicsClientId=self.client)
        img = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER,
                               shadow=1, lightDirection=[1, 1, 2], physicsClientId=self.client)
        rgba = np.asarray(img[2], dtype=np.uint8).reshape(height, width, 4)
        return rgba[:, :, :3].copy()
