"""The coordination and plant FMU adapters (fmu_src/Coordination/coordination_fmu.py,
fmu_src/QuadrupedPlant/quadruped_plant_fmu.py) run in-process, as tests/test_fmu_adapter_*.py run the leg
controller's: their pythonfmu classes, imported from the sources, called as pythonfmu's
binary calls them (set_real, get_real, do_step, ...), against the cores driven directly:
lc_core.coordination.Coordination for the coordination, cosim.plant.bullet_plant.Plant for the plant
(its inputs, the torques, and its outputs, the joint, foot and trunk values).  Imported
this way the adapters' functions are the ones benchmarks/mutation.py mutates; the built
FMUs are tests/test_coordination_fmu.py's and test_compliance_*'s."""

import contextlib
import importlib
import math
import random
import shutil
import sys
from pathlib import Path

import pytest

import lc_core
from lc_core import coordination as core_coordination
from lc_core.interface import LEGS

ROOT = Path(__file__).resolve().parents[1]
# the adapters' private module names and the sources' modules they stand for
CORE_SUBMODULES = ("controller", "coordination", "interface", "kinematics", "oscillator", "params", "trajectory")


def _import_adapter(model, module):
    """fmu_src.<model>.<module>, its private modules (_<model>_fmu_base, _<model>_lc_core) the
    sources' fmu_src.fmu_base and lc_core during its import; the entries of an FMU loaded
    earlier in this process are put back afterwards."""
    private = (f"_{model}_fmu_base", f"_{model}_lc_core")
    saved = {n: sys.modules.pop(n) for n in list(sys.modules)
             if n.split(".")[0] in private or n == f"fmu_src.{model}.{module}"}
    try:
        sys.modules[private[0]] = importlib.import_module("fmu_src.fmu_base")
        sys.modules[private[1]] = lc_core
        for sub in CORE_SUBMODULES:
            sys.modules[f"{private[1]}.{sub}"] = importlib.import_module(f"lc_core.{sub}")
        adapter = importlib.import_module(f"fmu_src.{model}.{module}")
    finally:
        for n in [n for n in sys.modules if n.split(".")[0] in private]:
            del sys.modules[n]
        sys.modules.update({n: m for n, m in saved.items() if n.split(".")[0] in private})
    assert Path(adapter.__file__).resolve().is_relative_to(ROOT / "fmu_src"), adapter.__file__
    return adapter


COORD = _import_adapter("Coordination", "coordination_fmu")


class Instance:
    """One instance of an adapter class: set/get by name."""

    def __init__(self, cls, variables, resources, name="x"):
        self.m = cls(instance_name=name, resources=str(resources))
        self.vr = {v.name: i for i, v in enumerate(variables)}
        self.m.setup_experiment(0.0, None, None)
        self.m.enter_initialization_mode()
        self.t = 0.0

    def set(self, **values):
        reals = {n: v for n, v in values.items() if not isinstance(v, bool) and not isinstance(v, int)}
        bools = {n: v for n, v in values.items() if isinstance(v, bool)}
        ints = {n: v for n, v in values.items() if isinstance(v, int) and not isinstance(v, bool)}
        if reals:
            self.m.set_real([self.vr[n] for n in reals], [float(v) for v in reals.values()])
        if bools:
            self.m.set_boolean([self.vr[n] for n in bools], list(bools.values()))
        if ints:
            self.m.set_integer([self.vr[n] for n in ints], list(ints.values()))

    def get(self, *names):
        return self.m.get_real([self.vr[n] for n in names])

    def init(self):
        self.m.exit_initialization_mode()

    def step(self, h):
        ok = self.m.do_step(self.t, h)
        if ok:
            self.t += h
        return ok

    def errors(self, since=0):
        return [m.msg for m in self.m.log_queue[since:] if int(m.status) >= 3]


# ------------------------------------------------------------------ the coordination
OUT_NAMES = [f"{leg}.{n}" for leg in LEGS for n in ("omega_mod", "chi_mod")]
ON = {"enabled": True, "beta": 0.7, "chi_swing": 3.0, "chi_touchdown": 5.0, "window_touchdown": 1.2,
      "omega_swing": 0.8, "chi_contra": 1.5}


def coordination(params=None, init=True):
    c = Instance(COORD.Coordination, COORD.VARIABLES, ROOT / "fmu_src")
    if params:
        c.set(**params)
    if init:
        c.init()
    return c


