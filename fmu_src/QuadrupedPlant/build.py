"""How QuadrupedPlant.fmu is built (cosim/build/fmus.py reads FMUS): the adapter
quadruped_plant_fmu.py, with the project's plant (cosim/plant.py, sensor.py, robot.py and
paths.py) bundled as the package <prefix>_cosim and urdf/quadruped.urdf in its resources;
its loader does not pool instances (each holds a PyBullet client, released at
fmi2FreeInstance)."""

from cosim import paths
from cosim.build.fmus import Fmu

MODULES = tuple(paths.PACKAGE / n for n in ("plant.py", "sensor.py", "robot.py", "paths.py", "terrain.py",
                                            "plant_perturbations.py"))
URDF = paths.DEFAULT_URDF                    # -> resources/urdf/quadruped.urdf


def resources(prefix) -> dict:
    """The plant's bundled files: {archive name: bytes}."""
    package = f"resources/{prefix}_cosim"
    files = {f"{package}/__init__.py": b'"""cosim/plant.py, sensor.py, robot.py and paths.py of quadruped-lc-cosim, '
                                       b'bundled in QuadrupedPlant.fmu under a private name."""\n'}
    for path in MODULES:
        files[f"{package}/{path.name}"] = path.read_bytes()
    files["resources/urdf/quadruped.urdf"] = URDF.read_bytes()
    return files


FMUS = [Fmu("quadruped_plant_fmu.py", pool=False, resources=resources, sources=(*MODULES, URDF))]
