"""QuadrupedPlantMuJoCo.fmu: the plant adapter on MuJoCo, built by `cosim build --plant
--engine mujoco`, validated and simulated by fmpy, and packed by the SSP masters for a
scenario with sim.engine = "mujoco": fmpy-ssp in native's Gauss-Seidel order gives the
native master's MuJoCo walk bit for bit."""

import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

ROOT = Path(__file__).resolve().parents[1]
DURATION = 2.0


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """LegController.fmu, Coordination.fmu and QuadrupedPlantMuJoCo.fmu, built by the command line."""
    out = tmp_path_factory.mktemp("mujoco_fmus")
    proc = subprocess.run([sys.executable, "-m", "cosim", "build", "--plant", "--engine", "mujoco",
                           "--coordination", "--out", str(out)], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert "QuadrupedPlantMuJoCo.fmu" in proc.stdout
    return out


def test_model_description_validates_and_names_its_engine(fmus):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    path = fmus / "QuadrupedPlantMuJoCo.fmu"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.coSimulation.modelIdentifier == "QuadrupedPlantMuJoCo"
    assert "MuJoCo" in md.description
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
    assert "binaries/linux64/QuadrupedPlantMuJoCo.so" in names
    assert any(n.endswith("_cosim/mujoco_plant.py") for n in names)
    # the adapter is QuadrupedPlant's, bundled beside the subclass (one source of truth)
    adapter = (ROOT / "fmu_src/QuadrupedPlant/quadruped_plant_fmu.py").read_bytes()
    with zipfile.ZipFile(path) as z:
        bundled = [z.read(n) for n in names if n.endswith("_quadruped_plant_fmu.py")]
    assert bundled == [adapter]


def test_one_second_in_fmpy_stands_on_mujoco(fmus):
    """Placed and settled in Initialization Mode under the PD hold law for 0.5 s: at the
    start time the robot stands on its four feet, whose forces carry its weight; then
    1 s of steps with zero torque (it sinks), every output finite."""
    import fmpy

    path = str(fmus / "QuadrupedPlantMuJoCo.fmu")
    legs = ("LF", "RF", "LH", "RH")
    out = fmpy.simulate_fmu(path, stop_time=1.0, start_values={"settle": 0.5},
                            output=["trunk.r[3]", *(f"{leg}.f_n" for leg in legs)])
    assert len(out) == 1001 and out["time"][-1] == pytest.approx(1.0)
    first = out[0]
    total = sum(first[f"{leg}.f_n"] for leg in legs)
    assert first["trunk.r[3]"] > 0.1 and all(first[f"{leg}.f_n"] > 0.0 for leg in legs)
    from cosim.plant.urdf import load_robot
    from cosim.robot import DEFAULT_URDF
    weight = 9.81 * load_robot(DEFAULT_URDF).total_mass
    assert total == pytest.approx(weight, rel=0.1)
    assert np.isfinite(out["trunk.r[3]"]).all()


def test_fmpy_ssp_in_native_order_is_the_native_mujoco_walk(fmus, tmp_path):
    from cosim.masters.native import run_walk
    from cosim.masters.ssp import pack, run_walk_ssp
    from cosim.scenario.model import Scenario

    sc = Scenario.load(None, [f"sim.duration={DURATION}", "sim.engine='mujoco'"])
    ssp = pack.build_ssp(tmp_path, sc, controller_fmu=fmus / "LegController.fmu",
                         plant_fmu=fmus / "QuadrupedPlantMuJoCo.fmu", coordinated=sc.coordinated,
                         coordination_fmu=fmus / "Coordination.fmu")
    with zipfile.ZipFile(ssp) as z:
        assert "resources/QuadrupedPlantMuJoCo.fmu" in z.namelist()
        assert b"resources/QuadrupedPlantMuJoCo.fmu" in z.read("SystemStructure.ssd")
    a = run_walk(sc, fmu_path=fmus / "LegController.fmu", coordination_fmu=fmus / "Coordination.fmu")
    b = run_walk_ssp(sc, "fmpy-ssp", coupling="gauss-seidel", ssp_path=ssp)
    assert not a.summary["fell"] and len(a.records) == len(b.records) == round(DURATION / sc.sim.output_interval) + 1
    assert a.records["x"][-1] > a.records["x"][0]          # it walks
    for name in a.records.dtype.names:
        assert np.array_equal(a.records[name], b.records[name]), name


def test_cli_coupling_is_an_ssp_masters_option(tmp_path, capsys):
    from cosim.cli import main

    assert main(["walk", "--coupling", "gauss-seidel", "--duration", "0.1", "--out", str(tmp_path / "w"),
                 "--quiet"]) == 3
    assert "--coupling gauss-seidel is an SSP master's" in capsys.readouterr().err


def test_runs_without_pybullet(fmus):
    """The loader requires mujoco and numpy only, and that is all the FMU imports: in an
    interpreter where pybullet does not import it simulates (with a payload attached), and
    the PyBullet plant there names the missing package."""
    code = ("import sys; sys.modules['pybullet'] = sys.modules['pybullet_data'] = None\n"
            "import fmpy\n"
            f"r = fmpy.simulate_fmu({str(fmus / 'QuadrupedPlantMuJoCo.fmu')!r}, stop_time=0.1, "
            "start_values={'settle': 0.2, 'payload.mass': 0.5, 'payload.time': 0.05}, output=['LF.f_n'])\n"
            "assert len(r) == 101 and r['LF.f_n'][0] > 0.0, r[:3]\n"
            "from cosim.plant.bullet_plant import Plant\nfrom cosim.robot import DEFAULT_URDF\n"
            "try:\n    Plant(DEFAULT_URDF)\nexcept RuntimeError as e:\n    print(e)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert "needs the pybullet package" in proc.stdout
    assert "pybullet build time" not in proc.stdout + proc.stderr
