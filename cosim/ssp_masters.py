"""The walk as an SSP run by other masters: fmpy's SSP support and libcosim (OSP).

    result = run_walk_ssp(scenario, master="fmpy-ssp")             # or "libcosim"
    result = run_walk_ssp(scenario, master="fmpy-ssp", coupling="gauss-seidel")

Each run packs the scenario into an SSP (cosim.build.build_ssp: the four LegController FMUs,
the QuadrupedPlant FMU, their connections, one SSV parameter set per component, the
communication step), runs it, and returns a cosim.master.WalkResult like run_walk's, from
the same conversion: walk_result_from_series() turns the time series of the plant's and the
controllers' outputs at each communication point into the records (results.csv), the
swing/stance transitions and the summary (cosim.master.summarize, cosim.analysis).

Coupling orders (at each communication point t_k = k h):
- native (cosim.master.run_walk) and fmpy-ssp with coupling="gauss-seidel": the plant's
  outputs at t_k go to the controllers, whose torques (direct feedthrough of the joint
  states) are read without a step and go to the plant for [t_k, t_k + h]; then the plant
  steps, then the controllers step.  Same numbers as native, bit for bit.
- fmpy-ssp (default, coupling="jacobi") and libcosim: every FMU steps from the inputs of
  the previous exchange, then all outputs are passed on (fmpy.ssp.simulation's loop, and
  libcosim's fixed-step algorithm).  The torque over [t_k, t_k + h] is the controllers'
  output after their step to t_k, computed from the joint states of t_{k-1}: the PD law
  sees the joint states one step late.  The controllers' transition decisions use the
  states of t_k, as in native.

Initialization, the same in all: the controllers start from the robot placed in the start
pose (the plant's outputs in Initialization Mode, passed as start values of the
controllers' inputs in the SSV, and by libcosim's initial iterations too); the plant then
settles for sim.settle seconds at fmi2ExitInitializationMode under the controllers' PD law
with their initial references (the native master's settle phase); the exchange after
initialization then gives the first step its inputs (libcosim does this; fmpy's
simulate_ssp would start from zeros, see docs/ssp-and-masters.md).

The coordinated system (scenario coordination.enabled: QuadrupedWalkCoordinated.ssp, a sixth
component `coordination`, Coordination.fmu): in native's order (gauss-seidel) the
coordination gets the controllers' stance and phase at t_k after their exchange and its
outputs (direct feedthrough) are set as their omega_mod, chi_mod before they step, as
native does; in Jacobi (fmpy-ssp, libcosim) it steps with the others, so the omega_mod,
chi_mod a controller steps from at t_k come from the stance and phase of t_{k-1}.

The series of one communication point k holds: the plant's outputs at t_k, the
controllers' phase and stance at t_k, the torques the plant applies over [t_k, t_k + h],
and the coordination's outputs the controllers step from at t_k (0 without it).  fmpy-ssp
reads what no FMU takes only where the result uses it, as native does: the plant's trunk and
feet at the records (every sim.output_interval) and where a leg's stance changed (its
series holds NaN for them at the other points), the controllers' stance (unless the
coordination takes it) at the records, where it is checked against the phase rule the
stance is taken from in between (cosim.controllers.FMUBank's; a disagreement ends the walk
with a controller error).  libcosim's observer has the plant's outputs at every point
(libcosim reads every observed variable at every step).
"""

import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from .master import WalkResult, ensure_coordination_fmu, record_dtype, summarize
from lc_core.interface import COORDINATION_LEG_OUTPUTS, LEGS
from lc_core.oscillator import phi_AEP

from .scenario import ScenarioError

MASTERS = ("native", "fmpy-ssp", "libcosim")
COUPLINGS = ("jacobi", "gauss-seidel")
PLANT = "plant"
COORDINATION = "coordination"


def leg_component(leg):
    return f"leg_{leg}"


# ------------------------------------------------------------------ the time series
def series_dtype():
    """One row per communication point: plant outputs, controller outputs, applied torques."""
    fields = [("time", "f8")]
    fields += [(n, "f8") for n in ("x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz")]
    for leg in LEGS:
        fields += [(f"{leg}_f_n", "f8")]
        fields += [(f"{leg}_theta{j}", "f8") for j in (1, 2, 3)]
        fields += [(f"{leg}_foot_x", "f8"), (f"{leg}_foot_y", "f8"), (f"{leg}_hip_x", "f8")]
        fields += [(f"{leg}_stance", "i1"), (f"{leg}_phi", "f8")]
        fields += [(f"{leg}_tau{j}", "f8") for j in (1, 2, 3)]
        fields += [(f"{leg}_{o}", "f8") for o in COORDINATION_LEG_OUTPUTS]
    return np.dtype(fields)


