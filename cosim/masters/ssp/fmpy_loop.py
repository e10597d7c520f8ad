"""The fmpy SSP master: fmpy.ssp.simulation's loop on the walk's SSP, in either coupling
order (cosim.masters.ssp explains the orders), with the FMI calls made on the master's
arrays (_Values, _Port) instead of one fmpy wrapper call per connector."""

from __future__ import annotations

import ctypes
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from fmpy import extract
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.logging import addLoggerProxy
from fmpy.ssp.simulation import add_path, free_fmu, instantiate_fmu
from fmpy.ssp.ssd import Parameter, ParameterSet, find_components, get_connections, read_ssd

from cosim.analysis.summary import WalkResult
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

if TYPE_CHECKING:
    from cosim.scenario.model import Scenario

COUPLINGS = ("jacobi", "gauss-seidel")


def fmpy_parameter_set(component: Any) -> ParameterSet:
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


_FMPY_LOG: dict[str, Any] = {"messages": [], "callbacks": None}


def fmpy_logger() -> list[str]:
    """Make fmpy's logger proxy call a logger of this module that lives as long as the process.

    fmpy formats FMU messages in a native proxy that calls the last Python logger given to
    fmpy.logging.addLoggerProxy, for every fmi2CallbackFunctions (fmpy's default ones too);
    a logger that has been garbage-collected since (cosim.masters.banks.FMUBank's, after the
    bank is closed) would crash the process at the next message.  Warnings and errors are
    kept (the last 200) for the status of a failed run."""
    if _FMPY_LOG["callbacks"] is None:
        store = _FMPY_LOG["messages"]

        def log(env: Any, name: bytes | None, status: int, category: bytes, message: bytes) -> None:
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


def time_grid_points(h: float, n_steps: int, kind: str) -> tuple[list[float], list[float]]:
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

    def __init__(self, components: list, connections: list, read: Callable[[Any, Any], int | None]) -> None:
        """read(component, connector) for an output: 0 read at every exchange, 1 on demand
        (_Port.get_on_demand), None never read."""
        self.slot: dict[int, int] = {}        # id(output connector) -> index in y or yb
        self.blocks: dict[tuple[str, str], tuple[str, int, int]] = {}   # (component, group) -> (array, start, stop)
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
        # (Any: ctypes and memoryview take them as buffers, which numpy's stubs declare from Python 3.12 on)
        self.y: Any = np.full(sizes["y"], np.nan)
        self.yb: Any = np.zeros(sizes["yb"], dtype=np.int32)

    def index(self, connector: Any) -> int:
        """The index of an output connector in y or yb."""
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

    def __init__(self, comp: Any, values: _Values, inputs: list | None = None) -> None:
        fn = {name: bare_function(comp.fmu, name) for name in
              ("fmi2SetReal", "fmi2GetReal", "fmi2SetBoolean", "fmi2GetBoolean", "fmi2DoStep")}
        self._comp = ctypes.c_void_p(comp.fmu.component)
        self._do_step = fn["fmi2DoStep"]
        vr = {c.name: comp.variables[c.name].valueReference for c in comp.connectors}
        name_at: dict[tuple[str, int], str] = {}      # (array name, index) -> output
        for c in comp.connectors:
            if id(c) in values.slot:
                name_at[("y" if comp.variables[c.name].type == "Real" else "yb", values.slot[id(c)])] = c.name

        def call(f: str, refs: list[int], view: Any) -> tuple:
            return (fn[f], f, self._comp, (ctypes.c_uint * len(refs))(*refs), ctypes.c_size_t(len(refs)), view)

        def get(group: str) -> list[tuple]:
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
        self._set: list[tuple] = []
        self._gather: list[tuple] = []
        for typ, f in (("Real", "fmi2SetReal"), ("Boolean", "fmi2SetBoolean")):
            cs = [c for c in inputs if comp.variables[c.name].type == typ]
            if not cs:
                continue
            src = [values.index(values.source[id(c)]) for c in cs]
            refs = [vr[c.name] for c in cs]
            view: Any
            if typ == "Real" and src == list(range(src[0], src[0] + len(src))):
                view = (ctypes.c_double * len(cs)).from_buffer(values.y, src[0] * values.y.itemsize)
            else:
                buf: Any = np.zeros(len(cs), dtype=np.float64 if typ == "Real" else np.int32)
                array_type = (ctypes.c_double if typ == "Real" else ctypes.c_int) * len(cs)
                view = array_type.from_buffer(buf)
                self._gather.append((values.y if typ == "Real" else values.yb, np.array(src, dtype=np.intp),
                                     buf, typ == "Boolean"))
            self._set.append(call(f, refs, view))

    @staticmethod
    def _check(name: str, st: int) -> None:
        if st > 1:
            raise FMICallException(function=name, status=st)

    @classmethod
    def _calls(cls, calls: list[tuple]) -> None:
        for f, name, comp, refs, n, view in calls:
            cls._check(name, f(comp, refs, n, view))

    def set(self) -> None:
        """Set the inputs: the connected outputs as last read."""
        for src, idx, buf, boolean in self._gather:
            if boolean:
                np.not_equal(src.take(idx), 0, out=buf, casting="unsafe")
            else:
                src.take(idx, out=buf)
        self._calls(self._set)

    def get(self) -> None:
        """Read the outputs read at every exchange into the master's y, yb."""
        self._calls(self._get)

    def get_on_demand(self) -> None:
        """Read the outputs read on demand into the master's y, yb."""
        self._calls(self._get_on_demand)

    def do_step(self, t: float, h: float) -> None:
        """fmi2DoStep over [t, t + h]."""
        self._check("fmi2DoStep", self._do_step(self._comp, t, h, 1))