def reference(params, stance, phi):
    core = core_coordination.Coordination(params)
    core.set_inputs(stance, phi)
    omega, chi = core.outputs()
    return [v for leg in LEGS for v in (omega[leg], chi[leg])]


def random_inputs(rng):
    stance = [rng.random() < 0.6 for _ in LEGS]
    phi = [rng.uniform(0.0, 2 * math.pi) for _ in LEGS]
    return stance, phi


def set_inputs(c, stance, phi):
    c.set(**{f"{leg}.stance": bool(s) for leg, s in zip(LEGS, stance)},
          **{f"{leg}.phi": p for leg, p in zip(LEGS, phi)})


def test_coordination_variables_are_parameters_inputs_outputs_in_order():
    names = [v.name for v in COORD.VARIABLES]
    params = [p.name for p in core_coordination.PARAMETERS]
    assert names[:len(params)] == params
    assert names[len(params):len(params) + 8] == [f"{leg}.{n}" for leg in LEGS for n in ("stance", "phi")]
    assert names[-8:] == OUT_NAMES
    assert [v.variability for v in COORD.VARIABLES[:len(params)]] == [
        "fixed" if n == "beta" else "tunable" for n in params]


@pytest.mark.parametrize("params", [None, ON, {**ON, "enabled": False}, {**ON, "window_touchdown": 0.0}])
def test_coordination_outputs_are_the_cores_before_and_after_initialization(params):
    rng = random.Random(7)
    full = core_coordination.DEFAULTS | (params or {})
    before = coordination(params, init=False)
    assert before.get(*OUT_NAMES) == reference(full, None, None)        # the inputs' start values
    c = coordination(params)
    for _ in range(60):
        stance, phi = random_inputs(rng)
        set_inputs(c, stance, phi)
        assert c.get(*OUT_NAMES) == reference(full, stance, phi)
        assert [c.get(n)[0] for n in OUT_NAMES] == reference(full, stance, phi)    # one at a time
        assert c.step(0.001)
    set_inputs(before, stance, phi)
    assert before.get(*OUT_NAMES) == reference(full, stance, phi)


def test_rule_2_window_at_its_edges_through_the_adapter():
    """The hind leg in stance at phi = phi_AEP + s: the fore leg's chi_mod is chi_touchdown
    (1 - s / w) for s in [0, w), 0 from s = w on."""
    c = coordination(ON)
    aep = 2 * math.pi * (1 - ON["beta"])
    w = ON["window_touchdown"]
    for s, chi in ((0.0, 5.0), (w / 2, 2.5), (w, 0.0), (-0.01, 0.0)):
        set_inputs(c, [True] * 4, [2.0, 2.0, aep + s, 5.0])
        assert c.get("LF.chi_mod")[0] == pytest.approx(chi, abs=1e-12) and c.get("RF.chi_mod")[0] == 0.0


def test_tunable_parameters_change_the_outputs_and_bad_ones_are_refused():
    c = coordination(ON)
    stance, phi = [False, True, False, True], [1.0, 4.0, 1.0, 4.0]
    set_inputs(c, stance, phi)
    assert c.get(*OUT_NAMES) == reference(ON, stance, phi)
    c.set(chi_swing=7.0, omega_swing=-2.0)
    assert c.get(*OUT_NAMES) == reference({**ON, "chi_swing": 7.0, "omega_swing": -2.0}, stance, phi)
    c.set(enabled=False)
    assert c.get(*OUT_NAMES) == [0.0] * 8
    c.set(enabled=True)
    assert c.step(0.001)
    n0 = len(c.m.log_queue)
    c.set(chi_swing=500.0)                       # outside [0, 100]: refused, kept, next doStep fails
    errs = c.errors(n0)
    assert len(errs) == 1 and "setReal: parameter chi_swing = 500.0 is outside its range" in errs[0]
    assert errs[0].endswith("the previous value is kept")
    assert c.get(*OUT_NAMES) == reference({**ON, "chi_swing": 7.0, "omega_swing": -2.0}, stance, phi)
    assert not c.step(0.001)
    assert "invalid tunable parameter chi_swing" in c.errors(n0)[-1]
    assert c.step(0.001)                         # the problem was reported once
    n0 = len(c.m.log_queue)
    c.set(enabled=True, chi_swing=1.0)           # a Boolean and a Real, each by its own call
    assert c.errors(n0) == [] and c.step(0.001)
    c.set(beta=0.6)                              # fixed: the base refuses it after initialization
    assert c.get(*OUT_NAMES) == reference({**ON, "chi_swing": 1.0, "omega_swing": -2.0}, stance, phi)
    assert not c.step(0.001) and "beta" in c.errors(n0)[-1]
    for vr in (len(COORD.VARIABLES), len(COORD.VARIABLES) + 3, -1):  # bad value references go to the base too
        n0 = len(c.m.log_queue)
        c.m.set_real([vr], [1.0])
        assert not c.step(0.001) and c.errors(n0)[-1].endswith(f"discarded: invalid value reference {vr}")
    # a refused tunable parameter does not stop the others of the same call
    n0 = len(c.m.log_queue)
    c.m.set_real([c.vr["chi_swing"], c.vr["chi_contra"]], [-1.0, 2.5])
    assert len(c.errors(n0)) == 1 and c.get(*OUT_NAMES) == reference(
        {**ON, "chi_swing": 1.0, "omega_swing": -2.0, "chi_contra": 2.5}, stance, phi)


