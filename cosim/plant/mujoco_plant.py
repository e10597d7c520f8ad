"""The MuJoCo plant: the same quadruped, terrain, sensor and perturbations as the PyBullet
plant (cosim.plant.bullet_plant), behind the same interface (chosen by the scenario's
sim.engine = "mujoco", cosim.plant.engines).

    with MujocoPlant(urdf, comm_step=1e-3, substeps=1) as plant:     # as bullet_plant.Plant
        plant.reset({leg: (th1, th2, th3) for leg in LEGS})
        legs = plant.read_legs(); plant.set_torques(tau); plant.step()

Robot.  The run's URDF (the one the PyBullet plant loads, generated from the named robot
values by cosim/robot_model.py, or --urdf) is loaded with mjSpec and edited, not an MJCF
written from the values: one file stays the source of truth for both engines (masses,
inertia tensors, joint axes, limits and damping as cosim.plant.urdf reads them back), and an
explicit --urdf works on both.  The edits: static bodies are not fused (MuJoCo's URDF
default), so the foot links stay bodies; a free joint on the trunk (MuJoCo imports the
URDF's root welded to the world); no self-collision (PyBullet's default): robot geoms
collide with terrain geoms only (contype/conaffinity bits); armature 0 (PyBullet has
none); the joints' damping is the URDF's (robot.joint_damping, 0 by default).

Contact options (the reasons: docs/mujoco.md).
- Friction: condim 3 (sliding only: the pad's spinning and rolling friction are 0), an
  elliptic cone (the Coulomb cone of the coefficient; MuJoCo's default pyramid and
  Bullet's per-direction clamp are approximations of it), impratio IMPRATIO (friction as
  stiff as in the menagerie's legged robots: a loaded foot does not creep).  PyBullet
  multiplies the two bodies' frictions; MuJoCo mixes them by a rule, here the geometric
  mean, and every geom gets the square of its PyBullet coefficient, so that a pair's
  friction is the product PyBullet uses (foot 0.9 x ground 1.0; the trunk and segments
  PyBullet's default 0.5).
- Softness: solref (timeconst, dampratio) from the foot pad's <contact> stiffness k and
  damping c with a quarter of the robot's mass m: MuJoCo's contact is a mass-normalised
  spring-damper, its natural frequency 1 / (timeconst dampratio) and damping ratio
  dampratio are set to the pad's, sqrt(k / m) and c / (2 sqrt(k m)) (67 rad/s, 0.67 for
  the default robot); solimp SOLIMP: a constant impedance d = 0.83, the value at which
  the standing robot's feet sink as deep as PyBullet's pads (2.3 mm).  MuJoCo's contact
  is a constraint regularised in acceleration space: a foot's sink is about
  (1 - d) tc^2 dr^2 f / m_eff, with m_eff the light effective mass of the foot, so
  MuJoCo's default d = 0.9-0.95 sinks 0.8 mm and d = 0.4 sinks 7-9 mm (docs/mujoco.md has
  the walks of each).
- Integrator implicitfast, time step h = comm_step / substeps as PyBullet's, Newton
  solver, gravity along -z (tilted on a slope, as cosim.plant.terrain does it).

Foot force.  At every physics step the normal forces of the contacts of each foot geom
with the plant's own terrain geoms (the plane, boxes, heightfield) are summed per leg,
averaged over the sub-steps and fed to cosim.plant.sensor.ForceSensor, as in bullet_plant.

Perturbations: set_external_force (held in xfrc_applied at every physics step, the same
point convention as cosim.plant.perturbations) and attach_payload (a body fixed to the
trunk, the model recompiled with the state kept; rigid, where PyBullet's is a constraint).
Not there: pictures and the viewer (camera_image, gui=True): a clear error.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .bullet_plant import LEGS, Plant, TrunkState
from .sensor import ForceSensor, SensorParams, update_all
from .terrain import (
    FAR,
    FLAT,
    HALF_WIDTH,
    KINDS,
    TerrainError,
    gravity,
    heights_from_file,
    rough_heights,
    start_height,
)
from .urdf import JOINT_KINDS, joint_to_controller, load_robot

IMPRATIO = 100.0                          # frictional-to-normal impedance ratio (elliptic cone)
SOLIMP = (0.83, 0.83, 0.001, 0.5, 2.0)    # impedance d = 0.83 at any depth (docs/mujoco.md: why)
DEFAULT_LINK_FRICTION = 0.5               # PyBullet's lateral friction of a link without <contact>
DEFAULT_SOLREF = (0.02, 1.0)              # MuJoCo's reference (timeconst [s], dampratio), for a pad without a spring
ROBOT_BIT, TERRAIN_BIT = 2, 1             # contype/conaffinity: robot geoms touch terrain geoms only
TERRAIN_RGBA = (0.55, 0.5, 0.45, 1.0)

__all__ = ["MujocoPlant", "contact_solref"]


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError as e:        # a clear error where the engine is chosen
        raise RuntimeError(f"sim.engine = 'mujoco' needs the mujoco package (pip install mujoco): {e}") from None
    return mujoco


def contact_solref(stiffness: float, damping: float, mass: float) -> tuple:
    """MuJoCo's solref (timeconst [s], dampratio) of a spring-damper of stiffness [N/m] and
    damping [N.s/m] carrying mass [kg]: natural frequency w = sqrt(k / m), damping ratio
    z = c / (2 sqrt(k m)); MuJoCo's reference spring has w = 1 / (timeconst dampratio)."""
    if not (stiffness > 0 and damping > 0 and mass > 0):
        raise ValueError(f"contact_solref: stiffness {stiffness!r}, damping {damping!r} and mass {mass!r} "
                         f"must be > 0")
    w = math.sqrt(stiffness / mass)
    z = damping / (2.0 * math.sqrt(stiffness * mass))
    return (1.0 / (w * z), z)


