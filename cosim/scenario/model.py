"""Walk scenarios, typed: a TOML file with defaults (default_scenario.toml), an optional
scenario file, command-line overrides, validated before anything starts.

    sc = Scenario.load(path, ["beta=0.7", "sim.duration=5"])     # or urdf=FILE: an explicit robot
    sc.spec (the robot's RobotSpec, resolved from the robot values), sc.spec.l,
    sc.sim.duration, sc.plant.substeps, sc.fall.min_height, sc.start.LF,
    sc.controller.beta (the four legs' common values), sc.controllers["LF"].Kp (one leg's),
    sc.coordination.enabled

Sections (frozen dataclasses, cosim/scenario/sections.py): sim, plant, fall, start,
controller (+ controllers per leg), robot, coordination.  The controller's defaults are the
core's (lc_core.params, through lc_core.interface.PARAMETER_DEFAULTS): the TOML's
[controller] table holds only values that differ from them, and a [controller.LF] (RF, LH,
RH) table overrides values for one leg.  The robot's defaults are
cosim.robot.design.ROBOT_PARAMETERS' ([robot] holds overrides).

Names in overrides (--set NAME=VALUE):
- a controller parameter by its FMU name, for the four legs: beta, T_sw, L_str, H, dy_AEP,
  chi_hat, h_tc, a1, a_td, a_m, a_d, kappa, Kp[1]..Kp[3], Kd[1]..Kd[3] (or Kp=[a,b,c]);
- one leg's controller parameter: controller.LF.beta, controller.RH.Kp[2];
- any other value by its dotted path: sim.duration, plant.substeps, start.LF, ...

Loading resolves the robot once (the URDF of the [robot] values, or an explicit one) and
validates every value against it; a Scenario is always resolved and valid.  Validation
reports every problem at once: ScenarioError.problems lists them all.
Adding a key to a section (sim, plant, fall, coordination): a field (with its check) in
the section's dataclass (cosim/scenario/sections.py) and its default value in
default_scenario.toml.
"""

import copy
import dataclasses
import functools
import math
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from cosim.plant import terrain
from cosim.plant.sensor import SensorParams
from cosim.plant.urdf import RobotSpec, load_robot
from cosim.robot.design import ROBOT_PARAMETERS, RobotValueError, urdf_for
from cosim.scenario import named as named_scenarios
from cosim.scenario.errors import ScenarioError
from cosim.scenario.sections import (
    ARRAY_PARAMS,
    CONTROLLER_KEYS,
    COORDINATION_KEYS,
    NOT_SCENARIO,
    SECTIONS,
    Ablation,
    Adaptation,
    Controller,
    Coordination,
    Fall,
    Inhibition,
    Payload,
    PlantSection,
    Robot,
    Sim,
    Stall,
    Start,
    Terrain,
    build_controller,
    build_pushes,
    build_section,
    controller_defaults,
)
from lc_core import coordination as lc_coordination
from lc_core import kinematics as lc_kinematics
from lc_core import params as lc_params
from lc_core import trajectory as lc_trajectory
from lc_core.interface import LEGS, PARAMETER_DEFAULTS

DEFAULT_SCENARIO = Path(__file__).resolve().parent / "default_scenario.toml"




@functools.lru_cache(maxsize=64)
def _robot(values: tuple, urdf: str | None) -> RobotSpec:
    """The RobotSpec of robot values ({name: value} items) or of an explicit URDF (cached:
    loading a scenario is cheap)."""
    return load_robot(urdf_for(dict(values), urdf))


def leg_params(controller, start, segment_lengths):
    """One leg's FMU parameters by FMU name: its controller values, l[j] from the URDF and
    the start phase from its start fraction s (stance from s >= 1 - beta, phi = 2 pi s)."""
    out = controller.fmu_params()
    for j in range(3):
        out[f"l[{j + 1}]"] = float(segment_lengths[j])
    out["stance_start"], out["phi_start"] = start_phase(out["beta"], start)
    return out