# plant output variable -> series field (the plant's part of a row, in this order)
PLANT_FIELDS = [("trunk.r[1]", "x"), ("trunk.r[2]", "y"), ("trunk.r[3]", "z"),
                ("trunk.rpy[1]", "roll"), ("trunk.rpy[2]", "pitch"), ("trunk.rpy[3]", "yaw"),
                ("trunk.v[1]", "vx"), ("trunk.v[2]", "vy"), ("trunk.v[3]", "vz")]
for _leg in LEGS:
    PLANT_FIELDS += [(f"{_leg}.f_n", f"{_leg}_f_n")]
    PLANT_FIELDS += [(f"{_leg}.theta[{j}]", f"{_leg}_theta{j}") for j in (1, 2, 3)]
    PLANT_FIELDS += [(f"{_leg}.p_foot[1]", f"{_leg}_foot_x"), (f"{_leg}.p_foot[2]", f"{_leg}_foot_y"),
                     (f"{_leg}.r_foot[1]", f"{_leg}_hip_x")]
# controller output -> series field suffix
CONTROLLER_REAL = [("tau[1]", "tau1"), ("tau[2]", "tau2"), ("tau[3]", "tau3"), ("phi", "phi")]
# coordination output -> series field ({leg}_omega_mod, {leg}_chi_mod)
COORDINATION_FIELDS = [(f"{leg}.{o}", f"{leg}_{o}") for leg in LEGS for o in COORDINATION_LEG_OUTPUTS]


def walk_result_from_series(series, scenario, wall, status="ok", extra=None):
    """WalkResult (records, summary, transitions) from a series (series_dtype rows, k = 0, 1, ...).

    As cosim.master.run_walk: records every sim.output_interval, the fall test at the records
    (the walk ends at the first failing one), transitions where a leg's stance changes
    between two communication points k - 1 and k, dated t_k - h with the foot positions of
    t_k, x0/y0/yaw0 from the trunk at t = 0."""
    h = scenario.comm_step
    rec_every = scenario.sim.record_every
    fall_status = scenario.fall.status
    n = len(series)
    fell = False
    k_end = n - 1
    for k in range(0, n, rec_every):
        r = series[k]
        st = fall_status(float(r["time"]), float(r["z"]), float(r["roll"]), float(r["pitch"]))
        if st is not None:
            fell, status, k_end = True, st, k
            break
    series = series[:k_end + 1]
    rec_rows = series[::rec_every]
    records = np.zeros(len(rec_rows), dtype=record_dtype())
    # the unloading threshold chi_hat + chi_mod per leg (chi_mod from the coordination, else 0)
    chi_hat = {leg: float(scenario.controllers[leg].chi_hat) for leg in LEGS}
    for name in records.dtype.names:
        if name.endswith("_chi"):
            leg = name[:-len("_chi")]
            records[name] = chi_hat[leg] + rec_rows[f"{leg}_chi_mod"]
        elif name == "speed":
            yaw = rec_rows["yaw"]
            records["speed"] = rec_rows["vx"] * np.cos(yaw) + rec_rows["vy"] * np.sin(yaw)
        else:
            records[name] = rec_rows[name]
    transitions = []
    for k in range(1, len(series)):
        prev, cur = series[k - 1], series[k]
        for leg in LEGS:
            s0, s1 = prev[f"{leg}_stance"], cur[f"{leg}_stance"]
            if s0 != s1:
                # (f_n, phi, chi) at t_{k-1} (the deciding step) and t_{k-2}, as run_walk's
                def seen(r):
                    return float(r[f"{leg}_f_n"]), float(r[f"{leg}_phi"]), chi_hat[leg] + float(r[f"{leg}_chi_mod"])
                transitions.append((float(cur["time"]) - h, leg, "touchdown" if s1 else "liftoff",
                                    (float(cur[f"{leg}_foot_x"]), float(cur[f"{leg}_foot_y"])),
                                    float(cur[f"{leg}_hip_x"]), seen(prev),
                                    seen(series[k - 2]) if k >= 2 else None))
    t_end = float(series["time"][-1]) if len(series) else 0.0
    if len(series):
        x0, y0, yaw0 = (float(series[0][k]) for k in ("x", "y", "yaw"))
    else:
        x0 = y0 = yaw0 = 0.0
    summary = summarize(records, transitions, scenario, t_end, wall, fell, status, x0, y0, yaw0)
    if extra:
        summary.update(extra)
    return WalkResult(records, summary, transitions)


# ------------------------------------------------------------------ FMUs and the SSP
def ensure_fmus(log=print):
    """(LegController.fmu, QuadrupedPlant.fmu) in the FMU folder, built first when missing or stale."""
    from .build import ensure
    return ensure("controller", None, log), ensure("plant", None, log)