def test_inputs_set_after_initialization_go_to_the_base():
    c = coordination(ON)
    n0 = len(c.m.log_queue)
    c.set(**{"LF.phi": float("nan")})
    assert not c.step(0.001) and c.errors(n0)


def test_invalid_parameters_fail_the_initialization_and_the_outputs_say_so():
    c = coordination({"chi_touchdown": 200.0}, init=False)
    n0 = len(c.m.log_queue)
    assert c.get(*OUT_NAMES) == reference(None, None, None)          # the defaults' outputs
    assert any("outputs computed with the default parameters" in e and "chi_touchdown" in e
               for e in c.errors(n0))
    n1 = len(c.m.log_queue)
    c.init()
    assert any("chi_touchdown = 200.0 is outside its range" in e for e in c.errors(n1))
    ok = coordination({"chi_touchdown": 20.0}, init=False)
    n1 = len(ok.m.log_queue)
    ok.init()
    assert ok.errors(n1) == []


@pytest.mark.parametrize("h", [0.0, -0.001, float("nan"), float("inf")])
def test_a_step_size_that_is_not_positive_and_finite_is_refused(h):
    c = coordination(ON)
    n0 = len(c.m.log_queue)
    assert not c.step(h)
    assert any(f"communication step size {h!r} s is not > 0" in e for e in c.errors(n0))
    assert c.step(0.5)                          # any positive step: variable step size


def test_coordination_state_round_trip_rebuilds_the_core():
    c = coordination(ON)
    stance, phi = [True, False, False, True], [3.0, 0.5, 2.0, 5.5]
    set_inputs(c, stance, phi)
    out = c.get(*OUT_NAMES)
    state = c.m._get_fmu_state()
    c.set(chi_swing=9.0, chi_contra=4.0)
    set_inputs(c, [True] * 4, [1.0] * 4)
    assert c.get(*OUT_NAMES) != out
    c.m._set_fmu_state(state)
    assert c.get(*OUT_NAMES) == out == reference(ON, stance, phi)
    fresh = coordination()
    fresh.m._set_fmu_state(type(c.m)._fmu_state_from_bytes(type(c.m)._fmu_state_to_bytes(state)))
    assert fresh.get(*OUT_NAMES) == out


# ------------------------------------------------------------------ the plant
@pytest.fixture(scope="module")
def plant_adapter(tmp_path_factory):
    """The plant adapter with its resources laid out as the built FMU's (cosim/build/fmus.py:
    the bundled plant package, the URDF)."""
    from cosim.build import fmus

    res = tmp_path_factory.mktemp("plant_resources")
    for name, data in fmus.model("QuadrupedPlant").resources("_QuadrupedPlant").items():
        path = res / Path(name).relative_to("resources")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    adapter = _import_adapter("QuadrupedPlant", "quadruped_plant_fmu")
    sys.path.insert(0, str(res))          # as the loader puts the FMU's resources first on sys.path
    yield adapter, res
    sys.path.remove(str(res))
    for n in [n for n in sys.modules if n.split(".")[0] == adapter.PACKAGE]:
        del sys.modules[n]
    shutil.rmtree(res, ignore_errors=True)


def plant_outputs_reference(plant):
    """The adapter's OUTPUTS, in order, from cosim.plant.bullet_plant.Plant read directly."""
    legs = plant.read_inputs()
    world, hip, trunk = plant.feet_and_trunk()
    out = []
    for k, leg in enumerate(LEGS):
        out += list(legs[k]) + list(world[leg]) + list(hip[leg])
    return out + [*trunk.position, *trunk.rpy, *trunk.velocity, *trunk.angular_velocity]