def start_phase(beta, start):
    """(stance_start, phi_start) of a start fraction s: stance from s >= 1 - beta, phi = 2 pi s."""
    return start >= 1.0 - beta, 2.0 * math.pi * start


def _controller_problems(controllers, start, segment_lengths):
    """The core's checks (lc_core.params.validate) of every leg, each message once with
    the legs it concerns."""
    by_message = {}
    for leg in LEGS:
        s = getattr(start, leg) if start is not None else 1.0
        for m in _core_problems(leg_params(controllers[leg], s, segment_lengths)):
            by_message.setdefault(m, []).append(leg)
    return [f"invalid controller parameter{'' if len(legs) == len(LEGS) else ' of ' + ', '.join(legs)}: {m}"
            for m, legs in by_message.items()]


def _param_name(message):
    """The parameter a lc_params message is about ('parameter H = ...' -> 'H')."""
    words = message.split()
    return words[1] if len(words) > 1 and words[0] in ("parameter", "parameters") else message


def _core_problems(params):
    """Every lc_params problem of one leg's FMU parameters, not only the first: the full set
    is checked, then each value alone against the defaults (l[j] and the start phase kept)."""
    try:
        lc_params.validate(params)
        return []
    except lc_params.ParameterError as e:
        found = [str(e)]
    ref = dict(PARAMETER_DEFAULTS)
    ref.update({n: params[n] for n in ("l[1]", "l[2]", "l[3]")})
    try:
        lc_params.validate(ref)
    except lc_params.ParameterError:
        return found            # the defaults do not fit this leg: only the first problem is known
    named = {_param_name(found[0])}
    for name, v in params.items():
        if name in NOT_SCENARIO or v == ref[name]:
            continue
        try:
            lc_params.validate({**ref, name: v})
        except lc_params.ParameterError as e:
            if _param_name(str(e)) not in named:
                named.add(_param_name(str(e)))
                found.append(str(e))
    return found


# ------------------------------------------------------------------ raw tables
def _parse_value(text):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _load_toml(path):
    """A scenario file's tables; path may name a shipped scenario (cosim.scenario.named).
    Its [about] table (description, pattern, ...) is checked and left out."""
    try:
        path = named_scenarios.path_of(path)
    except FileNotFoundError as e:
        raise ScenarioError(str(e)) from None
    try:
        tables = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"scenario file {path} is not valid TOML: {e}") from None
    if "about" in tables:
        try:
            named_scenarios.about(tables, path)
        except ValueError as e:
            raise ScenarioError(str(e)) from None
        del tables["about"]
    return tables


def default_tables():
    """The default scenario as nested tables: default_scenario.toml, its [controller],
    [robot] and [plant] tables over the defaults of the controller core (lc_core.params),
    of the robot model (cosim.robot.design) and of the foot force sensor (cosim.plant.sensor)."""
    tables = _load_toml(DEFAULT_SCENARIO)
    problems = []
    ctrl = controller_defaults()
    _merge(ctrl, tables.get("controller", {}), "controller.", problems)
    robot = {p.name: p.default for p in ROBOT_PARAMETERS}
    _merge(robot, tables.get("robot", {}), "robot.", problems)
    coordination = {k: lc_coordination.DEFAULTS[k] for k in COORDINATION_KEYS}
    _merge(coordination, tables.get("coordination", {}), "coordination.", problems)
    tables["plant"] = {**dataclasses.asdict(SensorParams()), **tables.get("plant", {})}
    tables["terrain"] = {**terrain.DEFAULTS, **tables.get("terrain", {})}
    if problems:
        raise ScenarioError(problems)
    tables["controller"], tables["robot"], tables["coordination"] = ctrl, robot, coordination
    return tables


def _merge(base, extra, where, problems):
    for key, value in extra.items():
        path = f"{where}{key}"
        if where == "controller." and key in LEGS and isinstance(value, dict):
            _merge(base.setdefault(key, {}), value, path + ".", problems)
            continue
        known = CONTROLLER_KEYS if where.startswith("controller.") else base
        if key not in known:
            problems.append(f"unknown scenario key {path}")
        elif isinstance(base.get(key), dict):
            if not isinstance(value, dict):
                problems.append(f"scenario key {path} must be a table")
            else:
                _merge(base[key], value, path + ".", problems)
        else:
            base[key] = value


