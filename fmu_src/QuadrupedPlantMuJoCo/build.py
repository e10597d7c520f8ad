"""How QuadrupedPlantMuJoCo.fmu is built (cosim/build/fmus.py reads FMUS): the thin adapter
quadruped_plant_mujoco_fmu.py over QuadrupedPlant's (fmu_src/QuadrupedPlant/quadruped_plant_fmu.py,
bundled beside it), with QuadrupedPlant.fmu's resources (its build.py's: every module of the
project's plant, cosim/plant/, as the package <prefix>_cosim, and urdf/quadruped.urdf); its
loader does not pool instances (each holds its own MuJoCo model and data)."""

import importlib.util

from cosim import paths
from cosim.build.fmus import Fmu

PLANT_FOLDER = paths.FMU_SRC / "QuadrupedPlant"
ADAPTER = PLANT_FOLDER / "quadruped_plant_fmu.py"


def _plant_build():
    """fmu_src/QuadrupedPlant/build.py, read for its resources (one list of bundled files)."""
    spec = importlib.util.spec_from_file_location("cosim.build._models.QuadrupedPlant_files",
                                                  PLANT_FOLDER / "build.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_plant = _plant_build()
FMUS = [Fmu("quadruped_plant_mujoco_fmu.py", modules=(ADAPTER,), pool=False, resources=_plant.resources,
            sources=(*_plant.MODULES, _plant.URDF, PLANT_FOLDER / "build.py"))]
