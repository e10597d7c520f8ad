"""Every leg-controller parameter's range, at both ends (lc_core/params.py), and at the
FMU boundary (fmi2Error at fmi2ExitInitializationMode with the range in the log).

For each parameter the effective range at the defaults (params.bounds: its own range
narrowed by the relations between parameters) is probed at each finite end: a value
just outside is refused with a message naming the parameter, the end itself (closed) or
a value just inside (open) is accepted.
"""

import math

import pytest

from lc_core import LegController, ParameterError
from lc_core import params as P

REAL = [p for p in P.PARAMETERS if p.kind == "Real"]

# Lengths whose lower end can only be reached with the others adjusted: the leg's reach
# depends on l1 + l3 and l2 only (C.37), so l1 -> 0 keeps the workspace with l3 = l1 + l3.
A = P.DEFAULTS["l[1]"] + P.DEFAULTS["l[3]"]
CONTEXT = {"l[1]": {"l[3]": A}, "l[3]": {"l[1]": A}}
# l2 -> 0 shrinks the workspace to a circle of radius l1 + l3: no AEP and PEP fit in it, so
# a value just above 0 passes l[2]'s own range and is refused by the reach (named there).
REACH_LIMITED = {"l[2]"}


def step(x):
    """A small step at the scale of x (relative 1e-9, absolute 1e-12 near 0)."""
    return max(abs(x) * 1e-9, 1e-12)


def ends(name, values):
    """(outside, at_or_inside) values at each finite end of name's effective range."""
    lo, hi, lo_open, hi_open = P.bounds(name, values)
    out = []
    if math.isfinite(lo):
        out.append(("lo", lo - (0.0 if lo_open else step(lo)), lo + (step(lo) if lo_open else 0.0)))
    if math.isfinite(hi):
        out.append(("hi", hi + (0.0 if hi_open else step(hi)), hi - (step(hi) if hi_open else 0.0)))
    return out


# Other contexts where a relation binds differently: a positive dy_AEP (the AEP above the
# PEP: H's lower end and L_str's upper end then follow the PEP), and a shallow stance on a
# long leg (dy_AEP's lower end is then -H, not the reach).
OTHER = [("H", "dy+", {"dy_AEP": 0.005}), ("L_str", "dy+", {"dy_AEP": 0.005}), ("dy_AEP", "shallow", {"H": 0.07})]
CONTEXTS = ([(p.name, "", {**CONTEXT.get(p.name, {}), "stance_start": True}) for p in REAL if p.name != "phi_start"]
            + [("phi_start", "stance", {"stance_start": True}), ("phi_start", "swing", {"stance_start": False})]
            + OTHER)
# which ends exist is decided here; the probes themselves are taken from bounds() in the test
CASES = [(name, label, ctx, which)
         for name, label, ctx in CONTEXTS
         for which, _, _ in ends(name, {**P.DEFAULTS, **ctx})]


def test_every_real_parameter_has_a_finite_end_probed():
    assert {c[0] for c in CASES} == {p.name for p in REAL}
    # both ends of every bounded range (a range open to infinity has one end)
    for p in REAL:
        lo, hi, _, _ = P.bounds(p.name, P.DEFAULTS)
        n = sum(1 for c in CASES if c[0] == p.name and c[1] in ("", "stance"))
        assert n == math.isfinite(lo) + math.isfinite(hi), p.name
    # the other contexts do move the ends
    for name, _, ctx in OTHER:
        assert P.bounds(name, {**P.DEFAULTS, **ctx}) != P.bounds(name, P.DEFAULTS), name
    assert P.bounds("dy_AEP", {**P.DEFAULTS, "H": 0.07})[0] == -0.07


@pytest.mark.parametrize("name, label, ctx, which", CASES,
                         ids=[f"{c[0]}-{c[1] or 'default'}-{c[3]}" for c in CASES])