class PushInputs:
    """The scenario's pushes as the plant FMU's push inputs (push.force, push.point,
    push.trunk_frame), set for each step from the same schedule as the native master's
    (cosim.masters.disturbance.Disturbances.force_at)."""

    def __init__(self, comp: Any, scenario: Scenario) -> None:
        self.fmu = comp.fmu
        var = comp.variables
        self.real = [var[f"push.{n}[{j}]"].valueReference for n in ("force", "point") for j in (1, 2, 3)]
        self.frame = [var["push.trunk_frame"].valueReference]
        self.schedule = Disturbances(scenario)
        self.active: Any = None

    def set(self, t: float) -> None:
        """The push inputs of the step from t (set when the active push changed)."""
        p = self.schedule.force_at(t)
        if p is not self.active:
            self.fmu.setReal(self.real, [*p.force, *p.point] if p is not None else [0.0] * 6)
            self.fmu.setBoolean(self.frame, [p is not None and p.frame == "trunk"])
            self.active = p


@dataclass
class _System:
    """The SSP's system as fmpy reads it, and what is read when, as native reads it: the
    connected outputs and the controllers' torques and phase at every exchange; the plant's
    trunk and feet where the result needs them (the records, a leg's transition); the
    controllers' stance, unless connected, at the records only, to check the phase rule the
    master takes it from in between (cosim.masters.banks.FMUBank)."""
    components: list
    connections: list
    by_name: dict
    con: dict                       # component name -> {connector name: connector}
    legs: list                      # the controllers' components, LEGS order
    coord: Any                      # the coordination's component, or None
    stance_cons: list               # the controllers' stance connectors
    stance_read: bool               # the stance is connected (read at every exchange)
    connected: set
    recorded: set
    fields: list                    # (series field, connector) of the recorded outputs

    @classmethod
    def read(cls, ssp_path: Path) -> _System:
        ssd = read_ssd(str(ssp_path))
        add_path(ssd.system)
        components = find_components(ssd.system)
        connections = get_connections(ssd.system)
        by_name = {c.name: c for c in components}
        con = {c.name: {x.name: x for x in c.connectors} for c in components}
        legs = [by_name[LEG_COMPONENT.format(leg)] for leg in LEGS]
        coord = by_name.get(COORDINATION_COMPONENT)
        stance_cons = [con[c.name]["stance"] for c in legs]
        connected = {id(a) for a, _ in connections}
        fields = [(f, con[PLANT_COMPONENT][v]) for v, f in PLANT_FIELDS]
        fields += [(f"{leg}_{f}", con[c.name][v]) for leg, c in zip(LEGS, legs) for v, f in CONTROLLER_REAL]
        if coord is not None:
            fields += [(f, con[COORDINATION_COMPONENT][v]) for v, f in COORDINATION_FIELDS]
        return cls(components, connections, by_name, con, legs, coord, stance_cons,
                   all(id(c) in connected for c in stance_cons), connected,
                   {id(con[PLANT_COMPONENT][v]) for v, _ in PLANT_FIELDS}, fields)

    def read_when(self, comp: Any, c: Any) -> int | None:
        """_Values' rule: 0 read at every exchange, 1 on demand, None never."""
        if id(c) in self.connected or (comp.name != PLANT_COMPONENT and c.name != "stance"):
            return 0
        if comp.name == PLANT_COMPONENT:
            return 1 if id(c) in self.recorded else None
        return 1


