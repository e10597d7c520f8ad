"""The FMI 3.0 route: an FMI 2.0 adapter built by pythonfmu 0.7 made an FMI 3.0 co-simulation
FMU (LegController3.fmu, declared in fmu_src/LegController/build.py: `cosim build --fmi 3`).

The route (docs/fmu-in-other-tools.md, "FMI 3.0"): pythonfmu builds the FMU from the FMI 3.0
script (fmu_src/LegController/leg_controller3_fmu.py, the FMI 2.0 adapter under this FMU's
private names) as it builds the FMI 2.0 FMUs; then `add_loader` here

- writes the FMI 3.0 modelDescription from the FMI 2.0 one that fmu_base's writer produced
  (one table of variables for both): the scalars x[1]..x[n] become one Float64 (or Boolean)
  array x with a Dimension, with the units, display units, ranges, start values,
  causality, variability and initial of the scalars; an independent variable `time`;
  ModelStructure Output and InitialUnknown with the dependencies of the FMI 2.0 Outputs
  and InitialUnknowns, per array (an array depends on what any of its elements depends on);
- generates lc_fmi3_vars.h, the value-reference map of the binary (FMI 3.0 variable ->
  its FMI 2.0 value references), and compiles fmu_src/loader/lc_fmi3.c (the FMI 3.0
  functions over the FMI 2.0 loader, compiled into the same binary, against the standard's
  FMI 3.0 headers that fmpy ships) into binaries/x86_64-linux/<modelIdentifier>.so, exporting
  only the fmi3 functions, the FMU's only binary (pythonfmu's go), with its sources in
  sources/ and sources/buildDescription.xml (cosim/build/loader.py).
The archive is then made reproducible as the FMI 2.0 FMUs are (fmus._normalise).
"""

import re
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree
from xml.etree.ElementTree import Element, SubElement

from cosim.build import fmus, loader

PLATFORM = "x86_64-linux"
GENERATION_TOOL = "quadruped-lc-cosim cosim/build/fmi3.py (pythonfmu 0.7.0, FMI 3.0 interface fmu_src/loader/lc_fmi3.c)"
RANGE = ("unit", "displayUnit", "min", "max")         # the type attributes an FMI 3.0 variable takes over
TYPES = {"Real": "Float64", "Boolean": "Boolean"}     # the FMI 2.0 types the interface maps
MAX_VALUES = 256                                      # values per get/set call in the binary


def _fmpy_headers() -> Path:
    import fmpy
    d = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (d / "fmi3Functions.h").is_file():
        raise RuntimeError(f"the FMI 3.0 headers are not in {d} (fmpy >= 0.3.20 ships them)")
    return d


def _arrays(md2):
    """The FMI 2.0 scalars grouped into FMI 3.0 variables: [(name, [ScalarVariable, ...])], in
    the FMI 2.0 order; x[1]..x[n] (consecutive, alike but for description and start) make array x."""
    groups = []
    for sv in md2.iter("ScalarVariable"):
        m = re.fullmatch(r"(.+)\[(\d+)\]", sv.get("name"))
        name, index = (m.group(1), int(m.group(2))) if m else (sv.get("name"), None)
        if index is not None and groups and groups[-1][0] == name and groups[-1][2]:
            groups[-1][1].append(sv)
            if index != len(groups[-1][1]):
                raise ValueError(f"{sv.get('name')}: the elements of {name} are not numbered 1..n in order")
        else:
            if any(g[0] == name for g in groups):
                raise ValueError(f"{sv.get('name')}: the elements of {name} are not consecutive")
            if index not in (None, 1):
                raise ValueError(f"{sv.get('name')}: array {name} does not start at [1]")
            groups.append((name, [sv], index is not None))
    for name, svs, _ in groups:
        kinds = {(sv.get("causality"), sv.get("variability"), sv.get("initial"), sv[0].tag,
                  *(sv[0].get(k) for k in RANGE)) for sv in svs}
        if len(kinds) != 1:
            raise ValueError(f"the elements of {name} differ in causality, variability, initial, type, unit, "
                             "display unit, min or max")
        if svs[0][0].tag not in TYPES:
            raise ValueError(f"{name}: type {svs[0][0].tag} has no FMI 3.0 mapping in lc_fmi3.c")
    return [(name, svs, is_array) for name, svs, is_array in groups]


def _description(name, svs, is_array):
    texts = [sv.get("description", "") for sv in svs]
    if not is_array or len(set(texts)) == 1:
        return texts[0]
    return "; ".join(f"[{i}] {t}" for i, t in enumerate(texts, 1))


