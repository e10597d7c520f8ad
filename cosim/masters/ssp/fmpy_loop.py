"""The fmpy SSP master: fmpy.ssp.simulation's loop on the walk's SSP, in either coupling
order (cosim.masters.ssp explains the orders), with the FMI calls made on the master's
arrays (_Values, _Port) instead of one fmpy wrapper call per connector."""

import ctypes
import shutil
import time

import numpy as np
from fmpy import extract
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.logging import addLoggerProxy
from fmpy.ssp.simulation import add_path, free_fmu, instantiate_fmu
from fmpy.ssp.ssd import Parameter, ParameterSet, find_components, get_connections, read_ssd

from cosim.build.ssp import COORDINATION_COMPONENT, LEG_COMPONENT, PLANT_COMPONENT
from cosim.masters.banks import bare_function, release_freed_instances
from cosim.masters.disturbance import Disturbances
from cosim.masters.ssp.series import (
    CONTROLLER_REAL,
    COORDINATION_FIELDS,
    PLANT_FIELDS,
    series_dtype,
    walk_result_from_series,
)
from cosim.progress import progress_bar
from lc_core.interface import COORDINATION_LEG_OUTPUTS, FMI_STATUS_LABELS, LEGS
from lc_core.oscillator import phi_AEP

COUPLINGS = ("jacobi", "gauss-seidel")

def fmpy_parameter_set(component):
    """The component's SSV parameter sets as one fmpy ParameterSet, names prefixed with the
    component's name (what fmpy.ssp.simulation.set_parameters expects), values typed (fmpy
    would take the Boolean "false" for true: it tests value != 0.0 on the string)."""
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


def fmpy_logger():
    """Make fmpy's logger proxy call a logger of this module that lives as long as the process.

    fmpy formats FMU messages in a native proxy that calls the last Python logger given to
    fmpy.logging.addLoggerProxy, for every fmi2CallbackFunctions (fmpy's default ones too);
    a logger that has been garbage-collected since (cosim.masters.banks.FMUBank's, after the
    bank is closed) would crash the process at the next message.  Warnings and errors are
    kept (the last 200) for the status of a failed run."""
    if _FMPY_LOG["callbacks"] is None:
        store = _FMPY_LOG["messages"]

        def log(env, name, status, category, message):
            if status >= 1:
                who = name.decode("utf-8", "replace") if name else "?"
                store.append(f"{who}: [{FMI_STATUS_LABELS[min(status, 5)]}] {message.decode('utf-8', 'replace')}")
                del store[:-200]

        _FMPY_LOG["callbacks"] = (fmi2CallbackFunctions(), fmi2CallbackLoggerTYPE(log))
    cb, logger = _FMPY_LOG["callbacks"]
    # (again each time: it must be the last one given; addLoggerProxy replaces cb.logger by the
    # proxy, which must not be handed to it as the Python logger)
    cb.logger = logger
    addLoggerProxy(ctypes.byref(cb))
    return _FMPY_LOG["messages"]


def time_grid_points(h, n_steps, kind):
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
    (cosim.masters.banks.bare_function) on ctypes views of _Values' arrays, instead of
    fmpy.ssp.simulation's set_value / get_value per connector (two array builds and a
    wrapper per call, a Python value per connector, and a pass over the connections).  The
    Real inputs whose outputs lie in one run of y are set straight from y; others are
    gathered from y at set(); Booleans are set as value != 0.  The values are the same as
    fmpy's: the inputs hold the outputs of the last read.  A failing call raises fmpy's
    FMICallException, as fmpy's wrappers do."""

    def __init__(self, comp, values, inputs=None):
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


class PushInputs:
    """The scenario's pushes as the plant FMU's push inputs (push.force, push.point,
    push.trunk_frame), set for each step from the same schedule as the native master's
    (cosim.masters.disturbance.Disturbances.force_at)."""

    def __init__(self, comp, scenario):
        self.fmu = comp.fmu
        var = comp.variables
        self.real = [var[f"push.{n}[{j}]"].valueReference for n in ("force", "point") for j in (1, 2, 3)]
        self.frame = [var["push.trunk_frame"].valueReference]
        self.schedule = Disturbances(scenario)
        self.active = None

    def set(self, t):
        p = self.schedule.force_at(t)
        if p is not self.active:
            self.fmu.setReal(self.real, [*p.force, *p.point] if p is not None else [0.0] * 6)
            self.fmu.setBoolean(self.frame, [p is not None and p.frame == "trunk"])
            self.active = p


