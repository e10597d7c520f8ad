"""FMI 2.0 compliance of every FMU of the project (compliance_fmus.FMUS): the
modelDescription and the model structure.

- modelDescription.xml against the FMI 2.0 XML schema (fmpy's copy of the XSDs, with lxml)
  and fmpy.validation.validate_fmu;
- what a schema cannot check: units and descriptions, the causality/variability/initial
  table of the standard, start values, complete Outputs and InitialUnknowns;
- the declared dependencies against the real behaviour (LegController, whose outputs depend
  on its knowns in ways a generic perturbation can show; the plant's are checked in
  test_masters_plant_fmu.py): perturb an input and see which outputs change without a doStep; perturb
  the knowns in Initialization Mode and see which initial unknowns change.
"""

import math
from pathlib import Path

import compliance_fmus as cs
import pytest


@pytest.fixture(scope="module", params=cs.IDENTS)
def m(request):
    return cs.model(request.param)


@pytest.fixture(scope="module")
def fmu(m):
    return cs.fmu_file(m.ident)


@pytest.fixture(scope="module")
def lc():
    return cs.model(cs.MODEL_IDENTIFIER)


@pytest.fixture(scope="module")
def xml_root(m):
    from lxml import etree
    return etree.parse(str(m.dir / "modelDescription.xml")).getroot()


# ------------------------------------------------------------------ schema and validator
def test_model_description_valid_against_fmi2_schema(m):
    import fmpy
    from lxml import etree
    xsd = Path(fmpy.__file__).resolve().parent / "schema" / "fmi2" / "fmi2ModelDescription.xsd"
    schema = etree.XMLSchema(etree.parse(str(xsd)))
    doc = etree.parse(str(m.dir / "modelDescription.xml"))
    assert schema.validate(doc), "\n".join(str(e) for e in schema.error_log)


def test_fmpy_validate_fmu_reports_no_problem(fmu):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(fmu)) == []


def test_platform_binaries_and_identity(m, xml_root):
    cs_el = xml_root.find("CoSimulation")
    ident = cs_el.get("modelIdentifier")
    assert ident == m.ident and (m.dir / "binaries" / "linux64" / f"{ident}.so").is_file()
    assert xml_root.get("fmiVersion") == "2.0"
    assert xml_root.find("ModelExchange") is None  # co-simulation only: the loader refuses ME
    # the GUID is a real one (build_fmu replaces the placeholder by a content hash)
    assert m.guid.startswith("{") and m.guid != "{00000000-0000-0000-0000-000000000000}"


# ------------------------------------------------------------------ units, descriptions
def test_every_real_has_a_defined_unit_and_every_variable_a_description(xml_root):
    units = {u.get("name") for u in xml_root.iter("Unit")}
    assert units, "no UnitDefinitions"
    problems = []
    for sv in xml_root.iter("ScalarVariable"):
        name = sv.get("name")
        if not (sv.get("description") or "").strip():
            problems.append(f"{name}: no description")
        real = sv.find("Real")
        if real is not None:
            unit = real.get("unit")
            if unit is None:
                problems.append(f"{name}: Real without unit")
            elif unit not in units:
                problems.append(f"{name}: unit {unit!r} not in UnitDefinitions")
    assert not problems, problems
    # every unit has its SI base-unit exponents
    for u in xml_root.iter("Unit"):
        assert u.find("BaseUnit") is not None, u.get("name")


# FMI 2.0 (section 2.2.7, the tables of causality x variability and of initial):
# the legal (causality, variability) pairs with the case letter that fixes `initial`.
LEGAL = {
    ("output", "constant"): "A", ("local", "constant"): "A",
    ("parameter", "fixed"): "B", ("parameter", "tunable"): "B",
    ("calculatedParameter", "fixed"): "C", ("calculatedParameter", "tunable"): "C",
    ("local", "fixed"): "C", ("local", "tunable"): "C",
    ("input", "discrete"): "D", ("input", "continuous"): "D", ("independent", "continuous"): "D",
    ("output", "discrete"): "E", ("output", "continuous"): "E",
    ("local", "discrete"): "E", ("local", "continuous"): "E",
}
INITIAL = {  # case: (allowed values of initial, default when absent); D: initial must be absent
    "A": ({"exact"}, "exact"),
    "B": ({"exact"}, "exact"),
    "C": ({"approx", "calculated"}, "calculated"),
    "D": (set(), None),
    "E": ({"exact", "approx", "calculated"}, "calculated"),
}


