"""The physics engines a plant can run on: the scenario's sim.engine and `cosim walk --engine`.

    plant_class("mujoco")(urdf, comm_step=1e-3, terrain=...)     # mujoco_plant.MujocoPlant

pybullet: cosim.plant.bullet_plant.Plant (the default, every published figure); mujoco:
cosim.plant.mujoco_plant.MujocoPlant (the same robot, terrain, sensor and interface; its
contact options and what differs: docs/mujoco.md).  The engines' modules are imported
only when chosen.
"""

ENGINES = ("pybullet", "mujoco")


def plant_class(engine: str) -> type:
    """The plant class of an engine name (one of ENGINES); a ValueError names a bad one."""
    if engine == "pybullet":
        from .bullet_plant import Plant
        return Plant
    if engine == "mujoco":
        from .mujoco_plant import MujocoPlant
        return MujocoPlant
    raise ValueError(f"unknown physics engine {engine!r}: expected one of {', '.join(ENGINES)}")
