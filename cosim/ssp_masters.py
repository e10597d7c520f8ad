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
reads the plant's trunk and feet (outputs no FMU takes) only where the result uses them, as
native does: at the records (every sim.output_interval) and where a leg's stance changed;
its series holds NaN for them at the other points.  libcosim's observer has them at every
point (libcosim reads every observed variable at every step).
"""

import math
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from .master import WalkResult, ensure_coordination_fmu, record_dtype, summarize
from lc_core.interface import COORDINATION_LEG_OUTPUTS, LEGS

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
    """The values the master passes, in NumPy arrays: y the Real outputs of every component,
    yb the Boolean ones, u and ub the inputs, one contiguous block per component (and group);
    pass_on() is every connection's b.value = a.value at once (np.take from y into u; a
    Boolean as value != 0).  A component reads and writes its block through ctypes arrays
    that are views of these arrays (_Port)."""

    def __init__(self, components, connections, read):
        """read(component, connector): 0 read at every exchange, 1 read on demand
        (_Port.get_on_demand), None never read (a Real output), for the outputs."""
        self.slot = {}            # id(connector) -> (kind "y", "yb", "u" or "ub", index)
        self.blocks = {}          # (component name, block) -> (kind, start, stop)
        sizes = {"y": 0, "yb": 0, "u": 0, "ub": 0}

        def block(comp, name, kind, connectors):
            start = sizes[kind]
            for c in connectors:
                self.slot[id(c)] = (kind, sizes[kind])
                sizes[kind] += 1
            self.blocks[(comp.name, name)] = (kind, start, sizes[kind])

        for comp in components:
            typ = {c.name: comp.variables[c.name].type for c in comp.connectors}
            bad = sorted({t for t in typ.values() if t not in ("Real", "Boolean")})
            if bad:
                raise ValueError(f"{comp.name}: connectors of type {', '.join(bad)} (only Real and Boolean are passed)")
            outs = [c for c in comp.connectors if c.kind == "output"]
            ins = [c for c in comp.connectors if c.kind == "input"]
            block(comp, "real", "y", [c for c in outs if typ[c.name] == "Real" and read(comp, c) == 0])
            block(comp, "real on demand", "y", [c for c in outs if typ[c.name] == "Real" and read(comp, c) == 1])
            block(comp, "bool", "yb", [c for c in outs if typ[c.name] == "Boolean"])
            block(comp, "real in", "u", [c for c in ins if typ[c.name] == "Real"])
            block(comp, "bool in", "ub", [c for c in ins if typ[c.name] == "Boolean"])
        self.y = np.full(sizes["y"], np.nan)
        self.yb = np.zeros(sizes["yb"], dtype=np.int32)
        self.u = np.zeros(sizes["u"])
        self.ub = np.zeros(sizes["ub"], dtype=np.int32)
        src = {"u": [0] * sizes["u"], "ub": [0] * sizes["ub"]}
        for a, b in connections:
            kind, i = self.slot[id(b)]
            akind, j = self.slot.get(id(a), (None, None))
            if akind != {"u": "y", "ub": "yb"}[kind]:
                raise ValueError(f"connection to {b.name}: its source {a.name} is not a read output of its type")
            src[kind][i] = j
        if len({id(b) for _, b in connections}) != sizes["u"] + sizes["ub"]:
            raise ValueError("every input of the system must be connected once")
        self._src, self._src_b = np.array(src["u"], dtype=np.intp), np.array(src["ub"], dtype=np.intp)

    def pass_on(self):
        np.take(self.y, self._src, out=self.u)
        if len(self.ub):
            self.ub[:] = self.yb[self._src_b] != 0

    def index(self, connector):
        return self.slot[id(connector)][1]


class _Port:
    """One component's FMI calls on its blocks of _Values: one fmi2SetReal / fmi2SetBoolean
    for all its inputs, one fmi2GetReal / fmi2GetBoolean for its outputs read at every
    exchange (another fmi2GetReal for those read on demand), through the bare FMI functions
    (cosim.controllers.bare_function), straight from and into the master's arrays, instead of
    fmpy.ssp.simulation's set_value / get_value per connector (two array builds and a wrapper
    per call, and a Python value per connector).  The same values: Reals as doubles, Booleans
    as value != 0 (set); a failing call raises fmpy's FMICallException, as fmpy's wrappers do."""

    def __init__(self, comp, values):
        import ctypes

        from .controllers import bare_function

        fn = {name: bare_function(comp.fmu, name) for name in
              ("fmi2SetReal", "fmi2GetReal", "fmi2SetBoolean", "fmi2GetBoolean", "fmi2DoStep")}
        self._comp = ctypes.c_void_p(comp.fmu.component)
        self._do_step = fn["fmi2DoStep"]
        vr = {c.name: comp.variables[c.name].valueReference for c in comp.connectors}
        by_slot = {values.slot[id(c)]: c.name for c in comp.connectors if id(c) in values.slot}
        ctype = {"y": ctypes.c_double, "u": ctypes.c_double, "yb": ctypes.c_int, "ub": ctypes.c_int}

        def call(block, name):
            """(FMI function, name, component, vr array, count, value view) of a block, or None if empty."""
            kind, a, b = values.blocks[(comp.name, block)]
            if a == b:
                return None
            array = getattr(values, kind)
            refs = (ctypes.c_uint * (b - a))(*[vr[by_slot[(kind, i)]] for i in range(a, b)])
            view = (ctype[kind] * (b - a)).from_buffer(array, a * array.itemsize)
            return (fn[name], name, self._comp, refs, ctypes.c_size_t(b - a), view)

        self._set = [c for c in (call("real in", "fmi2SetReal"), call("bool in", "fmi2SetBoolean")) if c]
        self._get = [c for c in (call("real", "fmi2GetReal"), call("bool", "fmi2GetBoolean")) if c]
        self._get_on_demand = [c for c in (call("real on demand", "fmi2GetReal"),) if c]

    @staticmethod
    def _calls(calls):
        for f, name, comp, refs, n, view in calls:
            st = f(comp, refs, n, view)
            if st > 1:
                from fmpy.fmi1 import FMICallException
                raise FMICallException(function=name, status=st)

    def set(self):
        """Set the inputs (from the master's u, ub)."""
        self._calls(self._set)

    def get(self):
        """Read the outputs read at every exchange into the master's y, yb."""
        self._calls(self._get)

    def get_on_demand(self):
        self._calls(self._get_on_demand)

    def do_step(self, t, h):
        st = self._do_step(self._comp, t, h, 1)
        if st > 1:
            from fmpy.fmi1 import FMICallException
            raise FMICallException(function="fmi2DoStep", status=st)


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
    # which output is read when: connected ones and the controllers' at every exchange, the
    # plant's trunk and feet where the result needs them (records, transitions), as native does
    connected = {id(a) for a, _ in connections}
    recorded = {id(con[PLANT][v]) for v, _ in PLANT_FIELDS}

    def read(comp, c):
        if id(c) in connected or comp.name != PLANT:
            return 0
        return 1 if id(c) in recorded else None

    # the series' fields: (field, index into y) and (field, index into yb)
    fields = [(f, con[PLANT][v]) for v, f in PLANT_FIELDS]
    fields += [(f"{leg}_{f}", con[c.name][v]) for leg, c in zip(LEGS, legs) for v, f in CONTROLLER_REAL]
    if coord is not None:
        fields += [(f, con[COORDINATION][v]) for v, f in COORDINATION_FIELDS]
    stance_fields = [(f"{leg}_stance", con[c.name]["stance"]) for leg, c in zip(LEGS, legs)]
    status = "ok"
    k_done = -1
    instantiated = []
    bar = _progress(progress, n_steps)
    t = 0.0
    rec = recb = None
    try:
        for comp in components:
            instantiate_fmu(comp, unzipdir, 0.0, scenario.duration, _fmpy_parameter_set(comp))
            instantiated.append(comp)
        values = _Values(components, connections, read)
        ports = {comp.name: _Port(comp, values) for comp in components}
        order = [ports[comp.name] for comp in components]         # fmpy's order of the components
        plant, leg_ports = ports[PLANT], [ports[c.name] for c in legs]
        stepped_after_plant = leg_ports + ([ports[COORDINATION]] if coord is not None else [])
        y, yb = values.y, values.yb
        y_at = memoryview(y)                  # y's values as Python floats (the fall test)
        iz, iroll, ipitch = (values.index(con[PLANT][v]) for v in ("trunk.r[3]", "trunk.rpy[1]", "trunk.rpy[2]"))
        _, od0, od1 = values.blocks[(PLANT, "real on demand")]
        # the controllers' omega_mod, chi_mod (gauss-seidel sets them again after the coordination)
        mods = []
        if coord is not None:
            import ctypes
            from .controllers import bare_function
            for comp in legs:
                cs = [c for c in comp.connectors if c.name in COORDINATION_LEG_OUTPUTS]
                idx = np.array([values.index(c) for c in cs], dtype=np.intp)
                buf = np.zeros(len(cs))
                refs = (ctypes.c_uint * len(cs))(*[comp.variables[c.name].valueReference for c in cs])
                view = (ctypes.c_double * len(cs)).from_buffer(buf)
                mods.append((idx, buf, (bare_function(comp.fmu, "fmi2SetReal"), "fmi2SetReal",
                                        ctypes.c_void_p(comp.fmu.component), refs, ctypes.c_size_t(len(cs)), view)))
        rec = np.empty((n_steps + 1, len(y)))
        recb = np.empty((n_steps + 1, len(yb)), dtype=np.int32)
        # the exchange after initialization (fmpy's simulate_ssp would start from zeros)
        for port in order:
            port.get()
        values.pass_on()

        def exchange(port_list):
            """Set each component's inputs, read its outputs (no step), pass them on."""
            for port in port_list:
                port.set()
                port.get()
            values.pass_on()

        prev_stance = None
        for k in range(n_steps + 1):
            t = times[k]
            if coupling == "gauss-seidel":
                # the controllers get the plant's outputs at t_k; tau is feedthrough (no step)
                exchange(leg_ports)
                if coord is not None:
                    # the stance and phase of t_k -> omega_mod, chi_mod of t_k, for the controllers' doStep
                    exchange([ports[COORDINATION]])
                    for idx, buf, call in mods:
                        np.take(values.u, idx, out=buf)
                        _Port._calls((call,))
            stance = yb.tobytes()
            if k % rec_every == 0 or stance != prev_stance:
                # a record, or a leg's transition: the plant's trunk and feet at t_k too
                plant.get_on_demand()
                rec[k] = y
                fell = k % rec_every == 0 and fall_status(k * h, y_at[iz], y_at[iroll], y_at[ipitch])
                y[od0:od1] = np.nan
            else:
                rec[k] = y
                fell = False
            recb[k] = yb
            prev_stance = stance
            k_done = k
            if fell or k == n_steps:
                break
            dt = steps[k]
            if coupling == "jacobi":
                for port in order:          # fmpy.ssp.simulation.simulate_ssp's loop body
                    port.set()
                    port.do_step(t, dt)
                    port.get()
            else:
                plant.set()
                plant.do_step(t, dt)
                plant.get()
                for port in stepped_after_plant:
                    port.do_step(t, dt)
            values.pass_on()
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
        for f, c in stance_fields:
            series[f] = recb[:n, values.index(c)] != 0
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
    phi_aep = [2.0 * math.pi * (1.0 - float(ssv[leg_component(leg)]["beta"])) for leg in LEGS]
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
