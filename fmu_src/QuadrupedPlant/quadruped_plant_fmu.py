"""QuadrupedPlant: the PyBullet quadruped as an FMI 2.0 co-simulation FMU (pythonfmu adapter).

The physics is the project's plant, unchanged: the modules of cosim/plant/ are
bundled in the FMU's resources as the private package `<prefix>_cosim` (so that a `cosim`
package of the host, or another FMU's module, is never used in its place), with
urdf/quadruped.urdf next to it.  This module keeps the plant's variables and its step on
cosim.plant.bullet_plant.Plant (whose to_state/from_state give the FMU state); everything an adapter
shares (set/get and their checks, the doStep preamble, the never-raise discipline, the
modelDescription writer, the FMU state envelope) is fmu_base.py, bundled as
<prefix>_fmu_base, and the legs and the default gains come from the bundled lc_core
(<prefix>_lc_core: lc_core.interface and lc_core.params; the private names: fmu_base.py).

Interface (controller convention of cosim/plant/bullet_plant.py: per leg, theta1 femur from the
downward vertical, theta2/theta3 interior angles, pi = straight):
- inputs  XX.tau[1..3] [N.m] for each leg XX in LF, RF, LH, RH: held over the step
  (zero-order hold), clipped to the URDF's effort limits; a push on the trunk, push.force,
  push.point, push.trunk_frame (cosim/plant/perturbations.py);
- outputs XX.f_n [N] (foot force sensor), XX.theta[1..3] [rad], XX.dtheta[1..3] [rad/s],
  XX.p_foot[1..3] [m] (foot centre, world), XX.r_foot[1..2] [m] (foot centre in the hip
  frame, x forward, y down), trunk.r[1..3] [m], trunk.rpy[1..3] [rad], trunk.v[1..3] [m/s],
  trunk.omega[1..3] [rad/s].  No output depends directly on an input (no feedthrough);
- parameters: comm_step [s] and substeps (physics step comm_step / substeps, the
  calculated parameter physics_step), the sensor's filter_tau [s] and release_floor [N],
  the start pose XX.theta_start[1..3] [rad] and base_height [m] (0: the lowest foot just
  touches the ground), and the settling before the start time: settle [s] under the PD
  hold law tau_j = settle_Kp[j] (XX.settle_theta_ref[j] - theta_j)
  + settle_Kd[j] (XX.settle_dtheta_ref[j] - dtheta_j), which is what the native master's
  settle phase applies (the controllers' own PD law with their initial references and
  their clocks stopped); the terrain (terrain.*, cosim/plant/terrain.py) and a payload (attached
  at the first step with t >= payload.time; with payload.time = 0 carried from the start:
  attached when the robot is placed, so that it settles with it, as in the native master).

Lifecycle.  The PyBullet client (DIRECT mode, one per instance) is created at
fmi2Instantiate and released at fmi2FreeInstance (the loader does not pool this FMU's
instances).  The settling is part of Initialization: in Initialization Mode the outputs are
those of the robot placed in the start pose and settled for `settle` seconds (with settle =
0: placed, at rest, f_n = 0), for the current parameter values.  The first output read there
prepares the robot (the parameters checked, the physics rebuilt if the step, the sensor or
the terrain changed, the robot placed and settled), and so does a read after a parameter
changed (the preparation is kept with the values of all parameters it was made for; one
made again starts from a fresh physics world, so that it gives the outputs of a first one
bit for bit); fmi2ExitInitializationMode prepares the robot only if no read did for the
final values.  Leaving Initialization Mode therefore changes no output: the outputs at the
start time are those read in Initialization Mode, the settled robot's.  A master that
exchanges in Initialization Mode (libcosim, OMSimulator) gives the controllers the settled
robot's values at their initialization; the project's fmpy SSP master passes them in its
exchange after it, before the first torques are read.  The controllers' start does not
depend on them (it is a function of their parameters), the torques read before the first
step do.  fmi2Reset gives a fresh instance (nothing
prepared).  An FMU state taken in Initialization Mode holds the preparation with the values
it was made for.
Every fmi2DoStep has the step size
comm_step or a whole multiple n of it (within relative 1e-9: n communication steps with the
inputs held); a step below 1e-6 comm_step (the rounding sliver of an accumulated t += h grid,
as OMSimulator's at t = 1.9999999999999 s) is a no-op with status OK; any other step size is
refused with fmi2Discard, the state intact.

Engines.  The class QuadrupedPlant runs on PyBullet (ENGINE "pybullet", the plant
cosim.plant.bullet_plant.Plant); QuadrupedPlantMuJoCo.fmu's adapter
(fmu_src/QuadrupedPlantMuJoCo/) is a subclass of it that sets ENGINE "mujoco" (the plant
cosim.plant.mujoco_plant.MujocoPlant, chosen by the bundled cosim.plant.engines), its own
MODEL_NAME and description: the variables, the preparation, the step and the FMU state are
this module's, one source for both engines.

Requirements: pybullet and numpy in the interpreter that runs the FMU (the host's Python,
or one the loader finds in which they import, docs/fmu-in-other-tools.md); without them
fmi2Instantiate fails with a message saying so.
"""