def _check_urdf(urdf):
    from .robot import DEFAULT_URDF
    if urdf is not None and Path(urdf).resolve() != DEFAULT_URDF.resolve():
        raise ScenarioError(f"the SSP masters run QuadrupedPlant.fmu, which bundles {DEFAULT_URDF.name}; "
                            f"--urdf {urdf} needs --master native")


def _check_robot(scenario):
    from .robot_model import non_defaults
    changed = non_defaults(scenario.robot) if scenario is not None else {}
    if changed:
        listed = ", ".join(f"robot.{k} = {x:g}" for k, x in changed.items())
        raise ScenarioError(f"the SSP masters run QuadrupedPlant.fmu, which bundles the default robot "
                            f"(urdf/quadruped.urdf); {listed} needs --master native")
    if scenario is None:
        return
    native_only = [what for what, used in (
        (f"terrain.kind = {scenario.terrain.kind!r}", scenario.terrain.kind != "flat"),
        (f"terrain.friction = {scenario.terrain.friction!r}", scenario.terrain.friction != 1.0),
        (f"{len(scenario.pushes)} push(es)", bool(scenario.pushes)),
        (f"payload.mass = {scenario.payload.mass!r}", scenario.payload.mass != 0.0),
        ("ablation.timed_transitions", scenario.ablation.timed_transitions)) if used]
    if native_only:
        raise ScenarioError(f"QuadrupedPlant.fmu has flat ground and no perturbation inputs yet; "
                            f"{', '.join(native_only)} needs --master native")


def write_ssp(scenario, out_dir, urdf=None, log=print):
    """Pack the scenario into out_dir/QuadrupedWalk.ssp, or QuadrupedWalkCoordinated.ssp with
    coordination.enabled (FMUs from the FMU folder, cosim.paths.fmu_dir(), rebuilt if stale)."""
    _check_urdf(urdf)
    _check_robot(scenario)
    from .build import build_ssp

    controller, plant = ensure_fmus(log)
    if scenario.coordination.enabled:
        return build_ssp(out_dir, scenario, urdf, controller_fmu=controller, plant_fmu=plant,
                         coordinated=True, coordination_fmu=ensure_coordination_fmu(log=log))
    return build_ssp(out_dir, scenario, urdf, controller_fmu=controller, plant_fmu=plant)


def run_walk_ssp(scenario, master="fmpy-ssp", coupling=None, urdf=None, ssp_path=None, progress=False,
                 log=print, time_grid="float"):
    """Run the walk of a scenario with an SSP master ("fmpy-ssp" or "libcosim"); a WalkResult.

    coupling: fmpy-ssp "jacobi" (default, fmpy's SSP loop) or "gauss-seidel" (native's
    order); libcosim "jacobi" only.  ssp_path: an SSP to run instead of packing the scenario
    (its parameter values are then the SSP's; the scenario gives the duration, step, output
    interval and fall test).

    time_grid (fmpy-ssp): "float", communication points k h and step size h (as fmpy's
    simulate_ssp); "ns", libcosim's: t_k = (k h_ns) / 1e9 s from the integer step h_ns in
    nanoseconds and step sizes t_{k+1} - t_k, which differ from h in the last bits."""
    scenario.validate()
    _check_robot(scenario)
    tmp = None
    try:
        if ssp_path is None:
            tmp = tempfile.mkdtemp(prefix="lc_ssp_")
            ssp_path = write_ssp(scenario, tmp, urdf, log)
        if master == "fmpy-ssp":
            return _run_fmpy(scenario, Path(ssp_path), coupling or "jacobi", progress, time_grid)
        if master == "libcosim":
            if coupling not in (None, "jacobi"):
                raise ValueError("libcosim's fixed-step algorithm is Jacobi only")
            return _run_libcosim(scenario, Path(ssp_path), progress)
        raise ValueError(f"unknown SSP master {master!r} (known: fmpy-ssp, libcosim)")
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _progress(progress, n):
    if not progress:
        return None
    from tqdm import tqdm
    return tqdm(total=n, unit="step", unit_scale=True, desc="walk", leave=False)


# ------------------------------------------------------------------ fmpy
def _fmpy_parameter_set(component):
    """The component's SSV parameter sets as one fmpy ParameterSet, names prefixed with the
    component's name (what fmpy.ssp.simulation.set_parameters expects), values typed (fmpy
    would take the Boolean "false" for true: it tests value != 0.0 on the string)."""
    from fmpy.ssp.ssd import Parameter, ParameterSet

    out = ParameterSet(name=component.name)
    for binding in component.parameterBindings:
        for pset in binding.parameterValues:
            for p in pset.parameters:
                q = Parameter(name=f"{component.name}.{p.name}")
                q.type = p.type
                if p.type == "Boolean":
                    q.value = p.value.strip().lower() in ("true", "1")
                elif p.type in ("Integer", "Enumeration"):
                    q.value = int(p.value)
                else:
                    q.value = float(p.value)
                out.parameters.append(q)
    return out


