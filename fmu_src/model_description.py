"""The variables of the project's FMUs and their modelDescription.xml (FMI 2.0), a part of the
adapters' shared base fmu_base.py (bundled beside it: fmu_base.py, "Private names").

- `Var`, one row shape for every variable, and the helpers that make rows (a core
  parameter's range lo/hi becomes its min/max);
- the writer (`ModelDescription.to_xml`, a base of fmu_base.FmuModel): header with author,
  copyright and licence, CoSimulation capabilities, UnitDefinitions (the units the model
  uses, with the display units users read: deg for rad), LogCategories,
  DefaultExperiment, ModelVariables, ModelStructure (Outputs with their direct
  feedthrough, InitialUnknowns); pythonfmu 0.7 writes neither units nor InitialUnknowns,
  hence a writer of our own.
"""

import math
from typing import NamedTuple, Optional
from xml.etree.ElementTree import Element, SubElement

# Every FMU's and SSP's author, copyright and licence (the SSPs take them from the FMUs)
LICENSING = {"author": "The quadruped-lc-cosim authors", "copyright": "Copyright 2026 The quadruped-lc-cosim authors",
             "license": "MIT"}
GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"   # build_fmu.py puts the content's GUID here
GENERATION_TOOL = "quadruped-lc-cosim build_fmu.py (pythonfmu 0.7.0)"
DISPLAY_UNITS = {  # unit: (display unit, factor): the unit users read (UnitDefinitions and displayUnit)
    "rad": ("deg", 180.0 / math.pi),
    "rad/s": ("deg/s", 180.0 / math.pi),
}

