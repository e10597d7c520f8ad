"""The whole robot as FMUs: QuadrupedWalk.ssp and the three masters.

- the SSP: schema-valid (fmpy's SSD/SSV readers validate), five components, 40 connections,
  the scenario's values, the communication step;
- a 2 s walk with native, fmpy-ssp and libcosim, compared like with like:
  native == fmpy-ssp in native's Gauss-Seidel order (bit for bit); fmpy-ssp (Jacobi) ==
  libcosim (Jacobi), bit for bit on libcosim's time grid (both give the controllers the
  plant's start outputs, the settled robot's, before the first step: libcosim in
  Initialization Mode, fmpy-ssp at its exchange after initialization), and within 1e-3 m of
  trunk position on fmpy's own (libcosim's step sizes t_{k+1} - t_k differ from h in the last
  bits);
- the command line: `walk --master libcosim` writes the same results.csv/summary.json;
- the coordinated system (QuadrupedWalkCoordinated.ssp, Coordination.fmu, a 1 s walk): the
  same comparisons; native with the FMU == native with the core; enabled=false and enabled
  with every gain 0 are the uncoupled walk bit for bit; the records' chi is chi_hat + the
  rules' chi_mod of the recorded stance and phase, and the transitions carry the chi of their
  deciding step;
- fmpy-ssp's checks of the controllers it is given (a stance that disagrees with the phase,
  a beta given twice).


The FMUs (LegController.fmu, QuadrupedPlant.fmu, Coordination.fmu) and the 2 s walk's SSP are
built once per module by the fixture `built` (conftest.py).
"""

import io
import math
import re
import zipfile

import numpy as np
import pytest
from masters_support import DURATION, POS_TOL_JACOBI, _connections

from lc_core.interface import LEGS, PARAMETER_DEFAULTS


# ------------------------------------------------------------------ the SSP
def test_ssp_structure(built):
    from fmpy.ssp.ssd import find_components, get_connections, read_ssd

    ssd = read_ssd(str(built["ssp"]))          # validated against the SSD 1.0 schema
    comps = {c.name: c for c in find_components(ssd.system)}
    assert set(comps) == {"leg_LF", "leg_RF", "leg_LH", "leg_RH", "plant"}
    assert comps["plant"].source == "resources/QuadrupedPlant.fmu"
    assert comps["leg_LF"].source == "resources/LegController.fmu"
    assert len(get_connections(ssd.system)) == 4 * (3 + 7)
    plant_set = comps["plant"].parameterBindings[0].parameterValues[0]      # SSV, schema-validated
    values = {p.name: p.value for p in plant_set.parameters}
    assert float(values["comm_step"]) == built["scenario"].comm_step
    assert float(values["settle"]) == built["scenario"].sim.settle
    leg_set = comps["leg_RH"].parameterBindings[0].parameterValues[0]
    leg = {p.name: p.value for p in leg_set.parameters}
    assert float(leg["beta"]) == built["scenario"].controllers["RH"].beta
    assert float(leg["phi_start"]) == 2 * math.pi * built["scenario"].start.RH
    with zipfile.ZipFile(built["ssp"]) as z:
        ssd_text = z.read("SystemStructure.ssd").decode()
    assert f'baseStepSize="{built["scenario"].comm_step!r}"' in ssd_text
    assert f'stopTime="{DURATION!r}"' in ssd_text