_FMPY_LOG = {"messages": [], "callbacks": None}


def _fmpy_logger():
    """Make fmpy's logger proxy call a logger of this module that lives as long as the process.

    fmpy formats FMU messages in a native proxy that calls the last Python logger given to
    fmpy.logging.addLoggerProxy, for every fmi2CallbackFunctions (fmpy's default ones too);
    a logger that has been garbage-collected since (cosim.controllers.FMUBank's, after the
    bank is closed) would crash the process at the next message.  Warnings and errors are
    kept (the last 200) for the status of a failed run."""
    import ctypes

    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    from fmpy.logging import addLoggerProxy

    if _FMPY_LOG["callbacks"] is None:
        labels = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]
        store = _FMPY_LOG["messages"]

        def log(env, name, status, category, message):
            if status >= 1:
                who = name.decode("utf-8", "replace") if name else "?"
                store.append(f"{who}: [{labels[min(status, 5)]}] {message.decode('utf-8', 'replace')}")
                del store[:-200]

        _FMPY_LOG["callbacks"] = (fmi2CallbackFunctions(), fmi2CallbackLoggerTYPE(log))
    cb, logger = _FMPY_LOG["callbacks"]
    # (again each time: it must be the last one given; addLoggerProxy replaces cb.logger by the
    # proxy, which must not be handed to it as the Python logger)
    cb.logger = logger
    addLoggerProxy(ctypes.byref(cb))
    return _FMPY_LOG["messages"]


def _time_grid(h, n_steps, kind):
    """Communication points t_0..t_n and step sizes (see run_walk_ssp's time_grid)."""
    if kind == "float":
        return [k * h for k in range(n_steps + 1)], [h] * n_steps
    if kind == "ns":
        h_ns = int(round(h * 1e9))
        t = [(k * h_ns) / 1e9 for k in range(n_steps + 1)]
        return t, [t[k + 1] - t[k] for k in range(n_steps)]
    raise ValueError(f"unknown time grid {kind!r} (known: float, ns)")


class _Values:
    """The outputs the master passes on, in NumPy arrays: y the Real outputs of every
    component, yb the Boolean ones, one contiguous block per component and group (read at
    every exchange, or on demand).  A component reads its outputs straight into its blocks
    and takes its inputs from them (_Port): a connection is no copy of its own."""

    def __init__(self, components, connections, read):
        """read(component, connector) for an output: 0 read at every exchange, 1 on demand
        (_Port.get_on_demand), None never read."""
        self.slot = {}            # id(output connector) -> index in y or yb
        self.blocks = {}          # (component name, group) -> (array name, start, stop)
        self.source = {id(b): a for a, b in connections}       # input -> its output
        sizes = {"y": 0, "yb": 0}
        for comp in components:
            typ = {c.name: comp.variables[c.name].type for c in comp.connectors}
            bad = sorted({t for t in typ.values() if t not in ("Real", "Boolean")})
            if bad:
                raise ValueError(f"{comp.name}: connectors of type {', '.join(bad)} (only Real and Boolean are passed)")
            for c in comp.connectors:
                if c.kind == "input" and id(c) not in self.source:
                    raise ValueError(f"{comp.name}: input {c.name} is not connected")
            outs = [c for c in comp.connectors if c.kind == "output"]
            for group, kind, when in (("real", "y", 0), ("real on demand", "y", 1),
                                      ("bool", "yb", 0), ("bool on demand", "yb", 1)):
                start = sizes[kind]
                for c in outs:
                    if (typ[c.name] == "Real") == (kind == "y") and read(comp, c) == when:
                        self.slot[id(c)] = sizes[kind]
                        sizes[kind] += 1
                self.blocks[(comp.name, group)] = (kind, start, sizes[kind])
        for a, b in connections:
            if id(a) not in self.slot:
                raise ValueError(f"connection {a.name} -> {b.name}: its source is not read at every exchange")
        self.y = np.full(sizes["y"], np.nan)
        self.yb = np.zeros(sizes["yb"], dtype=np.int32)

    def index(self, connector):
        return self.slot[id(connector)]