import importlib
import math
import operator
import os
import sys
import weakref

# This FMU's private prefix (fmu_base.py, "Private names"): in the FMU this module is
# <prefix>_quadruped_plant_fmu, the prefix _QuadrupedPlant_<hash>; in the sources _QuadrupedPlant.
PREFIX = __name__[:-len("_quadruped_plant_fmu")] if __name__.startswith("_") else "_QuadrupedPlant"
base = importlib.import_module(PREFIX + "_fmu_base")
_controller = importlib.import_module(PREFIX + "_lc_core.controller")
_interface = importlib.import_module(PREFIX + "_lc_core.interface")
LEGS, PARAMETER_DEFAULTS = _interface.LEGS, _interface.PARAMETER_DEFAULTS

MODEL_NAME = "QuadrupedPlant"
PACKAGE = PREFIX + "_cosim"                # resources/<prefix>_cosim/: the modules of cosim/plant/
URDF_RESOURCE = ("urdf", "quadruped.urdf")  # resources/urdf/quadruped.urdf
BUILD_INSTANCE = "dummyInstance"           # the instance pythonfmu's builder creates for to_xml



def _bundled(name):
    """A module of the plant that imports without pybullet (cosim/plant/sensor.py, terrain.py; bundled
    as PACKAGE.name): the sensor's and the terrain's defaults are this FMU's start values, so
    the FMU and the native master's scenario defaults are one value."""
    try:
        return importlib.import_module(f"{PACKAGE}.{name}")     # in the FMU
    except ImportError:
        return importlib.import_module(f"cosim.plant.{name}")   # building from the checkout


SENSOR_DEFAULTS = _bundled("sensor").SensorParams()
TERRAIN = _bundled("terrain")
TERRAIN_KINDS, TERRAIN_REALS, TERRAIN_INTEGERS = TERRAIN.FMU_KINDS, TERRAIN.FMU_REALS, TERRAIN.FMU_INTEGERS
THETA_DEFAULT = tuple(_controller.LegController(PARAMETER_DEFAULTS).theta)  # = the LC's input start values
KP_DEFAULT = tuple(PARAMETER_DEFAULTS[f"Kp[{j}]"] for j in (1, 2, 3))     # = the LC's default gains
KD_DEFAULT = tuple(PARAMETER_DEFAULTS[f"Kd[{j}]"] for j in (1, 2, 3))
JOINTS = ("hip", "knee", "ankle")
COMM_STEP = 0.001                           # [s] comm_step's start value, the DefaultExperiment's stepSize