def _instantiate(system: _System, unzipdir: str, duration: float, instantiated: list) -> dict:
    """Instantiate every component with its SSV parameters (appended to `instantiated` as they
    are, for the release); {component name: its fmpy ParameterSet}."""
    params = {}
    for comp in system.components:
        params[comp.name] = fmpy_parameter_set(comp)
        instantiate_fmu(comp, unzipdir, 0.0, duration, params[comp.name])
        instantiated.append(comp)
    return params


@dataclass
class _Wiring:
    """The master's arrays (_Values), the components' ports on them, and the indices the loop
    reads the fall test, the stance and the phase rule at."""
    values: _Values
    order: list                     # the ports in fmpy's order of the components
    plant: _Port
    leg_ports: list
    stepped_after_plant: list       # gauss-seidel: the ports stepped after the plant's step
    coord_port: _Port | None
    mod_ports: list                 # gauss-seidel: the controllers' omega_mod, chi_mod inputs
    fall_idx: tuple                 # the indices of x, z, roll, pitch in y
    on_demand: tuple                # the plant's block read on demand in y: (start, stop)
    phi_rule: list                  # per leg (index of phi in y, phi_AEP)
    st_idx: list                    # per leg the index of stance in yb
    push: PushInputs | None

    @classmethod
    def build(cls, system: _System, params: dict, scenario: Scenario) -> _Wiring:
        con, legs, coord = system.con, system.legs, system.coord
        # the phase rule's phi_AEP = 2 pi (1 - beta), beta from the SSV, else the FMU's start value;
        # the parameters are set in order, so of a beta given twice the last one holds
        beta = [([float(p.value) for p in params[c.name].parameters if p.name == f"{c.name}.beta"]
                 or [float(c.variables["beta"].start)])[-1] for c in legs]
        values = _Values(system.components, system.connections, system.read_when)
        ports = {comp.name: _Port(comp, values) for comp in system.components}
        leg_ports = [ports[c.name] for c in legs]
        coord_port = ports[COORDINATION_COMPONENT] if coord is not None else None
        mod_ports = [_Port(c, values, [x for x in c.connectors if x.name in COORDINATION_LEG_OUTPUTS])
                     for c in legs] if coord is not None else []
        fall_idx = tuple(values.index(con[PLANT_COMPONENT][v])
                         for v in ("trunk.r[1]", "trunk.r[3]", "trunk.rpy[1]", "trunk.rpy[2]"))
        _, od0, od1 = values.blocks[(PLANT_COMPONENT, "real on demand")]
        push = PushInputs(system.by_name[PLANT_COMPONENT], scenario) if scenario.pushes else None
        return cls(values, [ports[comp.name] for comp in system.components], ports[PLANT_COMPONENT], leg_ports,
                   leg_ports + ([coord_port] if coord_port is not None else []), coord_port, mod_ports, fall_idx,
                   (od0, od1), [(values.index(con[c.name]["phi"]), phi_AEP(b)) for c, b in zip(legs, beta)],
                   [values.index(c) for c in system.stance_cons], push)


@dataclass
class _Walk:
    """What the loop leaves: the rows of y at each point, the stances, the last point done,
    the time it reached (an FMU error's time) and the status."""
    rec: np.ndarray | None = None
    stances: list = field(default_factory=list)
    k_done: int = -1
    t: float = 0.0
    status: str = "ok"


def _exchange(port_list: list) -> None:
    """Set each component's inputs, read its outputs (no step)."""
    for port in port_list:
        port.set()
        port.get()


def _initial_exchange(w: _Wiring) -> None:
    """The exchange after initialization (fmpy's simulate_ssp would start from zeros): every
    output read, then every component's inputs set from them and its outputs read again, so
    that the feedthrough outputs (the controllers' tau) are those of the plant's start outputs
    (the settled robot's), as in a master that exchanges in Initialization Mode."""
    for port in w.order:
        port.get()
    _exchange(w.order)


def _gauss_seidel_exchange(w: _Wiring) -> None:
    """The controllers get the plant's outputs at t_k (tau is feedthrough, no step); with the
    coordination, the stance and phase of t_k give the omega_mod, chi_mod of their doStep."""
    _exchange(w.leg_ports)
    if w.coord_port is not None:
        _exchange([w.coord_port])
        for port in w.mod_ports:
            port.set()


def _step_all(w: _Wiring, coupling: str, t: float, dt: float) -> None:
    """Every component's step over [t, t + dt] in the coupling's order."""
    if coupling == "jacobi":
        # fmpy.ssp.simulation.simulate_ssp's loop body (set, step, get per component),
        # with the reads after all steps: the same values, the FMUs share no state
        for port in w.order:
            port.set()
            port.do_step(t, dt)
        for port in w.order:
            port.get()
    else:
        w.plant.set()
        w.plant.do_step(t, dt)
        w.plant.get()
        for port in w.stepped_after_plant:
            port.do_step(t, dt)