class _Port:
    """One component's FMI calls on the master's arrays: one fmi2SetReal / fmi2SetBoolean for
    all its inputs, one fmi2GetReal / fmi2GetBoolean for the outputs read at every exchange
    (another for those read on demand), through the bare FMI functions
    (cosim.controllers.bare_function) on ctypes views of _Values' arrays, instead of
    fmpy.ssp.simulation's set_value / get_value per connector (two array builds and a
    wrapper per call, a Python value per connector, and a pass over the connections).  The
    Real inputs whose outputs lie in one run of y are set straight from y; others are
    gathered from y at set(); Booleans are set as value != 0.  The values are the same as
    fmpy's: the inputs hold the outputs of the last read.  A failing call raises fmpy's
    FMICallException, as fmpy's wrappers do."""

    def __init__(self, comp, values, inputs=None):
        import ctypes

        from .controllers import bare_function

        fn = {name: bare_function(comp.fmu, name) for name in
              ("fmi2SetReal", "fmi2GetReal", "fmi2SetBoolean", "fmi2GetBoolean", "fmi2DoStep")}
        self._comp = ctypes.c_void_p(comp.fmu.component)
        self._do_step = fn["fmi2DoStep"]
        vr = {c.name: comp.variables[c.name].valueReference for c in comp.connectors}
        name_at = {}              # (array name, index) -> output
        for c in comp.connectors:
            if id(c) in values.slot:
                name_at[("y" if comp.variables[c.name].type == "Real" else "yb", values.slot[id(c)])] = c.name

        def call(f, refs, view):
            return (fn[f], f, self._comp, (ctypes.c_uint * len(refs))(*refs), ctypes.c_size_t(len(refs)), view)

        def get(group):
            kind, a, b = values.blocks[(comp.name, group)]
            if a == b:
                return []
            array = getattr(values, kind)
            ctype = ctypes.c_double if kind == "y" else ctypes.c_int
            view = (ctype * (b - a)).from_buffer(array, a * array.itemsize)
            return [call("fmi2GetReal" if kind == "y" else "fmi2GetBoolean",
                         [vr[name_at[(kind, i)]] for i in range(a, b)], view)]

        self._get = get("real") + get("bool")
        self._get_on_demand = get("real on demand") + get("bool on demand")
        if inputs is None:
            inputs = [c for c in comp.connectors if c.kind == "input"]
        self._set, self._gather = [], []
        for typ, f in (("Real", "fmi2SetReal"), ("Boolean", "fmi2SetBoolean")):
            cs = [c for c in inputs if comp.variables[c.name].type == typ]
            if not cs:
                continue
            src = [values.index(values.source[id(c)]) for c in cs]
            refs = [vr[c.name] for c in cs]
            if typ == "Real" and src == list(range(src[0], src[0] + len(src))):
                view = (ctypes.c_double * len(cs)).from_buffer(values.y, src[0] * values.y.itemsize)
            else:
                buf = np.zeros(len(cs), dtype=np.float64 if typ == "Real" else np.int32)
                view = (ctypes.c_double if typ == "Real" else ctypes.c_int) * len(cs)
                view = view.from_buffer(buf)
                self._gather.append((values.y if typ == "Real" else values.yb, np.array(src, dtype=np.intp),
                                     buf, typ == "Boolean"))
            self._set.append(call(f, refs, view))

    @staticmethod
    def _check(name, st):
        if st > 1:
            from fmpy.fmi1 import FMICallException
            raise FMICallException(function=name, status=st)

    @classmethod
    def _calls(cls, calls):
        for f, name, comp, refs, n, view in calls:
            cls._check(name, f(comp, refs, n, view))

    def set(self):
        """Set the inputs: the connected outputs as last read."""
        for src, idx, buf, boolean in self._gather:
            if boolean:
                np.not_equal(src.take(idx), 0, out=buf, casting="unsafe")
            else:
                src.take(idx, out=buf)
        self._calls(self._set)

    def get(self):
        """Read the outputs read at every exchange into the master's y, yb."""
        self._calls(self._get)

    def get_on_demand(self):
        self._calls(self._get_on_demand)

    def do_step(self, t, h):
        self._check("fmi2DoStep", self._do_step(self._comp, t, h, 1))