# controller.fore.NAME / controller.hind.NAME set NAME for both legs of the pair (a value
# a study tunes for the fore legs together, e.g. `--param controller.fore.dy_AEP=...`)
LEG_GROUPS = {"fore": ("LF", "RF"), "hind": ("LH", "RH")}


def _known_names():
    return (", ".join(CONTROLLER_KEYS) + ", or a dotted path such as sim.duration, controller.LF.beta or "
            "controller.fore.beta (LF and RF)")


def _set(tables, name, raw, problems):
    """Apply one NAME=VALUE override to the tables; a bad name goes to problems."""
    value = _parse_value(raw) if isinstance(raw, str) else raw
    path = name.split(".")
    if len(path) >= 3 and path[0] == "controller" and path[1] in LEG_GROUPS:
        for leg in LEG_GROUPS[path[1]]:
            own = []
            _set(tables, ".".join(["controller", leg, *path[2:]]), value, own)
            if own:                                 # reported once, by the name given
                problems.append(own[0].replace(f"controller.{leg}.", f"controller.{path[1]}.", 1))
                return
        return
    if path == ["push"]:                        # --set 'push=[{time = 10, duration = 0.1, force = [0, 20, 0]}]'
        tables["push"] = value
        return
    if len(path) == 1:
        path = ["controller", name]
    *parents, last = path
    key, index = last, None
    if last.endswith("]") and "[" in last:
        key, idx = last[:-1].split("[", 1)
        if key not in ARRAY_PARAMS or parents[0] != "controller":
            problems.append(f"--set {name}: unknown scenario key (known: {_known_names()})")
            return
        try:
            index = int(idx) - 1
        except ValueError:
            index = -1
        if not 0 <= index < len(CONTROLLER_KEYS[key]):
            problems.append(f"--set {name}: index must be 1, 2 or 3")
            return
    node = tables
    for i, k in enumerate(parents):
        if i == 1 and parents[0] == "controller" and k in LEGS:
            node = node.setdefault(k, {})
        elif isinstance(node.get(k), dict):
            node = node[k]
        else:
            problems.append(f"--set {name}: unknown scenario key (known: {_known_names()})")
            return
    in_controller = parents[0] == "controller"
    if (in_controller and key not in CONTROLLER_KEYS) or (not in_controller and (
            key not in node or isinstance(node[key], dict))):
        problems.append(f"--set {name}: unknown scenario key (known: {_known_names()})")
        return
    if index is None:
        node[key] = value
        return
    if key not in node:                          # a leg's table: start from the common list
        node[key] = list(tables["controller"][key])
    arr = node[key]
    if not isinstance(arr, list) or len(arr) != len(CONTROLLER_KEYS[key]):
        problems.append(f"--set {name}: controller.{key} is not a list of {len(CONTROLLER_KEYS[key])} numbers")
        return
    arr[index] = value


