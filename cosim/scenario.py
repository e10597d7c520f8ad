"""Walk scenarios, typed: a TOML file with defaults (default_scenario.toml), an optional
scenario file, command-line overrides, validated before anything starts.

    sc = Scenario.load(path, ["beta=0.7", "sim.duration=5"], robot.l)
    sc.sim.duration, sc.plant.substeps, sc.fall.min_height, sc.start.LF,
    sc.controller.beta (the four legs' common values), sc.controllers["LF"].Kp (one leg's),
    sc.coordination.enabled

Sections (frozen dataclasses): sim, plant, fall, start, controller (+ controllers per leg),
robot, coordination.  The controller's defaults are the core's (lc_core.params, through
lc_core.interface.PARAMETER_DEFAULTS): the TOML's [controller] table holds only values that
differ from them, and a [controller.LF] (RF, LH, RH) table overrides values for one leg.
The robot's defaults are cosim.robot_model.ROBOT_PARAMETERS' ([robot] holds overrides).

Names in overrides (--set NAME=VALUE):
- a controller parameter by its FMU name, for the four legs: beta, T_sw, L_str, H, dy_AEP,
  chi_hat, h_tc, a1, a_td, a_m, a_d, kappa, Kp[1]..Kp[3], Kd[1]..Kd[3] (or Kp=[a,b,c]);
- one leg's controller parameter: controller.LF.beta, controller.RH.Kp[2];
- any other value by its dotted path: sim.duration, plant.substeps, start.LF, ...

Validation reports every problem at once: ScenarioError.problems lists them all.
Adding a key to a section (sim, plant, fall, coordination): a field (with its check) in
the section's dataclass below and its default value in default_scenario.toml.
"""

import copy
import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from lc_core import coordination as lc_coordination
from lc_core import params as lc_params
from lc_core.interface import LEGS, PARAMETER_DEFAULTS, PARAMETERS

from . import named_scenarios
from .robot_model import ROBOT_PARAMETERS
from .sensor import SensorParams

DEFAULT_SCENARIO = Path(__file__).resolve().parent / "default_scenario.toml"
# FMU parameters the scenario does not set: l[j] come from the URDF, the start phase from [start]
_NOT_SCENARIO = ("l[1]", "l[2]", "l[3]", "phi_start", "stance_start")


class ScenarioError(ValueError):
    """An invalid scenario; .problems names every invalid value (the message lists them)."""

    def __init__(self, problems):
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        if len(self.problems) == 1:
            text = self.problems[0]
        else:
            text = f"{len(self.problems)} problems in the scenario:\n" + "\n".join(
                f"  - {p}" for p in self.problems)
        super().__init__(text)


# ------------------------------------------------------------------ checked fields
def check(lo=None, hi=None, lo_open=False, integer=False):
    """A section field's check: a finite number in [lo, hi] (lo excluded with lo_open)."""
    return field(metadata={"lo": lo, "hi": hi, "lo_open": lo_open, "integer": integer})


def _convert(path, v, typ, meta, problems):
    """The value of a field as its type, or None with a message appended to problems."""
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


def _build(cls, name, table, problems):
    """A section from its TOML table; None (and messages in problems) if a value is bad."""
    values = {}
    ok = True
    for f in dataclasses.fields(cls):
        path = f"{name}.{f.name}"
        if f.name not in table:
            problems.append(f"scenario value {path} is missing")
            ok = False
            continue
        v = _convert(path, table[f.name], f.type, f.metadata, problems)
        ok = ok and v is not None
        values[f.name] = v
    if not ok:
        return None
    section = cls(**values)
    if hasattr(section, "problems"):            # checks across a section's fields
        problems.extend(section.problems())
    return section


# ------------------------------------------------------------------ the sections
@dataclass(frozen=True)
class Sim:
    duration: float = check(0.0, lo_open=True)          # s, simulated time
    comm_step: float = check(0.0, 0.05, lo_open=True)   # s, fixed communication step
    output_interval: float = check(0.0, lo_open=True)   # s, sampling of results.csv
    warmup: float = check(0.0)                          # s, excluded from the gait figures
    settle: float = check(0.0)                          # s, before t = 0, controllers' clocks stopped

    def problems(self):
        if self.output_interval < self.comm_step:
            return [f"scenario value sim.output_interval = {self.output_interval} must be >= "
                    f"sim.comm_step = {self.comm_step}"]
        return []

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


# initial phase of each leg as a fraction of the cycle (0 = lift-off, 1 - beta = touchdown)
Start = dataclasses.make_dataclass(
    "Start", [(leg, float, check(0.0, 1.0)) for leg in LEGS], frozen=True)

