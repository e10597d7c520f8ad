"""The LegController FMU (FMI 2.0 co-simulation, pythonfmu) through fmpy: the FMU file (validation, the
model description, fmpy.simulate_fmu).

The FMU is built once per session (conftest.py); the instances (fmu_support.Instance, made by
the fixture `new` of conftest.py) use the fixed parameter set fmu_support.SEED.
"""

import math

import fmpy
import fmpy.validation
import pytest
from fmu_support import SEED, TWO_PI, WARNING

# ------------------------------------------------------------------ the FMU file

def test_validate_fmu_reports_no_problem(fmu_path):
    assert fmpy.validation.validate_fmu(str(fmu_path)) == []


def test_model_description_units_and_descriptions(model_description):
    md = model_description
    units = {u.name for u in md.unitDefinitions}
    assert {"m", "s", "rad", "N", "N.m", "m/s", "rad/s", "N.m/rad", "N.m.s/rad", "1"} <= units
    reals = [v for v in md.modelVariables if v.type == "Real"]
    assert len(reals) == 22 + 9 + 14
    for v in md.modelVariables:
        assert v.description and len(v.description) > 10, v.name
        if v.type == "Real":
            assert v.unit, v.name
            assert v.unit in units, (v.name, v.unit)
    by = {v.name: v for v in md.modelVariables}
    assert by["tau[2]"].unit == "N.m" and by["f_n"].unit == "N" and by["theta[1]"].unit == "rad"
    assert by["v_ref[1]"].unit == "m/s" and by["Kd[3]"].unit == "N.m.s/rad"
    n_unit = next(u for u in md.unitDefinitions if u.name == "N")
    assert (n_unit.baseUnit.kg, n_unit.baseUnit.m, n_unit.baseUnit.s) == (1, 1, -2)
    causality = [v.causality for v in md.modelVariables]
    assert causality.count("input") == 9 and causality.count("output") == 15
    assert causality.count("parameter") == 23
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    # tau_j depends directly on theta_j and dtheta_j (eq. 4.12), nothing else
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert deps["tau[1]"] == ["dtheta[1]", "theta[1]"]
    assert deps["r_ref[1]"] == []


def test_simulate_fmu_short_run(fmu_path):
    msgs = []
    res = fmpy.simulate_fmu(str(fmu_path), stop_time=0.4, step_size=1e-3, output_interval=1e-3,
                            start_values=SEED,
                            output=["phi", "stance", "r_ref[1]", "r_ref[2]", "tau[1]"],
                            logger=lambda *a: msgs.append(a))
    t = res["time"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(0.4, abs=1e-9) and len(t) == 401
    w = TWO_PI * (1.0 - SEED["beta"]) / SEED["T_sw"]
    # SEED, default start: stance frozen at 2 pi, f_n = 0 -> lift-off in the first step,
    # then the swing runs at omega_hat and freezes at phi_AEP = pi/2 at T_sw = 0.25 s
    k = int(round(0.1 / 1e-3))
    assert res["phi"][k] == pytest.approx(w * t[k], abs=1e-9)
    assert not res["stance"][k]
    assert res["phi"][-1] == pytest.approx(math.pi / 2, abs=1e-12)
    assert res["r_ref[1]"][-1] == pytest.approx(0.03, abs=1e-12)
    assert res["r_ref[2]"][-1] == pytest.approx(0.155, abs=1e-12)
    assert all(math.isfinite(x) for x in res["tau[1]"])
    assert [m for m in msgs if m[2] >= WARNING] == []     # (warnings and errors reach the logger)