# ------------------------------------------------------------------ the variables
def _parameters():
    P = base.parameter
    rows = [
        P("comm_step", "Real", "s", COMM_STEP,
          "Communication step size h: every fmi2DoStep has this step size or a whole multiple of it"),
        P("substeps", "Integer", None, 1, "Physics steps per communication step (physics step = comm_step / substeps)",
          1),
        base.calculated_parameter("physics_step", "Real", "s",
                                  "Fixed physics step of the engine, comm_step / substeps"),
        P("filter_tau", "Real", "s", SENSOR_DEFAULTS.filter_tau,
          "Foot force sensor: time constant of the first-order low-pass on the mean contact force (0 = off)", 0.0),
        P("release_floor", "Real", "N", SENSOR_DEFAULTS.release_floor,
          "Foot force sensor: with no contact during a step, f_n is set to 0 once it is below this", 0.0),
        P("base_height", "Real", "m", 0.0,
          "Start height of the trunk frame's origin; 0 = the lowest foot just touches the ground", 0.0),
        P("settle", "Real", "s", 0.0,
          "Settling before the start time (in Initialization Mode) under the PD hold law; 0 = none", 0.0),
        P("terrain.kind", "Integer", None, TERRAIN_KINDS.index(TERRAIN.DEFAULTS["kind"]),
          "The ground: " + ", ".join(f"{i} {k}" for i, k in enumerate(TERRAIN_KINDS)) + " (cosim/plant/terrain.py)",
          0, len(TERRAIN_KINDS) - 1),
        P("terrain.down", "Boolean", None, TERRAIN.DEFAULTS["direction"] == "down",
          "Slope, step, stairs: down (true) or up (false)"),
    ]
    rows.append(P("terrain.angle", "Real", "rad", math.radians(TERRAIN.DEFAULTS["angle_deg"]),
                  "Slope angle (terrain.kind 1: gravity tilted about y)", 0.0, math.pi / 6))
    rows += [P(f"terrain.{n}", "Real", u, TERRAIN.DEFAULTS[n], d, 0.0) for n, u, d in TERRAIN_REALS]
    rows += [P(f"terrain.{n}", "Integer", None, TERRAIN.DEFAULTS[n], d, 0) for n, d in TERRAIN_INTEGERS]
    rows += [P("payload.mass", "Real", "kg", 0.0, "Payload fixed to the trunk from payload.time on (0: none)", 0.0),
             P("payload.time", "Real", "s", 0.0, "When the payload is attached", 0.0)] + [
        P(f"payload.position[{j + 1}]", "Real", "m", 0.0, f"Payload position {ax} in the trunk frame")
        for j, ax in enumerate("xyz")]
    rows += [P(f"settle_Kp[{j + 1}]", "Real", "N.m/rad", KP_DEFAULT[j],
               f"Proportional gain of the settling PD hold law, {JOINTS[j]} joints") for j in range(3)]
    rows += [P(f"settle_Kd[{j + 1}]", "Real", "N.m.s/rad", KD_DEFAULT[j],
               f"Derivative gain of the settling PD hold law, {JOINTS[j]} joints") for j in range(3)]
    for leg in LEGS:
        rows += [P(f"{leg}.theta_start[{j + 1}]", "Real", "rad", THETA_DEFAULT[j],
                   f"Start angle theta{j + 1} of leg {leg} ({JOINTS[j]}, controller convention)") for j in range(3)]
        rows += [P(f"{leg}.settle_theta_ref[{j + 1}]", "Real", "rad", THETA_DEFAULT[j],
                   f"Reference angle theta{j + 1} of leg {leg} for the settling PD hold law") for j in range(3)]
        rows += [P(f"{leg}.settle_dtheta_ref[{j + 1}]", "Real", "rad/s", 0.0,
                   f"Reference speed dtheta{j + 1} of leg {leg} for the settling PD hold law") for j in range(3)]
    return rows