def test_ssd_carries_omsimulators_fixed_step_annotation():
    """What OMSimulator's SSD importer needs to take the system as a co-simulation (weakly
    coupled) system with its fixed-step master at the communication step: an
    org.openmodelica annotation on the system holding oms:SimulationInformation /
    oms:FixedStepMaster (Model::getSystemType, SystemWC::importFromSSD_SimulationInformation
    in OMSimulatorLib; its pugixml reader matches the prefixed names literally, so the
    prefixes are checked too), besides the OSP step annotation; schema-valid (SSP 1.0)."""
    from fmpy.ssp.ssd import validate_tree
    from lxml import etree

    from cosim import build as build_fmu
    from cosim.scenario.model import Scenario

    h = 0.002
    sc = Scenario.load(None, [f"sim.comm_step={h}", "sim.output_interval=0.01"])
    root = etree.fromstring(build_fmu.ssp._ssd(sc, "QuadrupedWalk"))
    validate_tree(root, "SystemStructureDescription.xsd")

    def child(node, qname, **attrs):
        found = [e for e in node if isinstance(e.tag, str) and f"{e.prefix}:{etree.QName(e).localname}" == qname
                 and all(e.get(k) == v for k, v in attrs.items())]
        assert len(found) == 1, (qname, attrs, [e.tag for e in node])
        return found[0]

    system = child(root, "ssd:System")
    ann = child(child(system, "ssd:Annotations"), "ssc:Annotation", type="org.openmodelica")
    master = child(child(child(ann, "oms:Annotations"), "oms:SimulationInformation"), "oms:FixedStepMaster")
    assert master.get("description") == "oms-ma"          # OMSimulator's fixed-step master
    assert float(master.get("stepSize")) == h
    osp = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation/osp:Algorithm/osp:FixedStepAlgorithm",
                    dict(root.nsmap))
    assert float(osp.get("baseStepSize")) == h


# ------------------------------------------------------------------ the masters
@pytest.fixture(scope="module")
def walks(built):
    from cosim.masters.native import run_walk

    sc, ssp = built["scenario"], built["ssp"]
    out = {"native": run_walk(sc, fmu_path=built["controller"])}
    out.update(_ssp_walks(sc, ssp))
    return out


def _ssp_walks(sc, ssp):
    """The SSP masters on one SSP: fmpy-ssp in native's order and in Jacobi (on its own time
    grid and on libcosim's), libcosim."""
    from cosim.masters.ssp import run_walk_ssp
    from cosim.masters.ssp.fmpy_loop import fmpy_logger as _fmpy_logger

    _fmpy_logger()
    return {"fmpy-ssp gauss-seidel": run_walk_ssp(sc, "fmpy-ssp", coupling="gauss-seidel", ssp_path=ssp),
            "fmpy-ssp": run_walk_ssp(sc, "fmpy-ssp", ssp_path=ssp),
            "fmpy-ssp ns": run_walk_ssp(sc, "fmpy-ssp", ssp_path=ssp, time_grid="ns"),
            "libcosim": run_walk_ssp(sc, "libcosim", ssp_path=ssp)}


def _max_pos_diff(a, b):
    ra, rb = a.records, b.records
    assert len(ra) == len(rb)
    return float(np.sqrt(sum((ra[c] - rb[c]) ** 2 for c in "xyz")).max())


def test_all_masters_walk_the_2s(walks):
    n = int(round(DURATION / 0.005)) + 1
    for name, r in walks.items():
        assert r.summary["status"] == "ok", (name, r.summary["status"])
        assert not r.summary["fell"] and len(r.records) == n, name
        assert r.records.dtype == walks["native"].records.dtype
        assert set(walks["native"].summary) <= set(r.summary)


def test_native_and_fmpy_ssp_in_native_order_are_bit_identical(walks):
    a, b = walks["native"], walks["fmpy-ssp gauss-seidel"]
    for name in a.records.dtype.names:
        assert np.array_equal(a.records[name], b.records[name]), name
    assert a.transitions == b.transitions
    for key in ("distance_m", "lateral_displacement_m", "heading_change_deg", "min_trunk_height_m"):
        assert a.summary[key] == b.summary[key], key


def test_fmpy_ssp_and_libcosim_jacobi_agree(walks):
    """Both Jacobi masters give the controllers the plant's start outputs (the settled robot's)
    before the first step, so the first torques agree: bit for bit on one time grid."""
    j, lc, jns = walks["fmpy-ssp"], walks["libcosim"], walks["fmpy-ssp ns"]
    assert jns.records[0]["LF_f_n"] > 0.0 and jns.records[0]["LF_tau1"] == lc.records[0]["LF_tau1"]
    for name in lc.records.dtype.names:                      # on libcosim's time grid: identical
        assert np.array_equal(jns.records[name], lc.records[name]), name
    assert jns.transitions == lc.transitions
    assert _max_pos_diff(j, lc) <= POS_TOL_JACOBI            # each on its own grid
    assert [(leg, kind) for _, leg, kind, *_ in j.transitions] == \
        [(leg, kind) for _, leg, kind, *_ in lc.transitions]
    # a threshold crossed within the grids' 1e-13 s can move a transition by one step (measured: one)
    assert max(abs(x[0] - y[0]) for x, y in zip(j.transitions, lc.transitions)) <= j.summary["comm_step_s"] + 1e-9


