"""What the tests of the whole robot as FMUs share (tests/test_masters_*.py): the 2 s walk's
duration and controller, the masters' tolerance, the count of PyBullet clients.

The FMUs and the 2 s walk's SSP are built once per test module by the fixture `built`
(conftest.py).
"""

import tomllib
from pathlib import Path

from cosim.scenario import named as named_scenarios

ROOT = Path(__file__).resolve().parents[1]
DURATION = 2.0
# The seed-values scenario's controller and sensor on the default robot (the plant FMU bundles
# the default URDF): with the default walk's hip gain (Kp[1] = 41 N.m/rad) the step of delay
# of a Jacobi coupling changes the gait, and the two Jacobi time grids (1e-13 s apart) part
# within a second; the masters' agreement is measured on a walk that does not amplify that.
_SEED = tomllib.loads((named_scenarios.SCENARIO_DIR / "seed-values.toml").read_text())
SEED_CONTROLLER = [f"{k}={v!r}" for k, v in _SEED["controller"].items()] + \
    [f"plant.{k}={v!r}" for k, v in _SEED["plant"].items()] + \
    ["inhibition.enabled=false"]         # the uncoupled legs (QuadrupedWalk.ssp), as seed-values has them
# [m] fmpy-ssp vs libcosim, each on its own time grid, with the same inputs of the controllers at the
# exchange after initialization (measured: 3.2e-4 m, the coordinated 1 s walk 3.3e-7 m)
POS_TOL_JACOBI = 1e-3


def _connections():
    import pybullet as p
    return sum(p.getConnectionInfo(physicsClientId=i)["isConnected"] for i in range(256))