@contextlib.contextmanager
def started(adapter, res):
    """(an initialized adapter instance at the default parameters, cosim.plant.bullet_plant.Plant placed
    as it places the robot: the default start pose, the lowest foot on the ground)."""
    from cosim.plant.bullet_plant import Plant
    from cosim.plant.sensor import SensorParams
    from cosim.robot import DEFAULT_URDF

    p = Instance(adapter.QuadrupedPlant, adapter.VARIABLES, res)
    p.init()
    ref = Plant(urdf=DEFAULT_URDF, comm_step=0.001, substeps=1, sensor=SensorParams())
    try:
        ref.reset({leg: adapter.THETA_DEFAULT for leg in LEGS}, base_height=None)
        yield p, ref
    finally:
        ref.close()


def torques(k):
    """A deterministic torque pattern [N.m] of step k, per leg and joint (LEGS order)."""
    return [[0.6 * math.sin(0.01 * k + i + j) for j in range(3)] for i in range(4)]


def test_plant_inputs_and_outputs_are_the_plants(plant_adapter):
    adapter, res = plant_adapter
    names = [v.name for v in adapter.OUTPUTS]
    with started(adapter, res) as (p, ref):
        assert p.get(*names) == plant_outputs_reference(ref)
        legs_part = [names[k] for k in adapter.LEG_PART]
        body_part = [names[k] for k in adapter.BODY_PART]
        some = [names[k] for k in (0, 5, 20, 48, 50, 59)]              # not consecutive
        for k in range(30):
            tau = torques(k)
            p.set(**{f"{leg}.tau[{j + 1}]": tau[i][j] for i, leg in enumerate(LEGS) for j in range(3)})
            assert p.step(0.001)
            ref.set_torques(tau)
            ref.step()
            expect = plant_outputs_reference(ref)
            got = dict(zip(names, expect))
            # every reader of get_real: all, the legs' part only, the body, scattered, one
            assert p.get(*legs_part) == [got[n] for n in legs_part]
            assert p.get(*names) == expect
            assert p.get(*body_part) == [got[n] for n in body_part]
            assert p.get(*some) == [got[n] for n in some]
            assert p.get(names[k]) == [got[names[k]]]
            assert p.get(names[-1 - k]) == [got[names[-1 - k]]]
        assert p.get("physics_step") == [0.001]


def test_plant_outputs_before_initialization_are_the_placed_robots(plant_adapter):
    from cosim.plant.bullet_plant import Plant
    from cosim.robot import DEFAULT_URDF

    adapter, res = plant_adapter
    names = [v.name for v in adapter.OUTPUTS]
    p = Instance(adapter.QuadrupedPlant, adapter.VARIABLES, res)
    p.set(substeps=4, comm_step=0.002)
    assert p.get("physics_step") == [0.0005]
    theta = (0.1, 2.3, 2.2)
    p.set(**{f"{leg}.theta_start[{j + 1}]": theta[j] for leg in LEGS for j in range(3)})
    ref = Plant(urdf=DEFAULT_URDF, comm_step=0.001, substeps=1)
    try:
        ref.reset({leg: theta for leg in LEGS}, base_height=None)
        assert p.get(*names) == plant_outputs_reference(ref)
        p.set(substeps=0)
        assert math.isnan(p.get("physics_step")[0])
    finally:
        ref.close()


def settled_reference(adapter, n):
    """cosim.plant.bullet_plant.Plant placed as the adapter places the robot by default and settled for n
    steps under the settling's PD hold law with its default gains and references."""
    from cosim.plant.bullet_plant import Plant
    from cosim.robot import DEFAULT_URDF

    ref = Plant(urdf=DEFAULT_URDF, comm_step=0.001, substeps=1)
    ref.reset({leg: adapter.THETA_DEFAULT for leg in LEGS}, base_height=None)
    kp, kd, th_ref = adapter.KP_DEFAULT, adapter.KD_DEFAULT, adapter.THETA_DEFAULT
    for _ in range(n):
        legs = ref.read_legs()
        ref.set_torques({leg: tuple(kp[j] * (th_ref[j] - legs[leg][0][j]) + kd[j] * (0.0 - legs[leg][1][j])
                                    for j in range(3)) for leg in LEGS})
        ref.step()
    return ref


