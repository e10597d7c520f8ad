"""The SSP writer: QuadrupedWalk.ssp (the four LegController FMUs and QuadrupedPlant.fmu, or
QuadrupedPlantMuJoCo.fmu with sim.engine = "mujoco",
their 40 connections, one SSV parameter set per component with the scenario's values, the
communication step as OSP and OMSimulator annotations) and QuadrupedWalkCoordinated.ssp
(the same with Coordination.fmu and its 16 connections); docs/ssp-and-masters.md.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING
from xml.etree import ElementTree

from cosim.build.fmus import (
    COORDINATION_IDENTIFIER,
    ZIP_DATE,
    build,
    build_coordination,
    build_plant,
    plant_identifier,
    write_atomic,
)
from lc_core.interface import BOOLEAN_OUTPUTS, COORDINATION_LEG_INPUTS, COORDINATION_LEG_OUTPUTS, LEGS, STEP_OUTPUTS
from lc_core.interface import LEG_INPUTS as CONTROLLER_INPUTS

if TYPE_CHECKING:
    from cosim.scenario.model import Scenario

SSP_NAME = "QuadrupedWalk.ssp"
COORDINATED_SSP_NAME = "QuadrupedWalkCoordinated.ssp"

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
      # OMSimulator's own annotations (its SSD importer matches the prefix "oms:" literally)
      "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"}
LEG_COMPONENT = "leg_{}"          # the controller of leg XX is the component leg_XX
PLANT_COMPONENT = "plant"
ENGINE_NAMES = {"pybullet": "PyBullet", "mujoco": "MuJoCo"}     # sim.engine -> its name in the SSD's description
COORDINATION_COMPONENT = "coordination"
CONTROLLER_OUTPUTS = STEP_OUTPUTS + BOOLEAN_OUTPUTS       # the connected ones: torques, phase, stance
PLANT_TRUNK_OUTPUTS = tuple(f"trunk.{v}[{j}]" for v in ("r", "rpy", "v", "omega") for j in (1, 2, 3))
SSP_UNITS = {"s": {"s": 1}, "m": {"m": 1}, "rad": {"rad": 1}, "m/s": {"m": 1, "s": -1},
             "rad/s": {"rad": 1, "s": -1}, "N": {"kg": 1, "m": 1, "s": -2}, "N.m": {"kg": 1, "m": 2, "s": -2}}


def _plant_leg_outputs(leg: str) -> tuple[tuple[str, str], ...]:
    return ((f"{leg}.f_n", "N"), *((f"{leg}.theta[{j}]", "rad") for j in (1, 2, 3)),
            *((f"{leg}.dtheta[{j}]", "rad/s") for j in (1, 2, 3)),
            *((f"{leg}.p_foot[{j}]", "m") for j in (1, 2, 3)), *((f"{leg}.r_foot[{j}]", "m") for j in (1, 2)))


def _xml(root: ElementTree.Element) -> bytes:
    ElementTree.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="utf-8") + b"\n"


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _ssv(name: str, values: dict) -> bytes:
    E, S = ElementTree.Element, ElementTree.SubElement
    root = E(_q("ssv", "ParameterSet"), {"version": "1.0", "name": name})
    params = S(root, _q("ssv", "Parameters"))
    for key, v in values.items():
        p = S(params, _q("ssv", "Parameter"), {"name": key})
        if isinstance(v, bool):
            S(p, _q("ssv", "Boolean"), {"value": "true" if v else "false"})
        elif isinstance(v, int):
            S(p, _q("ssv", "Integer"), {"value": str(v)})
        else:
            S(p, _q("ssv", "Real"), {"value": repr(float(v))})
    return _xml(root)


_UNITS_OF = {"f_n": "N", "theta": "rad", "dtheta": "rad/s", "tau": "N.m", "phi": "rad", "omega_mod": "rad/s",
             "chi_mod": "N"}
_TRUNK_UNITS = {"r": "m", "rpy": "rad", "v": "m/s", "omega": "rad/s"}
_Element = ElementTree.Element
_Sub = ElementTree.SubElement


def _connector(parent: ElementTree.Element, cname: str, kind: str, typ: str = "Real",
               unit: str | None = None) -> None:
    c = _Sub(parent, _q("ssd", "Connector"), {"name": cname, "kind": kind})
    _Sub(c, _q("ssc", typ), {"unit": unit} if unit else {})


def _component(elements: ElementTree.Element, name: str, source: str) -> ElementTree.Element:
    """A component of `source` (a resource of the SSP) with its SSV binding; its Connectors element."""
    comp = _Sub(elements, _q("ssd", "Component"), {"name": name, "source": source,
                                                   "type": "application/x-fmu-sharedlibrary"})
    cons = _Sub(comp, _q("ssd", "Connectors"))
    _Sub(_Sub(comp, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding"),
         {"source": f"resources/{name}.ssv"})
    return cons


def _controllers(elements: ElementTree.Element, coordinated: bool) -> None:
    for leg in LEGS:
        cons = _component(elements, LEG_COMPONENT.format(leg), "resources/LegController.fmu")
        for v in CONTROLLER_INPUTS + (COORDINATION_LEG_OUTPUTS if coordinated else ()):
            _connector(cons, v, "input", unit=_UNITS_OF[v.split("[")[0]])
        for v in CONTROLLER_OUTPUTS:
            if v == "stance":
                _connector(cons, v, "output", "Boolean")
            else:
                _connector(cons, v, "output", unit=_UNITS_OF[v.split("[")[0]])


def _plant(elements: ElementTree.Element, identifier: str) -> None:
    cons = _component(elements, PLANT_COMPONENT, f"resources/{identifier}.fmu")
    for leg in LEGS:
        for j in (1, 2, 3):
            _connector(cons, f"{leg}.tau[{j}]", "input", unit="N.m")
    for leg in LEGS:
        for v, unit in _plant_leg_outputs(leg):
            _connector(cons, v, "output", unit=unit)
    for v in PLANT_TRUNK_OUTPUTS:
        _connector(cons, v, "output", unit=_TRUNK_UNITS[v[6:].split("[")[0]])


def _coordination(elements: ElementTree.Element) -> None:
    cons = _component(elements, COORDINATION_COMPONENT, f"resources/{COORDINATION_IDENTIFIER}.fmu")
    for leg in LEGS:
        for v in COORDINATION_LEG_INPUTS:
            if v == "stance":
                _connector(cons, f"{leg}.{v}", "input", "Boolean")
            else:
                _connector(cons, f"{leg}.{v}", "input", unit=_UNITS_OF[v])
    for leg in LEGS:
        for v in COORDINATION_LEG_OUTPUTS:
            _connector(cons, f"{leg}.{v}", "output", unit=_UNITS_OF[v])


def _connections(system: ElementTree.Element, coordinated: bool) -> None:
    conns = _Sub(system, _q("ssd", "Connections"))

    def connect(start: str, start_connector: str, end: str, end_connector: str) -> None:
        _Sub(conns, _q("ssd", "Connection"), {"startElement": start, "startConnector": start_connector,
                                              "endElement": end, "endConnector": end_connector})

    for leg in LEGS:
        comp_name = LEG_COMPONENT.format(leg)
        for j in (1, 2, 3):
            connect(comp_name, f"tau[{j}]", PLANT_COMPONENT, f"{leg}.tau[{j}]")
        for v in CONTROLLER_INPUTS:
            connect(PLANT_COMPONENT, f"{leg}.{v}", comp_name, v)
        if coordinated:
            for v in COORDINATION_LEG_INPUTS:
                connect(comp_name, v, COORDINATION_COMPONENT, f"{leg}.{v}")
            for v in COORDINATION_LEG_OUTPUTS:
                connect(COORDINATION_COMPONENT, f"{leg}.{v}", comp_name, v)


def _annotations(root: ElementTree.Element, system: ElementTree.Element, h: float, duration: float) -> None:
    """The step for OMSimulator (the system's annotation) and OSP (the default experiment's), the units."""
    # OMSimulator picks the system's type from its own annotation (without it the import is
    # refused): a weakly coupled (co-simulation) system with its fixed-step master "oms-ma"
    # at the communication step (OMSimulator's Model::getSystemType, SystemWC::
    # importFromSSD_SimulationInformation)
    oms = _Sub(_Sub(_Sub(system, _q("ssd", "Annotations")), _q("ssc", "Annotation"), {"type": "org.openmodelica"}),
               _q("oms", "Annotations"))
    _Sub(_Sub(oms, _q("oms", "SimulationInformation")), _q("oms", "FixedStepMaster"),
         {"description": "oms-ma", "stepSize": repr(h), "relativeTolerance": "0.0001"})
    units = _Sub(root, _q("ssd", "Units"))
    for uname, exps in SSP_UNITS.items():
        u = _Sub(units, _q("ssc", "Unit"), {"name": uname})
        _Sub(u, _q("ssc", "BaseUnit"), {k: str(v) for k, v in exps.items()})
    de = _Sub(root, _q("ssd", "DefaultExperiment"), {"startTime": "0.0", "stopTime": repr(duration)})
    ann = _Sub(_Sub(de, _q("ssd", "Annotations")), _q("ssc", "Annotation"), {"type": "com.opensimulationplatform"})
    _Sub(_Sub(ann, _q("osp", "Algorithm")), _q("osp", "FixedStepAlgorithm"), {"baseStepSize": repr(h)})


def _ssd(scenario: Scenario, name: str, coordinated: bool = False) -> bytes:
    """The SSD; coordinated: with the sixth component `coordination` (Coordination.fmu) and
    its 16 connections: leg_XX.stance, phi -> coordination.XX.stance, phi and
    coordination.XX.omega_mod, chi_mod -> leg_XX.omega_mod, chi_mod."""
    for prefix, uri in NS.items():      # the prefixes are part of what OMSimulator reads
        ElementTree.register_namespace(prefix, uri)
    h = scenario.comm_step
    root = _Element(_q("ssd", "SystemStructureDescription"), {
        "version": "1.0", "name": name, "generationTool": "quadruped-lc-cosim build_fmu.py",
        "description": "The quadruped walk: four LegController FMUs against the "
                       f"{plant_identifier(scenario.sim.engine)} FMU ({ENGINE_NAMES[scenario.sim.engine]}), "
                       f"fixed communication step {h!r} s"})
    system = _Sub(root, _q("ssd", "System"), {"name": name, "description": "Four leg controllers and the plant"
                                              + (", coupled by the coordination" if coordinated else "")})
    elements = _Sub(system, _q("ssd", "Elements"))
    _controllers(elements, coordinated)
    _plant(elements, plant_identifier(scenario.sim.engine))
    if coordinated:
        _coordination(elements)
    _connections(system, coordinated)
    _annotations(root, system, h, scenario.duration)
    return _xml(root)


def pack_ssp(out_dir: str | Path, scenario: Scenario, sets: dict[str, dict], controller_fmu: str | Path | None = None,
             plant_fmu: str | Path | None = None, name: str | None = None, coordinated: bool = False,
             coordination_fmu: str | Path | None = None) -> Path:
    """Write QuadrupedWalk.ssp into out_dir: the scenario's system (its step and duration)
    with the SSV parameter sets `sets` ({component: {variable: value}},
    cosim.masters.ssp.pack.ssp_parameter_sets); coordinated: QuadrupedWalkCoordinated.ssp, the same
    with the coordination.

    controller_fmu / plant_fmu / coordination_fmu: the FMUs to pack (default: built into
    out_dir first)."""
    for prefix, uri in NS.items():
        ElementTree.register_namespace(prefix, uri)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    controller_fmu = Path(controller_fmu) if controller_fmu else build(out_dir)
    plant_fmu = Path(plant_fmu) if plant_fmu else build_plant(out_dir, scenario.sim.engine)
    coordination = None
    if coordinated:
        coordination = Path(coordination_fmu) if coordination_fmu else build_coordination(out_dir)
    name = name or (COORDINATED_SSP_NAME if coordinated else SSP_NAME)
    system_name = Path(name).stem
    entries = {"SystemStructure.ssd": _ssd(scenario, system_name, coordinated),
               "resources/LegController.fmu": controller_fmu.read_bytes(),
               f"resources/{plant_identifier(scenario.sim.engine)}.fmu": plant_fmu.read_bytes()}
    if coordination is not None:
        entries[f"resources/{COORDINATION_IDENTIFIER}.fmu"] = coordination.read_bytes()
    for comp, values in sets.items():
        entries[f"resources/{comp}.ssv"] = _ssv(f"{comp}_walk", values)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        for entry in sorted(entries):
            info = zipfile.ZipInfo(entry, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_STORED if entry.endswith(".fmu") else zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            info.create_system = 3
            z.writestr(info, entries[entry])
    return write_atomic(out_dir / name, out.getvalue())
