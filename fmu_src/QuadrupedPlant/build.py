"""How QuadrupedPlant.fmu is built (cosim/build/fmus.py reads FMUS): the adapter
quadruped_plant_fmu.py, with every module of the project's plant (cosim/plant/) bundled as
the package <prefix>_cosim and urdf/quadruped.urdf in its resources; its loader does not
pool instances (each holds a PyBullet client, released at fmi2FreeInstance)."""

from cosim import paths
from cosim.build.fmus import Fmu

PLANT_DIR = paths.PACKAGE / "plant"
MODULES = tuple(sorted(PLANT_DIR.glob("*.py")))
URDF = paths.DEFAULT_URDF                    # -> resources/urdf/quadruped.urdf


def resources(prefix) -> dict:
    """The plant's bundled files: {archive name: bytes}."""
    package = f"resources/{prefix}_cosim"
    files = {f"{package}/{path.name}": path.read_bytes() for path in MODULES}
    files["resources/urdf/quadruped.urdf"] = URDF.read_bytes()
    return files


FMUS = [Fmu("quadruped_plant_fmu.py", pool=False, resources=resources, sources=(*MODULES, URDF))]
