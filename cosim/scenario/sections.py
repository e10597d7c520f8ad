"""The scenario's sections (cosim.scenario.model): one frozen dataclass per TOML table, each
field with its check (check(): a finite number in a range), built from a table with every
bad value reported (build_section, build_controller).

The fields of Start, Coordination, Robot and Controller are their sources' names, written
out so that they can be found: lc_core.interface.LEGS, lc_core.coordination.PARAMETERS
(but beta), cosim.robot.design.ROBOT_PARAMETERS and the controller's parameters of
lc_core.interface.PARAMETERS; tests/test_scenario_sections.py checks that they agree.
"""

import dataclasses
import math
from dataclasses import dataclass, field

from cosim.plant import terrain
from cosim.plant.engines import ENGINES
from cosim.robot.design import PARAMETERS_BY_NAME
from lc_core import coordination as lc_coordination
from lc_core import params as lc_params
from lc_core.interface import PARAMETER_DEFAULTS, PARAMETERS

# FMU parameters the scenario does not set: l[j] come from the URDF, the start phase from [start]
NOT_SCENARIO = ("l[1]", "l[2]", "l[3]", "phi_start", "stance_start")


# ------------------------------------------------------------------ checked fields
def check(lo=None, hi=None, lo_open=False, integer=False, length=None):
    """A section field's check: a finite number in [lo, hi] (lo excluded with lo_open); with
    length, a list of that many finite numbers (a vector)."""
    return field(metadata={"lo": lo, "hi": hi, "lo_open": lo_open, "integer": integer, "length": length})


def choice(*choices):
    """A string field's check: one of choices (none given: any string)."""
    return field(metadata={"choices": choices})


def convert(path, v, typ, meta, problems):
    """The value of a field as its type, or None with a message appended to problems."""
    if typ is str:
        choices = meta.get("choices")
        if not isinstance(v, str) or (choices and v not in choices):
            problems.append(f"scenario value {path} = {v!r} must be "
                            + (f"one of {', '.join(choices)}" if choices else "a string"))
            return None
        return v
    if typ is tuple:
        n = meta["length"]
        if not isinstance(v, (list, tuple)) or len(v) != n:
            problems.append(f"scenario value {path} = {v!r} must be a list of {n} numbers")
            return None
        out = tuple(convert(f"{path}[{i + 1}]", x, float, {}, problems) for i, x in enumerate(v))
        return None if None in out else out
    if typ is bool:
        if not isinstance(v, bool):
            problems.append(f"scenario value {path} = {v!r} must be true or false")
            return None
        return v
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        problems.append(f"scenario value {path} = {v!r} is not a finite number")
        return None
    lo, hi = meta.get("lo"), meta.get("hi")
    if (typ is int or meta.get("integer")) and int(v) != v:
        problems.append(f"scenario value {path} = {v!r} must be an integer")
        return None
    if lo is not None and (v <= lo if meta.get("lo_open") else v < lo):
        problems.append(f"scenario value {path} = {v!r} must be {'>' if meta.get('lo_open') else '>='} {lo}")
        return None
    if hi is not None and v > hi:
        problems.append(f"scenario value {path} = {v!r} must be <= {hi}")
        return None
    return int(v) if typ is int else float(v)


def build_section(cls, name, table, problems):
    """A section from its TOML table; None (and messages in problems) if a value is bad."""
    values = {}
    ok = True
    for f in dataclasses.fields(cls):
        path = f"{name}.{f.name}"
        if f.name not in table:
            problems.append(f"scenario value {path} is missing")
            ok = False
            continue
        v = convert(path, table[f.name], f.type, f.metadata, problems)
        ok = ok and v is not None
        values[f.name] = v
    if not ok:
        return None
    section = cls(**values)
    if hasattr(section, "problems"):            # checks across a section's fields
        problems.extend(section.problems())
    return section


# ------------------------------------------------------------------ the sections
# the latencies between the plant and the controllers (sim.NAME, seconds, whole steps)
DELAYS = ("actuation_delay", "joint_state_delay", "force_delay")


