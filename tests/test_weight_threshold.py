"""The weight-following unloading threshold (cosim/adaptation/weight_threshold.py): its estimate and dead
band, that it leaves the nominal robot's walks bit for bit the seed's controller's, and that
a payload is weighed (its ablation's walks: studies/robustness/weight-threshold/)."""

import numpy as np
import pytest

from cosim.adaptation import weight_threshold as WT
from cosim.adaptation.base import WalkContext
from cosim.masters.native import run_walk
from cosim.robot import load_robot
from cosim.scenario.model import Scenario

ON = "adaptation.weight_threshold=true"


def test_inside_the_dead_band_it_gives_zeros_and_outside_chi_hat_times_the_change():
    w = WT.WeightThreshold([10.0, 10.0, 8.0, 8.0], weight=40.0, tau_s=1.0, h=1.0)   # a = 1: no lag
    assert w.update([10.0, 10.0, 10.0, 11.9], t=0.0) == [0.0] * 4 and w.engaged_at is None   # +4.75 %
    mods = w.update([12.5, 12.5, 12.5, 12.5], t=1.0)                                       # +25 %
    assert mods == pytest.approx([2.5, 2.5, 2.0, 2.0]) and w.engaged_at == 1.0
    assert w.update([8.0, 8.0, 8.0, 8.0], t=2.0) == pytest.approx([-2.0, -2.0, -1.6, -1.6])  # -20 %
    assert w.update([10.0] * 4, t=3.0) == [0.0] * 4 and w.engaged_at == 1.0                # back, first kept
    assert w.report() == {"engaged_at_s": 1.0, "weight_ratio": 1.0, "dead_band": WT.DEAD_BAND}


def test_the_estimate_is_a_first_order_mean_started_at_the_nominal_weight():
    w = WT.WeightThreshold([10.0] * 4, weight=40.0, tau_s=0.1, h=0.01)
    for _ in range(10):
        w.update([12.5] * 4)
    assert w.estimate == pytest.approx(50.0 - 10.0 * 0.9 ** 10)
    with pytest.raises(ValueError, match="tau_s = 0 must be > 0"):
        WT.WeightThreshold([10.0] * 4, weight=40.0, tau_s=0, h=0.01)


def records_equal(a, b):
    return all(np.array_equal(a.records[n], b.records[n]) for n in a.records.dtype.names) \
        and a.transitions == b.transitions


def test_off_by_default_and_when_on_the_default_walk_through_the_fmus_is_the_seed_controllers_bit_for_bit():
    off = Scenario.load(None, ["sim.duration=4"])
    assert not off.adaptation.weight_threshold
    on, off = run_walk(Scenario.load(None, ["sim.duration=4", ON])), run_walk(off)
    assert records_equal(on, off)
    assert on.summary["weight_threshold"]["engaged_at_s"] is None and off.summary["weight_threshold"] is None
    assert abs(on.summary["weight_threshold"]["weight_ratio"] - 1.0) < WT.DEAD_BAND


@pytest.mark.parametrize("case", [
    ['terrain.kind="slope"', 'terrain.direction="up"', "terrain.angle_deg=12"],
    ['terrain.kind="slope"', 'terrain.direction="down"', "terrain.angle_deg=12"],
    ["push=[{time = 8, duration = 0.1, force = [80, 0, 0]}]"],
    ["push=[{time = 8, duration = 0.1, force = [0, 80, 0]}]"],
    ['terrain.kind="step"', "terrain.height=0.02", "terrain.position=0.5"],
    ['terrain.kind="rough"', "terrain.height_range=0.01", "terrain.position=0.5"],
], ids=["slope-up-12deg", "slope-down-12deg", "push-fore-aft-8Ns", "push-lateral-8Ns", "step-2cm", "rough-1cm"])
def test_on_slopes_pushes_and_small_steps_it_stays_in_its_dead_band(case):
    """The nominal robot's disturbances leave the measured weight within the band: the walk
    is the seed's controller's, bit for bit (the in-process cores; the FMUs give the same)."""
    on = run_walk(Scenario.load(None, ["sim.duration=12", *case, ON]), backend="direct")
    off = run_walk(Scenario.load(None, ["sim.duration=12", *case]), backend="direct")
    assert on.summary["weight_threshold"]["engaged_at_s"] is None
    assert records_equal(on, off)


def test_a_payload_carried_from_the_start_is_weighed_from_the_settle_on():
    mass = load_robot().total_mass
    res = run_walk(Scenario.load(None, ["sim.duration=12", f"payload.mass={0.25 * mass!r}", ON,
                                        "inhibition.enabled=false"]), backend="direct")   # chi: the threshold's only
    wt = res.summary["weight_threshold"]
    assert 0.0 <= wt["engaged_at_s"] < 0.5
    assert wt["weight_ratio"] == pytest.approx(1.25, abs=0.02)
    chi_hat = Scenario.load(None, []).controller.chi_hat
    assert res.records["LF_chi"][-1] / chi_hat == pytest.approx(wt["weight_ratio"], abs=0.005)   # chi_hat (1 + e)
    assert np.all(res.records["LF_chi"][res.records["time"] < wt["engaged_at_s"]] == chi_hat)


def test_a_payload_put_on_mid_walk_engages_it_when_the_estimate_leaves_the_band():
    res = run_walk(Scenario.load(None, ["sim.duration=20", "payload.mass=1.0", "payload.time=10", ON]),
                   backend="direct")
    wt = res.summary["weight_threshold"]
    assert 10.0 < wt["engaged_at_s"] < 11.5 and wt["weight_ratio"] == pytest.approx(1.0 + 1.0 / 4.52, abs=0.03)


def test_the_load_following_threshold_supersedes_it():
    sc = Scenario.load(None, ["adaptation.load_threshold=true", ON])
    assert WT.weight_threshold(sc, WalkContext((), {}, 44.0, 1e-3)) is None
