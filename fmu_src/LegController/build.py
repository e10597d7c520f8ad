"""How the leg controller's FMUs are built (cosim/build/fmus.py reads FMUS): LegController.fmu
(FMI 2.0) from leg_controller_fmu.py, and LegController3.fmu (FMI 3.0) from
leg_controller3_fmu.py over the same adapter, bundled beside it, with the FMI 3.0 interface
of cosim/build/fmi3.py."""

from cosim.build import fmi3
from cosim.build.fmus import MODEL_IDENTIFIER3, Fmu

FMUS = [
    Fmu("leg_controller_fmu.py"),
    Fmu("leg_controller3_fmu.py", MODEL_IDENTIFIER3, modules=("leg_controller_fmu.py",), add_loader=fmi3.add_loader),
]
