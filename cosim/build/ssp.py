"""The SSP writer: QuadrupedWalk.ssp (the four LegController FMUs and QuadrupedPlant.fmu,
their 40 connections, one SSV parameter set per component with the scenario's values, the
communication step as OSP and OMSimulator annotations) and QuadrupedWalkCoordinated.ssp
(the same with Coordination.fmu and its 16 connections); docs/ssp-and-masters.md.
"""

import io
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from cosim.build.fmus import (
    COORDINATION_IDENTIFIER,
    PLANT_IDENTIFIER,
    ZIP_DATE,
    build,
    build_coordination,
    build_plant,
    write_atomic,
)
from lc_core.interface import BOOLEAN_OUTPUTS, COORDINATION_LEG_INPUTS, COORDINATION_LEG_OUTPUTS, LEGS, STEP_OUTPUTS
from lc_core.interface import LEG_INPUTS as CONTROLLER_INPUTS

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
COORDINATION_COMPONENT = "coordination"
CONTROLLER_OUTPUTS = STEP_OUTPUTS + BOOLEAN_OUTPUTS       # the connected ones: torques, phase, stance
PLANT_TRUNK_OUTPUTS = tuple(f"trunk.{v}[{j}]" for v in ("r", "rpy", "v", "omega") for j in (1, 2, 3))
SSP_UNITS = {"s": {"s": 1}, "m": {"m": 1}, "rad": {"rad": 1}, "m/s": {"m": 1, "s": -1},
             "rad/s": {"rad": 1, "s": -1}, "N": {"kg": 1, "m": 1, "s": -2}, "N.m": {"kg": 1, "m": 2, "s": -2}}


def _plant_leg_outputs(leg):
    return ((f"{leg}.f_n", "N"), *((f"{leg}.theta[{j}]", "rad") for j in (1, 2, 3)),
            *((f"{leg}.dtheta[{j}]", "rad/s") for j in (1, 2, 3)),
            *((f"{leg}.p_foot[{j}]", "m") for j in (1, 2, 3)), *((f"{leg}.r_foot[{j}]", "m") for j in (1, 2)))


def _xml(root) -> bytes:
    ElementTree.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="utf-8") + b"\n"


def _q(prefix, tag):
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


