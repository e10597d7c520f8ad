"""The latencies between plant and controllers (sim.actuation_delay, sim.joint_state_delay,
sim.force_delay): the native master's FIFO buffers, against the real PyBullet plant."""

import math

import pytest

from cosim.cli import main
from cosim.masters.native import run_walk
from cosim.masters.ssp import run_walk_ssp
from cosim.plant.bullet_plant import Plant
from cosim.scenario.model import Scenario, ScenarioError
from lc_core.interface import LEGS

H = 0.001
SETTLE_STEPS = 10
# a short walk recorded at every step, settling 10 steps
SHORT = ["sim.duration=0.03", f"sim.settle={SETTLE_STEPS * H}", f"sim.output_interval={H}", f"sim.comm_step={H}"]


class RecordingPlant(Plant):
    """The plant, logging the torques it is given (controller convention) and its true
    outputs at each read, by plant step."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.given, self.truth = [], {}

    def set_torques(self, tau):
        self.given.append(tuple(tuple(float(x) for x in row) for row in tau))
        super().set_torques(tau)

    def read_inputs(self):
        out = super().read_inputs()
        self.truth[round(self.time / self.comm_step)] = out
        return out


def walk(*overrides):
    plants = []

    def plant_type(*a, **kw):
        plants.append(RecordingPlant(*a, **kw))
        return plants[-1]

    res = run_walk(Scenario.load(None, [*SHORT, *overrides]), backend="direct", plant_type=plant_type)
    return res, plants[0]


def recorded_taus(res, k):
    r = res.records[k]
    return tuple(tuple(float(r[f"{leg}_tau{j}"]) for j in (1, 2, 3)) for leg in LEGS)


@pytest.fixture(scope="module")
def undelayed():
    return walk()


@pytest.mark.parametrize("d", [1, 3])
def test_actuation_delay_applies_the_torques_computed_d_steps_earlier(undelayed, d):
    res, plant = walk(f"sim.actuation_delay={d * H}")
    assert res.summary["latency"]["actuation_delay_steps"] == d
    assert res.summary["latency"]["actuation_delay_s"] == pytest.approx(d * H)
    # the first d steps of the settling get no torque, then the first command: the undelayed walk's first
    assert plant.given[:d] == [((0.0, 0.0, 0.0),) * 4] * d
    assert plant.given[d] == undelayed[1].given[0]
    assert plant.given[d] != plant.given[0]
    # from t = 0 on: the joints get at step k what the controllers computed at step k - d
    n = len(res.records)
    for k in range(d, n - 1):
        assert plant.given[SETTLE_STEPS + k] == recorded_taus(res, k - d), k
    # without delay they get the torque of the same step
    u_res, u_plant = undelayed
    assert all(u_plant.given[SETTLE_STEPS + k] == recorded_taus(u_res, k) for k in range(len(u_res.records) - 1))


@pytest.mark.parametrize("what, d", [("joint_state_delay", 2), ("force_delay", 5)])
def test_sensing_delays_feed_the_controllers_the_plant_outputs_of_d_steps_earlier(undelayed, what, d):
    res, plant = walk(f"sim.{what}={d * H}")
    assert res.summary["latency"][f"{what}_steps"] == d
    delayed = [f"{leg}_theta{j}" for leg in LEGS for j in (1, 2, 3)] if what == "joint_state_delay" else \
        [f"{leg}_f_n" for leg in LEGS]
    current = [f"{leg}_f_n" for leg in LEGS] if what == "joint_state_delay" else \
        [f"{leg}_theta{j}" for leg in LEGS for j in (1, 2, 3)]

    def plant_value(step, name):
        leg, field = name.split("_", 1)
        row = plant.truth[step][LEGS.index(leg)]
        return row[0] if field == "f_n" else row[int(field[-1])]

    for k, r in enumerate(res.records):
        step = SETTLE_STEPS + k
        for name in delayed:
            assert r[name] == plant_value(step - d, name), (k, name)
        for name in current:
            assert r[name] == plant_value(step, name), (k, name)
    # the delayed walk differs from the undelayed one: its controllers saw older values
    u_res, _ = undelayed
    assert any(u_res.records[-1][n] != res.records[-1][n] for n in delayed)


def test_the_first_readings_fill_the_sensor_buffers():
    """Before the buffers have filled, the controllers read the robot as placed (f_n = 0)."""
    res, plant = walk("sim.joint_state_delay=0.002", "sim.force_delay=0.002", "sim.settle=0.0")
    first = plant.truth[0]
    for k in (0, 1):
        for i, leg in enumerate(LEGS):
            assert res.records[k][f"{leg}_f_n"] == first[i][0] == 0.0
            assert res.records[k][f"{leg}_theta1"] == first[i][1]


@pytest.mark.parametrize("value, says", [("-0.001", ">= 0"), ("nan", "not a finite number"),
                                         ("inf", "not a finite number"), ("0.0015", "whole multiple"),
                                         ("'1ms'", "not a finite number")])
@pytest.mark.parametrize("name", ["actuation_delay", "joint_state_delay", "force_delay"])
def test_bad_delays_exit_3_naming_the_value(capsys, name, value, says):
    assert main(["walk", "--duration", "0.1", "--quiet", "--set", f"sim.{name}={value}"]) == 3
    err = capsys.readouterr().err
    assert f"sim.{name}" in err and says in err


def test_a_delay_of_whole_steps_of_another_step_is_accepted():
    sc = Scenario.load(None, ["sim.comm_step=0.0005", "sim.actuation_delay=0.0015"])
    assert sc.sim.delay_steps("actuation_delay") == 3
    with pytest.raises(ScenarioError, match="whole multiple"):
        Scenario.load(None, ["sim.comm_step=0.002", "sim.force_delay=0.001"])


def test_the_ssp_masters_refuse_delays():
    sc = Scenario.load(None, ["sim.duration=0.1", "sim.actuation_delay=0.001"])
    with pytest.raises(ScenarioError, match="sim.actuation_delay"):
        run_walk_ssp(sc, master="fmpy-ssp")


def test_no_delay_reports_zeros(undelayed):
    lat = undelayed[0].summary["latency"]
    assert all(v == 0 for v in lat.values()) and not any(math.isnan(v) for v in lat.values())