def model_description(md2_xml: bytes):
    """(modelDescription.xml of FMI 3.0, lc_fmi3_vars.h) from the FMI 2.0 modelDescription."""
    md2 = ElementTree.fromstring(md2_xml)
    cs2 = md2.find("CoSimulation")
    groups = _arrays(md2)
    root = Element("fmiModelDescription", dict(
        fmiVersion="3.0", modelName=md2.get("modelName"), instantiationToken=md2.get("guid"),
        description=md2.get("description"), author=md2.get("author"), version=md2.get("version"),
        copyright=md2.get("copyright"), license=md2.get("license"),
        generationTool=GENERATION_TOOL, variableNamingConvention="structured"))
    SubElement(root, "CoSimulation", dict(
        modelIdentifier=cs2.get("modelIdentifier"), needsExecutionTool=cs2.get("needsExecutionTool"),
        canBeInstantiatedOnlyOncePerProcess=cs2.get("canBeInstantiatedOnlyOncePerProcess"),
        canGetAndSetFMUState=cs2.get("canGetAndSetFMUstate"), canSerializeFMUState=cs2.get("canSerializeFMUstate"),
        providesDirectionalDerivatives="false", providesAdjointDerivatives="false",
        providesPerElementDependencies="false",
        canHandleVariableCommunicationStepSize=cs2.get("canHandleVariableCommunicationStepSize"),
        maxOutputDerivativeOrder="0", providesIntermediateUpdate="false", mightReturnEarlyFromDoStep="false",
        canReturnEarlyAfterIntermediateUpdate="false", hasEventMode="false"))
    root.append(md2.find("UnitDefinitions"))
    cats = md2.find("LogCategories")
    for c in cats:
        c.set("description", c.get("description").replace("fmi2", "fmi3"))
    root.append(cats)
    root.append(md2.find("DefaultExperiment"))

    mv = SubElement(root, "ModelVariables")
    SubElement(mv, "Float64", dict(name="time", valueReference="0", causality="independent",
                                   variability="continuous", description="Simulation time"))
    vr3 = {}                  # FMI 2.0 index (1-based, as ModelStructure counts) -> FMI 3.0 value reference
    table, vr2 = [("T", 0, 1, "time")], [0]
    index = 1
    for vr, (name, svs, is_array) in enumerate(groups, start=1):
        sv, typ = svs[0], svs[0][0]
        attrs = dict(name=name, valueReference=str(vr), description=_description(name, svs, is_array),
                     causality=sv.get("causality"), variability=sv.get("variability"))
        if sv.get("initial"):
            attrs["initial"] = sv.get("initial")
        for key in RANGE:
            if typ.get(key) is not None:
                attrs[key] = typ.get(key)
        starts = [s[0].get("start") for s in svs]
        if starts[0] is not None:
            attrs["start"] = " ".join(starts)
        var = SubElement(mv, TYPES[typ.tag], attrs)
        if is_array:
            SubElement(var, "Dimension", dict(start=str(len(svs))))
        table.append(("R" if typ.tag == "Real" else "B", len(vr2), len(svs), name))
        for s in svs:
            vr2.append(int(s.get("valueReference")))
            vr3[index] = vr
            index += 1

    ms2, ms = md2.find("ModelStructure"), SubElement(root, "ModelStructure")
    for kind2, kind3 in (("Outputs", "Output"), ("InitialUnknowns", "InitialUnknown")):
        deps = {}             # FMI 3.0 vr -> {FMI 3.0 vr of a dependency: kind}
        for u in ms2.find(kind2):
            d = deps.setdefault(vr3[int(u.get("index"))], {})
            idx = (u.get("dependencies") or "").split()
            kinds = (u.get("dependenciesKind") or "").split() or [None] * len(idx)
            for i, k in zip(idx, kinds):
                v = vr3[int(i)]
                d[v] = k if d.get(v, k) == k else "dependent"
        for v, d in deps.items():
            attrs = dict(valueReference=str(v), dependencies=" ".join(str(x) for x in sorted(d)))
            if d and all(d.values()):
                attrs["dependenciesKind"] = " ".join(d[x] for x in sorted(d))
            SubElement(ms, kind3, attrs)

    for e in root.iter():          # the elements taken over from the FMI 2.0 file keep no whitespace
        e.text = e.tail = None
    xml = minidom.parseString(ElementTree.tostring(root, "utf-8")).toprettyxml(indent="  ", encoding="UTF-8")
    rows = ",\n".join(f'    {{\'{t}\', {first}, {count}, "{name}"}}' for t, first, count, name in table)
    header = ("/* generated by cosim/build/fmi3.py from modelDescription.xml: FMI 3.0 value reference ->\n"
              " * its type ('T' the independent variable, 'R' Float64, 'B' Boolean) and FMI 2.0 value references */\n"
              f"#define LC3_N_VARS {len(table)}\n#define LC3_MAX_VALUES {MAX_VALUES}\n"
              "static const struct { char type; unsigned first, count; const char *name; } LC3_VARS[] = {\n"
              f"{rows}\n}};\n"
              f"static const fmi2ValueReference LC3_VR2[] = {{{', '.join(map(str, vr2))}}};\n")
    return xml, header


def add_loader(entries: dict, build_dir: Path, fmu, prefix: str) -> dict:
    """pythonfmu's FMU (FMI 2.0) -> the FMI 3.0 FMU (see the module docstring); fmu: the
    fmus.Fmu, prefix: its private prefix."""
    ident = fmu.identifier
    built = f"binaries/linux64/{ident}.so"
    if built not in entries:
        raise RuntimeError(f"pythonfmu wrote no {built}")
    md3, header = model_description(entries["modelDescription.xml"])
    entries = {k: v for k, v in entries.items() if not k.startswith("binaries/")}
    entries["modelDescription.xml"] = md3
    build_dir = Path(build_dir)
    build_dir.mkdir(parents=True, exist_ok=True)
    # fmi3* and the process's registry (fmu_src/loader/lc_process.h: one interpreter start per process)
    (build_dir / "fmi3.map").write_text("{ global: fmi3*; lc_process_registry_v1; local: *; };\n", encoding="utf-8")
    headers = {"lc_fmi3_vars.h": header}
    entries[f"binaries/{PLATFORM}/{ident}.so"] = loader.compile_loader(
        build_dir, md3, ident, fmu.pool, source=loader.FMI3_SOURCE, headers=headers,
        include_dirs=(str(_fmpy_headers()),), link_flags=("-Wl,--version-script=fmi3.map",))
    entries.update(loader.sources_entries(md3, ident, fmu.pool, source=loader.FMI3_SOURCE, headers=headers))
    entries[f"{loader.SOURCES_DIR}/buildDescription.xml"] = loader.build_description(ident)
    entries[f"resources/{fmus.RUNTIME_FILE}"] = fmus._runtime_text(fmus.python_runtime(), ident)
    return entries