def _inputs():
    rows = [base.input_var(f"{leg}.tau[{j + 1}]", "Real", "N.m", 0.0,
                           f"Torque tau{j + 1} of leg {leg}'s {JOINTS[j]} joint (controller convention), held over "
                           "the step and clipped to the URDF's effort limit")
            for leg in LEGS for j in range(3)]
    rows += [base.input_var(f"push.force[{j + 1}]", "Real", "N", 0.0,
                            f"Push on the trunk, {ax} (world frame, or the trunk's with push.trunk_frame), held over "
                            "the step")
             for j, ax in enumerate("xyz")]
    rows += [base.input_var(f"push.point[{j + 1}]", "Real", "m", 0.0,
                            f"Where the push acts, {ax} in the trunk frame from the trunk's centre of mass")
             for j, ax in enumerate("xyz")]
    rows.append(base.input_var("push.trunk_frame", "Boolean", None, False,
                               "push.force is in the trunk frame (true) or the world frame (false)"))
    return rows


def _outputs():
    O = base.output
    rows = []
    names = ("femur from the downward vertical, + forward", "knee interior angle, pi = straight",
             "ankle interior angle, pi = straight")
    for leg in LEGS:
        rows.append(O(f"{leg}.f_n", "Real", "N",
                      f"Normal ground reaction force of leg {leg}'s foot, as the foot force sensor reads it"))
        rows += [O(f"{leg}.theta[{j + 1}]", "Real", "rad", f"Joint angle theta{j + 1} of leg {leg} ({names[j]})")
                 for j in range(3)]
        rows += [O(f"{leg}.dtheta[{j + 1}]", "Real", "rad/s", f"Joint angular speed dtheta{j + 1} of leg {leg}")
                 for j in range(3)]
        rows += [O(f"{leg}.p_foot[{j + 1}]", "Real", "m", f"{ax} of leg {leg}'s foot centre in the world frame")
                 for j, ax in enumerate("xyz")]
        rows += [O(f"{leg}.r_foot[{j + 1}]", "Real", "m",
                   f"{ax} of leg {leg}'s foot centre in its hip frame (trunk's sagittal plane)")
                 for j, ax in enumerate(("x (forward)", "y (down)"))]
    rows += [O(f"trunk.r[{j + 1}]", "Real", "m", f"{ax} of the trunk frame's origin in the world frame")
             for j, ax in enumerate("xyz")]
    rows += [O(f"trunk.rpy[{j + 1}]", "Real", "rad", f"Trunk {ax} angle")
             for j, ax in enumerate(("roll", "pitch", "yaw"))]
    rows += [O(f"trunk.v[{j + 1}]", "Real", "m/s", f"{ax} velocity of the trunk frame's origin, world frame")
             for j, ax in enumerate("xyz")]
    rows += [O(f"trunk.omega[{j + 1}]", "Real", "rad/s", f"Trunk angular velocity about the world {ax} axis")
             for j, ax in enumerate("xyz")]
    return rows


PARAMETERS = _parameters()
INPUTS = _inputs()
OUTPUTS = _outputs()
VARIABLES = PARAMETERS + INPUTS + OUTPUTS           # value reference = index
VR = {row.name: i for i, row in enumerate(VARIABLES)}
N_PARAM, N_INPUT = len(PARAMETERS), len(INPUTS)
FIRST_INPUT, FIRST_OUTPUT = N_PARAM, N_PARAM + N_INPUT
# the outputs read with the joint states (f_n, theta, dtheta: Plant.read_inputs), by index into
# OUTPUTS; the others (feet and trunk: Plant.feet_and_trunk) are read only when asked for
LEG_PART = [k for k, row in enumerate(OUTPUTS) if row.name.partition(".")[2].startswith(("f_n", "theta[", "dtheta["))]
BODY_PART = [k for k in range(len(OUTPUTS)) if k not in LEG_PART]
_PER_LEG = len(OUTPUTS) // (len(LEGS) + 1)          # 12 outputs per leg, then 12 of the trunk


# the parameters the robot's preparation (placement and settling) depends on: all of them (a
# payload with payload.time = 0 is carried from the start and settles with the robot)
PREPARATION = [row.name for row in PARAMETERS if row.causality == "parameter"]