def _run_fmpy(scenario, ssp_path, coupling, progress, time_grid="float"):
    from fmpy import extract
    from fmpy.fmi1 import FMICallException
    from fmpy.ssp.simulation import add_path, free_fmu, instantiate_fmu
    from fmpy.ssp.ssd import find_components, get_connections, read_ssd

    if coupling not in COUPLINGS:
        raise ValueError(f"unknown coupling {coupling!r} (known: {', '.join(COUPLINGS)})")
    h = scenario.comm_step
    n_steps = int(round(scenario.duration / h))
    times, steps = _time_grid(h, n_steps, time_grid)
    rec_every = scenario.sim.record_every
    fall_status = scenario.fall.status
    messages = _fmpy_logger()
    del messages[:]
    wall0 = time.perf_counter()
    ssd = read_ssd(str(ssp_path))
    add_path(ssd.system)
    components = find_components(ssd.system)
    connections = get_connections(ssd.system)
    by_name = {c.name: c for c in components}
    con = {c.name: {x.name: x for x in c.connectors} for c in components}
    legs = [by_name[leg_component(leg)] for leg in LEGS]
    coord = by_name.get(COORDINATION)
    unzipdir = extract(str(ssp_path))
    # what is read when, as native reads it: the connected outputs and the controllers' torques
    # and phase at every exchange; the plant's trunk and feet where the result needs them (the
    # records, a leg's transition); the controllers' stance, unless connected, at the records
    # only, to check the phase rule the master takes it from in between (cosim.controllers.FMUBank)
    connected = {id(a) for a, _ in connections}
    recorded = {id(con[PLANT][v]) for v, _ in PLANT_FIELDS}
    stance_cons = [con[c.name]["stance"] for c in legs]
    stance_read = all(id(c) in connected for c in stance_cons)

    def read(comp, c):
        if id(c) in connected or (comp.name != PLANT and c.name != "stance"):
            return 0
        if comp.name == PLANT:
            return 1 if id(c) in recorded else None
        return 1
    fields = [(f, con[PLANT][v]) for v, f in PLANT_FIELDS]
    fields += [(f"{leg}_{f}", con[c.name][v]) for leg, c in zip(LEGS, legs) for v, f in CONTROLLER_REAL]
    if coord is not None:
        fields += [(f, con[COORDINATION][v]) for v, f in COORDINATION_FIELDS]
    status = "ok"
    k_done = -1
    instantiated = []
    bar = _progress(progress, n_steps)
    t = 0.0
    rec = values = None
    try:
        params = {}
        for comp in components:
            params[comp.name] = _fmpy_parameter_set(comp)
            instantiate_fmu(comp, unzipdir, 0.0, scenario.duration, params[comp.name])
            instantiated.append(comp)
        # the phase rule's phi_AEP = 2 pi (1 - beta), beta from the SSV, else the FMU's start value;
        # the parameters are set in order, so of a beta given twice the last one holds
        beta = [([float(p.value) for p in params[c.name].parameters if p.name == f"{c.name}.beta"]
                 or [float(c.variables["beta"].start)])[-1] for c in legs]
        phi_aep = [phi_AEP(b) for b in beta]
        values = _Values(components, connections, read)
        ports = {comp.name: _Port(comp, values) for comp in components}
        order = [ports[comp.name] for comp in components]         # fmpy's order of the components
        plant, leg_ports = ports[PLANT], [ports[c.name] for c in legs]
        stepped_after_plant = leg_ports + ([ports[COORDINATION]] if coord is not None else [])
        # gauss-seidel sets the controllers' omega_mod, chi_mod again after the coordination's exchange
        mod_ports = [_Port(c, values, [x for x in c.connectors if x.name in COORDINATION_LEG_OUTPUTS])
                     for c in legs] if coord is not None else []
        y, yb = values.y, values.yb
        y_at, yb_at = memoryview(y), memoryview(yb)        # their values as Python numbers
        iz, iroll, ipitch = (values.index(con[PLANT][v]) for v in ("trunk.r[3]", "trunk.rpy[1]", "trunk.rpy[2]"))
        _, od0, od1 = values.blocks[(PLANT, "real on demand")]
        phi_rule = [(values.index(con[c.name]["phi"]), a) for c, a in zip(legs, phi_aep)]
        st_idx = [values.index(c) for c in stance_cons]
        rec = np.empty((n_steps + 1, len(y)))
        stances = []
        # the exchange after initialization (fmpy's simulate_ssp would start from zeros)
        for port in order:
            port.get()

        def exchange(port_list):
            """Set each component's inputs, read its outputs (no step)."""
            for port in port_list:
                port.set()
                port.get()

        prev_stance = None
        for k in range(n_steps + 1):
            t = times[k]
            if coupling == "gauss-seidel":
                # the controllers get the plant's outputs at t_k; tau is feedthrough (no step)
                exchange(leg_ports)
                if coord is not None:
                    # the stance and phase of t_k -> omega_mod, chi_mod of t_k, for the controllers' doStep
                    exchange([ports[COORDINATION]])
                    for port in mod_ports:
                        port.set()
            record = k % rec_every == 0
            if record and not stance_read:
                for port in leg_ports:
                    port.get_on_demand()
            if stance_read or k == 0:
                stance = tuple([yb_at[i] != 0 for i in st_idx])
            else:
                # after any doStep the phase lies in [0, phi_AEP] in swing, in (phi_AEP, 2 pi] in stance
                stance = tuple([y_at[i] > a for i, a in phi_rule])
                if record and stance != tuple([yb_at[i] != 0 for i in st_idx]):
                    i = [s != (yb_at[j] != 0) for s, j in zip(stance, st_idx)].index(True)
                    status = (f"controller error at t = {k * h:.4f} s: leg {LEGS[i]}'s stance output "
                              f"{yb_at[st_idx[i]] != 0} disagrees with its phase {y_at[phi_rule[i][0]]:.6f} rad")
                    break
            if record or stance != prev_stance:
                # a record, or a leg's transition: the plant's trunk and feet at t_k too
                plant.get_on_demand()
                rec[k] = y
                fell = record and fall_status(k * h, y_at[iz], y_at[iroll], y_at[ipitch])
                y[od0:od1] = np.nan
            else:
                rec[k] = y
                fell = False
            stances.append(stance)
            prev_stance = stance
            k_done = k
            if fell or k == n_steps:
                break
            dt = steps[k]
            if coupling == "jacobi":
                # fmpy.ssp.simulation.simulate_ssp's loop body (set, step, get per component),
                # with the reads after all steps: the same values, the FMUs share no state
                for port in order:
                    port.set()
                    port.do_step(t, dt)
                for port in order:
                    port.get()
            else:
                plant.set()
                plant.do_step(t, dt)
                plant.get()
                for port in stepped_after_plant:
                    port.do_step(t, dt)
            if bar is not None and k % 500 == 0:
                bar.update(500 if k else 0)
    except FMICallException as e:
        errors = [m for m in messages if "[ERROR]" in m or "[FATAL]" in m]
        status = f"FMU error at t = {t:.4f} s: {e}" + (f": {errors[-1]}" if errors else "")
    finally:
        if bar is not None:
            bar.close()
        for comp in instantiated:
            try:
                free_fmu(comp)
            except Exception:
                try:
                    comp.fmu.freeInstance()
                except Exception:
                    pass
        shutil.rmtree(unzipdir, ignore_errors=True)
        _release_freed_instances()
    n = k_done + 1
    series = np.zeros(n, dtype=series_dtype())
    if n:
        series["time"] = np.arange(n) * h
        for f, c in fields:
            series[f] = rec[:n, values.index(c)]
        stances = np.array(stances[:n], dtype=bool)
        for i, leg in enumerate(LEGS):
            series[f"{leg}_stance"] = stances[:, i]
    wall = time.perf_counter() - wall0
    return walk_result_from_series(series, scenario, wall, status,
                                   {"master": "fmpy-ssp", "coupling": coupling, "time_grid": time_grid})


