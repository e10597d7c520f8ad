"""The ground the robot walks on: flat, a slope, a step, stairs, rough ground, a heightfield.

    bodies, gravity = build(client, terrain)      # static PyBullet bodies + the gravity vector
    z = start_height(terrain)                       # the ground's height under the start (x = 0)

`terrain` is a mapping of the scenario's [terrain] values (cosim.scenario.model.Terrain, or the
plant FMU's parameters), all SI; the robot starts at x = y = 0 heading +x.  A slope tilts the
gravity, the others add static bodies with the ground's friction (the kinds and their values:
docs/robustness.md, "Disturbances as scenario values").
"""

from __future__ import annotations

import math
import random
from collections.abc import Mapping
from pathlib import Path
from typing import Any

KINDS = ("flat", "slope", "step", "stairs", "rough", "heightfield")
DIRECTIONS = ("up", "down")
GRAVITY = 9.81          # m/s^2
GROUND_FRICTION = 1.0   # lateral friction of the ground (PyBullet multiplies it with the foot pad's)
# The scenario's [terrain] defaults (cosim/scenario/default_scenario.toml) and the plant FMU's start values
DEFAULTS = {"kind": "flat", "friction": GROUND_FRICTION, "direction": "up", "angle_deg": 0.0, "position": 1.0,
            "height": 0.0, "rise": 0.0, "run": 0.3, "count": 0, "cell": 0.05, "height_range": 0.0, "length": 3.0,
            "seed": 0, "file": "", "scale": 1.0}
FLAT = DEFAULTS
# QuadrupedPlant.fmu's terrain parameters (terrain.<name>; the slope's angle is terrain.angle in rad)
FMU_KINDS = KINDS[:-1]          # a heightfield from a file: the native master only
FMU_REALS = (("friction", "1", "Ground friction (PyBullet multiplies it with the foot pad's)"),
             ("position", "m", "Where a step, stairs or rough ground begin, ahead of the start (x)"),
             ("height", "m", "Step height (terrain.kind 2)"),
             ("rise", "m", "Stairs: rise of each step (terrain.kind 3)"),
             ("run", "m", "Stairs: run of each step (terrain.kind 3)"),
             ("cell", "m", "Rough ground: cell size (terrain.kind 4)"),
             ("height_range", "m", "Rough ground: vertex heights uniform in [0, height_range] (terrain.kind 4)"),
             ("length", "m", "Rough ground: length of the patch along x (terrain.kind 4)"))
FMU_INTEGERS = (("count", "Stairs: number of steps (terrain.kind 3)"),
                ("seed", "Rough ground: random seed (terrain.kind 4)"))
FAR = 50.0              # m, how far a step's or a landing's box reaches (the walk never gets there)
HALF_WIDTH = 5.0        # m, half the width of the boxes (y)
HEIGHTFIELD_WIDTH = 3.0  # m, width (y) of a rough patch


class TerrainError(ValueError):
    """A terrain value that cannot be built (a heightfield file missing or malformed)."""


def gravity(terrain: Mapping[str, Any]) -> tuple[float, float, float]:
    """The gravity vector [m/s^2]: tilted about y for a slope, else straight down."""
    if terrain["kind"] != "slope":
        return (0.0, 0.0, -GRAVITY)
    a = math.radians(terrain["angle_deg"]) * (1.0 if terrain["direction"] == "up" else -1.0)
    return (-GRAVITY * math.sin(a), 0.0, -GRAVITY * math.cos(a))


def start_height(terrain: Mapping[str, Any]) -> float:
    """The ground's height [m] under the robot's start (x = 0): a step or stairs down start
    on their top (a rough patch or a heightfield begins ahead, at position > 0)."""
    return ground_height(terrain, 0.0)