def run_fmpy(scenario, ssp_path, coupling, progress, time_grid="float"):
    if coupling not in COUPLINGS:
        raise ValueError(f"unknown coupling {coupling!r} (known: {', '.join(COUPLINGS)})")
    h = scenario.comm_step
    n_steps = int(round(scenario.duration / h))
    times, steps = time_grid_points(h, n_steps, time_grid)
    rec_every = scenario.sim.record_every
    fall_status = scenario.fall_status
    messages = fmpy_logger()
    del messages[:]
    wall0 = time.perf_counter()
    ssd = read_ssd(str(ssp_path))
    add_path(ssd.system)
    components = find_components(ssd.system)
    connections = get_connections(ssd.system)
    by_name = {c.name: c for c in components}
    con = {c.name: {x.name: x for x in c.connectors} for c in components}
    legs = [by_name[LEG_COMPONENT.format(leg)] for leg in LEGS]
    coord = by_name.get(COORDINATION_COMPONENT)
    unzipdir = extract(str(ssp_path))
    # what is read when, as native reads it: the connected outputs and the controllers' torques
    # and phase at every exchange; the plant's trunk and feet where the result needs them (the
    # records, a leg's transition); the controllers' stance, unless connected, at the records
    # only, to check the phase rule the master takes it from in between (cosim.masters.banks.FMUBank)
    connected = {id(a) for a, _ in connections}
    recorded = {id(con[PLANT_COMPONENT][v]) for v, _ in PLANT_FIELDS}
    stance_cons = [con[c.name]["stance"] for c in legs]
    stance_read = all(id(c) in connected for c in stance_cons)

    def read(comp, c):
        if id(c) in connected or (comp.name != PLANT_COMPONENT and c.name != "stance"):
            return 0
        if comp.name == PLANT_COMPONENT:
            return 1 if id(c) in recorded else None
        return 1
    fields = [(f, con[PLANT_COMPONENT][v]) for v, f in PLANT_FIELDS]
    fields += [(f"{leg}_{f}", con[c.name][v]) for leg, c in zip(LEGS, legs) for v, f in CONTROLLER_REAL]
    if coord is not None:
        fields += [(f, con[COORDINATION_COMPONENT][v]) for v, f in COORDINATION_FIELDS]
    status = "ok"
    k_done = -1
    instantiated = []
    bar = progress_bar(progress, n_steps)
    t = 0.0
    rec = values = None
    try:
        params = {}
        for comp in components:
            params[comp.name] = fmpy_parameter_set(comp)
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
        plant, leg_ports = ports[PLANT_COMPONENT], [ports[c.name] for c in legs]
        stepped_after_plant = leg_ports + ([ports[COORDINATION_COMPONENT]] if coord is not None else [])
        # gauss-seidel sets the controllers' omega_mod, chi_mod again after the coordination's exchange
        mod_ports = [_Port(c, values, [x for x in c.connectors if x.name in COORDINATION_LEG_OUTPUTS])
                     for c in legs] if coord is not None else []
        y, yb = values.y, values.yb
        y_at, yb_at = memoryview(y), memoryview(yb)        # their values as Python numbers
        ix, iz, iroll, ipitch = (values.index(con[PLANT_COMPONENT][v])
                                 for v in ("trunk.r[1]", "trunk.r[3]", "trunk.rpy[1]", "trunk.rpy[2]"))
        push = PushInputs(by_name[PLANT_COMPONENT], scenario) if scenario.pushes else None
        _, od0, od1 = values.blocks[(PLANT_COMPONENT, "real on demand")]
        phi_rule = [(values.index(con[c.name]["phi"]), a) for c, a in zip(legs, phi_aep)]
        st_idx = [values.index(c) for c in stance_cons]
        rec = np.empty((n_steps + 1, len(y)))
        stances = []
        def exchange(port_list):
            """Set each component's inputs, read its outputs (no step)."""
            for port in port_list:
                port.set()
                port.get()

        # the exchange after initialization (fmpy's simulate_ssp would start from zeros): every
        # output read, then every component's inputs set from them and its outputs read again,
        # so that the feedthrough outputs (the controllers' tau) are those of the plant's start
        # outputs (the settled robot's), as in a master that exchanges in Initialization Mode
        for port in order:
            port.get()
        exchange(order)

        prev_stance = None
        for k in range(n_steps + 1):
            t = times[k]
            if coupling == "gauss-seidel":
                # the controllers get the plant's outputs at t_k; tau is feedthrough (no step)
                exchange(leg_ports)
                if coord is not None:
                    # the stance and phase of t_k -> omega_mod, chi_mod of t_k, for the controllers' doStep
                    exchange([ports[COORDINATION_COMPONENT]])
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
                fell = record and fall_status(k * h, y_at[ix], y_at[iz], y_at[iroll], y_at[ipitch])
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
            if push is not None:
                push.set(t)             # the plant's push inputs over [t, t + dt], as native applies them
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
        release_freed_instances()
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