def effective(sv):
    causality = sv.get("causality", "local")
    variability = sv.get("variability", "continuous")
    case = LEGAL.get((causality, variability))
    initial = sv.get("initial")
    if case is not None and initial is None:
        initial = INITIAL[case][1]
    return causality, variability, case, initial


def test_causality_variability_initial_combinations_are_legal(xml_root):
    problems = []
    for sv in xml_root.iter("ScalarVariable"):
        name = sv.get("name")
        causality, variability, case, initial = effective(sv)
        if case is None:
            problems.append(f"{name}: causality={causality} with variability={variability} is not allowed")
            continue
        allowed, _ = INITIAL[case]
        if case == "D":
            if sv.get("initial") is not None:
                problems.append(f"{name}: initial must not be given for causality={causality}")
        elif initial not in allowed:
            problems.append(f"{name}: initial={initial} not allowed for {causality}/{variability} ({case})")
        typ = next(iter(sv)).tag
        if variability == "continuous" and typ != "Real":
            problems.append(f"{name}: a {typ} cannot be continuous")
    assert not problems, problems


def test_start_values_present_exactly_where_required(xml_root):
    problems = []
    for sv in xml_root.iter("ScalarVariable"):
        name = sv.get("name")
        causality, variability, case, initial = effective(sv)
        has_start = next(iter(sv)).get("start") is not None
        needs = causality == "input" or initial in ("exact", "approx")
        forbidden = initial == "calculated" or causality == "independent"
        if needs and not has_start:
            problems.append(f"{name}: start value required")
        if forbidden and has_start:
            problems.append(f"{name}: start value not allowed (initial={initial})")
    assert not problems, problems


def test_outputs_and_initial_unknowns_are_complete(m, xml_root):
    svs = list(xml_root.iter("ScalarVariable"))
    index = {sv.get("name"): i + 1 for i, sv in enumerate(svs)}
    outputs = [sv.get("name") for sv in svs if sv.get("causality") == "output"]
    ms = xml_root.find("ModelStructure")
    out_idx = [int(u.get("index")) for u in ms.find("Outputs")]
    # exactly one Unknown per output, in ascending order (FMI 2.0, 2.2.8)
    assert out_idx == sorted(index[n] for n in outputs)
    # InitialUnknowns: all outputs with initial approx/calculated, all calculatedParameters,
    # all states/derivatives with approx/calculated (there are none in co-simulation here)
    expected = sorted(index[sv.get("name")] for sv in svs
                      if (sv.get("causality") == "output" and effective(sv)[3] in ("approx", "calculated"))
                      or sv.get("causality") == "calculatedParameter")
    init_idx = [int(u.get("index")) for u in ms.find("InitialUnknowns")]
    assert init_idx == expected
    assert ms.find("Derivatives") is None
    # dependencies refer to knowns: inputs for Outputs; inputs and exact parameters at init
    causality = {index[sv.get("name")]: (sv.get("causality"), effective(sv)[3]) for sv in svs}
    for u in ms.find("Outputs"):
        for d in (u.get("dependencies") or "").split():
            assert causality[int(d)][0] == "input", (u.get("index"), d)
    for u in ms.find("InitialUnknowns"):
        for d in (u.get("dependencies") or "").split():
            c, ini = causality[int(d)]
            assert c == "input" or (c == "parameter" and ini == "exact"), (u.get("index"), d)


# ------------------------------------------------------------------ real dependencies
def declared(m, section):
    """{unknown name: set of known names} from ModelStructure (fmpy's parse)."""
    unknowns = m.md.outputs if section == "Outputs" else m.md.initialUnknowns
    out = {}
    for u in unknowns:
        deps = u.dependencies
        assert deps is not None, f"{u.variable.name}: dependencies not given (means: all knowns)"
        out[u.variable.name] = {d.name for d in deps}
    return out


def new_slave(m, name="probe"):
    from fmpy.fmi2 import FMU2Slave
    f = FMU2Slave(guid=m.guid, unzipDirectory=str(m.dir), modelIdentifier=m.ident,
                  instanceName=name)
    f.instantiate()
    return f