def initial_dependencies(name):
    """Knowns an output (or the calculated parameter) depends on in Initialization Mode, where
    the outputs are those of the robot placed in the start pose and settled: with settle > 0
    every output depends on every parameter of the preparation (the step, the sensor, the
    terrain, the start pose, the settling's law); no input acts before the first step."""
    if name == "physics_step":
        return ("comm_step", "substeps")
    return tuple(PREPARATION)


# ------------------------------------------------------------------ the bundled plant
class BundleError(RuntimeError):
    pass


def _load_bundle(model_name, engine):
    """The bundled plant's class on an engine and its sensor module, imported under the
    private package name (the engine's package and numpy needed: a BundleError says so)."""
    try:
        importlib.import_module("numpy")
        importlib.import_module(engine)
    except ImportError as e:
        raise BundleError(
            f"{model_name} needs the Python package {e.name or engine} ({engine} and numpy) in the "
            f"interpreter that runs the FMU, Python {sys.version.split()[0]} at {sys.prefix}: {e}. "
            f"Install them there (python -m pip install {engine} numpy), or run the FMU from a Python "
            "host (fmpy, libcosimpy) whose interpreter has them") from None
    plant_class = importlib.import_module(PACKAGE + ".engines").plant_class(engine)
    return plant_class, importlib.import_module(PACKAGE + ".sensor")


def _close_plant(holder):
    """Release the engine's world, PyBullet's client (at fmi2FreeInstance: the instance is garbage-collected)."""
    plant = holder.get("plant")
    if plant is not None:
        plant.close()
        holder["plant"] = None


