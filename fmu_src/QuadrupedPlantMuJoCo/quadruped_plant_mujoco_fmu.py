"""QuadrupedPlantMuJoCo: the quadruped on MuJoCo as an FMI 2.0 co-simulation FMU.

The model is QuadrupedPlant's adapter (fmu_src/QuadrupedPlant/quadruped_plant_fmu.py,
bundled beside this module as <prefix>_quadruped_plant_fmu) with the engine "mujoco": the
same variables, preparation (placement and settling), step, checks and FMU state, over the
bundled cosim.plant.mujoco_plant.MujocoPlant instead of PyBullet's Plant.  Only the names
are this FMU's own (its modelIdentifier, its private prefix _QuadrupedPlantMuJoCo_<hash>):
its FMU states are refused by QuadrupedPlant and vice versa.

Requirements: mujoco and numpy in the interpreter that runs the FMU; without them
fmi2Instantiate fails with a message saying so.
"""

import importlib

# the PyBullet plant's adapter, bundled beside this module (this one is
# <prefix>_quadruped_plant_mujoco_fmu; pythonfmu puts resources/ on sys.path, and the build
# stages the same layout)
_adapter = importlib.import_module(__name__[:-len("_quadruped_plant_mujoco_fmu")] + "_quadruped_plant_fmu")
# pythonfmu 0.7's binary executes this file again at every fmi2Instantiate and then releases
# a reference to its namespace that it never took: each execution keeps one reference to
# balance it (as fmu_src/LegController/leg_controller3_fmu.py does, which says why)
_adapter.__dict__.setdefault("_pythonfmu_namespace_refs", []).append(globals())


class QuadrupedPlantMuJoCo(_adapter.QuadrupedPlant):
    """The plant of QuadrupedPlantMuJoCo.fmu: QuadrupedPlant's adapter on MuJoCo."""
    MODEL_NAME = "QuadrupedPlantMuJoCo"
    ENGINE = "mujoco"
    description = ("MuJoCo plant of the emergent-gait quadruped (urdf/quadruped.urdf, bundled, loaded with "
                   "mjSpec): joint torques in; foot forces (sensor model), joint states in the leg controller's "
                   "convention, feet and trunk out. Needs the Python packages mujoco and numpy in the interpreter "
                   "that runs it (the host's Python, or in a host without Python the environment that built the FMU)")