def _ssd(scenario, name: str, coordinated: bool = False) -> bytes:
    """The SSD; coordinated: with the sixth component `coordination` (Coordination.fmu) and
    its 16 connections: leg_XX.stance, phi -> coordination.XX.stance, phi and
    coordination.XX.omega_mod, chi_mod -> leg_XX.omega_mod, chi_mod."""
    for prefix, uri in NS.items():      # the prefixes are part of what OMSimulator reads
        ElementTree.register_namespace(prefix, uri)
    E, S = ElementTree.Element, ElementTree.SubElement
    h = scenario.comm_step
    root = E(_q("ssd", "SystemStructureDescription"), {
        "version": "1.0", "name": name, "generationTool": "quadruped-lc-cosim build_fmu.py",
        "description": "The quadruped walk: four LegController FMUs against the QuadrupedPlant FMU (PyBullet), "
                       f"fixed communication step {h!r} s"})
    system = S(root, _q("ssd", "System"), {"name": name, "description": "Four leg controllers and the plant"
                                           + (", coupled by the coordination" if coordinated else "")})

    def connector(parent, cname, kind, typ="Real", unit=None):
        c = S(parent, _q("ssd", "Connector"), {"name": cname, "kind": kind})
        S(c, _q("ssc", typ), {"unit": unit} if unit else {})

    elements = S(system, _q("ssd", "Elements"))
    units_of = {"f_n": "N", "theta": "rad", "dtheta": "rad/s", "tau": "N.m", "phi": "rad", "omega_mod": "rad/s",
                "chi_mod": "N"}
    for leg in LEGS:
        comp_name = LEG_COMPONENT.format(leg)
        comp = S(elements, _q("ssd", "Component"), {"name": comp_name, "source": "resources/LegController.fmu",
                                                    "type": "application/x-fmu-sharedlibrary"})
        cons = S(comp, _q("ssd", "Connectors"))
        for v in CONTROLLER_INPUTS + (COORDINATION_LEG_OUTPUTS if coordinated else ()):
            connector(cons, v, "input", unit=units_of[v.split("[")[0]])
        for v in CONTROLLER_OUTPUTS:
            if v == "stance":
                connector(cons, v, "output", "Boolean")
            else:
                connector(cons, v, "output", unit=units_of[v.split("[")[0]])
        S(S(comp, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding"),
          {"source": f"resources/{comp_name}.ssv"})
    comp = S(elements, _q("ssd", "Component"), {"name": PLANT_COMPONENT, "source": "resources/QuadrupedPlant.fmu",
                                                "type": "application/x-fmu-sharedlibrary"})
    cons = S(comp, _q("ssd", "Connectors"))
    for leg in LEGS:
        for j in (1, 2, 3):
            connector(cons, f"{leg}.tau[{j}]", "input", unit="N.m")
    for leg in LEGS:
        for v, unit in _plant_leg_outputs(leg):
            connector(cons, v, "output", unit=unit)
    trunk_units = {"r": "m", "rpy": "rad", "v": "m/s", "omega": "rad/s"}
    for v in PLANT_TRUNK_OUTPUTS:
        connector(cons, v, "output", unit=trunk_units[v[6:].split("[")[0]])
    S(S(comp, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding"),
      {"source": f"resources/{PLANT_COMPONENT}.ssv"})
    if coordinated:
        comp = S(elements, _q("ssd", "Component"), {
            "name": COORDINATION_COMPONENT, "source": f"resources/{COORDINATION_IDENTIFIER}.fmu",
            "type": "application/x-fmu-sharedlibrary"})
        cons = S(comp, _q("ssd", "Connectors"))
        for leg in LEGS:
            for v in COORDINATION_LEG_INPUTS:
                if v == "stance":
                    connector(cons, f"{leg}.{v}", "input", "Boolean")
                else:
                    connector(cons, f"{leg}.{v}", "input", unit=units_of[v])
        for leg in LEGS:
            for v in COORDINATION_LEG_OUTPUTS:
                connector(cons, f"{leg}.{v}", "output", unit=units_of[v])
        S(S(comp, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding"),
          {"source": f"resources/{COORDINATION_COMPONENT}.ssv"})

    conns = S(system, _q("ssd", "Connections"))
    for leg in LEGS:
        comp_name = LEG_COMPONENT.format(leg)
        for j in (1, 2, 3):
            S(conns, _q("ssd", "Connection"), {"startElement": comp_name, "startConnector": f"tau[{j}]",
                                               "endElement": PLANT_COMPONENT, "endConnector": f"{leg}.tau[{j}]"})
        for v in CONTROLLER_INPUTS:
            S(conns, _q("ssd", "Connection"), {"startElement": PLANT_COMPONENT, "startConnector": f"{leg}.{v}",
                                               "endElement": comp_name, "endConnector": v})
        if coordinated:
            for v in COORDINATION_LEG_INPUTS:
                S(conns, _q("ssd", "Connection"), {"startElement": comp_name, "startConnector": v,
                                                   "endElement": COORDINATION_COMPONENT, "endConnector": f"{leg}.{v}"})
            for v in COORDINATION_LEG_OUTPUTS:
                S(conns, _q("ssd", "Connection"), {"startElement": COORDINATION_COMPONENT,
                                                   "startConnector": f"{leg}.{v}", "endElement": comp_name,
                                                   "endConnector": v})
    # OMSimulator picks the system's type from its own annotation (without it the import is
    # refused): a weakly coupled (co-simulation) system with its fixed-step master "oms-ma"
    # at the communication step (OMSimulator's Model::getSystemType, SystemWC::
    # importFromSSD_SimulationInformation)
    oms = S(S(S(system, _q("ssd", "Annotations")), _q("ssc", "Annotation"), {"type": "org.openmodelica"}),
            _q("oms", "Annotations"))
    S(S(oms, _q("oms", "SimulationInformation")), _q("oms", "FixedStepMaster"),
      {"description": "oms-ma", "stepSize": repr(h), "relativeTolerance": "0.0001"})
    units = S(root, _q("ssd", "Units"))
    for uname, exps in SSP_UNITS.items():
        u = S(units, _q("ssc", "Unit"), {"name": uname})
        S(u, _q("ssc", "BaseUnit"), {k: str(v) for k, v in exps.items()})
    de = S(root, _q("ssd", "DefaultExperiment"), {"startTime": "0.0", "stopTime": repr(scenario.duration)})
    ann = S(S(de, _q("ssd", "Annotations")), _q("ssc", "Annotation"), {"type": "com.opensimulationplatform"})
    S(S(ann, _q("osp", "Algorithm")), _q("osp", "FixedStepAlgorithm"), {"baseStepSize": repr(h)})
    return _xml(root)


def pack_ssp(out_dir: Path, scenario, sets: dict, controller_fmu=None, plant_fmu=None,
             name: str = None, coordinated: bool = False, coordination_fmu=None) -> Path:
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
    plant_fmu = Path(plant_fmu) if plant_fmu else build_plant(out_dir)
    if coordinated:
        coordination_fmu = Path(coordination_fmu) if coordination_fmu else build_coordination(out_dir)
    name = name or (COORDINATED_SSP_NAME if coordinated else SSP_NAME)
    system_name = Path(name).stem
    entries = {"SystemStructure.ssd": _ssd(scenario, system_name, coordinated),
               "resources/LegController.fmu": controller_fmu.read_bytes(),
               f"resources/{PLANT_IDENTIFIER}.fmu": plant_fmu.read_bytes()}
    if coordinated:
        entries[f"resources/{COORDINATION_IDENTIFIER}.fmu"] = coordination_fmu.read_bytes()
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