# ------------------------------------------------------------------ libcosim
def _run_libcosim(scenario, ssp_path, progress, block=500):
    """libcosim's fixed-step algorithm on the SSP (its own step size: the SSP's
    osp:FixedStepAlgorithm baseStepSize).  The outputs are recorded by a time series
    observer (which exposes only the observed variables, unlike the last-value observer that
    makes libcosim read every variable of every FMU at every step), read every `block` steps;
    `stance` is a Boolean, which that observer does not record: it is the controllers' phase
    rule, as cosim.controllers.FMUBank uses it (after a step, stance iff phi > phi_AEP =
    2 pi (1 - beta); at t = 0 the parameter stance_start)."""
    from ctypes import POINTER, c_double, c_int, c_int64, c_size_t, c_uint32

    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy._internal import get_last_error_message, libcosimc, wrap_function

    h = scenario.comm_step
    n_steps = int(round(scenario.duration / h))
    rec_every = scenario.sim.record_every
    fall_status = scenario.fall.status
    ssv = _ssv_values(ssp_path)
    stance0 = [ssv[leg_component(leg)].get("stance_start", True) for leg in LEGS]
    phi_aep = [phi_AEP(float(ssv[leg_component(leg)]["beta"])) for leg in LEGS]
    log_output_level(CosimLogLevel.ERROR)
    wall0 = time.perf_counter()
    ex = CosimExecution.from_ssp_file(str(ssp_path))
    obs = CosimObserver.create_time_series(block + 16)
    ex.add_observer(obs)
    plant = ex.slave_index_from_instance_name(PLANT)
    pvars = {v.name.decode(): v.reference for v in ex.slave_variables(plant)}
    observed = [(plant, pvars[v]) for v, _ in PLANT_FIELDS]
    for leg in LEGS:
        idx = ex.slave_index_from_instance_name(leg_component(leg))
        lv = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
        observed += [(idx, lv[v]) for v, _ in CONTROLLER_REAL]
    columns = [f for _, f in PLANT_FIELDS] + [f"{leg}_{f}" for leg in LEGS for _, f in CONTROLLER_REAL]
    idx = ex.slave_index_from_instance_name(COORDINATION)        # None in the uncoupled system
    if idx is not None:
        cv = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
        observed += [(idx, cv[v]) for v, _ in COORDINATION_FIELDS]
        columns += [f for _, f in COORDINATION_FIELDS]
    for slave, ref in observed:
        if not obs.start_time_series(slave, ref, CosimVariableType.REAL):
            raise RuntimeError(f"libcosim cannot observe variable {ref} of slave {slave}")
    # called directly: libcosimpy's wrapper takes step number 0 for "no sample" and drops it
    get_samples = wrap_function(lib=libcosimc(), funcname="cosim_observer_slave_get_real_samples",
                                argtypes=[POINTER(CosimObserver), c_int, c_uint32, c_int64, c_size_t,
                                          POINTER(c_double), POINTER(c_int64), POINTER(c_int64)],
                                restype=c_int64)
    ptr = obs._CosimObserver__ptr
    values, steps, times = (c_double * (block + 1))(), (c_int64 * (block + 1))(), (c_int64 * (block + 1))()

    series = np.zeros(n_steps + 1, dtype=series_dtype())
    status = "ok"
    k_done = -1
    bar = _progress(progress, n_steps)
    k0 = 0                  # first step number not read yet
    try:
        while k0 <= n_steps:
            if k0 == 0:          # the first call initializes (the plant settles); samples 0..k1
                todo = max(1, min(block, n_steps))
                k1 = min(todo, n_steps)
            else:                # samples k0..k1
                todo = min(block, n_steps - k0 + 1)
                k1 = k0 + todo - 1
            if not ex.step(todo):
                raise RuntimeError(get_last_error_message())
            count = k1 - k0 + 1
            for (slave, ref), col in zip(observed, columns):
                got = get_samples(ptr, slave, ref, k0, count, values, steps, times)
                if got != count or steps[0] != k0 or steps[count - 1] != k1:
                    raise RuntimeError(f"libcosim's observer returned {got} samples from step {steps[0]}, "
                                       f"expected {count} from step {k0}")
                series[col][k0:k1 + 1] = values[:count]
            series["time"][k0:k1 + 1] = np.arange(k0, k1 + 1) * h
            for i, leg in enumerate(LEGS):
                st = series[f"{leg}_phi"][k0:k1 + 1] > phi_aep[i]
                if k0 == 0:
                    st[0] = stance0[i]
                series[f"{leg}_stance"][k0:k1 + 1] = st
            k_done = k1
            fell = False
            for k in range(k0 + (-k0) % rec_every, k1 + 1, rec_every):
                r = series[k]
                if fall_status(k * h, r["z"], r["roll"], r["pitch"]):
                    k_done, fell = k, True
                    break
            if bar is not None:
                bar.update(k1 - k0)
            if fell:
                break
            k0 = k1 + 1
    except (RuntimeError, AssertionError) as e:
        status = f"libcosim error at t = {max(k_done, 0) * h:.4f} s: {e}"
    finally:
        if bar is not None:
            bar.close()
        del ex           # frees the FMU instances (the plant's PyBullet client)
        _release_freed_instances()
    wall = time.perf_counter() - wall0
    return walk_result_from_series(series[:k_done + 1], scenario, wall, status,
                                   {"master": "libcosim", "coupling": "jacobi"})


def _release_freed_instances():
    """Collect the freed FMU instances now: a pythonfmu slave object is part of reference
    cycles (its getters close over it), so after fmi2FreeInstance the plant's PyBullet client
    is released only when the cyclic garbage collector next runs, not at the end of the walk."""
    import gc
    gc.collect()


def _ssv_values(ssp_path):
    """{component: {parameter: value}} from the SSP's SSV files (Real, Integer, Boolean)."""
    import zipfile
    from xml.etree import ElementTree

    ns = {"ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    out = {}
    with zipfile.ZipFile(ssp_path) as z:
        for comp in [leg_component(leg) for leg in LEGS] + [PLANT]:
            values = {}
            root = ElementTree.fromstring(z.read(f"resources/{comp}.ssv"))
            for p in root.iterfind("ssv:Parameters/ssv:Parameter", ns):
                for typ in ("Real", "Integer", "Boolean"):
                    e = p.find(f"ssv:{typ}", ns)
                    if e is not None:
                        v = e.get("value").strip()
                        values[p.get("name")] = (float(v) if typ == "Real" else int(v) if typ == "Integer"
                                                 else v.lower() in ("true", "1"))
            out[comp] = values
    return out
