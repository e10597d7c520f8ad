"""python -m cosim.robot > urdf/quadruped.urdf: the URDF of the default design values."""

from cosim.robot.design import main

main()