def ground_height(terrain: Mapping[str, Any], x: float) -> float:
    """The height [m] of the steps' and stairs' boxes under x (0 elsewhere: the plane, a
    slope's plane, and a rough patch's base), for the fall test's trunk height."""
    kind, up = terrain["kind"], terrain.get("direction", "up") == "up"
    pos = terrain.get("position", 0.0)
    if kind == "step":
        return float(terrain["height"]) if (x >= pos) == up else 0.0
    if kind == "stairs":
        n, rise, run = int(terrain["count"]), float(terrain["rise"]), float(terrain["run"])
        passed = 0 if x < pos else min(n, int((x - pos) // run) + 1)
        return rise * (passed if up else n - passed)
    return 0.0


def heights_from_file(path: str | Path, scale: float) -> list[list[float]]:
    """The height grid [m] of a CSV or PNG file: a list of rows (along x) of floats."""
    path = Path(path)
    if not path.is_file():
        raise TerrainError(f"terrain.file {path}: no such file")
    if path.suffix.lower() == ".csv":
        try:
            rows = [[float(v) * scale for v in line.replace(";", ",").split(",") if v.strip()]
                    for line in path.read_text().splitlines() if line.strip() and not line.startswith("#")]
        except ValueError as e:
            raise TerrainError(f"terrain.file {path}: not a grid of numbers: {e}") from None
    elif path.suffix.lower() == ".png":
        import imageio.v2 as imageio  # imageio: only for PNG heightfields (not in the plant FMU)
        import numpy as np
        img = np.asarray(imageio.imread(path), dtype=float)
        if img.ndim == 3:
            img = img[..., :3].mean(axis=2)
        top = 65535.0 if img.max() > 255 else 255.0
        rows = (img / top * scale).tolist()
    else:
        raise TerrainError(f"terrain.file {path}: expected a .csv or .png file")
    if len(rows) < 2 or len({len(r) for r in rows}) != 1 or len(rows[0]) < 2:
        raise TerrainError(f"terrain.file {path}: needs a rectangular grid of at least 2 x 2 heights")
    if not all(math.isfinite(v) for r in rows for v in r):
        raise TerrainError(f"terrain.file {path}: a height is not finite")
    return rows


def rough_heights(terrain: Mapping[str, Any]) -> list[list[float]]:
    """The rough patch's grid: rows along x over `length`, columns across HEIGHTFIELD_WIDTH,
    vertex heights uniform in [0, height_range] from `seed`."""
    cell = terrain["cell"]
    nx = max(2, int(round(terrain["length"] / cell)) + 1)
    ny = max(2, int(round(HEIGHTFIELD_WIDTH / cell)) + 1)
    rng = random.Random(int(terrain["seed"]))
    hr = terrain["height_range"]
    return [[rng.uniform(0.0, hr) for _ in range(ny)] for _ in range(nx)]


def _box(p: Any, client: int, x0: float, x1: float, z_top: float) -> int:
    half = [(x1 - x0) / 2.0, HALF_WIDTH, z_top / 2.0]
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.55, 0.5, 0.45, 1.0],
                              physicsClientId=client)
    return p.createMultiBody(0.0, col, vis, [(x0 + x1) / 2.0, 0.0, z_top / 2.0], physicsClientId=client)


def _heightfield(p: Any, client: int, rows: list[list[float]], cell: float, x0: float) -> int:
    """A static heightfield whose first row lies at x = x0, centred on y = 0, its heights
    absolute (PyBullet centres the shape on its AABB: the body sits at the mid height)."""
    nx, ny = len(rows), len(rows[0])
    data = [rows[i][j] for j in range(ny) for i in range(nx)]      # PyBullet: index i + j * rows
    col = p.createCollisionShape(p.GEOM_HEIGHTFIELD, meshScale=[cell, cell, 1.0], heightfieldData=data,
                                 numHeightfieldRows=nx, numHeightfieldColumns=ny, physicsClientId=client)
    z = (min(data) + max(data)) / 2.0
    body = p.createMultiBody(0.0, col, -1, [x0 + (nx - 1) * cell / 2.0, 0.0, z], physicsClientId=client)
    p.changeVisualShape(body, -1, rgbaColor=[0.55, 0.5, 0.45, 1.0], physicsClientId=client)
    return body


def build(client: int, terrain: Mapping[str, Any], ground: int) -> tuple[list[int], tuple[float, float, float]]:
    """The terrain's static bodies besides the plane `ground` (a list, the plane first) and
    the gravity vector; every body gets the terrain's friction."""
    import pybullet as p  # pybullet: only to build the bodies (the plant FMU reads DEFAULTS without it)

    kind = terrain["kind"]
    if kind not in KINDS:
        raise TerrainError(f"terrain.kind {kind!r}: expected one of {', '.join(KINDS)}")
    friction = float(terrain["friction"])
    bodies = [ground]
    x = float(terrain.get("position", 0.0))
    up = terrain.get("direction", "up") == "up"
    if kind == "step":
        h = float(terrain["height"])
        bodies.append(_box(p, client, x, FAR, h) if up else _box(p, client, -FAR, x, h))
    elif kind == "stairs":
        n, rise, run = int(terrain["count"]), float(terrain["rise"]), float(terrain["run"])
        for k in range(n):
            if up:
                bodies.append(_box(p, client, x + k * run, FAR, (k + 1) * rise))
            else:
                bodies.append(_box(p, client, -FAR, x + k * run, (n - k) * rise))
    elif kind == "rough":
        bodies.append(_heightfield(p, client, rough_heights(terrain), float(terrain["cell"]), x))
    elif kind == "heightfield":
        rows = heights_from_file(terrain["file"], float(terrain["scale"]))
        bodies.append(_heightfield(p, client, rows, float(terrain["cell"]), x))
    for b in bodies:
        p.changeDynamics(b, -1, lateralFriction=friction, restitution=0.0, rollingFriction=0.0,
                         spinningFriction=0.0, physicsClientId=client)
    return bodies, gravity(terrain)