def test_range_end(name, label, ctx, which):
    base = {**P.DEFAULTS, **ctx}
    bad, good = {w: (b, g) for w, b, g in ends(name, base)}[which]
    if name in REACH_LIMITED and which == "lo":
        with pytest.raises(ParameterError, match=r"out of the leg's reach: with l = \(0\.07, 1e-12, 0\.05\)"):
            P.validate({**base, name: good})
    else:
        P.validate({**base, name: good})
        LegController({**base, name: good})
    with pytest.raises(ParameterError) as e:
        P.validate({**base, name: bad})
    assert name in str(e.value), str(e.value)
    with pytest.raises(ParameterError):
        LegController({**base, name: bad})


def test_static_ranges_are_the_seeds():
    """The ranges a host sees (min/max of each parameter) and what they follow from."""
    rng = {p.name: P.range_text(p.lo, p.hi, p.lo_open, p.hi_open) for p in REAL}
    assert rng["beta"] == "(0.25, 1)"
    for name in ("T_sw", "L_str", "H", "chi_hat", "l[1]", "l[2]", "l[3]"):
        assert rng[name] == "(0, inf)", name
    for name in ("h_tc", "Kp[1]", "Kp[2]", "Kp[3]", "Kd[1]", "Kd[2]", "Kd[3]"):
        assert rng[name] == "[0, inf)", name
    assert rng["a1"] == rng["a_td"] == "(0, 1]"
    assert rng["a_m"] == rng["a_d"] == rng["kappa"] == "(0, 1)"
    assert rng["dy_AEP"] == "(-inf, inf)"
    assert P.BY_NAME["phi_start"].lo == 0.0 and P.BY_NAME["phi_start"].hi == 2 * math.pi


def test_relations_narrow_the_ranges():
    d = P.DEFAULTS
    assert P.bounds("a_m", d) == (0.0, d["a_d"], True, True)
    assert P.bounds("a_d", d) == (d["a_m"], 1.0, True, True)
    L_min, L_max = P.kinematics.workspace(d["l[1]"], d["l[2]"], d["l[3]"])
    lo, hi, _, _ = P.bounds("H", d)
    # the nominal AEP (L_str/2, H - dy_AEP) and PEP (-L_str/2, H) at the workspace's edges
    assert lo == pytest.approx(L_min + max(d["dy_AEP"], 0.0), rel=1e-15)
    assert math.hypot(d["L_str"] / 2, hi - min(d["dy_AEP"], 0.0)) == pytest.approx(L_max, rel=1e-14)
    _, hi, _, _ = P.bounds("L_str", d)
    assert math.hypot(hi / 2, max(d["H"], d["H"] - d["dy_AEP"])) == pytest.approx(L_max, rel=1e-14)
    swing = P.bounds("phi_start", {**d, "stance_start": False})
    assert swing == (0.0, 2 * math.pi * (1 - d["beta"]), False, True)


def test_a_m_equal_to_a_d_names_both():
    with pytest.raises(ParameterError) as e:
        P.validate({**P.DEFAULTS, "a_m": 0.5, "a_d": 0.5})
    assert str(e.value) == ("parameters a_m = 0.5, a_d = 0.5 must satisfy 0 < a_m < a_d < 1: the y speed ramps "
                            "up over phi_m, then stays until phi_d (C.25, C.26, C.33)")


@pytest.mark.parametrize("value, ok", [(0.0, False), (1e-12, True), (1.0 - 1e-12, True), (1.0, False)])
def test_fmu_boundary_kappa_range(fmu_dir, model_description, value, ok):
    """Through the real FMU (fmpy): a kappa at either end of (0, 1) fails
    fmi2ExitInitializationMode with fmi2Error and logs the parameter and its range."""
    from fmpy.fmi1 import FMICallException
    from fmu_support import ERROR, Instance

    inst = Instance(fmu_dir, model_description, "LF", init=False)
    try:
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.set(kappa=value)
        if ok:
            inst.fmu.exitInitializationMode()
            inst.initialized = True
            inst.step()
            assert inst.get("kappa") == [value] and not inst.errors()
        else:
            with pytest.raises(FMICallException) as e:
                inst.fmu.exitInitializationMode()
            assert e.value.status == ERROR
            assert inst.errors() == [f"exitInitializationMode: parameter kappa = {value!r} is outside its "
                                     f"range (0, 1): {P.BY_NAME['kappa'].why}"]
    finally:
        inst.close()