# The start phase sets of the basin checks (issue 16: "the same pattern from at least 4 of
# 5 start phase sets"): the default's staggered stance first, then all four legs in phase
# at the stance's end, then three spread sets.  `cosim tune --starts N` scores each
# trial over the first N; `cosim sweep --start-sets N` walks from them.
START_SETS = (
    {"LF": 0.75, "RF": 0.25, "LH": 1.0, "RH": 0.5},
    {"LF": 1.0, "RF": 1.0, "LH": 1.0, "RH": 1.0},
    {"LF": 0.3, "RF": 0.8, "LH": 0.55, "RH": 0.05},
    {"LF": 0.9, "RF": 0.4, "LH": 0.4, "RH": 0.9},
    {"LF": 0.6, "RF": 0.1, "LH": 0.85, "RH": 0.35},
)
# The order in which `cosim tune --starts N` takes them.  From START_SETS[1] (all legs in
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


def _coordination_problems(self):
    """The core's checks (lc_core.coordination.validate), for what the fields' ranges miss."""
    try:
        lc_coordination.validate({**dataclasses.asdict(self), "beta": 0.5})
    except lc_params.ParameterError as e:
        return [f"invalid coordination value: {e}"]
    return []


Coordination = dataclasses.make_dataclass(
    "Coordination",
    [(p.name, bool, field(metadata={})) if p.kind == "Boolean" else (p.name, float, check(p.lo, p.hi, p.lo_open))
     for p in lc_coordination.PARAMETERS if p.name in COORDINATION_KEYS], frozen=True,
    namespace={"problems": _coordination_problems})


# The robot's named values (cosim.robot_model.ROBOT_PARAMETERS: defaults, SI units, closed ranges)
Robot = dataclasses.make_dataclass(
    "Robot", [(p.name, float, check(p.lo, p.hi)) for p in ROBOT_PARAMETERS], frozen=True)

SECTIONS = {"sim": Sim, "plant": PlantSection, "fall": Fall, "start": Start, "robot": Robot,
            "coordination": Coordination}


# ------------------------------------------------------------------ the controller
def _controller_layout():
    """{scenario key: FMU names}: scalars map to themselves, arrays (Kp, Kd) to X[1]..X[3]."""
    layout = {}
    for p in PARAMETERS:
        if p.name in _NOT_SCENARIO:
            continue
        layout.setdefault(p.name.split("[")[0], []).append(p.name)
    return {k: tuple(v) for k, v in layout.items()}


CONTROLLER_KEYS = _controller_layout()
ARRAY_PARAMS = tuple(k for k, names in CONTROLLER_KEYS.items() if names != (k,))


def controller_defaults():
    """The controller table of the core's defaults (lc_core.params): scalars and 3-lists."""
    return {k: ([PARAMETER_DEFAULTS[n] for n in names] if k in ARRAY_PARAMS else PARAMETER_DEFAULTS[names[0]])
            for k, names in CONTROLLER_KEYS.items()}


def _controller_field(k):
    return (k, tuple if k in ARRAY_PARAMS else float)


def _fmu_params(self):
    """The controller's parameters by FMU name (Kp[1], ...), without l[j] and the start phase."""
    out = {}
    for k, names in CONTROLLER_KEYS.items():
        v = getattr(self, k)
        out.update(zip(names, v) if k in ARRAY_PARAMS else ((k, v),))
    return out


# One leg's controller parameters (the seed's symbols; Kp, Kd as (hip, knee, ankle) tuples)
Controller = dataclasses.make_dataclass(
    "Controller", [_controller_field(k) for k in CONTROLLER_KEYS], frozen=True,
    namespace={"fmu_params": _fmu_params})


def _build_controller(table, path_of, problems):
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
                v = tuple(_convert(f"{path}.{n}", x, float, {}, problems) for n, x in zip(names, v))
                v = None if None in v else v
        else:
            v = _convert(f"{path}.{k}", table[k], float, {}, problems)
        if v is None:
            ok = False
            v = tuple(defaults[k]) if k in ARRAY_PARAMS else defaults[k]
        values[k] = v
    return Controller(**values), ok


