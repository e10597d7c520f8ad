"""Terrain, pushes, payload, stalls and the timed baseline: real PyBullet, real walks."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from cosim.analysis import recovery
from cosim.masters.native import run_walk
from cosim.plant import terrain
from cosim.plant.bullet_plant import Plant
from cosim.robot import DEFAULT_URDF, load_robot
from cosim.scenario.model import Scenario, ScenarioError
from lc_core import kinematics
from lc_core.interface import LEGS

ROOT = Path(__file__).resolve().parents[1]
ROBOT = load_robot()


def kind(name, **values):
    """A full terrain mapping of the default scenario's values with `name` and values set."""
    sc = Scenario.load(None, [f'terrain.kind="{name}"', *(f"terrain.{k}={v!r}" if not isinstance(v, str)
                                                           else f'terrain.{k}="{v}"' for k, v in values.items())])
    import dataclasses
    return dataclasses.asdict(sc.terrain)


def ray_height(client, x, y=0.0):
    return p.rayTest([x, y, 2.0], [x, y, -1.0], physicsClientId=client)[0][3][2]


def standing_pose():
    sc = Scenario.load(None, [])
    out = {}
    for leg in LEGS:
        rc, _, _ = kinematics.clamp_to_workspace(sc.start_foot(leg), (0.0, 0.0), *ROBOT.l)
        out[leg] = kinematics.inverse(rc, (0.0, 0.0), *ROBOT.l)[0]
    return out


# ------------------------------------------------------------------ the ground's shape
def test_steps_and_stairs_are_where_ground_height_says():
    cases = [kind("step", height=0.02, position=0.5), kind("step", height=0.02, position=0.5, direction="down"),
             kind("stairs", rise=0.015, run=0.2, count=3, position=0.4),
             kind("stairs", rise=0.015, run=0.2, count=3, position=0.4, direction="down")]
    for t in cases:
        with Plant(DEFAULT_URDF, terrain=t) as plant:
            for x in (-0.3, 0.0, 0.39, 0.45, 0.55, 0.65, 0.85, 1.5, 3.0):
                # beside the robot (it hangs at x = y = 0 until reset): the boxes span y = +-5 m
                assert ray_height(plant.client, x, 2.0) == pytest.approx(terrain.ground_height(t, x), abs=1e-6), (t, x)
    assert terrain.start_height(cases[1]) == 0.02 and terrain.start_height(cases[3]) == pytest.approx(0.045)