@dataclass(frozen=True)
class Sim:
    duration: float = check(0.0, lo_open=True)          # s, simulated time
    comm_step: float = check(0.0, 0.05, lo_open=True)   # s, fixed communication step
    output_interval: float = check(0.0, lo_open=True)   # s, sampling of results.csv
    warmup: float = check(0.0)                          # s, excluded from the gait figures
    settle: float = check(0.0)                          # s, before t = 0, controllers' clocks stopped
    engine: str = choice(*ENGINES)                      # the plant's physics engine (cosim/plant/engines.py)
    actuation_delay: float = check(0.0)                 # s, torques applied this late (whole steps)
    joint_state_delay: float = check(0.0)               # s, theta, dtheta read this late (whole steps)
    force_delay: float = check(0.0)                     # s, f_n read this late (whole steps)

    def problems(self):
        out = []
        if self.output_interval < self.comm_step:
            out.append(f"scenario value sim.output_interval = {self.output_interval} must be >= "
                       f"sim.comm_step = {self.comm_step}")
        for name in DELAYS:
            d = getattr(self, name)
            n = d / self.comm_step
            if abs(n - round(n)) > 1e-9 * max(1.0, n):
                out.append(f"scenario value sim.{name} = {d!r} s must be a whole multiple of sim.comm_step = "
                           f"{self.comm_step!r} s (a delay of whole communication steps: 0, "
                           f"{self.comm_step!r}, {2 * self.comm_step!r}, ...)")
        return out

    def delay_steps(self, name):
        """The delay sim.NAME (actuation_delay, joint_state_delay, force_delay) in communication steps."""
        return int(round(getattr(self, name) / self.comm_step))

    def latency_report(self) -> dict:
        """summary.json's `latency`: each delay in seconds and in communication steps."""
        out = {}
        for name in DELAYS:
            out[f"{name}_s"] = getattr(self, name)
            out[f"{name}_steps"] = self.delay_steps(name)
        return out

    @property
    def n_steps(self):
        """Communication steps of the walk (t = 0 to duration)."""
        return int(round(self.duration / self.comm_step))

    @property
    def record_every(self):
        """Communication steps per recorded sample (output_interval)."""
        return max(1, int(round(self.output_interval / self.comm_step)))

    @property
    def settle_steps(self):
        return int(round(self.settle / self.comm_step))


@dataclass(frozen=True)
class PlantSection:
    substeps: int = check(1, 1000, integer=True)        # physics steps per communication step
    filter_tau: float = check(0.0)                      # s, foot force sensor low-pass (0 = off)
    release_floor: float = check(0.0)                   # N, sensor forced to 0 below this off the ground


@dataclass(frozen=True)
class Fall:
    min_height: float = check(0.0, lo_open=True)        # m, trunk height below which the robot fell
    max_tilt_deg: float = check(0.0, 180.0, lo_open=True)  # deg, roll or pitch beyond which it fell

    def status(self, t, z, roll, pitch):
        """The fall test of every master, at the recorded samples: None while standing,
        else the status string of the fall (trunk height z [m], roll, pitch [rad] at t [s])."""
        max_tilt = math.radians(self.max_tilt_deg)
        if z < self.min_height or abs(roll) > max_tilt or abs(pitch) > max_tilt:
            return (f"fell at t = {t:.3f} s: trunk height {z:.3f} m, roll {math.degrees(roll):.1f} deg, "
                    f"pitch {math.degrees(pitch):.1f} deg")
        return None


# initial phase of each leg as a fraction of the cycle (0 = lift-off, 1 - beta = touchdown);
# the fields are lc_core.interface.LEGS (tests/test_scenario_sections.py)
@dataclass(frozen=True)
class Start:
    LF: float = check(0.0, 1.0)
    RF: float = check(0.0, 1.0)
    LH: float = check(0.0, 1.0)
    RH: float = check(0.0, 1.0)


# The start phase sets of the basin checks (issue 16: "the same pattern from at least 4 of
# 5 start phase sets"): the default's staggered stance first, then all four legs in phase
# at the stance's end, then three spread sets.  `cosim tune --start-sets N` scores each
# trial over the first N; `cosim sweep --start-sets N` walks from them.
START_SETS = (
    {"LF": 0.75, "RF": 0.25, "LH": 1.0, "RH": 0.5},
    {"LF": 1.0, "RF": 1.0, "LH": 1.0, "RH": 1.0},
    {"LF": 0.3, "RF": 0.8, "LH": 0.55, "RH": 0.05},
    {"LF": 0.9, "RF": 0.4, "LH": 0.4, "RH": 0.9},
    {"LF": 0.6, "RF": 0.1, "LH": 0.85, "RH": 0.35},
)
# The order in which `cosim tune --start-sets N` takes them.  From START_SETS[1] (all legs in
# phase) the left and right legs of this left-right symmetric robot stay in step for ever
# in a deterministic simulation (measured: RF's offset 0.000 and LH = RH in every walk):
# it can fail a basin check but cannot tell two trials apart, so a tuner walks it last.
# Studies whose study.toml has no start_order were made with LEGACY_START_ORDER.
TUNE_START_ORDER = (0, 2, 3, 4, 1)
LEGACY_START_ORDER = (0, 1, 2, 3, 4)