def _plain(table):
    """A section's table with its vectors as lists (TOML)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in table.items()}


# ------------------------------------------------------------------ the scenario
@dataclass(frozen=True)
class Scenario:
    sim: Sim
    plant: PlantSection
    fall: Fall
    start: Start
    controller: Controller                  # the values common to the four legs
    controllers: dict                       # leg -> Controller (common values + the leg's overrides)
    robot: Robot
    coordination: Coordination
    terrain: Terrain
    payload: Payload
    stall: Stall
    ablation: Ablation
    adaptation: Adaptation
    inhibition: Inhibition
    pushes: tuple = ()                      # Push, in time order
    spec: RobotSpec | None = field(default=None, compare=False, repr=False)   # the resolved robot
    urdf_override: Path | None = field(default=None, compare=False, repr=False)  # an explicit URDF (--urdf)

    def __reduce__(self):
        """Pickled as its tables (the robot is resolved again where it is unpickled)."""
        return (Scenario.from_tables, (self.to_tables(), None, self.urdf_override))

    @classmethod
    def load(cls, path: str | Path | None = None, overrides: Iterable[str] = (),
             urdf: str | Path | None = None) -> "Scenario":
        """Defaults, then the file at path (if any), then NAME=VALUE overrides; the robot
        resolved (the URDF of the [robot] values, or the explicit urdf) and every value
        validated against it, every problem reported in one ScenarioError."""
        tables = default_tables()
        problems: list[str] = []
        if path is not None:
            _merge(tables, _load_toml(path), "", problems)
        for item in overrides:
            if "=" not in item:
                problems.append(f"--set {item!r}: expected NAME=VALUE")
                continue
            name, raw = item.split("=", 1)
            _set(tables, name.strip(), raw.strip(), problems)
        return cls.from_tables(tables, problems, urdf)

    @classmethod
    def from_tables(cls, tables: dict, problems: list | None = None,
                    urdf: str | Path | None = None) -> "Scenario":
        """A resolved, validated scenario from complete nested tables (as to_tables() gives them)."""
        problems = list(problems or [])
        sections = {name: build_section(sc, name, tables.get(name, {}), problems) for name, sc in SECTIONS.items()}
        pushes = build_pushes(tables.get("push", []), problems)
        ctrl_table = tables.get("controller", {})
        common = {k: v for k, v in ctrl_table.items() if k not in LEGS}
        controller, ok = build_controller(common, lambda k: "controller", problems)
        controllers = {}
        for leg in LEGS:
            own = ctrl_table.get(leg, {})
            controllers[leg], _ = build_controller(
                {**common, **own}, lambda k, leg=leg, own=own: f"controller.{leg}" if k in own else "controller",
                problems)
        spec = None
        robot = sections["robot"]
        if isinstance(robot, Robot):                          # (else its problems are listed)
            try:
                spec = _robot(tuple(sorted(dataclasses.asdict(robot).items())),
                              None if urdf is None else str(urdf))
            except RobotValueError as e:
                problems.append(str(e))
        if isinstance(sections["start"], Start):
            # (bad values replaced by defaults above; a bad robot's legs checked on the default robot)
            problems += _controller_problems(controllers, sections["start"], (spec or _robot((), None)).l)
        problems = list(dict.fromkeys(problems))      # a common value's problem once, not per leg
        if problems:
            raise ScenarioError(problems)
        return cls(controller=controller, controllers=controllers, pushes=pushes, spec=spec,
                   urdf_override=None if urdf is None else Path(urdf), **sections)

    def to_tables(self):
        """The scenario as nested tables (plain dicts, lists for Kp/Kd); from_tables inverts it."""
        out = {}
        for name in SECTIONS:
            out[name] = _plain(dataclasses.asdict(getattr(self, name)))
        out["push"] = [_plain(dataclasses.asdict(p)) for p in self.pushes]
        ctrl = {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self.controller).items()}
        for leg, c in self.controllers.items():
            diff = {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(c).items()
                    if v != getattr(self.controller, k)}
            if diff:
                ctrl[leg] = diff
        out["controller"] = ctrl
        return out

    def copy_with(self, overrides: dict) -> "Scenario":
        """A copy with {NAME: value} overrides (names as in --set), resolved and validated."""
        tables = copy.deepcopy(self.to_tables())
        problems: list = []
        for name, value in overrides.items():
            _set(tables, name, value, problems)
        return Scenario.from_tables(tables, problems, self.urdf_override)

    def knows(self, name):
        """Whether NAME (as in --set) names a value of the scenario."""
        problems = []
        _set(copy.deepcopy(self.to_tables()), name, 0.0, problems)
        return not problems


    # ------------------------------------------------------------------ views
    @property
    def duration(self):
        return self.sim.duration

    @property
    def comm_step(self):
        return self.sim.comm_step

    @property
    def robot_spec(self) -> RobotSpec:
        """The resolved robot (every Scenario from load/from_tables has one)."""
        if self.spec is None:
            raise ScenarioError("this Scenario was not resolved: make it with Scenario.load or from_tables")
        return self.spec

    def controller_params(self, leg: str) -> dict:
        """The FMU parameters of one leg, by FMU name (l[j] from the resolved robot's URDF)."""
        return leg_params(self.controllers[leg], getattr(self.start, leg), self.robot_spec.l)

    @property
    def coordinated(self):
        """The walk runs a coordination (Coordination.fmu): [coordination] or [inhibition] on."""
        return self.coordination.enabled or self.inhibition.enabled

    def coordination_params(self):
        """Coordination.fmu's parameters (lc_core.coordination names): the scenario's rule
        values (all 0 with [coordination] off), plus the swing inhibition's contralateral and
        descending gains when [inhibition] is on, and beta, which locates the hind legs'
        phi_AEP (rule 2): the hind legs' controller beta, which must then be one value."""
        betas = {self.controllers[leg].beta for leg in lc_coordination.HIND_OF.values()}
        if len(betas) != 1:
            raise ScenarioError("the coordination needs one beta for the hind legs (rule 2 reads their phase "
                                f"against phi_AEP = 2 pi (1 - beta)); controller.LH.beta and controller.RH.beta "
                                f"differ: {sorted(betas)}")
        rules = dataclasses.asdict(self.coordination)
        if not self.coordination.enabled:
            rules = {k: (True if k == "enabled" else 0.0 if k != "window_touchdown" else v) for k, v in rules.items()}
        if self.inhibition.enabled:
            rules["enabled"] = True
            rules["chi_contra"] += self.inhibition.chi_contra
            rules["chi_descend"] += self.inhibition.chi_descend
        return {**rules, "beta": betas.pop()}

    @functools.cached_property
    def terrain_values(self):
        """The [terrain] values as the mapping cosim.plant.terrain and cosim.plant.bullet_plant.Plant take."""
        return dataclasses.asdict(self.terrain)

    def fall_status(self, t, x, z, roll, pitch):
        """The fall test of every master (Fall.status) on the trunk's height above the
        terrain's steps under its x [m] (cosim.plant.terrain.ground_height)."""
        return self.fall.status(t, z - terrain.ground_height(self.terrain_values, x), roll, pitch)

    def start_pose(self) -> dict:
        """{leg: (theta1, theta2, theta3)} [rad]: the joint angles every master places the robot
        in, the inverse kinematics (lc_core.kinematics) of each leg's start_foot, clamped to
        the workspace of the resolved robot's segments."""
        l = self.robot_spec.l
        out = {}
        for leg in LEGS:
            rc, _, _ = lc_kinematics.clamp_to_workspace(self.start_foot(leg), (0.0, 0.0), *l)
            out[leg] = lc_kinematics.inverse(rc, (0.0, 0.0), *l)[0]
        return out

    def start_foot(self, leg):
        """Initial foot position in the hip frame for the leg's start phase: on its
        nominal stance line (x from L_str/2 at touchdown to -L_str/2 at 1), y = H;
        a leg starting in swing starts at the PEP.  It is where the leg's controller starts
        its trajectory (lc_core.trajectory.start_point of its stance_start, phi_start)."""
        c = self.controllers[leg]
        stance, phi = start_phase(c.beta, getattr(self.start, leg))
        return lc_trajectory.start_point(stance, phi, c.beta, c.L_str, c.H)

    def flat(self):
        """Every value used, flat: controller parameters by FMU name (one leg's as
        controller.LF.beta), others dotted."""
        out = dict(self.controller.fmu_params())
        for leg, c in self.controllers.items():
            for k, v in c.fmu_params().items():
                if v != out[k]:
                    out[f"controller.{leg}.{k}"] = v
        for name in SECTIONS:
            for k, v in dataclasses.asdict(getattr(self, name)).items():
                out[f"{name}.{k}"] = list(v) if isinstance(v, tuple) else v
        for i, push in enumerate(self.pushes):
            for k, v in dataclasses.asdict(push).items():
                out[f"push.{i + 1}.{k}"] = list(v) if isinstance(v, tuple) else v
        return out
