"""The swing inhibition ([inhibition], on in the default scenario): the coordination's
contralateral and descending terms, that it leaves the default walk's motion as the seed's
controller makes it, what it does after a push (its ablation), and that every master runs it."""

import numpy as np
import pytest

from cosim.masters.native import run_walk
from cosim.scenario.model import Scenario
from lc_core.coordination import DEFAULTS, Coordination
from lc_core.interface import LEGS, PARAMETER_DEFAULTS

OFF = "inhibition.enabled=false"
FORE_AFT_PUSH = "push=[{time = 8.0, duration = 0.1, force = [20.0, 0, 0]}]"      # 2 N.s forward


def test_the_descending_term_suppresses_a_hind_lift_off_while_its_fore_leg_swings():
    c = Coordination({**DEFAULTS, "chi_swing": 0.0, "chi_touchdown": 0.0, "chi_contra": 10.0, "chi_descend": 7.0})
    c.set_inputs(stance=[False, True, True, True], phi=[1.0, 6.0, 6.0, 6.0])          # LF swings
    _, chi = c.outputs()
    assert chi == {"LF": 0.0, "RF": -10.0, "LH": -7.0, "RH": 0.0}
    assert Coordination(DEFAULTS).p["chi_descend"] == 0.0                             # off by default


def test_the_scenario_gives_the_coordination_only_the_inhibitions_terms_when_coordination_is_off():
    sc = Scenario.load(None, [])
    assert sc.inhibition.enabled and not sc.coordination.enabled and sc.coordinated
    p = sc.coordination_params()
    assert p["enabled"] and p["chi_swing"] == p["chi_touchdown"] == p["omega_swing"] == 0.0
    assert p["chi_contra"] == sc.inhibition.chi_contra == 10.0 and p["chi_descend"] == sc.inhibition.chi_descend
    both = Scenario.load(None, ["coordination.enabled=true", "coordination.chi_contra=2.5"]).coordination_params()
    assert both["chi_contra"] == 12.5 and both["chi_swing"] == DEFAULTS["chi_swing"]         # added
    assert not Scenario.load(None, [OFF]).coordinated


def test_the_default_walk_moves_as_without_it_through_the_fmus(fmu_path, coordination_fmu):
    """In the locked diagonal-sequence walk no leg reaches its threshold while a neighbour it
    inhibits swings: every record but the threshold chi is the seed controller's, bit for bit."""
    on = run_walk(Scenario.load(None, ["sim.duration=20"]), fmu_path=fmu_path, coordination_fmu=coordination_fmu)
    off = run_walk(Scenario.load(None, ["sim.duration=20", OFF]), fmu_path=fmu_path)
    chi = {f"{leg}_chi" for leg in LEGS}
    for name in on.records.dtype.names:
        if name not in chi:
            assert np.array_equal(on.records[name], off.records[name]), name
    assert (on.records["LF_chi"] < off.records["LF_chi"]).any()            # it did act on the threshold
    assert [t[:3] for t in on.transitions] == [t[:3] for t in off.transitions]
    assert on.summary["verdict"] == off.summary["verdict"] == \
        "diagonal-sequence walk, locked, 100% of lift-offs by unloading"


def test_ablation_after_fore_aft_pushes_the_pattern_comes_back_with_it():
    """2 N.s forward at 4 phases of the cycle (as `cosim robustness --targets`): with the
    inhibition the diagonal sequence is back within 5 cycles after each, without it after at
    most half of them (measured: 1 of 4, the others end as bounds)."""
    cycle = PARAMETER_DEFAULTS["T_sw"] / (1.0 - PARAMETER_DEFAULTS["beta"])
    pushes = [FORE_AFT_PUSH.replace("8.0", repr(8.0 + k * cycle / 4)) for k in range(4)]

    def relocked(extra):
        out = []
        for push in pushes:
            p = run_walk(Scenario.load(None, ["sim.duration=20", push, *extra]), backend="direct").summary["pushes"][0]
            out.append(p["relocked"] and p["pattern_after"] == "diagonal-sequence walk")
        return out

    assert relocked([]) == [True] * 4
    assert sum(relocked([OFF])) <= 2


def test_native_and_fmpy_ssp_run_it_alike(fmu_path):
    """The default scenario packs QuadrupedWalkCoordinated.ssp (Coordination.fmu with the
    inhibition's terms): in native's order fmpy-ssp's records are native's, bit for bit."""
    from cosim.masters.ssp import run_walk_ssp

    sc = Scenario.load(None, ["sim.duration=2", FORE_AFT_PUSH.replace("8.0", "1.0")])
    native = run_walk(sc, fmu_path=fmu_path)
    ssp = run_walk_ssp(sc, "fmpy-ssp", coupling="gauss-seidel")
    for name in native.records.dtype.names:
        assert np.array_equal(native.records[name], ssp.records[name]), name
    assert native.transitions == ssp.transitions


@pytest.mark.parametrize("bad, what", [("inhibition.chi_contra=-1", "inhibition.chi_contra"),
                                       ("inhibition.chi_descend=1e9", "inhibition.chi_descend")])
def test_a_bad_gain_is_named(bad, what):
    from cosim.scenario.model import ScenarioError
    with pytest.raises(ScenarioError, match=what.replace(".", r"\.")):
        Scenario.load(None, [bad])