def test_plant_outputs_in_initialization_mode_are_the_settled_robots(plant_adapter):
    """With settle > 0 the outputs read in Initialization Mode are the plant's after the
    settling; a second read and the exit step nothing more; a parameter changed prepares
    again (on a new physics world); an invalid one gives NaN outputs and a logged error, and
    the valid value read again prepares."""
    adapter, res = plant_adapter
    names = [v.name for v in adapter.OUTPUTS]
    p = Instance(adapter.QuadrupedPlant, adapter.VARIABLES, res)
    p.set(settle=0.2)
    ref = settled_reference(adapter, 200)
    try:
        expect = plant_outputs_reference(ref)
        assert p.get(*names) == expect
        plant = p.m.plant
        steps = plant.step = Counted(plant.step)
        assert p.get(*names) == expect and steps.n == 0
        p.set(**{"settle_Kp[1]": adapter.KP_DEFAULT[0]})             # the same value: nothing to do
        assert p.get(*names) == expect and steps.n == 0
        p.set(**{"settle_Kp[1]": 10.0})
        changed = p.get(*names)
        assert changed != expect and p.m.plant is not plant and steps.n == 0     # a new world settled
        p.set(**{"settle_Kp[1]": adapter.KP_DEFAULT[0]})
        assert p.get(*names) == expect
        n0 = len(p.m.log_queue)
        p.set(substeps=0)
        assert all(math.isnan(x) for x in p.get(*names))
        assert p.errors(n0) == ["initial outputs cannot be computed: parameter substeps = 0 must lie in [1, 1000]"]
        p.set(substeps=1)
        assert p.get(*names) == expect
        plant = p.m.plant
        steps = plant.step = Counted(plant.step)
        p.init()
        assert steps.n == 0 and p.m.plant is plant and p.get(*names) == expect
        assert p.step(0.001) and steps.n == 1                      # the inputs' start values: tau = 0
        ref.set_torques([[0.0] * 3 for _ in LEGS])
        ref.step()
        assert p.get(*names) == plant_outputs_reference(ref)
    finally:
        ref.close()


def test_plant_step_with_a_torque_beyond_the_limit_is_the_plants_clip(plant_adapter):
    """The inputs go to Plant.set_torques unchanged, leg by leg in LEGS order: a torque of
    1000 N.m on one joint only gives the plant's clipped step."""
    adapter, res = plant_adapter
    names = [v.name for v in adapter.OUTPUTS]
    with started(adapter, res) as (p, ref):
        tau = [[0.0] * 3 for _ in LEGS]
        tau[2][1] = 1000.0                                        # LH's knee
        p.set(**{"LH.tau[2]": 1000.0})
        for _ in range(5):
            assert p.step(0.001)
            ref.set_torques(tau)
            ref.step()
        assert p.get(*names) == plant_outputs_reference(ref)


def test_coordination_variable_rows_are_made_from_the_cores_parameters():
    """The rows the module builds at import (VARIABLES), made again by its functions; beta
    fixed, the rest tunable; the inputs' start values those of a fresh core."""
    params = core_coordination.PARAMETERS
    for i, p in enumerate(params):
        v = COORD._parameter_var(p)
        assert v == COORD.VARIABLES[i]
        assert (v.name, v.type, v.causality, v.variability, v.start, v.unit) == (
            p.name, p.kind, "parameter", "fixed" if p.name == "beta" else "tunable", p.start, p.unit)
        assert v.description == p.description
    for j, (leg, n) in enumerate((leg, n) for leg in LEGS for n in ("stance", "phi")):
        v = COORD._input_var(leg, n)
        assert v == COORD.VARIABLES[len(params) + j] and v.name == f"{leg}.{n}" and v.causality == "input"
        assert v.start == (True if n == "stance" else 2 * math.pi)
        assert v.type == ("Boolean" if n == "stance" else "Real") and leg in v.description
        assert v.unit == (None if n == "stance" else "rad")
        assert v.variability == ("discrete" if n == "stance" else "continuous")


class Counted:
    """A bound method of the plant, called through and counted."""

    def __init__(self, method):
        self.method, self.n = method, 0

    def __call__(self, *args, **kwargs):
        self.n += 1
        return self.method(*args, **kwargs)