def test_cli_walk_with_an_ssp_master(tmp_path, built, monkeypatch):
    import cosim.masters.ssp.pack as sm
    from cosim.cli import main
    from cosim.output.results import read_csv

    monkeypatch.setattr(sm, "ensure_fmus", lambda log=print, engine="pybullet": (built["controller"], built["plant"]))
    out = tmp_path / "walk"
    n0 = _connections()
    assert main(["walk", "--master", "libcosim", "--duration", "0.2", "--out", str(out), "--quiet"]) == 0
    assert _connections() == n0          # libcosim freed the plant's instance: its client is released
    rec = read_csv(out / "results.csv")
    from cosim.analysis.summary import record_dtype
    assert rec.dtype.names == record_dtype().names and len(rec) == 41
    import json
    summary = json.loads((out / "summary.json").read_text())
    assert summary["master"] == "libcosim" and summary["status"] == "ok"
    assert main(["walk", "--master", "fmpy-ssp", "--gif", "--duration", "0.1", "--out", str(out)]) == 3


# ------------------------------------------------------------------ the coordinated system
COORDINATED = 1.0          # [s] the coordinated walk's duration


@pytest.fixture(scope="module")
def coordinated(built):
    """The coordinated 1 s walk with every master, and its SSP."""
    from cosim.masters.native import run_walk
    from cosim.masters.ssp import pack as build_fmu
    from cosim.scenario.model import Scenario

    sc = Scenario.load(None, [f"sim.duration={COORDINATED}", "coordination.enabled=true"])
    d = built["dir"]
    ssp = build_fmu.build_ssp(d, sc, controller_fmu=built["controller"], plant_fmu=built["plant"],
                              coordinated=True, coordination_fmu=d / "Coordination.fmu")
    out = {"ssp": ssp, "scenario": sc,
           "native": run_walk(sc, fmu_path=built["controller"], coordination_fmu=d / "Coordination.fmu"),
           "direct": run_walk(sc, backend="direct")}
    out.update(_ssp_walks(sc, ssp))
    return out


WALKS = ("native", "direct", "fmpy-ssp gauss-seidel", "fmpy-ssp", "fmpy-ssp ns", "libcosim")


def test_coordinated_ssp_structure(coordinated):
    from fmpy.ssp.ssd import find_components, get_connections, read_ssd

    ssd = read_ssd(str(coordinated["ssp"]))
    comps = {c.name: c for c in find_components(ssd.system)}
    assert set(comps) == {"leg_LF", "leg_RF", "leg_LH", "leg_RH", "plant", "coordination"}
    assert comps["coordination"].source == "resources/Coordination.fmu"
    conns = get_connections(ssd.system)
    assert len(conns) == 4 * (3 + 7) + 16
    with zipfile.ZipFile(coordinated["ssp"]) as z:
        ssd_text = z.read("SystemStructure.ssd").decode()
    from lxml import etree
    links = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in etree.fromstring(ssd_text.encode()).iter("{*}Connection")
             if "coordination" in (c.get("startElement"), c.get("endElement"))}
    assert links == {(f"leg_{leg}", v, "coordination", f"{leg}.{v}") for leg in LEGS
                     for v in ("stance", "phi")} | {("coordination", f"{leg}.{v}", f"leg_{leg}", v)
                                                     for leg in LEGS for v in ("omega_mod", "chi_mod")}
    sc = coordinated["scenario"]
    values = {p.name: p.value for p in comps["coordination"].parameterBindings[0].parameterValues[0].parameters}
    assert values["enabled"] in ("true", True)
    assert float(values["chi_swing"]) == sc.coordination.chi_swing
    assert float(values["beta"]) == sc.controllers["LH"].beta
    assert float(values["RH.phi"]) == 2 * math.pi * sc.start.RH