def leg_params(controller, start, segment_lengths):
    """One leg's FMU parameters by FMU name: its controller values, l[j] from the URDF and
    the start phase from its start fraction s (stance from s >= 1 - beta, phi = 2 pi s)."""
    out = controller.fmu_params()
    for j in range(3):
        out[f"l[{j + 1}]"] = float(segment_lengths[j])
    out["stance_start"] = start >= 1.0 - out["beta"]
    out["phi_start"] = 2.0 * math.pi * start
    return out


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
        if name in _NOT_SCENARIO or v == ref[name]:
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
    """A scenario file's tables; path may name a shipped scenario (cosim.named_scenarios).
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
    of the robot model (cosim.robot_model) and of the foot force sensor (cosim.sensor)."""
    tables = _load_toml(DEFAULT_SCENARIO)
    problems = []
    ctrl = controller_defaults()
    _merge(ctrl, tables.get("controller", {}), "controller.", problems)
    robot = {p.name: p.default for p in ROBOT_PARAMETERS}
    _merge(robot, tables.get("robot", {}), "robot.", problems)
    coordination = {k: lc_coordination.DEFAULTS[k] for k in COORDINATION_KEYS}
    _merge(coordination, tables.get("coordination", {}), "coordination.", problems)
    tables["plant"] = {**dataclasses.asdict(SensorParams()), **tables.get("plant", {})}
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

    @classmethod
    def load(cls, path=None, overrides=(), segment_lengths=None):
        """Defaults, then the file at path (if any), then NAME=VALUE overrides; validated,
        every problem reported in one ScenarioError.

        segment_lengths (l1, l2, l3) from the URDF are needed to check the controller
        parameters against the leg's reach."""
        tables = default_tables()
        problems = []
        if path is not None:
            _merge(tables, _load_toml(path), "", problems)
        for item in overrides:
            if "=" not in item:
                problems.append(f"--set {item!r}: expected NAME=VALUE")
                continue
            name, raw = item.split("=", 1)
            _set(tables, name.strip(), raw.strip(), problems)
        return cls.from_tables(tables, segment_lengths, problems)

    @classmethod
    def from_tables(cls, tables, segment_lengths=None, problems=None):
        """A scenario from complete nested tables (as to_tables() gives them)."""
        problems = list(problems or [])
        sections = {name: _build(sc, name, tables.get(name, {}), problems) for name, sc in SECTIONS.items()}
        ctrl_table = tables.get("controller", {})
        common = {k: v for k, v in ctrl_table.items() if k not in LEGS}
        controller, ok = _build_controller(common, lambda k: "controller", problems)
        controllers = {}
        for leg in LEGS:
            own = ctrl_table.get(leg, {})
            controllers[leg], _ = _build_controller(
                {**common, **own}, lambda k: f"controller.{leg}" if k in own else "controller", problems)
        problems = list(dict.fromkeys(problems))      # a common value's problem once, not per leg
        if segment_lengths is not None:               # (bad values replaced by defaults above)
            problems += _controller_problems(controllers, sections["start"], segment_lengths)
        if problems:
            raise ScenarioError(problems)
        return cls(controller=controller, controllers=controllers, **sections)

    def to_tables(self):
        """The scenario as nested tables (plain dicts, lists for Kp/Kd); from_tables inverts it."""
        out = {}
        for name in SECTIONS:
            out[name] = dataclasses.asdict(getattr(self, name))
        ctrl = {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self.controller).items()}
        for leg, c in self.controllers.items():
            diff = {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(c).items()
                    if v != getattr(self.controller, k)}
            if diff:
                ctrl[leg] = diff
        out["controller"] = ctrl
        return out

    def copy_with(self, overrides, segment_lengths=None):
        """A copy with {NAME: value} overrides (names as in --set), validated."""
        tables = copy.deepcopy(self.to_tables())
        problems = []
        for name, value in overrides.items():
            _set(tables, name, value, problems)
        return Scenario.from_tables(tables, segment_lengths, problems)

    def knows(self, name):
        """Whether NAME (as in --set) names a value of the scenario."""
        problems = []
        _set(copy.deepcopy(self.to_tables()), name, 0.0, problems)
        return not problems

    # ------------------------------------------------------------------ checks
    def validate(self, segment_lengths=None):
        """Check the four legs' controller parameters with these segment lengths (the
        core's checks, lc_core.params.validate); raise one ScenarioError listing every problem."""
        if segment_lengths is None:
            return
        problems = _controller_problems(self.controllers, self.start, segment_lengths)
        if problems:
            raise ScenarioError(problems)

    # ------------------------------------------------------------------ views
    @property
    def duration(self):
        return self.sim.duration

    @property
    def comm_step(self):
        return self.sim.comm_step

    def controller_params(self, leg, segment_lengths):
        """The FMU parameters of one leg, by FMU name (l[j] from the URDF)."""
        return leg_params(self.controllers[leg], getattr(self.start, leg), segment_lengths)

    def coordination_params(self):
        """Coordination.fmu's parameters (lc_core.coordination names): the scenario's rule
        values, and beta, which locates the hind legs' phi_AEP (rule 2): the hind legs'
        controller beta, which must then be one value."""
        betas = {self.controllers[leg].beta for leg in lc_coordination.HIND_OF.values()}
        if len(betas) != 1:
            raise ScenarioError("the coordination needs one beta for the hind legs (rule 2 reads their phase "
                                f"against phi_AEP = 2 pi (1 - beta)); controller.LH.beta and controller.RH.beta "
                                f"differ: {sorted(betas)}")
        return {**dataclasses.asdict(self.coordination), "beta": betas.pop()}

    def start_foot(self, leg):
        """Initial foot position in the hip frame for the leg's start phase: on its
        nominal stance line (x from L_str/2 at touchdown to -L_str/2 at 1), y = H;
        a leg starting in swing starts at the PEP."""
        c = self.controllers[leg]
        s = getattr(self.start, leg)
        beta, L = c.beta, c.L_str
        if s >= 1.0 - beta:
            x = L / 2.0 - L * (s - (1.0 - beta)) / beta
        else:
            x = -L / 2.0
        return (x, c.H)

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
                out[f"{name}.{k}"] = v
        return out