def test_plant_reads_each_part_once_per_step_and_only_when_asked(plant_adapter):
    """The outputs are read from the physics once per change (step): the legs' part
    (read_inputs) for the legs' outputs, the feet and trunk (feet_and_trunk) only when one
    of them is asked; every reader gives the plant's values; physics_step is NaN without
    substeps, not an error."""
    adapter, res = plant_adapter
    names = [v.name for v in adapter.OUTPUTS]
    legs_part = [names[k] for k in adapter.LEG_PART]
    with started(adapter, res) as (p, ref):
        plant = p.m.plant
        legs = plant.read_inputs = Counted(plant.read_inputs)
        body = plant.feet_and_trunk = Counted(plant.feet_and_trunk)
        fast = type(p.m).fast_getters(p.m)
        first = adapter.FIRST_OUTPUT
        for k in range(3):
            p.set(**{"RF.tau[1]": 0.3 * k})
            assert p.step(0.001)
            ref.set_torques([[0.0] * 3, [0.3 * k, 0.0, 0.0], [0.0] * 3, [0.0] * 3])
            ref.step()
            expect = dict(zip(names, plant_outputs_reference(ref)))
            n_legs, n_body = legs.n, body.n
            assert p.get(*legs_part) == [expect[n] for n in legs_part]
            assert p.get(*legs_part[:3]) == [expect[n] for n in legs_part[:3]]
            assert (legs.n, body.n) == (n_legs + 1, n_body)
            some = [names[i] for i in (59, 2, 50, 7)]        # scattered, a body output first
            assert p.get(*some) == [expect[n] for n in some]
            assert (legs.n, body.n) == (n_legs + 1, n_body + 1)
            assert p.get(*names) == [expect[n] for n in names]
            assert (legs.n, body.n) == (n_legs + 1, n_body + 1)
        assert p.step(0.001)
        ref.set_torques([[0.0] * 3, [0.6, 0.0, 0.0], [0.0] * 3, [0.0] * 3])
        ref.step()
        expect = plant_outputs_reference(ref)
        assert [fast[first + i]() for i in reversed(range(len(names)))] == expect[::-1]
        assert fast[:first] == [None] * first
        assert p.m.time == pytest.approx(0.004, abs=1e-15)
    q = Instance(adapter.QuadrupedPlant, adapter.VARIABLES, res)
    q.set(substeps=0)
    n0 = len(q.m.log_queue)
    assert math.isnan(q.get("physics_step")[0]) and q.errors(n0) == []


def test_a_physics_failure_in_a_step_is_named(plant_adapter):
    adapter, res = plant_adapter
    with started(adapter, res) as (p, _):
        p.m.plant.close()                         # the PyBullet client gone
        n0 = len(p.m.log_queue)
        assert not p.step(0.001)
        assert any("the physics failed: error: " in e for e in p.errors(n0)), p.errors(n0)


def test_plant_push_inputs_and_payload_are_the_plants_perturbations(plant_adapter):
    """push.force (trunk frame, from push.trunk_frame), push.point and the payload parameters
    reach Plant.set_external_force and Plant.attach_payload as the native master applies them:
    the force over the steps it is set for, the payload from the first step at payload.time."""
    from cosim.plant.bullet_plant import Plant
    from cosim.plant.sensor import SensorParams
    from cosim.robot import DEFAULT_URDF

    adapter, res = plant_adapter
    names = [v.name for v in adapter.OUTPUTS]
    p = Instance(adapter.QuadrupedPlant, adapter.VARIABLES, res)
    p.set(**{"payload.mass": 0.4, "payload.time": 0.004, "payload.position[1]": 0.03,
             "payload.position[2]": -0.02, "payload.position[3]": 0.01})
    p.init()
    ref = Plant(urdf=DEFAULT_URDF, comm_step=0.001, substeps=1, sensor=SensorParams())
    try:
        ref.reset({leg: adapter.THETA_DEFAULT for leg in LEGS}, base_height=None)
        force, point = (3.0, -7.0, 2.0), (0.05, 0.01, -0.02)
        attached = False
        for k in range(10):
            t = k * 0.001
            pushed = 2 <= k < 6
            p.set(**{f"push.force[{j + 1}]": force[j] if pushed else 0.0 for j in range(3)},
                  **{f"push.point[{j + 1}]": point[j] for j in range(3)}, **{"push.trunk_frame": k % 2 == 0})
            assert p.step(0.001)
            ref.set_torques([[0.0] * 3 for _ in LEGS])
            ref.set_external_force(force if pushed else None, point, "trunk" if k % 2 == 0 else "world")
            if not attached and t >= 0.004:
                ref.attach_payload(0.4, (0.03, -0.02, 0.01))
                attached = True
            ref.step()
            assert p.get(*names) == plant_outputs_reference(ref), k
    finally:
        ref.close()