def test_coordinated_masters_agree(coordinated):
    for name in WALKS:
        r = coordinated[name]
        assert r.summary["status"] == "ok" and not r.summary["fell"], (name, r.summary["status"])
    chi_hat = coordinated["scenario"].controller.chi_hat
    for name in ("native", "fmpy-ssp"):         # the coordination acted, in both orders
        assert (coordinated[name].records["LF_chi"] != chi_hat).any(), name
    pairs = [("native", "direct"), ("native", "fmpy-ssp gauss-seidel"), ("fmpy-ssp ns", "libcosim")]
    for a_name, b_name in pairs:                 # bit for bit
        a, b = coordinated[a_name], coordinated[b_name]
        for col in a.records.dtype.names:
            assert np.array_equal(a.records[col], b.records[col]), (a_name, b_name, col)
        assert a.transitions == b.transitions, (a_name, b_name)
    j, lc = coordinated["fmpy-ssp"], coordinated["libcosim"]
    assert _max_pos_diff(j, lc) <= POS_TOL_JACOBI
    assert [(leg, kind) for _, leg, kind, *_ in j.transitions] == [(leg, kind) for _, leg, kind, *_ in lc.transitions]


def test_coordination_off_or_at_zero_gains_is_the_uncoupled_walk():
    from cosim.masters.native import run_walk
    from cosim.scenario.model import Scenario

    base = [f"sim.duration={COORDINATED}"]
    off = run_walk(Scenario.load(None, base), backend="direct")
    zero = run_walk(Scenario.load(None, base + ["coordination.enabled=true", "coordination.chi_swing=0",
                                                "coordination.chi_touchdown=0"]), backend="direct")
    on = run_walk(Scenario.load(None, base + ["coordination.enabled=true"]), backend="direct")
    for col in off.records.dtype.names:
        assert np.array_equal(off.records[col], zero.records[col]), col
    assert off.transitions == zero.transitions
    assert not np.array_equal(off.records["LF_chi"], on.records["LF_chi"])


def test_records_carry_the_rules_chi_and_transitions_their_deciding_chi():
    """Every step recorded: each leg's chi = chi_hat + the core's chi_mod for the recorded
    stance and phase of that step (LF's = chi_hat - chi_swing while LH swings, ...), and each
    transition's chi is the record's at its deciding step."""
    from cosim.masters.native import run_walk
    from cosim.scenario.model import Scenario
    from lc_core.coordination import Coordination
    from lc_core.interface import LEGS

    sc = Scenario.load(None, ["sim.duration=1.5", "sim.output_interval=0.001", "coordination.enabled=true",
                              "coordination.chi_swing=3", "coordination.chi_contra=1.5"])
    r = run_walk(sc, backend="direct")
    rec = r.records
    assert r.summary["status"] == "ok"
    core = Coordination(sc.coordination_params())
    chi_hat = sc.controller.chi_hat
    for row in rec:
        core.set_inputs(stance={leg: bool(row[f"{leg}_stance"]) for leg in LEGS},
                        phi={leg: float(row[f"{leg}_phi"]) for leg in LEGS})
        _, chi = core.outputs()
        assert [row[f"{leg}_chi"] for leg in LEGS] == [chi_hat + chi[leg] for leg in LEGS], row["time"]
    lh_swings = rec["LH_stance"] == 0
    assert lh_swings.any() and (~lh_swings).any()
    rf_swings = rec["RF_stance"] == 0
    only_rule1 = lh_swings & ~rf_swings            # rule 1 alone on LF (no contralateral term)
    assert only_rule1.any()
    assert np.all(rec["LF_chi"][only_rule1] == chi_hat - 3.0)
    index = {round(t, 6): i for i, t in enumerate(rec["time"])}
    assert r.transitions
    for t, leg, kind, _, _, at, _ in r.transitions:
        assert at[2] == rec[f"{leg}_chi"][index[round(t, 6)]], (t, leg, kind)


BETA_PARAMETER = r'\s*<ssv:Parameter name="beta">.*?</ssv:Parameter>'    # one ssv:Parameter beta


def _zip_entries(source):
    """{name: bytes} of a zip archive (a path or bytes)."""
    with zipfile.ZipFile(io.BytesIO(source) if isinstance(source, bytes) else source) as z:
        return {name: z.read(name) for name in z.namelist()}