def refused(**values):
    with pytest.raises(ParameterError) as e:
        P.validate({**P.DEFAULTS, **values})
    return str(e.value)


@pytest.mark.parametrize("name, value, rng", [("kappa", 0.0, "(0, 1)"), ("a1", 1.5, "(0, 1]"),
                                              ("h_tc", -0.001, "[0, inf)"), ("Kp[1]", -1.0, "[0, inf)"),
                                              ("beta", 0.25, "(0.25, 1)"), ("L_str", 0.0, "(0, inf)")])
def test_static_range_message_names_value_range_and_reason(name, value, rng):
    why = P.BY_NAME[name].why
    assert refused(**{name: value}) == (f"parameter {name} = {value!r} is outside its range {rng}"
                                        + (f": {why}" if why else ""))
    assert bool(why) == (name != "L_str")


@pytest.mark.parametrize("value", [math.nan, math.inf, True, "0.3"], ids=repr)
def test_not_a_finite_number_is_named(value):
    assert refused(T_sw=value) == f"parameter T_sw = {value!r} is not a finite number"


def test_missing_and_unknown_parameters_are_named():
    with pytest.raises(ParameterError, match=r"^parameter H is missing$"):
        P.validate({k: v for k, v in P.DEFAULTS.items() if k != "H"})
    with pytest.raises(ParameterError, match=r"^unknown parameter\(s\): Zeta, alpha$"):
        P.with_defaults(P.DEFAULTS, {"alpha": 1.0, "Zeta": 2.0, "beta": 0.7})
    assert P.with_defaults(P.DEFAULTS, {"beta": 0.7}) == {**P.DEFAULTS, "beta": 0.7}
    assert P.with_defaults(P.DEFAULTS) == P.DEFAULTS


def test_reach_messages_give_the_range_in_force():
    lo, hi, _, _ = P.bounds("H", {**P.DEFAULTS, "H": 0.3})
    d = P.DEFAULTS
    assert refused(H=0.3) == (f"parameter H = 0.3 m is out of the leg's reach: with l = ({d['l[1]']}, {d['l[2]']}, "
                              f"{d['l[3]']}) m, L_str = {d['L_str']} m and dy_AEP = {d['dy_AEP']} m it must lie in "
                              f"({lo:.4f}, {hi:.4f}) m (the nominal AEP and PEP, eqs. 4.5-4.10)")
    # a shallow stance on a long leg: the reach allows dy_AEP = -H, the AEP's depth 2 H does not
    assert refused(H=0.07, dy_AEP=-0.07) == "parameter dy_AEP = -0.07 m is outside its range (-H, H)"


def test_a_stride_beyond_the_reach_leaves_no_H():
    """L_str > 2 L_max: no foot depth puts the AEP and PEP in reach (S = 0), and a foot
    deeper than L_max leaves no stride (L_str's upper end 0)."""
    _, L_max, S = P._reach({**P.DEFAULTS, "L_str": 2.5 * 0.2})
    assert S == 0.0 and L_max < 0.2
    assert f"parameter H = {P.DEFAULTS['H']!r} m is out of the leg's reach" in refused(L_str=0.5)
    assert P.bounds("L_str", {**P.DEFAULTS, "H": 0.25}) == (0.0, 0.0, True, True)


PHI_AEP = P.phi_AEP(P.DEFAULTS["beta"])


@pytest.mark.parametrize("stance, phi, text", [
    (True, 1.0, f"stance range [phi_AEP, 2 pi] = [{PHI_AEP:.4f}, 6.2832] rad"),
    (False, 2.0, f"swing range [0, phi_AEP) = [0.0000, {PHI_AEP:.4f}) rad")])
def test_phi_start_message_names_the_phase_range(stance, phi, text):
    assert 1.0 < PHI_AEP < 2.0
    assert refused(stance_start=stance, phi_start=phi) == f"parameter phi_start = {phi!r} rad is outside the {text}"