UNITS = {  # name: SI base-unit exponents (UnitDefinitions lists those a model uses, in this order)
    "1": {},
    "m": {"m": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "m/s": {"m": 1, "s": -1},
    "rad/s": {"rad": 1, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
}

# Every model has these; a model adds its own descriptions of logEvents (and may add more).
LOG_CATEGORIES = {
    "logEvents": "Events of the model (status OK)",
    "logReadings": "The seed's documented readings and clamps as they are applied (status OK)",
    "logStatusWarning": "Warnings",
    "logStatusDiscard": "Refused steps: the step was not taken, the state is intact (fmi2Discard)",
    "logStatusError": "Errors: rejected inputs or parameters, invalid calls, failures of the model",
    "logStatusFatal": "Fatal errors: the instance is unusable",
    "logAll": "All messages",
}


class Var(NamedTuple):
    """One variable of a model; its value reference is its index in the model's list."""
    name: str
    type: str                   # Real, Integer, Boolean
    causality: str              # parameter, calculatedParameter, input, output
    variability: str
    initial: Optional[str]
    unit: Optional[str]
    start: object
    description: str
    min: object = None
    max: object = None


def parameter(name, typ, unit, start, description, vmin=None, vmax=None, variability="fixed"):
    return Var(name, typ, "parameter", variability, "exact", unit, start, description, vmin, vmax)


def core_parameter(p, variability="fixed"):
    """The Var of a parameter of the core (lc_core.params.Param and the coordination's): its
    range lo/hi as min/max (FMI's are closed; an open end is declared as its limit), an
    infinite end left out."""
    lo, hi = ((x if p.kind == "Real" and math.isfinite(x) else None) for x in (p.lo, p.hi))
    return parameter(p.name, p.kind, p.unit, p.start, p.description, lo, hi, variability)


def calculated_parameter(name, typ, unit, description):
    return Var(name, typ, "calculatedParameter", "fixed", "calculated", unit, None, description)


def input_var(name, typ, unit, start, description):
    return Var(name, typ, "input", "continuous", None, unit, start, description)


def output(name, typ, unit, description):
    return Var(name, typ, "output", "discrete" if typ == "Boolean" else "continuous", "calculated",
               unit, None, description)



class ModelDescription:
    """The modelDescription writer of a model class (MODEL_NAME, VARIABLES, description,
    version, variable_step, log_categories, default_experiment) and its dependency hooks."""

    def output_dependencies(self, name):
        """Knowns an output depends on directly during simulation (ModelStructure/Outputs, kind fixed)."""
        return ()

    def initial_dependencies(self, name):
        """Knowns an initial unknown depends on in Initialization Mode."""
        return ()

    def to_xml(self, model_options=None):
        cls = type(self)
        variables = cls.VARIABLES
        root = Element("fmiModelDescription", dict(
            fmiVersion="2.0", modelName=cls.MODEL_NAME, guid=GUID_PLACEHOLDER,
            description=cls.description, author=LICENSING["author"], version=cls.version,
            copyright=LICENSING["copyright"], license=LICENSING["license"], generationTool=GENERATION_TOOL,
            variableNamingConvention="structured", numberOfEventIndicators="0"))
        SubElement(root, "CoSimulation", dict(
            modelIdentifier=cls.MODEL_NAME, needsExecutionTool="true",
            canHandleVariableCommunicationStepSize="true" if cls.variable_step else "false",
            canInterpolateInputs="false", canBeInstantiatedOnlyOncePerProcess="false",
            canNotUseMemoryManagementFunctions="true", canGetAndSetFMUstate="true", canSerializeFMUstate="true",
            providesDirectionalDerivative="false"))
        used = {v.unit for v in variables}
        units = SubElement(root, "UnitDefinitions")
        for name, exps in UNITS.items():
            if name in used:
                u = SubElement(units, "Unit", dict(name=name))
                SubElement(u, "BaseUnit", {k: str(v) for k, v in exps.items()})
                if name in DISPLAY_UNITS:
                    display, factor = DISPLAY_UNITS[name]
                    SubElement(u, "DisplayUnit", dict(name=display, factor=repr(factor)))
        missing = used - set(UNITS) - {None}
        if missing:
            raise ValueError(f"{cls.MODEL_NAME}: units {sorted(missing)} are not in model_description.UNITS")
        cats = SubElement(root, "LogCategories")
        for name, desc in cls.log_categories.items():
            SubElement(cats, "Category", dict(name=name, description=desc))
        SubElement(root, "DefaultExperiment", dict(cls.default_experiment))
        mv = SubElement(root, "ModelVariables")
        for vr, v in enumerate(variables):
            attrs = dict(name=v.name, valueReference=str(vr), description=v.description,
                         causality=v.causality, variability=v.variability)
            if v.initial:
                attrs["initial"] = v.initial
            sv = SubElement(mv, "ScalarVariable", attrs)
            tattrs = {}
            if v.unit:
                tattrs["unit"] = v.unit
                if v.unit in DISPLAY_UNITS:
                    tattrs["displayUnit"] = DISPLAY_UNITS[v.unit][0]
            if v.min is not None:
                tattrs["min"] = _xml_value(v.type, v.min)
            if v.max is not None:
                tattrs["max"] = _xml_value(v.type, v.max)
            if v.start is not None:
                tattrs["start"] = _xml_value(v.type, v.start)
            SubElement(sv, v.type, tattrs)
        ms = SubElement(root, "ModelStructure")
        index = {v.name: i + 1 for i, v in enumerate(variables)}
        outs = SubElement(ms, "Outputs")
        for v in variables:
            if v.causality == "output":
                deps = self.output_dependencies(v.name)
                attrs = dict(index=str(index[v.name]), dependencies=" ".join(str(index[d]) for d in deps))
                if deps:
                    attrs["dependenciesKind"] = " ".join("fixed" for _ in deps)
                SubElement(outs, "Unknown", attrs)
        inits = SubElement(ms, "InitialUnknowns")
        for v in variables:
            if v.causality in ("output", "calculatedParameter"):
                deps = sorted({index[d] for d in self.initial_dependencies(v.name)})
                SubElement(inits, "Unknown", dict(index=str(index[v.name]), dependencies=" ".join(map(str, deps))))
        return root



def _xml_value(typ, x):
    if typ == "Boolean":
        return "true" if x else "false"
    if typ == "Integer":
        return str(int(x))
    return repr(float(x))