def _rpy(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of a unit quaternion, PyBullet's getEulerFromQuaternion convention."""
    s = 2.0 * (w * y - z * x)
    return (math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
            math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s)),
            math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


class MujocoPlant(Plant):
    """The quadruped in MuJoCo, stepped at a fixed communication step (see the module doc).

    The arguments are bullet_plant.Plant's (urdf, comm_step, substeps, sensor, gui,
    fixed_base, terrain).  It inherits the engine-independent half of that class: the
    torques' mapping and clipping (set_torques, applied_torques), the joint-angle checks
    of reset, read_legs, the sensors' outputs (foot_forces, raw_foot_forces), and
    set_external_force's checks.  Attributes: spec (RobotSpec), model, data (MuJoCo's),
    time [s] since reset, dt (physics step) [s], terrain_geoms (geom ids)."""

    engine = "mujoco"

    def __init__(self, urdf: str | Path, comm_step: float = 1e-3, substeps: int = 1,
                 sensor: SensorParams | None = None, gui: bool = False, fixed_base: bool = False,
                 terrain: Mapping[str, Any] | None = None) -> None:
        self.client = -1            # (Plant.close: no PyBullet connection)
        if gui:
            raise RuntimeError("the MuJoCo plant has no viewer (gui=True, --gui): use sim.engine = 'pybullet'")
        sensor = self._checked(comm_step, substeps, sensor)
        self._mj = _mujoco()
        self.urdf = Path(urdf)
        self.spec = load_robot(self.urdf)
        self.comm_step = float(comm_step)
        self.substeps = substeps
        self.dt = self.comm_step / substeps
        self.sensor_params = sensor
        self.fixed_base = bool(fixed_base)
        self.gui = False
        self.terrain: dict[str, Any] = dict(terrain) if terrain is not None else dict(FLAT)
        if self.terrain["kind"] not in KINDS:
            raise TerrainError(f"terrain.kind {self.terrain['kind']!r}: expected one of {', '.join(KINDS)}")
        self.time = 0.0
        self._external = None
        self._payloads: list[tuple[float, tuple[float, ...]]] = []
        self._build()

    # ------------------------------------------------------------ the model
    def _build(self) -> None:
        mj, robot = self._mj, self.spec
        ms = mj.MjSpec.from_file(str(self.urdf))
        ms.compiler.fusestatic = False          # the foot links stay bodies
        ms.compiler.discardvisual = True
        opt = ms.option
        opt.timestep = self.dt
        opt.integrator = mj.mjtIntegrator.mjINT_IMPLICITFAST
        opt.cone = mj.mjtCone.mjCONE_ELLIPTIC
        opt.impratio = IMPRATIO
        opt.fricmix = int(mj.mjtFricMix.mjFRICMIX_GEOMETRIC)
        opt.gravity = gravity(self.terrain)
        trunk = ms.body("trunk")
        if not self.fixed_base:
            trunk.add_freejoint(name="trunk_free")
        quarter = robot.total_mass / 4.0
        fc = robot.foot_contact
        # the pad's spring-damper; a URDF without one has PyBullet's rigid contact: MuJoCo's default reference
        self.solref = (contact_solref(fc["stiffness"], fc["damping"], quarter)
                       if "stiffness" in fc and "damping" in fc else DEFAULT_SOLREF)
        foot_mu = fc.get("lateral_friction", DEFAULT_LINK_FRICTION)
        foot_bodies = {robot.link_names[leg][3] for leg in LEGS}
        for g in ms.geoms:
            on_foot = g.parent.name in foot_bodies
            self._contact_params(g, foot_mu if on_foot else DEFAULT_LINK_FRICTION)
            g.contype, g.conaffinity = ROBOT_BIT, TERRAIN_BIT
            if on_foot:
                g.name = f"{g.parent.name}_pad"
        for j in ms.joints:
            j.armature = 0.0
            if j.type == mj.mjtJoint.mjJNT_HINGE:     # (damping: linear coefficient, then a polynomial's)
                j.damping = [robot.joint_damping, 0.0, 0.0]
        self._add_terrain(ms)
        self._ms = ms
        self.model = ms.compile()
        self.data = mj.MjData(self.model)
        mj.mj_forward(self.model, self.data)        # (the frames of the geoms, before any reset)
        self._index()
        self._tau = [0.0] * 12
        self._sensors = [ForceSensor.from_params(self.sensor_params, self.comm_step) for _ in LEGS]
        self._f = [0.0] * 4
        self._raw = [0.0] * 4
        self._contact = [False] * 4

    def _contact_params(self, g: Any, mu: float) -> None:
        """A geom's friction (the square of its coefficient: geometric mixing gives the
        product, as PyBullet) and the contact's softness (solref, solimp), condim 3."""
        g.friction = [mu * mu, 0.0, 0.0]
        g.condim = 3
        g.solref = list(self.solref)
        g.solimp = list(SOLIMP)

    def _terrain_geom(self, ms: Any, body_pos: Sequence[float] = (0.0, 0.0, 0.0), **kw: Any) -> Any:
        g = ms.worldbody.add_geom(pos=list(body_pos), rgba=list(TERRAIN_RGBA), **kw)
        g.name = f"terrain{len(self._terrain_names)}"
        g.contype, g.conaffinity = TERRAIN_BIT, ROBOT_BIT
        self._contact_params(g, float(self.terrain["friction"]))
        self._terrain_names.append(g.name)
        return g

    def _box(self, ms: Any, x0: float, x1: float, z_top: float) -> None:
        self._terrain_geom(ms, ((x0 + x1) / 2.0, 0.0, z_top / 2.0), type=self._mj.mjtGeom.mjGEOM_BOX,
                           size=[(x1 - x0) / 2.0, HALF_WIDTH, z_top / 2.0])

    def _heightfield(self, ms: Any, rows: Sequence[Sequence[float]], cell: float, x0: float) -> None:
        """cosim.plant.terrain's grid (rows along x, columns along y, absolute heights) as a MuJoCo
        hfield: its rows are along y, its elevations normalised to [0, 1] times the range."""
        nx, ny = len(rows), len(rows[0])
        grid = np.asarray(rows, dtype=float).T          # (ny, nx): MuJoCo's row r is y, column c is x
        lo, hi = float(grid.min()), float(grid.max())
        span = max(hi - lo, 1e-9)
        name = f"hfield{len(self._terrain_names)}"
        hf = ms.add_hfield(name=name, nrow=ny, ncol=nx,
                           size=[(nx - 1) * cell / 2.0, (ny - 1) * cell / 2.0, span, 0.05])
        hf.userdata = ((grid - lo) / span).ravel().tolist()
        self._terrain_geom(ms, (x0 + (nx - 1) * cell / 2.0, 0.0, lo), type=self._mj.mjtGeom.mjGEOM_HFIELD,
                           hfieldname=name)

    def _add_terrain(self, ms: Any) -> None:
        """cosim.plant.terrain's bodies as world geoms: the plane first, then a step's or the
        stairs' boxes, or a rough patch's or a file's heightfield."""
        self._terrain_names: list[str] = []
        t = self.terrain
        kind = t["kind"]
        self._terrain_geom(ms, type=self._mj.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 1.0])
        x = float(t.get("position", 0.0))
        up = t.get("direction", "up") == "up"
        if kind == "step":
            h = float(t["height"])
            self._box(ms, x, FAR, h) if up else self._box(ms, -FAR, x, h)
        elif kind == "stairs":
            n, rise, run = int(t["count"]), float(t["rise"]), float(t["run"])
            for k in range(n):
                if up:
                    self._box(ms, x + k * run, FAR, (k + 1) * rise)
                else:
                    self._box(ms, -FAR, x + k * run, (n - k) * rise)
        elif kind == "rough":
            self._heightfield(ms, rough_heights(t), float(t["cell"]), x)
        elif kind == "heightfield":
            self._heightfield(ms, heights_from_file(t["file"], float(t["scale"])), float(t["cell"]), x)

    def _index(self) -> None:
        """Ids and addresses of the compiled model (again after a recompile)."""
        mj, m, robot = self._mj, self.model, self.spec
        obj = mj.mjtObj
        self._trunk_id = mj.mj_name2id(m, obj.mjOBJ_BODY, "trunk")
        joints = [mj.mj_name2id(m, obj.mjOBJ_JOINT, name) for leg in LEGS for name in robot.joint_names[leg]]
        self._qadr = np.array([m.jnt_qposadr[j] for j in joints])
        self._dadr = np.array([m.jnt_dofadr[j] for j in joints])
        self._foot_ids = [mj.mj_name2id(m, obj.mjOBJ_BODY, robot.link_names[leg][3]) for leg in LEGS]
        free = -1 if self.fixed_base else mj.mj_name2id(m, obj.mjOBJ_JOINT, "trunk_free")
        self._free_q = int(m.jnt_qposadr[free]) if free >= 0 else -1      # (-1: a fixed base)
        self._free_v = int(m.jnt_dofadr[free]) if free >= 0 else -1
        self.terrain_geoms = [mj.mj_name2id(m, obj.mjOBJ_GEOM, n) for n in self._terrain_names]
        self._geom_leg = np.full(m.ngeom, -1, dtype=np.int64)
        for k, foot in enumerate(self._foot_ids):
            self._geom_leg[m.geom_bodyid == foot] = k
        self._is_terrain = np.zeros(m.ngeom, dtype=bool)
        self._is_terrain[self.terrain_geoms] = True
        self._effort = [robot.limits[k].effort for _ in LEGS for k in JOINT_KINDS]
        self._effort_legs = [tuple(float(robot.limits[k].effort) for k in JOINT_KINDS) for _ in LEGS]
        self._lower = [robot.limits[k].lower for _ in LEGS for k in JOINT_KINDS]
        self._upper = [robot.limits[k].upper for _ in LEGS for k in JOINT_KINDS]
        self._hips = [robot.hip_positions[leg] for leg in LEGS]

    # ------------------------------------------------------------ lifecycle
    def close(self) -> None:
        """Nothing to disconnect (MuJoCo's model and data are freed with the object)."""

    # ------------------------------------------------------------ reset
    def _set_trunk(self, pos: Sequence[float]) -> None:
        if self.fixed_base:         # (in the spec too: a payload's recompile keeps it)
            self.model.body_pos[self._trunk_id] = pos
            self._ms.body("trunk").pos = list(pos)
        else:
            a, v = self._free_q, self._free_v
            self.data.qpos[a:a + 7] = (*pos, 1.0, 0.0, 0.0, 0.0)
            self.data.qvel[v:v + 6] = 0.0

    def reset(self, theta: Mapping[str, Sequence[float]], base_height: float | None = None,
              tolerance: float = 1e-9) -> float:
        """Place the robot as bullet_plant.Plant.reset does (joint angles theta in the
        controller convention, zero velocities, the trunk level at x = y = 0, its height
        base_height or where the lowest foot just touches the ground); time 0, torques 0."""
        mj, d = self._mj, self.data
        q = self._joint_angles(theta, tolerance)
        mj.mj_resetData(self.model, d)
        d.qpos[self._qadr] = q
        if base_height is None:
            z0 = 1.0
            self._set_trunk((0.0, 0.0, z0))
            mj.mj_kinematics(self.model, d)
            lowest = min(d.xpos[f][2] for f in self._foot_ids) - self.spec.foot_radius
            base_height = z0 - lowest + start_height(self.terrain)
        self._set_trunk((0.0, 0.0, float(base_height)))
        mj.mj_forward(self.model, d)
        self._restart()
        return float(base_height)

    # ------------------------------------------------------------ stepping
    def step(self) -> None:
        """Advance one communication step (= substeps physics steps) and update f_n."""
        mj, m, d = self._mj, self.model, self.data
        d.qfrc_applied[self._dadr] = self._tau
        n = self.substeps
        acc = [0.0, 0.0, 0.0, 0.0]
        contact = [False, False, False, False]
        for _ in range(n):
            if self._external is not None:
                self._apply_external()
            mj.mj_step(m, d)
            s = self._foot_force_sums()
            for k in range(4):
                if s[k] > 0.0:
                    acc[k] += s[k]
                    contact[k] = True
        self._raw = [a / n for a in acc] if n > 1 else acc
        self._contact = contact
        self._f = update_all(self._sensors, self._raw, contact)
        self.time += self.comm_step

    def _foot_force_sums(self) -> list[float]:
        """Per leg the sum of the normal forces of the foot's contacts with the terrain geoms
        (elliptic cones: a contact's first constraint row is its normal force)."""
        d = self.data
        n = d.ncon
        if n == 0:
            return [0.0, 0.0, 0.0, 0.0]
        con = d.contact
        g = con.geom[:n]
        a, b = g[:, 0], g[:, 1]
        leg = np.where(self._is_terrain[b], self._geom_leg[a], np.where(self._is_terrain[a], self._geom_leg[b], -1))
        adr = con.efc_address[:n]
        use = (leg >= 0) & (adr >= 0)
        if not use.any():
            return [0.0, 0.0, 0.0, 0.0]
        return np.bincount(leg[use], weights=d.efc_force[adr[use]], minlength=4).tolist()

    # ------------------------------------------------------------ perturbations
    def _apply_external(self) -> None:
        assert self._external is not None
        force, point, frame = self._external
        d = self.data
        rot = d.xmat[self._trunk_id].reshape(3, 3)
        f = rot @ force if frame == "trunk" else np.asarray(force)
        d.xfrc_applied[self._trunk_id, :3] = f
        d.xfrc_applied[self._trunk_id, 3:] = np.cross(rot @ point, f)    # about the trunk's CoM

    def set_external_force(self, force: Sequence[float] | None = None, point: Sequence[float] = (0.0, 0.0, 0.0),
                           frame: str = "world") -> None:
        """cosim.plant.perturbations' set_external_force: a force [N] on the trunk at
        `point` (trunk frame, from its centre of mass), held until the next call."""
        super().set_external_force(force, point, frame)
        if self._external is None:
            self.data.xfrc_applied[self._trunk_id] = 0.0

    def attach_payload(self, mass: float, position: Sequence[float] = (0.0, 0.0, 0.0)) -> int:
        """Fix a payload of `mass` [kg] (a 5 cm cube's inertia, no collisions) to the trunk at
        `position` [m] of the trunk link's frame; the model is recompiled, the state kept.
        Returns the payload body's id."""
        if not (isinstance(mass, (int, float)) and math.isfinite(mass) and mass > 0):
            raise ValueError(f"attach_payload: mass = {mass!r} must be a finite number > 0")
        pos = [float(v) for v in position]
        if len(pos) != 3 or not all(math.isfinite(v) for v in pos):
            raise ValueError(f"attach_payload: position {position!r} must be 3 finite numbers")
        self._payloads.append((float(mass), tuple(pos)))
        self._add_payload(float(mass), pos)
        self.model, self.data = self._ms.recompile(self.model, self.data)
        self._index()
        self._mj.mj_forward(self.model, self.data)
        return self._mj.mj_name2id(self.model, self._mj.mjtObj.mjOBJ_BODY, f"payload{len(self._payloads) - 1}")

    def _add_payload(self, mass: float, pos: list[float]) -> None:
        side = 0.05
        i = mass * side * side / 6.0
        self._ms.body("trunk").add_body(name=f"payload{len(self._payloads) - 1}", pos=pos, mass=mass,
                                        inertia=[i, i, i], explicitinertial=True)

    # ------------------------------------------------------------ state
    def to_state(self) -> dict[str, Any]:
        """The complete state (MuJoCo's integration state: time, positions, velocities, the
        solver's warm start, applied forces; the payloads, the held torques, the sensors):
        from_state() of a MujocoPlant built with the same parameters continues exactly."""
        mj = self._mj
        what = mj.mjtState.mjSTATE_INTEGRATION
        buf = np.empty(mj.mj_stateSize(self.model, what))
        mj.mj_getState(self.model, self.data, buf, what)
        return {**self._held_state(), "payloads": list(self._payloads), "mujoco": buf.tobytes()}

    def from_state(self, state: Mapping[str, Any]) -> None:
        """Restore a state of to_state() (payloads attached since are attached here too)."""
        mj = self._mj
        payloads = [(float(m), tuple(p)) for m, p in state.get("payloads", [])]
        if payloads[:len(self._payloads)] != self._payloads:
            raise ValueError(f"from_state: the state's payloads {payloads} do not extend this plant's "
                             f"{self._payloads}")
        for mass, pos in payloads[len(self._payloads):]:
            self.attach_payload(mass, pos)
        what = mj.mjtState.mjSTATE_INTEGRATION
        buf = np.frombuffer(state["mujoco"], dtype=float)
        if buf.size != mj.mj_stateSize(self.model, what):
            raise ValueError(f"from_state: a state of {buf.size} numbers does not fit this model's "
                             f"{mj.mj_stateSize(self.model, what)} (built with other parameters?)")
        mj.mj_setState(self.model, self.data, buf, what)
        mj.mj_forward(self.model, self.data)
        self._restore_held(state)

    # ------------------------------------------------------------ measurements
    def read_inputs(self) -> list[tuple[float, float, float, float, float, float, float]]:
        """Per leg (LEGS order) the leg controller's inputs (f_n, theta1..3, dtheta1..3)."""
        q = self.data.qpos[self._qadr].tolist()
        v = self.data.qvel[self._dadr].tolist()
        f = self._f
        pi = math.pi
        return [(f[k], q[3 * k], q[3 * k + 1] + pi, pi - q[3 * k + 2], v[3 * k], v[3 * k + 1], -v[3 * k + 2])
                for k in range(4)]

    def read_legs_array(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(theta (4, 3), dtheta (4, 3), f_n (4,)) numpy arrays, LEGS order, controller convention."""
        q = self.data.qpos[self._qadr].reshape(4, 3)
        dq = self.data.qvel[self._dadr].reshape(4, 3)
        theta, dtheta = joint_to_controller(q, dq)
        return theta, dtheta, np.array(self._f)

    def trunk(self) -> TrunkState:
        """Trunk frame origin (3), roll/pitch/yaw (3), linear velocity (3) and angular
        velocity (3), in the world frame."""
        d, b = self.data, self._trunk_id
        pos = tuple(d.xpos[b].tolist())
        rpy = _rpy(*d.xquat[b].tolist())
        if self.fixed_base:
            return TrunkState(pos, rpy, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        a = self._free_v
        rot = d.xmat[b].reshape(3, 3)
        w = rot @ d.qvel[a + 3:a + 6]           # MuJoCo's free joint: angular velocity in the body frame
        return TrunkState(pos, rpy, tuple(d.qvel[a:a + 3].tolist()), tuple(w.tolist()))

    def foot_positions_world(self) -> dict[str, tuple[float, float, float]]:
        """{leg: (x, y, z)} [m] of the foot spheres' centres in the world frame."""
        return {leg: tuple(self.data.xpos[f].tolist()) for leg, f in zip(LEGS, self._foot_ids)}

    def foot_positions_hip_frame(self) -> dict[str, tuple[float, float]]:
        """{leg: (x, y)} [m]: each foot's centre in its hip's controller frame (x forward,
        y down, in the trunk's sagittal plane)."""
        d, b = self.data, self._trunk_id
        rot, origin = d.xmat[b].reshape(3, 3), d.xpos[b]
        out = {}
        for leg, f, hip in zip(LEGS, self._foot_ids, self._hips):
            x, _, z = rot.T @ (d.xpos[f] - origin)
            out[leg] = (float(x) - hip[0], -(float(z) - hip[2]))
        return out

    def feet_and_trunk(self) -> tuple[dict[str, tuple[float, float, float]], dict[str, tuple[float, float]],
                                      TrunkState]:
        """(foot_positions_world(), foot_positions_hip_frame(), trunk())."""
        return self.foot_positions_world(), self.foot_positions_hip_frame(), self.trunk()

    def camera_image(self, *args: Any, **kwargs: Any) -> np.ndarray:
        """Not there: the MuJoCo plant renders no pictures (walk.gif needs sim.engine = 'pybullet')."""
        raise RuntimeError("the MuJoCo plant renders no pictures (--gif): use sim.engine = 'pybullet'")