def read_all(f, m, names):
    reals = [n for n in names if m.vars[n].type == "Real"]
    bools = [n for n in names if m.vars[n].type == "Boolean"]
    vals = dict(zip(reals, f.getReal([m.vr[n] for n in reals])))
    vals.update(zip(bools, (float(b) for b in f.getBoolean([m.vr[n] for n in bools]))))
    return vals


def test_output_dependencies_match_direct_feedthrough(lc):
    """Perturb each input at several points of a run: without a doStep, the outputs that change
    are the declared dependencies (tau_j on theta_j, dtheta_j), with the declared 'fixed'
    kind: a constant factor -Kp_j / -Kd_j."""
    m = lc
    decl = declared(m, "Outputs")
    kinds = {u.variable.name: dict(zip((d.name for d in u.dependencies), u.dependenciesKind or []))
             for u in m.md.outputs}
    f = new_slave(m)
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.setReal([m.vr[n] for n in cs.NOMINAL_PARAMETERS], list(cs.NOMINAL_PARAMETERS.values()))
    for n, v in cs.inputs_at(0).items():
        f.setReal([m.vr[n]], [v])
    f.exitInitializationMode()
    gains = {n: f.getReal([m.vr[n]])[0] for n in m.parameters if n.startswith(("Kp", "Kd"))}
    observed = {o: set() for o in m.outputs}
    checkpoints, k = {0, 45, 90, 160, 230}, 0
    stance_seen = set()
    for k in range(240):
        if k in checkpoints:
            stance_seen.add(f.getBoolean([m.vr["stance"]])[0])
            base_in = read_all(f, m, m.inputs)  # the inputs set before the last doStep
            state = f.getFMUstate()
            base = read_all(f, m, m.outputs)
            for name in m.inputs:
                delta = 1e-3 * max(1.0, abs(base_in[name]))
                f.setReal([m.vr[name]], [base_in[name] + delta])
                pert = read_all(f, m, m.outputs)
                f.setReal([m.vr[name]], [base_in[name]])
                for o in m.outputs:
                    if pert[o] != base[o]:
                        observed[o].add(name)
                        assert name in decl[o], f"{o} changes with {name} but does not declare it"
                        if kinds[o].get(name) == "fixed":
                            gain = gains[("Kp[" if name.startswith("theta") else "Kd[") + name[-2] + "]"]
                            ratio = (pert[o] - base[o]) / delta
                            assert math.isclose(ratio, -gain, rel_tol=1e-6), (o, name, ratio, gain)
            assert read_all(f, m, m.outputs) == base  # restoring the input restores the outputs
            f.freeFMUstate(state)
        for n, v in cs.inputs_at(k).items():
            f.setReal([m.vr[n]], [v])
        f.doStep(k * cs.STEP, cs.STEP)
    f.terminate()
    f.fmi2FreeInstance(f.component)
    assert stance_seen == {True, False}, "the checkpoints should cover stance and swing"
    assert observed == decl


def _core_module(name):
    """A module of the controller core as shipped in the FMU (for phi_AEP and the like)."""
    import importlib.util
    resources = cs.fmu_dir(cs.MODEL_IDENTIFIER) / "resources"
    path = next(resources.glob("_*_lc_core"))           # <prefix>_lc_core, its private name
    pkg = "_compliance_lc_core"
    import sys
    if pkg not in sys.modules:
        spec = importlib.util.spec_from_file_location(pkg, path / "__init__.py",
                                                      submodule_search_locations=[str(path)])
        mod = importlib.util.module_from_spec(spec)
        sys.modules[pkg] = mod
        spec.loader.exec_module(mod)
    import importlib
    return importlib.import_module(f"{pkg}.{name}")


