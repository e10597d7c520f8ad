"""The plant: the quadruped's physics, the foot force sensor, the terrain and the perturbations.

Exactly what QuadrupedPlant.fmu bundles (every module of this folder, under a private
package name), so it imports nothing else of cosim. `Plant` is the PyBullet plant
(bullet_plant); the sensor and terrain modules import without pybullet.
"""

import importlib

_LAZY = {"Plant": "bullet_plant", "TrunkState": "bullet_plant", "ForceSensor": "sensor",
         "SensorParams": "sensor", "RobotSpec": "urdf", "load_robot": "urdf"}


def __getattr__(name: str) -> object:
    """The public names, imported on first use (the sensor and the terrain without pybullet)."""
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = sorted(_LAZY)