def _stance_error(k: int, h: float, stance: tuple, w: _Wiring) -> str:
    """The status of a controller whose stance output disagrees with the phase rule."""
    yb_at, y_at = memoryview(w.values.yb), memoryview(w.values.y)
    i = [s != (yb_at[j] != 0) for s, j in zip(stance, w.st_idx)].index(True)
    return (f"controller error at t = {k * h:.4f} s: leg {LEGS[i]}'s stance output "
            f"{yb_at[w.st_idx[i]] != 0} disagrees with its phase {y_at[w.phi_rule[i][0]]:.6f} rad")


def _loop(walk: _Walk, w: _Wiring, scenario: Scenario, system: _System, coupling: str, times: list,
          steps: list, bar: Any) -> None:
    """The communication points 0..n: exchange, record, fall test, step; into `walk`."""
    h, n_steps = scenario.comm_step, len(steps)
    rec_every, fall_status, stance_read = scenario.sim.record_every, scenario.fall_status, system.stance_read
    y, yb = w.values.y, w.values.yb
    y_at, yb_at = memoryview(y), memoryview(yb)        # their values as Python numbers
    ix, iz, iroll, ipitch = w.fall_idx
    od0, od1 = w.on_demand
    plant, leg_ports, phi_rule, st_idx, push = w.plant, w.leg_ports, w.phi_rule, w.st_idx, w.push
    rec = walk.rec = np.empty((n_steps + 1, len(y)))
    stances = walk.stances
    k_done, t = -1, 0.0
    try:
        _initial_exchange(w)
        prev_stance = None
        for k in range(n_steps + 1):
            t = times[k]
            if coupling == "gauss-seidel":
                _gauss_seidel_exchange(w)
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
                    walk.status = _stance_error(k, h, stance, w)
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
            if push is not None:
                push.set(t)             # the plant's push inputs over [t, t + dt], as native applies them
            _step_all(w, coupling, t, steps[k])
            if bar is not None and k % 500 == 0:
                bar.update(500 if k else 0)
    finally:
        walk.k_done, walk.t = k_done, t


def _release(bar: Any, instantiated: list, unzipdir: str) -> None:
    """Close the bar, free every instance (fmpy's way, else the FMU's own), remove the extraction."""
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


def _series(walk: _Walk, w: _Wiring | None, system: _System, h: float) -> np.ndarray:
    """The series (series_dtype) of the points 0..k_done."""
    n = walk.k_done + 1
    series = np.zeros(n, dtype=series_dtype())
    if n and w is not None and walk.rec is not None:
        series["time"] = np.arange(n) * h
        for f, c in system.fields:
            series[f] = walk.rec[:n, w.values.index(c)]
        stances = np.array(walk.stances[:n], dtype=bool)
        for i, leg in enumerate(LEGS):
            series[f"{leg}_stance"] = stances[:, i]
    return series


def run_fmpy(scenario: Scenario, ssp_path: Path, coupling: str, progress: bool,
             time_grid: str = "float") -> WalkResult:
    """The walk of the SSP at ssp_path in the coupling order ("jacobi" or "gauss-seidel") on the
    time grid of run_walk_ssp; a FMU's failure ends it with its status, as a fall does."""
    if coupling not in COUPLINGS:
        raise ValueError(f"unknown coupling {coupling!r} (known: {', '.join(COUPLINGS)})")
    h = scenario.comm_step
    n_steps = int(round(scenario.duration / h))
    times, steps = time_grid_points(h, n_steps, time_grid)
    messages = fmpy_logger()
    del messages[:]
    wall0 = time.perf_counter()
    system = _System.read(ssp_path)
    unzipdir = extract(str(ssp_path))
    walk, wiring = _Walk(), None
    instantiated: list = []
    bar = progress_bar(progress, n_steps)
    try:
        params = _instantiate(system, unzipdir, scenario.duration, instantiated)
        wiring = _Wiring.build(system, params, scenario)
        _loop(walk, wiring, scenario, system, coupling, times, steps, bar)
    except FMICallException as e:
        errors = [m for m in messages if "[ERROR]" in m or "[FATAL]" in m]
        walk.status = f"FMU error at t = {walk.t:.4f} s: {e}" + (f": {errors[-1]}" if errors else "")
    finally:
        _release(bar, instantiated, unzipdir)
    series = _series(walk, wiring, system, h)
    wall = time.perf_counter() - wall0
    return walk_result_from_series(series, scenario, wall, walk.status,
                                   {"master": "fmpy-ssp", "coupling": coupling, "time_grid": time_grid})