# coordination.enabled couples the legs through Coordination.fmu (the rules of
# lc_core.coordination); the rules' parameters are its keys, defaults from the core
# (lc_core.coordination.DEFAULTS), except beta, which is the hind legs' controller beta.
COORDINATION_KEYS = tuple(p.name for p in lc_coordination.PARAMETERS if p.name != "beta")


def coordination_check(name):
    """The check of a coordination field: the range of the core's parameter `name`."""
    p = next(p for p in lc_coordination.PARAMETERS if p.name == name)
    return check(p.lo, p.hi, p.lo_open)


def robot_check(name):
    """The check of a robot field: the closed range of cosim.robot.design's value `name`."""
    p = PARAMETERS_BY_NAME[name]
    return check(p.lo, p.hi)


@dataclass(frozen=True)
class Coordination:
    enabled: bool = field(metadata={})
    chi_swing: float = coordination_check("chi_swing")
    chi_touchdown: float = coordination_check("chi_touchdown")
    window_touchdown: float = coordination_check("window_touchdown")
    omega_swing: float = coordination_check("omega_swing")
    chi_contra: float = coordination_check("chi_contra")
    chi_descend: float = coordination_check("chi_descend")

    def problems(self):
        """The core's checks (lc_core.coordination.validate), for what the fields' ranges miss."""
        try:
            lc_coordination.validate({**dataclasses.asdict(self), "beta": 0.5})
        except lc_params.ParameterError as e:
            return [f"invalid coordination value: {e}"]
        return []


# The robot's named values (cosim.robot.design.ROBOT_PARAMETERS: defaults, SI units, closed
# ranges: robot_check)
@dataclass(frozen=True)
class Robot:
    hip_x: float = robot_check("hip_x")
    hip_y: float = robot_check("hip_y")
    hip_z: float = robot_check("hip_z")
    trunk_mass: float = robot_check("trunk_mass")
    trunk_lx: float = robot_check("trunk_lx")
    trunk_ly: float = robot_check("trunk_ly")
    trunk_lz: float = robot_check("trunk_lz")
    trunk_pod_ly: float = robot_check("trunk_pod_ly")
    trunk_pod_mass_share: float = robot_check("trunk_pod_mass_share")
    trunk_inertia_scale: float = robot_check("trunk_inertia_scale")
    com_x: float = robot_check("com_x")
    com_y: float = robot_check("com_y")
    com_z: float = robot_check("com_z")
    femur_mass: float = robot_check("femur_mass")
    tibia_mass: float = robot_check("tibia_mass")
    metatarsus_mass: float = robot_check("metatarsus_mass")
    foot_mass: float = robot_check("foot_mass")
    l1: float = robot_check("l1")
    l2: float = robot_check("l2")
    l3: float = robot_check("l3")
    foot_radius: float = robot_check("foot_radius")
    foot_lateral_friction: float = robot_check("foot_lateral_friction")
    foot_spinning_friction: float = robot_check("foot_spinning_friction")
    foot_rolling_friction: float = robot_check("foot_rolling_friction")
    foot_restitution: float = robot_check("foot_restitution")
    foot_contact_stiffness: float = robot_check("foot_contact_stiffness")
    foot_contact_damping: float = robot_check("foot_contact_damping")
    joint_effort: float = robot_check("joint_effort")
    joint_damping: float = robot_check("joint_damping")
    joint_armature: float = robot_check("joint_armature")