def initial_bases(m):
    """Configurations around which the knowns are perturbed: starting in stance and in swing,
    with joint measurements off the nominal posture so that every term of the PD law counts."""
    pa = _core_module("oscillator").phi_AEP(m.start("beta"))
    meas = {"theta[1]": 0.55, "theta[2]": 2.05, "theta[3]": 2.15, "dtheta[1]": 0.2, "dtheta[2]": -0.3,
            "dtheta[3]": 0.25, "omega_mod": 0.3, "f_n": 4.0, "chi_mod": 0.5}
    st = 2 * math.pi - pa
    return [
        {},
        {**meas, "phi_start": pa + 0.4 * st},
        {**meas, "phi_start": pa + 0.03 * st, "theta[1]": 0.4},
        {**meas, "stance_start": False, "phi_start": 0.5 * pa},
        {**meas, "stance_start": False, "phi_start": 0.05 * pa, "theta[1]": 0.45},
        {**meas, "stance_start": False, "phi_start": 0.9 * pa, "theta[2]": 1.9},
    ]


def initial_values(f, m, settings, unknowns):
    """Set the knowns in Initialization Mode; read the initial unknowns there and after
    exitInitializationMode (both must agree).  None if fmpy reports an error."""
    from fmpy.fmi1 import FMICallException
    f.reset()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    try:
        for n, v in settings.items():
            (f.setBoolean if isinstance(v, bool) else f.setReal)([m.vr[n]], [v])
        in_init = read_all(f, m, unknowns)
        f.exitInitializationMode()
    except FMICallException:
        return None
    after = read_all(f, m, unknowns)
    assert in_init == after, "initial unknowns in Initialization Mode differ from those after it"
    return after


def test_initial_unknown_dependencies_match_initialization(lc):
    """Perturb every known (inputs, exact parameters) at several configurations (in stance and
    in swing, early and late): every initial unknown that changes declares the known (no missing
    dependency: a tool may rely on an absent one), and the knowns no initial unknown depends on
    (f_n, chi_hat, chi_mod) are declared by none.  Declared dependencies that no configuration
    shows are reported as a warning: the declaration is conservative there (FMI 2.0 allows it;
    some only act through the workspace clamp or in other configurations).  stance_start cannot
    be flipped alone (phi_start's valid range depends on it): it is flipped with a valid phi_start."""
    m = lc
    decl = declared(m, "InitialUnknowns")
    unknowns = list(decl)
    knowns = [n for n in m.inputs + m.parameters if n != "stance_start"]
    observed = {u: set() for u in unknowns}
    f = new_slave(m)
    for base in initial_bases(m):
        settings = {**base}
        ref = initial_values(f, m, settings, unknowns)
        assert ref is not None, base
        for name in knowns:
            x = settings.get(name, m.start(name))
            for sign in (1.0, -1.0):  # stay inside the valid range (phi_start <= 2 pi, ...)
                delta = sign * 1e-3 * max(abs(x), 1e-3)
                pert = initial_values(f, m, {**settings, name: x + delta}, unknowns)
                if pert is not None:
                    break
            assert pert is not None, f"{name} = {x} +- {abs(delta)} rejected"
            for u in unknowns:
                if pert[u] != ref[u]:
                    observed[u].add(name)
                    assert name in decl[u], f"initial {u} changes with {name} but does not declare it"
        # stance_start with a phi_start valid for the other phase
        flipped = dict(settings)
        pa = _core_module("oscillator").phi_AEP(m.start("beta"))
        if settings.get("stance_start", m.start("stance_start")):
            flipped.update(stance_start=False, phi_start=0.5 * pa)
        else:
            flipped.update(stance_start=True, phi_start=pa + 0.5 * (2 * math.pi - pa))
        pert = initial_values(f, m, flipped, unknowns)
        assert pert is not None
        for u in unknowns:
            if pert[u] != ref[u]:
                assert decl[u] & {"stance_start", "phi_start"}, u
                observed[u].add("stance_start" if u != "phi" else "phi_start")
    f.fmi2FreeInstance(f.component)
    assert "stance_start" in observed["stance"]
    # a known that acts on no initial unknown in any configuration must be declared by none
    inert = set(knowns) - set().union(*observed.values())
    assert {"f_n", "chi_hat", "chi_mod"} <= inert
    over = {u: sorted(decl[u] & inert) for u in unknowns if decl[u] & inert}
    assert not over, f"declared, but these knowns never act at initialization: {over}"
    extra = {u: sorted(decl[u] - observed[u]) for u in unknowns if decl[u] - observed[u]}
    if extra:
        import warnings
        warnings.warn(f"InitialUnknowns declare dependencies no tested configuration shows: {extra}", stacklevel=2)