def _zipped(entries, out=None):
    """The entries written as a zip archive to out (returned), or as bytes if out is None."""
    buf = io.BytesIO() if out is None else out
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in entries.items():
            z.writestr(name, data)
    return buf.getvalue() if out is None else out


def _repacked_ssp(ssp, out, ssv_without_beta, declared_beta=None):
    """The SSP with `beta` left out of one leg's parameter values (the leg runs on the FMU's own
    beta) and, if declared_beta is given, LegController.fmu's modelDescription declaring that
    start value for beta instead of the one the model uses (the model itself unchanged)."""
    entries = _zip_entries(ssp)
    ssv = entries[f"resources/{ssv_without_beta}.ssv"].decode()
    ssv, n = re.subn(BETA_PARAMETER, "", ssv, flags=re.S)
    assert n == 1
    entries[f"resources/{ssv_without_beta}.ssv"] = ssv.encode()
    if declared_beta is not None:
        fmu = _zip_entries(entries["resources/LegController.fmu"])
        md = fmu["modelDescription.xml"].decode()
        md, n = re.subn(r'(<ScalarVariable name="beta"[^>]*>\s*<Real [^>]*start=")[^"]*"',
                        rf'\g<1>{declared_beta!r}"', md)
        assert n == 1
        fmu["modelDescription.xml"] = md.encode()
        entries["resources/LegController.fmu"] = _zipped(fmu)
    return _zipped(entries, out)


def test_fmpy_ssp_stops_when_a_controllers_stance_disagrees_with_its_phase(built, tmp_path):
    """fmpy-ssp takes the controllers' stance from the phase rule (phi > phi_AEP = 2 pi (1 - beta),
    beta from the SSV, else the FMU's declared start value) between the records and checks it
    against the stance output at each record.  A LegController.fmu whose modelDescription
    declares beta = 0.6 while the model runs on 0.76 (its SSV leaving beta out for RH): the run
    stops at a record with a status naming RH; with the declared start true it runs."""
    from fmpy import read_model_description

    from cosim.masters.ssp import run_walk_ssp
    from cosim.masters.ssp.fmpy_loop import fmpy_logger as _fmpy_logger

    _fmpy_logger()
    md = read_model_description(str(built["controller"]))
    actual = next(float(v.start) for v in md.modelVariables if v.name == "beta")
    assert actual != 0.6 and PARAMETER_DEFAULTS["beta"] == actual
    sc = built["scenario"]
    honest = run_walk_ssp(sc, "fmpy-ssp", ssp_path=_repacked_ssp(built["ssp"], tmp_path / "honest.ssp", "leg_RH"))
    assert honest.summary["status"] == "ok", honest.summary["status"]
    lying = _repacked_ssp(built["ssp"], tmp_path / "lying.ssp", "leg_RH", declared_beta=0.6)
    for coupling in ("jacobi", "gauss-seidel"):
        r = run_walk_ssp(sc, "fmpy-ssp", coupling=coupling, ssp_path=lying)
        status = r.summary["status"]
        assert status.startswith("controller error at t = "), (coupling, status)
        assert "leg RH's stance output" in status and "disagrees with its phase" in status, status
        assert 0 < len(r.records) < len(honest.records)


def test_fmpy_ssp_phase_rule_takes_the_beta_that_holds_of_one_given_twice(built, tmp_path):
    """An SSV that gives RH's beta twice, a wrong value first: the parameters are set in order, so
    the FMU runs on the last one, and so must the master's phase rule (with the first one its
    stance check stops the walk, as in the test above)."""
    from cosim.masters.ssp import run_walk_ssp
    from cosim.masters.ssp.fmpy_loop import fmpy_logger as _fmpy_logger

    _fmpy_logger()
    entries = _zip_entries(built["ssp"])
    name = "resources/leg_RH.ssv"
    ssv = entries[name].decode()
    beta = re.search(BETA_PARAMETER, ssv, flags=re.S).group(0)
    wrong = re.sub(r'value="[^"]*"', 'value="0.6"', beta)
    assert wrong != beta
    entries[name] = ssv.replace(beta, wrong + beta).encode()
    r = run_walk_ssp(built["scenario"], "fmpy-ssp", ssp_path=_zipped(entries, tmp_path / "twice.ssp"))
    assert r.summary["status"] == "ok", r.summary["status"]