@dataclass(frozen=True)
class Terrain:
    """The ground (cosim/plant/terrain.py builds it): kind and the values of that kind."""
    kind: str = choice(*terrain.KINDS)
    friction: float = check(0.0, 5.0, lo_open=True)     # ground friction (times the foot pad's)
    direction: str = choice(*terrain.DIRECTIONS)        # slope, step, stairs: up or down
    angle_deg: float = check(0.0, 30.0)                 # slope [deg]
    position: float = check(0.0)                        # m ahead of the start: where a step, stairs, rough patch begin
    height: float = check(0.0, 0.2)                     # step height [m]
    rise: float = check(0.0, 0.2)                       # stairs: rise [m] of each step
    run: float = check(0.0, 2.0)                        # stairs: run [m] of each step
    count: int = check(0, 100, integer=True)            # stairs: number of steps
    cell: float = check(0.0, 1.0, lo_open=True)         # rough, heightfield: cell size [m]
    height_range: float = check(0.0, 0.2)               # rough: vertex heights uniform in [0, height_range] [m]
    length: float = check(0.0, 20.0)                    # rough: patch length along x [m]
    seed: int = check(0, 2**31 - 1, integer=True)       # rough: random seed
    file: str = choice()                                # heightfield: CSV or PNG file ("" none)
    scale: float = check(0.0)                           # heightfield: m per CSV unit / per full grey level

    def problems(self):
        out = []
        needs = {"slope": ("angle_deg",), "step": ("height", "position"), "stairs": ("rise", "run", "count"),
                 "rough": ("height_range", "length", "position"), "heightfield": ("scale", "position")}
        for name in needs.get(self.kind, ()):
            if not getattr(self, name) > 0:
                out.append(f"scenario value terrain.{name} = {getattr(self, name)!r} must be > 0 for "
                           f"terrain.kind = {self.kind!r}")
        if self.kind == "heightfield" and not self.file:
            out.append("terrain.kind = 'heightfield' needs terrain.file (a CSV or PNG file of heights)")
        if self.kind == "heightfield" and self.file:
            try:
                terrain.heights_from_file(self.file, self.scale)
            except terrain.TerrainError as e:
                out.append(str(e))
        return out


@dataclass(frozen=True)
class Push:
    """A push on the trunk: `force` [N] held from `time` [s] for `duration` [s], its vector
    in the world or the trunk frame, at `point` [m] of the trunk frame from its CoM."""
    time: float = check(0.0)
    duration: float = check(0.0, 10.0, lo_open=True)
    force: tuple = check(length=3)
    frame: str = choice("world", "trunk")
    point: tuple = check(length=3)

    @property
    def impulse(self):
        """|force| duration [N.s]."""
        return math.sqrt(sum(f * f for f in self.force)) * self.duration


PUSH_DEFAULTS = {"frame": "world", "point": [0.0, 0.0, 0.0]}


@dataclass(frozen=True)
class Payload:
    """A mass fixed to the trunk from `time` on (mass 0: none)."""
    mass: float = check(0.0, 50.0)                      # kg
    position: tuple = check(length=3)                   # m, in the trunk link's frame
    time: float = check(0.0)                            # s


@dataclass(frozen=True)
class Stall:
    """The walk stalls when, for window_s, the trunk advances less than min_progress_m and no
    leg switches phase (window_s = 0: never)."""
    window_s: float = check(0.0)
    min_progress_m: float = check(0.0)


@dataclass(frozen=True)
class Ablation:
    """Ablations: switched off by default, never part of the seed's controller.
    timed_transitions: the baseline whose phases are timed by the oscillator alone (swing to
    stance at phi_AEP, stance to swing at 2 pi, f_n ignored; cosim/adaptation/timed_baseline.py)."""
    timed_transitions: bool = field(metadata={})


@dataclass(frozen=True)
class Adaptation:
    """Opt-in additions to the seed's controller (off by default), each through chi_mod (the
    seed's rules unchanged).  weight_threshold: the unloading thresholds scale with the weight
    the feet measure, a mean over tau_s, outside a dead band that leaves the nominal weight's
    walk bit for bit the seed's controller's (cosim/adaptation/weight_threshold.py); load_threshold: each
    leg's unloading threshold follows its own mean load over tau_s (cosim/adaptation/load_threshold.py),
    and supersedes weight_threshold."""
    weight_threshold: bool = field(metadata={})
    load_threshold: bool = field(metadata={})
    tau_s: float = check(0.0, 600.0, lo_open=True)


@dataclass(frozen=True)
class Inhibition:
    """The swing inhibition (on in the default scenario): a swinging leg suppresses the
    lift-off of its contralateral neighbour (chi_contra) and, a fore leg, of the hind leg of
    its side (chi_descend), through their chi_mod: Cruse's rule 1 towards those neighbours,
    the coordination's contralateral and descending terms (lc_core/coordination.py), added to
    what [coordination] gives.  In the locked diagonal-sequence walk no leg reaches its
    unloading threshold while such a neighbour swings, so the walk is the seed's controller's
    (its records differ only in chi); after a push or a step it keeps the legs from falling
    into a bound or a pace (docs/robustness.md)."""
    enabled: bool = field(metadata={})
    chi_contra: float = coordination_check("chi_contra")
    chi_descend: float = coordination_check("chi_descend")