def test_rough_ground_is_seeded_and_within_its_range():
    t = kind("rough", height_range=0.01, cell=0.05, length=1.0, position=0.5, seed=7)
    rows = terrain.rough_heights(t)
    assert rows == terrain.rough_heights(t) != terrain.rough_heights({**t, "seed": 8})
    assert len(rows) == 21 and 0.0 <= min(map(min, rows)) and max(map(max, rows)) <= 0.01
    with Plant(DEFAULT_URDF, terrain=t) as plant:
        for i in (5, 10, 19):                      # at inner vertices: the grid's heights
            assert ray_height(plant.client, 0.5 + i * 0.05, 0.0) == pytest.approx(rows[i][len(rows[0]) // 2], abs=1e-5)
        assert ray_height(plant.client, 0.2) == pytest.approx(0.0, abs=1e-9)   # before the patch: the plane


def test_a_heightfield_from_csv_and_png(tmp_path):
    import imageio.v2 as imageio
    grid = [[0.0, 0.01, 0.02], [0.03, 0.04, 0.05], [0.0, 0.0, 0.0], [0.02, 0.02, 0.02]]
    (tmp_path / "h.csv").write_text("\n".join(",".join(str(v * 100) for v in r) for r in grid))
    assert terrain.heights_from_file(tmp_path / "h.csv", 0.01) == pytest.approx(np.array(grid))
    img = (np.array(grid) / 0.05 * 255).round().astype(np.uint8)
    imageio.imwrite(tmp_path / "h.png", img)
    got = np.array(terrain.heights_from_file(tmp_path / "h.png", 0.05))
    assert got == pytest.approx(np.array(grid), abs=0.05 / 255)
    t = kind("heightfield", file=str(tmp_path / "h.csv"), scale=0.01, cell=0.1, position=1.0)
    with Plant(DEFAULT_URDF, terrain=t) as plant:
        assert ray_height(plant.client, 1.1, 0.0) == pytest.approx(0.04, abs=1e-6)     # row 1, middle column
        assert ray_height(plant.client, 1.25, 0.0) == pytest.approx(0.01, abs=1e-6)    # between rows 2 and 3


def test_a_slope_tilts_gravity():
    g = terrain.gravity(kind("slope", angle_deg=5.0))
    assert g == pytest.approx((-9.81 * math.sin(math.radians(5)), 0.0, -9.81 * math.cos(math.radians(5))))
    assert terrain.gravity(kind("slope", angle_deg=5.0, direction="down"))[0] > 0
    assert terrain.gravity(kind("flat")) == (0.0, 0.0, -9.81)


def test_a_foot_on_any_terrain_body_is_sensed():
    """On a platform (a step down ahead: the robot starts on the box) every foot reads its
    load: the sensor sums contacts with every terrain body, not only the plane."""
    t = kind("step", height=0.03, position=0.5, direction="down")
    with Plant(DEFAULT_URDF, terrain=t) as plant:
        pose = standing_pose()
        plant.reset(pose)
        hold = {leg: pose[leg] for leg in LEGS}
        for _ in range(400):
            q = plant.read_legs()
            plant.set_torques({leg: tuple(20.0 * (a - b) - 0.1 * w for a, b, w in zip(hold[leg], q[leg][0], q[leg][1]))
                               for leg in LEGS})
            plant.step()
        f = plant.foot_forces()
        assert all(f[leg] > 5.0 for leg in LEGS), f
        assert sum(f.values()) == pytest.approx(ROBOT.weight, rel=0.1)
        assert plant.trunk()[0][2] > 0.03 + 0.08              # standing on the box


# ------------------------------------------------------------------ pushes and payload
def test_a_push_moves_the_trunk_its_way_and_is_reported():
    base = run_walk(Scenario.load(None, ["sim.duration=12"]), backend="direct")
    push = run_walk(Scenario.load(None, ["sim.duration=12", "push=[{time = 10, duration = 0.1, force = [0, 30, 0]}]"]),
                    backend="direct")
    t = base.records["time"]
    before, during = np.searchsorted(t, 9.99), np.searchsorted(t, 10.08)
    assert push.records["y"][before] == base.records["y"][before]             # nothing before the push
    assert push.records["y"][during] - base.records["y"][during] > 0.002      # pushed to +y (left)
    (entry,) = push.summary["pushes"]
    assert entry["impulse_Ns"] == pytest.approx(3.0) and entry["pattern_before"] == "diagonal-sequence walk"
    assert base.summary["pushes"] == []


def test_a_push_in_the_trunk_frame_turns_with_the_trunk():
    with Plant(DEFAULT_URDF) as plant:
        plant.reset(standing_pose())
        yaw = math.radians(90)
        pos, _ = p.getBasePositionAndOrientation(plant.robot, physicsClientId=plant.client)
        p.resetBasePositionAndOrientation(plant.robot, [pos[0], pos[1], 0.5], p.getQuaternionFromEuler([0, 0, yaw]),
                                          physicsClientId=plant.client)
        p.setGravity(0, 0, 0, physicsClientId=plant.client)
        plant.set_external_force((10.0, 0.0, 0.0), frame="trunk")
        for _ in range(50):
            plant.step()
        v = p.getBaseVelocity(plant.robot, physicsClientId=plant.client)[0]
        assert v[1] > 0.05 and abs(v[0]) < 0.01 * v[1]         # the trunk's +x is the world's +y
        with pytest.raises(ValueError, match="frame"):
            plant.set_external_force((1.0, 0.0, 0.0), frame="hip")
        with pytest.raises(ValueError, match="finite"):
            plant.set_external_force((math.nan, 0.0, 0.0))


def test_a_payload_adds_its_weight_to_the_feet():
    with Plant(DEFAULT_URDF) as plant:
        pose = standing_pose()
        plant.reset(pose)
        plant.attach_payload(1.0, (0.0, 0.0, 0.05))
        for _ in range(600):
            q = plant.read_legs()
            plant.set_torques({leg: tuple(30.0 * (a - b) - 0.1 * w for a, b, w in zip(pose[leg], q[leg][0], q[leg][1]))
                               for leg in LEGS})
            plant.step()
        assert sum(plant.foot_forces().values()) == pytest.approx(ROBOT.weight + 9.81, rel=0.05)
        with pytest.raises(ValueError, match="mass"):
            plant.attach_payload(0.0)


# ------------------------------------------------------------------ stall, fall, errors
def test_a_walk_whose_legs_never_unload_stalls_with_exit_code_4(tmp_path):
    """chi_hat = 1 mN: no stance ever unloads below it, every leg stands at the end of its
    stance, nothing moves: the stall watch ends the walk with its own status and exit code."""
    r = subprocess.run([sys.executable, "-m", "cosim", "walk", "--duration", "8", "--backend", "direct", "--quiet",
                        "--set", "chi_hat=0.001", "--set", "stall.window_s=2", "--out", str(tmp_path / "w")],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 4, r.stdout + r.stderr
    import json
    s = json.loads((tmp_path / "w" / "summary.json").read_text())
    assert s["stalled"] and s["status"].startswith("stalled at t = ") and not s["fell"]
    assert s["duration_s"] < 8.0


@pytest.mark.parametrize("override, word", [
    ('terrain.kind="moon"', "terrain.kind"),
    ('terrain.kind="heightfield"', "terrain.file"),
    ('terrain.kind="step"', "terrain.height"),
    ("terrain.friction=0", "terrain.friction"),
    ("push=[{time = 1, duration = 0.1, force = [0, 20]}]", "push.1.force"),
    ('push=[{time = 1, duration = 0.1, force = [0, 20, 0], frame = "hip"}]', "push.1.frame"),
    ("push=[{time = 1, duration = 0.1, force = [0, 20, 0], colour = 1}]", "push.1.colour"),
    ("payload.mass=-1", "payload.mass"),
    ("stall.window_s=-1", "stall.window_s"),
])
def test_bad_terrain_and_perturbation_values_are_named(override, word):
    with pytest.raises(ScenarioError, match=word.replace(".", r"\.")):
        Scenario.load(None, [override])


def test_every_bad_value_is_reported_at_once(tmp_path):
    with pytest.raises(ScenarioError) as e:
        Scenario.load(None, ['terrain.kind="heightfield"', f'terrain.file="{tmp_path / "none.csv"}"',
                             "payload.mass=-1", "push=[{time = -1, duration = 0.1, force = [0, 1, 0]}]"])
    assert len(e.value.problems) == 3 and "no such file" in str(e.value)


def test_a_walk_with_terrain_a_push_and_a_payload_is_the_same_in_native_and_fmpy_ssp():
    """QuadrupedPlant.fmu takes the terrain and the payload as parameters (the SSV) and the
    push as inputs (set by fmpy-ssp from the scenario's schedule): in native's coupling order
    the records and transitions are those of the native master, bit for bit."""
    from cosim.masters.ssp import run_walk_ssp
    sc = Scenario.load(None, ["sim.duration=5", 'terrain.kind="step"', "terrain.height=0.01", "terrain.position=0.2",
                              "push=[{time = 3, duration = 0.1, force = [0, 20, 0]}]", "payload.mass=0.3",
                              "payload.time=1", "adaptation.weight_threshold=false"])
    native = run_walk(sc)
    ssp = run_walk_ssp(sc, "fmpy-ssp", coupling="gauss-seidel")
    assert native.summary["status"] == ssp.summary["status"] == "ok"
    for name in native.records.dtype.names:
        assert np.array_equal(native.records[name], ssp.records[name]), name
    assert native.transitions == ssp.transitions
    flat = run_walk(Scenario.load(None, ["sim.duration=5"]))
    assert not np.array_equal(native.records["y"], flat.records["y"])      # the perturbations did act


def test_the_ssp_masters_refuse_what_only_the_native_master_does(tmp_path):
    from cosim.masters.ssp import run_walk_ssp
    (tmp_path / "h.csv").write_text("0,0\n0,0\n")
    cases = [("fmpy-ssp", ["ablation.timed_transitions=true"], "ablation"),
             ("fmpy-ssp", ['terrain.kind="heightfield"', f'terrain.file="{tmp_path / "h.csv"}"'], "heightfield"),
             ("libcosim", ["push=[{time = 1, duration = 0.1, force = [0, 20, 0]}]"], "libcosim")]
    for master, overrides, word in cases:
        with pytest.raises(ScenarioError, match=f"{word}.*needs --master native"):
            run_walk_ssp(Scenario.load(None, overrides), master=master)


# ------------------------------------------------------------------ the timed baseline
def test_the_timed_baseline_switches_at_the_ends_of_the_phases():
    """The ablation: every lift-off at phi = 2 pi and every touchdown at phi = phi_AEP, the
    phase held there (f_n is not what ended them)."""
    res = run_walk(Scenario.load(None, ["sim.duration=8", "ablation.timed_transitions=true"]), backend="direct")
    s = res.summary
    assert s["status"] == "ok" and "ablation" in s["verdict"]
    for leg in LEGS:
        assert s["legs"][leg]["liftoff_trigger"]["load_at_phase_end"] == 1.0
        assert s["legs"][leg]["touchdown_trigger"]["load_at_phase_end"] == 1.0
    default = run_walk(Scenario.load(None, ["sim.duration=8"]), backend="direct")
    assert default.transitions != res.transitions


# ------------------------------------------------------------------ the relock count
def _walk(offsets_by_cycle, cycle=1.0):
    """Touchdowns of a walk whose cycle k has the offsets offsets_by_cycle[k] (RF, LH, RH vs LF)."""
    tr = []
    for k, offs in enumerate(offsets_by_cycle):
        for leg, o in zip(LEGS, (0.0, *offs)):
            tr.append(((k + o) * cycle, leg, "touchdown"))
    return sorted(tr)


def test_cycles_to_relock_counts_the_cycles_until_a_locked_window():
    ds, scrambled = (0.5, 0.25, 0.75), [(0.1, 0.9, 0.4), (0.7, 0.2, 0.05), (0.3, 0.6, 0.9)]
    tr = _walk([ds] * 10 + scrambled + [ds] * 10)
    assert recovery.pattern_before(tr, 10.0) == "diagonal-sequence walk"
    k, after = recovery.cycles_to_relock(tr, 10.0)
    assert after == "diagonal-sequence walk" and k == 3
    k, after = recovery.cycles_to_relock(_walk([ds] * 10 + scrambled + [(0.5, 0.5, 0.0)] * 10), 10.0)
    assert after == "trot" and k == 3
    assert recovery.cycles_to_relock(_walk([ds] * 10 + scrambled * 4), 10.0) == (None, None)


@pytest.mark.parametrize("overrides, word", [(["chi_hat=1500"], "must stay below"),
                                             (["adaptation.load_threshold=true"], "exclude each other")])
def test_the_timed_baseline_refuses_what_it_cannot_time(overrides, word):
    with pytest.raises(ScenarioError, match=word):
        run_walk(Scenario.load(None, ["sim.duration=0.1", "ablation.timed_transitions=true", *overrides]),
                 backend="direct")