class QuadrupedPlant(base.FmuModel):
    MODEL_NAME = MODEL_NAME
    ENGINE = "pybullet"       # the physics engine (cosim.plant.engines) and its Python package
    VARIABLES = VARIABLES
    EVENTS = "Initialization: the placement of the robot and the result of its settling; sliver steps"
    STATE_VERSION = 4
    description = ("PyBullet plant of the emergent-gait quadruped (urdf/quadruped.urdf, bundled): joint torques "
                   "in; foot forces (sensor model), joint states in the leg controller's convention, feet and "
                   "trunk out. Needs the Python packages pybullet and numpy in the interpreter that runs it "
                   "(the host's Python, or in a host without Python the environment that built the FMU)")
    variable_step = False     # a fixed step: whole multiples of comm_step (and a rounding sliver); others: fmi2Discard
    default_experiment = dict(base.FmuModel.default_experiment, stepSize=repr(COMM_STEP))

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self._holder = {"plant": None}    # the Plant, reachable from the finalizer without self
        self._built_with = None           # (comm_step, substeps, filter_tau, release_floor) of the Plant
        self._prepared = None             # the parameter values (PARAMETERS order) the robot is prepared for
        self._stepped = False             # the physics world has stepped (or been restored) since it was built
        self._height = float("nan")       # trunk height of the last reset [m]
        self._out = [0.0] * len(OUTPUTS)  # the output values, in OUTPUTS order
        self._fresh = 0                   # the parts of _out read since the last change: 1 legs, 2 body
        self._call_outputs = None         # the outputs of the current get call
        resources = self.resources or os.path.dirname(os.path.abspath(__file__))
        if not os.path.isdir(os.path.join(resources, PACKAGE)):
            if self.instance_name == BUILD_INSTANCE:
                self._plant_class = None  # pythonfmu's builder: modelDescription only, no physics
                return
            raise BundleError(f"{self.MODEL_NAME}: the FMU's resources {resources} lack the bundled package {PACKAGE}")
        self._plant_class, self._sensor_mod = _load_bundle(self.MODEL_NAME, self.ENGINE)
        self.urdf = os.path.join(resources, *URDF_RESOURCE)
        self._build_plant(self._plant_config())
        weakref.finalize(self, _close_plant, self._holder)

    # ------------------------------------------------------------- the Plant
    @property
    def plant(self):
        return self._holder["plant"]

    def _plant_config(self):
        v = self.value
        return (float(v("comm_step")), int(v("substeps")), float(v("filter_tau")), float(v("release_floor")),
                self._terrain())

    def _terrain(self):
        """The terrain parameters as cosim.plant.terrain takes them (a tuple of items: hashable)."""
        v = self.value
        t = dict(TERRAIN.DEFAULTS, kind=TERRAIN_KINDS[int(v("terrain.kind"))],
                 direction="down" if v("terrain.down") else "up")
        t.update({n: float(v(f"terrain.{n}")) for n, _, _ in TERRAIN_REALS})
        t["angle_deg"] = math.degrees(float(v("terrain.angle")))
        t.update({n: int(v(f"terrain.{n}")) for n, _ in TERRAIN_INTEGERS})
        return tuple(t.items())

    def _build_plant(self, config):
        comm_step, substeps, filter_tau, release_floor, terrain = config
        sensor = self._sensor_mod.SensorParams(filter_tau=filter_tau, release_floor=release_floor)
        old = self._holder["plant"]
        if old is not None:
            old.close()
            self._holder["plant"] = None
        self._holder["plant"] = self._plant_class(urdf=self.urdf, comm_step=comm_step, substeps=substeps,
                                                  sensor=sensor, terrain=dict(terrain))
        self._payload = None             # (time, mass, position) to attach, set at initialization
        self._built_with = config
        self._prepared = None
        self._stepped = False
        self._fresh = 0

    def _place(self):
        """Reset the robot to the start pose of the current parameters."""
        theta = {leg: tuple(self.value(f"{leg}.theta_start[{j + 1}]") for j in range(3)) for leg in LEGS}
        h = float(self.value("base_height"))
        self._height = self.plant.reset(theta, base_height=None if h == 0.0 else h)
        self._fresh = 0

    def _check_parameters(self):
        """Raise ModelError naming the first invalid parameter."""
        v = self.value
        h = v("comm_step")
        if not h > 0.0:
            raise base.ModelError(f"parameter comm_step = {h!r} s must be > 0")
        n = v("substeps")
        if not 1 <= n <= 1000:
            raise base.ModelError(f"parameter substeps = {n!r} must lie in [1, 1000]")
        for name in ("filter_tau", "release_floor", "base_height", "settle", "payload.mass", "payload.time",
                     "terrain.angle", *(f"terrain.{n}" for n, _, _ in TERRAIN_REALS)):
            if v(name) < 0.0:
                raise base.ModelError(f"parameter {name} = {v(name)!r} must be >= 0")
        if not 0 <= v("terrain.kind") < len(TERRAIN_KINDS):
            raise base.ModelError(f"parameter terrain.kind = {v('terrain.kind')!r} must be one of "
                                  + ", ".join(f"{i} ({k})" for i, k in enumerate(TERRAIN_KINDS)))
        if not v("terrain.friction") > 0.0:
            raise base.ModelError(f"parameter terrain.friction = {v('terrain.friction')!r} must be > 0")

    def _prepare(self):
        """The robot ready to start, for the current parameter values: the parameters checked
        (ModelError), the physics rebuilt if its configuration changed or it has stepped since
        it was built (so that every preparation starts from a fresh world), the robot placed
        and settled.  Nothing to do if it is prepared for these values already."""
        key = tuple(self.values[:N_PARAM])
        if key == self._prepared:
            return
        self._prepared = None
        self._check_parameters()
        config = self._plant_config()
        if config != self._built_with or self._stepped:
            self._build_plant(config)
        self._place()
        v, position = self.value, tuple(self.value(f"payload.position[{j + 1}]") for j in range(3))
        self._payload = (v("payload.time"), v("payload.mass"), position) if v("payload.mass") > 0.0 else None
        if self._payload is not None and self.plant.payload_due(self._payload[0], None):   # settles with it
            self.plant.attach_payload(*self._payload[1:])
            self._payload = None
        n = self._settle()
        self._prepared = key
        pos = self.plant.trunk().position
        self.event(f"placed the robot at trunk height {self._height:.6g} m; "
                   + (f"settled for {n} steps ({n * self.value('comm_step'):.6g} s): " if n else "no settling: ")
                   + f"trunk at ({pos[0]:.6g}, {pos[1]:.6g}, {pos[2]:.6g}) m, f_n = "
                   + ", ".join(f"{v:.4g}" for v in self.plant.foot_forces().values()) + " N")

    def _settle(self):
        """The settling before the start time: `settle` seconds under the PD hold law."""
        v = self.value
        n = int(round(v("settle") / v("comm_step")))
        if n <= 0:
            return 0
        self._stepped = True
        kp = [v(f"settle_Kp[{j + 1}]") for j in range(3)]
        kd = [v(f"settle_Kd[{j + 1}]") for j in range(3)]
        ref = {leg: ([v(f"{leg}.settle_theta_ref[{j + 1}]") for j in range(3)],
                     [v(f"{leg}.settle_dtheta_ref[{j + 1}]") for j in range(3)]) for leg in LEGS}
        plant = self.plant
        taus = {}
        for _ in range(n):
            legs = plant.read_legs()
            for leg in LEGS:
                th, dth, _ = legs[leg]
                tr, dr = ref[leg]
                # the same expression as the controller's PD law (lc_core get_action, eq. 4.12)
                taus[leg] = (kp[0] * (tr[0] - th[0]) + kd[0] * (dr[0] - dth[0]),
                             kp[1] * (tr[1] - th[1]) + kd[1] * (dr[1] - dth[1]),
                             kp[2] * (tr[2] - th[2]) + kd[2] * (dr[2] - dth[2]))
            plant.set_torques(taus)
            plant.step()
        self._fresh = 0
        return n

    def _output_values(self, body=True):
        """The output values, the list held by the instance (OUTPUTS order): the legs' part
        read after each change, the feet and trunk too if body; what was read is kept until
        the next change (step, placement, state restored)."""
        fresh = self._fresh
        if not fresh & 1:
            out, n = self._out, _PER_LEG
            for k, row in enumerate(self.plant.read_inputs()):     # (f_n, theta[1..3], dtheta[1..3])
                out[n * k:n * k + 7] = row
            fresh |= 1
        if body and not fresh & 2:
            world, hip, trunk = self.plant.feet_and_trunk()
            out, n = self._out, _PER_LEG
            for k, leg in enumerate(LEGS):
                out[n * k + 7:n * k + 10] = world[leg]
                out[n * k + 10:n * k + 12] = hip[leg]
            out[4 * n:] = (*trunk.position, *trunk.rpy, *trunk.velocity, *trunk.angular_velocity)
            fresh |= 2
        self._fresh = fresh
        return self._out

    # ------------------------------------------------------------- get
    def begin_get(self):
        self._call_outputs = None

    def _current_outputs(self):
        """The outputs (before initialization: of the robot prepared for the current
        parameters, placed and settled); errors logged once per get call, the outputs then NaN."""
        if self._call_outputs is None:
            outs = None
            if self.plant is None:
                self.error(f"{self.MODEL_NAME}: no physics in this instance")
            else:
                try:
                    if not self.initialized:
                        self._prepare()
                    outs = self._output_values()
                except (base.ModelError, ValueError, KeyError) as e:
                    self.error(f"initial outputs cannot be computed: {e}")
                except Exception as e:  # noqa: BLE001  (an engine's failure: logged, never raised)
                    self.error(f"getReal: the physics failed: {type(e).__name__}: {e}")
            self._call_outputs = outs or [float("nan")] * len(OUTPUTS)
        return self._call_outputs

    def getter(self, vr, var):
        if var.name == "physics_step":
            return lambda: (self.value("comm_step") / self.value("substeps") if self.value("substeps")
                            else float("nan"))
        return lambda k=vr - FIRST_OUTPUT: self._current_outputs()[k]

    def fast_getters(self):
        body = set(BODY_PART)
        return [None] * FIRST_OUTPUT + [lambda k=k, b=(k in body): self._output_values(b)[k]
                                        for k in range(len(OUTPUTS))]

    def fast_reader(self, vrs):
        # the outputs asked together, from one _output_values() (a slice when consecutive);
        # the feet and trunk are read only if one of them is asked
        idx = [vr - FIRST_OUTPUT for vr in vrs]
        body = not set(idx) <= set(LEG_PART)
        if idx == list(range(idx[0], idx[0] + len(idx))):
            a, b = idx[0], idx[0] + len(idx)
            return lambda: self._output_values(body)[a:b]

        pick = operator.itemgetter(*idx)      # (two or more: one is a slice above)
        return lambda: list(pick(self._output_values(body)))

    def value_outputs(self):
        # the legs' part (f_n, theta, dtheta), read after every step as get_real reads it; the
        # feet and the trunk stay with the model's get (read only when asked)
        pick = operator.itemgetter(*LEG_PART)

        def read():
            return pick(self._output_values(False))
        return [FIRST_OUTPUT + k for k in LEG_PART], 0, read, {}, read, 0

    # ------------------------------------------------------------- lifecycle
    def initialize(self):
        if self.plant is None:
            raise base.ModelError(f"{self.MODEL_NAME}: no physics in this instance")
        self._prepare()              # nothing more if a read in Initialization Mode prepared it for these values
        self._stepped = True         # (the world steps from here on)
        self.time = self.start_time
        # (not logged at instantiation: pythonfmu 0.7's fmi2Reset mishandles a message logged in __init__)
        self.event(f"physics: {self.ENGINE} {sys.modules[self.ENGINE].__file__}, numpy {sys.modules['numpy'].__file__} "
                   f"(Python {sys.version.split()[0]}, {sys.prefix})")

    def fixed_step(self):
        return self.value("comm_step")

    def step(self, t, h):
        vals, a = self.values, FIRST_INPUT
        tau = (vals[a:a + 3], vals[a + 3:a + 6], vals[a + 6:a + 9], vals[a + 9:a + 12])     # LEGS order
        try:
            self.plant.set_torques(tau)
            self._perturb(t, vals[a + 12:a + 15], vals[a + 15:a + 18], vals[a + 18])
            self.plant.step()
        except Exception as e:   # noqa: BLE001  (an engine's failure: PyBullet's lost connection, ...)
            raise base.ModelError(f"the physics failed: {type(e).__name__}: {e}") from None
        finally:
            self._fresh = 0
        self.time = t + h

    def _perturb(self, t, force, point, trunk_frame):   # the push over this step; the payload once due
        self.plant.set_external_force(force, point, "trunk" if trunk_frame else "world")
        if self._payload is not None and self.plant.payload_due(self._payload[0], t):
            self.plant.attach_payload(*self._payload[1:])
            self._payload = None

    def sliver_step(self, t, h):
        self.time = t + h

    # ------------------------------------------------------------- FMU state
    def model_state(self):
        return {"time": self.time, "built_with": list(self._built_with),
                "height": None if self._height != self._height else self._height,      # NaN: not measured yet
                "prepared": None if self._prepared is None else list(self._prepared),
                "plant": self.plant.to_state()}

    def restore_model_state(self, state):
        if self.plant is None:
            raise base.ModelError(f"{self.MODEL_NAME}: no physics in this instance")
        c = state["built_with"]
        config = (float(c[0]), int(c[1]), float(c[2]), float(c[3]), tuple(tuple(kv) for kv in c[4]))
        if config != self._built_with:
            self._build_plant(config)
        self.plant.from_state(state["plant"])
        self.time = float(state["time"])
        self._height = float("nan") if state["height"] is None else float(state["height"])   # None: not yet measured
        prepared = state["prepared"]
        self._prepared = None if prepared is None else tuple(prepared)
        self._stepped = True         # a restored world: a later preparation starts from a fresh one
        self._fresh = 0

    # ------------------------------------------------------------- modelDescription
    def initial_dependencies(self, name):
        return initial_dependencies(name)