SECTIONS = {"sim": Sim, "plant": PlantSection, "fall": Fall, "start": Start, "robot": Robot,
            "coordination": Coordination, "terrain": Terrain, "payload": Payload, "stall": Stall,
            "ablation": Ablation, "adaptation": Adaptation, "inhibition": Inhibition}


# ------------------------------------------------------------------ the controller
def _controller_layout():
    """{scenario key: FMU names}: scalars map to themselves, arrays (Kp, Kd) to X[1]..X[3]."""
    layout = {}
    for p in PARAMETERS:
        if p.name in NOT_SCENARIO:
            continue
        layout.setdefault(p.name.split("[")[0], []).append(p.name)
    return {k: tuple(v) for k, v in layout.items()}


CONTROLLER_KEYS = _controller_layout()
ARRAY_PARAMS = tuple(k for k, names in CONTROLLER_KEYS.items() if names != (k,))


def controller_defaults():
    """The controller table of the core's defaults (lc_core.params): scalars and 3-lists."""
    return {k: ([PARAMETER_DEFAULTS[n] for n in names] if k in ARRAY_PARAMS else PARAMETER_DEFAULTS[names[0]])
            for k, names in CONTROLLER_KEYS.items()}


# One leg's controller parameters (the seed's symbols; Kp, Kd as (hip, knee, ankle) tuples);
# the fields are CONTROLLER_KEYS (tests/test_scenario_sections.py)
@dataclass(frozen=True)
class Controller:
    beta: float
    T_sw: float
    L_str: float
    H: float
    dy_AEP: float
    chi_hat: float
    h_tc: float
    a1: float
    a_td: float
    a_m: float
    a_d: float
    kappa: float
    Kp: tuple
    Kd: tuple

    def fmu_params(self):
        """The controller's parameters by FMU name (Kp[1], ...), without l[j] and the start phase."""
        out = {}
        for k, names in CONTROLLER_KEYS.items():
            v = getattr(self, k)
            out.update(zip(names, v) if k in ARRAY_PARAMS else ((k, v),))
        return out


def build_controller(table, path_of, problems):
    """(Controller, ok) from a full table; a bad value is reported in problems and
    replaced by the core's default (ok False), so that the other values can still be
    checked.  path_of(key) names the table a key came from (controller or controller.LF)."""
    defaults = controller_defaults()
    values = {}
    ok = True
    for k, names in CONTROLLER_KEYS.items():
        path = path_of(k)
        if k not in table:
            problems.append(f"scenario value {path}.{k} is missing")
            v = None
        elif k in ARRAY_PARAMS:
            v = table[k]
            if not isinstance(v, (list, tuple)) or len(v) != len(names):
                problems.append(f"scenario value {path}.{k} = {v!r} must be a list of {len(names)} numbers")
                v = None
            else:
                v = tuple(convert(f"{path}.{n}", x, float, {}, problems) for n, x in zip(names, v))
                v = None if None in v else v
        else:
            v = convert(f"{path}.{k}", table[k], float, {}, problems)
        if v is None:
            ok = False
            v = tuple(defaults[k]) if k in ARRAY_PARAMS else defaults[k]
        values[k] = v
    return Controller(**values), ok


def build_pushes(value, problems):
    """The [[push]] tables as Push sections in time order (frame and point optional); None
    entries for bad ones (their problems in problems)."""
    if not isinstance(value, (list, tuple)) or not all(isinstance(t, dict) for t in value):
        problems.append(f"scenario value push = {value!r} must be a list of tables ([[push]])")
        return ()
    out = []
    for i, table in enumerate(value):
        unknown = set(table) - {f.name for f in dataclasses.fields(Push)}
        if unknown:
            problems.append(f"unknown scenario key(s) push.{i + 1}.{', '.join(sorted(unknown))}")
        push = build_section(Push, f"push.{i + 1}", {**PUSH_DEFAULTS, **table}, problems)
        if push is not None:
            out.append(push)
    return tuple(sorted(out, key=lambda p: p.time))
